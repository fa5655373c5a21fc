//! The flocking–swarming model of Sar & Ghosh (Chaos 33, 2023) and its observables.
//!
//! This crate does no I/O: it turns [`Params`] and [`Seeds`] into [`Observables`] (and, through
//! [`Event`], into recorded states). The contract is `docs/MODEL.md` of the project.
//!
//! The public modules and items:
//! - [`Params`], [`ModelKind`] ([`params`]): what is integrated (docs/MODEL.md §1–2), with
//!   the tables [`PARAMS`] and [`MODELS`].
//! - [`Observables`], [`OBSERVABLES`] ([`obs_table`]): what a run measures (docs/MODEL.md §3).
//! - [`State`]: positions and headings as a structure of arrays.
//! - [`step()`]: one Euler–Maruyama step, the hot loop, in the compiled version a [`Kernel`]
//!   names, with the neighbour search a [`Neighbours`] names and its buffers in [`Scratch`].
//! - [`graph`]: proximity graph, clusters (union–find), λ2 (nalgebra; [`spectral`] above a
//!   few hundred agents).
//! - [`observables`]: θ_err, polarization, spread, disc radius, …
//! - [`rng`]: the seeding rules and random streams.
//! - [`run()`]: a whole run.
//!
//! Its folders: [`graph`] (graph and spectral code) and `pairs` (the pair loop of a step, in
//! one-way layers up to the kernels, each instruction set's module under `pairs/kernel/`).
//! Above them `step` ([`Scratch`] and [`step()`]) and `run` (a whole run, above `step` and
//! the observables). The tables are [`params`] ([`PARAMS`]), [`models`] ([`MODELS`]) and
//! [`obs_table`] ([`OBSERVABLES`], with a typed constant per observable in [`obs`]).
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

pub mod graph;
pub mod models;
pub mod obs_table;
pub mod observables;
mod pairs;
mod param_kind;
pub mod params;
pub mod rng;
mod run;
mod state;
mod step;
pub mod suggest;

/// The version of the engine's arithmetic: bumped whenever a change alters the bits of the
/// results of the same spec. Sweep folders record it, and refuse to mix parts written by
/// another engine.
/// - 1: the flocking tiles summed the agents in identity order.
/// - 2: they sum them in the canonical order of `blocks.rs` (a Hilbert curve, re-sorted every
///   64 steps), which lets the default skip tiles that cannot interact with the same bits as
///   all-pairs. The aggregation model and the observables are unchanged.
pub const ENGINE_VERSION: u32 = 2;

pub use models::{MODELS, ModelKind, ModelSet};
pub use obs_table::{OBSERVABLES, Obs, Observables, SYNC_THRESHOLD, obs};
pub use pairs::kernel::{Kernel, KernelError};
pub use pairs::neighbours::Neighbours;
pub use param_kind::ParamKind;
pub use params::{NoiseScheme, PARAMS, Params, ParamsError};
pub use rng::Seeds;
pub use run::{Event, InitialGraph, RunError, RunOptions, is_sample_step, run, run_readings};
pub use state::{State, StateError};
pub use step::{NoiseStream, Scratch, step};
