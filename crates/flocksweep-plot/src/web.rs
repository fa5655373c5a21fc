//! A sweep's diagrams as a web page shows them (`flocksweep serve`): the figures `plot` would
//! draw with its defaults, as SVG text, each with its plot box, and the grid point a click on
//! it picks. Nothing is written.

use std::path::Path;

use arrow::array::RecordBatch;
use rayon::prelude::*;

use crate::error::Result;
use crate::figures::{Drawing, Picking, PlotArgs, Show, plan_figures};
use crate::heatmap::{Heatmap, Layers};
use crate::render::{Figure, Frame, encode_png, render_rgb, render_svg};
use crate::summary::Summary;

/// Heatmaps of more cells than this are drawn with their cells as one raster image in the
/// SVG: a browser takes about a quarter of a second to draw an SVG of 10,000 rectangles (a
/// 100 × 100 mesh), and a few milliseconds to draw the image.
const RASTER_CELLS: usize = 2_500;

/// A heatmap's SVG with its cells as a PNG of the plot box (crisp at the figure's size,
/// `image-rendering: pixelated` when zoomed) under the vector axes, contour, dots and notes.
fn raster_cells(h: &Heatmap) -> Result<(String, Frame)> {
    use base64::Engine;
    let mut cells = h.clone();
    cells.layers = Layers::CellsOnly;
    let (w, _) = cells.size();
    let rgb = render_rgb(&cells)?;
    let mut rest = h.clone();
    rest.layers = Layers::NoCells;
    let (svg, frame) = render_svg(&rest)?;
    let (x0, x1) = (frame.x_px.0.max(0) as usize, frame.x_px.1.max(0) as usize);
    let (y0, y1) = (frame.y_px.0.max(0) as usize, frame.y_px.1.max(0) as usize);
    let (bw, bh) = (x1 - x0, y1 - y0);
    let mut crop = Vec::with_capacity(bw * bh * 3);
    for y in y0..y1 {
        let row = (y * w as usize + x0) * 3;
        crop.extend_from_slice(&rgb[row..row + bw * 3]);
    }
    let png = encode_png(&crop, bw as u32, bh as u32)
        .map_err(|e| crate::error::PlotError::render("cannot encode the cell layer", e))?;
    let image = format!(
        "<image x=\"{x0}\" y=\"{y0}\" width=\"{bw}\" height=\"{bh}\" style=\"image-rendering:pixelated\" href=\"data:image/png;base64,{}\"/>\n",
        base64::engine::general_purpose::STANDARD.encode(png)
    );
    // Under everything but the background, the first element plotters writes.
    let at = svg.find("/>\n").map_or(0, |i| i + 3);
    Ok((format!("{}{image}{}", &svg[..at], &svg[at..]), frame))
}

/// The SVG with its rectangles drawn without anti-aliasing: a browser otherwise shows light
/// seams between the thin rectangles of a colour bar and between cells.
fn crisp_rects(svg: String) -> String {
    match svg.find('>') {
        Some(i) => format!(
            "{}<style>rect {{ shape-rendering: crispEdges; }}</style>\n{}",
            &svg[..=i],
            &svg[i + 1..]
        ),
        None => svg,
    }
}

/// A mesh's `level` column (null where a node was filled in, not computed); None for a
/// summary, every row of which was computed.
fn mesh_levels(s: &Summary) -> Option<&[Option<f64>]> {
    s.column("level").filter(|_| s.column("plane").is_some())
}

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
    /// Where the point is drawn, in pixels of the figure (a heatmap's cell centre, a line
    /// plot's marker), for the page to mark it.
    pub at: (f64, f64),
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
        if mesh_levels(&summary).is_some() {
            args.show = Some(Show::Computed);
        }
        let planned = plan_figures(&summary, &args)?;
        let figures = planned
            .into_par_iter()
            .map(|p| {
                let (svg, frame) = match &p.drawing {
                    Drawing::Heatmap(h) if h.xs.len() * h.ys.len() > RASTER_CELLS => {
                        raster_cells(h)?
                    }
                    d => render_svg(d)?,
                };
                let svg = crisp_rects(svg);
                Ok(Diagram {
                    name: p.stem,
                    size: p.drawing.size(),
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
        let levels = mesh_levels(s);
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
        let (ax, ay) = match &fig.picking {
            Picking::Cells { x, y, .. } => at(row, x, y)?,
            Picking::Points { x, column, .. } => at(row, x, column)?,
        };
        let at = fig.frame.pixel(ax, ay);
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
            at,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::write_summary;

    /// The pixel of data point (x, y) in figure `fig`, from its frame.
    fn pixel(fig: &Diagram, x: f64, y: f64) -> (f64, f64) {
        let f = &fig.frame;
        let (x0, x1) = (f.x_px.0 as f64, f.x_px.1 as f64);
        let (y0, y1) = (f.y_px.0 as f64, f.y_px.1 as f64);
        (x0 + f.x.frac(x) * (x1 - x0), y1 - f.y.frac(y) * (y1 - y0))
    }

    #[test]
    fn a_click_on_each_cell_of_a_heatmap_picks_its_point() {
        let dir = tempfile::tempdir().unwrap();
        let (ks, rs) = (vec![0.0, 0.5, 1.0, 2.0], vec![0.5, 1.0, 3.0]);
        write_summary(dir.path(), &[("r", rs.clone()), ("k", ks.clone())]);
        let d = Diagrams::of_folder(dir.path()).unwrap();
        assert_eq!(d.figures().len(), 2, "theta_err and clusters");
        for (ir, &r) in rs.iter().enumerate() {
            for (ik, &k) in ks.iter().enumerate() {
                let (px, py) = pixel(&d.figures()[0], k, r);
                let p = d.pick(0, px, py).unwrap();
                // write_summary numbers the points of the product, the last axis fastest.
                assert_eq!(p.point as usize, ir * ks.len() + ik, "k = {k}, r = {r}");
                assert_eq!(p.values, [("r".to_string(), r), ("k".to_string(), k)]);
                assert!(!p.snapped);
                assert!(
                    (p.at.0 - px).abs() < 1e-6 && (p.at.1 - py).abs() < 1e-6,
                    "{:?}",
                    p.at
                );
            }
        }
        // Outside the plot box (the title, the colour bar) nothing is picked.
        assert_eq!(d.pick(0, 2.0, 2.0), None);
        let size = d.figures()[0].size;
        assert_eq!(d.pick(0, size.0 as f64 - 2.0, size.1 as f64 / 2.0), None);
        assert_eq!(d.pick(7, 100.0, 100.0), None, "no such figure");
    }

    #[test]
    fn a_click_near_a_drawn_point_of_a_line_plot_picks_it() {
        let dir = tempfile::tempdir().unwrap();
        let rs: Vec<f64> = (0..12).map(|i| 0.5 + 0.5 * i as f64).collect();
        write_summary(dir.path(), &[("k", vec![0.05, 0.2]), ("r", rs.clone())]);
        let d = Diagrams::of_folder(dir.path()).unwrap();
        let s = &d.summary;
        let fig = &d.figures()[0];
        let Picking::Points { column, .. } = &fig.picking else {
            panic!("a line plot")
        };
        let (r, y) = (s.column("r").unwrap(), s.column(column).unwrap());
        let mut tried = 0;
        for i in 0..s.rows {
            let (px, py) = pixel(fig, r[i].unwrap(), y[i].unwrap());
            if !py.is_finite() {
                continue; // θ_err = 0 is not drawn on the log axis
            }
            tried += 1;
            // Two pixels off, as a hand would be.
            let picked = d.pick(0, px + 2.0, py - 2.0);
            assert_eq!(
                picked.map(|p| p.point as usize),
                Some(i),
                "row {i} at ({px}, {py})"
            );
        }
        assert!(tried > s.rows / 2, "{tried} of {}", s.rows);
    }

    #[test]
    fn a_large_heatmap_has_its_cells_as_one_image_and_a_small_one_as_rectangles() {
        let dir = tempfile::tempdir().unwrap();
        let axis = |n: usize| (0..n).map(|i| 0.5 + i as f64 * 0.05).collect::<Vec<f64>>();
        write_summary(dir.path(), &[("r", axis(60)), ("k", axis(60))]);
        let big = Diagrams::of_folder(dir.path()).unwrap();
        let svg = &big.figures()[0].svg;
        assert_eq!(svg.matches("<image").count(), 1);
        assert!(
            svg.matches("<rect").count() < 600,
            "{}",
            svg.matches("<rect").count()
        );
        assert!(svg.len() < 400_000, "{} bytes", svg.len());
        // The picked point does not depend on how the cells are drawn.
        let (px, py) = pixel(&big.figures()[0], 0.5 + 7.0 * 0.05, 0.5 + 40.0 * 0.05);
        assert_eq!(big.pick(0, px, py).unwrap().point, 40 * 60 + 7);

        write_summary(dir.path(), &[("r", axis(10)), ("k", axis(10))]);
        let small = Diagrams::of_folder(dir.path()).unwrap();
        let svg = &small.figures()[0].svg;
        assert_eq!(svg.matches("<image").count(), 0);
        assert!(svg.matches("<rect").count() >= 100);
    }
}
