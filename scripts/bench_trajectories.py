#!/usr/bin/env python3
"""Shared trajectories (issue 38): the CPU time of a preset whose jobs differ in t_end, run as
the sweep runs it (one integration per trajectory, read at every t_end), against the same jobs
run apart (one sweep per t_end, in which no two jobs share), side by side on this machine.

    python3 scripts/bench_trajectories.py [--spec sweeps/weak_coupling_t_end.toml]
        [--bin target/release/flocksweep] [--threads 2]

CPU time is the children's user + system time (getrusage), so another program on the machine
changes it less than wall time. Prints one JSON object (and writes it to
results/bench_trajectories.json). Only the standard library is needed.
"""

import argparse
import json
import platform
import re
import resource
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def cpu_of(cmd: list[str]) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime), wall


def apart_specs(text: str, d: Path) -> list[Path]:
    """The preset split by its t_end axis: one spec per value, t_end fixed in [model]."""
    m = re.search(r"^t_end = \[([^\]]*)\]\n", text, flags=re.M)
    if not m:
        raise SystemExit("the spec has no `t_end = [...]` grid line to split by")
    out = []
    for value in (v.strip() for v in m.group(1).split(",")):
        one = text.replace(m.group(0), "")
        one = re.sub(r'^name = "([^"]*)"', rf'name = "\1_t{value}"', one, count=1, flags=re.M)
        one = one.replace("[model]\n", f"[model]\nt_end = {value}\n", 1)
        path = d / f"apart-{value}.toml"
        path.write_text(one)
        out.append(path)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--spec", default=str(ROOT / "sweeps" / "weak_coupling_t_end.toml"))
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "flocksweep"))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--kernel", default="auto", help="the kernel of both runs [default: auto]")
    args = ap.parse_args()
    spec = Path(args.spec)
    flags = ["--progress", "none", "--no-plot", "--threads", str(args.threads),
             "--kernel", args.kernel]
    avx512 = "avx512f" in Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() \
        else False
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        parts = apart_specs(spec.read_text(), d)
        apart_cpu = apart_wall = 0.0
        for i, p in enumerate(parts):
            c, w = cpu_of([args.bin, "sweep", str(p), "--out", str(d / f"a{i}"), *flags])
            apart_cpu, apart_wall = apart_cpu + c, apart_wall + w
        shared_cpu, shared_wall = cpu_of([args.bin, "sweep", str(spec), "--out",
                                          str(d / "shared"), *flags])
    version = subprocess.run([args.bin, "--version"], capture_output=True, text=True).stdout
    out = {
        "spec": spec.name, "threads": args.threads, "version": version.strip(),
        "kernel": args.kernel if args.kernel != "auto" else
        f"auto ({'avx512' if avx512 else 'avx2 or portable'})",
        "machine": platform.processor() or platform.machine(),
        "apart_cpu_s": round(apart_cpu, 1), "apart_wall_s": round(apart_wall, 1),
        "shared_cpu_s": round(shared_cpu, 1), "shared_wall_s": round(shared_wall, 1),
        "shared_over_apart": round(shared_cpu / apart_cpu, 3),
    }
    print(json.dumps(out, indent=1))
    (ROOT / "results").mkdir(exist_ok=True)
    (ROOT / "results" / "bench_trajectories.json").write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
