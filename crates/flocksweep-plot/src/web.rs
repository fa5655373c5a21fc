//! A sweep's diagrams as a web page shows them (`flocksweep serve`): the figures `plot` would
//! draw with its defaults, as SVG text, each with its plot box, and the grid point a click on
//! it picks. Nothing is written.

use std::path::Path;

use arrow::array::RecordBatch;
use rayon::prelude::*;

use crate::error::Result;
use crate::figures::{Picking, PlotArgs, Show, plan_figures};
use crate::render::{Frame, render_svg};
use crate::summary::Summary;

/// The diagrams of one summary table.
#[derive(Debug)]
pub struct Diagrams {
    summary: Summary,
    figures: Vec<Diagram>,
}

/// One figure: its SVG, its size and where its plot box is.
#[derive(Debug)]
pub struct Diagram {
    /// The file stem `plot` would give it (`theta_err_k-r`).
    pub name: String,
    /// The SVG text.
    pub svg: String,
    /// Width and height in pixels.
    pub size: (u32, u32),
    frame: Frame,
    picking: Picking,
}

/// The grid point a click picked.
#[derive(Debug, Clone, PartialEq)]
pub struct Picked {
    /// Its index in the sweep's expansion (the `point` column).
    pub point: u32,
    /// The value of each grid axis there, in canonical order.
    pub values: Vec<(String, f64)>,
    /// The click fell on a node the refinement filled in and this is the nearest one it
    /// computed.
    pub snapped: bool,
}

impl Diagrams {
    /// The diagrams of a sweep folder's files (`mesh.parquet` where a refining sweep wrote
    /// one, else `summary.parquet`), as `flocksweep plot DIR` chooses them.
    pub fn of_folder(dir: &Path) -> Result<Diagrams> {
        Diagrams::of(Summary::read(dir)?)
    }

    /// The diagrams of a summary or mesh table held in memory (with its key-value metadata);
    /// `path` is the file it stands for, named in messages.
    pub fn of_table(
        path: &Path,
        batches: &[RecordBatch],
        meta: &[(String, String)],
    ) -> Result<Diagrams> {
        Diagrams::of(Summary::from_batches(path.to_path_buf(), batches, meta)?)
    }

    fn of(summary: Summary) -> Result<Diagrams> {
        if summary.axes.is_empty() {
            return Ok(Diagrams {
                summary,
                figures: Vec::new(),
            });
        }
        let mut args = PlotArgs::defaults(&summary.path);
        // A mesh marks the nodes its levels computed.
        if summary.column("level").is_some() && summary.column("plane").is_some() {
            args.show = Some(Show::Computed);
        }
        let planned = plan_figures(&summary, &args)?;
        let figures = planned
            .into_par_iter()
            .map(|p| {
                let (svg, frame) = render_svg(&p.drawing)?;
                Ok(Diagram {
                    name: p.stem,
                    size: crate::render::Figure::size(&p.drawing),
                    svg,
                    frame,
                    picking: p.picking,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Diagrams { summary, figures })
    }

    /// The figures, in the order `plot` writes them.
    pub fn figures(&self) -> &[Diagram] {
        &self.figures
    }

    /// Rows of the table (grid points, or mesh nodes).
    pub fn rows(&self) -> usize {
        self.summary.rows
    }

    /// The grid point under pixel `(px, py)` of figure `figure`: on a heatmap the cell's
    /// point (on a mesh's filled node, the nearest computed one), on a line plot the nearest
    /// drawn point. None outside the plot box or where no point has been computed.
    pub fn pick(&self, figure: usize, px: f64, py: f64) -> Option<Picked> {
        let fig = self.figures.get(figure)?;
        if !fig.frame.contains(px, py) {
            return None;
        }
        let (fx, fy) = fig.frame.fractions(px, py);
        let s = &self.summary;
        let levels = s.column("level").filter(|_| s.column("plane").is_some());
        let computed = |i: usize| levels.is_none_or(|l| l[i].is_some());
        let at = |i: usize, x: &str, y: &str| -> Option<(f64, f64)> {
            Some((
                fig.frame.x.frac(s.column(x)?[i]?),
                fig.frame.y.frac(s.column(y)?[i]?),
            ))
        };
        let nearest = |rows: &mut dyn Iterator<Item = usize>, x: &str, y: &str| {
            rows.filter_map(|i| {
                let (a, b) = at(i, x, y)?;
                let d = (a - fx).powi(2) + (b - fy).powi(2);
                (!d.is_nan()).then_some((d, i))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, i)| i)
        };
        let (row, snapped) = match &fig.picking {
            Picking::Cells { x, y, rows } => {
                let cell = |name: &str, f: f64, scale: &crate::axes::Scale| {
                    let values = &s.axis(name)?.values;
                    values.iter().copied().min_by(|a, b| {
                        (scale.frac(*a) - f)
                            .abs()
                            .total_cmp(&(scale.frac(*b) - f).abs())
                    })
                };
                let (cx, cy) = (cell(x, fx, &fig.frame.x)?, cell(y, fy, &fig.frame.y)?);
                let (xc, yc) = (s.column(x)?, s.column(y)?);
                let row = rows
                    .iter()
                    .copied()
                    .find(|&i| xc[i] == Some(cx) && yc[i] == Some(cy))?;
                if computed(row) {
                    (row, false)
                } else {
                    let mut candidates = rows.iter().copied().filter(|&i| computed(i));
                    (nearest(&mut candidates, x, y)?, true)
                }
            }
            Picking::Points { x, column, rows } => {
                let mut candidates = rows.iter().copied().filter(|&i| computed(i));
                (nearest(&mut candidates, x, column)?, false)
            }
        };
        let point = s.column("point")?[row]? as u32;
        let values = s
            .axes
            .iter()
            .filter_map(|a| Some((a.name.clone(), s.column(&a.name)?[row]?)))
            .collect();
        Some(Picked {
            point,
            values,
            snapped,
        })
    }
}
