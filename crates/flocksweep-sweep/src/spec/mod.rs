//! What a sweep is, before anything runs: the spec (TOML text → [`SweepSpec`] → validated,
//! expanded [`Sweep`]), its axes (`grid`), its points decoded on demand (`points`), its jobs
//! with their stable keys and seeds (`job`, `key`), a shard's share of them (`shard`), a
//! user's initial condition (`init`), the jobs that share one trajectory (`trajectories`), and
//! the refusals of a spec that would run jobs twice or names no parameter (`checks`).

mod checks;
pub mod grid;
pub mod init;
pub mod job;
pub(crate) mod key;
pub mod points;
pub(crate) mod shard;
mod sweep;
pub mod trajectories;

pub use sweep::*;
