"""One sweep session behind both front ends: `flocksweep sweep` and `flocksweep.sweep` print
the same lines for the same sweep, and `sweep(kernel=...)` pins a kernel family."""

import json
import re

import pyarrow.parquet as pq
import pytest

import flocksweep
from conftest import SMALL_SPEC
from test_sweep import REFINE_SPEC

# The command line's progress counter (a non-terminal stderr): jobs done with rates and
# times. Python draws a tqdm bar instead, so these are the lines the two do not share.
COUNTER = re.compile(
    r"^(level \d+/\d+: )?\d+/\d+ jobs done, \d+ failed, [\d.-]+ jobs/s(, elapsed \S+)?, time left \S+$"
)


def cli_lines(cli, *args):
    """The event lines `flocksweep sweep ARGS` prints on a non-terminal stderr."""
    p = cli("sweep", *args, env={"CI": "1"})
    return [line for line in p.stderr.splitlines() if line and not COUNTER.match(line)]


def py_lines(spec, **kwargs):
    """The lines `flocksweep.sweep(spec, **kwargs)` hands to a progress callable."""
    seen = []
    flocksweep.sweep(spec, progress=seen.append, **kwargs)
    return [p.line for p in seen if p.line is not None]


def test_a_progress_callable_gets_the_counts_the_bar_shows(small_spec, tmp_path):
    seen = []
    flocksweep.sweep(small_spec, out=tmp_path / "counts", threads=2, progress=seen.append)
    counts = [p for p in seen if p.line is None]
    assert counts, seen
    done = [p.done for p in counts]
    assert done == sorted(done), "done never goes back"
    last = counts[-1]
    assert (last.done, last.failed) == (last.total, 0), last
    assert last.rate is not None and last.rate > 0, last
    assert last.eta_s == 0, "nothing is left once every job is done"
    # str() is the command line's counter line for a count, the event's line for a line.
    assert COUNTER.match(str(last)), str(last)
    lines = [p for p in seen if p.line is not None]
    assert any(str(p).startswith("wrote ") for p in lines), lines


def normalized(lines, dir):
    """The lines with the output folder as <out> and a moved-aside folder's time stamp as
    <stamp>, so that two folders' lines compare."""
    text = "\n".join(lines).replace(str(dir), "<out>")
    return re.sub(r"<out>\.old-\d+(-\d+)?", "<out>.old-<stamp>", text).splitlines()


def test_a_refining_sweep_prints_the_same_lines_in_the_cli_and_python(cli, tmp_path):
    spec = tmp_path / "refine.toml"
    spec.write_text(REFINE_SPEC)
    ours = normalized(py_lines(spec, out=tmp_path / "py", threads=2), tmp_path / "py")
    theirs = normalized(
        cli_lines(cli, spec, "--out", tmp_path / "cli", "--threads", 2), tmp_path / "cli"
    )
    assert ours == theirs
    # The events behind them, in order: each level started (level 2 again when found
    # finished), levels 0 and 1 finished with their mesh and figures, then the final files
    # and figures.
    starts = [line[:9] for line in ours if re.match(r"level \d/2: \d+ jobs, ", line)]
    assert starts == ["level 0/2", "level 1/2", "level 2/2", "level 2/2"], ours
    for level in (0, 1):
        finished = [line for line in ours if line.startswith(f"level {level} of 2 finished")]
        assert len(finished) == 1, ours
        assert "<out>/mesh.parquet, <out>/figures/" in finished[0], finished
    assert "wrote <out>/runs.parquet and <out>/summary.parquet" in ours
    assert any(re.match(r"wrote <out>/mesh\.parquet \(\d+ of the full mesh's 162 jobs", line)
               for line in ours), ours
    assert ours[-1].startswith("wrote <out>/figures/"), ours
    # Python redraws the figures after each level as the command line does.
    assert sorted(p.name for p in (tmp_path / "py" / "figures").iterdir()) == sorted(
        p.name for p in (tmp_path / "cli" / "figures").iterdir()
    )


def test_a_folder_moved_aside_prints_the_same_lines(cli, tmp_path, small_spec):
    changed = tmp_path / "changed.toml"
    changed.write_text(SMALL_SPEC.replace("t_end = 2.0", "t_end = 1.0"))
    folders = {}
    for who in ("py", "cli"):
        folders[who] = tmp_path / who
        cli("sweep", small_spec, "--out", folders[who], "--progress", "none", "--no-plot")
    ours = normalized(py_lines(changed, out=folders["py"], force=True), folders["py"])
    theirs = normalized(
        cli_lines(cli, changed, "--out", folders["cli"], "--force"), folders["cli"]
    )
    assert ours == theirs
    assert ours[0] == "moved the earlier folder aside to <out>.old-<stamp>", ours
    assert ours[1] == "wrote <out>/runs.parquet and <out>/summary.parquet", ours


def test_a_refused_folder_names_the_keyword_not_the_flag(tmp_path, small_spec):
    d = tmp_path / "s"
    flocksweep.sweep(small_spec, out=d, progress=False)
    changed = tmp_path / "changed.toml"
    changed.write_text(SMALL_SPEC.replace("seed = 7", "seed = 8"))
    with pytest.raises(flocksweep.SpecError) as e:
        flocksweep.sweep(changed, out=d, progress=False)
    assert "force=True" in str(e.value) and "--force" not in str(e.value), e.value


def test_sweep_takes_a_kernel_by_name(tmp_path, small_spec):
    d = tmp_path / "portable"
    s = flocksweep.sweep(small_spec, out=d, kernel="portable", progress=False)
    meta = pq.read_metadata(d / "runs.parquet").metadata
    assert json.loads(meta[b"flocksweep.provenance"])["kernel"] == "portable"
    assert s.outcome["finalized"]
    # The default detects one; it is one of the names sweep() takes.
    auto = tmp_path / "auto"
    flocksweep.sweep(small_spec, out=auto, progress=False)
    meta = pq.read_metadata(auto / "runs.parquet").metadata
    assert json.loads(meta[b"flocksweep.provenance"])["kernel"] in flocksweep.kernels()


def test_an_unknown_kernel_is_a_value_error_naming_the_keyword(tmp_path, small_spec):
    out = tmp_path / "never"
    unknown = "no-such-kernel"
    assert unknown not in flocksweep.kernels()
    with pytest.raises(ValueError, match=rf'^kernel="{unknown}": not a kernel \(auto, '):
        flocksweep.sweep(small_spec, out=out, kernel=unknown, progress=False)
    assert not out.exists(), "nothing is written"


def test_status_gives_the_command_line_s_time_left_on_three_kinds_of_folder(cli, tmp_path):
    """A plain folder half done (one shard of two), a refining one stopped after level 0, and
    the same finished: `status()["eta_s"]` is the time `flocksweep status` prints."""

    def cli_time_left(d):
        out = cli("status", d).stdout
        line = next(l for l in out.splitlines() if l.startswith("estimated time left: "))
        return line[len("estimated time left: "):]

    def py_time_left(d):
        eta = flocksweep.status(d)["eta_s"]
        return "0 (every job is done)" if eta == 0 else flocksweep._ext.format_secs(eta)

    plain = tmp_path / "plain.toml"
    plain.write_text(REFINE_SPEC.split("[refine]")[0])
    half = tmp_path / "half"
    cli("sweep", plain, "--out", half, "--shard", "1/2", "--no-plot", "--progress", "none")
    said = cli_time_left(half)
    assert said.split(" ")[0] == py_time_left(half) and not said.startswith("0 "), said

    refining = tmp_path / "refine.toml"
    refining.write_text(REFINE_SPEC)
    levels = tmp_path / "levels"
    cli("sweep", refining, "--out", levels, "--one-level", "--no-plot", "--progress", "none")
    said = cli_time_left(levels)
    assert said.split(" ")[0] == py_time_left(levels), said
    assert "of the levels after it" in said, said

    cli("sweep", refining, "--out", levels, "--no-plot", "--progress", "none")
    assert cli_time_left(levels) == py_time_left(levels) == "0 (every job is done)"
