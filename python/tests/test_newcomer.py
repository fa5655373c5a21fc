"""What a newcomer meets in Python, worded as the command line words it: the nearest name for a
typo, repeated points refused, a replay compared with its row, and status warnings."""

import shutil
import warnings

import pytest

import flocksweep


def test_a_mistyped_keyword_or_spec_key_gets_the_nearest_name(tmp_path):
    with pytest.raises(TypeError, match=r"unexpected keyword argument 't_ned'; did you mean `t_end`\?"):
        flocksweep.run(t_ned=5.0)
    spec = {"version": 1, "name": "typo", "realizations": 1, "model": {"K": 0.5}}
    with pytest.raises(flocksweep.SpecError, match=r"model\.K = 0\.5: unknown parameter; did you mean `k`\?"):
        flocksweep.sweep(spec, out=tmp_path / "typo", progress=False)
    top = {"version": 1, "name": "typo", "relizations": 1}
    with pytest.raises(flocksweep.SpecError, match=r"did you mean `realizations`\?"):
        flocksweep.plan(top)
    assert not (tmp_path / "typo").exists()


def test_repeated_values_on_an_axis_are_refused_naming_the_axis_and_value(tmp_path):
    spec = {"version": 1, "name": "twice", "realizations": 1,
            "model": {"n": 10, "t_end": 1.0}, "grid": {"r": [1.0, 1.0]}}
    with pytest.raises(flocksweep.SpecError, match=r"grid\.r = \[1\.0, 1\.0\]: the axis r holds 1 twice"):
        flocksweep.sweep(spec, out=tmp_path / "twice", progress=False)
    assert not (tmp_path / "twice").exists()


def test_a_replay_says_whether_it_matches_the_row(tmp_path, small_spec):
    swept = flocksweep.sweep(small_spec, out=tmp_path / "small", progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run = swept.replay(1, 1)
    assert run.matches_sweep is True
    assert flocksweep.run(n=10, t_end=0.5).matches_sweep is None


def test_status_warns_of_another_sweeps_part(tmp_path, small_spec):
    mine = flocksweep.sweep(small_spec, out=tmp_path / "mine", progress=False)
    other = flocksweep.sweep(small_spec.read_text().replace("seed = 7", "seed = 8"),
                             out=tmp_path / "other", progress=False)
    part = next((other.dir / "parts").iterdir())
    shutil.copy(part, mine.dir / "parts" / part.name)
    with pytest.warns(RuntimeWarning, match="is a job of this folder's spec"):
        report = flocksweep.status(mine.dir)
    assert len(report["warnings"]) == 1
    assert "refuse the folder" in report["warnings"][0]
