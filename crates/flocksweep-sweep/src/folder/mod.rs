//! The output folder and its files: the layout ([`SweepDir`], every file's name), the
//! checkpoint parts (`checkpoint`), the Parquet tables and their schemas (`store`), the rows of
//! `summary.parquet` (`summary`), recorded states (`states`), the lock
//! (`lock`), a running shard's progress file (`progress`), a job's stored record (`record`), and the final files merged from the parts
//! (`finalize`).

pub mod checkpoint;
pub mod finalize;
mod layout;
pub mod lock;
pub mod progress;
pub mod record;
pub mod states;
pub mod store;
pub mod summary;

pub use layout::{MESH_FILE, PARTS_DIR, RUNS_FILE, SPEC_FILE, SUMMARY_FILE, SweepDir};
