//! Sweeps of the flocking model: specs, jobs, parallel execution, Parquet output and resume.
//!
//! The flow is TOML text → [`SweepSpec`] → [`Sweep`] (validated and expanded) → [`Job`]s →
//! [`execute`], which runs the outstanding jobs on a rayon pool, checkpoints them into
//! `parts/`, and writes `runs.parquet` and `summary.parquet` when all are done.
//! [`session::Session`] is that flow as every front end runs it (memory guard, folder, lock,
//! execution, final files, figures through its observer), with typed events and errors.
//!
//! The modules of the output folder import one way: [`RunnerEvent`] (what is reported) at the
//! bottom; [`checkpoint`] (the part format: names, hashes, reading, writing, corrupt parts)
//! on it; [`finalize`] (merging the parts into the final files) and [`status`] on that;
//! the runner on all of them. [`resume`] decides only whether a folder may be used for a spec.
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

pub mod checkpoint;
pub mod estimate;
mod events;
pub mod finalize;
pub mod frontend;
pub mod grid;
pub mod init;
pub mod job;
mod key;
pub mod live;
pub mod lock;
pub mod mesh;
pub mod overview;
pub mod points;
pub mod record;
pub mod refine;
pub mod replay;
pub mod resume;
pub mod run_folder;
mod runner;
pub mod session;
mod shard;
pub mod spec;
pub mod status;
pub mod store;

pub use checkpoint::FaultInjection;
pub use events::RunnerEvent;
pub use job::{Job, JobKey};
pub use record::JobRecord;
pub use runner::{Outcome, RunnerConfig, SweepError, execute, execute_with_faults};
pub use shard::Shard;
pub use spec::{Seeding, SpecError, Sweep, SweepSpec};

#[cfg(test)]
mod testutil;
