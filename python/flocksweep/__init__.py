"""The flocksweep engine in-process: single runs and resumable sweeps of the Sar & Ghosh
flocking–swarming model, with results as pyarrow Tables.

>>> import flocksweep
>>> r = flocksweep.run(n=20, t_end=1.0)
>>> r.observables["status"]
'ok'

Everything is computed by the Rust engine (the extension module ``flocksweep._flocksweep``)
through the same library entry points as the ``flocksweep`` command line, so folders are
shared: a sweep started by one resumes in the other.
"""

from __future__ import annotations

import inspect
import json
import os
import sys
import warnings
from pathlib import Path
from typing import Any, Callable, Dict, NamedTuple, Optional, Tuple, Union

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from . import _flocksweep as _ext
from ._flocksweep import SpecError, __version__

__all__ = [
    "Progress",
    "Run",
    "Sweep",
    "SpecError",
    "kernels",
    "load",
    "plan",
    "run",
    "status",
    "sweep",
]

# The engine's parameter table: (name, kind, default, help) per row. `run`'s signature and
# defaults come from it, never from a copy here.
_PARAMS = _ext.param_table()
_PARAM_NAMES = tuple(row[0] for row in _PARAMS)
_DEFAULTS = {row[0]: row[2] for row in _PARAMS}


class Run:
    """One simulation: ``observables`` (the keys and values of ``observables.json``) and the
    recorded ``states`` (a pyarrow Table with the columns of ``states.parquet``)."""

    def __init__(self, observables: Dict[str, Any], states: pa.Table) -> None:
        self.observables = observables
        self.states = states
        #: For a replay (:meth:`Sweep.replay`): whether the record equals the sweep's row bit
        #: for bit; None for a run, or where the sweep has no row to compare.
        self.matches_sweep: Optional[bool] = None

    @property
    def steps(self) -> list:
        """The recorded steps, ascending (step 0 and the final step always)."""
        return pc.unique(self.states["step"]).to_pylist()

    def positions(self, step: Optional[int] = None) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, theta) of every agent at a recorded ``step`` (default: the final one), as
        float64 numpy arrays in agent order."""
        steps = self.steps
        if step is None:
            step = steps[-1]
        if step not in steps:
            shown = steps if len(steps) <= 8 else steps[:4] + ["…"] + steps[-3:]
            raise KeyError(
                f"step {step} was not recorded (recorded: {shown}); pass record_every to run()"
            )
        rows = self.states.filter(pc.equal(self.states["step"], step))
        return tuple(rows[c].to_numpy() for c in ("x", "y", "theta"))  # type: ignore[return-value]

    def __repr__(self) -> str:
        o = self.observables
        return f"Run(n={o.get('n')}, t_end={o.get('t_end')}, status={o.get('status')!r})"


def _init_columns(init: Any, model: str) -> Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]:
    """x, y and theta (None for a two-column aggregation state) as float64 arrays."""
    need_theta = model in _ext.heading_models()
    columns = getattr(init, "columns", None)
    if columns is not None and not isinstance(init, np.ndarray):
        names = [str(c) for c in columns]
        wanted = ["x", "y", "theta"] if need_theta or "theta" in names else ["x", "y"]
        missing = [c for c in wanted if c not in names]
        if missing:
            raise ValueError(
                f"init: the frame has no column {', '.join(missing)} (columns: {names})"
            )
        arrays = [np.asarray(init[c]) for c in wanted]
    else:
        a = np.asarray(init)
        shapes = "N × 3 (x, y, theta)" if need_theta else "N × 2 (x, y) or N × 3 (x, y, theta)"
        if a.ndim != 2 or a.shape[1] not in ((3,) if need_theta else (2, 3)):
            raise ValueError(f"init: shape {a.shape}: the {model} model needs {shapes}")
        arrays = [a[:, i] for i in range(a.shape[1])]
    out = []
    for name, col in zip(("x", "y", "theta"), arrays):
        if col.dtype.kind not in "iuf":
            raise ValueError(
                f"init: column {name} has dtype {col.dtype}: give real numbers (float or int)"
            )
        out.append(np.ascontiguousarray(col, dtype=np.float64))
    return out[0], out[1], (out[2] if len(out) == 3 else None)


def run(
    *,
    seed: int = 0,
    realization: int = 0,
    record_every: Optional[int] = None,
    init: Any = None,
    kernel: Optional[str] = None,
    **params: Any,
) -> Run:
    """Runs one simulation (as ``flocksweep run`` does) and returns a :class:`Run`.

    The model parameters are keywords named as in specs ({params}), with the engine's
    defaults. ``init`` is an initial condition: a numpy array N × 3 (x, y, theta),
    or N × 2 for the aggregation model, or a pandas/polars frame with columns x, y, theta; it
    sets N. ``record_every`` also records the state every that many steps (step 0 and the
    final step always are). ``kernel``: ``"auto"`` (default) or a family :func:`kernels`
    names. Ctrl-C stops the run and raises ``KeyboardInterrupt``.
    """
    unknown = [k for k in params if k not in _PARAM_NAMES]
    if unknown:
        hint = _ext.did_you_mean(unknown[0], list(_PARAM_NAMES))
        raise TypeError(f"run() got an unexpected keyword argument {unknown[0]!r}{hint}")
    columns = None
    if init is not None:
        columns = _init_columns(init, str(params.get("model", _DEFAULTS["model"])))
    text, states = _ext.run_one(params, seed, realization, record_every, columns, kernel)
    return Run(json.loads(text), states)


def _run_signature() -> inspect.Signature:
    kw = inspect.Parameter.KEYWORD_ONLY
    own = inspect.signature(run).parameters
    table = [inspect.Parameter(name, kw, default=_DEFAULTS[name]) for name in _PARAM_NAMES]
    rest = [p for name, p in own.items() if name != "params"]
    return inspect.Signature(table + rest, return_annotation="Run")


run.__signature__ = _run_signature()  # type: ignore[attr-defined]
# The parameters' names in the docstring, from the same table.
run.__doc__ = (run.__doc__ or "").replace(
    "{params}", ", ".join(f"``{name}``" for name in _PARAM_NAMES)
)


def kernels() -> dict:
    """The engine's kernel families, in its order, each mapped to whether this CPU runs it
    (``{"portable": True, "avx2": True, "avx512": False}`` on an AVX2 machine); ``kernel=``
    of :func:`run` and :func:`sweep` takes any name here that maps to True, or ``"auto"``."""
    return {name: runs for name, _needs, runs in _ext.kernel_table()}

SpecLike = Union[str, "os.PathLike[str]", Dict[str, Any]]


def _plain(value: Any, key: str) -> Any:
    """A dict spec's value as JSON can write it: numpy arrays (any shape) and tuples become
    lists, numpy scalars Python numbers; tables are walked key by key. Anything else raises
    SpecError naming the key and the type given."""
    where = key or "the spec"
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise SpecError(f"{where}: key {k!r} is a {type(k).__name__}; keys are strings")
            out[k] = _plain(v, f"{key}.{k}" if key else k)
        return out
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), key)
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{key}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, (bool, int, float, str)):
        return value
    raise SpecError(f"{where} = {value!r}: a {type(value).__name__} is not a spec value "
                    "(give numbers, strings, lists, tuples, numpy arrays or tables)")


def _spec_source(spec: SpecLike) -> Tuple[Optional[str], Optional[str], str]:
    """(path, TOML text, the name used in messages) of a spec given as a path, TOML text or
    a dict."""
    if isinstance(spec, dict):
        text = _ext.toml_from_json(json.dumps(_plain(spec, "")))
        return None, text, "<dict>"
    if isinstance(spec, os.PathLike):
        return os.fspath(spec), None, os.fspath(spec)
    if isinstance(spec, str):
        if os.path.exists(spec) or ("\n" not in spec and "=" not in spec):
            return spec, None, spec
        return None, spec, "<string>"
    raise TypeError(f"spec: give a path, TOML text or a dict, not {type(spec).__name__}")


def _tqdm_class() -> Any:
    """tqdm's widget bar in a Jupyter kernel (None there without ipywidgets: a text bar would
    write carriage returns into the notebook), its text bar elsewhere, None without tqdm."""
    try:
        import tqdm  # noqa: F401
    except ImportError:
        return None
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None  # type: ignore[attr-defined]
    if shell is not None and "IPKernelApp" in getattr(shell, "config", {}):
        try:
            import ipywidgets  # noqa: F401
            from tqdm.notebook import tqdm as notebook_tqdm
        except ImportError:
            return None
        return notebook_tqdm
    from tqdm.std import tqdm as text_tqdm

    return text_tqdm


class Progress(NamedTuple):
    """What a ``progress`` callable of :func:`sweep` is handed, as the command line's bar
    shows it: jobs ``done`` of ``total`` (a refining sweep: of the levels so far), ``failed``,
    ``rate`` (jobs/s of this call), ``eta_s`` (the time left, later levels of a refining sweep
    included; 0 when done; None until a job has finished), a refining sweep's ``level`` and
    ``levels``, and ``line``: the command line's line for an event (a level started or
    finished, the files written), or None for a count. ``str(p)`` is the line, or the command
    line's counter line."""

    done: int
    total: int
    failed: int
    rate: Optional[float]
    eta_s: Optional[float]
    level: Optional[int]
    levels: Optional[int]
    line: Optional[str] = None
    warning: bool = False

    def __str__(self) -> str:
        if self.line is not None:
            return self.line
        level = f"level {self.level}/{self.levels}: " if self.level is not None else ""
        rate = "-" if self.rate is None else _ext.format_rate(self.rate)
        left = "-" if self.eta_s is None else _ext.format_secs(self.eta_s)
        return (f"{level}{self.done}/{self.total} jobs done, {self.failed} failed, "
                f"{rate} jobs/s, time left {left}")


class _Progress:
    """Draws the session's progress with tqdm when asked and installed (see `_tqdm_class`),
    prints its lines (the command line's words) on stderr, or hands every count and line to
    ``on_progress`` as a :class:`Progress` instead; passes its warnings on as warnings either
    way."""

    def __init__(
        self, enabled: bool, name: str, on_progress: Optional[Callable[[Progress], Any]] = None
    ) -> None:
        self.enabled = enabled and on_progress is None
        self.name = name
        self.desc = name
        self.on_progress = on_progress
        self.counts = Progress(0, 0, 0, None, None, None, None)
        self.bar: Any = None

    def __call__(self, kind: str, a: Any, b: Any) -> None:
        if kind == "counts":
            self.counts = Progress(*a)
            if self.on_progress is not None:
                self.on_progress(self.counts)
            elif self.bar is not None:
                self.bar.set_postfix_str(
                    f"{self.counts.failed} failed, time left "
                    + ("-" if self.counts.eta_s is None else _ext.format_secs(self.counts.eta_s)),
                    refresh=False,
                )
        elif kind == "level":
            # A refining sweep: each level starts a bar of its own.
            self.desc = f"{self.name} level {a}/{b}"
        elif kind == "start":
            self.close()
            tqdm = _tqdm_class() if self.enabled else None
            if tqdm is not None:
                self.bar = tqdm(total=a, initial=b, unit="job", desc=self.desc)
        elif kind == "jobs":
            if self.bar is not None:
                self.bar.update(a)
        elif kind == "text":
            self.text(a, warning=bool(b))

    def text(self, line: str, warning: bool) -> None:
        if warning:
            message = line[len("warning: "):] if line.startswith("warning: ") else line
            warnings.warn(f"flocksweep: {message}", RuntimeWarning, stacklevel=4)
        if self.on_progress is not None:
            self.on_progress(self.counts._replace(line=line, warning=warning))
        elif self.enabled and not warning:
            if self.bar is not None:
                self.bar.write(line, file=sys.stderr)
            else:
                print(line, file=sys.stderr)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class Sweep:
    """A sweep folder: ``runs``, ``summary`` and ``mesh`` as pyarrow Tables (read on first
    use, handed over through the Arrow C data interface without a copy), ``status()``, and
    ``outcome`` (what the call that ran it did; None for :func:`load`)."""

    def __init__(self, dir: Union[str, "os.PathLike[str]"], outcome: Optional[dict] = None):
        self.dir = Path(dir)
        self.outcome = outcome
        self._tables: Dict[str, Optional[pa.Table]] = {}
        if not (self.dir / "spec.toml").is_file():
            raise SpecError(f"{self.dir}: not a sweep folder (no spec.toml)")

    @property
    def spec(self) -> str:
        """The spec text the folder was made from (``spec.toml``)."""
        return (self.dir / "spec.toml").read_text()

    @property
    def name(self) -> str:
        return str(plan(self.dir / "spec.toml")["name"])

    def _final(self, file: str) -> pa.Table:
        if file not in self._tables:
            path = self.dir / file
            if not path.is_file():
                st = status(self.dir)
                raise FileNotFoundError(
                    f"{path}: not written yet ({st['done']} of {st['total']} jobs done); "
                    "flocksweep.sweep() on the same spec and folder resumes the sweep"
                )
            self._tables[file] = _ext.read_table(os.fspath(path))
        return self._tables[file]  # type: ignore[return-value]

    @property
    def runs(self) -> pa.Table:
        """``runs.parquet``: one row per job."""
        return self._final("runs.parquet")

    @property
    def summary(self) -> pa.Table:
        """``summary.parquet``: one row per grid point."""
        return self._final("summary.parquet")

    @property
    def mesh(self) -> Optional[pa.Table]:
        """``mesh.parquet`` of a refined sweep, None when the folder has none."""
        if not (self.dir / "mesh.parquet").is_file():
            return None
        return self._final("mesh.parquet")

    def to_xarray(self, table: str = "summary") -> "xarray.Dataset":
        """``table`` (``"summary"``, ``"mesh"`` or ``"runs"``) as an ``xarray.Dataset``, with
        one dimension per grid axis. Needs xarray (``pip install xarray``); without it,
        ImportError.

        - Dimensions: the parameter columns that take more than one value in the table, in
          the engine's parameter order (the spec's expansion order), then ``realization``
          for ``"runs"``. Parameters that vary between ``[[cases]]`` blocks are dimensions
          too, strings (``model``, ``noise_scheme``) included; each dimension's coordinate
          is its sorted distinct values. Parameters that hold one value are scalar
          coordinates.
        - Data variables: every other column (observables, statistics, fractions, ``point``,
          ``job_key``, ``seed``, ``status``, ``wall_s``, a refined sweep's ``level``,
          ``plane``, ``computed`` and intervals), each over all the dimensions.
        - Missing cells: a combination of coordinates that no row holds (one no case
          covers; a point a refined sweep did not compute, in ``"summary"`` and ``"runs"``)
          and a null in the file hold NaN for floats; ints and bools keep their dtype while
          none is missing, else become float64 with NaN (True is 1.0), or object with NaN
          for ints float64 cannot hold exactly (independent seeding's u64 seeds); strings
          are object, NaN where missing (pandas' convention; ``.isnull()`` finds every
          missing cell).
        - Refined sweeps: ``"mesh"`` holds every node of each plane (filled where not
          computed), so its planes are full; several planes (a third grid axis or
          ``[[cases]]``) lie in one Dataset over the union of their coordinates, missing
          outside each plane. ``"summary"`` and ``"runs"`` hold the computed points only:
          their coordinates are the values computed, and the cells between are missing
          (``ds.reindex_like(mesh)`` puts them on the mesh's coordinates).
        - Attributes: ``table``, ``name``, ``description`` and the file's ``flocksweep.*``
          metadata without the prefix (``spec``, ``spec_hash``, ``provenance`` as JSON
          text, ``engine``, ``schema_version``; the mesh's ``mesh_level``…).

        Two rows with the same coordinates raise ValueError (a sweep makes none: a spec that
        repeats a point is refused).
        """
        from . import _xarray

        return _xarray.from_sweep(self, table, _PARAM_NAMES, plan(self.dir / "spec.toml"))

    def status(self) -> dict:
        """As :func:`status`."""
        return status(self.dir)

    def replay(
        self,
        point: Optional[int] = None,
        realization: int = 0,
        *,
        record_every: Optional[int] = None,
        key: Optional[str] = None,
        kernel: Optional[str] = None,
    ) -> Run:
        """Reruns one job of this sweep exactly as the sweep ran it (``flocksweep replay``,
        in memory: nothing is written) and returns a :class:`Run`, whose ``observables``
        equal the job's row of ``runs`` value for value (``wall_s`` aside) and name the job
        (``job_key``, ``point``, ``sweep_dir``). The job is ``point`` (the ``point`` column:
        the full grid's index, in a refined sweep too) and ``realization``, or ``key`` (the
        ``job_key`` column). ``record_every`` also records the state every that many steps.
        The record is compared with the folder's row, column for column: the returned run's
        ``matches_sweep`` is True when they are equal bit for bit, False when they differ (a
        RuntimeWarning names each differing column), None when the folder has no row of the
        job yet or its row failed (a RuntimeWarning says which).
        """
        if key is not None and point is not None:
            raise TypeError("replay(): give point (and realization) or key, not both")
        if key is None and point is None:
            raise TypeError("replay(): give point (and realization) or key")
        text, states, matches, note = _ext.replay_job(
            os.fspath(self.dir), point, realization, key, record_every, kernel
        )
        if note is not None:
            warnings.warn(f"flocksweep: {note}", RuntimeWarning, stacklevel=2)
        run = Run(json.loads(text), states)
        run.matches_sweep = matches
        return run

    def __repr__(self) -> str:
        return f"Sweep({str(self.dir)!r})"


def sweep(
    spec: SpecLike,
    *,
    out: Union[None, str, "os.PathLike[str]"] = None,
    threads: Optional[int] = None,
    force: bool = False,
    kernel: Optional[str] = None,
    progress: Union[bool, Callable[[Progress], Any]] = True,
) -> Sweep:
    """Runs or resumes a sweep exactly as ``flocksweep sweep SPEC [--out OUT]`` does: the
    same folder (default ``results/<name>/``), the same files, figures included (a refining
    sweep's after each level too). ``spec`` is a path, TOML text or a dict of the spec's
    tables. ``force`` moves an incompatible folder aside; ``threads`` defaults to
    ``$SLURM_CPUS_PER_TASK``, else every core; ``kernel`` is ``"auto"`` (default) or
    a family :func:`kernels` names (a ValueError names one this CPU lacks).

    ``progress=True`` draws a tqdm bar and prints the command line's lines (a folder moved
    aside, a level finished, the files written) on stderr; ``False`` prints nothing; a
    callable is handed a :class:`Progress` instead (no bar): the job counts, rate and time
    left as jobs finish (at most a few times a second), and each of those lines as its
    ``line``. ``progress=print`` prints both. Warnings are warnings either way.

    Ctrl-C stops it as SIGINT stops the command line: running jobs get a moment to finish,
    everything finished is saved, the folder stays resumable, and ``KeyboardInterrupt`` is
    raised within two seconds."""
    path, text, file = _spec_source(spec)
    out_s = None if out is None else os.fspath(out)
    dir = _ext.sweep_dir(path, text, file, out_s)
    on_progress = progress if callable(progress) else None
    bar = _Progress(bool(progress), Path(dir).name, on_progress)
    try:
        dir, outcome = _ext.run_sweep(path, text, file, out_s, threads, force, kernel, bar)
    except KeyboardInterrupt:
        bar.close()
        raise KeyboardInterrupt(
            f"sweep interrupted: the finished jobs are saved in {dir}; "
            "call flocksweep.sweep() again with the same spec and out to resume"
        ) from None
    finally:
        bar.close()
    if outcome["failed"]:
        warnings.warn(
            f"flocksweep: {outcome['failed']} of {outcome['total']} jobs failed "
            "(their status column says why)",
            RuntimeWarning,
            stacklevel=2,
        )
    return Sweep(dir, outcome)


def plan(spec: SpecLike) -> dict:
    """What ``flocksweep plan --no-calibrate`` prints, as a dict: name, description, axes
    (name → values), points, cases, realizations, seeding, seed, jobs, spec_hash."""
    return _ext.plan_spec(*_spec_source(spec))


def load(dir: Union[str, "os.PathLike[str]"]) -> Sweep:
    """The sweep folder ``dir``, made by the command line or by :func:`sweep`."""
    return Sweep(dir)


def status(dir: Union[str, "os.PathLike[str]"]) -> dict:
    """What ``flocksweep status DIR`` prints, as a dict: total, done, failed, parts,
    unsaved (of done, finished by a running sweep since its last checkpoint), rows_by_shard,
    last_checkpoint, throughput (jobs/s), eta_s (the time left, as ``flocksweep status`` says
    it: a refining sweep's later levels included, 0 when every job is done), finalized,
    warnings (what the next run would say of a damaged part, or of another sweep's, which it
    refuses; each is also a RuntimeWarning)."""
    report = _ext.folder_status(os.fspath(dir))
    for line in report["warnings"]:
        warnings.warn(f"flocksweep: {line}", RuntimeWarning, stacklevel=2)
    return report
