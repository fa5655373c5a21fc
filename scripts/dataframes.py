#!/usr/bin/env python3
"""Load a flocksweep sweep into pandas and polars, and draw the paper's Fig. 5 heatmap.

    python scripts/dataframes.py results/quick --out results/quick/theta_err_k_r.png

Needs pyarrow, pandas, polars and matplotlib (`pip install pyarrow pandas polars matplotlib`).
The sweep must have r and k as grid axes (quick.toml and fig5_k_r.toml do).
"""

import argparse

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import polars as pl
from matplotlib.colors import LogNorm


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", help="a sweep output folder (holds runs.parquet, summary.parquet)")
    parser.add_argument("--out", default="theta_err_k_r.png", help="PNG to write")
    args = parser.parse_args()

    # pandas: one row per job, and one row per grid point.
    runs = pd.read_parquet(f"{args.sweep}/runs.parquet")
    summary = pd.read_parquet(f"{args.sweep}/summary.parquet")
    print(runs[["r", "k", "realization", "theta_err", "clusters", "status"]].head())

    # polars: the same files; e.g. the share of synchronized runs per r.
    runs_pl = pl.read_parquet(f"{args.sweep}/runs.parquet")
    by_r = (runs_pl.filter(pl.col("status") == "ok")
            .group_by("r").agg((pl.col("theta_err") < 1e-5).mean().alias("synchronized"))
            .sort("r"))
    print(by_r)

    # Fig. 5: θ_err and C_a over the K–r plane, from the summary's per-point means.
    fig, axes = plt.subplots(1, 2, figsize=(7.0, 3.0), constrained_layout=True)
    for ax, column, label, norm in [
        (axes[0], "theta_err_mean", r"$\theta_{err}$", "log"),
        (axes[1], "clusters_mean", r"$C_a$", None),
    ]:
        grid = summary.pivot(index="r", columns="k", values=column)
        values = grid.to_numpy(dtype=float)
        if norm == "log":
            # θ_err can be exactly 0 (all clusters singletons); show it at the floor.
            floor = np.nanmin(values[values > 0]) if np.any(values > 0) else 1e-16
            values = np.clip(values, floor, None)
        mesh = ax.pcolormesh(grid.columns, grid.index, values, shading="nearest",
                             norm=LogNorm() if norm == "log" else None, cmap="viridis")
        if norm == "log":
            ax.contour(grid.columns, grid.index, values, levels=[1e-5], colors="white", linewidths=1)
        fig.colorbar(mesh, ax=ax, label=label)
        ax.set_xlabel("$K$")
        ax.set_ylabel("$r$")
        ax.set_title(label)
    fig.savefig(args.out, dpi=150)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
