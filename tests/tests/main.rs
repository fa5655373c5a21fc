//! The end-to-end tests, as one test binary: each suite is a module, so the `flocksweep` binary
//! is built (or found up to date) once per `cargo test` instead of once per suite.

mod common;
mod faults;
mod layers;
mod live;
mod newcomer;
mod plot_cli;
mod presets;
mod refine;
mod refine_criteria;
mod replay;
mod resume;
mod run_cli;
mod serve;
mod shards;
mod sweep_cli;
mod trajectories;
