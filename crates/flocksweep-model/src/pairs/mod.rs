//! The pair loop of a step: every interaction of two agents, in one-way layers (each module
//! imports only those listed before it):
//! 1. `rsqrt14`: the AVX-512 estimate `vrsqrt14pd`, emulated bit for bit, and the check that
//!    this CPU's instruction matches it.
//! 2. `lanes`: the lane primitives (`fma`, `newton`, `rsqrt_seed`, lane sums and minima) and
//!    the aligned buffers. `neighbours`: [`Neighbours`](crate::Neighbours). `blocks`: the
//!    canonical agent order of the flocking step (a Hilbert curve, re-sorted every 64 steps)
//!    and which tiles of it can interact (the default skips the others, with the bits of
//!    all-pairs).
//! 3. `tiles`: the flocking tiles over the partner blocks `blocks` lists, lane code generic
//!    over `TileIsa` (what an instruction set may write in intrinsics).
//! 4. `kernel`: [`Kernel`](crate::Kernel), the one table of kernel families, its detection,
//!    and `dispatch!`, the one `match` that compiles a loop per instruction set; one module
//!    per instruction set (`kernel/avx2.rs`, `kernel/avx512.rs`), each with its token and its
//!    intrinsics.
//! 5. `rows` (the row loop: flocking pairs over ranges of later agents, aggregation pairs),
//!    `trig` (sin and cos of the headings) and `cells` (the cell list, which runs the row loop
//!    on its sorted copies).

pub(crate) mod blocks;
pub(crate) mod cells;
pub(crate) mod kernel;
pub(crate) mod lanes;
pub(crate) mod neighbours;
pub(crate) mod rows;
pub(crate) mod rsqrt14;
pub(crate) mod tiles;
pub(crate) mod trig;
