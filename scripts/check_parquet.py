#!/usr/bin/env python3
"""Check a finished sweep folder from Python, as a user would load it.

    python scripts/check_parquet.py results/quick

Loads runs.parquet and summary.parquet with pandas (pyarrow) and with polars, checks the
schema and the row counts against spec.toml, and checks that every `<obs>_mean` of the summary
equals a pandas groupby-mean of runs.parquet over the successful jobs (and `_std` a groupby-std,
`_min`/`_max` likewise). Exits non-zero with a message on the first disagreement.
"""

import json
import math
import sys
import tomllib
from pathlib import Path

import pandas as pd
import polars as pl
import pyarrow.parquet as pq

PARAMS = {"model": "string", "n": "uint32", "l": "double", "v": "double", "r": "double",
          "k": "double", "noise": "double", "dt": "double", "t_end": "double",
          "sample_every": "uint64", "a": "double", "b": "double",
          "noise_scheme": "string", "window": "double"}
NUMERIC = ["lambda2_g0", "clusters_g0", "clusters", "theta_err", "theta_err_raw", "spread",
           "polarization", "largest_cluster", "min_distance", "radius", "mean_nn_distance",
           "cluster_heading_spread", "theta_err_trend"]
RUNS = {"job_key": "string", "point": "uint32", "realization": "uint32", "seed": "uint64",
        **PARAMS, "steps": "uint64", "lambda2_g0": "double", "clusters_g0": "uint32",
        "clusters": "uint32", "theta_err": "double", "theta_err_raw": "double",
        "synchronized": "bool", "clusters_stable": "bool", "spread": "double",
        "polarization": "double", "largest_cluster": "uint32", "min_distance": "double",
        "radius": "double", "mean_nn_distance": "double", "cluster_heading_spread": "double",
        "theta_err_trend": "double", "status": "string", "wall_s": "double"}


def fail(message: str) -> None:
    print(f"check_parquet: FAIL: {message}", file=sys.stderr)
    sys.exit(1)


def close(a: float, b: float) -> bool:
    if (a is None or (isinstance(a, float) and math.isnan(a))) and (b is None or (isinstance(b, float) and math.isnan(b))):
        return True
    return abs(a - b) <= 1e-12 * max(1.0, abs(a), abs(b))


def main(folder: str) -> None:
    d = Path(folder)
    spec = tomllib.loads((d / "spec.toml").read_text())
    runs_schema = pq.read_schema(d / "runs.parquet")
    for name, typ in RUNS.items():
        if name not in runs_schema.names:
            fail(f"runs.parquet lacks column {name}")
        if str(runs_schema.field(name).type) != typ:
            fail(f"runs.parquet column {name} is {runs_schema.field(name).type}, expected {typ}")
    # The file-level key-value metadata (pq.read_metadata), not the Arrow schema's.
    meta = {k.decode(): v.decode() for k, v in (pq.read_metadata(d / "runs.parquet").metadata or {}).items()}
    if meta.get("flocksweep.spec") != (d / "spec.toml").read_text():
        fail("the spec in the Parquet metadata differs from spec.toml")
    prov = json.loads(meta["flocksweep.provenance"])
    for key in ["tool", "git_commit", "spec_hash", "started", "finished", "threads", "host", "cpu"]:
        if key not in prov:
            fail(f"provenance lacks {key}")

    runs = pd.read_parquet(d / "runs.parquet")
    summary = pd.read_parquet(d / "summary.parquet")
    runs_pl = pl.read_parquet(d / "runs.parquet")
    summary_pl = pl.read_parquet(d / "summary.parquet")
    points = summary["point"].nunique()
    if len(summary) != points or summary_pl.height != points:
        fail("summary.parquet must have one row per point")
    if len(runs) != points * spec["realizations"] or runs_pl.height != len(runs):
        fail(f"runs.parquet has {len(runs)} rows, expected {points} points × {spec['realizations']}")
    if runs["job_key"].nunique() != len(runs):
        fail("job keys are not unique")
    for name in NUMERIC:
        for stat in ["mean", "std", "sem", "min", "max"]:
            if f"{name}_{stat}" not in summary.columns:
                fail(f"summary.parquet lacks {name}_{stat}")

    ok = runs[runs["status"] == "ok"]
    grouped = ok.groupby("point")
    summary = summary.set_index("point")
    for name in NUMERIC:
        values = ok[name].astype("float64")
        for stat, expected in [("mean", grouped[name].mean()), ("std", grouped[name].std()),
                               ("min", grouped[name].min()), ("max", grouped[name].max())]:
            for point, want in expected.items():
                got = summary.loc[point, f"{name}_{stat}"]
                if not close(float(got) if got is not None else float("nan"), float(want)):
                    fail(f"point {point}: {name}_{stat} = {got}, pandas groupby gives {want}")
        del values
    sync = grouped["theta_err"].apply(lambda s: (s < 1e-5).mean() if s.notna().any() else float("nan"))
    for point, want in sync.items():
        if not close(float(summary.loc[point, "sync_fraction"]), float(want)):
            fail(f"point {point}: sync_fraction differs from pandas")
    failed = runs.groupby("point")["status"].apply(lambda s: int((s != "ok").sum()))
    if not (summary.loc[failed.index, "failed"].to_numpy() == failed.to_numpy()).all():
        fail("failed counts differ")
    # polars reads the same values.
    if runs_pl["theta_err"].sum() is not None and not close(runs_pl["theta_err"].sum(), ok["theta_err"].sum()):
        fail("polars and pandas disagree on theta_err")
    print(f"check_parquet: OK: {len(runs)} runs, {points} points, schema and summary statistics agree")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__)
        sys.exit(2)
    main(sys.argv[1])
