//! `flocksweep._flocksweep`: the engine as a Python extension module. The Python package
//! (`python/flocksweep/`) wraps these functions; they call the same library entry points as
//! the `flocksweep` binary (`Sweep::from_file`/`from_str`, `session::Session`,
//! `overview::Overview`, `flocksweep_plot::default_figures`, `frontend::run_record`), so a
//! folder or a record made by one is the one the other makes, and both print the same lines.
//!
//! The engine runs on a thread of its own with the GIL released; the calling thread waits on
//! a channel, draws progress through a Python callable, and polls `check_signals` every
//! `wait::POLL` so that Ctrl-C stops the engine as SIGINT stops the binary. Rayon workers never
//! touch Python: they report over the runner's event callback, which only sends on a channel.

mod tables;
mod wait;

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Instant;

use arrow::record_batch::RecordBatch;
use flocksweep_model::ParamKind;
use flocksweep_model::params::{PARAM_NAMES, ParamValue, param};
use flocksweep_model::{Event, Kernel, Params, RunError, RunOptions, Seeds, State};
use flocksweep_sweep::exec::frontend::{default_out, run_record};
use flocksweep_sweep::exec::progress::Tracker;
use flocksweep_sweep::exec::resume::{OutputError, Prepared};
use flocksweep_sweep::exec::session::{
    Session, SessionError, SessionEvent, SessionObserver, SessionOptions, SessionOutcome, Stopper,
};
use flocksweep_sweep::folder::states::{StatesWriter, states_batch};
use flocksweep_sweep::folder::store::read_parquet;
use flocksweep_sweep::inspect::overview::Overview;
use flocksweep_sweep::inspect::status;
use flocksweep_sweep::inspect::status::{
    format_time, refine_status, status as read_status, time_left,
};
use flocksweep_sweep::{RunnerEvent, Sweep};
use numpy::PyReadonlyArray1;
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use pyo3_arrow::PyTable;

use crate::tables::{
    did_you_mean, heading_models, kernel_table, model_names, param_table, param_to_py,
};
use crate::wait::wait_for;

create_exception!(
    _flocksweep,
    SpecError,
    PyValueError,
    "Bad input: a spec, parameter or output folder that cannot be used. The message names \
     the file, key and value, as the command line's does; nothing was written."
);

/// The version and git commit of this build, as the binary names its own.
fn tool_info() -> (String, Option<String>) {
    let commit = env!("FLOCKSWEEP_GIT_COMMIT");
    (
        format!("flocksweep {} (python)", env!("CARGO_PKG_VERSION")),
        (!commit.is_empty()).then(|| commit.to_string()),
    )
}

fn spec_error(e: impl std::fmt::Display) -> PyErr {
    SpecError::new_err(e.to_string())
}

/// The kernel a `kernel=` keyword names ([`Kernel::resolve`], the one place that picks one:
/// `None` or `"auto"` detects one, any other name is a family, refused where this CPU lacks
/// it).
fn kernel(name: Option<&str>) -> PyResult<Kernel> {
    Kernel::resolve(name)
        .map_err(|e| spec_error(format!("kernel={:?}: {e}", name.unwrap_or("auto"))))
}

/// An initial condition: x, y and theta (absent for a two-column aggregation state).
type InitColumns<'py> = (
    PyReadonlyArray1<'py, f64>,
    PyReadonlyArray1<'py, f64>,
    Option<PyReadonlyArray1<'py, f64>>,
);

/// The parameters given by keyword, over the paper's defaults; not validated.
fn params_from(given: &Bound<'_, PyDict>) -> PyResult<(Params, bool)> {
    let mut p = Params::paper_defaults();
    let mut n_given = false;
    for (key, value) in given.iter() {
        let name: String = key.extract()?;
        let def = param(&name).ok_or_else(|| {
            spec_error(format!(
                "{name}: not a parameter of the model{}",
                flocksweep_model::suggest::did_you_mean(&name, PARAM_NAMES.iter().copied())
            ))
        })?;
        // The value as Python shows it, with its type: `n = '50' (a str)` reads as the string
        // that was given, not as if 50 had been refused.
        let shown = value
            .repr()
            .map_or_else(|_| value.to_string(), |r| r.to_string());
        let given = value
            .get_type()
            .name()
            .map_or_else(|_| "value".to_string(), |n| n.to_string());
        let bad = |what: &str| spec_error(format!("{name} = {shown} (a {given}): {what}"));
        // Names and counts are read by the model's table (`value_of_name`); Python's own
        // types decide what a number is.
        let v = match def.kind() {
            kind @ (ParamKind::Model | ParamKind::Choice(_)) => {
                let names = def.names().join(", ");
                let (give, unknown) = if kind == ParamKind::Model {
                    (
                        "give a model name".to_string(),
                        format!("not a model ({names})"),
                    )
                } else {
                    (
                        format!("give one of {names}"),
                        format!("not one of {names}"),
                    )
                };
                let s: String = value.extract().map_err(|_| bad(&give))?;
                def.value_of_name(&s).ok_or_else(|| bad(&unknown))?
            }
            ParamKind::Count => ParamValue::Count(
                value
                    .extract::<u64>()
                    .map_err(|_| bad(def.domain.count_requirement()))?,
            ),
            ParamKind::Real => {
                ParamValue::Real(value.extract::<f64>().map_err(|_| bad("give a number"))?)
            }
        };
        def.set(&mut p, v);
        n_given |= name == "n";
    }
    Ok((p, n_given))
}

/// The initial condition of `run_one`; it sets N, which must agree with `n` where given.
fn initial_state((x, y, theta): InitColumns<'_>, p: &mut Params, n_given: bool) -> PyResult<State> {
    let col = |a: &PyReadonlyArray1<'_, f64>| a.as_array().to_vec();
    let (x, y) = (col(&x), col(&y));
    let theta = match &theta {
        Some(t) => col(t),
        None => vec![0.0; x.len()],
    };
    let rows = x.len();
    if n_given && p.n_agents != rows {
        return Err(PyValueError::new_err(format!(
            "n={} disagrees with init, which has {rows} agents: drop n",
            p.n_agents
        )));
    }
    p.n_agents = rows;
    State::from_columns(x, y, theta).map_err(|e| PyValueError::new_err(format!("init: {e}")))
}

/// One run; returns (`observables.json` text, states table). See `flocksweep.run`.
#[pyfunction]
#[pyo3(signature = (params, seed, realization, record_every, init, kernel_name))]
fn run_one<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyDict>,
    seed: u64,
    realization: u64,
    record_every: Option<u64>,
    init: Option<InitColumns<'py>>,
    kernel_name: Option<&str>,
) -> PyResult<(String, Bound<'py, PyAny>)> {
    let kernel = kernel(kernel_name)?;
    let (mut p, n_given) = params_from(params)?;
    let initial = match init {
        Some(columns) => Some(initial_state(columns, &mut p, n_given)?),
        None => None,
    };
    if record_every == Some(0) {
        return Err(spec_error(
            "record_every=0: give a number of steps >= 1 (or None)",
        ));
    }
    p.validate().map_err(spec_error)?;

    let stopper = Stopper::default();
    let work = {
        let p = p.clone();
        let stop = stopper.run_flag();
        move || {
            let mut batches: Vec<RecordBatch> = Vec::new();
            let started = Instant::now();
            let options = RunOptions {
                record_every,
                initial_state: initial,
                stop: Some(stop),
                ..RunOptions::new(kernel)
            };
            let run = flocksweep_model::run(
                &p,
                &Seeds::common(seed, realization),
                options,
                &mut |event| {
                    if let Event::State { step, state } = event {
                        batches.push(states_batch(step, p.dt, state))
                    }
                },
            );
            (run, batches, started.elapsed().as_secs_f64())
        }
    };
    let (result, batches, wall_s) = wait_for(py, work, |_| Ok(()), |_| stopper.stop())?;
    if let Err(RunError::Stopped { .. }) = result {
        return Err(PyKeyboardInterrupt::new_err(()));
    }
    let record = run_record(&p, seed, realization, wall_s, kernel, &result);
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(record))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let table = PyTable::try_new(batches, StatesWriter::schema())?.into_pyarrow(py)?;
    Ok((text, table))
}

/// What `replay_job` gives Python: the record's text, the states, whether it matches the
/// folder's row, and what the user is told of the row.
type Replayed<'py> = (String, Bound<'py, PyAny>, Option<bool>, Option<String>);

/// Replays one job of the sweep folder `dir` (by `point` and `realization`, or by `key`) in
/// memory; returns (the record as `observables.json` text, states table, whether it matches
/// the folder's row where there is one, what the user is told of the row: how it differs,
/// or why there is none to compare). See `flocksweep.Sweep.replay`.
#[pyfunction]
#[pyo3(signature = (dir, point, realization, key, record_every, kernel_name))]
fn replay_job<'py>(
    py: Python<'py>,
    dir: PathBuf,
    point: Option<u32>,
    realization: u32,
    key: Option<&str>,
    record_every: Option<u64>,
    kernel_name: Option<&str>,
) -> PyResult<Replayed<'py>> {
    use flocksweep_sweep::inspect::compare::compare;
    use flocksweep_sweep::inspect::replay::{ReplayError, Target, locate, parse_key, replay_with};
    let kernel = kernel(kernel_name)?;
    if record_every == Some(0) {
        return Err(spec_error(
            "record_every=0: give a number of steps >= 1 (or None)",
        ));
    }
    let target = match (key, point) {
        (Some(text), _) => Target::Key(parse_key(text).ok_or_else(|| {
            spec_error(format!(
                "key={text:?}: not a job key: give the 32 hex digits of runs.parquet's job_key column"
            ))
        })?),
        (None, Some(point)) => Target::Point { point, realization },
        (None, None) => return Err(PyValueError::new_err("give a point or a key")),
    };
    let replay = py.detach(|| locate(&dir, &target)).map_err(|e| match &e {
        ReplayError::PointOutOfRange { point, .. } => spec_error(format!("point={point}: {e}")),
        ReplayError::RealizationOutOfRange { realization, .. } => {
            spec_error(format!("realization={realization}: {e}"))
        }
        ReplayError::UnknownKey { key, .. } => {
            spec_error(format!("key={:?}: {e}", key.to_string()))
        }
        e if e.is_bad_input() => spec_error(e),
        e => PyOSError::new_err(e.to_string()),
    })?;
    let stopper = Stopper::default();
    let work = {
        let replay = &replay;
        let stopper = &stopper;
        move || {
            let mut batches: Vec<RecordBatch> = Vec::new();
            let dt = replay.params.dt;
            let run = replay_with(replay, record_every, kernel, Some(stopper), &mut |event| {
                if let Event::State { step, state } = event {
                    batches.push(states_batch(step, dt, state))
                }
            });
            (run, batches)
        }
    };
    let (run, batches) = wait_for(py, work, |_| Ok(()), |_| stopper.stop())?;
    let record = match run {
        Ok(record) => record,
        Err(ReplayError::Stopped) => return Err(PyKeyboardInterrupt::new_err(())),
        Err(e) => return Err(spec_error(e)),
    };
    // The folder's row against the replay: equal, what differs, or why there is none.
    let against = compare(&replay, &record).map_err(|e| PyOSError::new_err(e.to_string()))?;
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(record))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let table = PyTable::try_new(batches, StatesWriter::schema())?.into_pyarrow(py)?;
    let note = match &against {
        Some(c) if c.matches() => None,
        Some(c) => Some(c.describe()),
        None => replay.note(),
    };
    Ok((text, table, against.map(|c| c.matches()), note))
}

/// A spec given as a path or as TOML text (`file` names it in messages).
fn load_sweep(path: Option<PathBuf>, text: Option<&str>, file: &str) -> PyResult<Sweep> {
    match (path, text) {
        (Some(path), _) => Sweep::from_file(&path).map_err(spec_error),
        (None, Some(text)) => Sweep::from_str(text, file).map_err(spec_error),
        (None, None) => Err(PyValueError::new_err("give a spec path or TOML text")),
    }
}

/// The TOML text of a spec given as JSON text (a Python dict, dumped).
#[pyfunction]
fn toml_from_json(json: &str) -> PyResult<String> {
    let table: toml::Table = serde_json::from_str(json)
        .map_err(|e| spec_error(format!("<dict>: not a spec table: {e}")))?;
    toml::to_string(&table).map_err(|e| spec_error(format!("<dict>: {e}")))
}

/// The output folder a sweep would use: `out`, else `results/<name>/`.
#[pyfunction]
#[pyo3(signature = (path, text, file, out))]
fn sweep_dir(
    path: Option<PathBuf>,
    text: Option<&str>,
    file: &str,
    out: Option<PathBuf>,
) -> PyResult<PathBuf> {
    let sweep = load_sweep(path, text, file)?;
    Ok(out.unwrap_or_else(|| default_out(&sweep)))
}

/// Hands the session's events since the last call to `progress` (see [`run_sweep`]):
/// finished jobs as one `("jobs", n, failed)` call followed by the counts as the command
/// line's bar shows them (`("counts", (done, total, failed, rate, eta_s, level, levels),
/// None)`, from `tracker`), the rest one call each, and every event's line (the command
/// line's words) as `("text", line, is_warning)`.
fn report_events(
    events: impl Iterator<Item = SessionEvent>,
    tracker: &mut Tracker,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    let Some(cb) = progress else {
        return Ok(());
    };
    let (mut ok, mut failed) = (0u64, 0u64);
    for event in events {
        match &event {
            SessionEvent::Runner(e) => tracker.on(e),
            SessionEvent::Started {
                total,
                done,
                failed,
                ..
            } => tracker.on(&RunnerEvent::Started {
                total: *total,
                done: *done,
                failed: *failed,
            }),
            _ => {}
        }
        match event {
            SessionEvent::Runner(RunnerEvent::JobFinished { ok: true }) => ok += 1,
            SessionEvent::Runner(RunnerEvent::JobFinished { ok: false }) => failed += 1,
            SessionEvent::Started { total, done, .. } => {
                cb.call1(("start", total, done))?;
                cb.call1(("counts", counts(tracker), ()))?;
            }
            SessionEvent::Runner(RunnerEvent::Level { level, levels, .. }) => {
                cb.call1(("level", level, levels))?;
            }
            SessionEvent::LevelWritten { level, levels, .. } => {
                cb.call1(("level_written", level, levels))?;
            }
            _ => {}
        }
        if let Some(line) = event.describe() {
            cb.call1(("text", line, event.is_warning()))?;
        }
    }
    if ok + failed > 0 {
        cb.call1(("jobs", ok + failed, failed))?;
        cb.call1(("counts", counts(tracker), ()))?;
    }
    Ok(())
}

/// What a progress callable is handed: done, total, failed, jobs/s, seconds left, level and
/// finest level (the last four None until known).
type Counts = (
    u64,
    u64,
    u64,
    Option<f64>,
    Option<f64>,
    Option<u8>,
    Option<u8>,
);

fn counts(t: &Tracker) -> Counts {
    (
        t.done,
        t.total,
        t.failed,
        t.rate(),
        t.time_left(),
        t.level.map(|l| l.0),
        t.level.map(|l| l.1),
    )
}

/// Python's view of a session: events go over a channel to the waiting thread, which hands
/// them to the progress callable; figures are drawn on the engine's thread.
struct PyObserver {
    events: mpsc::Sender<SessionEvent>,
}

impl SessionObserver for PyObserver {
    fn event(&self, event: SessionEvent) {
        let _ = self.events.send(event);
    }

    fn figures(&self, dir: &Path) -> Result<Vec<PathBuf>, String> {
        flocksweep_plot::default_figures(dir).map_err(|e| format!("{e:#}"))
    }
}

/// A session's error as a Python exception, with the keyword that gets past it: bad input is
/// `SpecError`, a folder held by another process or holding another sweep's part is
/// `RuntimeError`, a sweep that stopped is `OSError` (and resumes).
fn session_error(e: SessionError) -> PyErr {
    match e {
        SessionError::OverBudget(e) => {
            spec_error(format!("{e} (the budget is half of this machine's memory)"))
        }
        SessionError::Output(e) => match *e {
            e @ OutputError::Occupied { .. } => spec_error(format!(
                "{e}; pass force=True to move it aside and start over"
            )),
            e @ OutputError::BadSpec { .. } => {
                spec_error(format!("{e}; pass force=True to move the folder aside"))
            }
            e => spec_error(e),
        },
        e @ (SessionError::Locked(_) | SessionError::ForeignPart { .. }) => {
            PyRuntimeError::new_err(chain(&e))
        }
        e @ SessionError::Stopped { .. } => PyOSError::new_err(format!(
            "{}; fix the cause and call flocksweep.sweep again to resume",
            chain(&e)
        )),
    }
}

/// An error and its causes, joined by `: `.
fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(cause) = source {
        text = format!("{text}: {cause}");
        source = cause.source();
    }
    text
}

/// The outcome as the package's `Sweep.outcome` dict.
fn outcome_dict<'py>(py: Python<'py>, ended: SessionOutcome) -> PyResult<Bound<'py, PyDict>> {
    let (o, d) = (&ended.outcome, PyDict::new(py));
    d.set_item("total", o.total)?;
    d.set_item("done", o.done)?;
    d.set_item("failed", o.failed)?;
    d.set_item("ran", o.ran)?;
    d.set_item("interrupted", o.interrupted)?;
    d.set_item("finalized", o.finalized)?;
    let moved = match ended.prepared {
        Prepared::MovedAside(old) => Some(old),
        Prepared::Fresh | Prepared::Resume => None,
    };
    d.set_item("moved_aside", moved)?;
    d.set_item("figures", PyList::new(py, ended.figures)?)?;
    Ok(d)
}

/// Runs or resumes a sweep as `flocksweep sweep` does (one sweep session); returns (folder,
/// outcome dict). `progress(kind, a, b)` is called on the calling thread: `("start", total,
/// done)`, `("jobs", finished_since_last_call, failed_since_last_call)`, `("counts", (done,
/// total, failed, rate, eta_s, level, levels), ())` after either, `("level", level, levels)`,
/// `("level_written", level, levels)` and `("text", line, is_warning)`.
#[pyfunction]
#[pyo3(signature = (path, text, file, out, threads, force, kernel_name, progress))]
#[allow(clippy::too_many_arguments)]
fn run_sweep<'py>(
    py: Python<'py>,
    path: Option<PathBuf>,
    text: Option<&str>,
    file: &str,
    out: Option<PathBuf>,
    threads: Option<usize>,
    force: bool,
    kernel_name: Option<&str>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<(PathBuf, Bound<'py, PyDict>)> {
    let sweep = load_sweep(path, text, file)?;
    let dir = out.unwrap_or_else(|| default_out(&sweep));
    let mut options = SessionOptions::new(dir.clone(), file, tool_info());
    match threads {
        Some(0) => return Err(spec_error("threads=0: give at least 1")),
        Some(t) => options.threads = t,
        None => {}
    }
    options.kernel = kernel(kernel_name)?;
    options.force = force;
    let (tx, rx) = mpsc::channel::<SessionEvent>();
    let observer = PyObserver { events: tx };
    let session = Session::prepare(sweep, options, &observer).map_err(session_error)?;
    let stopper = session.stopper();
    let tracker = std::cell::RefCell::new(Tracker::new(1));
    let on_tick =
        |_: Python<'_>| report_events(rx.try_iter(), &mut tracker.borrow_mut(), progress.as_ref());
    let ended = wait_for(
        py,
        || session.run(&observer),
        on_tick,
        |abandon_now| {
            if abandon_now {
                stopper.abandon()
            } else {
                stopper.stop()
            }
        },
    );
    // The events of the end (the final files and figures) are handed over before returning.
    report_events(rx.try_iter(), &mut tracker.borrow_mut(), progress.as_ref())?;
    let ended = ended?.map_err(session_error)?;
    Ok((dir, outcome_dict(py, ended)?))
}

/// A whole Parquet file as a pyarrow Table, handed over through the Arrow C stream interface
/// (no copy of the column buffers).
#[pyfunction]
fn read_table<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let (batches, _) = py
        .detach(|| read_parquet(&path))
        .map_err(|e| PyOSError::new_err(e.to_string()))?;
    let schema = match batches.first() {
        Some(b) => b.schema(),
        None => {
            return Err(PyOSError::new_err(format!(
                "{}: holds no rows",
                path.display()
            )));
        }
    };
    PyTable::try_new(batches, schema)?.into_pyarrow(py)
}

fn spec_of(dir: &Path) -> PyResult<Sweep> {
    let spec = dir.join(flocksweep_sweep::folder::SPEC_FILE);
    if !spec.exists() {
        return Err(spec_error(format!(
            "{}: not a sweep folder (no spec.toml)",
            dir.display()
        )));
    }
    Sweep::from_file(&spec).map_err(spec_error)
}

/// Seconds as the command line writes them (`4m05s`).
#[pyfunction]
fn format_secs(seconds: f64) -> String {
    status::format_secs(seconds)
}

/// Jobs per second as the command line writes them (3 significant figures).
#[pyfunction]
fn format_rate(rate: f64) -> String {
    status::format_rate(rate)
}

/// `flocksweep status DIR` as a dict.
#[pyfunction]
fn folder_status<'py>(py: Python<'py>, dir: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let sweep = spec_of(&dir)?;
    let (r, level) = py
        .detach(|| Ok((read_status(&dir, &sweep)?, refine_status(&dir, &sweep)?)))
        .map_err(|e: flocksweep_sweep::folder::store::StoreError| {
            PyOSError::new_err(e.to_string())
        })?;
    let d = PyDict::new(py);
    d.set_item("name", &sweep.name)?;
    d.set_item("total", r.total)?;
    d.set_item("done", r.done)?;
    d.set_item("failed", r.failed)?;
    d.set_item("unsaved", r.unsaved)?;
    d.set_item("parts", r.parts)?;
    d.set_item(
        "rows_by_shard",
        r.rows_by_shard.clone().into_iter().collect::<Vec<_>>(),
    )?;
    d.set_item("last_checkpoint", r.last_checkpoint.map(format_time))?;
    d.set_item("throughput", r.throughput)?;
    d.set_item("eta_s", time_left(&r, level.as_ref()))?;
    d.set_item("finalized", r.finalized)?;
    // What the next run would say of damaged or foreign parts (`flocksweep status` prints
    // the same lines as warnings).
    let warnings: Vec<String> = r.problems.iter().map(|p| p.describe()).collect();
    d.set_item("warnings", warnings)?;
    Ok(d)
}

/// `flocksweep plan SPEC --no-calibrate` as a dict: name, description, axes (name → distinct
/// values in order of appearance), points, cases, realizations, seeding, seed, jobs.
#[pyfunction]
#[pyo3(signature = (path, text, file))]
fn plan_spec<'py>(
    py: Python<'py>,
    path: Option<PathBuf>,
    text: Option<&str>,
    file: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let o = Overview::of(&load_sweep(path, text, file)?);
    let d = PyDict::new(py);
    d.set_item("name", &o.name)?;
    d.set_item("description", &o.description)?;
    let axes = PyDict::new(py);
    for axis in o.axes {
        let values = axis
            .values
            .into_iter()
            .map(|v| param_to_py(py, v))
            .collect::<PyResult<Vec<_>>>()?;
        axes.set_item(axis.name, values)?;
    }
    d.set_item("axes", axes)?;
    d.set_item("points", o.points)?;
    d.set_item("cases", o.cases)?;
    d.set_item("realizations", o.realizations)?;
    d.set_item("seeding", format!("{:?}", o.seeding).to_lowercase())?;
    d.set_item("seed", o.seed)?;
    d.set_item("jobs", o.jobs)?;
    d.set_item("spec_hash", &o.spec_hash)?;
    Ok(d)
}

/// The extension module.
#[pymodule]
fn _flocksweep(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SpecError", m.py().get_type::<SpecError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(param_table, m)?)?;
    m.add_function(wrap_pyfunction!(model_names, m)?)?;
    m.add_function(wrap_pyfunction!(did_you_mean, m)?)?;
    m.add_function(wrap_pyfunction!(heading_models, m)?)?;
    m.add_function(wrap_pyfunction!(kernel_table, m)?)?;
    m.add_function(wrap_pyfunction!(run_one, m)?)?;
    m.add_function(wrap_pyfunction!(replay_job, m)?)?;
    m.add_function(wrap_pyfunction!(toml_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_dir, m)?)?;
    m.add_function(wrap_pyfunction!(run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(read_table, m)?)?;
    m.add_function(wrap_pyfunction!(folder_status, m)?)?;
    m.add_function(wrap_pyfunction!(format_secs, m)?)?;
    m.add_function(wrap_pyfunction!(format_rate, m)?)?;
    m.add_function(wrap_pyfunction!(plan_spec, m)?)?;
    Ok(())
}
