//! `flocksweep slurm`: an sbatch array script and a dependent merge job for a spec.

use std::path::PathBuf;

use clap::Args;

/// Flags of `flocksweep slurm`.
#[derive(Debug, Args)]
pub struct SlurmArgs {
    /// The sweep spec (TOML).
    pub spec: PathBuf,
}

/// Runs `flocksweep slurm`.
pub fn slurm(_args: SlurmArgs) -> anyhow::Result<u8> {
    anyhow::bail!("flocksweep slurm is not implemented yet")
}
