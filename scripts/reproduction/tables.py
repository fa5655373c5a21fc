"""The report's tables, each made from the numbers file alone."""

from __future__ import annotations

import math

from .stats import nearest


def f(x, style="g3"):
    from .render import fmt
    return fmt(x, style)


def table(head: list[str], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(row) + " |" for row in body]
    return "\n".join(lines)


def share_ci(share: float | None, ci) -> str:
    """A share with its 95 % interval: "60 % (31–83 %)"; "(filled)" where the point was not
    computed."""
    if share is None:
        return "—"
    if ci is None:
        return f"{f(share, 'pct')} (filled)"
    return f"{f(share, 'pct')} ({100 * ci[0]:.0f}–{100 * ci[1]:.0f} %)"


def runs(n: dict) -> str:
    body = []
    sweeps = n["meta"]["sweeps"]
    for preset, s in sorted(sweeps.items()):
        body.append([f"`{preset}`", f(s["jobs"]), f(s["failed"]), f(s["job_cpu_s"], "int"),
                     f(s["elapsed_s"], "min") if s["elapsed_s"] is not None else "—",
                     f(s["threads"]), f"`{s['commit']}`" if s["commit"] else "—",
                     f(s["kernel"])])
    groups = [("the report", [s for s in sweeps.values() if not s.get("check")]),
              ("the checks (`--checks`)", [s for s in sweeps.values() if s.get("check")])]
    if all(group for _, group in groups):
        groups.append(("in all", list(sweeps.values())))
    for label, group in groups:
        if group:
            body.append(total_row(f"**{label}: {len(group)} sweeps**", group))
    base = n["meta"].get("baseline")
    if base:
        body.append([f"before shared trajectories (`{base['commit']}`, {base['sweeps']} sweeps)",
                     f(base["jobs"]), "", f(base["job_cpu_s"], "int"),
                     f(base["elapsed_s"], "hm"), "", "", ", ".join(base["kernels"])])
    return table(["preset", "jobs", "failed", "CPU-s (Σ of the jobs' wall_s)",
                  "elapsed, last run (provenance)", "threads",
                  "commit that wrote the final files", "kernel"], body)


def total_row(label: str, group: list[dict]) -> list[str]:
    kernels = ", ".join(sorted({s["kernel"] for s in group if s["kernel"]}))
    return [label, f(sum(s["jobs"] for s in group)), f(sum(s["failed"] for s in group)),
            f"**{f(sum(s['job_cpu_s'] for s in group), 'int')}**",
            f(sum(s["elapsed_s"] or 0 for s in group), "hm"), "", "", kernels]


def regeneration(n: dict) -> str:
    """The sentence on the last run that regenerated every section (but the checks): its wall
    time, and whether it started from an empty results/."""
    g = n["meta"].get("regeneration")
    if not g:
        return ""
    found = g["found_finished"] + g["found_started"]
    start = ("from an empty `results/` (every sweep computed in that run)" if not found else
             f"with {len(found)} of its {g['sweeps']} sweeps already there "
             f"({', '.join(f'`{p}`' for p in found)})")
    checks = "with" if g["checks"] else "without"
    return (f"**The last whole regeneration** (`reproduce.py` {checks} `--checks`, sources "
            f"`{g['source_commit']}`, kernel {', '.join(g['kernels'])}, {g['cpu']}) took "
            f"**{f(g['wall_s'], 'hm')}** of wall time, {start}.")


def fig1(n: dict) -> str:
    return table(["N", "disc radius (largest distance from the centroid)", "radius − 1",
                  "mean nearest-neighbour distance"],
                 [[f(r["n"]), f(r["radius"]), f(r["deviation"]), f(r["nn"])]
                  for r in n["fig1"]["rows"]])


def fig2(n: dict) -> str:
    x = n["fig2"]
    body = []
    for t in x["table"]:
        body.append([f(t["r"]), f(t["paper"]), f(t["real0"]),
                     f"{f(t['mean'])} ± {f(t['sd'])} ({f(t['min'])} – {f(t['max'])}; "
                     f"disconnected in {t['disconnected']} of {t['n']})"])
    return table(["r", "paper (one IC)", "engine, realization 0",
                  f"engine, {x['realizations']} realizations: mean ± sd (range)"], body)


def fig2_connected(n: dict) -> str:
    x = n["fig2"]
    rs = [p["r"] for p in x["per_r"]]
    picked = sorted({nearest(rs, r) for r in
                     (1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 2.0, 2.5, 3.0)})
    body = [[f(p["r"]), share_ci(p["connected_share"], (p["connected_lo"], p["connected_hi"])),
             f(p["mean"])]
            for p in x["per_r"] if p["r"] in picked]
    return table(["r", f"G0 connected (of {x['realizations']} initial conditions; 95 % Wilson "
                  "interval)", "mean λ2(G0)"], body)


def fig3(n: dict) -> str:
    return table(["r", "paper (its IC)", "engine (seed 0, realization 0)",
                  f"engine, {n['fig3']['table'][0]['realizations']} realizations: mean C ± s.e."],
                 [[f(t["r"]), f(t["paper"]), f(t["real0"]), f"{f(t['mean'])} ± {f(t['sem'], 'g2')}"]
                  for t in n["fig3"]["table"]])


def spread(n: dict) -> str:
    x = n["spread"]
    return table(["r", *[f"𝒟, K = {f(k)}" for k in x["ks"]]],
                 [[f(t["r"]), *[f(v) for v in t["by_k"]]] for t in x["table"]])


def fig8a(scheme: str):
    def make(n: dict) -> str:
        x = n["fig8a"]["schemes"][scheme]
        return table(["K", *[f"θ_err, D = {f(d)}" for d in x["ds"]]],
                     [[f(t["k"]), *[f(v) for v in t["by_d"]]] for t in x["table"]])
    return make


def fig8a_schemes(n: dict) -> str:
    body = []
    for name, x in n["fig8a"]["schemes"].items():
        kmax = x["ou"][-1]
        body.append([
            f"`{name}`", x["increment"],
            " / ".join(f(c["measured"]) for c in kmax["by_d"]),
            " / ".join(f(c["predicted"]) for c in kmax["by_d"]),
            f"{f(x['ratio'])} ({f(x['ratio_pred'])})",
            f(x["ou_max_deviation"], "pct"),
            f(x["polarization_k01_d004"]),
            f"{'yes' if x['paper_level'] else 'no'} ({f(x['geo_mean'])})",
            # The paper's other words: θ_err "never drops below" 10⁻³.
            f"{'yes' if x['floor_all_min'] >= 1e-3 else 'no'} (lowest {f(x['floor_all_min'])})",
        ])
    k = f(next(iter(n["fig8a"]["schemes"].values()))["kmax"])
    return table(["scheme", "increment per step", f"θ_err at K = {k}, D = 0.01 / 0.04 / 0.08",
                  "OU estimate", "θ_err(D = 0.08) / θ_err(D = 0.01), measured (OU)",
                  "largest |measured/OU − 1| at K ≥ 1",
                  "polarization at K = 0.1, D = 0.04",
                  f"≈ 10⁻³ as an order of magnitude? (geometric mean at K = {k}, within "
                  "half a decade)", "never below 10⁻³, as the paper says? (lowest mean "
                  "θ_err at K ≥ 0.5)"], body)


def fig8bc(n: dict) -> str:
    body = []
    for name, cells in n["fig8bc"]["schemes"].items():
        for c in cells:
            body.append([f"`{name}`", f(c["k"]), f(c["polarization"]), f(c["theta_err"]),
                         f(c["clusters"]), f"{f(c['direction'], 'f0')}° ({c['compass']})",
                         f"{f(c['spread_deg'], 'f1')}°", f(c["within45"], "pct")])
    return table(["scheme", "K", "polarization (window mean)", "θ_err (window mean)",
                  "clusters at t = 500", "mean heading at t = 500 (0° = E)",
                  "circular spread √(−2 ln R)", "headings within ±45° of the mean"], body)


def fig4(n: dict) -> str:
    x = n["fig4"]
    ks = x["ks"]
    head = ["r", *[f"θ_err, K = {f(k)}" for k in ks], *[f"C_a, K = {f(k)}" for k in ks],
            "λ2(G0)"]
    body = [[f(t["r"]), *[f(c["theta_err"]) for c in t["by_k"]],
             *[f(c["clusters"]) for c in t["by_k"]], f(t["lambda2"])] for t in x["table"]]
    return table(head, body)


def fig4_raw(n: dict) -> str:
    x = n["fig4"]
    ks = x["ks"]
    runs = x["table"][0]["by_k"][0]["runs"]
    head = ["r", *[f"share synchronized, K = {f(k)}: θ_err / θ_err_raw (95 % Wilson, of {runs})"
                   for k in ks],
            *[f"θ_err_raw, K = {f(k)}" for k in ks]]
    body = [[f(t["r"]),
             *[f"{share_ci(c['sync'], c['sync_ci'])} / {share_ci(c['sync_raw'], c['sync_raw_ci'])}"
               for c in t["by_k"]],
             *[f(c["theta_err_raw"]) for c in t["by_k"]]] for t in x["table"]]
    return table(head, body)


def sharpness(p: dict) -> list[str]:
    """Two cells: the synchronized share at an onset's r and at the r below it ("the first r
    read" where the onset is the table's first r)."""
    at, below = p.get("at_onset"), p.get("below_onset")
    cells = [f"{share_ci(q['share'], q['ci'])} at r = {f(q['r'], 'g4')}" if q else "—"
             for q in (at, below)]
    if at and not below:
        cells[1] = "— (the onset is the first r read)"
    return cells


def onsets(key: str, raw: bool):
    def make(n: dict) -> str:
        x = n[key]
        head = ["K", "synchronized (≥ half the runs) at every r ≥ 1 from",
                "share synchronized there (95 % interval)", "at the r below"]
        if raw:
            head.append("the onset with θ_err_raw")
        body = []
        for p in x["per_k"][:12]:
            row = [f(p["k"], "g4"), f(p["onset"], "g4") if p["onset"] is not None else "never",
                   *sharpness(p)]
            if raw:
                row.append(f(p["onset_raw"], "g4") if p["onset_raw"] is not None else "never")
            body.append(row)
        return table(head, body)
    return make


def ca(key: str):
    def make(n: dict) -> str:
        x = n[key]
        return table(["r", "C_a, mean over K > 0", "C_a at K = 0"],
                     [[f(c["r"], "g4"), f(c["mean_k_pos"]), f(c["k0"])] for c in x["ca"]])
    return make


def levels(n: dict) -> str:
    x = n["fig5_100"]
    return table(["level", "new points", "jobs"],
                 [[str(lv["level"]), f(lv["points"]), f(lv["jobs"])] for lv in x["per_level"]])


def fig4_refined(n: dict) -> str:
    return table(["K", "points computed", "finest spacing", "r_c (λ2(G0) = 0.1)",
                  "bracketed within", "sync fraction ≥ 0.5 at every r from",
                  "share synchronized there (95 % interval)", "at the computed r below"],
                 [[f(p["k"]), f"{p['computed']} of {p['points']}", f(p["finest"]), f(p["rc"]),
                   f(p["rc_resolution"]), f(p["onset"]) if p["onset"] is not None else "never",
                   *sharpness(p)]
                  for p in n["fig4_refined"]["per_k"]])


def fig5_100_onsets(n: dict) -> str:
    return table(["K", "sync fraction ≥ 0.5 at every r ≥ 1 from",
                  "share synchronized there (95 % interval; a filled node has none)",
                  "at the r below"],
                 [[f(p["k"]), f(p["onset"]) if p["onset"] is not None else "never",
                   *sharpness(p)]
                  for p in n["fig5_100"]["onsets"]])


def fig6(n: dict) -> str:
    x = n["fig6"]
    return table(["r", *[f"C_a at v = {f(v)}" for v in x["vs"]],
                  "rank correlation of C_a with v"],
                 [[f(t["r"]), *[f(v) for v in t["by_v"]],
                   f(t["rho"], "f2") if t["rho"] is not None and not math.isnan(t["rho"])
                   else "— (constant)"] for t in x["table"]])


def scan_sync(key: str, axis: str, label: str):
    def make(n: dict) -> str:
        x = n["exp_c"][key]
        out = []
        for pr in x["per_r"]:
            head = ["K", *[f"{label} = {f(ln[axis])}" for ln in pr["lines"]]]
            body = [[f(k), *[share_ci(ln["sync"][i], ln["sync_ci"][i]) for ln in pr["lines"]]]
                    for i, k in enumerate(x["ks"])]
            runs = x["per_r"][0]["lines"][0]["runs"][0]
            out.append(f"*r = {f(pr['r'])}: share of runs synchronized (θ_err < θ_T) of "
                       f"{runs} per point, with its 95 % Wilson interval*\n\n"
                       + table(head, body))
        return "\n\n".join(out)
    return make


def k_text(k, bound: bool, ks: list) -> str:
    """A threshold in K as the grid resolves it: a value, "≤" the weakest K, or "> " the
    strongest."""
    if k is None:
        return f"> {f(ks[-1])}"
    return f"≤ {f(k)}" if bound else f(k)


def scan_thresholds(key: str, axis: str, label: str):
    def make(n: dict) -> str:
        x = n["exp_c"][key]
        head = [label]
        for pr in x["per_r"]:
            head += [f"weakest K synchronizing, r = {f(pr['r'])}",
                     f"the same with θ_err_raw, r = {f(pr['r'])}"]
        if axis == "t_end":
            head += [f"K_½ × t_end (bracket), r = {f(pr['r'])}" for pr in x["per_r"]]
        body = []
        for i, a in enumerate(x["values"]):
            row = [f(a)]
            for pr in x["per_r"]:
                ln = pr["lines"][i]
                row += [k_text(ln["k_sync"], ln["k_sync_is_bound"], x["ks"]),
                        k_text(ln["k_sync_raw"], ln["k_sync_raw"] == x["ks"][0], x["ks"])]
            if axis == "t_end":
                row += [product_text(pr["lines"][i]) for pr in x["per_r"]]
            body.append(row)
        return table(head, body)
    return make


def product_text(ln: dict) -> str:
    """K·t_end at a threshold: the interpolated 50 % crossing with the grid's bracket, or a
    bound where the grid's weakest K already synchronizes."""
    if ln["bracket"]:
        lo, hi = ln["bracket"]
        return f"{f(ln['product_half'])} ({f(lo)}, {f(hi)}]"
    if ln["product"] is not None:
        return f"≤ {f(ln['product'])}"
    return "—"


def rates(n: dict) -> str:
    x = n["exp_c"]["t_end"]
    body = [[f(q["r"]), f(q["k"]), str(q["points"]),
             f(q["gamma"]) if q["gamma"] is not None else "—",
             f(q["gamma_over_k"]) if q["gamma_over_k"] is not None else "—"]
            for q in x["rates"]]
    return table(["r", "K", "run lengths above 10⁻¹²", "decay rate γ of the median θ_err",
                  "γ / K"], body)


def share_text(x: dict) -> str:
    """A share of runs with its 95 % Wilson interval: "60 % (31–83 %) of 10"."""
    if not x["n"]:
        return "— (no runs)"
    return f"{share_ci(x['share'], (x['lo'], x['hi']))} of {x['n']}"


def fig3_headings(n: dict) -> str:
    x = n["fig3"]["headings"]
    cells = {(c["k"], c["r"]): c for c in x["cells"]}
    head = ["r", *[f"K = {f(k)}: runs of > 1 cluster whose clusters head apart"
                   for k in x["ks"]]]
    body = []
    for r in x["rs"]:
        row = [f(r)]
        for k in x["ks"]:
            c = cells.get((k, r))
            if c is None or not c["multi"]:
                row.append(f"— (one cluster in all {c['runs'] if c else 0})")
            else:
                row.append(f"{c['apart']['k']} of {c['multi']} "
                           f"({100 * c['apart']['lo']:.0f}–{100 * c['apart']['hi']:.0f} %); "
                           f"mean spread {f(c['spread_mean'])}")
        body.append(row)
    return table(head, body)


def noise_kc(n: dict) -> str:
    x = n["noise_criticality"]
    body = []
    for ln in x["em"]:
        body.append([f(ln["d"]), f(ln["dt"]), f(ln["k_half"]), f(ln["kc"]), f(ln["kc_pred"]),
                     f(ln["kc_ratio"], "f2") if ln["kc_ratio"] is not None else "—",
                     f(ln["plateau_theta_err"], "f3") if ln["plateau_points"] else "—",
                     f(ln["plateau_polarization"], "f3") if ln["plateau_points"] else "—",
                     f"{f(ln['theta_err_top'])} ± {f(ln['theta_err_top_sem'], 'g2')} "
                     f"({f(ln['ou_top'])})"])
    return table(["D", "dt", "K where polarization = ½ (interpolated)",
                  f"K_c = that / x½ (x½ = {f(x['x_half'], 'f3')})", "predicted K_c = 2D",
                  "measured / predicted", "θ_err below K_c/2 (mean)",
                  "polarization below K_c/2 (mean)",
                  f"θ_err ± s.e. at K = {f(x['em'][0]['k_top'])} (OU estimate)"], body)


def noise_dt(n: dict) -> str:
    x = n["noise_criticality"]
    body = []
    for name, rows_ in [("euler-maruyama", x["em_dt_ratios"]),
                        *x["drift_dt_ratios"].items()]:
        for r in rows_:
            if r["k"] in (0.05, 0.1, 0.2, 0.3):
                body.append([f"`{name}`", f(r["d"]), f(r["k"]), f(r["ratio"], "f2"),
                             "1" if name == "euler-maruyama" else f(r["sqrt_dt_ratio"], "f2")])
    dt_lo, dt_hi = x["em_dt_ratios"][0]["dt_lo"], x["em_dt_ratios"][0]["dt_hi"]
    return table(["scheme", "D", "K", f"θ_err(dt = {f(dt_hi)}) / θ_err(dt = {f(dt_lo)})",
                  "predicted (1 for white noise; √(dt ratio) for a drift scheme)"], body)


def noise_drift(n: dict) -> str:
    x = n["noise_criticality"]
    body = []
    for name, lines in x["drift"].items():
        for ln in lines:
            body.append([f"`{name}`", f(ln["d"]), f(ln["dt"]), f(ln["kc_pred"]),
                         f(ln["pol_first_positive_k"], "f3"),
                         f"{f(ln['theta_err_top'])} ({f(ln['ou_top'])})"])
    k = x["drift"]["drift-d"][0]["ks"]
    return table(["scheme", "D", "dt", "K_c = 2·D_eff", f"polarization at K = {f(k[1])}",
                  f"θ_err at K = {f(k[-1])} (OU estimate)"], body)


def threshold_products(n: dict) -> str:
    x = n["threshold"]
    body = []
    for nn in x["ns"]:
        for tt in x["theta_ts"]:
            cells = []
            for t in x["t_ends"]:
                ln = next(ln for ln in x["lines"]
                          if ln["n"] == nn and ln["theta_t"] == tt and ln["t_end"] == t)
                if ln["product"] is not None:
                    a, b = ln["bracket"]
                    cells.append(f"{f(ln['product'])} ({f(a)}, {f(b)}]")
                elif ln["k_min_is_bound"]:
                    cells.append(f"≤ {f(ln['k_min'] * t)}")
                else:
                    cells.append(f"> {f(x['ks'][-1] * t)}")
            body.append([f(nn), f(tt), *cells])
    return table(["N", "θ_T", *[f"K_½·t_end (bracket), t_end = {f(t)}" for t in x["t_ends"]]],
                 body)


def threshold_per_n(n: dict) -> str:
    x = n["threshold"]
    body = [[f(p["n"]), f(p["product_mean"]),
             f"{f(p['product_min'])} – {f(p['product_max'])}",
             " / ".join(f(v) for v in p["product_by_theta"]),
             f(p["shift_per_decade"], "f2") if p["shift_per_decade"] is not None else "—"]
            for p in x["per_n"]]
    return table(["N", "K_½·t_end at θ_T = 10⁻⁵ (mean over t_end)", "range over t_end",
                  "mean at θ_T = 10⁻³ / 10⁻⁵ / 10⁻⁷", "shift per decade of θ_T"], body)


def finite_size(n: dict) -> str:
    x = n["finite_size"]
    body = []
    for p in x["per_n"]:
        ca = [p["ca"].get(k) for k in ("r2", "r3", "r4")]
        body.append([f(p["n"]), f(p["l"], "f2"), f(p["rc"], "f3"),
                     f(p["onset"]) if p["onset"] is not None else "never",
                     *[f"{f(c['mean'])} ± {f(c['sem'], 'g2')}" if c else "—" for c in ca],
                     f(p["ca"]["r3"]["per_agent"], "f3") if "r3" in p["ca"] else "—"])
    return table(["N", "L = √N", "r_c: mean λ2(G0) = 0.1", "sync (≥ half the runs) at every "
                  "r from", "C_a ± s.e., r = 2", "r = 3", "r = 4", "C_a / N at r = 3"], body)


def carried(n: dict) -> str:
    """The sentence naming the sections this run carried over from an earlier one, if any."""
    meta = n["meta"]
    names = meta.get("carried", [])
    if not names:
        return ""
    made = meta.get("made_by", {})
    items = ", ".join(f"{name} (`{made.get(name, '?')}`)" for name in names)
    fresh = len(made) - len(names)
    return (f"**Carried over:** this run regenerated {fresh} "
            f"section{'s' if fresh != 1 else ''}; the numbers and figures of {len(names)} come "
            f"unchanged from the earlier run that made them, by the commit named: {items}. "
            "Their sweeps' rows below are that run's.\n\n")


def fig3_headings_k(n: dict) -> str:
    x = n["fig3"]["headings"]
    return table(["K", "runs of > 1 cluster, all r", "of them, clusters heading apart (95 %)"],
                 [[f(p["k"]), f(p["multi"]),
                   f"{p['apart']} ({f(p['share'], 'pct')}; {100 * p['lo']:.0f}–"
                   f"{100 * p['hi']:.0f} %)"] for p in x["per_k"]])


def collisions(n: dict) -> str:
    x = n["collisions"]
    return table(["preset", "runs", "smallest distance between two agents, any state",
                  "runs where two agents met"],
                 [[f"`{p['preset']}`", f(p["runs"]), f(p["min"]), f(p["touching"])]
                  for p in x["per_preset"]]
                 + [["by N: " + ", ".join(f"{f(b['n'])}: {f(b['min'])}" for b in x["by_n"]),
                     "", "", ""],
                    ["by dt: " + ", ".join(f"{f(b['dt'])}: {f(b['min'])}" for b in x["by_dt"]),
                     "", "", ""]])


def ca_k_rows(n: dict) -> tuple[list, str]:
    """C_a for the two K of Fig. 4 at each tabulated r, with their ratio, and the verdict on
    "C_a is independent of K" that the ratios give (within a factor 1.25 everywhere)."""
    x = n["fig4"]
    body, worst = [], (1.0, None)
    for t in x["table"]:
        a, b = (c["clusters"] for c in t["by_k"][:2])
        ratio = max(a, b) / min(a, b) if min(a, b) > 0 else None
        if ratio is not None and ratio > worst[0]:
            worst = (ratio, t["r"])
        body.append([f(t["r"]), f(a), f(b), f(ratio, "f2") if ratio else "—"])
    close = []
    for t, row in zip(x["table"], body):
        close.append((t["r"], row[-1] != "—" and float(row[-1]) <= 1.25))
    from_r = None
    for r, ok in reversed(close):
        if not ok:
            break
        from_r = r
    verdict = ("agrees" if worst[0] <= 1.25 else
               f"**disagrees**: the two K differ by up to a factor {f(worst[0], 'f2')} (at "
               f"r = {f(worst[1])}), and agree to within 1.25 only from r = {f(from_r)}")
    return body, verdict


def ca_k(n: dict) -> str:
    body, verdict = ca_k_rows(n)
    ks = n["fig4"]["ks"]
    return (table(["r", f"C_a, K = {f(ks[0])}", f"C_a, K = {f(ks[1])}", "larger / smaller"],
                  body) + f"\n\nThe paper: C_a is independent of K. Verdict: {verdict}.")


def ca_k_verdict(n: dict) -> str:
    return ca_k_rows(n)[1]


def noise_mean_field(n: dict) -> str:
    """Measured polarization against the N → ∞ mean field at a few K (dt = 0.01)."""
    x = n["noise_criticality"]
    lines = [ln for ln in x["em"] if abs(ln["dt"] - 0.01) < 1e-12]
    ks = [k for k in (0.02, 0.05, 0.1, 0.15, 0.2, 0.3) if k in lines[0]["ks"]]
    body = []
    for ln in lines:
        cells = []
        for k in ks:
            i = ln["ks"].index(k)
            cells.append(f"{f(ln['polarization'][i], 'f3')} ({f(ln['mean_field'][i], 'f3')})")
        body.append([f(ln["d"]), *cells])
    return table(["D", *[f"polarization at K = {f(k)} (mean field)" for k in ks]], body)


def fig3_headings_shares(n: dict) -> str:
    """The share of multi-cluster runs heading apart at each K, as one phrase."""
    x = n["fig3"]["headings"]["per_k"]
    return ("of such runs, " + ", ".join(f(p["share"], "pct") for p in x) + " for K = "
            + ", ".join(f(p["k"]) for p in x))


def fig5_100_mean_vs_majority(n: dict) -> str:
    """Why the onset table and Fig. 5a's θ_T contour part: the nodes where most runs
    synchronize and the rest lift the mean above θ_T (empty for numbers made before these
    keys)."""
    x = n["fig5_100"]
    if "majority_but_mean_above" not in x:
        return ""
    k2 = x["onsets"][-1]
    return (
        "The onset reads the sync fraction, the share of runs with θ_err < θ_T; Fig. 5a draws "
        "the mean θ_err, and its white contour is where that mean crosses θ_T. The two part "
        "where a majority of runs synchronizes and the others, far above θ_T, lift the mean "
        f"over it: at {f(x['majority_but_mean_above'])} of the {f(x['points'])} nodes "
        f"({f(x['majority_but_mean_above_computed'])} of the {f(x['computed'])} computed ones). "
        f"So the row K = {f(k2['k'])} reads r = {f(k2['onset'], 'g4')} while Fig. 5a's "
        "contours close around the band just above it: there the sync fraction map below "
        "shows a majority, and the mean does not reach θ_T.")


def fig5_100_unsettled(n: dict) -> str:
    """Where Fig. 5 had not settled at t_end (empty for numbers made before these keys)."""
    x = n["fig5_100"].get("unsettled")
    if x is None:
        return ""
    figure = f"\n\n![θ_err trend, 100 × 100](figures/{n['fig5_100']['figures']['unsettled']})"
    head = (f"**Is t = 500 long enough?** The map below draws `theta_err_trend`, θ_err's last "
            "sample of the window over its first (MODEL.md §3.4), capped at 1 (a run whose "
            "clusters change inside the window has θ_err jump, with trends up to 10¹⁰). At "
            f"{f(x['falling'])} of the {f(x['computed'])} computed points θ_err at least halved "
            f"within the window (trend ≤ {f(x['trend_max'])}): still falling at t_end.")
    if not x["above_threshold"]:
        return (head + " None of them is above θ_T, so a longer run would move no point across "
                "it." + figure)
    (k0, k1), (r0, r1) = x["k_range"], x["r_range"]
    return (head + f" {f(x['above_threshold'])} of them are still above θ_T, at K = {f(k0)} … "
            f"{f(k1)} and r = {f(r0)} … {f(r1)}: there a longer run could move the point across "
            "the threshold and the diagram's boundary with it." + figure)


TABLES = {
    "fig5_100_mean_vs_majority": fig5_100_mean_vs_majority,
    "fig5_100_unsettled": fig5_100_unsettled,
    "rates": rates,
    "carried": carried,
    "collisions": collisions,
    "ca_k": ca_k,
    "ca_k_verdict": ca_k_verdict,
    "fig3_headings": fig3_headings,
    "fig3_headings_k": fig3_headings_k,
    "fig3_headings_shares": fig3_headings_shares,
    "noise_kc": noise_kc,
    "noise_mean_field": noise_mean_field,
    "noise_dt": noise_dt,
    "noise_drift": noise_drift,
    "threshold_products": threshold_products,
    "threshold_per_n": threshold_per_n,
    "finite_size": finite_size,
    "runs": runs,
    "regeneration": regeneration,
    "fig1": fig1,
    "fig2": fig2,
    "fig2_connected": fig2_connected,
    "fig3": fig3,
    "spread": spread,
    "fig8a": fig8a("euler-maruyama"),
    "fig8a_drift_d": fig8a("drift-d"),
    "fig8a_drift_sqrt2d": fig8a("drift-sqrt2d"),
    "fig8a_schemes": fig8a_schemes,
    "fig8bc": fig8bc,
    "fig4": fig4,
    "fig4_raw": fig4_raw,
    "fig5_25_onsets": onsets("fig5_25", True),
    "fig5_25_ca": ca("fig5_25"),
    "fig5_100_levels": levels,
    "fig5_100_onsets": fig5_100_onsets,
    "fig4_refined": fig4_refined,
    "fig5_100_ca": ca("fig5_100"),
    "fig6": fig6,
    "t_end_sync": scan_sync("t_end", "t_end", "t_end"),
    "t_end_thresholds": scan_thresholds("t_end", "t_end", "t_end"),
    "window_sync": scan_sync("window", "window", "window"),
    "window_thresholds": scan_thresholds("window", "window", "window"),
}
