#!/usr/bin/env python3
"""The default neighbour search against `--neighbours all-pairs` on a whole sweep, interleaved.

    python3 scripts/bench_neighbours.py [SPEC] [--bin target/release/flocksweep]
        [--shards 10] [--threads N] [--work DIR]

Runs SPEC (default `sweeps/fig5_k_r_25.toml`) twice, once with the default search and once with
`FLOCKSWEEP_NEIGHBOURS=all-pairs`, shard by shard: shard i of both, then shard i + 1 of both,
the order alternating (default first on odd shards, all-pairs first on even ones). Each shard is
a fixed sample of the whole plane (shards split jobs by their key), so both searches see the same
share of the machine's speed as it drifts, which on a shared machine can be more than the
difference measured; two sweeps run one after the other cannot tell drift from speed.

CPU time is the children's user + system time (getrusage). At the end both folders are merged
(`flocksweep merge`) and every column of `runs.parquet` and `summary.parquet` but `wall_s` is
compared value for value (needs pyarrow). Prints a table per shard, the totals and the ratio;
writes them to WORK/ratio.json. Exits 1 if the two searches disagree in any value.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

SEARCHES = ("default", "all-pairs")


def cpu_of_children():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_shard(args, search, shard):
    env = dict(os.environ)
    env.pop("FLOCKSWEEP_NEIGHBOURS", None)
    if search == "all-pairs":
        env["FLOCKSWEEP_NEIGHBOURS"] = "all-pairs"
    cmd = [args.bin, "sweep", str(args.spec), "--out", str(args.work / search)]
    cmd += ["--shard", f"{shard}/{args.shards}", "--progress", "none"]
    if args.threads:
        cmd += ["--threads", str(args.threads)]
    cpu0, wall0 = cpu_of_children(), time.monotonic()
    done = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    cpu, wall = cpu_of_children() - cpu0, time.monotonic() - wall0
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} ({search}) failed with exit {done.returncode}:\n{done.stderr}")
    return cpu, wall


def compare(work):
    """The columns (but wall_s) of both searches' files that differ, row for row by job."""
    try:
        import pyarrow.parquet as pq
    except ImportError:
        sys.exit("comparing the results needs pyarrow: pip install pyarrow")
    differ = []
    for name in ("runs.parquet", "summary.parquet"):
        a, b = (pq.read_table(work / s / name) for s in SEARCHES)
        if a.schema != b.schema or a.num_rows != b.num_rows:
            differ.append(f"{name}: schema or row count")
            continue
        key = "job_key" if name == "runs.parquet" else "point"
        a, b = a.sort_by(key), b.sort_by(key)
        for col in a.column_names:
            if col != "wall_s" and not a.column(col).equals(b.column(col)):
                differ.append(f"{name}: {col}")
    return differ


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("spec", nargs="?", type=Path, default=Path("sweeps/fig5_k_r_25.toml"))
    p.add_argument("--bin", default="target/release/flocksweep")
    p.add_argument("--shards", type=int, default=10)
    p.add_argument("--threads", type=int, default=0, help="worker threads (default: every core)")
    p.add_argument("--work", type=Path, default=Path("results/bench_neighbours"))
    args = p.parse_args()
    if args.shards < 1:
        sys.exit(f"--shards: {args.shards} is not a positive number of shards")
    for s in SEARCHES:
        if (args.work / s).exists():
            sys.exit(f"{args.work / s} exists: pick another --work or remove it (nothing was run)")
    args.work.mkdir(parents=True, exist_ok=True)

    rows = []
    print(f"{'shard':>7} {'default CPU s':>14} {'all-pairs CPU s':>16} {'ratio':>6}", flush=True)
    for shard in range(1, args.shards + 1):
        order = SEARCHES if shard % 2 == 1 else SEARCHES[::-1]
        got = {s: run_shard(args, s, shard) for s in order}
        (dc, dw), (ac, aw) = got["default"], got["all-pairs"]
        rows.append({"shard": shard, "first": order[0], "default_cpu_s": dc, "default_wall_s": dw,
                     "all_pairs_cpu_s": ac, "all_pairs_wall_s": aw})
        print(f"{shard:>4}/{args.shards:<2} {dc:>14.1f} {ac:>16.1f} {ac / dc:>6.3f}", flush=True)

    for s in SEARCHES:
        done = subprocess.run([args.bin, "merge", str(args.work / s)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
        if done.returncode != 0:
            sys.exit(f"flocksweep merge {args.work / s} failed:\n{done.stderr}")
    differ = compare(args.work)

    total = {k: sum(r[k] for r in rows) for k in rows[0] if k.endswith("_s")}
    ratios = sorted(r["all_pairs_cpu_s"] / r["default_cpu_s"] for r in rows)
    out = {
        "spec": str(args.spec),
        "shards": rows,
        "total": total,
        "ratio_cpu": total["all_pairs_cpu_s"] / total["default_cpu_s"],
        "ratio_wall": total["all_pairs_wall_s"] / total["default_wall_s"],
        "shard_ratio_min": ratios[0],
        "shard_ratio_median": ratios[len(ratios) // 2],
        "shard_ratio_max": ratios[-1],
        "identical": not differ,
        "differ": differ,
    }
    (args.work / "ratio.json").write_text(json.dumps(out, indent=2) + "\n")
    print(f"{'total':>7} {total['default_cpu_s']:>14.1f} {total['all_pairs_cpu_s']:>16.1f} "
          f"{out['ratio_cpu']:>6.3f}")
    print(f"wall: default {total['default_wall_s']:.1f} s, all-pairs {total['all_pairs_wall_s']:.1f} s "
          f"({out['ratio_wall']:.3f}x); shard ratios {ratios[0]:.3f} to {ratios[-1]:.3f}")
    if differ:
        print("the two searches DIFFER in: " + ", ".join(differ))
        sys.exit(1)
    print("runs.parquet and summary.parquet: identical in every value but wall_s")


if __name__ == "__main__":
    main()
