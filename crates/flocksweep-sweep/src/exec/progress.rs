//! A running sweep's counts as every front end shows them: the [`Tracker`] follows the
//! runner's events (the session keeps one and writes the shard's progress file from it; the
//! CLI's bar and Python's progress callable keep their own from the same events), and
//! [`seconds_left`] is the one estimate of time left, which `status`, `plan DIR`, `serve` and
//! Python reach through [`crate::inspect::status::time_left`].

use std::time::{Instant, SystemTime};

use crate::exec::events::RunnerEvent;
use crate::exec::frontend::FIRST_CHECKPOINT_S;
use crate::folder::progress::ProgressRecord;

/// The one estimate of time left: `jobs_left` at `rate` jobs per second; 0 when no job is
/// left, `None` until a rate is measured.
pub fn seconds_left(jobs_left: u64, rate: Option<f64>) -> Option<f64> {
    if jobs_left == 0 {
        return Some(0.0);
    }
    rate.filter(|r| *r > 0.0 && r.is_finite())
        .map(|r| jobs_left as f64 / r)
}

/// Seconds since the Unix epoch.
pub(crate) fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// A run's counts, from its events.
#[derive(Debug, Clone)]
pub struct Tracker {
    /// Jobs of this shard decided so far (a refining sweep: of the levels so far).
    pub total: u64,
    /// Of them, finished.
    pub done: u64,
    /// Of them, failed.
    pub failed: u64,
    /// Finished by this run.
    pub ran: u64,
    /// Finished by this run and not yet in a checkpoint.
    pub unsaved: u64,
    unsaved_failed: u64,
    saved: u64,
    saved_failed: u64,
    /// A refining sweep's level and finest level.
    pub level: Option<(u8, u8)>,
    /// A refining sweep's jobs of later levels, extrapolated (this shard's share).
    pub later_jobs: u64,
    shard_count: u32,
    started: Instant,
    run_started: f64,
    /// When the running level's jobs started, and when the last checkpoint was written.
    jobs_started: Option<f64>,
    last_checkpoint: Option<f64>,
}

impl Tracker {
    /// A tracker for a run (of one shard of `shard_count`) that begins now.
    pub fn new(shard_count: u32) -> Tracker {
        Tracker {
            total: 0,
            done: 0,
            failed: 0,
            ran: 0,
            unsaved: 0,
            unsaved_failed: 0,
            saved: 0,
            saved_failed: 0,
            level: None,
            later_jobs: 0,
            shard_count: shard_count.max(1),
            started: Instant::now(),
            run_started: unix_now(),
            jobs_started: None,
            last_checkpoint: None,
        }
    }

    /// Counts `event`.
    pub fn on(&mut self, event: &RunnerEvent) {
        match *event {
            RunnerEvent::Started {
                total,
                done,
                failed,
            } => {
                (self.total, self.done, self.failed) = (total, done, failed);
                self.jobs_started = Some(unix_now());
                self.last_checkpoint = None;
            }
            RunnerEvent::JobFinished { ok } => {
                self.done += 1;
                self.ran += 1;
                self.unsaved += 1;
                self.failed += u64::from(!ok);
                self.unsaved_failed += u64::from(!ok);
            }
            RunnerEvent::Checkpoint { rows } => {
                // A checkpoint holds every job finished and not yet saved.
                self.saved += rows as u64;
                self.saved_failed += self.unsaved_failed;
                self.unsaved = self.unsaved.saturating_sub(rows as u64);
                self.unsaved_failed = 0;
                self.last_checkpoint = Some(unix_now());
            }
            RunnerEvent::Level {
                level,
                levels,
                later_jobs,
                ..
            } => {
                self.level = Some((level, levels));
                self.later_jobs = later_jobs.div_ceil(u64::from(self.shard_count));
            }
            RunnerEvent::CorruptCheckpoint { .. }
            | RunnerEvent::StaleLock { .. }
            | RunnerEvent::LevelWritten { .. } => {}
        }
    }

    /// Jobs per second of this run, once a job has finished.
    pub fn rate(&self) -> Option<f64> {
        let elapsed = self.started.elapsed().as_secs_f64();
        (self.ran > 0 && elapsed > 0.0).then(|| self.ran as f64 / elapsed)
    }

    /// Seconds since this run began.
    pub fn elapsed(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// Jobs left: of the level being computed and, extrapolated, of the levels after it.
    pub fn jobs_left(&self) -> u64 {
        self.total.saturating_sub(self.done) + self.later_jobs
    }

    /// The time left ([`seconds_left`]).
    pub fn time_left(&self) -> Option<f64> {
        seconds_left(self.jobs_left(), self.rate())
    }

    /// The record of the shard's progress file (`checkpoint_every`: the regular interval).
    pub fn record(&self, shard: &str, checkpoint_every: f64) -> ProgressRecord {
        let next_checkpoint =
            (self.unsaved > 0).then(|| match (self.last_checkpoint, self.jobs_started) {
                (Some(last), _) => last + checkpoint_every,
                (None, Some(start)) => start + FIRST_CHECKPOINT_S.min(checkpoint_every),
                (None, None) => unix_now(),
            });
        ProgressRecord {
            shard: shard.to_string(),
            total: self.total,
            done: self.done,
            failed: self.failed,
            unsaved: self.unsaved,
            unsaved_failed: self.unsaved_failed,
            saved: self.saved,
            saved_failed: self.saved_failed,
            run_started: self.run_started,
            rate: self.rate(),
            level: self.level,
            later_jobs: self.later_jobs,
            checkpoint_every_s: checkpoint_every,
            next_checkpoint,
            written: unix_now(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_time_left_is_the_jobs_left_at_the_rate_and_zero_when_none_is_left() {
        assert_eq!(seconds_left(30, Some(3.0)), Some(10.0));
        assert_eq!(seconds_left(0, None), Some(0.0));
        assert_eq!(seconds_left(5, None), None);
        assert_eq!(seconds_left(5, Some(0.0)), None);
        assert_eq!(seconds_left(5, Some(f64::NAN)), None);
    }

    #[test]
    fn a_tracker_counts_jobs_saved_and_not_and_the_levels_ahead() {
        let mut t = Tracker::new(2);
        t.on(&RunnerEvent::Level {
            level: 1,
            levels: 3,
            jobs: 40,
            outstanding: 40,
            jobs_so_far: 100,
            mesh_jobs: 1000,
            later_jobs: 161,
        });
        t.on(&RunnerEvent::Started {
            total: 50,
            done: 30,
            failed: 1,
        });
        for ok in [true, false, true] {
            t.on(&RunnerEvent::JobFinished { ok });
        }
        assert_eq!((t.done, t.failed, t.ran, t.unsaved), (33, 2, 3, 3));
        // This shard's half of the later levels' jobs, rounded up.
        assert_eq!(t.jobs_left(), 17 + 81);
        let r = t.record("s0001of0002", 30.0);
        assert_eq!((r.unsaved, r.unsaved_failed, r.saved), (3, 1, 0));
        assert!(r.next_checkpoint.is_some(), "jobs are waiting for one");
        t.on(&RunnerEvent::Checkpoint { rows: 3 });
        let r = t.record("s0001of0002", 30.0);
        assert_eq!((r.unsaved, r.unsaved_failed, r.saved), (0, 0, 3));
        assert_eq!(r.saved_failed, 1);
        assert_eq!(r.next_checkpoint, None);
        assert_eq!(r.level, Some((1, 3)));
        assert!(t.rate().is_some_and(|x| x > 0.0));
    }
}
