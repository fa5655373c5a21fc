//! `flocksweep status`: how far a sweep folder is, read from its checkpoints' key columns only.

use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::SystemTime;

use arrow::array::{Array, StringArray};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use rayon::prelude::*;

use crate::exec::progress::seconds_left;
use crate::folder::SweepDir;
use crate::folder::checkpoint::{
    Damaged, SESSION_KEY, check_engine, not_of_this_sweep, part_files, read_checked,
};
use crate::folder::finalize::collect_records_as;
use crate::folder::progress::{self, ProgressRecord};
use crate::folder::record::STATUS_OK;
use crate::folder::store::{StoreError, key_values};
use crate::refine::mesh;
use crate::spec::Sweep;
use crate::spec::job::JobKey;

/// The state of a sweep folder.
#[derive(Debug, Clone, PartialEq)]
pub struct StatusReport {
    /// Jobs of the spec.
    pub total: u64,
    /// Of them, finished (ok or failed).
    pub done: u64,
    /// Of them, failed.
    pub failed: u64,
    /// Checkpoint files.
    pub parts: usize,
    /// Rows per shard tag (`all` when not sharded).
    pub rows_by_shard: Vec<(String, u64)>,
    /// Time of the newest checkpoint.
    pub last_checkpoint: Option<SystemTime>,
    /// Jobs per second while jobs were running: the rows of every run divided by the time
    /// from that run's start to its last checkpoint (overlapping runs, such as shards on
    /// several nodes, counted once), so that the gap between an interrupted run and its
    /// resume does not count.
    pub throughput: Option<f64>,
    /// How many runs wrote the checkpoints (parts of releases before the session key count
    /// as one).
    pub sessions: usize,
    /// Whether `runs.parquet` and `summary.parquet` exist.
    pub finalized: bool,
    /// Parts the next run would not use, as it would find them.
    pub problems: Vec<PartProblem>,
    /// Of `done`, the jobs that running shards have finished and not yet checkpointed (read
    /// from their progress files; 0 when none runs).
    pub unsaved: u64,
    /// The progress records of the shards running now.
    pub live: Vec<ProgressRecord>,
    /// Per part: its shard tag, its run's start (Unix seconds), its rows and failed rows, to
    /// tell which of a running shard's jobs its parts already hold.
    part_runs: Vec<PartRun>,
}

/// A checkpoint part that `flocksweep sweep` and `merge` would not use.
#[derive(Debug, Clone, PartialEq)]
pub struct PartProblem {
    /// What the next run does with it.
    pub kind: ProblemKind,
    /// Why, with the part's path: the sweep's own words.
    pub message: String,
}

/// What the next run does with a part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProblemKind {
    /// Damaged (unreadable, or its bytes do not match the hash in its name): set aside as
    /// `*.corrupt`, its jobs run again.
    Damaged,
    /// Another sweep's or another engine's: the folder is refused until it is moved out.
    Foreign,
}

impl StatusReport {
    /// Whether `flocksweep sweep` and `merge` would refuse the folder (a foreign part).
    pub fn refused(&self) -> bool {
        self.problems.iter().any(|p| p.kind == ProblemKind::Foreign)
    }
}

impl PartProblem {
    /// The line a front end prints: what is wrong, and what the next run does about it.
    pub fn describe(&self) -> String {
        match self.kind {
            ProblemKind::Damaged => format!(
                "{}; the next run sets it aside as *.corrupt and runs its jobs again",
                self.message
            ),
            ProblemKind::Foreign => format!(
                "{}; `flocksweep sweep` and `merge` refuse the folder until then",
                self.message
            ),
        }
    }
}

/// A folder's time left, which every front end prints (`flocksweep status`, `plan DIR`,
/// Python's `status()`, `serve`): [`seconds_left`] of its jobs left at its throughput (a
/// running shard's own rate while one runs, else the checkpoints'). The jobs left are 0 once
/// every job is done (for a refining sweep, every level); for a refining sweep, those of the
/// level it is on and, extrapolated, of the levels after it (its total is the full mesh, most
/// of which it never computes); otherwise the spec's jobs not yet done. `None` until a
/// throughput is measured.
pub fn time_left(report: &StatusReport, level: Option<&LevelReport>) -> Option<f64> {
    let left = match level {
        _ if report.finalized => 0,
        Some(l) => l.jobs_left().saturating_sub(report.unsaved),
        None => report.total.saturating_sub(report.done),
    };
    seconds_left(left, report.throughput)
}

/// Seconds as `flocksweep status` writes them (its time left, its last checkpoint's age) and
/// `serve` shows them: `1h02m03s`, `4m05s` or `6.7s`.
pub fn format_secs(s: f64) -> String {
    if s < 60.0 {
        format!("{s:.1}s")
    } else if s < 3600.0 {
        format!("{}m{:02}s", (s / 60.0) as u64, (s % 60.0) as u64)
    } else {
        format!(
            "{}h{:02}m{:02}s",
            (s / 3600.0) as u64,
            ((s % 3600.0) / 60.0) as u64,
            (s % 60.0) as u64
        )
    }
}

/// A rate to 3 significant figures, as every front end prints jobs per second: `16.99` →
/// `17.0`, `0.12345` → `0.123`, `12345` → `12300`.
pub fn format_rate(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let decimals = 2 - x.abs().log10().floor() as i32;
    if decimals >= 0 {
        format!("{x:.*}", decimals as usize)
    } else {
        let unit = 10f64.powi(-decimals);
        format!("{:.0}", (x / unit).round() * unit)
    }
}

/// A moment as `flocksweep status` and Python's `status()` write it: RFC 3339 to the second,
/// UTC (`2026-12-24T21:24:08Z`).
pub fn format_time(t: SystemTime) -> String {
    humantime::format_rfc3339_seconds(t).to_string()
}

/// Reads the status of `dir` for `sweep` (its `spec.toml`): [`saved_status`], with the jobs
/// that running shards have finished since their last checkpoint ([`StatusReport::with_live`]).
pub fn status(dir: &Path, sweep: &Sweep) -> Result<StatusReport, StoreError> {
    Ok(saved_status(dir, sweep)?.with_live(dir))
}

impl StatusReport {
    /// The report with the progress files of the shards running now: their jobs finished
    /// and not yet in a part count as done, and their rates as the throughput. A running
    /// shard's jobs that its parts already hold (a part written after its progress file) are
    /// not counted twice.
    pub fn with_live(mut self, dir: &Path) -> StatusReport {
        let live = progress::read_live(dir);
        let (mut unsaved, mut failed, mut rate) = (0u64, 0u64, Some(0.0));
        for r in &live {
            let (rows, failed_rows) = self
                .part_runs
                .iter()
                .filter(|(tag, started, ..)| *tag == r.shard && *started >= r.run_started - 0.01)
                .fold((0, 0), |(a, b), p| (a + p.2, b + p.3));
            let mine = r.unsaved.saturating_sub(rows.saturating_sub(r.saved));
            unsaved += mine;
            failed += r
                .unsaved_failed
                .saturating_sub(failed_rows.saturating_sub(r.saved_failed))
                .min(mine);
            rate = rate.zip(r.rate).map(|(a, b)| a + b);
        }
        let unsaved = unsaved.min(self.total.saturating_sub(self.done));
        self.done += unsaved;
        self.failed += failed.min(unsaved);
        self.unsaved = unsaved;
        if !live.is_empty() && rate.is_some_and(|r| r > 0.0) {
            self.throughput = rate;
        }
        self.live = live;
        self
    }
}

/// Reads the status of `dir` for `sweep` (its `spec.toml`) from its checkpoints alone: each
/// part's key and status columns, after the checks a run makes (its hash, its engine,
/// whether any of its jobs is one of the sweep's), so that it reports what the next run
/// would find.
pub fn saved_status(dir: &Path, sweep: &Sweep) -> Result<StatusReport, StoreError> {
    // Whether each key is a job of the sweep is set below.
    let mut statuses: KeyStatus = HashMap::new();
    // Keys met again in a later part, with that part.
    let mut again: Vec<(JobKey, u32)> = Vec::new();
    let mut times: Vec<(SystemTime, u64)> = Vec::new();
    // Per run (its start in Unix seconds, or None for parts without the key): the time and
    // rows of each of its parts.
    let mut sessions: HashMap<Option<String>, Vec<(f64, u64)>> = HashMap::new();
    let mut by_shard: HashMap<String, u64> = HashMap::new();
    let mut problems = Vec::new();
    let mut part_runs = Vec::new();
    let files = part_files(dir)?;
    let mut rows_of = vec![0u64; files.len()];
    for (index, path) in files.iter().enumerate() {
        let problem = |kind, e: StoreError| PartProblem {
            kind,
            message: e.to_string(),
        };
        let part = match read_keys(path) {
            Ok(part) => part,
            Err(e @ StoreError::ForeignPart { .. }) => {
                problems.push(problem(ProblemKind::Foreign, e));
                continue;
            }
            Err(e) => {
                problems.push(problem(ProblemKind::Damaged, e));
                continue;
            }
        };
        rows_of[index] = part.rows;
        let failed_rows = part.keys.iter().filter(|(_, ok)| !ok).count() as u64;
        for (key, ok) in part.keys {
            match statuses.entry(key) {
                std::collections::hash_map::Entry::Vacant(v) => {
                    v.insert((ok, index as u32, AtomicBool::new(false)));
                }
                std::collections::hash_map::Entry::Occupied(_) => again.push((key, index as u32)),
            }
        }
        if let Ok(modified) = std::fs::metadata(path).and_then(|m| m.modified()) {
            times.push((modified, part.rows));
            let at = modified
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64());
            sessions
                .entry(part.session.clone())
                .or_default()
                .push((at, part.rows));
        }
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let tag = name
            .strip_prefix("part-")
            .and_then(|n| n.split('-').next())
            .unwrap_or("?");
        *by_shard.entry(tag.to_string()).or_default() += part.rows;
        let started = part.session.as_deref().and_then(|s| s.parse::<f64>().ok());
        part_runs.push((
            tag.to_string(),
            started.unwrap_or(0.0),
            part.rows,
            failed_rows,
        ));
    }
    // Hashing every job's key dominates for large sweeps: spread it over the cores.
    let (done, failed) = (0..sweep.job_count())
        .into_par_iter()
        .map(|i| match statuses.get(&sweep.job(i).key) {
            Some((ok, _, member)) => {
                member.store(true, Ordering::Relaxed);
                (1u64, u64::from(!ok))
            }
            None => (0, 0),
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    problems.extend(foreign_parts(&files, &rows_of, &statuses, &again, sweep));
    times.sort();
    let n_sessions = sessions.len();
    let throughput = running_throughput(sessions);
    let mut rows_by_shard: Vec<(String, u64)> = by_shard.into_iter().collect();
    rows_by_shard.sort();
    Ok(StatusReport {
        total: sweep.job_count(),
        done,
        failed,
        parts: files.len(),
        rows_by_shard,
        last_checkpoint: times.last().map(|t| t.0),
        throughput,
        sessions: n_sessions,
        finalized: SweepDir::of(dir).is_finalized(),
        problems,
        unsaved: 0,
        live: Vec::new(),
        part_runs,
    })
}

/// What [`StatusReport::with_live`] needs of a part: its shard tag, its run's start (Unix
/// seconds), its rows and of them failed.
type PartRun = (String, f64, u64, u64);

/// Per key: succeeded, its first part, whether it is a job of the sweep.
type KeyStatus = HashMap<JobKey, (bool, u32, AtomicBool)>;

/// The parts none of whose jobs is the sweep's (`statuses` marked), as the run refuses them:
/// another sweep's. `again`: keys met again in a later part, with that part.
fn foreign_parts(
    files: &[std::path::PathBuf],
    rows_of: &[u64],
    statuses: &KeyStatus,
    again: &[(JobKey, u32)],
    sweep: &Sweep,
) -> Vec<PartProblem> {
    let mut used = vec![false; files.len()];
    for (_, part, member) in statuses.values() {
        used[*part as usize] |= member.load(Ordering::Relaxed);
    }
    for (key, part) in again {
        used[*part as usize] |= statuses[key].2.load(Ordering::Relaxed);
    }
    files
        .iter()
        .enumerate()
        .filter(|&(index, _)| rows_of[index] > 0 && !used[index])
        .map(|(index, path)| PartProblem {
            kind: ProblemKind::Foreign,
            message: not_of_this_sweep(path, rows_of[index] as usize, &sweep.spec_hash).to_string(),
        })
        .collect()
}

/// What `status` reads of one part.
struct PartKeys {
    rows: u64,
    /// The run that wrote it (its start), where the part names one.
    session: Option<String>,
    /// Each row's key and whether it succeeded.
    keys: Vec<(JobKey, bool)>,
}

/// The key and status columns of a part, after the checks of [`read_part`]: its hash and
/// its engine.
///
/// [`read_part`]: crate::folder::checkpoint::read_part
fn read_keys(path: &Path) -> Result<PartKeys, StoreError> {
    let fmt = |e: &dyn std::fmt::Display| StoreError::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let bytes = bytes::Bytes::from(read_checked(path)?);
    let builder = ParquetRecordBatchReaderBuilder::try_new(bytes).map_err(|e| fmt(&e))?;
    let meta = key_values(builder.metadata());
    check_engine(path, &meta)?;
    let session = meta
        .into_iter()
        .find(|(k, _)| k == SESSION_KEY)
        .map(|(_, v)| v);
    let rows = builder.metadata().file_metadata().num_rows() as u64;
    let mask = ProjectionMask::columns(builder.parquet_schema(), ["job_key", "status"]);
    let reader = builder.with_projection(mask).build().map_err(|e| fmt(&e))?;
    let mut keys = Vec::with_capacity(rows as usize);
    for batch in reader {
        let batch = batch.map_err(|e| fmt(&e))?;
        let (Some(k), Some(st)) = (
            batch
                .column_by_name("job_key")
                .and_then(|c| c.as_any().downcast_ref::<StringArray>()),
            batch
                .column_by_name("status")
                .and_then(|c| c.as_any().downcast_ref::<StringArray>()),
        ) else {
            return Err(fmt(&"job_key or status column missing"));
        };
        for i in 0..k.len() {
            let key = k
                .value(i)
                .parse::<JobKey>()
                .map_err(|_| fmt(&format!("bad job_key {:?}", k.value(i))))?;
            keys.push((key, st.value(i) == STATUS_OK));
        }
    }
    Ok(PartKeys {
        rows,
        session,
        keys,
    })
}

/// Jobs per second while jobs ran. Each run with a known start contributes the interval from
/// its start to its last part and all its rows; parts without a start (older releases) the
/// interval from their first part to their last and the rows after the first. Rows are
/// divided by the length of the union of the intervals, so sequential runs add their running
/// times and concurrent ones (shards) share theirs.
fn running_throughput(sessions: HashMap<Option<String>, Vec<(f64, u64)>>) -> Option<f64> {
    let mut intervals: Vec<(f64, f64)> = Vec::new();
    let mut rows = 0u64;
    for (start, mut parts) in sessions {
        parts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let last = parts.last()?.0;
        match start.and_then(|s| s.parse::<f64>().ok()) {
            Some(begin) => {
                intervals.push((begin.min(last), last));
                rows += parts.iter().map(|p| p.1).sum::<u64>();
            }
            None if parts.len() >= 2 => {
                intervals.push((parts[0].0, last));
                rows += parts[1..].iter().map(|p| p.1).sum::<u64>();
            }
            None => {}
        }
    }
    intervals.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut span = 0.0;
    let mut current: Option<(f64, f64)> = None;
    for (a, b) in intervals {
        current = match current {
            Some((c0, c1)) if a <= c1 => Some((c0, c1.max(b))),
            Some((c0, c1)) => {
                span += c1 - c0;
                Some((a, b))
            }
            None => Some((a, b)),
        };
    }
    if let Some((c0, c1)) = current {
        span += c1 - c0;
    }
    (span > 0.0 && rows > 0).then(|| rows as f64 / span)
}

/// Where a refining sweep stands: its level and that level's jobs, from every record found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LevelReport {
    /// The level being computed (the first with jobs not finished, or the finest).
    pub level: u8,
    /// The finest level.
    pub levels: u8,
    /// Jobs of the level.
    pub level_jobs: u64,
    /// Of them, not finished.
    pub outstanding: u64,
    /// Jobs of levels 0 to `level`.
    pub jobs_so_far: u64,
    /// Jobs of the full mesh.
    pub mesh_jobs: u64,
    /// Every level is done.
    pub complete: bool,
    /// Jobs of the levels after `level`, extrapolated from those so far (0 once complete).
    pub later_jobs: u64,
}

impl LevelReport {
    /// Jobs not yet finished: of the level being computed and, extrapolated, of the levels
    /// after it; 0 once complete.
    pub fn jobs_left(&self) -> u64 {
        if self.complete {
            0
        } else {
            self.outstanding + self.later_jobs
        }
    }
}

/// The level report of `dir` when `sweep` refines (reads every checkpoint in full, since the
/// levels depend on the results; a damaged part is skipped, never moved), `None` otherwise.
pub fn refine_status(dir: &Path, sweep: &Sweep) -> Result<Option<LevelReport>, StoreError> {
    let Some(refine) = &sweep.refine else {
        return Ok(None);
    };
    let collected = collect_records_as(sweep, dir, Damaged::Skip, &|_| {})?;
    let plan = mesh::plan(sweep, refine, &collected.records);
    Ok(Some(LevelReport {
        level: plan.level,
        levels: plan.levels,
        level_jobs: plan.level_jobs,
        outstanding: plan.outstanding.len() as u64,
        jobs_so_far: plan.jobs_so_far,
        mesh_jobs: sweep.job_count(),
        complete: plan.complete,
        later_jobs: plan.later_jobs(sweep.job_count()),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_have_three_significant_figures() {
        for (x, want) in [
            (16.9933, "17.0"),
            (0.12345, "0.123"),
            (123.456, "123"),
            (12345.0, "12300"),
            (0.0, "0"),
            (2.0, "2.00"),
        ] {
            assert_eq!(format_rate(x), want, "{x}");
        }
    }

    #[test]
    fn the_throughput_counts_the_time_jobs_ran_and_not_the_gap_between_runs() {
        let run = |start: f64, parts: &[(f64, u64)]| (Some(format!("{start:.3}")), parts.to_vec());
        // 100 rows in 10 s, an idle hour, then 100 more in 10 s: 10 jobs/s, not 200/3620.
        let two = HashMap::from([
            run(0.0, &[(5.0, 50), (10.0, 50)]),
            run(3610.0, &[(3615.0, 50), (3620.0, 50)]),
        ]);
        assert_eq!(running_throughput(two), Some(10.0));
        // Two shards running at once share their time: 200 rows in the same 10 s.
        let shards = HashMap::from([run(0.0, &[(10.0, 100)]), run(0.5, &[(10.0, 100)])]);
        assert_eq!(running_throughput(shards), Some(20.0));
        // Parts of an older release, without a start: first to last part, as before.
        let old = HashMap::from([(None, vec![(0.0, 30), (4.0, 20), (10.0, 20)])]);
        assert_eq!(running_throughput(old), Some(4.0));
        assert_eq!(
            running_throughput(HashMap::from([(None, vec![(1.0, 9)])])),
            None
        );
    }
    use crate::Shard;
    use crate::exec::events::RunnerEvent;
    use crate::folder::checkpoint::parts_dir;
    use crate::testutil::{TINY, record, tiny_sweep, write_part};

    #[test]
    fn counts_done_and_failed_jobs_from_the_parts() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        let empty = status(dir.path(), &sweep).unwrap();
        assert_eq!(
            (empty.total, empty.done, empty.failed, empty.parts),
            (6, 0, 0, 0)
        );
        assert_eq!(empty.throughput, None);
        assert_eq!(empty.last_checkpoint, None);

        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 0, true), record(&sweep, 1, false)],
        );
        let half = Shard { index: 2, count: 2 };
        write_part(
            &sweep,
            dir.path(),
            half,
            vec![
                record(&sweep, 3, true),
                record(&sweep, 4, false),
                record(&sweep, 5, true),
            ],
        );
        // A job saved twice counts once.
        write_part(&sweep, dir.path(), half, vec![record(&sweep, 3, true)]);
        let report = status(dir.path(), &sweep).unwrap();
        assert_eq!(report.total, 6);
        assert_eq!(report.done, 5);
        assert_eq!(report.failed, 2);
        assert_eq!(report.parts, 3);
        assert_eq!(
            report.rows_by_shard,
            [("all".to_string(), 2), ("s0002of0002".to_string(), 4)]
        );
        assert!(report.last_checkpoint.is_some());
        assert!(!report.finalized);
        // The part that only repeats another's job is this sweep's all the same.
        assert_eq!(report.problems, []);
        if let Some(eta) = time_left(&report, None) {
            assert!(eta >= 0.0 && eta.is_finite(), "{eta}");
        }
    }

    #[test]
    fn an_unreadable_part_counts_as_not_done_and_is_left_in_place() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 0, true)],
        );
        let junk = parts_dir(dir.path()).join("part-all-000001-0123456789abcdef.parquet");
        std::fs::write(&junk, b"not parquet").unwrap();
        let report = status(dir.path(), &sweep).unwrap();
        assert_eq!((report.done, report.failed, report.parts), (1, 0, 2));
        assert_eq!(report.rows_by_shard, [("all".to_string(), 1)]);
        assert!(
            junk.exists(),
            "status only reads; the next run sets it aside"
        );
        assert_eq!(report.problems.len(), 1);
        assert_eq!(report.problems[0].kind, ProblemKind::Damaged);
        assert!(!report.refused());
        let line = report.problems[0].describe();
        assert!(
            line.contains("part-all-000001-0123456789abcdef.parquet")
                && line.contains("sets it aside as *.corrupt"),
            "{line}"
        );
    }

    #[test]
    fn a_part_of_another_sweep_is_reported_as_the_run_refuses_it() {
        let sweep = tiny_sweep();
        let other = Sweep::from_str(&TINY.replace("seed = 7", "seed = 8"), "other.toml").unwrap();
        let dir = tempfile::tempdir().unwrap();
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 0, true)],
        );
        write_part(
            &other,
            dir.path(),
            Shard::WHOLE,
            vec![record(&other, 1, true)],
        );
        let report = status(dir.path(), &sweep).unwrap();
        assert_eq!((report.done, report.parts), (1, 2));
        assert!(report.refused());
        let line = report.problems[0].describe();
        assert!(
            line.contains("none of its 1 jobs is a job of this folder's spec")
                && line.contains("refuse the folder"),
            "{line}"
        );
        // The run's reading of the parts refuses it in the same words.
        let found = crate::folder::finalize::PartIndex::build_as(
            &sweep,
            dir.path(),
            Damaged::Skip,
            &|_| {},
        );
        assert_eq!(
            found.err().map(|e| e.to_string()),
            Some(report.problems[0].message.clone())
        );
    }

    #[test]
    fn a_running_shard_s_unsaved_jobs_count_as_done_once() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        // An earlier run saved job 0.
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 0, true)],
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
        let _lock =
            crate::folder::lock::FolderLock::acquire(dir.path(), "all", "sweep", "").unwrap();
        let mut tracker = crate::exec::progress::Tracker::new(1);
        tracker.on(&RunnerEvent::Started {
            total: 6,
            done: 1,
            failed: 0,
        });
        for ok in [true, false, true] {
            tracker.on(&RunnerEvent::JobFinished { ok });
        }
        progress::write(dir.path(), &tracker.record("all", 30.0)).unwrap();
        let report = status(dir.path(), &sweep).unwrap();
        assert_eq!((report.done, report.failed, report.unsaved), (4, 1, 3));
        assert!(report.throughput.is_some(), "the running shard's rate");
        assert_eq!(saved_status(dir.path(), &sweep).unwrap().done, 1);
        // This run checkpoints two of them, and its progress file is not yet rewritten: the
        // part holds them, so they are not counted again.
        std::thread::sleep(std::time::Duration::from_millis(20));
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 1, true), record(&sweep, 2, false)],
        );
        let report = status(dir.path(), &sweep).unwrap();
        assert_eq!((report.done, report.failed, report.unsaved), (4, 1, 1));
        // With the lock gone, the file is a dead run's and is ignored.
        drop(_lock);
        let report = status(dir.path(), &sweep).unwrap();
        assert_eq!((report.done, report.unsaved), (3, 0));
    }

    #[test]
    fn a_folder_with_both_final_files_is_finalized() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            (0..6).map(|i| record(&sweep, i, true)).collect(),
        );
        std::fs::write(dir.path().join("runs.parquet"), b"").unwrap();
        assert!(!status(dir.path(), &sweep).unwrap().finalized);
        std::fs::write(dir.path().join("summary.parquet"), b"").unwrap();
        let report = status(dir.path(), &sweep).unwrap();
        assert!(report.finalized);
        assert_eq!((report.done, report.failed), (6, 0));
        assert_eq!(time_left(&report, None), Some(0.0));
    }

    #[test]
    fn the_eta_is_the_jobs_left_at_the_measured_throughput() {
        let report = StatusReport {
            total: 100,
            done: 40,
            failed: 0,
            parts: 2,
            rows_by_shard: Vec::new(),
            last_checkpoint: None,
            throughput: Some(4.0),
            sessions: 1,
            finalized: false,
            problems: Vec::new(),
            unsaved: 0,
            live: Vec::new(),
            part_runs: Vec::new(),
        };
        assert_eq!(time_left(&report, None), Some(15.0));
        let stalled = StatusReport {
            throughput: Some(0.0),
            ..report.clone()
        };
        assert_eq!(time_left(&stalled, None), None);
        // A refining sweep: its level's jobs left, not the full mesh's; 0 once complete.
        let level = LevelReport {
            level: 1,
            levels: 3,
            level_jobs: 20,
            outstanding: 8,
            jobs_so_far: 50,
            mesh_jobs: 100,
            complete: false,
            later_jobs: 12,
        };
        // The level's 8 jobs left and the later levels' 12, at 4 jobs/s.
        assert_eq!(time_left(&report, Some(&level)), Some(5.0));
        let done = LevelReport {
            outstanding: 0,
            complete: true,
            ..level
        };
        assert_eq!(time_left(&report, Some(&done)), Some(0.0));
        let all_done = StatusReport {
            done: 100,
            ..report
        };
        assert_eq!(time_left(&all_done, None), Some(0.0));
    }
}
