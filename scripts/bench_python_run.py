"""Overhead of flocksweep.run against `flocksweep run` on a run of about one second.
Interleaved, 7 rounds each; medians. Usage: python scripts/bench_python_run.py target/release/flocksweep (with the package installed)"""
import json, statistics, subprocess, sys, tempfile, time, os
import flocksweep

bin_ = sys.argv[1]
args = dict(n=300, t_end=100.0, seed=1)
flags = ["--n", "300", "--t-end", "100", "--seed", "1"]
cli_t, cli_eng, py_t, py_eng, py_proc = [], [], [], [], []
for i in range(7):
    d = tempfile.mkdtemp()
    t = time.perf_counter()
    out = subprocess.run([bin_, "run", *flags, "--out", d], capture_output=True, text=True, check=True).stdout
    cli_t.append(time.perf_counter() - t)
    cli_eng.append(json.loads(out)["wall_s"])
    t = time.perf_counter()
    r = flocksweep.run(**args)
    py_t.append(time.perf_counter() - t)
    py_eng.append(r.observables["wall_s"])
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import flocksweep; flocksweep.run(n=300, t_end=100.0, seed=1)"], check=True)
    py_proc.append(time.perf_counter() - t)
    assert {k: v for k, v in r.observables.items() if k != "wall_s"} == {k: v for k, v in json.loads(out).items() if k != "wall_s"}
med = statistics.median
print(f"CLI process (flocksweep run, writes observables.json + states.parquet): {med(cli_t):.3f} s, engine wall_s {med(cli_eng):.3f} s")
print(f"flocksweep.run call in a warm interpreter: {med(py_t):.3f} s, engine wall_s {med(py_eng):.3f} s")
print(f"python -c 'import flocksweep; flocksweep.run(...)' whole process: {med(py_proc):.3f} s")
print(f"call overhead over the engine: {1000*(med(py_t)-med(py_eng)):.1f} ms; CLI process overhead over its engine: {1000*(med(cli_t)-med(cli_eng)):.1f} ms")
