"""The guide's Python blocks, run (README.md's quickstart, docs/guide/python.md, output.md).

Each `# --8<-- [start:NAME]` … `[end:NAME]` section is included verbatim in a page
(`<!-- snippet: src/python.py:NAME -->`); `python3 scripts/docs_snippets.py --check` checks the
pages against this file. Run it with the flocksweep package installed (and pandas, polars,
xarray, matplotlib), from anywhere:

    python docs/guide/src/python.py

It works in a fresh temporary folder (removed at the end) holding a copy of
$REPO/sweeps/quick.toml at reduced size (N = 20, t_end = 2), so it takes seconds, not the
preset's minute.
"""

import atexit
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

REPO = Path(os.environ.get("REPO") or Path(__file__).resolve().parents[3])
os.environ.setdefault("MPLBACKEND", "Agg")
work = Path(tempfile.mkdtemp(prefix="flocksweep-guide-"))
atexit.register(shutil.rmtree, work, ignore_errors=True)
os.chdir(work)
(work / "sweeps").mkdir()
quick = (REPO / "sweeps" / "quick.toml").read_text()
quick, n_subs = re.subn(r"(?m)^n = 100$", "n = 20", quick)
quick, t_subs = re.subn(r"(?m)^t_end = .*$", "t_end = 2.0", quick)
assert n_subs == 1 and t_subs == 1, "sweeps/quick.toml: no `n = 100` or `t_end` line"
(work / "sweeps" / "quick.toml").write_text(quick)


def step(what: str) -> None:
    print(f"== python.py: {what}", file=sys.stderr, flush=True)


step("quickstart (README.md)")
# --8<-- [start:quickstart]
import numpy as np, flocksweep
s = flocksweep.sweep({"version": 1, "name": "mine", "realizations": 4,
                      "model": {"t_end": 100.0},
                      "grid": {"k": np.linspace(0, 2, 6), "r": [1.0, 2.0, 3.0]}})
print(s.summary.to_pandas()[["k", "r", "theta_err_mean", "clusters_mean"]])
# --8<-- [end:quickstart]
assert s.outcome["total"] == 6 * 3 * 4

step("a run and a sweep (python.md)")
# --8<-- [start:intro]
import flocksweep
import polars as pl

r = flocksweep.run(n=50, r=2.0, k=1.0, t_end=10.0, record_every=100)
print(r.observables["theta_err"], r.observables["polarization"])   # observables.json
x, y, theta = r.positions()             # numpy arrays at the final step; r.states: pyarrow

s = flocksweep.sweep("sweeps/quick.toml")   # = flocksweep sweep sweeps/quick.toml
print(pl.from_arrow(s.summary).select("r", "k", "theta_err_mean"))
runs = s.runs.to_pandas()
# --8<-- [end:intro]
assert len(x) == 50 and r.steps[0] == 0
assert len(runs) == 480

step("reading the files (output.md)")
# --8<-- [start:read-parquet]
import pandas as pd, polars as pl
runs = pd.read_parquet("results/quick/runs.parquet")            # one row per job
summary = pl.read_parquet("results/quick/summary.parquet")       # one row per grid point
print(summary.select("r", "k", "theta_err_mean", "clusters_mean"))
# --8<-- [end:read-parquet]
assert len(runs) == 480 and summary.height == 120

step("to_xarray (python.md)")
# --8<-- [start:xarray]
ds = flocksweep.load("results/quick").to_xarray()      # dims (r, k)
ds.theta_err_mean.plot()                                # the K–r heatmap
ds.clusters_mean.sel(k=0.6, method="nearest")           # C_a against r at one K
runs = flocksweep.load("results/quick").to_xarray("runs")   # dims (r, k, realization)
runs.theta_err.std("realization")
# --8<-- [end:xarray]
assert tuple(ds.theta_err_mean.dims) == ("r", "k")
assert tuple(runs.theta_err.dims) == ("r", "k", "realization")

step("replay, status, plan, kernels (python.md)")
# --8<-- [start:replay]
s = flocksweep.load("results/quick")
again = s.replay(17, 1, record_every=100)   # = flocksweep replay results/quick --point 17 --realization 1
row = s.runs.to_pandas().query("point == 17 and realization == 1")
assert again.observables["theta_err"] == row["theta_err"].item()   # the same bits
print(again.observables["job_key"], again.steps)
print(flocksweep.status("results/quick")["done"])       # as flocksweep status results/quick
print(flocksweep.plan("sweeps/quick.toml")["jobs"])     # as flocksweep plan --no-calibrate
print(flocksweep.kernels())                             # which kernel families this CPU runs
# --8<-- [end:replay]
assert again.observables["job_key"] == row["job_key"].item()

step("all of python.py ran")
