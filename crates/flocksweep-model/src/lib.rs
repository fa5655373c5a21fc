//! The flocking–swarming model of Sar & Ghosh (Chaos 33, 2023) and its observables.
//!
//! This crate does no I/O: it turns [`Params`] and [`Seeds`] into [`Observables`] (and, through
//! [`Event`], into recorded states). The contract is `MODEL.md` of the project.
//!
//! - [`Params`], [`ModelKind`]: what is integrated (MODEL.md §1–2).
//! - [`State`]: positions and headings as a structure of arrays.
//! - [`step`](mod@step): one Euler–Maruyama step, the hot loop, with its [`Kernel`] versions.
//! - [`graph`]: proximity graph, clusters (union–find), λ2 (nalgebra).
//! - [`observables`]: θ_err, polarization, spread, disc radius, …
//! - [`run`]: a whole run.
//!
//! ```
//! use flocksweep_model::{Params, Seeds, Kernel, RunOptions, run};
//! let params = Params { n_agents: 20, t_end: 1.0, ..Params::paper_defaults() };
//! let obs = run(&params, &Seeds::common(0, 0), RunOptions::new(Kernel::detect()), &mut |_| {})?;
//! assert_eq!(obs.steps, 100);
//! assert!(obs.theta_err.unwrap() >= 0.0);
//! # Ok::<(), flocksweep_model::RunError>(())
//! ```
#![warn(missing_docs)]

pub mod cells;
pub mod graph;
pub mod observables;
pub mod params;
pub mod rng;
pub mod rsqrt14;
mod run;
pub mod spectral;
pub mod state;
pub mod step;
pub mod tiles;
pub mod trig;

pub use params::{ModelKind, Params, ParamsError};
pub use rng::Seeds;
pub use run::{
    Event, InitialGraph, Observables, RunError, RunOptions, SYNC_THRESHOLD, is_sample_step, run,
};
pub use state::{State, StateError};
pub use step::{Kernel, Neighbours, Scratch, step};
