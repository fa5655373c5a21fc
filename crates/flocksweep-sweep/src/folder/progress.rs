//! The progress file of a running sweep, `progress-<shard tag>.json`: the counts of the run
//! that holds the shard's lock, replaced atomically at most once a second, so that `status`
//! and `serve` count jobs between checkpoints. It is not part of the results: resume, merge
//! and the final files never read it, a run removes it when it ends, and a reader trusts it
//! only while its shard's lock is live (a killed run's stays behind and is ignored).

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::folder::lock;

/// The name of a shard's progress file starts with this, then its shard tag and `.json`.
pub const PROGRESS_PREFIX: &str = "progress-";

/// What a running shard's progress file holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProgressRecord {
    /// The shard's tag (`all`, `s0002of0004`): its lock and its parts carry it too.
    pub shard: String,
    /// This shard's jobs decided so far (a refining sweep: of the levels so far).
    pub total: u64,
    /// Of them, finished (ok or failed), saved or not.
    pub done: u64,
    /// Of them, failed.
    pub failed: u64,
    /// Finished by this run but not yet in a checkpoint part.
    pub unsaved: u64,
    /// Of them, failed.
    pub unsaved_failed: u64,
    /// Rows this run has written to checkpoint parts.
    pub saved: u64,
    /// Of them, failed.
    pub saved_failed: u64,
    /// When this run began (Unix seconds): its parts' session keys are this or later.
    pub run_started: f64,
    /// Jobs per second of this run, once one has finished.
    pub rate: Option<f64>,
    /// A refining sweep's level being computed, and the finest.
    pub level: Option<(u8, u8)>,
    /// A refining sweep's jobs of the levels after this one, extrapolated.
    pub later_jobs: u64,
    /// Seconds between regular checkpoints.
    pub checkpoint_every_s: f64,
    /// When the next checkpoint is due (Unix seconds), if jobs are waiting for one.
    pub next_checkpoint: Option<f64>,
    /// When this record was written (Unix seconds).
    pub written: f64,
}

/// The progress file of shard `tag` in `dir`.
pub fn progress_path(dir: &Path, tag: &str) -> PathBuf {
    dir.join(format!("{PROGRESS_PREFIX}{tag}.json"))
}

/// Replaces the progress file of `record.shard` in `dir`: a temporary file renamed over it,
/// so a reader sees the old record or the new one. Not synced: it is not a result.
pub fn write(dir: &Path, record: &ProgressRecord) -> std::io::Result<()> {
    let path = progress_path(dir, &record.shard);
    let mut tmp = tempfile::Builder::new()
        .prefix(".progress.tmp-")
        .tempfile_in(dir)?;
    serde_json::to_writer(tmp.as_file_mut(), record)?;
    tmp.as_file_mut().flush()?;
    tmp.persist(&path).map_err(|e| e.error)?;
    Ok(())
}

/// Removes the progress file of shard `tag` (a run that ends).
pub fn remove(dir: &Path, tag: &str) {
    let _ = std::fs::remove_file(progress_path(dir, tag));
}

/// The progress records of `dir` whose shard's lock is held by a live run, by shard tag.
pub fn read_live(dir: &Path) -> Vec<ProgressRecord> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut records: Vec<ProgressRecord> = entries
        .filter_map(|e| {
            let path = e.ok()?.path();
            let name = path.file_name()?.to_str()?;
            let tag = name.strip_prefix(PROGRESS_PREFIX)?.strip_suffix(".json")?;
            let record: ProgressRecord =
                serde_json::from_str(&std::fs::read_to_string(&path).ok()?).ok()?;
            (record.shard == tag && lock::is_held(dir, tag)).then_some(record)
        })
        .collect();
    records.sort_by(|a, b| a.shard.cmp(&b.shard));
    records
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(shard: &str) -> ProgressRecord {
        ProgressRecord {
            shard: shard.into(),
            total: 10,
            done: 4,
            failed: 1,
            unsaved: 2,
            unsaved_failed: 0,
            saved: 2,
            saved_failed: 0,
            run_started: 1.0,
            rate: Some(2.5),
            level: None,
            later_jobs: 0,
            checkpoint_every_s: 30.0,
            next_checkpoint: None,
            written: 2.0,
        }
    }

    #[test]
    fn a_record_counts_only_while_its_shard_lock_is_live() {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), &record("all")).unwrap();
        assert_eq!(
            read_live(dir.path()),
            [],
            "no lock: a killed run's file is ignored"
        );
        let held = lock::FolderLock::acquire(dir.path(), "all", "sweep", "").unwrap();
        assert_eq!(read_live(dir.path()), [record("all")]);
        // A file whose name and shard disagree, and one that is not JSON, are ignored.
        std::fs::copy(
            progress_path(dir.path(), "all"),
            progress_path(dir.path(), "s0001of0002"),
        )
        .unwrap();
        std::fs::write(progress_path(dir.path(), "x"), "{").unwrap();
        assert_eq!(read_live(dir.path()), [record("all")]);
        drop(held);
        assert_eq!(read_live(dir.path()), []);
        remove(dir.path(), "all");
        assert!(!progress_path(dir.path(), "all").exists());
    }
}
