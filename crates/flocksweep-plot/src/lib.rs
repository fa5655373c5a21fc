//! Figures of flocksweep results, from Parquet files only.
//!
//! - [`plot`] reads a sweep's `summary.parquet` and draws heatmaps (two grid axes, paper
//!   Figs. 5 and 6) or line plots with error bars (one axis and a series parameter, Figs. 4
//!   and 8 and the spread figure), as PNG and SVG. Nothing is recomputed.
//! - [`snapshot`] draws one recorded state of a `flocksweep run` folder: agents coloured by
//!   cluster with heading arrows (Fig. 3), the proximity graph with λ2 (Fig. 2), or the
//!   aggregation model's disc (Fig. 1).
//! - [`animate`] renders every recorded state into an animated GIF.
//! - [`Diagrams`] are a sweep's figures for a web page (`flocksweep serve`): SVG text in
//!   memory, each with its plot box, and the grid point a click on it picks.
//!
//! Figures are plotters charts (`ChartBuilder`, its mesh, series and legends) on one drawing
//! function per figure, so the PNG and the SVG come from the same code. Ticks come from one
//! routine (`axes::Scale::ticks`) whose values and labels plotters' mesh draws. Text is drawn in an embedded DejaVu Sans,
//! since the ab_glyph backend reads no system fonts.
//!
//! The flag structs ([`PlotArgs`], [`SnapshotArgs`], [`AnimateArgs`]) are plain structs; with
//! the `clap` feature (off by default, turned on by the `flocksweep` binary alone) they derive
//! clap's `Args`, so the binary mounts them as its subcommands and the flags, defaults and help
//! texts live next to the code that reads them, while the library and the Python extension
//! build without clap.

#![warn(missing_docs)]

mod animate;
mod axes;
mod error;
mod figures;
mod header;
mod heatmap;
mod legend;
mod lines;
mod overlays;
mod reflines;
mod render;
mod selection;
mod snapshot;
mod states;
mod style;
mod summary;
#[cfg(test)]
mod testutil;
mod web;

pub use animate::{AnimateArgs, ViewMode, animate};
pub use error::{PlotError, Result};
pub use figures::{Kind, PlotArgs, ScaleArg, Show, default_figures, plot};
pub use overlays::Theory;
pub use snapshot::{SnapshotArgs, snapshot};
pub use style::Cmap;
pub use summary::ErrorBars;
pub use web::{Diagram, Diagrams, Picked};
