"""The refinement checked against the full mesh (issue 25's measures): a refined sweep's
mesh.parquet against the full sweep of the same mesh, and the full sweep against itself with
another seed (the noise floor the refinement is held to)."""

from __future__ import annotations

import bisect
from pathlib import Path

from .engine import parquet


SYNC = "sync_fraction"
CA = "clusters_mean"


def _by_point(path: Path, columns: list[str]) -> dict:
    """Rows of a per-point file keyed by (k, r), rounded so that equal grid values match."""
    t = parquet().read_table(path, columns=["k", "r", *columns]).to_pylist()
    return {(round(x["k"], 9), round(x["r"], 9)): x for x in t}


def same_runs(adaptive: Path, full: Path) -> dict:
    """Whether every job the refined sweep computed equals the full sweep's job of the same
    key, in every column but wall_s."""
    a = parquet().read_table(adaptive / "runs.parquet")
    f = parquet().read_table(full / "runs.parquet")
    cols = [c for c in a.column_names if c != "wall_s"]
    fk = {k: i for i, k in enumerate(f.column("job_key").to_pylist())}
    arows, frows = a.select(cols).to_pylist(), f.select(cols).to_pylist()
    missing = sum(r["job_key"] not in fk for r in arows)
    differing = sum(1 for r in arows if r["job_key"] in fk and frows[fk[r["job_key"]]] != r)
    return {"jobs": len(arows), "missing": missing, "differing": differing,
            "equal": missing == 0 and differing == 0}


def mean_abs(a: dict, b: dict, col: str) -> float:
    diffs = [abs(a[p][col] - b[p][col]) for p in b
             if a[p][col] is not None and b[p][col] is not None]
    return sum(diffs) / len(diffs)


def compare(full: Path, reseeded: Path, adaptive: Path) -> dict:
    """The measures: computed jobs equal to the full sweep's; classification where the full
    sweep's realizations all agree; mean absolute differences of the sync fraction and C_a
    against the two full sweeps' own; C_a within max(0.5, 5 %)."""
    f = _by_point(full / "summary.parquet", [SYNC, CA])
    g = _by_point(reseeded / "summary.parquet", [SYNC, CA])
    m = _by_point(adaptive / "mesh.parquet", [SYNC, CA, "computed"])
    assert f.keys() == g.keys() == m.keys(), "the three folders hold the same mesh"
    certain = [p for p in f if f[p][SYNC] in (0.0, 1.0)]
    same_class = sum((m[p][SYNC] >= 0.5) == (f[p][SYNC] == 1.0) for p in certain)
    within = sum(abs(m[p][CA] - f[p][CA]) <= max(0.5, 0.05 * abs(f[p][CA])) for p in f)
    computed = sum(bool(m[p]["computed"]) for p in m)
    out = {
        "points": len(f),
        "computed": computed,
        "computed_share": computed / len(f),
        "runs": same_runs(adaptive, full),
        "certain_points": len(certain),
        "certain_same": same_class,
        "certain_share": same_class / len(certain) if certain else None,
        "sync_err": mean_abs(m, f, SYNC),
        "sync_floor": mean_abs(g, f, SYNC),
        "ca_err": mean_abs(m, f, CA),
        "ca_floor": mean_abs(g, f, CA),
        "ca_within": within,
        "ca_within_share": within / len(f),
    }
    out["claims"] = {
        "every computed job equals the full sweep's": out["runs"]["equal"],
        "≥ 99.5 % of the points whose realizations all agree classified the same":
            out["certain_share"] is not None and out["certain_share"] >= 0.995,
        "mean |sync fraction − full| ≤ the two full meshes' own":
            out["sync_err"] <= out["sync_floor"],
        "mean |C_a − full| ≤ the two full meshes' own": out["ca_err"] <= out["ca_floor"],
        "C_a within max(0.5, 5 %) at ≥ 98 % of the points": out["ca_within_share"] >= 0.98,
    }
    return out


def line_check_spec(spec_text: str, mesh: Path, name: str) -> str:
    """A spec of exactly the points a refined sweep of lines (`spec_text`, its mesh.parquet)
    computed, without [refine]: one case per line, its r values as the mesh holds them (a
    float's repr reads back to the same bits, so every job has the refined sweep's key)."""
    rows_ = parquet().read_table(mesh, columns=["k", "r", "computed"]).to_pylist()
    head = spec_text[:spec_text.index("[grid]")]
    head = "\n".join(f'name = "{name}"' if line.startswith("name = ") else line
                     for line in head.split("\n"))
    cases = []
    for k in sorted({x["k"] for x in rows_}):
        rs = [repr(x["r"]) for x in sorted(rows_, key=lambda x: x["r"])
              if x["k"] == k and x["computed"]]
        cases.append(f"[[cases]]\nk = {repr(k)}\nr = [{', '.join(rs)}]\n")
    return head + "\n".join(cases)


def same_jobs(a: Path, b: Path) -> dict:
    """Whether two folders ran the same jobs (by key) with the same values (wall_s and the
    point index aside)."""
    ta, tb = parquet().read_table(a / "runs.parquet"), parquet().read_table(b / "runs.parquet")
    cols = [c for c in ta.column_names if c not in ("wall_s", "point")]
    ka = {r["job_key"]: r for r in ta.select(cols).to_pylist()}
    kb = {r["job_key"]: r for r in tb.select(cols).to_pylist()}
    differing = sum(ka[k] != kb[k] for k in ka.keys() & kb.keys())
    return {"jobs": len(ka), "same_keys": ka.keys() == kb.keys(), "differing": differing,
            "equal": ka.keys() == kb.keys() and differing == 0}


def shared_points(a: Path, b: Path, columns: list[str]) -> dict:
    """The points of two summaries at the same (k, r), bit for bit, and whether their
    `columns` are equal there."""
    ta = {(x["k"], x["r"]): x for x in parquet().read_table(a, columns=["k", "r", *columns]).to_pylist()}
    tb = {(x["k"], x["r"]): x for x in parquet().read_table(b, columns=["k", "r", *columns]).to_pylist()}
    both = sorted(ta.keys() & tb.keys())
    differing = [p for p in both if ta[p] != tb[p]]
    return {"points": len(both), "differing": len(differing),
            "equal": bool(both) and not differing}


def bilinear(grid: dict, ks: list[float], rs: list[float], k: float, r: float, col: str):
    """`col` of a (k, r) grid at a point between its nodes, bilinear in the four nodes around
    it; None where one of them has no value."""
    def bracket(xs, x):
        i = min(max(bisect.bisect_right(xs, x) - 1, 0), len(xs) - 2)
        return i, (x - xs[i]) / (xs[i + 1] - xs[i])
    (i, u), (j, w) = bracket(ks, k), bracket(rs, r)
    corners = [grid[(ks[i + a], rs[j + b])][col] for a in (0, 1) for b in (0, 1)]
    if any(c is None for c in corners):
        return None
    c00, c01, c10, c11 = corners
    return (1 - u) * ((1 - w) * c00 + w * c01) + u * ((1 - w) * c10 + w * c11)


def against_coarse(fine: Path, coarse: Path) -> dict:
    """A refined mesh (mesh.parquet) read at the nodes of a coarser full mesh over the same
    ranges (its summary.parquet, every node computed), by bilinear interpolation: the mean
    absolute differences of the sync fraction and C_a, and the share of the coarse nodes whose
    class (sync fraction ≥ 0.5) the refined mesh keeps."""
    f = _by_point(fine, [SYNC, CA])
    c = _by_point(coarse, [SYNC, CA])
    ks, rs = sorted({p[0] for p in f}), sorted({p[1] for p in f})
    sync, ca, same = [], [], 0
    for (k, r), row in c.items():
        s = bilinear(f, ks, rs, k, r, SYNC)
        a = bilinear(f, ks, rs, k, r, CA)
        if s is not None and row[SYNC] is not None:
            sync.append(abs(s - row[SYNC]))
            same += (s >= 0.5) == (row[SYNC] >= 0.5)
        if a is not None and row[CA] is not None:
            ca.append(abs(a - row[CA]))
    return {"points": len(c), "sync_err": sum(sync) / len(sync), "ca_err": sum(ca) / len(ca),
            "same_class": same, "same_class_share": same / len(sync)}


if __name__ == "__main__":
    import json
    import sys
    print(json.dumps(compare(*map(Path, sys.argv[1:4])), indent=1))
