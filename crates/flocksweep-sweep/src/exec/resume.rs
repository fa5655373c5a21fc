//! The output folder: a fresh one, or an existing sweep that this spec may resume or extend
//! (refused when the spec changed, moved aside on request).

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::folder::checkpoint::parts_dir;
use crate::folder::store::{StoreError, atomic_write};
use crate::spec::{PARAM_NAMES, Sweep};

/// Why an output folder cannot be used.
#[derive(Debug, Error)]
pub enum OutputError {
    /// The folder holds files that are not a sweep of this spec.
    #[error("{dir}: {reason}")]
    Occupied {
        /// The folder.
        dir: PathBuf,
        /// What is there.
        reason: String,
    },
    /// The folder cannot be created or written.
    #[error("{path}: cannot write the output folder: {error}")]
    Unwritable {
        /// The path.
        path: PathBuf,
        /// The error.
        error: std::io::Error,
    },
    /// A live process runs a sweep or merge on the folder.
    #[error(
        "{dir}: another flocksweep {what} is running on this folder (host {host}, pid {pid}, since {since}; lock file {lock}); it cannot be moved aside while it runs"
    )]
    Locked {
        /// The folder.
        dir: PathBuf,
        /// The lock file.
        lock: PathBuf,
        /// Holder's host.
        host: String,
        /// Holder's pid.
        pid: u32,
        /// Since when.
        since: String,
        /// What it runs.
        what: String,
    },
    /// The folder's spec cannot be read.
    #[error("{path}: the existing spec cannot be read ({message})")]
    BadSpec {
        /// The spec file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

impl OutputError {
    /// Whether moving the folder aside (`prepare_output`'s `force`) gets past this error: a
    /// front end names its own way of asking for it.
    pub fn force_helps(&self) -> bool {
        matches!(
            self,
            OutputError::Occupied { .. } | OutputError::BadSpec { .. }
        )
    }
}

/// What [`prepare_output`] found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Prepared {
    /// A new folder.
    Fresh,
    /// An existing sweep that the spec resumes or extends.
    Resume,
    /// An existing folder moved aside to this path (`force`).
    MovedAside(PathBuf),
}

/// Makes `dir` ready for `sweep`: creates it, or checks that the sweep already there is
/// compatible (same seed and seeding, and the same value of every parameter that is fixed in
/// both specs; grid values and realizations may be added). With `force`, an existing folder is
/// renamed to `<dir>.old-<unix time>` (never deleted) and a fresh one started.
pub fn prepare_output(dir: &Path, sweep: &Sweep, force: bool) -> Result<Prepared, OutputError> {
    let unwritable = |path: &Path| {
        let path = path.to_path_buf();
        move |source| OutputError::Unwritable {
            path,
            error: source,
        }
    };
    let mut prepared = Prepared::Fresh;
    let occupied = dir.exists() && !only_an_unfinished_start(dir).map_err(unwritable(dir))?;
    if occupied {
        let problem = check_existing(dir, sweep);
        match (problem, force) {
            (Ok(()), false) => prepared = Prepared::Resume,
            (Err(e), false) => return Err(e),
            (_, true) => {
                if let Some((lock, h)) = crate::folder::lock::live_holder(dir) {
                    return Err(OutputError::Locked {
                        dir: dir.to_path_buf(),
                        lock,
                        host: h.host,
                        pid: h.pid,
                        since: h.since,
                        what: h.what,
                    });
                }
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
    let spec_path = dir.join(crate::folder::SPEC_FILE);
    let same = std::fs::read_to_string(&spec_path).is_ok_and(|t| t == sweep.spec_text);
    if !same {
        atomic_write(&spec_path, |f| {
            use std::io::Write;
            f.write_all(sweep.spec_text.as_bytes())
                .map_err(|source| StoreError::Io {
                    path: spec_path.clone(),
                    error: source,
                })
        })
        .map_err(|e| match e {
            StoreError::Io {
                path,
                error: source,
            } => OutputError::Unwritable {
                path,
                error: source,
            },
            other => OutputError::Unwritable {
                path: spec_path.clone(),
                error: std::io::Error::other(other.to_string()),
            },
        })?;
    }
    Ok(prepared)
}

/// Whether `dir` holds nothing but what this function leaves when it is killed before
/// `spec.toml` is in place: an empty `parts/` and the temporary files of `spec.toml`'s atomic
/// write. Such a folder is started afresh, so a kill -9 at any instant leaves a folder the
/// same command resumes.
fn only_an_unfinished_start(dir: &Path) -> std::io::Result<bool> {
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let leftover = if entry.path() == parts_dir(dir) {
            entry.file_type()?.is_dir() && std::fs::read_dir(entry.path())?.next().is_none()
        } else {
            name.starts_with(".spec.toml.tmp-")
        };
        if !leftover {
            return Ok(false);
        }
    }
    Ok(true)
}

fn check_existing(dir: &Path, sweep: &Sweep) -> Result<(), OutputError> {
    check_spec(dir, sweep)?;
    // Parts of another engine: refused before spec.toml or anything else is written.
    crate::folder::checkpoint::check_engines(dir).map_err(|e| OutputError::Occupied {
        dir: dir.to_path_buf(),
        reason: e.to_string(),
    })
}

fn check_spec(dir: &Path, sweep: &Sweep) -> Result<(), OutputError> {
    let spec_path = dir.join(crate::folder::SPEC_FILE);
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
            let values = s.points.values_of(name);
            let first = values.first()?.to_string();
            values
                .iter()
                .all(|v| v.to_string() == first)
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

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: &str = "version = 1\nname = \"t\"\nseed = 1\nrealizations = 1\n\
                        [model]\nn = 4\nt_end = 0.1\n[grid]\nr = [1.0, 2.0]\n";

    #[test]
    fn a_folder_left_by_a_start_killed_before_spec_toml_starts_afresh() {
        let sweep = Sweep::from_str(SPEC, "t.toml").unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("out");
        // What a kill -9 between `parts/` and `spec.toml`'s rename leaves.
        std::fs::create_dir_all(parts_dir(&dir)).unwrap();
        std::fs::write(dir.join(".spec.toml.tmp-Ab12"), "version = 1\nna").unwrap();
        assert_eq!(
            prepare_output(&dir, &sweep, false).unwrap(),
            Prepared::Fresh
        );
        assert_eq!(
            std::fs::read_to_string(dir.join(crate::folder::SPEC_FILE)).unwrap(),
            SPEC
        );
        // Anything else is somebody's: refused, and left as it was.
        let other = tmp.path().join("other");
        std::fs::create_dir_all(parts_dir(&other)).unwrap();
        std::fs::write(parts_dir(&other).join("x.parquet"), "x").unwrap();
        let e = prepare_output(&other, &sweep, false).unwrap_err();
        assert!(e.to_string().contains("no spec.toml"), "{e}");
        assert!(!other.join(crate::folder::SPEC_FILE).exists());
        let notes = tmp.path().join("notes");
        std::fs::create_dir_all(&notes).unwrap();
        std::fs::write(notes.join("README"), "mine").unwrap();
        assert!(prepare_output(&notes, &sweep, false).is_err());
        assert_eq!(
            std::fs::read_to_string(notes.join("README")).unwrap(),
            "mine"
        );
    }
}
