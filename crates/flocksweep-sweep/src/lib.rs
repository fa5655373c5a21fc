//! Sweeps of the flocking model: specs, jobs, parallel execution, Parquet output and resume.
//!
//! The flow is TOML text → [`SweepSpec`] → [`Sweep`] (validated and expanded) → [`Job`]s →
//! [`execute`], which runs the outstanding jobs on a rayon pool, checkpoints them into
//! `parts/`, and writes `runs.parquet` and `summary.parquet` when all are done.
//! [`session::Session`] is that flow as every front end runs it (memory guard, folder, lock,
//! execution, final files, figures through its observer), with typed events and errors.
//!
//! Its folders, bottom up: [`spec`] (what a sweep is: the spec, its axes, points, jobs, keys
//! and shards), [`folder`] (the output folder's layout and files: checkpoints, Parquet
//! tables, the lock, records, the final files), [`refine`] (adaptive meshes), [`exec`]
//! (running a sweep: the session, the runner and its events, resume, estimates) and
//! [`inspect`] (reading a folder without changing it: status, live tables, replays).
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

pub mod exec;
pub mod folder;
pub mod inspect;
pub mod refine;
pub mod spec;

pub use exec::events::RunnerEvent;
pub use exec::runner::{Outcome, RunnerConfig, SweepError, execute, execute_with_faults};
pub use folder::checkpoint::FaultInjection;
pub use folder::record::JobRecord;
pub use spec::job::{Job, JobKey};
pub use spec::shard::Shard;
pub use spec::{Seeding, SpecError, Sweep, SweepSpec};

#[cfg(test)]
mod testutil;
