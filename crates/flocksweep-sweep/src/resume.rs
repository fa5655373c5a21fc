//! The output folder: what is already done, and whether a spec may resume it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::job::JobKey;
use crate::record::JobRecord;
use crate::runner::RunnerEvent;
use crate::spec::{PARAM_NAMES, Sweep, param_value};
use sha2::{Digest, Sha256};

use crate::spec::hex;
use crate::store::{StoreError, atomic_write, read_parquet_bytes, records_from_batch};

/// Finished jobs by key, and whether each succeeded.
pub type Completed = HashMap<JobKey, bool>;

/// The checkpoint folder of an output folder.
pub fn parts_dir(dir: &Path) -> PathBuf {
    dir.join("parts")
}

/// The checkpoint parts of `dir`, sorted by name. Temporary files (hidden) are not parts.
pub fn part_files(dir: &Path) -> Result<Vec<PathBuf>, StoreError> {
    let parts = parts_dir(dir);
    if !parts.exists() {
        return Ok(Vec::new());
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(&parts)
        .map_err(|source| StoreError::Io {
            path: parts.clone(),
            source,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("part-") && n.ends_with(".parquet"))
        })
        .collect();
    files.sort();
    Ok(files)
}

/// The file name of checkpoint `seq` of shard `tag` with these bytes:
/// `part-<tag>-<seq>-<first 16 hex digits of SHA-256(bytes)>.parquet`.
pub fn part_name(tag: &str, seq: u64, bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    format!("part-{tag}-{seq:06}-{}.parquet", &hex(&digest)[..16])
}

/// Reads a checkpoint whole and checks it against the hash in its name.
pub fn read_part(path: &Path) -> Result<Vec<JobRecord>, StoreError> {
    let bytes = std::fs::read(path).map_err(|source| StoreError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let want = name
        .strip_suffix(".parquet")
        .and_then(|n| n.rsplit('-').next())
        .unwrap_or("");
    let got = &hex(&Sha256::digest(&bytes))[..16];
    if want != got {
        return Err(StoreError::Format {
            path: path.to_path_buf(),
            message: format!(
                "content hash {got} does not match the name's {want}: the file is damaged"
            ),
        });
    }
    let (batches, _) = read_parquet_bytes(bytes, path)?;
    let mut all = Vec::new();
    for b in &batches {
        all.extend(records_from_batch(b, path)?);
    }
    Ok(all)
}

/// Calls `each` with the records of every checkpoint of `dir`, one part at a time. A part that
/// cannot be read or whose content does not match the hash in its name (a crash mid-write
/// could leave one, though parts are renamed into place only once complete; a disk could damage
/// one) is renamed to `*.corrupt`, reported, and skipped: its jobs count as not done.
pub fn for_each_part(
    dir: &Path,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
    mut each: impl FnMut(Vec<JobRecord>),
) -> Result<(), StoreError> {
    for path in part_files(dir)? {
        match read_part(&path) {
            Ok(records) => each(records),
            Err(e) => {
                let aside = path.with_extension("parquet.corrupt");
                std::fs::rename(&path, &aside).map_err(|source| StoreError::Io {
                    path: path.clone(),
                    source,
                })?;
                on_event(RunnerEvent::CorruptCheckpoint {
                    path: aside,
                    reason: e.to_string(),
                });
            }
        }
    }
    Ok(())
}

/// The finished jobs of `dir`: key and success only, so memory stays small however many.
pub fn load_completed(
    dir: &Path,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<Completed, StoreError> {
    let mut done = Completed::new();
    for_each_part(dir, on_event, |records| {
        for r in records {
            done.entry(r.key).or_insert(r.is_ok());
        }
    })?;
    Ok(done)
}

/// Why an output folder cannot be used.
#[derive(Debug, Error)]
pub enum OutputError {
    /// The folder holds files that are not a sweep of this spec.
    #[error("{dir}: {reason}; pass --force to move it aside and start over")]
    Occupied {
        /// The folder.
        dir: PathBuf,
        /// What is there.
        reason: String,
    },
    /// The folder cannot be created or written.
    #[error("{path}: cannot write the output folder: {source}")]
    Unwritable {
        /// The path.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The folder's spec cannot be read.
    #[error(
        "{path}: the existing spec cannot be read ({message}); pass --force to move the folder aside"
    )]
    BadSpec {
        /// The spec file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// What [`prepare_output`] found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Prepared {
    /// A new folder.
    Fresh,
    /// An existing sweep that the spec resumes or extends.
    Resume,
    /// An existing folder moved aside to this path (`--force`).
    MovedAside(PathBuf),
}

/// Makes `dir` ready for `sweep`: creates it, or checks that the sweep already there is
/// compatible (same seed and seeding, and the same value of every parameter that is fixed in
/// both specs; grid values and realizations may be added). With `force`, an existing folder is
/// renamed to `<dir>.old-<unix time>` (never deleted) and a fresh one started.
pub fn prepare_output(dir: &Path, sweep: &Sweep, force: bool) -> Result<Prepared, OutputError> {
    let unwritable = |path: &Path| {
        let path = path.to_path_buf();
        move |source| OutputError::Unwritable { path, source }
    };
    let mut prepared = Prepared::Fresh;
    let occupied = dir.exists()
        && std::fs::read_dir(dir)
            .map_err(unwritable(dir))?
            .next()
            .is_some();
    if occupied {
        let problem = check_existing(dir, sweep);
        match (problem, force) {
            (Ok(()), false) => prepared = Prepared::Resume,
            (Err(e), false) => return Err(e),
            (_, true) => {
                let stamp = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_secs());
                let mut aside = PathBuf::from(format!("{}.old-{stamp}", dir.display()));
                let mut n = 1;
                while aside.exists() {
                    aside = PathBuf::from(format!("{}.old-{stamp}-{n}", dir.display()));
                    n += 1;
                }
                std::fs::rename(dir, &aside).map_err(unwritable(dir))?;
                prepared = Prepared::MovedAside(aside);
            }
        }
    }
    std::fs::create_dir_all(parts_dir(dir)).map_err(unwritable(dir))?;
    let spec_path = dir.join("spec.toml");
    let same = std::fs::read_to_string(&spec_path).is_ok_and(|t| t == sweep.spec_text);
    if !same {
        atomic_write(&spec_path, |f| {
            use std::io::Write;
            f.write_all(sweep.spec_text.as_bytes())
                .map_err(|source| StoreError::Io {
                    path: spec_path.clone(),
                    source,
                })
        })
        .map_err(|e| match e {
            StoreError::Io { path, source } => OutputError::Unwritable { path, source },
            other => OutputError::Unwritable {
                path: spec_path.clone(),
                source: std::io::Error::other(other.to_string()),
            },
        })?;
    }
    Ok(prepared)
}

fn check_existing(dir: &Path, sweep: &Sweep) -> Result<(), OutputError> {
    let spec_path = dir.join("spec.toml");
    let Ok(text) = std::fs::read_to_string(&spec_path) else {
        return Err(OutputError::Occupied {
            dir: dir.to_path_buf(),
            reason: "the folder is not empty and holds no flocksweep sweep (no spec.toml)".into(),
        });
    };
    let old = Sweep::from_str(&text, &spec_path.display().to_string()).map_err(|e| {
        OutputError::BadSpec {
            path: spec_path.clone(),
            message: e.to_string(),
        }
    })?;
    let changed = |what: String| OutputError::Occupied {
        dir: dir.to_path_buf(),
        reason: format!("it holds results of a different spec: {what}"),
    };
    if old.seed != sweep.seed {
        return Err(changed(format!(
            "seed changed from {} to {}",
            old.seed, sweep.seed
        )));
    }
    if old.seeding != sweep.seeding {
        return Err(changed(
            format!(
                "seeding changed from {:?} to {:?}",
                old.seeding, sweep.seeding
            )
            .to_lowercase(),
        ));
    }
    for name in PARAM_NAMES {
        let constant = |s: &Sweep| {
            let first = param_value(&s.points[0].params, name);
            s.points
                .iter()
                .all(|p| param_value(&p.params, name) == first)
                .then_some(first)
        };
        if let (Some(a), Some(b)) = (constant(&old), constant(sweep))
            && a != b
        {
            return Err(changed(format!(
                "parameter {name} changed from {a} to {b} for the existing points"
            )));
        }
    }
    Ok(())
}
