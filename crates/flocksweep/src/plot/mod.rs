//! `flocksweep plot`, `snapshot` and `animate`: figures from Parquet files only.
//!
//! - `plot` reads a sweep's `summary.parquet` and draws heatmaps (two grid axes, paper Figs. 5
//!   and 6) or line plots with error bars (one axis and a series parameter, Figs. 4 and 8 and
//!   the spread figure), as PNG and SVG. Nothing is recomputed.
//! - `snapshot` draws one recorded state of a `flocksweep run` folder: agents coloured by
//!   cluster with heading arrows (Fig. 3), the proximity graph with λ2 (Fig. 2), or the
//!   aggregation model's disc (Fig. 1).
//! - `animate` renders every recorded state into an animated GIF.
//!
//! Figures are laid out in pixels by hand on plotters' drawing areas ([`canvas`], [`axes`]), so
//! the PNG and the SVG come from one drawing function, and text is drawn in an embedded DejaVu
//! Sans, since the ab_glyph backend reads no system fonts.

mod animate;
mod axes;
mod canvas;
mod figures;
mod header;
mod heatmap;
mod lines;
mod snapshot;
mod states;
mod style;
mod summary;
#[cfg(test)]
mod testutil;

pub use animate::{AnimateArgs, animate};
pub use figures::{PlotArgs, default_figures, plot};
pub use snapshot::{SnapshotArgs, snapshot};
