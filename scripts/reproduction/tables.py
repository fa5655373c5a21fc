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


def runs(n: dict) -> str:
    body = []
    for preset, s in sorted(n["meta"]["sweeps"].items()):
        body.append([f"`{preset}`", f(s["jobs"]), f(s["failed"]), f(s["job_cpu_s"], "int"),
                     f(s["elapsed_s"], "min") if s["elapsed_s"] is not None else "—",
                     f(s["threads"]), f"`{s['commit']}`" if s["commit"] else "—",
                     f(s["kernel"])])
    return table(["preset", "jobs", "failed", "CPU-s (Σ of the jobs' wall_s)",
                  "elapsed, last run (provenance)", "threads",
                  "commit that wrote the final files", "kernel"], body)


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
    body = [[f(p["r"]), f(p["connected_share"], "pct"), f(p["mean"])]
            for p in x["per_r"] if p["r"] in picked]
    return table(["r", f"G0 connected (of {x['realizations']} initial conditions)",
                  "mean λ2(G0)"], body)


def fig3(n: dict) -> str:
    return table(["r", "paper (its IC)", "engine (seed 0, realization 0)",
                  f"engine, {n['fig3']['table'][0]['realizations']} realizations: mean C"],
                 [[f(t["r"]), f(t["paper"]), f(t["real0"]), f(t["mean"])]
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
        ])
    k = f(next(iter(n["fig8a"]["schemes"].values()))["kmax"])
    return table(["scheme", "increment per step", f"θ_err at K = {k}, D = 0.01 / 0.04 / 0.08",
                  "OU estimate", "θ_err(D = 0.08) / θ_err(D = 0.01), measured (OU)",
                  "largest |measured/OU − 1| at K ≥ 1",
                  "polarization at K = 0.1, D = 0.04",
                  f"≈ 10⁻³ as the paper? (geometric mean at K = {k})"], body)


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
    head = ["r", *[f"share synchronized, K = {f(k)}: θ_err / θ_err_raw" for k in ks],
            *[f"θ_err_raw, K = {f(k)}" for k in ks]]
    body = [[f(t["r"]),
             *[f"{f(c['sync'], 'pct')} / {f(c['sync_raw'], 'pct')}" for c in t["by_k"]],
             *[f(c["theta_err_raw"]) for c in t["by_k"]]] for t in x["table"]]
    return table(head, body)


def onsets(key: str, raw: bool):
    def make(n: dict) -> str:
        x = n[key]
        head = ["K", "synchronized (≥ half the runs) at every r from"]
        if raw:
            head.append("the same with θ_err_raw")
        body = []
        for p in x["per_k"][:12]:
            row = [f(p["k"], "g4"), f(p["onset"], "g4") if p["onset"] is not None else "never"]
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
                  "bracketed within", "sync fraction ≥ 0.5 at every r from"],
                 [[f(p["k"]), f"{p['computed']} of {p['points']}", f(p["finest"]), f(p["rc"]),
                   f(p["rc_resolution"]), f(p["onset"]) if p["onset"] is not None else "never"]
                  for p in n["fig4_refined"]["per_k"]])


def fig5_100_onsets(n: dict) -> str:
    return table(["K", "sync fraction ≥ 0.5 at every r from"],
                 [[f(p["k"]), f(p["onset"]) if p["onset"] is not None else "never"]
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
            body = [[f(k), *[f"{f(ln['sync'][i], 'pct')}" for ln in pr["lines"]]]
                    for i, k in enumerate(x["ks"])]
            out.append(f"*r = {f(pr['r'])}: share of runs synchronized (θ_err < θ_T)*\n\n"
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
            head += [f"K × t_end, r = {f(pr['r'])}" for pr in x["per_r"]]
        body = []
        for i, a in enumerate(x["values"]):
            row = [f(a)]
            for pr in x["per_r"]:
                ln = pr["lines"][i]
                row += [k_text(ln["k_sync"], ln["k_sync_is_bound"], x["ks"]),
                        k_text(ln["k_sync_raw"], ln["k_sync_raw"] == x["ks"][0], x["ks"])]
            if axis == "t_end":
                row += [("≤ " if pr["lines"][i]["k_sync_is_bound"] else "")
                        + f(pr["lines"][i]["product"]) for pr in x["per_r"]]
            body.append(row)
        return table(head, body)
    return make


def rates(n: dict) -> str:
    x = n["exp_c"]["t_end"]
    body = [[f(q["r"]), f(q["k"]), str(q["points"]),
             f(q["gamma"]) if q["gamma"] is not None else "—",
             f(q["gamma_over_k"]) if q["gamma_over_k"] is not None else "—"]
            for q in x["rates"]]
    return table(["r", "K", "run lengths above 10⁻¹²", "decay rate γ of the median θ_err",
                  "γ / K"], body)


TABLES = {
    "rates": rates,
    "runs": runs,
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
