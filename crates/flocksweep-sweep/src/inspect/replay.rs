//! Replaying one job of a sweep folder: [`locate`] finds it (by point and realization, or by
//! its key among the folder's records), [`replay_into`] reruns it exactly as the sweep ran it
//! into a run folder ([`crate::inspect::run_folder`]), whose `observables.json` then equals the job's
//! row of `runs.parquet` value for value (`wall_s` aside), and [`replay_with`] reruns it in
//! memory (the Python package's `Sweep.replay`).
//!
//! A replay only reads the sweep folder: no lock, no checkpoint moved aside, nothing written
//! there. The job runs as the runner runs a job alone ([`crate::exec::runner`]'s `run_job`):
//! the point's parameters, the job's seed and realization, the default neighbour search; the
//! runner's λ2(G0) cache computes the same `InitialGraph::of` of the same initial state, so
//! leaving it out gives the same bits. A job the runner read off a trajectory it shared with
//! other jobs (t_end, window aside) has the same bits as alone (`run_readings`).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::time::Instant;

use arrow::array::{Array, RecordBatch, StringArray, UInt32Array};
use flocksweep_model::{Event, Kernel, Observables, Params, RunError, RunOptions, run};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde_json::{Map, Value, json};
use thiserror::Error;

use crate::exec::frontend::run_record;
use crate::folder::checkpoint::{part_files, read_part};
use crate::folder::store::{Metadata, StoreError, fmt_err, io_err, key_values};
use crate::inspect::run_folder::{RunFolder, RunFolderError, tool_name};
use crate::spec::job::{Job, JobKey};
use crate::spec::{SpecError, Sweep};

/// The file of a sweep folder that holds its spec.
use crate::exec::session::Stopper;
use crate::folder::{RUNS_FILE, SPEC_FILE};

/// Which job of a sweep folder to replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Grid point `point` (its index in the full expansion, as `runs.parquet`'s `point`
    /// column has it, refined sweeps included) and realization `realization`.
    Point {
        /// Grid point index.
        point: u32,
        /// Realization index.
        realization: u32,
    },
    /// The job with this key (`runs.parquet`'s `job_key` column), looked up among the
    /// folder's records.
    Key(JobKey),
}

/// What the sweep folder holds of the job.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Recorded {
    /// A record (the first, as the sweep's merge takes it) with this status: `"ok"` or why
    /// the job failed.
    Row {
        /// `"ok"`, `"failed: …"` or `"panicked: …"`.
        status: String,
        /// The file it was read from: `runs.parquet` or a checkpoint part.
        file: PathBuf,
    },
    /// `runs.parquet` is written and has no row for the job: a refining sweep did not compute
    /// its point.
    NotComputed,
    /// No record yet: the sweep has not run the job (or it is another shard's, in another
    /// folder).
    Pending,
}

/// A located job: the sweep, the job and its parameters, and what the folder holds of it.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The sweep folder, as given.
    pub dir: PathBuf,
    /// Its sweep, expanded from `spec.toml`.
    pub sweep: Sweep,
    /// The job.
    pub job: Job,
    /// The parameters of the job's point.
    pub params: Params,
    /// What the folder's records hold of the job.
    pub recorded: Recorded,
}

/// A job that cannot be located or replayed. The messages name the folder and the value and
/// no flag or keyword: the front ends add theirs.
#[derive(Debug, Error)]
pub enum ReplayError {
    /// The folder has no `spec.toml`.
    #[error("{}: not a sweep folder (no spec.toml)", dir.display())]
    NotASweep {
        /// The folder.
        dir: PathBuf,
    },
    /// `spec.toml` does not expand.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// The point is past the expansion.
    #[error("{}: point {point} is not in the sweep, whose points are 0 to {}", dir.display(), points - 1)]
    PointOutOfRange {
        /// The folder.
        dir: PathBuf,
        /// The point asked for.
        point: u32,
        /// Points of the full expansion.
        points: u64,
    },
    /// The realization is past the sweep's count.
    #[error("{}: realization {realization} is not in the sweep, whose realizations are 0 to {}", dir.display(), realizations - 1)]
    RealizationOutOfRange {
        /// The folder.
        dir: PathBuf,
        /// The realization asked for.
        realization: u32,
        /// Realizations per point.
        realizations: u32,
    },
    /// No record of the folder has this key, or the sweep has no job with it.
    #[error("{}: no job with key {key} in {where_}", dir.display())]
    UnknownKey {
        /// The folder.
        dir: PathBuf,
        /// The key asked for.
        key: JobKey,
        /// Where it was looked for.
        where_: String,
    },
    /// Recording every 0 steps.
    #[error("recording every 0 steps: give a number of steps >= 1")]
    RecordEveryZero,
    /// The replay was stopped part-way by its [`Stopper`].
    #[error("the replay was stopped")]
    Stopped,
    /// The output folder is the sweep folder or inside it.
    #[error("{}: inside the sweep folder {}; a replay never writes there, choose another folder", out.display(), dir.display())]
    InsideSweep {
        /// The output folder.
        out: PathBuf,
        /// The sweep folder.
        dir: PathBuf,
    },
    /// The output folder cannot be used.
    #[error(transparent)]
    Folder(#[from] RunFolderError),
    /// A file of the sweep folder could not be read, or of the output folder written.
    #[error(transparent)]
    Store(#[from] StoreError),
}

impl ReplayError {
    /// Whether the input is at fault (a front end's bad input, exit code 2) rather than a
    /// file that failed while being read or written.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, ReplayError::Store(_) | ReplayError::Stopped)
    }
}

/// The strict text of a job key: 32 hex digits, as `runs.parquet`'s `job_key` column holds
/// it (the key's own parser also takes shorter text).
pub fn parse_key(text: &str) -> Option<JobKey> {
    let hex = text.len() == 32 && text.bytes().all(|b| b.is_ascii_hexdigit());
    hex.then(|| text.parse().ok()).flatten()
}

/// Finds the job `target` of the sweep folder `dir`: reads `dir/spec.toml`, expands it,
/// checks the point and realization against the expansion (or looks the key up in
/// `runs.parquet`, else in the checkpoint parts), and reads what the folder holds of the job.
/// Reads only.
pub fn locate(dir: &Path, target: &Target) -> Result<Replay, ReplayError> {
    let spec = dir.join(SPEC_FILE);
    if !spec.is_file() {
        return Err(ReplayError::NotASweep {
            dir: dir.to_path_buf(),
        });
    }
    let sweep = Sweep::from_file(&spec)?;
    let (job, recorded) = match *target {
        Target::Point { point, realization } => {
            let job = job_at(dir, &sweep, point, realization)?;
            let recorded = recorded(dir, &job.key)?.map_or_else(|| absent(dir), |row| row.recorded);
            (job, recorded)
        }
        Target::Key(key) => job_of_key(dir, &sweep, key)?,
    };
    let params = sweep.points.params(job.point as usize);
    Ok(Replay {
        dir: dir.to_path_buf(),
        sweep,
        job,
        params,
        recorded,
    })
}

/// The job at (point, realization), checked against the expansion.
fn job_at(dir: &Path, sweep: &Sweep, point: u32, realization: u32) -> Result<Job, ReplayError> {
    let points = sweep.points.len() as u64;
    if u64::from(point) >= points {
        return Err(ReplayError::PointOutOfRange {
            dir: dir.to_path_buf(),
            point,
            points,
        });
    }
    if realization >= sweep.realizations {
        return Err(ReplayError::RealizationOutOfRange {
            dir: dir.to_path_buf(),
            realization,
            realizations: sweep.realizations,
        });
    }
    let r = u64::from(sweep.realizations);
    Ok(sweep.job(u64::from(point) * r + u64::from(realization)))
}

/// The job whose key is `key` and its record: the record names its point and realization;
/// a record written under another expansion of the spec (an edited grid) is found by key.
fn job_of_key(dir: &Path, sweep: &Sweep, key: JobKey) -> Result<(Job, Recorded), ReplayError> {
    let unknown = || ReplayError::UnknownKey {
        dir: dir.to_path_buf(),
        key,
        where_: if dir.join(RUNS_FILE).is_file() {
            RUNS_FILE.to_string()
        } else {
            "its checkpoint parts (parts/)".to_string()
        },
    };
    let row = recorded(dir, &key)?.ok_or_else(unknown)?;
    let r = u64::from(sweep.realizations);
    let index = u64::from(row.point) * r + u64::from(row.realization);
    let named = row.realization < sweep.realizations && index < sweep.job_count();
    let job = match named.then(|| sweep.job(index)) {
        Some(job) if job.key == key => job,
        _ => sweep.jobs().find(|j| j.key == key).ok_or_else(unknown)?,
    };
    Ok((job, row.recorded))
}

/// What a folder without a record of the job says of it.
fn absent(dir: &Path) -> Recorded {
    if dir.join(RUNS_FILE).is_file() {
        Recorded::NotComputed
    } else {
        Recorded::Pending
    }
}

/// A record of the folder: where it names its job, and what it holds.
struct Row {
    point: u32,
    realization: u32,
    recorded: Recorded,
}

/// The first record of `key` in `runs.parquet` (its key, point, realization and status
/// columns alone), else in the checkpoint parts in name order (each checked against the hash
/// in its name; a damaged one is skipped, never moved aside: this only reads).
fn recorded(dir: &Path, key: &JobKey) -> Result<Option<Row>, ReplayError> {
    let runs = dir.join(RUNS_FILE);
    if runs.is_file() {
        return Ok(find_in_runs(&runs, key)?);
    }
    for path in part_files(dir)? {
        let records = match read_part(&path) {
            Ok(records) => records,
            Err(e @ StoreError::ForeignPart { .. }) => return Err(e.into()),
            Err(_) => continue,
        };
        if let Some(r) = records.into_iter().find(|r| r.key == *key) {
            return Ok(Some(Row {
                point: r.point,
                realization: r.realization,
                recorded: Recorded::Row {
                    status: r.status,
                    file: path,
                },
            }));
        }
    }
    Ok(None)
}

/// The row of `key` in `runs.parquet`, reading four columns.
fn find_in_runs(path: &Path, key: &JobKey) -> Result<Option<Row>, StoreError> {
    let columns = ["job_key", "point", "realization", "status"];
    let Some((batch, _)) = row_in_runs(path, key, Some(&columns))? else {
        return Ok(None);
    };
    let strings = |name| {
        batch
            .column_by_name(name)
            .and_then(|c| c.as_any().downcast_ref::<StringArray>())
    };
    let counts = |name| {
        batch
            .column_by_name(name)
            .and_then(|c| c.as_any().downcast_ref::<UInt32Array>())
    };
    let (Some(status), Some(points), Some(reals)) =
        (strings("status"), counts("point"), counts("realization"))
    else {
        return Err(fmt_err(
            path,
            "a column of point, realization, status is missing",
        ));
    };
    Ok(Some(Row {
        point: points.value(0),
        realization: reals.value(0),
        recorded: Recorded::Row {
            status: status.value(0).to_string(),
            file: path.to_path_buf(),
        },
    }))
}

/// The row of `key` in the `runs.parquet` at `path`, as a batch of one row of `columns`
/// (every column with `None`), read a batch at a time; with the file's metadata.
pub(crate) fn row_in_runs(
    path: &Path,
    key: &JobKey,
    columns: Option<&[&str]>,
) -> Result<Option<(RecordBatch, Metadata)>, StoreError> {
    let file = File::open(path).map_err(io_err(path))?;
    let mut builder =
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| fmt_err(path, e))?;
    let meta = key_values(builder.metadata());
    if let Some(columns) = columns {
        let mask = ProjectionMask::columns(builder.parquet_schema(), columns.iter().copied());
        builder = builder.with_projection(mask);
    }
    let wanted = key.to_string();
    for batch in builder.build().map_err(|e| fmt_err(path, e))? {
        let batch = batch.map_err(|e| fmt_err(path, e))?;
        let Some(keys) = batch
            .column_by_name("job_key")
            .and_then(|c| c.as_any().downcast_ref::<StringArray>())
        else {
            return Err(fmt_err(path, "column job_key is missing"));
        };
        if let Some(i) = (0..keys.len()).find(|&i| keys.value(i) == wanted) {
            return Ok(Some((batch.slice(i, 1), meta)));
        }
    }
    Ok(None)
}

impl Replay {
    /// What a front end tells the user beside the replay's record, where the folder's row
    /// cannot be compared with it: none yet, none at all (a refined point), or a failure.
    pub fn note(&self) -> Option<String> {
        let (dir, job) = (self.dir.display(), &self.job);
        let what = format!(
            "point {} realization {} (key {})",
            job.point, job.realization, job.key
        );
        match &self.recorded {
            Recorded::Row { status, .. } if status == crate::folder::record::STATUS_OK => None,
            Recorded::Row { status, file } => Some(format!(
                "the sweep's row of {what} did not succeed ({status}, in {})",
                file.display()
            )),
            Recorded::NotComputed => Some(format!(
                "{dir}: runs.parquet has no row of {what}: the refinement did not compute the point"
            )),
            Recorded::Pending => Some(format!(
                "{dir}: no record of {what} yet (the sweep has not run it, or another shard's \
                 folder has it): nothing to compare with"
            )),
        }
    }

    /// The folder a replay writes to when none is given: `<DIR>-replays/point-P-realization-R`
    /// beside the sweep folder, never inside it.
    pub fn default_out(&self) -> PathBuf {
        let dir = match self.dir.file_name() {
            Some(_) => self.dir.clone(),
            // `.` or `..`: the folder's own name.
            None => std::fs::canonicalize(&self.dir).unwrap_or_else(|_| self.dir.clone()),
        };
        let name = dir
            .file_name()
            .map_or_else(|| "sweep".into(), |n| n.to_string_lossy().into_owned());
        dir.with_file_name(format!("{name}-replays")).join(format!(
            "point-{}-realization-{}",
            self.job.point, self.job.realization
        ))
    }

    /// The run's options: what the runner gives a job (the default neighbour search), with
    /// the states recorded every `record_every` steps.
    fn options(&self, record_every: Option<u64>, kernel: Kernel) -> RunOptions {
        RunOptions {
            record_every,
            ..RunOptions::new(kernel)
        }
    }

    /// The record of the replay: `flocksweep run`'s (every parameter, seed, realization,
    /// wall time, kernel, the observables and status), and what names the job: `job_key` (as
    /// `runs.parquet`'s column), `point` and `sweep_dir` (the sweep folder, absolute where it
    /// can be resolved).
    pub fn record(
        &self,
        wall_s: f64,
        kernel: Kernel,
        result: &Result<Observables, RunError>,
    ) -> Map<String, Value> {
        let job = &self.job;
        let mut m = run_record(
            &self.params,
            job.seed,
            u64::from(job.realization),
            wall_s,
            kernel,
            result,
        );
        m.insert("job_key".into(), json!(job.key.to_string()));
        m.insert("point".into(), json!(job.point));
        let dir = std::fs::canonicalize(&self.dir).unwrap_or_else(|_| self.dir.clone());
        m.insert("sweep_dir".into(), json!(dir.display().to_string()));
        m
    }
}

/// Whether `out` is `dir` or inside it, symbolic links and `..` resolved as far as the
/// paths exist.
fn inside(out: &Path, dir: &Path) -> bool {
    let Ok(dir) = std::fs::canonicalize(dir) else {
        return false;
    };
    let Ok(absolute) = std::path::absolute(out) else {
        return false;
    };
    // The longest part of `out` that exists, resolved, then the rest as written.
    let mut head = absolute.as_path();
    let mut rest = Vec::new();
    loop {
        if let Ok(resolved) = std::fs::canonicalize(head) {
            let mut full = resolved;
            for part in rest.iter().rev() {
                full.push(part);
            }
            return full.starts_with(&dir);
        }
        match (head.parent(), head.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                head = parent;
            }
            _ => return false,
        }
    }
}

/// Reruns the job into the run folder `out` (made if need be; refused where it holds results
/// unless `force`, or where it is inside the sweep folder), writing `observables.json` and
/// `states.parquet` as `flocksweep run` writes them, states recorded every `record_every`
/// steps besides the first and last; `on_progress(step, steps)` every 1024 steps. Returns the
/// record written. A job that fails as it failed in the sweep is a record with its status,
/// not an error.
pub fn replay_into(
    replay: &Replay,
    out: &Path,
    record_every: Option<u64>,
    kernel: Kernel,
    force: bool,
    on_progress: &mut dyn FnMut(u64, u64),
) -> Result<Map<String, Value>, ReplayError> {
    if record_every == Some(0) {
        return Err(ReplayError::RecordEveryZero);
    }
    if inside(out, &replay.dir) {
        return Err(ReplayError::InsideSweep {
            out: out.to_path_buf(),
            dir: replay.dir.clone(),
        });
    }
    let meta = vec![
        ("flocksweep.tool".to_string(), tool_name()),
        ("flocksweep.job_key".to_string(), replay.job.key.to_string()),
    ];
    let folder = RunFolder::create(out, force, replay.params.dt, &meta)?;
    let started = Instant::now();
    let options = replay.options(record_every, kernel);
    let (written, result) =
        folder.run(&replay.params, &replay.job.seeds(), options, on_progress)?;
    let record = replay.record(started.elapsed().as_secs_f64(), kernel, &result);
    written.write_record(record.clone())?;
    Ok(record)
}

/// Reruns the job in memory: `on_event` gets each recorded state (every `record_every` steps
/// besides the first and last) and the progress; returns the record [`replay_into`] would
/// write.
pub fn replay_with(
    replay: &Replay,
    record_every: Option<u64>,
    kernel: Kernel,
    stop: Option<&Stopper>,
    on_event: &mut dyn FnMut(Event),
) -> Result<Map<String, Value>, ReplayError> {
    if record_every == Some(0) {
        return Err(ReplayError::RecordEveryZero);
    }
    let started = Instant::now();
    let options = RunOptions {
        stop: stop.map(Stopper::run_flag),
        ..replay.options(record_every, kernel)
    };
    let result = run(&replay.params, &replay.job.seeds(), options, on_event);
    if let Err(RunError::Stopped { .. }) = result {
        return Err(ReplayError::Stopped);
    }
    Ok(replay.record(started.elapsed().as_secs_f64(), kernel, &result))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::folder::finalize::{RunInfo, provenance, write_final};
    use crate::folder::record::JobRecord;
    use crate::spec::shard::Shard;
    use crate::testutil::{TINY, record, tiny_sweep, write_part};
    use flocksweep_model::{InitialGraph, Neighbours, State};

    /// A folder of the tiny sweep whose parts hold jobs 0 to 3, job 2 failed.
    fn folder() -> (tempfile::TempDir, Vec<JobRecord>) {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::write(tmp.path().join(SPEC_FILE), TINY).unwrap();
        let sweep = tiny_sweep();
        let records: Vec<JobRecord> = (0..4).map(|i| record(&sweep, i, i != 2)).collect();
        write_part(&sweep, tmp.path(), Shard::WHOLE, records.clone());
        (tmp, records)
    }

    fn point(point: u32, realization: u32) -> Target {
        Target::Point { point, realization }
    }

    #[test]
    fn a_point_a_key_and_what_the_parts_hold_of_the_job() {
        let (tmp, records) = folder();
        let dir = tmp.path();
        let ok = locate(dir, &point(0, 1)).unwrap();
        assert_eq!(ok.job, tiny_sweep().job(1));
        assert!(matches!(&ok.recorded, Recorded::Row { status, .. } if status == "ok"));
        assert_eq!(ok.note(), None);
        assert_eq!(ok.params.radius, 1.0);
        let by_key = locate(dir, &Target::Key(records[3].key)).unwrap();
        assert_eq!((by_key.job.point, by_key.job.realization), (1, 0));
        let failed = locate(dir, &point(0, 2)).unwrap();
        assert!(
            failed
                .note()
                .unwrap()
                .contains("did not succeed (failed: job 2")
        );
        let pending = locate(dir, &point(1, 2)).unwrap();
        assert_eq!(pending.recorded, Recorded::Pending);
        assert!(
            pending
                .note()
                .unwrap()
                .contains("no record of point 1 realization 2")
        );
        // The key of a job with no record is unknown to the folder.
        let e = locate(dir, &Target::Key(pending.job.key)).unwrap_err();
        assert!(
            e.to_string().contains("no job with key") && e.is_bad_input(),
            "{e}"
        );
    }

    #[test]
    fn out_of_range_and_not_a_sweep_name_the_folder_the_value_and_the_range() {
        let (tmp, _) = folder();
        let dir = tmp.path();
        let e = locate(dir, &point(2, 0)).unwrap_err().to_string();
        let shown = dir.display();
        assert_eq!(
            e,
            format!("{shown}: point 2 is not in the sweep, whose points are 0 to 1")
        );
        let e = locate(dir, &point(0, 3)).unwrap_err().to_string();
        assert_eq!(
            e,
            format!("{shown}: realization 3 is not in the sweep, whose realizations are 0 to 2")
        );
        let parts = dir.join("parts");
        let e = locate(&parts, &point(0, 0)).unwrap_err().to_string();
        assert_eq!(
            e,
            format!("{}: not a sweep folder (no spec.toml)", parts.display())
        );
    }

    #[test]
    fn runs_parquet_is_read_once_written_and_a_missing_row_is_not_computed() {
        let (tmp, mut records) = folder();
        let dir = tmp.path();
        let sweep = tiny_sweep();
        // A final file without job 5, as a refinement that left its point out would write it.
        records.push(record(&sweep, 4, true));
        let run = RunInfo {
            tool: ("test".into(), None),
            threads: 1,
            kernel: Kernel::Portable,
            started: std::time::SystemTime::now(),
        };
        write_final(&sweep, dir, &records, &provenance(&sweep, &run)).unwrap();
        std::fs::remove_dir_all(dir.join("parts")).unwrap();
        let row = locate(dir, &point(1, 1)).unwrap();
        assert!(matches!(&row.recorded, Recorded::Row { file, .. } if file.ends_with(RUNS_FILE)));
        assert_eq!(
            locate(dir, &point(1, 2)).unwrap().recorded,
            Recorded::NotComputed
        );
        let e = locate(dir, &Target::Key(sweep.job(5).key)).unwrap_err();
        assert!(e.to_string().ends_with("in runs.parquet"), "{e}");
    }

    #[test]
    fn the_replay_gives_the_runners_bits_with_or_without_its_initial_graph() {
        let (tmp, _) = folder();
        let replay = locate(tmp.path(), &point(1, 2)).unwrap();
        let (sweep, job) = (&replay.sweep, &replay.job);
        let g0 = InitialGraph::of(&State::random(&replay.params, &job.seeds()), 2.0);
        let engine = (Kernel::Portable, Neighbours::Auto);
        let ran = crate::exec::runner::run_job(sweep, job, engine, Some(g0));
        let mut states = 0;
        let mut count = |e: Event| states += u64::from(matches!(e, Event::State { .. }));
        let m = replay_with(&replay, Some(10), Kernel::Portable, None, &mut count).unwrap();
        assert_eq!(states, 6, "steps 0, 10, …, 50");
        let mut expected = Map::new();
        crate::exec::frontend::observables_json(
            ran.observables.as_ref().unwrap(),
            replay.params.model,
            &mut expected,
        );
        for (name, value) in &expected {
            assert_eq!(&m[name], value, "{name}");
        }
        assert_eq!(m["job_key"], json!(job.key.to_string()));
        assert_eq!(m["seed"], json!(job.seed));
        assert_eq!(
            (m["point"].clone(), m["realization"].clone()),
            (json!(1), json!(2))
        );
    }

    #[test]
    fn the_default_out_is_beside_the_sweep_folder_and_never_inside_it() {
        let (tmp, _) = folder();
        let replay = locate(tmp.path(), &point(1, 0)).unwrap();
        let out = replay.default_out();
        let name = tmp
            .path()
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        assert!(
            out.ends_with(format!("{name}-replays/point-1-realization-0")),
            "{out:?}"
        );
        assert!(!inside(&out, tmp.path()));
        assert!(inside(&tmp.path().join("new/run"), tmp.path()));
        assert!(inside(&tmp.path().join("parts/../x"), tmp.path()));
        let e = replay_into(
            &replay,
            &tmp.path().join("x"),
            None,
            Kernel::Portable,
            false,
            &mut |_, _| {},
        )
        .unwrap_err();
        assert!(matches!(e, ReplayError::InsideSweep { .. }), "{e}");
        assert!(!tmp.path().join("x").exists());
        let e = replay_with(&replay, Some(0), Kernel::Portable, None, &mut |_| {}).unwrap_err();
        assert!(matches!(e, ReplayError::RecordEveryZero));
    }

    #[test]
    fn a_key_is_32_hex_digits() {
        let key = tiny_sweep().job(0).key;
        assert_eq!(parse_key(&key.to_string()), Some(key));
        assert_eq!(parse_key("abc"), None);
        assert_eq!(parse_key(&format!("+{}", &key.to_string()[1..])), None);
        assert_eq!(parse_key(&"g".repeat(32)), None);
    }
}
