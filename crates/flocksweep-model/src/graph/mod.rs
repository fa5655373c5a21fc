//! Graphs of the agents (docs/MODEL.md §3): the proximity graph, its clusters (union–find) and
//! its algebraic connectivity λ2, dense (nalgebra) or, above a few hundred agents, by Lanczos
//! on the sparse Laplacian (`spectral`).

mod proximity;
pub(crate) mod spectral;

pub use proximity::*;
