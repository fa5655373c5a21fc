#!/usr/bin/env python3
"""How far `flocksweep plan` moves between calls, preset by preset.

Runs `flocksweep plan PRESET --threads T` a few times for every spec in `sweeps/` (or the
ones named), reads the estimated wall time from each call, and prints a Markdown table with
every estimate and their spread ((max - min) / min). Optionally it also runs
named presets for real (`--run`) under `/usr/bin/time`-like accounting (the child's user + system
CPU seconds), each between plan calls, and compares the estimate's CPU time with the sweep's.

Run it on an idle machine: the pilots time the machine as it is when `plan` is called.

    python3 scripts/plan_spread.py --calls 3
    python3 scripts/plan_spread.py --calls 3 --run weak_coupling_t_end quick
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COST = re.compile(r"estimated cost: (?:about )?([0-9.e+-]+) CPU-hours \(([0-9.e+-]+) CPU-s\)")


def estimate(binary: Path, spec: Path, threads: int) -> float:
    """One `plan` call's estimated CPU seconds (on `threads` threads, whose count sets only the
    wall time it prints)."""
    out = subprocess.run(
        [str(binary), "plan", str(spec), "--threads", str(threads)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    match = COST.search(out)
    if not match:
        raise RuntimeError(f"{spec}: no 'estimated cost' line in plan's output:\n{out}")
    return float(match.group(2))


def run_cpu_seconds(binary: Path, spec: Path, threads: int) -> tuple[float, float]:
    """Runs the sweep into a scratch folder; its (CPU seconds, wall seconds)."""
    scratch = Path(tempfile.mkdtemp(prefix="plan-spread-"))
    try:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.monotonic()
        subprocess.run(
            [str(binary), "sweep", str(spec), "--out", str(scratch), "--no-plot", "--threads", str(threads)],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        wall = time.monotonic() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        return cpu, wall
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("presets", nargs="*", help="preset names (default: every sweeps/*.toml)")
    parser.add_argument("--calls", type=int, default=3, help="plan calls per preset")
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--binary", type=Path, default=ROOT / "target/release/flocksweep")
    parser.add_argument("--run", nargs="*", default=[], help="presets to also run for real")
    args = parser.parse_args()

    names = args.presets or sorted(p.stem for p in (ROOT / "sweeps").glob("*.toml"))
    t = args.threads
    print(f"| preset | plan's estimate, {args.calls} calls (CPU-s) | spread |")
    print("|---|---|---|")
    worst = 0.0
    estimates: dict[str, list[float]] = {}
    for name in names:
        spec = ROOT / "sweeps" / f"{name}.toml"
        walls = [estimate(args.binary, spec, t) for _ in range(args.calls)]
        estimates[name] = walls
        spread = (max(walls) - min(walls)) / min(walls)
        worst = max(worst, spread)
        shown = ", ".join(f"{w:.4g}" for w in walls)
        print(f"| {name} | {shown} | {100 * spread:.1f} % |", flush=True)
    print(f"\nlargest spread: {100 * worst:.1f} %")

    if args.run:
        print(
            "\nEach sweep run between plan calls (two before, one after), since the machine's own"
            " speed drifts by tens of per cent over minutes:\n"
        )
        print(f"| preset | plan before, after (CPU-s) | sweep CPU-s | sweep wall on {t} threads | plan / sweep |")
        print("|---|---|---|---|---|")
    for name in args.run:
        spec = ROOT / "sweeps" / f"{name}.toml"
        before = [estimate(args.binary, spec, t) for _ in range(2)]
        cpu, wall = run_cpu_seconds(args.binary, spec, t)
        after = estimate(args.binary, spec, t)
        planned = sorted(before + [after])[1]
        shown = ", ".join(f"{w:.4g}" for w in before + [after])
        print(
            f"| {name} | {shown} | {cpu:.1f} | {wall:.1f} s | {planned / cpu:.2f} (median) |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
