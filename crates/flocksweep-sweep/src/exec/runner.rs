//! Runs a sweep's outstanding jobs on a rayon pool and checkpoints finished ones to Parquet.

use std::collections::HashMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock, mpsc};
use std::time::{Duration, Instant, SystemTime};

use flocksweep_model::{
    InitialGraph, Kernel, ModelKind, Neighbours, Observables, Params, RunOptions, State,
    run_readings,
};
use rayon::prelude::*;
use thiserror::Error;

use crate::exec::events::RunnerEvent;
use crate::exec::frontend::FIRST_CHECKPOINT_S;
use crate::folder::checkpoint::{FaultInjection, PartWriter};
use crate::folder::finalize::{
    PartIndex, RunInfo, collect_records, finalize, provenance, write_final, write_level_mesh,
};
use crate::folder::lock::{FolderLock, LockError};
use crate::folder::record::{JobRecord, STATUS_OK};
use crate::folder::store::StoreError;
use crate::refine::mesh;
use crate::refine::{NOT_COMPUTED, Refine};
use crate::spec::Sweep;
use crate::spec::job::Job;
use crate::spec::shard::Shard;
use crate::spec::trajectories::Trajectories;

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct RunnerConfig {
    /// Worker threads.
    pub threads: usize,
    /// The compiled pair loop.
    pub kernel: Kernel,
    /// The flocking step's neighbour search ([`Neighbours::Auto`] and
    /// [`Neighbours::AllPairs`] give the same bits).
    pub neighbours: Neighbours,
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
    /// A refining sweep runs only its current level (this shard's share) and returns.
    pub one_level: bool,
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
    /// Another live process runs this folder and shard.
    #[error(transparent)]
    Locked(#[from] LockError),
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

/// Runs one job alone to a record; a panic or a non-finite state becomes its status.
#[cfg(test)]
pub(crate) fn run_job(
    sweep: &Sweep,
    job: &Job,
    engine: (Kernel, Neighbours),
    g0: Option<InitialGraph>,
) -> JobRecord {
    run_trajectory(sweep, std::slice::from_ref(job), engine, g0)
        .pop()
        .expect("one job")
}

/// Runs the jobs of one trajectory ([`Trajectories`]: one job, or several that differ only in
/// t_end, window and sample_every) to their records, in the order given: one integration to
/// the longest, read as each job ([`run_readings`]), each record the bits of the job run
/// alone. A panic becomes every job's status. Each job's `wall_s` is its share of the
/// integration's time, in proportion to the steps it adds beyond the shorter jobs' (the whole
/// time for a job alone), so that the jobs' `wall_s` add up to the time spent.
pub(crate) fn run_trajectory(
    sweep: &Sweep,
    jobs: &[Job],
    (kernel, neighbours): (Kernel, Neighbours),
    g0: Option<InitialGraph>,
) -> Vec<JobRecord> {
    let params: Vec<Params> = jobs
        .iter()
        .map(|job| sweep.points.params(job.point as usize))
        .collect();
    let started = Instant::now();
    let options = RunOptions {
        initial_graph: g0,
        neighbours,
        ..RunOptions::new(kernel)
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        run_readings(&params, &jobs[0].seeds(), options, &mut |_| {})
    }));
    let wall = started.elapsed().as_secs_f64();
    let shares = step_shares(&params);
    let outcomes: Vec<(String, Option<Observables>)> = match result {
        Ok(results) => results
            .into_iter()
            .map(|r| match r {
                Ok(obs) => (STATUS_OK.to_string(), Some(obs)),
                Err(e) => (format!("failed: {e}"), None),
            })
            .collect(),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            vec![(format!("panicked: {msg}"), None); jobs.len()]
        }
    };
    jobs.iter()
        .zip(outcomes)
        .zip(shares)
        .map(|((job, (status, observables)), share)| JobRecord {
            key: job.key,
            point: job.point,
            realization: job.realization,
            seed: job.seed,
            status,
            wall_s: wall * share,
            observables,
        })
        .collect()
}

/// Each reading's share of one integration: the steps it adds beyond the next shorter
/// reading's, over the longest's (readings of equal length split their stretch evenly).
fn step_shares(params: &[Params]) -> Vec<f64> {
    let steps: Vec<u64> = params.iter().map(|p| p.steps()).collect();
    let mut ends: Vec<u64> = steps.clone();
    ends.sort_unstable();
    ends.dedup();
    let total = *ends.last().unwrap_or(&0);
    if total == 0 {
        return vec![1.0 / params.len().max(1) as f64; params.len()];
    }
    steps
        .iter()
        .map(|&s| {
            let at = ends.partition_point(|&e| e < s);
            let before = if at == 0 { 0 } else { ends[at - 1] };
            let alike = steps.iter().filter(|&&t| t == s).count();
            (s - before) as f64 / total as f64 / alike as f64
        })
        .collect()
}

/// Runs every outstanding job of `sweep` in this shard, checkpointing into `dir/parts/`, and
/// writes `runs.parquet` and `summary.parquet` when the whole (unsharded) sweep is done.
pub fn execute(
    sweep: &Sweep,
    dir: &Path,
    config: &RunnerConfig,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<Outcome, SweepError> {
    execute_with_faults(sweep, dir, config, FaultInjection::NONE, on_event)
}

impl RunnerConfig {
    /// What the provenance record says of a run with this configuration begun at `started`.
    fn run_info(&self, started: SystemTime) -> RunInfo {
        RunInfo {
            tool: self.tool.clone(),
            threads: self.threads,
            kernel: self.kernel,
            started,
        }
    }
}

/// [`execute`], with checkpoint writes that fail on purpose as `faults` asks: the testing path
/// of `flocksweep sweep` (see [`FaultInjection`]).
pub fn execute_with_faults(
    sweep: &Sweep,
    dir: &Path,
    config: &RunnerConfig,
    faults: FaultInjection,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<Outcome, SweepError> {
    let shard = config.shard;
    let what = if shard.is_whole() {
        String::new()
    } else {
        format!(" (shard {}/{})", shard.index, shard.count)
    };
    // Held until this function returns: the whole run, the last checkpoint and the final files.
    let lock = FolderLock::acquire(dir, &shard.tag(), "sweep", &what)?;
    lock.report_takeover(on_event);
    if let Some(refine) = &sweep.refine {
        let outcome = execute_levels(sweep, refine, dir, config, faults, on_event);
        drop(lock);
        return outcome;
    }
    let started_at = SystemTime::now();
    let completed = PartIndex::build(sweep, dir, on_event)?;
    let trajectories = Trajectories::of(sweep);
    let mut total = 0u64;
    let (mut done, mut failed) = (0u64, 0u64);
    let mut outstanding: Vec<u64> = Vec::new();
    for job in sweep.jobs() {
        if !config.shard.owns(&trajectories.owner_key(sweep, &job)) {
            continue;
        }
        total += 1;
        if completed.is_done(job.index) {
            done += 1;
            failed += u64::from(!completed.is_ok(job.index));
        } else {
            outstanding.push(job.index);
        }
    }
    drop(completed);
    on_event(RunnerEvent::Started {
        total,
        done,
        failed,
    });

    let (ran, _abandoned) = run_jobs(
        sweep,
        dir,
        config,
        faults,
        trajectories.group(sweep, &outstanding),
        &mut done,
        &mut failed,
        on_event,
    )?;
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
        let run = config.run_info(started_at);
        finalize(sweep, dir, &run)?;
        outcome.finalized = true;
    }
    drop(lock);
    Ok(outcome)
}

/// Runs the jobs `outstanding` (indices, in groups that share a trajectory: see
/// [`Trajectories::group`]) on a rayon pool, a group at a time, checkpointing them as they
/// finish; `done` and `failed` count them. Returns the jobs run and whether the run was
/// abandoned.
#[allow(clippy::too_many_arguments)]
fn run_jobs(
    sweep: &Sweep,
    dir: &Path,
    config: &RunnerConfig,
    faults: FaultInjection,
    outstanding: Vec<Vec<u64>>,
    done: &mut u64,
    failed: &mut u64,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<(u64, bool), SweepError> {
    let mut ran = 0u64;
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
    let mut writer = PartWriter::new(sweep, dir, &config.shard, faults)?;
    // The workers run on a detached thread so that an abandoning second signal can save what
    // has finished and return while jobs are still running.
    let worker = {
        let shared = Arc::new(sweep.clone());
        let stop = config.stop.clone();
        let engine = (config.kernel, config.neighbours);
        std::thread::spawn(move || {
            let cache = G0Cache::default();
            pool.install(|| {
                outstanding.par_iter().for_each_with(tx, |tx, group| {
                    if stop.load(Ordering::SeqCst) {
                        return;
                    }
                    let jobs: Vec<Job> = group.iter().map(|&i| shared.job(i)).collect();
                    // One initial condition and r for the whole group.
                    let g0 = cache.get(&shared.points.params(jobs[0].point as usize), &jobs[0]);
                    for rec in run_trajectory(&shared, &jobs, engine, Some(g0)) {
                        let _ = tx.send(rec);
                    }
                });
            });
        })
    };
    let mut last = Instant::now();
    // The first checkpoint comes early, so that a diagram appears within seconds.
    let mut interval = config
        .checkpoint_interval
        .min(Duration::from_secs_f64(FIRST_CHECKPOINT_S));
    let mut abandoned = false;
    loop {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(rec) => {
                ran += 1;
                *done += 1;
                *failed += u64::from(!rec.is_ok());
                on_event(RunnerEvent::JobFinished { ok: rec.is_ok() });
                writer.push(rec);
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if config.abandon.load(Ordering::SeqCst) {
            abandoned = true;
            break;
        }
        let due = last.elapsed() >= interval || writer.pending() >= config.batch_size;
        if due && writer.pending() > 0 {
            let rows = writer.flush()?;
            on_event(RunnerEvent::Checkpoint { rows });
            last = Instant::now();
            interval = config.checkpoint_interval;
        }
    }
    if writer.pending() > 0 {
        let rows = writer.flush()?;
        on_event(RunnerEvent::Checkpoint { rows });
    }
    if !abandoned {
        worker.join().map_err(|_| SweepError::Pool {
            threads: config.threads,
            message: "a worker thread panicked".into(),
        })?;
    }
    Ok((ran, abandoned))
}

/// This shard's jobs of the levels decided so far, and how many of them failed.
fn shard_counts(
    sweep: &Sweep,
    plan: &mesh::Plan,
    records: &[JobRecord],
    (shard, trajectories): (&Shard, &Trajectories),
) -> (u64, u64) {
    let owns = |job: &Job| shard.owns(&trajectories.owner_key(sweep, job));
    let mut total = 0u64;
    for (point, &level) in plan.point_level.iter().enumerate() {
        if level != NOT_COMPUTED {
            total += sweep
                .jobs_of_point(point as u32)
                .filter(|job| owns(job))
                .count() as u64;
        }
    }
    let r = sweep.realizations as u64;
    let failed = records
        .iter()
        .filter(|rec| {
            plan.computed(rec.point)
                && !rec.is_ok()
                && owns(&sweep.job(rec.point as u64 * r + rec.realization as u64))
        })
        .count() as u64;
    (total, failed)
}

/// The picture so far of a whole refining sweep at `plan.level`: the levels before it are
/// finished, so their `mesh.parquet` is written and reported.
fn mesh_so_far(
    sweep: &Sweep,
    dir: &Path,
    records: &[JobRecord],
    plan: &mesh::Plan,
    run: RunInfo,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<(), SweepError> {
    let level = plan.level - 1;
    let path = write_level_mesh(sweep, dir, records, plan, level, &run)?;
    on_event(RunnerEvent::LevelWritten {
        level,
        levels: plan.levels,
        path,
    });
    Ok(())
}

/// The event of a refining sweep's level `plan.level`, started or found finished.
fn level_event(sweep: &Sweep, plan: &mesh::Plan) -> RunnerEvent {
    RunnerEvent::Level {
        level: plan.level,
        levels: plan.levels,
        jobs: plan.level_jobs,
        outstanding: plan.outstanding.len() as u64,
        jobs_so_far: plan.jobs_so_far,
        mesh_jobs: sweep.job_count(),
        later_jobs: plan.later_jobs(sweep.job_count()),
    }
}

/// [`execute_with_faults`] for a refining sweep: level by level, each level's jobs (this
/// shard's share) decided from the finished jobs of the levels before it. A shard whose share
/// of a level is done while other shards' jobs of it are not stops there (not interrupted);
/// the next run, or `flocksweep merge`, goes on from the folder's records.
fn execute_levels(
    sweep: &Sweep,
    refine: &Refine,
    dir: &Path,
    config: &RunnerConfig,
    faults: FaultInjection,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<Outcome, SweepError> {
    let started_at = SystemTime::now();
    let trajectories = Trajectories::of(sweep);
    let mut ran = 0u64;
    // With `one_level`, set once a level's jobs are done: the next pass writes that level's
    // mesh and stops.
    let mut level_done = false;
    loop {
        let collected = collect_records(sweep, dir, on_event)?;
        let plan = mesh::plan(sweep, refine, &collected.records);
        let (total, mut failed) = shard_counts(
            sweep,
            &plan,
            &collected.records,
            (&config.shard, &trajectories),
        );
        let mine: Vec<u64> = plan
            .outstanding
            .iter()
            .copied()
            .filter(|&i| {
                config
                    .shard
                    .owns(&trajectories.owner_key(sweep, &sweep.job(i)))
            })
            .collect();
        let mut done = total - mine.len() as u64;
        if !plan.complete && plan.level > 0 && config.shard.is_whole() {
            mesh_so_far(
                sweep,
                dir,
                &collected.records,
                &plan,
                config.run_info(started_at),
                on_event,
            )?;
        }
        on_event(level_event(sweep, &plan));
        if level_done && !plan.complete {
            return Ok(Outcome {
                total,
                done,
                failed,
                ran,
                interrupted: false,
                finalized: false,
            });
        }
        if plan.complete || mine.is_empty() || config.stop.load(Ordering::SeqCst) {
            let interrupted = !plan.complete && !mine.is_empty();
            let mut outcome = Outcome {
                total,
                done,
                failed,
                ran,
                interrupted,
                finalized: false,
            };
            if plan.complete && config.shard.is_whole() {
                let run = config.run_info(started_at);
                write_final(sweep, dir, &collected.records, &provenance(sweep, &run))?;
                outcome.finalized = true;
            }
            return Ok(outcome);
        }
        drop(collected);
        on_event(RunnerEvent::Started {
            total,
            done,
            failed,
        });
        let outstanding = mine.len() as u64;
        let (n, abandoned) = run_jobs(
            sweep,
            dir,
            config,
            faults,
            trajectories.group(sweep, &mine),
            &mut done,
            &mut failed,
            on_event,
        )?;
        ran += n;
        level_done = config.one_level;
        if abandoned || n < outstanding {
            return Ok(Outcome {
                total,
                done,
                failed,
                ran,
                interrupted: abandoned || n < outstanding,
                finalized: false,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shared_integrations_time_goes_to_the_steps_each_job_adds() {
        let at = |t_end: f64| Params {
            t_end,
            ..Params::paper_defaults()
        };
        // 100, 200, 200 and 500 steps: the first 100 to the shortest, the next 100 split by
        // the two of 200, the last 300 to the longest.
        let shares = step_shares(&[at(2.0), at(1.0), at(2.0), at(5.0)]);
        assert_eq!(shares, [0.1, 0.2, 0.1, 0.6]);
        assert_eq!(shares.iter().sum::<f64>(), 1.0);
        assert_eq!(step_shares(&[at(3.0)]), [1.0]);
    }
}
