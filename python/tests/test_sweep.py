"""flocksweep.sweep against `flocksweep sweep`: same files, same values, resume both ways."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pyarrow.parquet as pq
import pytest

import flocksweep
from conftest import SMALL_SPEC


def values(table):
    """The table without its wall-clock columns, which differ between any two runs."""
    return table.select([c for c in table.column_names if "wall" not in c])


def test_sweep_equals_the_cli_value_for_value(cli, tmp_path, small_spec):
    s = flocksweep.sweep(small_spec, out=tmp_path / "py", progress=False)
    cli("sweep", small_spec, "--out", tmp_path / "cli", "--progress", "none")
    assert s.outcome["finalized"] and s.outcome["ran"] == 8
    for name in ("runs.parquet", "summary.parquet"):
        ours = pq.read_table(tmp_path / "py" / name)
        theirs = pq.read_table(tmp_path / "cli" / name)
        assert ours.schema.remove_metadata() == theirs.schema.remove_metadata()
        assert values(ours).equals(values(theirs)), name
    # The same files: spec, parts, final files and figures.
    def files(d):
        return sorted(p.relative_to(d).parts[0] for p in d.iterdir())
    assert files(tmp_path / "py") == files(tmp_path / "cli")
    assert sorted(os.listdir(tmp_path / "py" / "figures")) == \
        sorted(os.listdir(tmp_path / "cli" / "figures"))
    assert (tmp_path / "py" / "spec.toml").read_text() == small_spec.read_text()
    # The tables handed over equal the files, and convert without fuss.
    assert s.runs.equals(pq.read_table(tmp_path / "py" / "runs.parquet"))
    assert s.summary.num_rows == 4 and s.runs.num_rows == 8
    assert s.mesh is None
    assert len(s.runs.to_pandas()) == 8
    pl = pytest.importorskip("polars")
    assert pl.from_arrow(s.summary).height == 4


def test_a_folder_the_cli_left_unfinished_resumes_in_python(cli, tmp_path, small_spec):
    d = tmp_path / "sweep"
    # The CLI's full-disk simulation: the second checkpoint write fails.
    p = cli("sweep", small_spec, "--out", d, "--progress", "none", "--batch-size", "3",
            "--threads", "1", check=False, env={"FLOCKSWEEP_FAIL_AFTER_CHECKPOINTS": "1"})
    assert p.returncode != 0
    before = flocksweep.status(d)
    assert 0 < before["done"] < 8 and not before["finalized"]
    with pytest.raises(FileNotFoundError, match="not written yet"):
        flocksweep.load(d).runs
    s = flocksweep.sweep(small_spec, out=d, progress=False)
    assert s.outcome["ran"] == 8 - before["done"]
    assert flocksweep.status(d)["finalized"]
    fresh = flocksweep.sweep(small_spec, out=tmp_path / "fresh", progress=False)
    assert values(s.runs).equals(values(fresh.runs))


INTERRUPTED = textwrap.dedent("""
    import signal, sys, time, flocksweep
    # A child started from a non-interactive shell's background job inherits SIGINT ignored.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    print("ready", flush=True)
    try:
        flocksweep.sweep(sys.argv[1], out=sys.argv[2], threads=2, progress=False)
    except KeyboardInterrupt as e:
        print("interrupted", time.time(), e, flush=True)
        sys.exit(42)
    print("finished", flush=True)
""")


def slow_spec(realizations):
    """`realizations` × 4 jobs of N = 200 over 6,000 steps, each well under a second."""
    return SMALL_SPEC.replace('name = "small"', 'name = "slow"').replace(
        "n = 20", "n = 200").replace("t_end = 2.0", "t_end = 60.0").replace(
        "realizations = 2", f"realizations = {realizations}")


def test_ctrl_c_saves_finished_jobs_and_the_cli_resumes(cli, tmp_path):
    # The interrupt comes 1.5 s after the sweep starts writing, and should find some jobs
    # saved and some not. 64 jobs take a few seconds on two idle cores; a machine fast
    # enough to finish them first gets twice the jobs, in a new folder, up to 512.
    for realizations in (16, 32, 64, 128):
        spec = tmp_path / f"slow-{realizations}.toml"
        spec.write_text(slow_spec(realizations))
        d = tmp_path / f"sweep-{realizations}"
        child = subprocess.Popen([sys.executable, "-c", INTERRUPTED, str(spec), str(d)],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert child.stdout.readline().strip() == "ready"
        # Wait until the sweep has started writing, then a little more so that jobs finish.
        deadline = time.time() + 30
        while not (d / "parts").exists() and time.time() < deadline:
            time.sleep(0.05)
        time.sleep(1.5)
        sent = time.time()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
        if child.returncode == 0 and out.split() == ["finished"]:
            continue  # It finished before the signal: nothing was left to interrupt.
        break
    total = 4 * realizations
    assert child.returncode == 42, (out, err)
    words = out.split()
    assert words[0] == "interrupted", out
    assert float(words[1]) - sent < 2.0, f"KeyboardInterrupt {float(words[1]) - sent:.2f} s after SIGINT"
    assert "flocksweep.sweep() again" in out
    st = flocksweep.status(d)
    assert 0 < st["done"] < st["total"] == total, st
    assert not (d / "runs.parquet").exists()
    # The CLI resumes the folder and runs only what is missing.
    p = cli("sweep", spec, "--out", d, "--progress", "none", "--no-plot")
    assert flocksweep.status(d)["finalized"]
    assert len(pq.read_table(d / "runs.parquet")) == total
    del p


def test_a_keyboard_interrupt_in_the_progress_callback_is_ctrl_c(tmp_path, monkeypatch):
    # Python runs a pending signal's handler in the next Python code that runs, which during
    # a sweep is often the progress callback: the KeyboardInterrupt it raises there is Ctrl-C.
    spec = tmp_path / "slow.toml"
    spec.write_text(slow_spec(16))
    d = tmp_path / "sweep"

    def interrupt(self, kind, a, b):
        if kind == "jobs":
            raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(flocksweep._Progress, "__call__", interrupt)
        with pytest.raises(KeyboardInterrupt, match=r"call flocksweep.sweep\(\) again"):
            flocksweep.sweep(spec, out=d, threads=2, progress=False)
    st = flocksweep.status(d)
    assert 0 < st["done"] < st["total"] == 64, st
    assert not (d / "runs.parquet").exists()
    s = flocksweep.sweep(spec, out=d, progress=False)
    assert s.outcome["ran"] == 64 - st["done"] and s.outcome["finalized"]


def test_a_broken_progress_callback_loses_no_results(tmp_path, monkeypatch, small_spec):
    def broken(self, kind, a, b):
        if kind == "jobs":
            raise ValueError("the bar broke")

    monkeypatch.setattr(flocksweep._Progress, "__call__", broken)
    with pytest.raises(ValueError, match="the bar broke"):
        flocksweep.sweep(small_spec, out=tmp_path / "s", progress=False)
    assert flocksweep.status(tmp_path / "s")["finalized"]


def test_bad_specs_raise_spec_error_with_the_cli_message(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL_SPEC.replace("r = [1.0, 2.5]", "r = [1.0, -2.5]"))
    with pytest.raises(flocksweep.SpecError) as e:
        flocksweep.sweep(bad, out=tmp_path / "py")
    p = cli("sweep", bad, "--out", tmp_path / "cli", check=False)
    assert p.returncode == 2
    assert p.stderr.strip() == f"error: {e.value}"
    assert "bad.toml" in str(e.value) and "-2.5" in str(e.value)
    assert not (tmp_path / "py").exists() and not (tmp_path / "cli").exists()
    # TOML text and dicts name themselves.
    with pytest.raises(flocksweep.SpecError, match="<string>"):
        flocksweep.plan("version = 1\nname = 3\n")
    with pytest.raises(flocksweep.SpecError, match="<dict>"):
        flocksweep.plan({"version": 1, "name": "x", "grid": {"nope": [1.0]}})
    with pytest.raises(flocksweep.SpecError, match="threads=0"):
        flocksweep.sweep(SMALL_SPEC, out=tmp_path / "t0", threads=0)
    assert not (tmp_path / "t0").exists()
    with pytest.raises(flocksweep.SpecError, match="not a sweep folder"):
        flocksweep.status(tmp_path)


def test_a_changed_spec_is_refused_and_force_moves_the_folder_aside(tmp_path, small_spec):
    d = tmp_path / "s"
    flocksweep.sweep(small_spec, out=d, progress=False)
    changed = SMALL_SPEC.replace("seed = 7", "seed = 8")
    with pytest.raises(flocksweep.SpecError, match="force"):
        flocksweep.sweep(changed, out=d, progress=False)
    s = flocksweep.sweep(changed, out=d, force=True, progress=False)
    assert s.outcome["moved_aside"] is not None
    assert os.path.isdir(s.outcome["moved_aside"])


SMALL_DICT = {
    "version": 1,
    "name": "small",
    "description": "pytest: a tiny K–r grid",
    "seed": 7,
    "realizations": 2,
    "model": {"n": 20, "l": 5.0, "t_end": 2.0},
    "grid": {"r": [1.0, 2.5], "k": [0.0, 1.0]},
}


def test_text_dict_and_path_are_one_spec(tmp_path, small_spec):
    by_path = flocksweep.plan(small_spec)
    by_text = flocksweep.plan(SMALL_SPEC)
    by_dict = flocksweep.plan(SMALL_DICT)
    for p in (by_path, by_text, by_dict):
        p.pop("spec_hash")
    assert by_path == by_text == by_dict
    assert by_path["jobs"] == 8 and by_path["axes"] == {"r": [1.0, 2.5], "k": [0.0, 1.0]}
    # A folder made from a dict resumes (and is complete) under the file.
    d = tmp_path / "s"
    flocksweep.sweep(SMALL_DICT, out=d, progress=False)
    again = flocksweep.sweep(small_spec, out=d, progress=False)
    assert again.outcome["ran"] == 0 and again.outcome["done"] == 8


def test_a_dict_spec_takes_numpy_arrays_scalars_and_tuples(tmp_path, small_spec):
    np = pytest.importorskip("numpy")
    spec = {
        "version": np.int64(1),
        "name": "small",
        "description": "pytest: a tiny K–r grid",
        "seed": np.uint32(7),
        "realizations": np.int32(2),
        "model": {"n": np.int64(20), "l": np.float64(5.0), "t_end": 2.0},
        "grid": {"r": np.array([1.0, 2.5]), "k": (np.float64(0.0), 1.0)},
    }
    from_numpy = flocksweep.sweep(spec, out=tmp_path / "numpy", progress=False)
    from_toml = flocksweep.sweep(small_spec, out=tmp_path / "toml", progress=False)
    for table in ("runs", "summary"):
        ours, theirs = getattr(from_numpy, table), getattr(from_toml, table)
        assert values(ours).equals(values(theirs)), table
    # Anything else is refused, naming the key and the type given.
    with pytest.raises(flocksweep.SpecError, match=r"grid\.r = \{.*a set is not a spec value"):
        flocksweep.plan(dict(spec, grid={"r": {1.0, 2.5}}))
    with pytest.raises(flocksweep.SpecError, match=r"model\.n = None: a NoneType"):
        flocksweep.plan(dict(spec, model={"n": None}))


def test_progress_false_prints_nothing(tmp_path, small_spec, capfd):
    flocksweep.sweep(small_spec, out=tmp_path / "q", progress=False)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_progress_draws_a_tqdm_bar(tmp_path, small_spec, capfd):
    pytest.importorskip("tqdm")
    flocksweep.sweep(small_spec, out=tmp_path / "q", progress=True)
    _, err = capfd.readouterr()
    assert "8/8" in err


def test_load_reads_a_cli_folder(cli, tmp_path, small_spec):
    d = tmp_path / "cli"
    cli("sweep", small_spec, "--out", d, "--progress", "none", "--no-plot")
    s = flocksweep.load(d)
    assert s.outcome is None and s.name == "small"
    assert s.runs.equals(pq.read_table(d / "runs.parquet"))
    st = s.status()
    assert (st["done"], st["total"], st["failed"], st["finalized"]) == (8, 8, 0, True)


REFINE_SPEC = """
version = 1
name = "refine_py"
seed = 5
realizations = 2
[model]
n = 20
t_end = 5.0
[grid]
r = { linspace = [0.5, 5.0, 9] }
k = { linspace = [0.0, 2.0, 9] }
[refine]
levels = 2
halo = 0
[[refine.on]]
obs = "theta_err"
threshold = 1e-5
"""


def test_a_refining_sweep_equals_the_cli_and_hands_over_its_mesh(cli, tmp_path):
    spec = tmp_path / "refine.toml"
    spec.write_text(REFINE_SPEC)
    s = flocksweep.sweep(spec, out=tmp_path / "py", progress=False)
    cli("sweep", spec, "--out", tmp_path / "cli", "--progress", "none", "--no-plot")
    assert s.outcome["finalized"]
    for name in ("runs.parquet", "summary.parquet", "mesh.parquet"):
        ours = pq.read_table(tmp_path / "py" / name)
        theirs = pq.read_table(tmp_path / "cli" / name)
        assert values(ours).equals(values(theirs)), name
    mesh = s.mesh
    assert mesh is not None and mesh.equals(pq.read_table(tmp_path / "py" / "mesh.parquet"))
    # Every point of the 9 × 9 mesh; fewer of them computed than the mesh has.
    assert mesh.num_rows == 81
    computed = mesh.column("computed").to_pylist()
    assert 0 < sum(computed) < 81
    assert s.summary.num_rows == sum(computed)
    assert "level" in s.summary.column_names


def test_load_shows_a_refining_sweep_as_far_as_its_levels_have_got(cli, tmp_path):
    spec = tmp_path / "refine.toml"
    spec.write_text(REFINE_SPEC)
    folder = tmp_path / "partial"
    cli("sweep", spec, "--out", folder, "--one-level", "--progress", "none", "--no-plot")
    s = flocksweep.load(folder)
    mesh = s.mesh
    assert mesh is not None and mesh.num_rows == 81
    meta = pq.read_metadata(folder / "mesh.parquet").metadata
    assert meta[b"flocksweep.mesh_level"] == b"0"
    assert meta[b"flocksweep.mesh_complete"] == b"false"
    levels = {lv for lv in mesh.column("level").to_pylist() if lv is not None}
    assert levels == {0}
    # Every value has its interval, and a computed point's contains its value.
    for row in mesh.to_pylist():
        if row["computed"] and row["sync_fraction"] is not None:
            assert row["sync_fraction_lo"] <= row["sync_fraction"] <= row["sync_fraction_hi"]
    with pytest.raises(FileNotFoundError, match="not written yet"):
        s.runs
