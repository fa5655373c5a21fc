//! What the runner and the checkpoint reader report while they go, for the CLI to draw.
//!
//! The events live apart from the runner so that the checkpoint reader, which reports corrupt
//! parts, and the runner, which uses the reader, both depend on them without depending on each
//! other.

use std::path::PathBuf;

/// What the runner reports while it goes.
#[derive(Debug, Clone, PartialEq)]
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
    /// The folder's lock was left by a process that is gone; this one took it over.
    StaleLock {
        /// The lock file.
        path: PathBuf,
        /// Who held it.
        holder: String,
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
    /// A refining sweep starts (or finds finished) a level.
    Level {
        /// The level, from 0.
        level: u8,
        /// The finest level.
        levels: u8,
        /// Jobs of this level (every shard).
        jobs: u64,
        /// Of them, not yet finished (every shard).
        outstanding: u64,
        /// Jobs of the levels up to this one.
        jobs_so_far: u64,
        /// Jobs of the full mesh.
        mesh_jobs: u64,
        /// Jobs of the levels after this one, extrapolated from those so far (every shard;
        /// 0 at the finest level).
        later_jobs: u64,
    },
    /// A refining sweep finished a level and wrote `mesh.parquet` as far as it (before the
    /// next level's jobs start).
    LevelWritten {
        /// The level whose jobs are all finished.
        level: u8,
        /// The finest level.
        levels: u8,
        /// The file.
        path: PathBuf,
    },
}

impl RunnerEvent {
    /// The line a front end prints for this event, or `None` for the events only a progress
    /// display draws (a start, a job, a checkpoint) and a finished level.
    pub fn describe(&self) -> Option<String> {
        match self {
            RunnerEvent::CorruptCheckpoint { path, reason } => Some(format!(
                "warning: unreadable checkpoint set aside as {} ({reason}); its jobs count as not done \
                 (a sweep runs them again)",
                path.display()
            )),
            RunnerEvent::StaleLock { path, holder } => Some(format!(
                "note: took over the lock {} left by a process that is gone ({holder})",
                path.display()
            )),
            RunnerEvent::Level {
                level,
                levels,
                jobs,
                outstanding,
                jobs_so_far,
                mesh_jobs,
                ..
            } => {
                let pct = 100.0 * *jobs_so_far as f64 / (*mesh_jobs).max(1) as f64;
                Some(format!(
                    "level {level}/{levels}: {jobs} jobs, {} done, {outstanding} queued; total \
                     so far {jobs_so_far} of the full mesh's {mesh_jobs} jobs ({pct:.1} %)",
                    jobs - outstanding
                ))
            }
            // A finished level is told with its figures, by the session
            // (`session::SessionEvent::LevelWritten`).
            RunnerEvent::Started { .. }
            | RunnerEvent::JobFinished { .. }
            | RunnerEvent::Checkpoint { .. }
            | RunnerEvent::LevelWritten { .. } => None,
        }
    }
}
