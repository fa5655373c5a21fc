"""flocksweep.run against `flocksweep run`, the signature, and initial conditions."""

import inspect
import signal
import subprocess
import sys
import textwrap
import json
import threading
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

import flocksweep
from flocksweep import _flocksweep


def cli_run(cli, tmp_path, *flags):
    out = tmp_path / "cli-run"
    cli("run", "--out", out, *flags)
    obs = json.loads((out / "observables.json").read_text())
    return obs, pq.read_table(out / "states.parquet")


def without_wall(d):
    return {k: v for k, v in d.items() if k != "wall_s"}


def test_defaults_are_the_engines_table():
    sig = inspect.signature(flocksweep.run)
    table = {name: default for name, _, default, _ in _flocksweep.param_table()}
    for name, default in table.items():
        assert sig.parameters[name].default == default
        assert sig.parameters[name].kind is inspect.Parameter.KEYWORD_ONLY
    for name in ("seed", "realization", "sample_every", "record_every", "init", "kernel"):
        assert name in sig.parameters
    # The engine's record names exactly these parameters.
    r = flocksweep.run(n=10, t_end=0.5)
    assert set(table) <= set(r.observables)


def test_run_equals_the_cli_value_for_value(cli, tmp_path):
    r = flocksweep.run(n=30, t_end=3.0, r=2.5, k=0.8, noise=0.1, seed=5, realization=2,
                       record_every=50)
    obs, states = cli_run(cli, tmp_path, "--n", 30, "--t-end", 3.0, "--r", 2.5, "--k", 0.8,
                          "--noise", 0.1, "--seed", 5, "--realization", 2,
                          "--record-every", 50)
    assert without_wall(r.observables) == without_wall(obs)
    assert r.observables["status"] == "ok"
    assert r.states.schema == states.schema
    assert r.states.equals(states)
    assert r.steps == [0, 50, 100, 150, 200, 250, 300]
    x, y, theta = r.positions(100)
    rows = states.filter(states["step"].to_numpy() == 100)
    np.testing.assert_array_equal(x, rows["x"].to_numpy())
    np.testing.assert_array_equal(theta, rows["theta"].to_numpy())
    assert r.positions()[0].shape == (30,)
    with pytest.raises(KeyError, match="not recorded"):
        r.positions(7)


def test_aggregation_run_equals_the_cli(cli, tmp_path):
    r = flocksweep.run(model="aggregation", n=25, t_end=1.0, seed=1)
    obs, _ = cli_run(cli, tmp_path, "--model", "aggregation", "--n", 25, "--t-end", 1.0,
                     "--seed", 1)
    assert without_wall(r.observables) == without_wall(obs)
    assert "radius" in r.observables


def random_init(n, seed=3):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, 5, n), rng.uniform(0, 5, n),
                            rng.uniform(0, 2 * np.pi, n)])


def test_init_array_equals_the_cli_init_file(cli, tmp_path):
    init = random_init(15)
    csv = tmp_path / "init.csv"
    with csv.open("w") as f:
        f.write("x,y,theta\n")
        for row in init:
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    r = flocksweep.run(init=init, l=5.0, t_end=1.0)
    obs, states = cli_run(cli, tmp_path, "--init", csv, "--l", 5.0, "--t-end", 1.0)
    assert r.observables["n"] == 15
    assert without_wall(r.observables) == without_wall(obs)
    assert r.states.equals(states)
    x0, y0, t0 = r.positions(0)
    np.testing.assert_array_equal(x0, init[:, 0])
    np.testing.assert_array_equal(t0, init[:, 2])


def test_init_frames_give_the_same_run():
    pd = pytest.importorskip("pandas")
    pl = pytest.importorskip("polars")
    init = random_init(12)
    base = flocksweep.run(init=init, l=5.0, t_end=0.5).observables
    frame = pd.DataFrame(init, columns=["x", "y", "theta"])
    for given in (frame, pl.from_pandas(frame), frame[["theta", "y", "x"]],
                  np.asfortranarray(init), init.tolist()):
        assert without_wall(flocksweep.run(init=given, l=5.0, t_end=0.5).observables) == \
            without_wall(base)
    # Integers are numbers too.
    ints = flocksweep.run(init=np.array([[0, 0, 0], [1, 2, 3], [3, 1, 0]]), l=5.0, t_end=0.2)
    assert ints.positions(0)[1].tolist() == [0.0, 2.0, 1.0]
    # The aggregation model takes x, y only.
    agg = flocksweep.run(model="aggregation", init=init[:, :2] / 5.0, t_end=0.2)
    assert agg.observables["n"] == 12 and agg.observables["status"] == "ok"


@pytest.mark.parametrize(
    "init, message",
    [
        (np.zeros((5, 2)), r"shape \(5, 2\)"),
        (np.zeros(5), r"shape \(5,\)"),
        (np.array([["a", "b", "c"]] * 3), "dtype"),
        (np.ones((3, 3), dtype=complex), "dtype"),
        (np.array([[0.0, 0.0, 0.0], [1.0, np.nan, 0.0], [2.0, 2.0, 0.0]]), "row 1"),
        (np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 2.0]]), "agents 1 and 2"),
    ],
)
def test_bad_init_raises_value_error_naming_the_problem(init, message):
    with pytest.raises(ValueError, match=message):
        flocksweep.run(init=init, t_end=0.1)


def test_bad_frame_and_n_mismatch():
    pd = pytest.importorskip("pandas")
    with pytest.raises(ValueError, match="no column theta"):
        flocksweep.run(init=pd.DataFrame({"x": [0.0, 1.0], "y": [0.0, 1.0]}), t_end=0.1)
    with pytest.raises(ValueError, match="n=4 disagrees with init, which has 3 agents"):
        flocksweep.run(n=4, init=random_init(3), t_end=0.1)


def test_bad_parameters_raise_spec_error_as_the_cli_says(cli, tmp_path):
    with pytest.raises(flocksweep.SpecError) as e:
        flocksweep.run(r=-1.0)
    assert isinstance(e.value, ValueError)
    p = cli("run", "--r", -1.0, "--out", tmp_path / "x", check=False)
    assert p.returncode == 2
    # The CLI spells the parameter as its flag; the rest of the message is the same.
    assert p.stderr.strip() == f"error: --{e.value}"
    assert not (tmp_path / "x").exists()
    with pytest.raises(flocksweep.SpecError, match="model"):
        flocksweep.run(model="nope")
    with pytest.raises(flocksweep.SpecError, match="record_every=0"):
        flocksweep.run(record_every=0)
    with pytest.raises(TypeError, match="'radius'"):
        flocksweep.run(radius=1.0)
    # A value of the wrong type is named with its type, not as if the number were refused.
    with pytest.raises(flocksweep.SpecError, match=r"n = '50' \(a str\): must be a whole number >= 2"):
        flocksweep.run(n="50")
    with pytest.raises(flocksweep.SpecError, match=r"k = None \(a NoneType\): give a number"):
        flocksweep.run(k=None)


def test_the_gil_is_released_while_the_engine_runs():
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        time.sleep(0.05)
        start = time.perf_counter()
        r = flocksweep.run(n=200, t_end=500.0)
        end = time.perf_counter()
    finally:
        stop.set()
        t.join()
    during = [x for x in ticks if start < x < end]
    assert r.observables["status"] == "ok"
    # The run takes about a second (0.2 s at least on fast machines); holding the GIL would
    # leave the counter at ~0.
    assert end - start > 0.2, "the run is too short to tell"
    assert len(during) >= 20, f"{len(during)} ticks in {end - start:.2f} s"


def test_ctrl_c_stops_a_run():
    code = textwrap.dedent("""
        import signal, sys, time, flocksweep
        # A child started from a non-interactive shell's background job inherits SIGINT ignored.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        print("ready", flush=True)
        try:
            flocksweep.run(n=300, t_end=2000.0)
        except KeyboardInterrupt:
            print("interrupted", time.time(), flush=True)
            sys.exit(42)
        print("finished", flush=True)
    """)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "ready"
    time.sleep(1.0)
    sent = time.time()
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=60)
    assert child.returncode == 42, (out, err)
    assert out.split()[0] == "interrupted"
    assert float(out.split()[1]) - sent < 2.0
    assert err == ""


def test_the_heading_spread_between_clusters_and_the_trend_are_in_runs_and_summaries(
    small_spec, tmp_path
):
    """`cluster_heading_spread` and `theta_err_trend` (MODEL.md §3.4, §3.6) reach Python: in
    a run's observables, in `runs` and, with their statistics, in `summary`."""
    r = flocksweep.run(n=30, l=5.0, k=1.0, t_end=5.0)
    spread = r.observables["cluster_heading_spread"]
    assert 0.0 <= spread <= 1.0
    if r.observables["clusters"] == 1:
        assert spread == 0.0
    assert r.observables["theta_err_trend"] is None or r.observables["theta_err_trend"] >= 0
    s = flocksweep.sweep(small_spec, out=tmp_path / "s", progress=False)
    for name in ("cluster_heading_spread", "theta_err_trend"):
        assert name in s.runs.column_names
        assert f"{name}_mean" in s.summary.column_names and f"{name}_sem" in s.summary.column_names
