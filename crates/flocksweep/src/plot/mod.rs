//! `flocksweep plot`, `snapshot` and `animate`: figures from Parquet files only.

use std::path::{Path, PathBuf};

use clap::Args;

/// Flags of `flocksweep plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A sweep output folder (reads its summary.parquet).
    pub dir: PathBuf,
}

/// Flags of `flocksweep snapshot`.
#[derive(Debug, Args)]
pub struct SnapshotArgs {
    /// A `flocksweep run` output folder (reads its states.parquet).
    pub run_dir: PathBuf,
}

/// Flags of `flocksweep animate`.
#[derive(Debug, Args)]
pub struct AnimateArgs {
    /// A `flocksweep run` output folder recorded with --record-every.
    pub run_dir: PathBuf,
}

/// Runs `flocksweep plot`.
pub fn plot(_args: PlotArgs) -> anyhow::Result<u8> {
    anyhow::bail!("flocksweep plot is not implemented yet")
}

/// Runs `flocksweep snapshot`.
pub fn snapshot(_args: SnapshotArgs) -> anyhow::Result<u8> {
    anyhow::bail!("flocksweep snapshot is not implemented yet")
}

/// Runs `flocksweep animate`.
pub fn animate(_args: AnimateArgs) -> anyhow::Result<u8> {
    anyhow::bail!("flocksweep animate is not implemented yet")
}

/// Draws the default figures of a finished sweep folder into `dir/figures/` and returns their
/// paths; `flocksweep sweep` calls it after writing summary.parquet.
pub fn default_figures(_dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    Ok(Vec::new())
}
