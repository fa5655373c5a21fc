//! The layout of a sweep folder: the name of every file in it, in one place. Every crate names
//! a folder's files through [`SweepDir`] (or [`SPEC_FILE`] where it only has a path), so
//! that the layout cannot drift between the runner, the readers and the front ends.

use std::path::{Path, PathBuf};

/// The spec a sweep folder was made for, as the user wrote it.
pub const SPEC_FILE: &str = "spec.toml";

/// The per-job rows of a finished sweep.
pub const RUNS_FILE: &str = "runs.parquet";

/// The per-point statistics of a finished sweep.
pub const SUMMARY_FILE: &str = "summary.parquet";

/// A refined sweep's full mesh, computed and filled points.
pub const MESH_FILE: &str = "mesh.parquet";

/// The folder of checkpoint parts.
pub const PARTS_DIR: &str = "parts";

/// A sweep folder, by its path: the paths of its files.
#[derive(Debug, Clone, Copy)]
pub struct SweepDir<'a>(&'a Path);

impl<'a> SweepDir<'a> {
    /// The sweep folder at `dir`.
    pub fn of(dir: &'a Path) -> SweepDir<'a> {
        SweepDir(dir)
    }

    /// The folder itself.
    pub fn path(self) -> &'a Path {
        self.0
    }

    /// `spec.toml`.
    pub fn spec(self) -> PathBuf {
        self.0.join(SPEC_FILE)
    }

    /// `runs.parquet`.
    pub fn runs(self) -> PathBuf {
        self.0.join(RUNS_FILE)
    }

    /// `summary.parquet`.
    pub fn summary(self) -> PathBuf {
        self.0.join(SUMMARY_FILE)
    }

    /// `mesh.parquet`.
    pub fn mesh(self) -> PathBuf {
        self.0.join(MESH_FILE)
    }

    /// `parts/`.
    pub fn parts(self) -> PathBuf {
        self.0.join(PARTS_DIR)
    }

    /// Whether it holds a spec: a sweep folder, finished or not.
    pub fn is_sweep(self) -> bool {
        self.spec().is_file()
    }

    /// Whether the final files are there: `runs.parquet` and `summary.parquet`.
    pub fn is_finalized(self) -> bool {
        self.runs().is_file() && self.summary().is_file()
    }
}
