#!/usr/bin/env python3
"""Sweep-engine benchmarks (issue 3), printed as a table for the README.

    python3 scripts/bench_sweep.py [--bin target/release/flocksweep]

1. Overhead: a sweep of 2,000 short jobs on one worker thread against the same jobs run back to
   back through the model alone (`flocksweep bench --bare`). Overhead = sweep / bare − 1.
2. Memory: peak RSS of a sweep of 20,000 short jobs (getrusage of the child).
3. Parallel efficiency: a 2-thread sweep against two 1-thread processes side by side (shards
   1/2 and 2/2), the machine's own ceiling. Efficiency = (time of the pair) / (2-thread time).
Only the standard library is needed.
"""

import argparse
import json
import resource
import subprocess
import tempfile
import time
from pathlib import Path

SPEC = """version = 1
name = "{name}"
seed = 1
realizations = {realizations}
[model]
n = {n}
t_end = {t_end}
[grid]
r = {{ linspace = [0.5, 4.0, {nr}] }}
k = {{ linspace = [0.0, 2.0, 10] }}
"""


def write(dir: Path, name: str, **kw) -> Path:
    path = dir / f"{name}.toml"
    path.write_text(SPEC.format(name=name, **kw))
    return path


def timed(cmd: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--bin", default="target/release/flocksweep")
    args = parser.parse_args()
    fs = str(Path(args.bin).resolve())
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        flags = ["--progress", "none", "--no-plot"]

        # 1. Overhead on one worker: 2,000 jobs of N = 50, 500 steps (about 1.5 ms each).
        spec = write(d, "overhead", realizations=20, n=50, t_end=5.0, nr=10)
        bare = json.loads(subprocess.run([fs, "bench", "--bare", str(spec)], check=True,
                                         capture_output=True, text=True).stdout)["bare_s"]
        engine = timed([fs, "sweep", str(spec), "--out", str(d / "o1"), "--threads", "1", *flags])
        print(f"overhead: 2000 jobs, bare {bare:.3f} s, sweep on 1 thread {engine:.3f} s, "
              f"overhead {100 * (engine / bare - 1):+.2f} %")

        # 2. Peak RSS of 20,000 short jobs (N = 20, 100 steps).
        spec = write(d, "memory", realizations=200, n=20, t_end=1.0, nr=10)
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        t = timed([fs, "sweep", str(spec), "--out", str(d / "o2"), *flags])
        rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        print(f"memory: 20000 jobs in {t:.2f} s, peak RSS {max(rss, before) / 1024:.1f} MB")

        # 3. Two threads against two single-thread processes side by side.
        spec = write(d, "parallel", realizations=8, n=100, t_end=20.0, nr=10)
        two = timed([fs, "sweep", str(spec), "--out", str(d / "o3"), "--threads", "2", *flags])
        start = time.perf_counter()
        procs = [subprocess.Popen([fs, "sweep", str(spec), "--out", str(d / "o4"), "--threads", "1",
                                   "--shard", f"{i}/2", *flags],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for i in (1, 2)]
        for p in procs:
            p.wait()
        pair = time.perf_counter() - start
        print(f"parallel: 800 jobs, 2 threads {two:.2f} s, two 1-thread processes {pair:.2f} s, "
              f"efficiency {100 * pair / two:.1f} % of the machine's ceiling")


if __name__ == "__main__":
    main()
