"""The three experiments beyond the paper, one function each (as sections.py does for the
paper's figures): each runs its presets, draws its figures and returns its numbers, with the
prediction it tests and whether the runs confirm it."""

from __future__ import annotations

import math

from .engine import Engine, rows
from .stats import (D_EFF, by, first_crossing, half_polarization_x, log_half_crossing, mean,
                    mean_field_polarization, nearest, onset, ou_theta_err, share)

THETA_T = 1e-5
THETA_TS = (1e-3, 1e-5, 1e-7)
N_AGENTS = 100


# -- (d) Noise criticality ------------------------------------------------------------------

def critical_line(pts: list[dict], d_eff: float) -> dict:
    """One (scheme, D, dt) line against K: where the polarization crosses 1/2, the K_c that
    gives in mean field (K_½ = x½·K_c), the disordered plateau below K_c, and θ_err against
    its OU estimate at the strongest K."""
    pts = sorted(pts, key=lambda x: x["k"])
    ks = [x["k"] for x in pts]
    pol = [x["polarization_mean"] for x in pts]
    k_half = first_crossing(ks, pol, 0.5)
    kc_pred = 2 * d_eff
    plateau = [x for x in pts if x["k"] < 0.5 * kc_pred]
    top = pts[-1]
    ou = ou_theta_err(d_eff, top["k"], N_AGENTS) if top["k"] > 0 else None
    return {
        "ks": ks, "polarization": pol, "theta_err": [x["theta_err_mean"] for x in pts],
        "mean_field": [mean_field_polarization(k, d_eff) for k in ks],
        "k_half": k_half,
        "kc": k_half / half_polarization_x() if k_half is not None else None,
        "kc_pred": kc_pred,
        "kc_ratio": (k_half / half_polarization_x() / kc_pred
                     if k_half is not None and kc_pred > 0 else None),
        "plateau_points": len(plateau),
        "plateau_theta_err": mean([x["theta_err_mean"] for x in plateau]) if plateau else None,
        "plateau_polarization": (mean([x["polarization_mean"] for x in plateau])
                                 if plateau else None),
        "k_top": top["k"], "theta_err_top": top["theta_err_mean"],
        "theta_err_top_sem": top["theta_err_sem"], "ou_top": ou,
        "ou_top_ratio": top["theta_err_mean"] / ou if ou else None,
        "pol_first_positive_k": next((x["polarization_mean"] for x in pts if x["k"] > 0), None),
    }


def criticality_lines(folder, scheme_col: bool) -> dict:
    cols = ["dt", "noise", "k", "theta_err_mean", "theta_err_sem", "polarization_mean",
            "polarization_sem"] + (["noise_scheme"] if scheme_col else [])
    s = rows(folder / "summary.parquet", cols)
    out: dict = {}
    for key, pts in sorted(by(s, *(["noise_scheme"] if scheme_col else []), "noise",
                                   "dt").items()):
        scheme = key[0] if scheme_col else "euler-maruyama"
        d, dt = key[-2], key[-1]
        line = critical_line(pts, D_EFF[scheme](d, dt))
        line.update({"scheme": scheme, "d": d, "dt": dt})
        out.setdefault(scheme, []).append(line)
    return out


def dt_ratios(lines: list[dict]) -> list[dict]:
    """Per D and K: θ_err at the largest dt over θ_err at the smallest (1 if θ_err does not
    depend on dt; √(dt ratio) if it goes as √dt)."""
    out = []
    for d in sorted({ln["d"] for ln in lines}):
        by_dt = sorted((ln for ln in lines if ln["d"] == d), key=lambda ln: ln["dt"])
        lo, hi = by_dt[0], by_dt[-1]
        for i, k in enumerate(lo["ks"]):
            if k <= 0 or k not in hi["ks"]:
                continue
            j = hi["ks"].index(k)
            out.append({"d": d, "k": k, "dt_lo": lo["dt"], "dt_hi": hi["dt"],
                        "ratio": hi["theta_err"][j] / lo["theta_err"][i],
                        "sqrt_dt_ratio": math.sqrt(hi["dt"] / lo["dt"])})
    return out


def noise_criticality(e: Engine) -> dict:
    em = criticality_lines(e.sweep("noise_criticality"), False)["euler-maruyama"]
    drift = criticality_lines(e.sweep("noise_criticality_drift"), True)
    em_ratios = dt_ratios(em)
    # The √(D/K) law is the OU estimate's large-K limit: checked where K ≥ 3 K_c.
    far = [ln for ln in em if ln["k_top"] >= 3 * ln["kc_pred"]]
    kc_ratios = [ln["kc_ratio"] for ln in em if ln["kc_ratio"] is not None]
    by_d = {}
    for ln in em:
        by_d.setdefault(ln["d"], []).append(ln["kc"])
    kc_dt_spread = max(((max(v) - min(v)) / mean(v) for v in by_d.values() if None not in v),
                       default=None)
    drift_ratios = {name: dt_ratios(lines) for name, lines in drift.items()}
    drift_pol = min(p for lines in drift.values() for ln in lines
                    for k, p in zip(ln["ks"], ln["polarization"]) if k > 0)
    # Where no line crosses ½ (a reduced run), the K_c claims are left unmet.
    kc_ok = bool(kc_ratios) and kc_dt_spread is not None
    # The √dt law is the relaxed flock's; at K = 0.05 (K·t_end = 25) the runs still relax, so
    # the law is checked from K = 0.1 (the table shows K = 0.05 too).
    drift_dev = max(abs(r["ratio"] / r["sqrt_dt_ratio"] - 1)
                    for rs in drift_ratios.values() for r in rs if r["k"] >= 0.1)
    em_dev = max((abs(r["ratio"] - 1) for r in em_ratios if r["k"] >= 0.2), default=None)
    plateau = [ln for ln in em if ln["plateau_points"]]
    # Which scheme could give both of the paper's Fig. 8 observations? Disorder at K = 0.1
    # needs K_c = 2·D_eff ≥ 0.1; a floor θ_err ≥ 10⁻³ at K = 2 needs, by the OU estimate,
    # D_eff ≥ K·(10⁻³·√π/2·N/(N − 1))². The two bounds on one D_eff:
    d_eff_disorder = 0.1 / 2
    d_eff_floor = 2.0 * (1e-3 * math.sqrt(math.pi) / 2 * N_AGENTS / (N_AGENTS - 1)) ** 2
    d_eff_paper = {name: D_EFF[name](0.04, 0.01) for name in D_EFF}
    out = {
        "em": em, "drift": drift, "em_dt_ratios": em_ratios, "drift_dt_ratios": drift_ratios,
        "x_half": half_polarization_x(),
        "kc_ratio_min": min(kc_ratios, default=None),
        "kc_ratio_max": max(kc_ratios, default=None),
        "kc_dt_spread": kc_dt_spread,
        "em_dt_deviation": em_dev, "drift_sqrt_dt_deviation": drift_dev,
        "drift_ratio_weakest": max((r["ratio"] for rs in drift_ratios.values() for r in rs
                                    if 0 < r["k"] < 0.1), default=None),
        "excess_gap_max": max((abs(r["ratio"] - q["ratio"] / q["sqrt_dt_ratio"])
                               for r in em_ratios if r["k"] >= 0.1
                               for rs in drift_ratios.values() for q in rs
                               if (q["d"], q["k"]) == (r["d"], r["k"])), default=None),
        # The stationary variance of x ← (1 − K dt)·x + noise is off by K·dt/2 at most.
        "relaxation_bias": max(ln["k_top"] * ln["dt"] / 2 for ln in em),
        # What is left of each scheme's dt ratio once its noise law is divided out, at K ≥ 0.1:
        # a factor common to the schemes would come from the rest of the step, not the noise.
        "em_excess_min": min((r["ratio"] for r in em_ratios if r["k"] >= 0.1), default=None),
        "em_excess_max": max((r["ratio"] for r in em_ratios if r["k"] >= 0.1), default=None),
        "drift_excess_min": min((r["ratio"] / r["sqrt_dt_ratio"] for rs in
                                 drift_ratios.values() for r in rs if r["k"] >= 0.1),
                                default=None),
        "drift_excess_max": max((r["ratio"] / r["sqrt_dt_ratio"] for rs in
                                 drift_ratios.values() for r in rs if r["k"] >= 0.1),
                                default=None),
        "drift_polarization_min": drift_pol,
        "drift_kc_max": max(ln["kc_pred"] for lines in drift.values() for ln in lines),
        "plateau_theta_err_min": min((ln["plateau_theta_err"] for ln in plateau), default=None),
        "plateau_theta_err_max": max((ln["plateau_theta_err"] for ln in plateau), default=None),
        "plateau_polarization_max": max((ln["plateau_polarization"] for ln in plateau),
                                        default=None),
        "uniform_theta_err": math.pi / 2 * (N_AGENTS - 1) / N_AGENTS,
        "uniform_polarization": math.sqrt(math.pi / (4 * N_AGENTS)),
        "ou_far": [{"d": ln["d"], "dt": ln["dt"], "k": ln["k_top"], "ratio": ln["ou_top_ratio"]}
                   for ln in far],
        "d_eff_disorder": d_eff_disorder, "d_eff_floor": d_eff_floor,
        "d_eff_gap": d_eff_disorder / d_eff_floor,
        "d_eff_paper": d_eff_paper,
        "kc_paper": {name: 2 * v for name, v in d_eff_paper.items()},
        "figures": {"by_d": [
            e.plot(e.results / "noise_criticality", f"noise-criticality-d{d:g}.png",
                   ["--z", "polarization", "--x", "k", "--series", "dt", "--fix",
                    f"noise={d:g}", "--right", "theta_err", "--scale", "linear",
                    f"--vline={2 * d:g}=K_c = 2D"])
            for d in sorted({ln["d"] for ln in em})]},
    }
    out["figures"]["drift"] = e.plot(
        e.results / "noise_criticality_drift", "noise-criticality-drift-d.png",
        ["--z", "theta_err", "--x", "k", "--series", "dt", "--fix", "noise_scheme=drift-d",
         "--fix", "noise=0.04", "--right", "none", "--theory", "ou"])
    out["claims"] = {
        "K_c is 2D to within 25 % for every D and dt (Euler–Maruyama)":
            kc_ok and 0.75 <= out["kc_ratio_min"] and out["kc_ratio_max"] <= 1.25,
        "K_c does not depend on dt to within 20 % (Euler–Maruyama)":
            kc_ok and kc_dt_spread <= 0.2,
        "below K_c/2 the flock is disordered (polarization < 0.3)":
            bool(plateau) and out["plateau_polarization_max"] < 0.3,
        "Euler–Maruyama's θ_err at K ≥ 0.2 does not depend on dt to within 15 %":
            em_dev is not None and em_dev <= 0.15,
        "the drift schemes are aligned at every K > 0 (polarization > 0.9)": drift_pol > 0.9,
        "the drift schemes' θ_err goes as √dt to within 15 % at K ≥ 0.1": drift_dev <= 0.15,
    }
    out["verdict"] = verdict(out["claims"])
    return out


def verdict(claims: dict) -> str:
    """A prediction's verdict from the claims that test it."""
    held = sum(claims.values())
    if held == len(claims):
        return "prediction confirmed"
    if held == 0:
        return "prediction refuted"
    return f"prediction confirmed in {held} of {len(claims)} points (the others are listed at the top)"


# -- (e) What the threshold depends on --------------------------------------------------------

def threshold_line(ks: list[float], groups: dict, key: tuple, theta_t: float,
                   t_end: float) -> dict:
    shares = [share([g["theta_err"] < theta_t for g in groups[key + (k,)]
                     if g["status"] == "ok"]) for k in ks]
    sync = [s["share"] for s in shares]
    k_min = onset(ks, [v >= 0.5 for v in sync])
    i = ks.index(k_min) if k_min is not None else None
    below = ks[i - 1] if i else None
    # The 50 % crossing interpolated in ln K between the two grid values that bracket it.
    k_half = log_half_crossing(ks, sync, i) if i else None
    return {"theta_t": theta_t, "t_end": t_end, "sync": sync, "k_min": k_min,
            "k_below": below, "k_min_is_bound": i == 0, "k_half": k_half,
            "product": k_half * t_end if k_half is not None else None,
            "bracket": [below * t_end, k_min * t_end] if i else None}


def threshold(e: Engine) -> dict:
    folder = e.sweep("threshold")
    runs_ = rows(folder / "runs.parquet", ["n", "t_end", "k", "theta_err", "synchronized",
                                           "status"])
    ok = [r for r in runs_ if r["status"] == "ok"]
    # θ_T re-read from the stored θ_err: exact where `synchronized` is θ_err < θ_T itself,
    # which this checks at the engine's θ_T for every run.
    reread_mismatch = sum((r["theta_err"] < THETA_T) != r["synchronized"] for r in ok)
    floor = min(r["theta_err"] for r in ok if r["theta_err"] > 0)
    groups = by(runs_, "n", "t_end", "k")
    ns = sorted({r["n"] for r in runs_})
    t_ends = sorted({round(r["t_end"], 9) for r in runs_})
    ks = sorted({round(r["k"], 9) for r in runs_})
    lines = [threshold_line(ks, groups, (n, t), tt, t) | {"n": n}
             for n in ns for tt in THETA_TS for t in t_ends]

    def products(n=None, tt=THETA_T):
        return [ln["product"] for ln in lines if ln["theta_t"] == tt
                and (n is None or ln["n"] == n) and ln["product"] is not None]

    per_n = []
    for n in ns:
        at = {tt: products(n, tt) for tt in THETA_TS}
        means = {tt: mean(v) if v else None for tt, v in at.items()}
        shift = ((means[1e-7] - means[1e-3]) / 4
                 if means[1e-7] is not None and means[1e-3] is not None else None)
        per_n.append({"n": n, "product_mean": means[THETA_T],
                      "product_min": min(at[THETA_T], default=None),
                      "product_max": max(at[THETA_T], default=None),
                      "product_by_theta": [means[tt] for tt in THETA_TS],
                      "shift_per_decade": shift})
    p100 = next(p for p in per_n if p["n"] == 100)
    p_lo, p_hi = per_n[0], per_n[-1]
    shifts = [p["shift_per_decade"] for p in per_n if p["shift_per_decade"] is not None]
    common = ["--x", "k", "--series", "t_end", "--scale", "linear", "--right", "none"]
    out = {
        "ns": ns, "t_ends": t_ends, "ks": ks, "theta_ts": list(THETA_TS), "lines": lines,
        "per_n": per_n, "runs": len(ok), "reread_mismatch": reread_mismatch,
        "theta_err_floor": floor,
        "product_100": p100["product_mean"], "shift_min": min(shifts, default=None),
        "shift_max": max(shifts, default=None), "ln10": math.log(10),
        "slowdown": (p_hi["product_mean"] / p_lo["product_mean"]
                     if p_hi["product_mean"] and p_lo["product_mean"] else None),
        "n_lo": p_lo["n"], "n_hi": p_hi["n"],
        # Each N's figure with the fit drawn: K = (its mean K_½·t_end)/t_end at each t_end.
        "figures": {f"n{p['n']}": e.plot(folder, f"threshold-sync-n{p['n']}.png",
                                         ["--z", "sync_fraction", *common, "--fix",
                                          f"n={p['n']}", *fit_lines(p["product_mean"], t_ends)])
                    for p in per_n},
    }
    out["claims"] = {
        "θ_T re-read from θ_err gives the engine's `synchronized` for every run":
            reread_mismatch == 0,
        "K_½·t_end is 18 ± 3 at θ_T = 10⁻⁵ for N = 100": p100["product_mean"] is not None
            and abs(p100["product_mean"] - 18) <= 3,
        "each decade of θ_T moves K_½·t_end by 2.3 ± 0.7": bool(shifts)
            and all(abs(s - math.log(10)) <= 0.7 for s in shifts),
        "the largest N needs a larger K·t_end than the smallest": bool(out["slowdown"])
            and out["slowdown"] > 1,
    }
    out["verdict"] = verdict(out["claims"])
    return out


def fit_lines(product: float | None, t_ends: list[float]) -> list[str]:
    """`--vline` flags at K = product/t_end for each t_end (none without a product)."""
    if product is None:
        return []
    return [f"--vline={product / t:.6g}=K·t = {product:.3g}" if i == 0 else
            f"--vline={product / t:.6g}" for i, t in enumerate(t_ends)]


# -- (f) Finite size --------------------------------------------------------------------------

def finite_size(e: Engine) -> dict:
    g0 = rows(e.sweep("finite_size_g0") / "summary.parquet",
              ["n", "r", "lambda2_g0_mean", "lambda2_g0_sem", "realizations"])
    runs_ = rows(e.sweep("finite_size") / "runs.parquet",
                 ["n", "r", "theta_err", "clusters", "status"])
    s = rows(e.results / "finite_size" / "summary.parquet",
             ["n", "r", "clusters_mean", "clusters_sem", "sync_fraction", "theta_err_mean"])
    ns = sorted({x["n"] for x in g0})
    per_n = []
    for n in ns:
        line = sorted((x for x in g0 if x["n"] == n), key=lambda x: x["r"])
        rs = [x["r"] for x in line]
        rc = first_crossing(rs, [x["lambda2_g0_mean"] for x in line], 0.1)
        pts = sorted((x for x in s if x["n"] == n), key=lambda x: x["r"])
        groups = by([r for r in runs_ if r["n"] == n and r["status"] == "ok"], "r")
        sync = [share([g["theta_err"] < THETA_T for g in groups[(round(p["r"], 9),)]])
                for p in pts]
        prs = [p["r"] for p in pts]
        on = onset(prs, [v["share"] >= 0.5 for v in sync])
        ca = {f"r{r:g}": {"r": nearest(prs, r), "mean": p["clusters_mean"],
                          "sem": p["clusters_sem"], "per_agent": p["clusters_mean"] / n}
              for r in (2.0, 3.0, 4.0) for p in pts if p["r"] == nearest(prs, r)}
        per_n.append({"n": n, "l": math.sqrt(n), "rc": rc, "onset": on, "rs": prs,
                      "sync": sync, "ca": ca,
                      "realizations_g0": line[0]["realizations"]})
    rcs = [p["rc"] for p in per_n if p["rc"] is not None]
    onsets = [p["onset"] for p in per_n if p["onset"] is not None]
    big = [p["onset"] for p in per_n if p["n"] >= 100 and p["onset"] is not None]
    rs_sync = per_n[0]["rs"]
    step = rs_sync[1] - rs_sync[0] if len(rs_sync) > 1 else 0.0
    per_agent = [p["ca"]["r3"]["per_agent"] for p in per_n if "r3" in p["ca"]]
    out = {
        "ns": ns, "per_n": per_n, "rc_min": min(rcs), "rc_max": max(rcs),
        "onset_min": min(onsets, default=None), "onset_max": max(onsets, default=None),
        "ca_per_agent_min": min(per_agent), "ca_per_agent_max": max(per_agent),
        "figures": {
            "lambda2": e.plot(e.results / "finite_size_g0", "finite-size-lambda2.png",
                              ["--z", "lambda2_g0", "--x", "r", "--series", "n", "--right",
                               "none", "--scale", "log", "--hline", "0.1=λ₂ = 0.1"]),
            "sync": e.plot(e.results / "finite_size", "finite-size-sync.png",
                           ["--z", "sync_fraction", "--x", "r", "--series", "n", "--right",
                            "none", "--scale", "linear"]),
            "clusters": e.plot(e.results / "finite_size", "finite-size-clusters.png",
                               ["--z", "clusters", "--x", "r", "--series", "n", "--right",
                                "none", "--scale", "log"]),
        },
    }
    out["claims"] = {
        "r_c (λ2(G0) = 0.1) grows with N": len(rcs) == len(ns)
            and all(a < b for a, b in zip(rcs, rcs[1:])),
        # The onset of N = 50 is left out: at r ≈ 1 most of its agents are alone, and a
        # singleton's θ_err is 0 (MODEL.md §3.4), so its small-r runs count as synchronized.
        "the sync onset at K = 0.2 is the same for N ≥ 100 to within one grid step": len(big)
            == len([p for p in per_n if p["n"] >= 100]) and max(big) - min(big) <= step + 1e-9,
        "C_a/N at r = 3 is constant to within a factor 2 across N": bool(per_agent)
            and max(per_agent) <= 2 * min(per_agent),
    }
    out["verdict"] = verdict(out["claims"])
    grows = out["claims"]["r_c (λ2(G0) = 0.1) grows with N"]
    fixed = out["claims"]["the sync onset at K = 0.2 is the same for N ≥ 100 to within one "
                          "grid step"]
    out["onset_big_min"] = min(big, default=None)
    out["onset_big_max"] = max(big, default=None)
    out["onset_big_text"] = ("—" if not big else f"{min(big):g}" if min(big) == max(big)
                             else f"{min(big):g} … {max(big):g}")
    out["rc_answer"] = (
        "Both, and they part: the synchronization onset is the model's (the same for N = 100 "
        "… 1000), the criterion λ2(G0) = 0.1 is N = 100's (it moves with N)" if grows and fixed
        else "The criterion λ2(G0) = 0.1 is N = 100's (it moves with N), and so is the onset"
        if grows else "Neither settles it: λ2(G0) = 0.1 does not move steadily with N")
    return out


SECTIONS = {"noise_criticality": noise_criticality, "threshold": threshold,
            "finite_size": finite_size}
