"""One function per section of the report: it runs what the section needs, draws its figures,
and returns its numbers (plain JSON values). The report's tables and sentences are made from
these numbers alone (render.py, tables.py)."""

from __future__ import annotations

import math
from collections import defaultdict

from . import beyond, checks, refinement
from .engine import Engine, final_headings, final_positions, observables, rows
from .stats import (D_EFF, angle_gap_deg, by, circular_mean_deg, compass, first_crossing,
                    log_half_crossing, mean, mean_field_polarization, nearest, onset,
                    ou_theta_err, sd, spearman, wilson)

THETA_T = 1e-5
N_AGENTS = 100
DT = 0.01


def values(rows_: list[dict], key: str) -> list:
    return sorted({round(r[key], 9) for r in rows_})


def one(rows_: list[dict], **want) -> dict:
    """The row at the grid values nearest to `want`."""
    pool = rows_
    for key, v in want.items():
        grid = values(pool, key)
        v = nearest(grid, v)
        pool = [r for r in pool if round(r[key], 9) == v]
    assert pool, want
    return pool[0]


def sync_raw(runs_: list[dict], keys: tuple[str, ...]) -> dict:
    """Per grid point (by `keys`): the share of runs with θ_err_raw < θ_T."""
    out = {}
    for key, group in by(runs_, *keys).items():
        ok = [r for r in group if r["status"] == "ok"]
        out[key] = sum(r["theta_err_raw"] < THETA_T for r in ok) / len(ok) if ok else None
    return out


def sync_ci(row: dict, share: float | None = None) -> tuple[float, float] | None:
    """The 95 % interval of a synchronized share at one grid point: a summary row's Wilson
    interval over its successful realizations (of `share`, the row's sync fraction unless
    given), a mesh node's own interval where it was computed, and None where it was filled."""
    if "computed" in row:
        return (row["sync_fraction_lo"], row["sync_fraction_hi"]) if row["computed"] else None
    n = row["realizations"] - row["failed"]
    return wilson(round((row["sync_fraction"] if share is None else share) * n), n)


# -- Fig. 1 ---------------------------------------------------------------------------------

def fig1(e: Engine) -> dict:
    out = []
    for n in (100, 500, 1000):
        d = e.run(f"fig1-agg-n{n}",
                  ["--model", "aggregation", "--n", str(n), "--t-end", "30", "--r", "0.2"])
        o = observables(d)
        out.append({"n": n, "radius": o["radius"], "nn": o["mean_nn_distance"],
                    "deviation": o["radius"] - 1,
                    "figure": e.snapshot(d, f"fig1-aggregation-n{n}.png")})
    radii = [r["radius"] for r in out]
    towards = all(abs(1 - b) < abs(1 - a) for a, b in zip(radii, radii[1:]))
    return {"rows": out, "towards_one": towards,
            "verdict": "agrees" if towards else "disagrees"}


# -- Fig. 2 and the r > 1.1 claim -------------------------------------------------------------

PAPER_FIG2 = {1.0: 0.0, 2.0: 0.263, 3.0: 1.78}


def fig2(e: Engine) -> dict:
    folder = e.sweep("fig2_g0")
    runs_ = rows(folder / "runs.parquet", ["r", "realization", "lambda2_g0", "status"])
    groups = by(runs_, "r")
    per_r = []
    for (r,), group in sorted(groups.items()):
        lam = [g["lambda2_g0"] for g in group]
        real0 = [g["lambda2_g0"] for g in group if g["realization"] == 0]
        per_r.append({"r": r, "mean": mean(lam), "sd": sd(lam), "min": min(lam),
                      "max": max(lam), "n": len(lam),
                      "disconnected": sum(v == 0 for v in lam),
                      "connected_share": sum(v > 0 for v in lam) / len(lam),
                      "real0": real0[0] if real0 else None})
    rs = [p["r"] for p in per_r]
    table = []
    for r, paper in PAPER_FIG2.items():
        row = dict(per_r[rs.index(nearest(rs, r))])
        row["paper"] = paper
        d = e.run(f"fig2-g0-r{r:g}", ["--r", f"{r:g}", "--t-end", "0.01", "--seed", "0"])
        row["run_real0"] = observables(d)["lambda2_g0"]
        row["figure"] = e.snapshot(d, f"fig2-g0-r{r:g}.png", ["--step", "0", "--graph"])
        table.append(row)
    for p in per_r:
        p["connected_lo"], p["connected_hi"] = wilson(p["n"] - p["disconnected"], p["n"])
    shares = [p["connected_share"] for p in per_r]
    r95 = onset(rs, [s >= 0.95 for s in shares])
    above = [p for p in per_r if p["r"] > 1.1 + 1e-9]
    just_above = above[0] if above else per_r[-1]
    # Two readings of "r > 1.1": necessary (no G0 connected at r ≤ 1.1, the lattice bound)
    # and sufficient ("seems to work almost every time": connected in ≥ 90 % just above).
    at_or_below = [p for p in per_r if p["r"] <= 1.1 + 1e-9]
    necessary = {"r_max": at_or_below[-1]["r"] if at_or_below else None,
                 "connected": sum(p["n"] - p["disconnected"] for p in at_or_below),
                 "ics": sum(p["n"] for p in at_or_below)}
    necessary["holds"] = necessary["connected"] == 0
    claim = just_above["connected_share"] >= 0.9
    runs_match = all(t["run_real0"] == t["real0"] for t in table)
    return {"per_r": per_r, "table": table, "r95": r95, "just_above": just_above,
            "necessary": necessary,
            "necessary_verdict": "agrees" if necessary["holds"] else "disagrees",
            "claims": {"G0 is often disconnected just above r = 1.1": not claim,
                       "no G0 is connected at r ≤ 1.1": necessary["holds"]},
            "realizations": per_r[0]["n"], "runs_match_sweep": runs_match,
            "claim_verdict": "agrees" if claim else "disagrees",
            "verdict": "agrees" if all(
                t["min"] <= t["paper"] <= t["max"] for t in table) else "disagrees"}


# -- Fig. 3 ---------------------------------------------------------------------------------

PAPER_FIG3 = {2.3: 4, 2.6: 3, 2.9: 2, 3.1: 1}


def nn_and_diameter(points: list[tuple[float, float]]) -> tuple[float, float]:
    """The mean nearest-neighbour distance and the largest pairwise distance."""
    nn, diam = [], 0.0
    for i, (x, y) in enumerate(points):
        best = math.inf
        for j, (u, v) in enumerate(points):
            if i != j:
                d = math.hypot(u - x, v - y)
                best = min(best, d)
                diam = max(diam, d)
        nn.append(best)
    return mean(nn), diam


def fig3(e: Engine) -> dict:
    folder = e.sweep("fig3_r")
    runs_ = rows(folder / "runs.parquet", ["r", "realization", "clusters", "theta_err",
                                          "status"])
    table = []
    for (r,), group in sorted(by(runs_, "r").items()):
        real0 = next(g for g in group if g["realization"] == 0)
        d = e.run(f"fig3-r{r:g}", ["--r", f"{r:g}", "--k", "5", "--t-end", "100", "--seed",
                                   "0"])
        o = observables(d)
        row = {"r": r, "paper": PAPER_FIG3.get(round(r, 1)), "real0": real0["clusters"],
               "mean": mean([g["clusters"] for g in group]),
               "sem": sd([g["clusters"] for g in group]) / math.sqrt(len(group)),
               "theta_err_max": max(g["theta_err"] for g in group),
               "realizations": len(group), "run_clusters": o["clusters"],
               "figure": e.snapshot(d, f"fig3-r{r:g}.png")}
        if o["clusters"] == 1:
            row["nn"], row["diameter"] = nn_and_diameter(final_positions(d))
        row["heading_spread"] = o["cluster_heading_spread"]
        table.append(row)
    means = [t["mean"] for t in table]
    trend = all(b <= a for a, b in zip(means, means[1:]))
    single = [t for t in table if "nn" in t]
    headings = cluster_headings(e)
    at_k5 = [c for c in headings["cells"] if c["k"] == max(headings["ks"])]
    apart_k5 = sum(c["apart"]["k"] for c in at_k5)
    multi_k5 = sum(c["multi"] for c in at_k5)
    return {"table": table, "trend": trend, "headings": headings,
            "apart_k5": apart_k5, "multi_k5": multi_k5,
            "runs_match_sweep": all(t["run_clusters"] == t["real0"] for t in table),
            "single": single[-1] if single else None,
            "verdict": "agrees in trend" if trend else "disagrees",
            # "can be desynchronized" is a possibility: one run with clusters heading apart
            # at the figure's K shows it.
            "heading_verdict": ("disagrees at K = 5" if multi_k5 and apart_k5 == 0
                                else "agrees" if apart_k5 else "not tested (one cluster)"),
            "claims": {"the share of multi-cluster runs heading apart falls as K grows": all(
                a["share"] >= b["share"] for a, b in zip(headings["per_k"],
                                                         headings["per_k"][1:]))}}


HEADINGS_APART = 0.1


def cluster_headings(e: Engine) -> dict:
    """Over r and K: the runs that end in several clusters, and the share of them whose
    clusters head apart (cluster_heading_spread ≥ HEADINGS_APART: two clusters about 50°
    apart, MODEL.md §3.6)."""
    folder = e.sweep("fig3_headings")
    runs_ = rows(folder / "runs.parquet", ["k", "r", "clusters", "cluster_heading_spread",
                                          "status"])
    cells = []
    for (k, r), group in sorted(by([x for x in runs_ if x["status"] == "ok"], "k",
                                   "r").items()):
        multi = [g for g in group if g["clusters"] > 1]
        apart = [g["cluster_heading_spread"] >= HEADINGS_APART for g in multi]
        lo, hi = wilson(sum(apart), len(apart))
        cells.append({"k": k, "r": r, "runs": len(group), "multi": len(multi),
                      "spread_mean": (mean([g["cluster_heading_spread"] for g in multi])
                                      if multi else None),
                      "spread_max": max((g["cluster_heading_spread"] for g in multi),
                                        default=None),
                      "apart": {"k": sum(apart), "n": len(apart), "lo": lo, "hi": hi}})
    ks = sorted({c["k"] for c in cells})
    per_k = []
    for k in ks:
        kk = sum(c["apart"]["k"] for c in cells if c["k"] == k)
        nn = sum(c["apart"]["n"] for c in cells if c["k"] == k)
        lo, hi = wilson(kk, nn)
        per_k.append({"k": k, "apart": kk, "multi": nn, "share": kk / nn if nn else 0.0,
                      "lo": lo, "hi": hi})
    return {"cells": cells, "ks": ks, "rs": sorted({c["r"] for c in cells}), "per_k": per_k,
            "threshold": HEADINGS_APART,
            "figure": e.plot(folder, "fig3-heading-spread.png",
                             ["--z", "cluster_heading_spread", "--x", "r", "--series", "k",
                              "--right", "none", "--scale", "linear"])}


# -- Spread ---------------------------------------------------------------------------------

def spread(e: Engine) -> dict:
    folder = e.sweep("spread_r")
    s = rows(folder / "summary.parquet", ["r", "k", "spread_mean", "spread_sem"])
    ks = values(s, "k")
    table = []
    for r in sorted({nearest(values(s, "r"), r) for r in (0.5, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)}):
        table.append({"r": one(s, r=r)["r"],
                      "by_k": [one(s, r=r, k=k)["spread_mean"] for k in ks]})
    per_k = []
    for k in ks:
        line = sorted((x for x in s if round(x["k"], 9) == k), key=lambda x: x["r"])
        rs = [x["r"] for x in line]
        sp = [x["spread_mean"] for x in line]
        per_k.append({"k": k, "rho": spearman(rs, sp),
                      "zero_from": onset(rs, [v == 0 for v in sp]),
                      "start": sp[0]})
    falling = all(p["rho"] < -0.8 for p in per_k)
    return {"ks": ks, "table": table, "per_k": per_k,
            "sem_max": max(x["spread_sem"] for x in s if x["spread_sem"] is not None),
            "figure": e.plot(folder, "spread-r.png", ["--z", "spread", "--x", "r", "--series", "k"]),
            "verdict": "agrees" if falling else "disagrees"}


# -- Fig. 4, with experiment (b) --------------------------------------------------------------

LINES_R = ["--x", "r", "--series", "k"]
HEATMAP_KR = ["--x", "k", "--y", "r"]
FIG4_R = (0.5, 1.1, 1.4, 1.5, 1.7, 1.8, 2.0, 2.9, 3.5, 5.0)


def fig4(e: Engine) -> dict:
    folder = e.sweep("fig4_r")
    s = rows(folder / "summary.parquet")
    raw = sync_raw(rows(folder / "runs.parquet", ["k", "r", "theta_err_raw", "status"]),
                   ("k", "r"))
    ks = values(s, "k")
    table = []
    for r in sorted({nearest(values(s, "r"), r) for r in FIG4_R}):
        cells = []
        for k in ks:
            row = one(s, r=r, k=k)
            sraw = raw[(k, round(row["r"], 9))]
            cells.append({"theta_err": row["theta_err_mean"],
                          "theta_err_raw": row["theta_err_raw_mean"],
                          "sync": row["sync_fraction"], "sync_ci": sync_ci(row),
                          "sync_raw": sraw, "sync_raw_ci": sync_ci(row, sraw),
                          "runs": row["realizations"] - row["failed"],
                          "clusters": row["clusters_mean"]})
        table.append({"r": one(s, r=r)["r"], "by_k": cells,
                      "lambda2": one(s, r=r, k=ks[0])["lambda2_g0_mean"]})
    line0 = sorted((x for x in s if round(x["k"], 9) == ks[0]), key=lambda x: x["r"])
    rs = [x["r"] for x in line0]
    rc = first_crossing(rs, [x["lambda2_g0_mean"] for x in line0], 0.1)
    per_k = []
    for k in ks:
        line = sorted((x for x in s if round(x["k"], 9) == k), key=lambda x: x["r"])
        lr = [x["r"] for x in line]
        sync = [x["sync_fraction"] for x in line]
        sraw = [raw[(k, round(x, 9))] for x in lr]
        above = [v for x, v in zip(lr, sync) if x >= 2.0]
        above_raw = [v for x, v in zip(lr, sraw) if x >= 2.0]
        per_k.append({
            "k": k,
            "onset": onset(lr, [v >= 0.5 for v in sync]),
            "onset_raw": onset(lr, [v >= 0.5 for v in sraw]),
            "sync_above2_min": min(above) if above else None,
            "sync_raw_above2_min": min(above_raw) if above_raw else None,
            "sync_raw_above2_max": max(above_raw) if above_raw else None,
            "theta_err_above2_max": max(x["theta_err_mean"] for x in line if x["r"] >= 2.0)
            if above else None,
        })
    weak = per_k[0]
    weak_syncs = weak["sync_above2_min"] is not None and weak["sync_above2_min"] >= 0.5
    figures = {
        "theta_err": e.plot(folder, "fig4-theta_err-r.png", ["--z", "theta_err", *LINES_R]),
        "clusters": e.plot(folder, "fig4-clusters-r.png", ["--z", "clusters", *LINES_R]),
        "theta_err_raw": e.plot(folder, "fig4-theta_err_raw-r.png",
                                ["--z", "theta_err_raw", *LINES_R]),
    }
    claims = {
        "K = 0.05 synchronizes at every r ≥ 2": weak_syncs,
        "θ_err_raw synchronizes at no r ≥ 2": all(
            (p["sync_raw_above2_max"] or 0) < 0.5 for p in per_k),
    }
    return {"ks": ks, "table": table, "rc": rc, "per_k": per_k, "figures": figures,
            "claims": claims,
            "weak_synchronizes": weak_syncs,
            "raw_changes_verdict": (weak["sync_raw_above2_min"] or 0) < 0.5 <= (
                weak["sync_above2_min"] or 0),
            "verdict": "disagrees at K = 0.05" if weak_syncs else "agrees"}


# -- Fig. 5 on the 25 × 25 mesh, with experiment (b) ------------------------------------------

CA_R = (0.5, 0.9, 1.25, 1.625, 2.0, 2.75, 3.875, 5.0)


def onset_sharpness(line: list[dict], rs: list[float], at: float | None) -> dict:
    """How sharp an onset is: the synchronized share, with its interval, at the onset's r and
    at the r below it (None where there is no such r)."""
    def point(i):
        if i is None or i < 0:
            return None
        x = line[i]
        ci = sync_ci(x)
        return {"r": x["r"], "share": x["sync_fraction"], "ci": list(ci) if ci else None}
    i = rs.index(at) if at is not None else None
    return {"at_onset": point(i), "below_onset": point(i - 1 if i is not None else None)}


def plane_numbers(s: list[dict], raw: dict | None) -> dict:
    """What the report says of a K–r plane: per K the r from which it synchronizes, r_c, the
    K threshold and C_a along r."""
    ks, rs = values(s, "k"), values(s, "r")
    grid = {(round(x["k"], 9), round(x["r"], 9)): x for x in s}
    per_k = []
    for k in ks:
        ok = [grid.get((k, r)) for r in rs]
        big = [r for r in rs if r >= 1.0]
        line = [grid[(k, r)] for r in big if (k, r) in grid]
        lr = [x["r"] for x in line]
        row = {"k": k, "onset": onset(lr, [x["sync_fraction"] >= 0.5 for x in line]),
               "sync_r5": ok[-1]["sync_fraction"] if ok[-1] else None,
               "theta_err_r5": ok[-1]["theta_err_mean"] if ok[-1] else None}
        row.update(onset_sharpness(line, lr, row["onset"]))
        if raw is not None:
            sraw = [raw[(k, r)] >= 0.5 for r in big if (k, r) in raw]
            row["onset_raw"] = onset([r for r in big if (k, r) in raw], sraw)
        per_k.append(row)
    lam = [mean([grid[(k, r)]["lambda2_g0_mean"] for k in ks if (k, r) in grid]) for r in rs]
    rc = first_crossing(rs, lam, 0.1)
    below = [r for r, v in zip(rs, lam) if v < 0.1]
    syncing = [p["k"] for p in per_k if p["onset"] is not None and p["k"] > 0]
    never = [p["k"] for p in per_k if p["onset"] is None]
    ca = []
    for rr in sorted({nearest(rs, r) for r in CA_R}):
        vals = [grid[(k, rr)]["clusters_mean"] for k in ks if k > 0 and (k, rr) in grid]
        ca.append({"r": rr, "mean_k_pos": mean(vals) if vals else None,
                   "k0": grid[(ks[0], rr)]["clusters_mean"] if (ks[0], rr) in grid else None})
    named = {}
    for label, r in (("r1_25", 1.25), ("r1_625", 1.625), ("r2", 2.0), ("r2_75", 2.75)):
        rr = nearest(rs, r)
        vals = [grid[(k, rr)]["clusters_mean"] for k in ks if k > 0 and (k, rr) in grid]
        named[label] = {"r": rr, "mean_k_pos": mean(vals) if vals else None}
    spread_k = []
    for r in rs:
        if r >= 2.0:
            vals = [grid[(k, r)]["clusters_mean"] for k in ks if k > 0 and (k, r) in grid]
            if vals:
                spread_k.append({"r": r, "lo": min(vals), "hi": max(vals),
                                 "range": max(vals) - min(vals)})
    return {
        "ks": ks, "rs": rs, "per_k": per_k, "rc": rc,
        "rc_below": max(below) if below else None,
        "rc_above": min((r for r in rs if below and r > max(below)), default=None),
        "lambda_at_rc_below": lam[rs.index(max(below))] if below else None,
        "lambda_at_rc_above": lam[rs.index(max(below)) + 1]
        if below and rs.index(max(below)) + 1 < len(rs) else None,
        "k_sync_min": min(syncing) if syncing else None,
        "k_never_max": max(never) if never else None,
        "ca": ca,
        "ca_at": named,
        "ca_k_range_max": max((x["range"] for x in spread_k), default=None),
        "ca_k_range_r2": spread_k[0] if spread_k else None,
    }


def fig5_25(e: Engine) -> dict:
    folder = e.sweep("fig5_k_r_25")
    s = rows(folder / "summary.parquet")
    raw = sync_raw(rows(folder / "runs.parquet", ["k", "r", "theta_err_raw", "status"]),
                   ("k", "r"))
    out = plane_numbers(s, raw)
    ks = out["ks"]
    k1 = ks[1] if len(ks) > 1 else ks[0]
    out["k1"] = next(p for p in out["per_k"] if p["k"] == k1)
    out["k0"] = out["per_k"][0]
    rs = out["rs"]
    small = [nearest(rs, 1.25), nearest(rs, 1.625)]
    grid = {(round(x["k"], 9), round(x["r"], 9)): x for x in s}
    out["small_r"] = [{"r": r, "k1": grid[(k1, r)]["clusters_mean"],
                       "kmax": grid[(ks[-1], r)]["clusters_mean"],
                       "k0": grid[(ks[0], r)]["clusters_mean"]} for r in small]
    out["kmax"] = ks[-1]
    out["raw_same_onsets"] = all(p["onset"] == p.get("onset_raw") for p in out["per_k"])
    out["raw_differs"] = [p for p in out["per_k"] if p["onset"] != p.get("onset_raw")]
    out["figures"] = {
        "theta_err": e.plot(folder, "fig5-theta_err-k-r-25.png",
                            ["--z", "theta_err", *HEATMAP_KR]),
        "clusters": e.plot(folder, "fig5-clusters-k-r-25.png",
                           ["--z", "clusters", *HEATMAP_KR]),
        "theta_err_raw": e.plot(folder, "fig5-theta_err_raw-k-r-25.png",
                                ["--z", "theta_err_raw", *HEATMAP_KR]),
    }
    below_01 = [p for p in out["per_k"] if 0 < p["k"] < 0.1]
    out["syncs_below_01"] = [p["k"] for p in below_01 if p["onset"] is not None]
    out["verdict"] = ("disagrees for 0 < K < 0.1" if out["syncs_below_01"]
                      else "agrees")
    ca2 = out["ca_at"]["r2"]["mean_k_pos"]
    out["claims"] = {
        "C_a is about 3 at r = 2 (2.5 to 3.5)": ca2 is not None and 2.5 <= ca2 <= 3.5,
        "K = 0 synchronizes at no r ≥ 1": out["k0"]["onset"] is None,
        "θ_err_raw synchronizes at no point with r ≥ 1": all(
            v < 0.5 for (k, r), v in raw.items() if r >= 1.0),
    }
    return out


# -- Fig. 5 on the paper's 100 × 100 mesh, adaptive -------------------------------------------

UNSETTLED_TREND = 0.5


def unsettled(computed: list[dict]) -> dict:
    """The computed nodes still falling at t_end: θ_err's last windowed sample at most half its
    first (the mean `theta_err_trend`), and of those the ones not yet below θ_T, where a longer
    run could move the point across the threshold."""
    falling = [m for m in computed if m["theta_err_trend_mean"] is not None
               and m["theta_err_trend_mean"] <= UNSETTLED_TREND]
    open_ = [m for m in falling if m["theta_err_mean"] >= THETA_T]
    return {"trend_max": UNSETTLED_TREND, "computed": len(computed), "falling": len(falling),
            "above_threshold": len(open_),
            "k_range": [min(m["k"] for m in open_), max(m["k"] for m in open_)] if open_ else None,
            "r_range": [min(m["r"] for m in open_), max(m["r"] for m in open_)] if open_ else None}


def fig5_100(e: Engine) -> dict:
    folder = e.sweep("fig5_k_r_adaptive")
    mesh = rows(folder / "mesh.parquet")
    computed = [m for m in mesh if m["computed"]]
    levels = defaultdict(int)
    for m in computed:
        levels[m["level"]] += 1
    s = rows(folder / "summary.parquet")
    out = plane_numbers(mesh, None)
    log = e.sweep_log["fig5_k_r_adaptive"]
    realizations = log["jobs"] // max(1, len(computed))
    mesh_jobs = len(mesh) * realizations
    out.update({
        "points": len(mesh), "computed": len(computed),
        "computed_share": len(computed) / len(mesh),
        "jobs": log["jobs"], "mesh_jobs": mesh_jobs, "jobs_share": log["jobs"] / mesh_jobs,
        "elapsed_s": log.get("elapsed_s"), "job_cpu_s": log.get("job_cpu_s"),
        "threads": log.get("threads"),
        "per_level": [{"level": lv, "points": n, "jobs": n * realizations}
                      for lv, n in sorted(levels.items())],
        "summary_points": len(s),
        # Where the onset (sync fraction ≥ 0.5) and mean θ_err < θ_T disagree: points with a
        # majority synchronized whose mean θ_err the unsynchronized runs lift above θ_T.
        "majority_but_mean_above": sum(1 for m in mesh if m["sync_fraction"] >= 0.5
                                       and m["theta_err_mean"] >= THETA_T),
        "majority_but_mean_above_computed": sum(
            1 for m in computed if m["sync_fraction"] >= 0.5 and m["theta_err_mean"] >= THETA_T),
        "unsettled": unsettled(computed),
        # The fill at the paper's t = 500, against the 25 × 25 mesh of every node computed.
        "against_25": refinement.against_coarse(folder / "mesh.parquet",
                                                e.sweep("fig5_k_r_25") / "summary.parquet"),
        "figures": {
            # The fill is marked: a dot at every computed point (issue 35, provenance).
            "theta_err": e.plot(folder, "fig5-theta_err-k-r-100.png",
                                ["--z", "theta_err", "--show", "computed", *HEATMAP_KR]),
            "clusters": e.plot(folder, "fig5-clusters-k-r-100.png",
                               ["--z", "clusters", "--show", "computed", *HEATMAP_KR]),
            # Where θ_err was still falling at t_end (the last over the first sample of the
            # window, MODEL.md §3.3): a longer run would change the diagram there.
            # Capped at 1: a run whose clusters changed inside the window has θ_err jump,
            # with trends up to 10¹⁰, and would otherwise set the scale.
            "unsettled": e.plot(folder, "fig5-theta_err_trend-k-r-100.png",
                                ["--z", "theta_err_trend", "--scale", "log", "--zmax", "1",
                                 "--show", "computed", *HEATMAP_KR]),
            "computed": e.plot(folder, "fig5-computed-k-r-100.png",
                               ["--z", "theta_err", "--show", "computed", *HEATMAP_KR]),
            "sync": e.plot(folder, "fig5-sync-k-r-100.png",
                           ["--z", "sync_fraction", "--show", "computed", *HEATMAP_KR]),
        },
    })
    wanted = (0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.2, 0.5, 1.0, 2.0)
    ks = out["ks"]
    picked = sorted({nearest(ks, k) for k in wanted})
    out["onsets"] = [p for p in out["per_k"] if p["k"] in picked]
    out["claims"] = {"at most 12 % of the full mesh's jobs": out["jobs_share"] <= 0.12}
    return out


# -- The refinement against the full mesh (33 × 33) -------------------------------------------

def refine_check(e: Engine) -> dict:
    full = e.sweep("fig5_k_r_33")
    reseeded = e.sweep("fig5_k_r_33_reseeded")
    adaptive = e.sweep("fig5_k_r_33_adaptive")
    before = e.sweep("fig5_k_r_33_adaptive_delta")
    out = refinement.compare(full, reseeded, adaptive)
    out["before"] = refinement.compare(full, reseeded, before)
    out["before"].pop("claims")
    out["jobs_full"] = e.sweep_log["fig5_k_r_33"]["jobs"]
    out["figures"] = {
        "computed": e.plot(adaptive, "refine-computed-33.png",
                           ["--z", "theta_err", "--show", "computed", *HEATMAP_KR]),
        "before": e.plot(before, "refine-computed-33-before.png",
                         ["--z", "theta_err", "--show", "computed", *HEATMAP_KR]),
        "sync_full": e.plot(full, "refine-sync-33-full.png", ["--z", "sync_fraction",
                                                              *HEATMAP_KR]),
        "sync_adaptive": e.plot(adaptive, "refine-sync-33-adaptive.png",
                                ["--z", "sync_fraction", "--show", "computed", *HEATMAP_KR]),
    }
    return out


# -- Fig. 4 refined on r -----------------------------------------------------------------------

def fig4_refined(e: Engine) -> dict:
    folder = e.sweep("fig4_r_refined")
    mesh = rows(folder / "mesh.parquet")
    ks = values(mesh, "k")
    # λ2(G0) depends on r and the initial condition only (common seeding), not on K: one r_c
    # from the computed points of every line together, which must agree where two lines both
    # computed an r.
    pooled: dict[float, list[float]] = {}
    for m in mesh:
        if m["computed"]:
            pooled.setdefault(round(m["r"], 9), []).append(m["lambda2_g0_mean"])
    lambda2_agree = all(max(v) == min(v) for v in pooled.values())
    rs_all = sorted(pooled)
    lam_all = [pooled[r][0] for r in rs_all]
    rc = first_crossing(rs_all, lam_all, 0.1)
    # The resolution: the spacing of the computed points that bracket the crossing.
    bracket = next((b - a for a, b, la, lb in zip(rs_all, rs_all[1:], lam_all, lam_all[1:])
                    if la < 0.1 <= lb), None)
    per_k = []
    for k in ks:
        line = sorted((m for m in mesh if round(m["k"], 9) == k), key=lambda m: m["r"])
        done = [m for m in line if m["computed"]]
        rs = [m["r"] for m in done]
        spacings = sorted({round(b - a, 9) for a, b in zip(rs, rs[1:])})
        at = onset(rs, [m["sync_fraction"] >= 0.5 for m in done])
        per_k.append({
            "k": k, "computed": len(done), "points": len(line),
            "rc": rc, "rc_resolution": bracket, "onset": at,
            "finest": spacings[0] if spacings else None,
        } | onset_sharpness(done, rs, at))
    # The computed points that the 0.1-spaced fig4_r preset also ran (the same r, bit for
    # bit): their summary rows must be equal.
    coarse = e.sweep("fig4_r")
    shared = refinement.shared_points(folder / "summary.parquet", coarse / "summary.parquet",
                                      ["theta_err_mean", "clusters_mean", "lambda2_g0_mean",
                                       "sync_fraction"])
    jobs = e.sweep_log["fig4_r_refined"]["jobs"]
    full_jobs = sum(p["points"] for p in per_k) * (jobs // max(1, sum(p["computed"]
                                                                      for p in per_k)))
    return {
        "ks": ks, "per_k": per_k, "jobs": jobs, "full_jobs": full_jobs,
        "rc": rc, "rc_resolution": bracket, "lambda2_points": len(rs_all),
        "jobs_share": jobs / full_jobs, "shared": shared,
        "figures": {
            "theta_err": e.plot(folder, "fig4-refined-theta_err-r.png",
                                ["--z", "theta_err", *LINES_R]),
            "clusters": e.plot(folder, "fig4-refined-clusters-r.png",
                               ["--z", "clusters", *LINES_R]),
        },
        "claims": {"the points both presets ran are equal": shared["equal"],
                   "λ2(G0) is the same on every line where two computed one r": lambda2_agree},
    }


def refine_line_check(e: Engine) -> dict:
    """Every computed point of the refined Fig. 4 against the full 0.01 line: the same jobs
    run as a plain sweep without [refine] (one `[[cases]]` entry per line)."""
    folder = e.sweep("fig4_r_refined")
    spec = e.results / "specs" / "fig4_r_refined_check.toml"
    spec.parent.mkdir(parents=True, exist_ok=True)
    spec.write_text(refinement.line_check_spec((folder / "spec.toml").read_text(),
                                               folder / "mesh.parquet", "fig4_r_refined_check"))
    check = refinement.same_jobs(folder, e.sweep("fig4_r_refined_check", spec))
    return check | {"claims": {"every computed job equals the same job run without [refine]":
                               check["equal"]}}


# -- Fig. 6 ---------------------------------------------------------------------------------

def fig6(e: Engine) -> dict:
    folder = e.sweep("fig6_v_r")
    s = rows(folder / "summary.parquet", ["v", "r", "clusters_mean"])
    vs = values(s, "v")
    cols = [nearest(vs, v) for v in (0.05, 0.25, 0.55, 1.0)]
    table = []
    for rr in sorted({nearest(values(s, "r"), r) for r in (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0)}):
        line = sorted((x for x in s if round(x["r"], 9) == round(rr, 9)), key=lambda x: x["v"])
        rho = spearman([x["v"] for x in line], [x["clusters_mean"] for x in line])
        table.append({"r": rr, "by_v": [one(s, r=rr, v=v)["clusters_mean"] for v in cols],
                      "rho": None if math.isnan(rho) else rho})
    rhos = []
    for r in values(s, "r"):
        line = sorted((x for x in s if round(x["r"], 9) == r), key=lambda x: x["v"])
        rho = spearman([x["v"] for x in line], [x["clusters_mean"] for x in line])
        if r >= 1.0 and not math.isnan(rho):
            rhos.append(rho)
    rising = bool(rhos) and all(x > 0 for x in rhos)
    return {"vs": cols, "table": table, "rho_min": min(rhos) if rhos else None,
            "rho_max": max(rhos) if rhos else None, "rows": len(rhos),
            "rows_rising": sum(x > 0 for x in rhos),
            "figure": e.plot(folder, "fig6-clusters-v-r.png",
                             ["--z", "clusters", "--x", "v", "--y", "r"]),
            "verdict": "agrees" if rising else "disagrees"}


# -- Fig. 8a under each noise scheme: experiment (a) ------------------------------------------

SCHEMES = tuple((name, preset, increment, lambda d, name=name: D_EFF[name](d, DT))
                for name, preset, increment in (
                    ("euler-maruyama", "fig8_noise_k", "√(2 D dt)·ξ"),
                    ("drift-d", "fig8_noise_k_drift_d", "D·dt·ξ"),
                    ("drift-sqrt2d", "fig8_noise_k_drift_sqrt2d", "√(2D)·dt·ξ")))


def fig8a(e: Engine) -> dict:
    out = {"schemes": {}}
    for name, preset, increment, d_eff in SCHEMES:
        folder = e.sweep(preset)
        s = rows(folder / "summary.parquet", ["noise", "k", "theta_err_mean",
                                              "polarization_mean", "sync_fraction"])
        ds, ks = values(s, "noise"), values(s, "k")
        table = [{"k": k, "by_d": [one(s, k=k, noise=d)["theta_err_mean"] for d in ds]}
                 for k in sorted({nearest(ks, k) for k in (0.0, 0.1, 0.5, 1.0, 1.5, 2.0)})]
        kmax = ks[-1]
        ou = [{"k": k, "by_d": [{"measured": one(s, k=k, noise=d)["theta_err_mean"],
                                 "predicted": ou_theta_err(d_eff(d), k, N_AGENTS)}
                                for d in ds]}
              for k in sorted({nearest(ks, k) for k in (1.0, 1.5, 2.0)}) if k > 0]
        at_kmax = [one(s, k=kmax, noise=d)["theta_err_mean"] for d in ds]
        floor_all = [x["theta_err_mean"] for x in s if x["k"] >= 0.5]
        ratio = at_kmax[-1] / at_kmax[0]
        ratio_pred = (ou_theta_err(d_eff(ds[-1]), kmax, N_AGENTS)
                      / ou_theta_err(d_eff(ds[0]), kmax, N_AGENTS))
        ordered = sum(one(s, k=k, noise=ds[-1])["theta_err_mean"]
                      > one(s, k=k, noise=ds[0])["theta_err_mean"] for k in ks if k > 0)
        rho = [spearman(ks, [one(s, k=k, noise=d)["theta_err_mean"] for k in ks])
               for d in ds]
        deviation = max(abs(c["measured"] / c["predicted"] - 1)
                        for row in ou for c in row["by_d"])
        # "θ_err ≈ 10⁻³" read as an order of magnitude: the geometric mean of the three
        # values at the largest K within half a decade of 10⁻³.
        log_level = mean([math.log10(v) for v in at_kmax])
        level = abs(log_level + 3) <= 0.5
        out["schemes"][name] = {
            "preset": preset, "increment": increment, "ds": ds, "kmax": kmax,
            "table": table, "ou": ou, "at_kmax": at_kmax,
            "floor_min": min(at_kmax), "floor_max": max(at_kmax),
            "floor_all_min": min(floor_all),
            "ratio": ratio, "ratio_pred": ratio_pred, "ou_max_deviation": deviation,
            "ordered": ordered, "k_positive": sum(k > 0 for k in ks),
            "rho_max": max(rho),
            "polarization_k01_d004": one(s, k=0.1, noise=0.04)["polarization_mean"],
            "theta_err_k01_d004": one(s, k=0.1, noise=0.04)["theta_err_mean"],
            "paper_level": level,
            "geo_mean": 10 ** log_level,
            # The verdict's two references drawn: each D's OU estimate (dashed, K > 0) and
            # the paper's floor.
            "figure": e.plot(folder, f"fig8-theta_err-k-{name}.png",
                             ["--z", "theta_err", "--x", "k", "--series", "noise",
                              "--theory", "ou", "--hline", "1e-3=the paper's 10⁻³"]),
        }
    matching = [n for n, v in out["schemes"].items() if v["paper_level"]]
    out["matching"] = ", ".join(f"`{m}`" for m in matching) if matching else "none"
    default = out["schemes"]["euler-maruyama"]
    out["verdict"] = ("trends agree, level disagrees" if not default["paper_level"]
                      else "agrees")
    drift = out["schemes"]["drift-d"]
    out["claims"] = {
        "only drift-d reaches the paper's level": matching == ["drift-d"],
        "drift-d is aligned at K = 0.1, D = 0.04": drift["polarization_k01_d004"] > 0.9,
        "each scheme is within 15 % of its OU estimate at K ≥ 1": all(
            v["ou_max_deviation"] < 0.15 for v in out["schemes"].values()),
        "θ_err falls with K under every scheme": all(
            v["rho_max"] < 0 for v in out["schemes"].values()),
    }
    return out


# -- Figs. 8b–c under each noise scheme ------------------------------------------------------

def fig8bc(e: Engine) -> dict:
    out = {"schemes": {}}
    for name, *_ in SCHEMES:
        cells = []
        for k in (0.1, 1.5):
            flags = ["--r", "5", "--noise", "0.04", "--k", f"{k:g}", "--t-end", "500",
                     "--seed", "2023", "--record-every", "5000"]
            if name != "euler-maruyama":
                flags += ["--noise-scheme", name]
            d = e.run(f"fig8-snap-k{k:g}-{name}", flags)
            o = observables(d)
            heads = final_headings(d)
            direction, resultant = circular_mean_deg(heads)
            within = sum(angle_gap_deg(math.degrees(t) % 360, direction) <= 45
                         for t in heads) / len(heads)
            suffix = "" if name == "euler-maruyama" else f"-{name}"
            cells.append({
                "k": k, "polarization": o["polarization"], "theta_err": o["theta_err"],
                "clusters": o["clusters"], "direction": direction,
                "compass": compass(direction), "resultant": resultant,
                "spread_deg": math.degrees(math.sqrt(-2 * math.log(resultant)))
                if 0 < resultant < 1 else 0.0,
                "within45": within,
                "figure": e.snapshot(d, f"fig8-snapshot-k{k:g}{suffix}.png"),
            })
        out["schemes"][name] = cells
    default = out["schemes"]["euler-maruyama"]
    # Noisy Kuramoto on a complete graph has a critical coupling K_c = 2·D_eff: below it the
    # N → ∞ flock is disordered (polarization 0; about √(π/4N) = 0.09 for N = 100), above it
    # partly ordered with the mean-field polarization R(K/D_eff) (experiment (d) measures
    # K_c). "Disordered" here: polarization below DISORDERED.
    out["kc"] = {n: 2 * D_EFF_OF[n](0.04) for n in out["schemes"]}
    out["mean_field_01"] = {n: mean_field_polarization(0.1, D_EFF_OF[n](0.04))
                            for n in out["schemes"]}
    out["disordered"] = DISORDERED
    out["disordered_at_01"] = {n: c[0]["polarization"] < DISORDERED
                               for n, c in out["schemes"].items()}
    out["aligned_at_15"] = {n: c[1]["polarization"] > 0.9 for n, c in out["schemes"].items()}
    disordered, aligned = out["disordered_at_01"]["euler-maruyama"], out["aligned_at_15"][
        "euler-maruyama"]
    out["verdict"] = ("agrees" if disordered and aligned
                      else "disagrees at K = 0.1 (partly ordered), agrees at K = 1.5"
                      if aligned else "disagrees")
    out["default"] = default
    out["claims"] = {
        "the engine's K = 0.1 flock is partly ordered (0.3 < polarization < 0.9)":
            0.3 < default[0]["polarization"] < 0.9,
        "K = 0.1 is above the engine's K_c = 2D = 0.08": 0.1 > out["kc"]["euler-maruyama"],
        "drift-d's K = 0.1 flock is aligned": out["schemes"]["drift-d"][0]["polarization"] > 0.9,
    }
    return out


DISORDERED = 0.3
D_EFF_OF = {name: d_eff for name, _, _, d_eff in SCHEMES}


# -- Experiment (c): run length and averaging window ------------------------------------------

def threshold_scan(e: Engine, preset: str, axis: str) -> dict:
    """Per r and per value of `axis`: the sync fraction against K, the weakest K from which
    every larger K synchronizes in at least half the runs, and the strongest K with none."""
    folder = e.sweep(preset)
    s = rows(folder / "summary.parquet", ["k", "r", axis, "sync_fraction", "theta_err_mean"])
    runs_ = rows(folder / "runs.parquet", ["k", "r", axis, "theta_err_raw", "status"])
    raw = sync_raw(runs_, ("k", "r", axis))
    counts = {key: sum(g["status"] == "ok" for g in group)
              for key, group in by(runs_, "k", "r", axis).items()}
    ks, rs, avals = values(s, "k"), values(s, "r"), values(s, axis)
    out = {"ks": ks, "rs": rs, "values": avals, "per_r": []}
    for r in rs:
        lines = []
        for a in avals:
            pts = sorted((x for x in s if round(x["r"], 9) == r and round(x[axis], 9) == a),
                         key=lambda x: x["k"])
            kk = [x["k"] for x in pts]
            sync = [x["sync_fraction"] for x in pts]
            sraw = [raw[(round(k, 9), r, a)] for k in kk]
            k_sync = onset(kk, [v >= 0.5 for v in sync])
            none = [k for k, v in zip(kk, sync) if v == 0]
            # The weakest K of the grid synchronizing bounds the threshold from above only.
            bound = k_sync is not None and k_sync == kk[0]
            i = kk.index(k_sync) if k_sync is not None and not bound else None
            # The threshold lies in (K below, k_sync]; the 50 % crossing interpolated in ln K
            # between them.
            k_below = kk[i - 1] if i else None
            k_half = log_half_crossing(kk, sync, i) if i else None
            n_ok = [counts[(round(k, 9), r, a)] for k in kk]
            lines.append({
                axis: a, "sync": sync, "sync_raw": sraw, "k_sync": k_sync, "runs": n_ok,
                "sync_ci": [wilson(round(v * m), m) for v, m in zip(sync, n_ok)],
                "k_sync_is_bound": bound, "k_below": k_below, "k_half": k_half,
                "bracket": ([k_below * a, k_sync * a] if i and axis == "t_end" else None),
                "product_half": k_half * a if k_half is not None and axis == "t_end" else None,
                "k_sync_raw": onset(kk, [v >= 0.5 for v in sraw]),
                "k_none_max": max(none) if none else None,
                "product": k_sync * a if k_sync is not None and axis == "t_end" else None,
            })
        common = ["--x", "k", "--series", axis, "--fix", f"r={r:g}"]
        out["per_r"].append({
            "r": r, "lines": lines,
            "figure": e.plot(folder, f"{preset}-sync-r{r:g}.png",
                             ["--z", "sync_fraction", *common, "--scale", "linear"]),
            "figure_theta": e.plot(folder, f"{preset}-theta_err-r{r:g}.png",
                                   ["--z", "theta_err", *common]),
        })
    return out


def decay_rates(folder, rs: list[float], ks: list[float]) -> list[dict]:
    """Per r and K: the rate γ at which the median θ_err of the runs falls with t_end (a
    least-squares line through ln θ_err against t_end, over the run lengths where it is still
    above 10⁻¹², clear of round-off), and γ/K."""
    runs_ = rows(folder / "runs.parquet", ["k", "r", "t_end", "theta_err", "status"])
    groups = by([x for x in runs_ if x["status"] == "ok"], "k", "r", "t_end")
    out = []
    for r in rs:
        for k in ks:
            pts = []
            for (kk, rr, t), group in sorted(groups.items()):
                if kk == k and rr == r:
                    med = sorted(g["theta_err"] for g in group)[len(group) // 2]
                    if med > 1e-12:
                        pts.append((t, math.log(med)))
            if len(pts) < 2:
                out.append({"r": r, "k": k, "points": len(pts), "gamma": None,
                            "gamma_over_k": None})
                continue
            mt, my = mean([p[0] for p in pts]), mean([p[1] for p in pts])
            slope = (sum((a - mt) * (b - my) for a, b in pts)
                     / sum((a - mt) ** 2 for a, _ in pts))
            out.append({"r": r, "k": k, "points": len(pts), "gamma": -slope,
                        "gamma_over_k": -slope / k})
    return out


def exp_c(e: Engine) -> dict:
    t = threshold_scan(e, "weak_coupling_t_end", "t_end")
    t["rates"] = decay_rates(e.results / "weak_coupling_t_end", t["rs"], t["ks"])
    good = [x["gamma_over_k"] for x in t["rates"] if x["gamma_over_k"] is not None]
    t["gamma_over_k_min"] = min(good) if good else None
    t["gamma_over_k_max"] = max(good) if good else None
    w = threshold_scan(e, "weak_coupling_window", "window")
    products = [ln["product"] for pr in t["per_r"] for ln in pr["lines"]
                if ln["product"] is not None and not ln["k_sync_is_bound"]]
    out = {"t_end": t, "window": w}
    lines0 = w["per_r"][0]["lines"]
    at01 = [ln["window"] for ln in lines0 if ln["k_sync"] is not None and ln["k_sync"] >= 0.1]
    out["window_for_01"] = at01[0] if at01 else None
    out["product_text"] = (
        "—" if not products else f"{min(products):g}" if min(products) == max(products)
        else f"{min(products):g} to {max(products):g}")
    out["product_min"] = min(products) if products else None
    out["product_max"] = max(products) if products else None
    # The grid's K values are 20/t_end at every t_end, so k_sync·t_end is the top of a
    # bracket: say the brackets, and the interpolated 50 % crossings.
    resolved = [ln for pr in t["per_r"] for ln in pr["lines"] if ln["bracket"]]
    brackets = sorted({(round(ln["bracket"][0], 6), round(ln["bracket"][1], 6))
                       for ln in resolved})
    out["brackets"] = [list(b) for b in brackets]
    out["brackets_text"] = ", ".join(f"({a:g}, {b:g}]" for a, b in brackets) or "—"
    halves = [ln["product_half"] for ln in resolved if ln["product_half"] is not None]
    out["half_min"] = min(halves) if halves else None
    out["half_max"] = max(halves) if halves else None
    # The run length at which K·t_end = const would put the threshold at K = 0.1.
    out["t_end_for_01"] = mean(halves) / 0.1 if halves else None
    # The fit drawn: K = (mean K_½·t_end)/t_end at each t_end, on the sync figures.
    if halves:
        c = mean(halves)
        out["fit_product"] = c
        for pr in t["per_r"]:
            marks = [f"--vline={c / a:.6g}=K·t = {c:.3g}, t = {a:g}" for a in t["values"]
                     if t["ks"][0] <= c / a <= t["ks"][-1]]
            pr["figure"] = e.plot(e.results / "weak_coupling_t_end",
                                  f"weak_coupling_t_end-sync-r{pr['r']:g}.png",
                                  ["--z", "sync_fraction", "--x", "k", "--series", "t_end",
                                   "--fix", f"r={pr['r']:g}", "--scale", "linear", *marks])
    # Which reading puts the weakest synchronizing K at 0.1 or above, at t_end = 500?
    all_raw = [v for pr in t["per_r"] for ln in pr["lines"] for v in ln["sync_raw"]]
    all_raw += [v for pr in w["per_r"] for ln in pr["lines"] for v in ln["sync_raw"]]
    out["raw_sync_max"] = max(all_raw)
    out["raw_runs"] = e.sweep_log["weak_coupling_t_end"]["jobs"] \
        + e.sweep_log["weak_coupling_window"]["jobs"]
    wins = [[ln["k_sync"] for ln in pr["lines"]] for pr in w["per_r"]]
    out["claims"] = {
        "θ_err_raw synchronizes nowhere": out["raw_sync_max"] < 0.5,
        "K·t_end is constant to within a factor 1.5": bool(products)
            and max(products) < 1.5 * min(products),
        "the interpolated K_½·t_end is constant to within a factor 1.5": bool(halves)
            and max(halves) < 1.5 * min(halves),
        "a window of the whole run synchronizes nothing": all(
            ln["k_sync"] is None for pr in w["per_r"] for ln in pr["lines"]
            if ln["window"] == 1.0),
        "the threshold rises with the window": all(
            (a or 9) <= (b or 9) for ks_ in wins for a, b in zip(ks_, ks_[1:])),
    }
    return out


SECTIONS = {
    "fig1": fig1,
    "fig2": fig2,
    "fig3": fig3,
    "spread": spread,
    "fig8a": fig8a,
    "fig8bc": fig8bc,
    "fig4": fig4,
    "fig5_25": fig5_25,
    "fig4_refined": fig4_refined,
    "fig5_100": fig5_100,
    "refine_check": refine_check,
    "refine_line_check": refine_line_check,
    "exp_c": exp_c,
    "fig6": fig6,
    **beyond.SECTIONS,
    **checks.SECTIONS,
}
NAMES = list(SECTIONS)
# The refinement checks: the adaptive and refined presets against the full meshes they refine.
# They cost about half as much again as the rest of the report, so reproduce.py runs them only
# with --checks and otherwise carries their numbers over from the numbers file.
# Each with the sweeps it alone runs, whose provenance rows are carried with it.
CHECKS = {
    "refine_check": ("fig5_k_r_33", "fig5_k_r_33_reseeded", "fig5_k_r_33_adaptive",
                     "fig5_k_r_33_adaptive_delta"),
    "refine_line_check": ("fig4_r_refined_check",),
}
