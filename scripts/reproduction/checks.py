"""Checks of the paper's claims that no figure of its shows: collision avoidance (eq. 5)."""

from __future__ import annotations

from .engine import Engine, rows

# The sweeps whose every run enters the collision check: noiseless and noisy, N = 50 … 1000,
# dt = 0.005 … 0.02, K = 0 … 5.
COLLISION_PRESETS = ("fig3_headings", "noise_criticality", "threshold", "finite_size")


def collisions(e: Engine) -> dict:
    """Eq. 5, |x_j − x_i| > 0 at all times: the smallest distance between two agents within r
    of each other over every state of every run (`min_distance`, MODEL.md §3.8), per preset
    and per value of N and dt."""
    per_preset, by_n, by_dt = [], {}, {}
    for preset in COLLISION_PRESETS:
        runs_ = [r for r in rows(e.sweep(preset) / "runs.parquet",
                                 ["n", "dt", "min_distance", "status"])
                 if r["status"] == "ok" and r["min_distance"] is not None]
        dists = [r["min_distance"] for r in runs_]
        per_preset.append({"preset": preset, "runs": len(runs_), "min": min(dists),
                           "touching": sum(d <= 0 for d in dists)})
        for r in runs_:
            by_n[r["n"]] = min(by_n.get(r["n"], r["min_distance"]), r["min_distance"])
            by_dt[r["dt"]] = min(by_dt.get(r["dt"], r["min_distance"]), r["min_distance"])
    runs_total = sum(p["runs"] for p in per_preset)
    smallest = min(p["min"] for p in per_preset)
    touching = sum(p["touching"] for p in per_preset)
    return {
        "per_preset": per_preset, "runs": runs_total, "min": smallest, "touching": touching,
        "by_n": [{"n": n, "min": v} for n, v in sorted(by_n.items())],
        "by_dt": [{"dt": d, "min": v} for d, v in sorted(by_dt.items())],
        "verdict": "agrees" if touching == 0 else "disagrees",
        "claims": {"no two agents ever met in any run": touching == 0},
    }


SECTIONS = {"collisions": collisions}
