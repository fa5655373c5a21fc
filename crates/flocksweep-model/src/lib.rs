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
//! Inside, the step is built in one-way layers; each module imports only those listed before
//! it (no module imports one that imports it back):
//! 1. `rsqrt14`: the AVX-512 estimate `vrsqrt14pd`, emulated bit for bit, and the check that
//!    this CPU's instruction matches it.
//! 2. `lanes`: the lane primitives (`fma`, `newton`, `rsqrt_seed`, lane sums and minima) and
//!    the aligned buffers. `neighbours`: [`Neighbours`]. `blocks`: the canonical agent order
//!    of the flocking step (a Hilbert curve, re-sorted every 64 steps) and which tiles of it
//!    can interact (the default skips the others, with the bits of all-pairs).
//! 3. `tiles`: the flocking tiles over the partner blocks `blocks` lists, lane code generic
//!    over `TileIsa` (what an instruction set may write in intrinsics).
//! 4. `kernel`: [`Kernel`], the one table of kernel families, its detection, and `dispatch!`,
//!    the one `match` that compiles a loop per instruction set; one module per instruction
//!    set (`kernel/avx2.rs`, `kernel/avx512.rs`), each with its token and its intrinsics.
//! 5. `rows` (the row loop: flocking pairs over ranges of later agents, aggregation pairs),
//!    `trig` (sin and cos of the headings) and `cells` (the cell list, which runs the row
//!    loop on its sorted copies).
//! 6. `step`: [`Scratch`] and [`step()`], on top of all of them.
//! 7. `run`: a whole run, above `step` and the observables.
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

mod blocks;
mod cells;
pub mod graph;
mod kernel;
mod lanes;
mod neighbours;
pub mod obs_table;
pub mod observables;
pub mod params;
pub mod rng;
mod rows;
mod rsqrt14;
mod run;
mod spectral;
mod state;
mod step;
mod tiles;
mod trig;

/// The version of the engine's arithmetic: bumped whenever a change alters the bits of the
/// results of the same spec. Sweep folders record it, and refuse to mix parts written by
/// another engine.
/// - 1: the flocking tiles summed the agents in identity order.
/// - 2: they sum them in the canonical order of `blocks.rs` (a Hilbert curve, re-sorted every
///   64 steps), which lets the default skip tiles that cannot interact with the same bits as
///   all-pairs. The aggregation model and the observables are unchanged.
pub const ENGINE_VERSION: u32 = 2;

pub use kernel::Kernel;
pub use neighbours::Neighbours;
pub use obs_table::{OBSERVABLES, Observables, SYNC_THRESHOLD};
pub use params::{MODELS, ModelKind, ModelSet, NoiseScheme, Params, ParamsError};
pub use rng::Seeds;
pub use run::{Event, InitialGraph, RunError, RunOptions, is_sample_step, run};
pub use state::{State, StateError};
pub use step::{NoiseStream, Scratch, step};
