//! A sweep session: the one sequence every front end runs (memory guard, output folder, lock,
//! execution plain or level by level, final files, figures), with typed events and errors.
//!
//! The `flocksweep` binary and the Python package are adapters over it: each builds
//! [`SessionOptions`], calls [`Session::prepare`] and [`Session::run`], draws the events it is
//! told of through a [`SessionObserver`], and maps a [`SessionError`] to its own exit code or
//! exception with its own hint (a flag, a keyword). The words of every event are the
//! library's ([`SessionEvent::describe`]), so both front ends print the same texts.
//!
//! The figures are drawn by the plot crate, which sits above this one: the session asks the
//! observer for them ([`SessionObserver::figures`]) after each finished level and at the end.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use flocksweep_model::{Kernel, Neighbours};
use thiserror::Error;

use crate::exec::estimate::{self, OverBudget};
use crate::exec::events::RunnerEvent;
use crate::exec::frontend::{BATCH_SIZE, CHECKPOINT_EVERY_S, default_threads};
use crate::exec::progress::Tracker;
use crate::exec::resume::{OutputError, Prepared, prepare_output};
use crate::exec::runner::{Outcome, RunnerConfig, SweepError, execute_with_faults};
use crate::folder::SweepDir;
use crate::folder::checkpoint::FaultInjection;
use crate::folder::lock::LockError;
use crate::folder::progress;
use crate::folder::store::StoreError;
use crate::spec::Sweep;
use crate::spec::shard::Shard;

/// How to run a session; [`SessionOptions::new`] gives every front end's defaults.
#[derive(Debug, Clone)]
pub struct SessionOptions {
    /// The output folder.
    pub out: PathBuf,
    /// Move an existing, incompatible folder aside and start over.
    pub force: bool,
    /// The memory budget of one job in bytes.
    pub budget: u64,
    /// Worker threads.
    pub threads: usize,
    /// The compiled pair loop.
    pub kernel: Kernel,
    /// The flocking step's neighbour search.
    pub neighbours: Neighbours,
    /// Write a checkpoint at least this often while jobs finish.
    pub checkpoint_interval: Duration,
    /// Write a checkpoint whenever this many jobs are waiting.
    pub batch_size: usize,
    /// This process's share of the jobs.
    pub shard: Shard,
    /// A refining sweep runs only its current level (this shard's share) and returns.
    pub one_level: bool,
    /// Tool name and version, git commit: written to the provenance record.
    pub tool: (String, Option<String>),
    /// Checkpoint writes that fail on purpose (the e2e tests' full disk).
    pub faults: FaultInjection,
    /// What the spec is called in messages (its file).
    pub spec_name: String,
}

impl SessionOptions {
    /// The defaults: no force, half the machine's memory, `$SLURM_CPUS_PER_TASK` or every
    /// core, the detected kernel, the whole sweep, a checkpoint every
    /// [`CHECKPOINT_EVERY_S`] or [`BATCH_SIZE`] jobs.
    pub fn new(out: PathBuf, spec_name: &str, tool: (String, Option<String>)) -> SessionOptions {
        SessionOptions {
            out,
            force: false,
            budget: estimate::default_budget(),
            threads: default_threads(),
            kernel: Kernel::detect(),
            neighbours: Neighbours::Auto,
            checkpoint_interval: Duration::from_secs_f64(CHECKPOINT_EVERY_S),
            batch_size: BATCH_SIZE,
            shard: Shard::WHOLE,
            one_level: false,
            tool,
            faults: FaultInjection::NONE,
            spec_name: spec_name.to_string(),
        }
    }
}

/// What a session reports, in order. [`SessionEvent::describe`] gives the line a front end
/// prints for it.
#[derive(Debug, Clone, PartialEq)]
pub enum SessionEvent {
    /// The earlier, incompatible folder was moved aside (with `force`).
    MovedAside {
        /// Where it is now.
        old: PathBuf,
    },
    /// This process runs one shard of the sweep.
    Shard {
        /// Which.
        shard: Shard,
        /// Jobs of the whole sweep.
        jobs: u64,
    },
    /// Jobs known before starting: `total` in this shard (of this level), `done` already.
    Started {
        /// Jobs of this shard.
        total: u64,
        /// Already finished (from earlier checkpoints).
        done: u64,
        /// Of those, failed.
        failed: u64,
        /// A refining sweep (its levels say what is resumed).
        refining: bool,
    },
    /// What the runner reports as it goes: a job finished, a checkpoint written, a corrupt
    /// checkpoint or a stale lock met, a level started (its start and finished levels are
    /// the session's own events).
    Runner(RunnerEvent),
    /// The figures could not be drawn (after `level`, or at the end when `None`).
    FiguresFailed {
        /// The level just finished, or `None` at the end.
        level: Option<u8>,
        /// Why.
        reason: String,
    },
    /// A refining sweep finished a level: `mesh.parquet` so far, and the figures drawn of it.
    LevelWritten {
        /// The level whose jobs are all finished.
        level: u8,
        /// The finest level.
        levels: u8,
        /// `mesh.parquet`, then the figures.
        paths: Vec<PathBuf>,
    },
    /// The run ended (before the final files are reported).
    Ended(Outcome),
    /// `runs.parquet` and `summary.parquet` were written.
    WroteFinal {
        /// `runs.parquet`.
        runs: PathBuf,
        /// `summary.parquet`.
        summary: PathBuf,
    },
    /// A refining sweep's `mesh.parquet` was written with the final files.
    WroteMesh {
        /// The file.
        path: PathBuf,
        /// Jobs computed.
        computed: u64,
        /// Jobs of the full mesh.
        mesh_jobs: u64,
    },
    /// A figure of the finished sweep.
    WroteFigure {
        /// The file.
        path: PathBuf,
    },
}

impl SessionEvent {
    /// The line a front end prints for this event, or `None` for the events only a progress
    /// display draws (a job, a checkpoint, the end, a start with nothing to resume).
    pub fn describe(&self) -> Option<String> {
        Some(match self {
            SessionEvent::MovedAside { old } => {
                format!("moved the earlier folder aside to {}", old.display())
            }
            SessionEvent::Shard { shard, jobs } => {
                format!("shard {}/{} of {jobs} jobs", shard.index, shard.count)
            }
            SessionEvent::Started {
                total,
                done,
                failed,
                refining: false,
            } if *done > 0 => {
                format!("resuming: {done} of {total} jobs already done ({failed} failed)")
            }
            SessionEvent::Runner(event) => return event.describe(),
            SessionEvent::FiguresFailed { level, reason } => match level {
                Some(level) => {
                    format!("warning: the figures of level {level} could not be drawn: {reason}")
                }
                None => format!("warning: the figures could not be drawn: {reason}"),
            },
            SessionEvent::LevelWritten {
                level,
                levels,
                paths,
            } => format!(
                "level {level} of {levels} finished: the diagram so far is in {}",
                shown(paths)
            ),
            SessionEvent::WroteFinal { runs, summary } => {
                format!("wrote {} and {}", runs.display(), summary.display())
            }
            SessionEvent::WroteMesh {
                path,
                computed,
                mesh_jobs,
            } => format!(
                "wrote {} ({computed} of the full mesh's {mesh_jobs} jobs computed)",
                path.display()
            ),
            SessionEvent::WroteFigure { path } => format!("wrote {}", path.display()),
            SessionEvent::Started { .. } | SessionEvent::Ended(_) => return None,
        })
    }

    /// Whether the event is a warning (a front end may show it as one).
    pub fn is_warning(&self) -> bool {
        matches!(
            self,
            SessionEvent::Runner(RunnerEvent::CorruptCheckpoint { .. })
                | SessionEvent::FiguresFailed { .. }
        )
    }
}

fn shown(paths: &[PathBuf]) -> String {
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    names.join(", ")
}

/// What a front end does with a session's events and its figures.
pub trait SessionObserver: Sync {
    /// One event; called on the session's threads, so it must be quick (draw, print, send).
    fn event(&self, event: SessionEvent);

    /// Draws the folder's figures and returns their paths (the plot crate's
    /// `default_figures`); called after each finished level of a refining sweep and when the
    /// sweep is complete. The default draws none.
    fn figures(&self, dir: &Path) -> Result<Vec<PathBuf>, String> {
        let _ = dir;
        Ok(Vec::new())
    }
}

/// Why a session did not run, or stopped.
#[derive(Debug, Error)]
pub enum SessionError {
    /// The largest job is over the memory budget; nothing was written.
    #[error(transparent)]
    OverBudget(Box<OverBudget>),
    /// The output folder cannot be used for this spec.
    #[error(transparent)]
    Output(Box<OutputError>),
    /// Another live process runs this folder and shard.
    #[error(transparent)]
    Locked(LockError),
    /// `parts/` holds a part of another sweep or engine; nothing was run.
    #[error("{dir}: resume refused: parts/ holds a part of another sweep or engine")]
    ForeignPart {
        /// The folder.
        dir: PathBuf,
        /// The part and why.
        #[source]
        source: StoreError,
    },
    /// The sweep stopped on an error; every job up to the last checkpoint is saved.
    #[error("{}", SessionError::stopped_text(dir))]
    Stopped {
        /// The folder.
        dir: PathBuf,
        /// Why.
        #[source]
        source: SweepError,
    },
}

impl From<OverBudget> for SessionError {
    fn from(e: OverBudget) -> SessionError {
        SessionError::OverBudget(Box::new(e))
    }
}

impl From<OutputError> for SessionError {
    fn from(e: OutputError) -> SessionError {
        SessionError::Output(Box::new(e))
    }
}

impl SessionError {
    /// What [`SessionError::Stopped`] says of `dir`, before its cause.
    pub fn stopped_text(dir: &Path) -> String {
        format!(
            "the sweep stopped; every job up to the last checkpoint is saved in {}",
            dir.display()
        )
    }

    /// Whether the input was at fault (spec, folder, another process): nothing was run.
    pub fn is_refusal(&self) -> bool {
        !matches!(self, SessionError::Stopped { .. })
    }
}

/// Stops a running session, or a single run, from another thread (a signal handler, a
/// polling loop).
#[derive(Debug, Clone, Default)]
pub struct Stopper {
    stop: Arc<AtomicBool>,
    abandon: Arc<AtomicBool>,
}

impl Stopper {
    /// Starts no new jobs; running ones finish and are saved.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }

    /// Stops waiting for running jobs too: what has finished is saved and the run returns.
    pub fn abandon(&self) {
        self.stop();
        self.abandon.store(true, Ordering::SeqCst);
    }

    /// Whether [`Stopper::stop`] was called.
    pub fn is_stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    /// The flag a single run reads ([`flocksweep_model::RunOptions::stop`]): a stopped run
    /// returns [`flocksweep_model::RunError::Stopped`].
    pub fn run_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }
}

/// The shard's progress file ([`crate::folder::progress`]), written from a [`Tracker`] at
/// most once a second while the run holds the shard's lock (it is told of events only then),
/// and removed when the run ends.
struct ProgressFile {
    tracker: Tracker,
    tag: String,
    checkpoint_every: f64,
    written: Option<Instant>,
}

impl ProgressFile {
    fn new(shard: Shard, config: &RunnerConfig) -> ProgressFile {
        ProgressFile {
            tracker: Tracker::new(shard.count),
            tag: shard.tag(),
            checkpoint_every: config.checkpoint_interval.as_secs_f64(),
            written: None,
        }
    }

    fn on(&mut self, dir: &Path, event: &RunnerEvent) {
        self.tracker.on(event);
        if self
            .written
            .is_some_and(|t| t.elapsed() < Duration::from_secs(1))
        {
            return;
        }
        // Best effort: a progress file that cannot be written only makes `status` lag.
        let _ = progress::write(dir, &self.tracker.record(&self.tag, self.checkpoint_every));
        self.written = Some(Instant::now());
    }

    /// Removes the file, if this run wrote one (a run refused by another's lock did not).
    fn remove(&self, dir: &Path) {
        if self.written.is_some() {
            progress::remove(dir, &self.tag);
        }
    }
}

/// A sweep with its folder prepared, ready to run.
#[derive(Debug)]
pub struct Session {
    sweep: Sweep,
    config: RunnerConfig,
    dir: PathBuf,
    faults: FaultInjection,
    prepared: Prepared,
}

/// How a session ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SessionOutcome {
    /// The runner's counts.
    pub outcome: Outcome,
    /// What the folder was when the session began.
    pub prepared: Prepared,
    /// The figures drawn at the end.
    pub figures: Vec<PathBuf>,
}

impl Session {
    /// Checks the memory budget (before anything is written), then makes the output folder
    /// ready for `sweep` (fresh, resumed, or moved aside with `force`).
    pub fn prepare(
        sweep: Sweep,
        options: SessionOptions,
        observer: &dyn SessionObserver,
    ) -> Result<Session, SessionError> {
        estimate::check_sweep(&sweep, &options.spec_name, options.budget)?;
        let prepared = prepare_output(&options.out, &sweep, options.force)?;
        if let Prepared::MovedAside(old) = &prepared {
            observer.event(SessionEvent::MovedAside { old: old.clone() });
        }
        let config = RunnerConfig {
            threads: options.threads,
            kernel: options.kernel,
            neighbours: options.neighbours,
            checkpoint_interval: options.checkpoint_interval,
            batch_size: options.batch_size.max(1),
            stop: Arc::new(AtomicBool::new(false)),
            abandon: Arc::new(AtomicBool::new(false)),
            shard: options.shard,
            tool: options.tool,
            one_level: options.one_level,
        };
        Ok(Session {
            sweep,
            config,
            dir: options.out,
            faults: options.faults,
            prepared,
        })
    }

    /// The output folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// This process's share of the jobs.
    pub fn shard(&self) -> Shard {
        self.config.shard
    }

    /// The sweep.
    pub fn sweep(&self) -> &Sweep {
        &self.sweep
    }

    /// What stops this session from another thread.
    pub fn stopper(&self) -> Stopper {
        Stopper {
            stop: self.config.stop.clone(),
            abandon: self.config.abandon.clone(),
        }
    }

    /// Takes the folder's lock and runs the outstanding jobs (level by level for a refining
    /// sweep), writes the final files when the whole sweep is done, and asks the observer for
    /// the figures after each level and at the end.
    pub fn run(&self, observer: &dyn SessionObserver) -> Result<SessionOutcome, SessionError> {
        let shard = self.config.shard;
        if !shard.is_whole() {
            observer.event(SessionEvent::Shard {
                shard,
                jobs: self.sweep.job_count(),
            });
        }
        let refining = self.sweep.refine.is_some();
        let file = Mutex::new(ProgressFile::new(shard, &self.config));
        let on_event = |event: RunnerEvent| {
            file.lock().expect("progress lock").on(&self.dir, &event);
            self.relay(event, refining, observer);
        };
        let outcome =
            execute_with_faults(&self.sweep, &self.dir, &self.config, self.faults, &on_event);
        file.lock().expect("progress lock").remove(&self.dir);
        let outcome = outcome.map_err(|e| self.error(e))?;
        observer.event(SessionEvent::Ended(outcome.clone()));
        let mut figures = Vec::new();
        if outcome.finalized {
            self.report_final(&outcome, observer, &mut figures);
        }
        Ok(SessionOutcome {
            outcome,
            prepared: self.prepared.clone(),
            figures,
        })
    }

    /// A runner event as the session's: a finished level gets its figures drawn.
    fn relay(&self, event: RunnerEvent, refining: bool, observer: &dyn SessionObserver) {
        observer.event(match event {
            RunnerEvent::Started {
                total,
                done,
                failed,
            } => SessionEvent::Started {
                total,
                done,
                failed,
                refining,
            },
            RunnerEvent::LevelWritten {
                level,
                levels,
                path,
            } => {
                let mut paths = vec![path];
                match observer.figures(&self.dir) {
                    Ok(drawn) => paths.extend(drawn),
                    Err(reason) => observer.event(SessionEvent::FiguresFailed {
                        level: Some(level),
                        reason,
                    }),
                }
                SessionEvent::LevelWritten {
                    level,
                    levels,
                    paths,
                }
            }
            event => SessionEvent::Runner(event),
        });
    }

    /// The final files, then the figures of the complete sweep.
    fn report_final(
        &self,
        outcome: &Outcome,
        observer: &dyn SessionObserver,
        figures: &mut Vec<PathBuf>,
    ) {
        observer.event(SessionEvent::WroteFinal {
            runs: SweepDir::of(&self.dir).runs(),
            summary: SweepDir::of(&self.dir).summary(),
        });
        if self.sweep.refine.is_some() {
            observer.event(SessionEvent::WroteMesh {
                path: SweepDir::of(&self.dir).mesh(),
                computed: outcome.total,
                mesh_jobs: self.sweep.job_count(),
            });
        }
        match observer.figures(&self.dir) {
            Ok(paths) => {
                for path in paths {
                    observer.event(SessionEvent::WroteFigure { path: path.clone() });
                    figures.push(path);
                }
            }
            Err(reason) => observer.event(SessionEvent::FiguresFailed {
                level: None,
                reason,
            }),
        }
    }

    fn error(&self, e: SweepError) -> SessionError {
        match e {
            SweepError::Locked(e) => SessionError::Locked(e),
            SweepError::Store(source @ StoreError::ForeignPart { .. }) => {
                SessionError::ForeignPart {
                    dir: self.dir.clone(),
                    source,
                }
            }
            source => SessionError::Stopped {
                dir: self.dir.clone(),
                source,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::*;
    use crate::testutil::{TINY, tiny_sweep};

    /// Records every event, and draws one made-up figure (or fails to).
    #[derive(Default)]
    struct Recorder {
        events: Mutex<Vec<SessionEvent>>,
        broken_figures: bool,
    }

    impl SessionObserver for Recorder {
        fn event(&self, event: SessionEvent) {
            self.events.lock().unwrap().push(event);
        }

        fn figures(&self, dir: &Path) -> Result<Vec<PathBuf>, String> {
            if self.broken_figures {
                return Err("no summary".into());
            }
            Ok(vec![dir.join("figures/a.png")])
        }
    }

    impl Recorder {
        /// The lines of the events, in order.
        fn lines(&self) -> Vec<String> {
            let events = self.events.lock().unwrap();
            events.iter().filter_map(SessionEvent::describe).collect()
        }
    }

    fn options(dir: &Path) -> SessionOptions {
        SessionOptions {
            threads: 2,
            kernel: Kernel::Portable,
            ..SessionOptions::new(dir.to_path_buf(), "tiny.toml", ("test".into(), None))
        }
    }

    #[test]
    fn a_session_reports_its_jobs_the_final_files_and_figures_in_order() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("out");
        let seen = Recorder::default();
        let session = Session::prepare(tiny_sweep(), options(&dir), &seen).unwrap();
        let ended = session.run(&seen).unwrap();
        assert!(
            ended.outcome.finalized && ended.outcome.done == 6,
            "{ended:?}"
        );
        assert_eq!(ended.prepared, Prepared::Fresh);
        assert_eq!(ended.figures, vec![dir.join("figures/a.png")]);
        let events = seen.events.lock().unwrap().clone();
        let started = SessionEvent::Started {
            total: 6,
            done: 0,
            failed: 0,
            refining: false,
        };
        assert_eq!(events[0], started);
        let jobs = events
            .iter()
            .filter(|e| {
                matches!(
                    e,
                    SessionEvent::Runner(RunnerEvent::JobFinished { ok: true })
                )
            })
            .count();
        assert_eq!(jobs, 6);
        let d = dir.display();
        assert_eq!(
            seen.lines(),
            [
                format!("wrote {d}/runs.parquet and {d}/summary.parquet"),
                format!("wrote {d}/figures/a.png"),
            ]
        );
        // Ended comes after every job and before the final files.
        let ended_at = events
            .iter()
            .position(|e| matches!(e, SessionEvent::Ended(_)));
        let final_at = events
            .iter()
            .position(|e| matches!(e, SessionEvent::WroteFinal { .. }));
        assert_eq!(ended_at.unwrap() + 1, final_at.unwrap());

        // Again: nothing to run, and every job said to be done already.
        let again = Recorder {
            broken_figures: true,
            ..Recorder::default()
        };
        let session = Session::prepare(tiny_sweep(), options(&dir), &again).unwrap();
        assert_eq!(session.run(&again).unwrap().outcome.ran, 0);
        assert_eq!(
            again.lines(),
            [
                "resuming: 6 of 6 jobs already done (0 failed)".to_string(),
                format!("wrote {d}/runs.parquet and {d}/summary.parquet"),
                "warning: the figures could not be drawn: no summary".to_string(),
            ]
        );
    }

    #[test]
    fn refusals_are_typed_and_name_no_flag() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("out");
        let seen = Recorder::default();
        // Over the memory budget: nothing is written.
        let tiny = SessionOptions {
            budget: 1,
            ..options(&dir)
        };
        let over = Session::prepare(tiny_sweep(), tiny, &seen).unwrap_err();
        assert!(matches!(over, SessionError::OverBudget(_)), "{over}");
        assert!(over.is_refusal() && !dir.exists());
        // A folder of another spec: refused, and moved aside with `force`.
        let session = Session::prepare(tiny_sweep(), options(&dir), &seen).unwrap();
        session.run(&seen).unwrap();
        let other = Sweep::from_str(&TINY.replace("seed = 7", "seed = 8"), "other.toml").unwrap();
        let e = Session::prepare(other.clone(), options(&dir), &seen).unwrap_err();
        assert!(
            matches!(&e, SessionError::Output(o) if matches!(**o, OutputError::Occupied { .. })),
            "{e}"
        );
        for text in [over.to_string(), e.to_string()] {
            assert!(!text.contains("--") && !text.contains("force"), "{text}");
        }
        let moved = SessionOptions {
            force: true,
            ..options(&dir)
        };
        let seen = Recorder::default();
        let session = Session::prepare(other, moved, &seen).unwrap();
        let Prepared::MovedAside(old) = session.run(&seen).unwrap().prepared else {
            panic!("not moved aside");
        };
        assert_eq!(
            seen.lines()[0],
            format!("moved the earlier folder aside to {}", old.display())
        );
    }
}
