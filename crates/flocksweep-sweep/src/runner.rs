//! Runs a sweep's outstanding jobs on a rayon pool and checkpoints finished ones to Parquet.

use std::collections::HashMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock, mpsc};
use std::time::{Duration, Instant, SystemTime};

use flocksweep_model::{InitialGraph, Kernel, ModelKind, Params, RunOptions, State, run};
use rayon::prelude::*;
use thiserror::Error;

use crate::job::Job;
use crate::job::JobKey;
use crate::record::{JobRecord, STATUS_OK};
use crate::resume::part_name;
use crate::resume::{for_each_part, load_completed, parts_dir};
use crate::shard::Shard;
use crate::spec::Sweep;
use crate::store::{
    StoreError, atomic_write, parquet_bytes, runs_batch, runs_schema, summary_batch,
    summary_schema, write_parquet,
};

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct RunnerConfig {
    /// Worker threads.
    pub threads: usize,
    /// The compiled pair loop.
    pub kernel: Kernel,
    /// Write a checkpoint at least this often while jobs finish.
    pub checkpoint_interval: Duration,
    /// Write a checkpoint whenever this many jobs are waiting.
    pub batch_size: usize,
    /// Set to stop starting jobs; running ones finish and are saved.
    pub stop: Arc<AtomicBool>,
    /// Set to stop waiting for running jobs: what has finished is saved and `execute` returns.
    pub abandon: Arc<AtomicBool>,
    /// This process's share of the jobs.
    pub shard: Shard,
    /// Tool name and version, git commit: written to the provenance record.
    pub tool: (String, Option<String>),
    /// Testing aid: make checkpoint writes fail, as a full disk would, after this many.
    pub fail_after_checkpoints: Option<u64>,
}

/// What the runner reports while it goes.
#[derive(Debug, Clone)]
pub enum RunnerEvent {
    /// Jobs known before starting: `total` in this shard, `done` of them already finished.
    Started {
        /// Jobs of this shard.
        total: u64,
        /// Already finished (from earlier checkpoints).
        done: u64,
        /// Of those, failed.
        failed: u64,
    },
    /// A checkpoint file that could not be read; its jobs run again.
    CorruptCheckpoint {
        /// The file, renamed aside to `*.corrupt`.
        path: PathBuf,
        /// Why it was refused.
        reason: String,
    },
    /// One job finished.
    JobFinished {
        /// Whether it succeeded.
        ok: bool,
    },
    /// A checkpoint was written.
    Checkpoint {
        /// Rows in it.
        rows: usize,
    },
}

/// How a sweep ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outcome {
    /// Jobs in this shard.
    pub total: u64,
    /// Finished (ok or failed), including earlier runs.
    pub done: u64,
    /// Failed, including earlier runs.
    pub failed: u64,
    /// Jobs run by this call.
    pub ran: u64,
    /// Stopped before every job had run.
    pub interrupted: bool,
    /// `runs.parquet` and `summary.parquet` were written.
    pub finalized: bool,
}

/// A sweep that could not run or be saved.
#[derive(Debug, Error)]
pub enum SweepError {
    /// Writing or reading results failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The thread pool could not start.
    #[error("cannot start {threads} worker threads: {message}")]
    Pool {
        /// Threads asked for.
        threads: usize,
        /// Why not.
        message: String,
    },
}

/// Which initial graphs have been computed: λ2(G0) depends only on (model, n, l, r, seed,
/// realization), so it is computed once per distinct combination, not once per job.
#[derive(Default)]
struct G0Cache {
    map: Mutex<HashMap<G0Key, Arc<OnceLock<InitialGraph>>>>,
}

/// (model, n, l bits, r bits, seed, realization).
type G0Key = (ModelKind, usize, u64, u64, u64, u32);

impl G0Cache {
    fn get(&self, p: &Params, job: &Job) -> InitialGraph {
        let key = (
            p.model,
            p.n_agents,
            p.box_side.to_bits(),
            p.radius.to_bits(),
            job.seed,
            job.realization,
        );
        let cell = self
            .map
            .lock()
            .expect("no panics under the lock")
            .entry(key)
            .or_default()
            .clone();
        *cell.get_or_init(|| InitialGraph::of(&State::random(p, &job.seeds()), p.radius))
    }
}

/// Runs one job to a record; a panic or a non-finite state becomes its status.
pub fn run_job(sweep: &Sweep, job: &Job, kernel: Kernel, g0: Option<InitialGraph>) -> JobRecord {
    let params = &sweep.points[job.point as usize].params;
    let started = Instant::now();
    let options = RunOptions {
        initial_graph: g0,
        ..RunOptions::new(kernel)
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        run(params, &job.seeds(), options, &mut |_| {})
    }));
    let (status, observables) = match result {
        Ok(Ok(obs)) => (STATUS_OK.to_string(), Some(obs)),
        Ok(Err(e)) => (format!("failed: {e}"), None),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            (format!("panicked: {msg}"), None)
        }
    };
    JobRecord {
        key: job.key,
        point: job.point,
        realization: job.realization,
        seed: job.seed,
        status,
        wall_s: started.elapsed().as_secs_f64(),
        observables,
    }
}

/// Runs every outstanding job of `sweep` in this shard, checkpointing into `dir/parts/`, and
/// writes `runs.parquet` and `summary.parquet` when the whole (unsharded) sweep is done.
pub fn execute(
    sweep: &Sweep,
    dir: &Path,
    config: &RunnerConfig,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<Outcome, SweepError> {
    let started_at = SystemTime::now();
    let completed = load_completed(dir, on_event)?;
    let mut total = 0u64;
    let (mut done, mut failed) = (0u64, 0u64);
    let mut outstanding: Vec<u64> = Vec::new();
    for job in sweep.jobs() {
        if !config.shard.owns(&job.key) {
            continue;
        }
        total += 1;
        match completed.get(&job.key) {
            Some(&ok) => {
                done += 1;
                failed += u64::from(!ok);
            }
            None => outstanding.push(job.index),
        }
    }
    on_event(RunnerEvent::Started {
        total,
        done,
        failed,
    });

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(config.threads)
        .thread_name(|i| format!("flocksweep-worker-{i}"))
        .build()
        .map_err(|e| SweepError::Pool {
            threads: config.threads,
            message: e.to_string(),
        })?;
    // Bounded, so that workers wait rather than pile up results if the writer falls behind.
    let (tx, rx) = mpsc::sync_channel::<JobRecord>(2 * config.batch_size);
    let mut ran = 0u64;
    let mut writer = PartWriter::new(sweep, dir, &config.shard)?;
    writer.fail_after = config.fail_after_checkpoints;
    // The workers run on a detached thread so that an abandoning second signal can save what
    // has finished and return while jobs are still running.
    let worker = {
        let shared = Arc::new(sweep.clone());
        let stop = config.stop.clone();
        let kernel = config.kernel;
        std::thread::spawn(move || {
            let cache = G0Cache::default();
            pool.install(|| {
                outstanding.par_iter().for_each_with(tx, |tx, &index| {
                    if stop.load(Ordering::SeqCst) {
                        return;
                    }
                    let job = shared.job(index);
                    let g0 = cache.get(&shared.points[job.point as usize].params, &job);
                    let _ = tx.send(run_job(&shared, &job, kernel, Some(g0)));
                });
            });
        })
    };
    let mut last = Instant::now();
    let mut abandoned = false;
    loop {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(rec) => {
                ran += 1;
                done += 1;
                failed += u64::from(!rec.is_ok());
                on_event(RunnerEvent::JobFinished { ok: rec.is_ok() });
                writer.pending.push(rec);
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if config.abandon.load(Ordering::SeqCst) {
            abandoned = true;
            break;
        }
        let due = last.elapsed() >= config.checkpoint_interval
            || writer.pending.len() >= config.batch_size;
        if due && !writer.pending.is_empty() {
            let rows = writer.flush()?;
            on_event(RunnerEvent::Checkpoint { rows });
            last = Instant::now();
        }
    }
    if !writer.pending.is_empty() {
        let rows = writer.flush()?;
        on_event(RunnerEvent::Checkpoint { rows });
    }
    if !abandoned {
        worker.join().map_err(|_| SweepError::Pool {
            threads: config.threads,
            message: "a worker thread panicked".into(),
        })?;
    }
    let interrupted = done < total;
    let mut outcome = Outcome {
        total,
        done,
        failed,
        ran,
        interrupted,
        finalized: false,
    };
    if !interrupted && config.shard.is_whole() {
        finalize(sweep, dir, config, started_at)?;
        outcome.finalized = true;
    }
    Ok(outcome)
}

/// Buffers finished jobs and writes them as checkpoint parts.
struct PartWriter<'a> {
    sweep: &'a Sweep,
    dir: PathBuf,
    tag: String,
    seq: u64,
    pending: Vec<JobRecord>,
    written: u64,
    fail_after: Option<u64>,
}

impl<'a> PartWriter<'a> {
    fn new(sweep: &'a Sweep, dir: &Path, shard: &Shard) -> Result<PartWriter<'a>, SweepError> {
        let parts = parts_dir(dir);
        std::fs::create_dir_all(&parts).map_err(|source| StoreError::Io {
            path: parts.clone(),
            source,
        })?;
        let tag = shard.tag();
        let prefix = format!("part-{tag}-");
        let seq = std::fs::read_dir(&parts)
            .map_err(|source| StoreError::Io {
                path: parts.clone(),
                source,
            })?
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter_map(|n| {
                n.strip_prefix(&prefix)?
                    .split('.')
                    .next()?
                    .parse::<u64>()
                    .ok()
            })
            .max()
            .map_or(0, |m| m + 1);
        Ok(PartWriter {
            sweep,
            dir: parts,
            tag,
            seq,
            pending: Vec::new(),
            written: 0,
            fail_after: None,
        })
    }

    fn flush(&mut self) -> Result<usize, SweepError> {
        self.pending.sort_by_key(|r| (r.point, r.realization));
        let batch = runs_batch(self.sweep, &self.pending);
        let meta = vec![(
            "flocksweep.spec_hash".to_string(),
            self.sweep.spec_hash.clone(),
        )];
        let provisional = self
            .dir
            .join(format!("part-{}-{:06}.parquet", self.tag, self.seq));
        let bytes = parquet_bytes(&provisional, runs_schema(), &[batch], &meta)?;
        // The name carries a hash of the content, so any damage to the file is detected.
        let path = self.dir.join(part_name(&self.tag, self.seq, &bytes));
        if self.fail_after.is_some_and(|limit| self.written >= limit) {
            return Err(StoreError::Io {
                path,
                source: std::io::Error::new(
                    std::io::ErrorKind::StorageFull,
                    "no space left on device (injected by FLOCKSWEEP_FAIL_AFTER_CHECKPOINTS)",
                ),
            }
            .into());
        }
        atomic_write(&path, |f| {
            use std::io::Write;
            f.write_all(&bytes).map_err(|source| StoreError::Io {
                path: path.clone(),
                source,
            })
        })?;
        self.seq += 1;
        self.written += 1;
        let rows = self.pending.len();
        self.pending.clear();
        Ok(rows)
    }
}

/// The sweep's finished jobs, with point and realization of the current expansion.
#[derive(Debug, Clone, Default)]
pub struct Collected {
    /// Records in expansion order (point, then realization).
    pub records: Vec<JobRecord>,
    /// Jobs of the spec with no record.
    pub missing: u64,
    /// The first few missing jobs.
    pub missing_sample: Vec<Job>,
}

/// Gathers the record of every job of `sweep` from the checkpoints of `dir`, in expansion
/// order, with point and realization of the current expansion. Memory: one record per job
/// plus a key index, never a second copy.
pub fn collect_records(
    sweep: &Sweep,
    dir: &Path,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<Collected, StoreError> {
    let index: HashMap<JobKey, u64> = sweep.jobs().map(|j| (j.key, j.index)).collect();
    let mut found: Vec<(u64, JobRecord)> = Vec::with_capacity(index.len());
    for_each_part(dir, on_event, |records| {
        found.extend(
            records
                .into_iter()
                .filter_map(|r| index.get(&r.key).map(|&i| (i, r))),
        );
    })?;
    drop(index);
    found.sort_unstable_by_key(|(i, _)| *i);
    found.dedup_by_key(|(i, _)| *i);
    let mut out = Collected {
        missing: sweep.job_count() - found.len() as u64,
        ..Collected::default()
    };
    if out.missing > 0 {
        let mut present = found.iter().map(|(i, _)| *i).peekable();
        for i in 0..sweep.job_count() {
            if present.peek() == Some(&i) {
                present.next();
            } else if out.missing_sample.len() < 10 {
                out.missing_sample.push(sweep.job(i));
            }
        }
    }
    let r = sweep.realizations as u64;
    out.records = found
        .into_iter()
        .map(|(i, rec)| JobRecord {
            point: (i / r) as u32,
            realization: (i % r) as u32,
            ..rec
        })
        .collect();
    Ok(out)
}

/// The provenance record written into every final Parquet file.
pub fn provenance(sweep: &Sweep, config: &RunnerConfig, started: SystemTime) -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    serde_json::json!({
        "tool": config.tool.0,
        "git_commit": config.tool.1,
        "spec_hash": sweep.spec_hash,
        "started": humantime::format_rfc3339_seconds(started).to_string(),
        "finished": humantime::format_rfc3339_seconds(SystemTime::now()).to_string(),
        "threads": config.threads,
        "host": gethostname::gethostname().to_string_lossy(),
        "cpu": cpu,
        "kernel": config.kernel.name(),
    })
    .to_string()
}

/// Writes `runs.parquet` and `summary.parquet` from every checkpoint of `dir`.
pub fn finalize(
    sweep: &Sweep,
    dir: &Path,
    config: &RunnerConfig,
    started: SystemTime,
) -> Result<(), SweepError> {
    let collected = collect_records(sweep, dir, &|_| {})?;
    debug_assert_eq!(collected.missing, 0, "finalize runs once every job is done");
    write_final(
        sweep,
        dir,
        &collected.records,
        &provenance(sweep, config, started),
    )
}

/// Writes the two final files from sorted records.
pub fn write_final(
    sweep: &Sweep,
    dir: &Path,
    records: &[JobRecord],
    provenance: &str,
) -> Result<(), SweepError> {
    let meta = vec![
        (
            "flocksweep.schema_version".to_string(),
            crate::store::SCHEMA_VERSION.to_string(),
        ),
        ("flocksweep.spec".to_string(), sweep.spec_text.clone()),
        ("flocksweep.spec_hash".to_string(), sweep.spec_hash.clone()),
        ("flocksweep.provenance".to_string(), provenance.to_string()),
    ];
    // Batches are built one at a time as the writer asks for them.
    let batches = records.chunks(65_536).map(|c| runs_batch(sweep, c));
    write_parquet(&dir.join("runs.parquet"), runs_schema(), batches, &meta)?;
    write_parquet(
        &dir.join("summary.parquet"),
        summary_schema(),
        [summary_batch(sweep, records)],
        &meta,
    )?;
    Ok(())
}
