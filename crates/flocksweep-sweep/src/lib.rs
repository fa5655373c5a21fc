//! Sweeps of the flocking model: specs, jobs, parallel execution, Parquet output and resume.
//!
//! The flow is TOML text → [`SweepSpec`] → [`Sweep`] (validated and expanded) → [`Job`]s →
//! [`execute`], which runs the outstanding jobs on a rayon pool, checkpoints them into
//! `parts/`, and writes `runs.parquet` and `summary.parquet` when all are done.
//!
//! ```
//! let sweep = flocksweep_sweep::Sweep::from_str(r#"
//!     version = 1
//!     name = "demo"
//!     realizations = 2
//!     [grid]
//!     r = [1.0, 2.0]
//! "#, "demo.toml")?;
//! assert_eq!(sweep.job_count(), 4);
//! # Ok::<(), flocksweep_sweep::SpecError>(())
//! ```
#![warn(missing_docs)]

pub mod grid;
pub mod init;
pub mod job;
pub mod record;
pub mod resume;
pub mod runner;
pub mod shard;
pub mod spec;
pub mod status;
pub mod store;

pub use job::{Job, JobKey};
pub use record::JobRecord;
pub use runner::{Outcome, RunnerConfig, RunnerEvent, SweepError, execute};
pub use shard::Shard;
pub use spec::{Seeding, SpecError, Sweep, SweepSpec};
