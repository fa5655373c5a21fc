"""Sweep.replay against the sweep's rows and against `flocksweep replay`: value for value."""

import json
import math
import struct

import pyarrow.parquet as pq
import pytest

import flocksweep


def bits(x):
    return struct.pack("<d", x)


def assert_row(observables, row):
    """Every column of the row but wall_s equals the replay's value (floats by their bits); a
    null is null or left out, as the engine's observable table says for the model."""
    for column, value in row.items():
        if column == "wall_s":
            continue
        if value is None:
            assert observables.get(column) is None, column
        elif isinstance(value, float):
            got = observables[column]
            assert bits(float(got)) == bits(value) or (math.isnan(got) and math.isnan(value)), \
                f"{column}: {got!r} against the row's {value!r}"
        else:
            assert observables[column] == value, column


@pytest.fixture
def swept(tmp_path, small_spec):
    return flocksweep.sweep(small_spec, out=tmp_path / "small", progress=False)


def test_replayed_jobs_equal_their_rows(swept):
    rows = pq.read_table(swept.dir / "runs.parquet").to_pylist()
    for point, realization in [(0, 0), (1, 1), (3, 0)]:
        row = next(r for r in rows if (r["point"], r["realization"]) == (point, realization))
        run = swept.replay(point, realization, record_every=50)
        assert_row(run.observables, row)
        assert run.observables["job_key"] == row["job_key"]
        assert run.steps == [0, 50, 100, 150, 200]
        by_key = swept.replay(key=row["job_key"])
        assert_row(by_key.observables, row)


def test_a_replay_equals_the_command_lines(cli, swept, tmp_path):
    run = swept.replay(2, 1)
    out = tmp_path / "cli-replay"
    cli("replay", swept.dir, "--point", 2, "--realization", 1, "--out", out)
    theirs = json.loads((out / "observables.json").read_text())
    ours = dict(run.observables)
    for record in (ours, theirs):
        record.pop("wall_s")
        record.pop("kernel")
    assert ours == theirs
    assert pq.read_table(out / "states.parquet").equals(run.states)


def test_bad_input_names_the_keyword_and_value(swept):
    with pytest.raises(flocksweep.SpecError, match=r"point=9: .*points are 0 to 3"):
        swept.replay(9)
    with pytest.raises(flocksweep.SpecError, match=r"realization=2: .*realizations are 0 to 1"):
        swept.replay(0, 2)
    with pytest.raises(flocksweep.SpecError, match='key="xyz": not a job key'):
        swept.replay(key="xyz")
    with pytest.raises(flocksweep.SpecError, match="no job with key"):
        swept.replay(key="0" * 32)
    with pytest.raises(TypeError, match="not both"):
        swept.replay(0, key="0" * 32)
