//! A sweep's diagrams as a web page shows them (`flocksweep serve`): the figures `plot` would
//! draw with its defaults, as SVG text, each with its plot box, the same figure of any other
//! observable the table holds (drawn on first asking and kept), a PNG of any of them, and the
//! grid point (with the drawn value, its standard error and its realizations) under a pixel.
//! Nothing is written.

use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex};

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
    figures: Vec<Arc<Diagram>>,
    /// Figure `n` drawn for another observable, by (n, observable), once asked for.
    others: Mutex<HashMap<(usize, String), Arc<Diagram>>>,
}

/// One figure: its SVG, its size and where its plot box is.
#[derive(Debug)]
pub struct Diagram {
    /// The file stem `plot` would give it (`theta_err_k-r`).
    pub name: String,
    /// The observable drawn (`theta_err`), as the selector names it.
    pub observable: String,
    /// The column drawn (`theta_err_mean`, `sync_fraction`).
    column: String,
    /// The SVG text.
    pub svg: String,
    /// Width and height in pixels.
    pub size: (u32, u32),
    frame: Frame,
    picking: Picking,
    drawing: Drawing,
}

/// The value a figure draws at a point, as a page shows it on hover.
#[derive(Debug, Clone, PartialEq)]
pub struct Value {
    /// The observable (`theta_err`) or column (`sync_fraction`).
    pub name: String,
    /// Its label (`θ_err`), as on the figure.
    pub label: String,
    /// The value drawn (the mean over realizations, or the share).
    pub value: Option<f64>,
    /// Its standard error, where the table has one.
    pub sem: Option<f64>,
    /// Realizations that succeeded, and failed.
    pub realizations: Option<u32>,
    /// Of them, failed.
    pub failed: Option<u32>,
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
    /// The figure's value there.
    pub value: Value,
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
        if !summary.has_numeric_axis() {
            return Ok(Diagrams {
                summary,
                figures: Vec::new(),
                others: Mutex::default(),
            });
        }
        let planned = plan_figures(&summary, &web_args(&summary, Vec::new()))?;
        let figures = planned
            .into_par_iter()
            .map(|p| Diagram::drawn(p).map(Arc::new))
            .collect::<Result<Vec<_>>>()?;
        Ok(Diagrams {
            summary,
            figures,
            others: Mutex::default(),
        })
    }

    /// The figures, in the order `plot` writes them.
    pub fn figures(&self) -> &[Arc<Diagram>] {
        &self.figures
    }

    /// The observables a figure can be drawn for (`plot --z`'s names: those with statistics
    /// columns, then the shares), in the table's order.
    pub fn observables(&self) -> Vec<String> {
        self.summary.observables()
    }

    /// Figure `n` drawn for `observable` instead (the same axes and layout), or figure `n`
    /// itself when it draws `observable` or none is asked for; None for no such figure. An
    /// observable the table lacks is an error naming the known ones.
    pub fn figure(&self, n: usize, observable: Option<&str>) -> Result<Option<Arc<Diagram>>> {
        let Some(fig) = self.figures.get(n) else {
            return Ok(None);
        };
        let Some(obs) = observable.filter(|o| *o != fig.observable) else {
            return Ok(Some(fig.clone()));
        };
        let key = (n, obs.to_string());
        if let Some(d) = self.others.lock().expect("figure cache").get(&key) {
            return Ok(Some(d.clone()));
        }
        let mut args = web_args(&self.summary, vec![obs.to_string()]);
        // The default figures' layout: the axes of figure n, whatever the observable.
        match &fig.picking {
            Picking::Cells { x, y, .. } => (args.x, args.y) = (Some(x.clone()), Some(y.clone())),
            Picking::Points { x, .. } => args.x = Some(x.clone()),
        }
        let drawn = plan_figures(&self.summary, &args)?
            .into_iter()
            .next()
            .map(Diagram::drawn)
            .transpose()?
            .map(Arc::new);
        if let Some(d) = &drawn {
            self.others
                .lock()
                .expect("figure cache")
                .insert(key, d.clone());
        }
        Ok(drawn)
    }

    /// Rows of the table (grid points, or mesh nodes).
    pub fn rows(&self) -> usize {
        self.summary.rows
    }

    /// The grid point under pixel `(px, py)` of figure `figure` (of [`Diagrams::figures`]):
    /// on a heatmap the cell's point (on a mesh's filled node, the nearest computed one), on
    /// a line plot the nearest drawn point. None outside the plot box or where no point has
    /// been computed.
    pub fn pick(&self, figure: usize, px: f64, py: f64) -> Option<Picked> {
        self.pick_in(self.figures.get(figure)?, px, py)
    }

    /// [`Diagrams::pick`] on `fig`, a figure of these diagrams ([`Diagrams::figure`]).
    pub fn pick_in(&self, fig: &Diagram, px: f64, py: f64) -> Option<Picked> {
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
            value: self.value(fig, row),
        })
    }

    /// What `fig` draws at row `row`: its column, the standard error beside it, the
    /// realizations.
    fn value(&self, fig: &Diagram, row: usize) -> Value {
        let s = &self.summary;
        let cell = |name: &str| s.column(name).and_then(|c| c[row]);
        let column = &fig.column;
        let label = match &fig.drawing {
            Drawing::Heatmap(h) => h.z_label.clone(),
            Drawing::Lines(l) => l.y_label.clone(),
        };
        let sem = column
            .strip_suffix("_mean")
            .and_then(|base| cell(&format!("{base}_sem")));
        Value {
            name: fig.observable.clone(),
            label,
            value: cell(column),
            sem,
            realizations: cell("realizations").map(|v| v as u32),
            failed: cell("failed").map(|v| v as u32),
        }
    }
}

/// The `plot` arguments of the page's figures: the defaults, the observables `z` (empty: the
/// default ones), and on a mesh the nodes its levels computed marked.
fn web_args(summary: &Summary, z: Vec<String>) -> PlotArgs {
    let mut args = PlotArgs::defaults(&summary.path);
    args.z = z;
    if mesh_levels(summary).is_some() {
        args.show = Some(Show::Computed);
    }
    args
}

impl Diagram {
    fn drawn(p: crate::figures::Planned) -> Result<Diagram> {
        let (svg, frame) = match &p.drawing {
            Drawing::Heatmap(h) if h.xs.len() * h.ys.len() > RASTER_CELLS => raster_cells(h)?,
            d => render_svg(d)?,
        };
        Ok(Diagram {
            name: p.stem,
            observable: p.observable,
            column: p.column,
            size: p.drawing.size(),
            svg: crisp_rects(svg),
            frame,
            picking: p.picking,
            drawing: p.drawing,
        })
    }

    /// The figure as a PNG, as `plot --format png` draws it.
    pub fn png(&self) -> Result<Vec<u8>> {
        let rgb = render_rgb(&self.drawing)?;
        let (w, h) = self.size;
        encode_png(&rgb, w, h)
            .map_err(|e| crate::error::PlotError::render("cannot encode the figure", e))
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
    fn lambda2_on_the_right_axis_is_logarithmic_with_its_r_c_line() {
        let dir = tempfile::tempdir().unwrap();
        let rs: Vec<f64> = (0..12).map(|i| 0.5 + 0.5 * i as f64).collect();
        write_summary(dir.path(), &[("k", vec![0.05, 0.2]), ("r", rs)]);
        let d = Diagrams::of_folder(dir.path()).unwrap();
        let svg = &d.figures()[0].svg;
        assert!(svg.contains("λ₂ = 0.1 (r_c)"), "the r_c line's label");
        assert!(svg.contains("(right axis)"), "λ2 on the right axis");
        let Drawing::Lines(lines) = &d.figures()[0].drawing else {
            panic!("a line plot")
        };
        assert!(lines.right_log);
        assert_eq!(lines.right_reference.as_ref().map(|r| r.0), Some(0.1));
    }

    #[test]
    fn a_pick_carries_the_drawn_value_with_its_error_and_realizations() {
        let dir = tempfile::tempdir().unwrap();
        write_summary(
            dir.path(),
            &[("r", vec![0.5, 1.0, 3.0]), ("k", vec![0.0, 1.0])],
        );
        let d = Diagrams::of_folder(dir.path()).unwrap();
        let s = &d.summary;
        for (n, fig) in d.figures().iter().enumerate() {
            let (px, py) = pixel(fig, 1.0, 3.0);
            let p = d.pick(n, px, py).unwrap();
            let row = p.point as usize;
            let column = format!("{}_mean", fig.observable);
            assert_eq!(p.value.name, fig.observable);
            assert_eq!(p.value.value, s.column(&column).unwrap()[row]);
            assert_eq!(
                p.value.sem,
                s.column(&format!("{}_sem", fig.observable)).unwrap()[row]
            );
            assert_eq!((p.value.realizations, p.value.failed), (Some(4), Some(0)));
        }
    }

    #[test]
    fn a_figure_is_drawn_for_another_observable_on_the_same_axes_and_as_a_png() {
        let dir = tempfile::tempdir().unwrap();
        write_summary(
            dir.path(),
            &[("r", vec![0.5, 1.0, 3.0]), ("k", vec![0.0, 1.0])],
        );
        let d = Diagrams::of_folder(dir.path()).unwrap();
        assert!(d.observables().contains(&"polarization".to_string()));
        let own = d.figure(0, None).unwrap().unwrap();
        assert!(Arc::ptr_eq(&own, &d.figures()[0]));
        let pol = d.figure(0, Some("polarization")).unwrap().unwrap();
        assert_eq!(pol.observable, "polarization");
        assert!(pol.name.starts_with("polarization_k-r"), "{}", pol.name);
        // Drawn once, then kept.
        assert!(Arc::ptr_eq(
            &pol,
            &d.figure(0, Some("polarization")).unwrap().unwrap()
        ));
        // A pixel of it picks the point under it, with its polarization.
        let (px, py) = pixel(&pol, 1.0, 0.5);
        let p = d.pick_in(&pol, px, py).unwrap();
        assert_eq!(p.values, [("r".to_string(), 0.5), ("k".to_string(), 1.0)]);
        assert_eq!(
            p.value.value,
            d.summary.column("polarization_mean").unwrap()[p.point as usize]
        );
        assert!(d.figure(0, Some("nonsense")).is_err());
        assert!(d.figure(9, Some("polarization")).unwrap().is_none());
        let png = pol.png().unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }

    #[test]
    fn cells_a_running_sweep_has_not_computed_are_told_from_failed_ones() {
        use arrow::compute::filter_record_batch;
        let dir = tempfile::tempdir().unwrap();
        write_summary(
            dir.path(),
            &[("r", vec![0.5, 1.0, 3.0]), ("k", vec![0.0, 1.0])],
        );
        let path = dir.path().join("summary.parquet");
        let (batches, meta) = flocksweep_sweep::folder::store::read_parquet(&path).unwrap();
        // Point 4 has no row yet.
        let keep: arrow::array::BooleanArray = (0..6).map(|i| Some(i != 4)).collect();
        let rows = vec![filter_record_batch(&batches[0], &keep).unwrap()];
        let mut running = meta.clone();
        running.push((
            flocksweep_sweep::inspect::live::JOBS_SO_FAR.to_string(),
            "20/24".to_string(),
        ));
        let live = Diagrams::of_table(&path, &rows, &running).unwrap();
        let svg = &live.figures()[0].svg;
        assert!(svg.contains("pale cells: not computed yet (1)"), "{svg}");
        assert!(!svg.contains("grey cells"), "no cell failed");
        let done = Diagrams::of_table(&path, &rows, &meta).unwrap();
        assert!(
            done.figures()[0]
                .svg
                .contains("pale cells: no point of the sweep (1)")
        );
        // A running sweep's summary holds every point: one with 0 realizations so far is
        // not computed yet either.
        let schema = rows[0].schema();
        let zero_at_2 = |name: &str| -> arrow::array::ArrayRef {
            let i = schema.index_of(name).unwrap();
            let old = rows[0]
                .column(i)
                .as_any()
                .downcast_ref::<arrow::array::UInt32Array>()
                .unwrap();
            Arc::new(arrow::array::UInt32Array::from_iter_values(
                (0..old.len()).map(|r| if r == 2 { 0 } else { old.value(r) }),
            ))
        };
        let mut columns = rows[0].columns().to_vec();
        for name in ["realizations", "failed"] {
            columns[schema.index_of(name).unwrap()] = zero_at_2(name);
        }
        let zeroed = vec![RecordBatch::try_new(schema.clone(), columns).unwrap()];
        let live = Diagrams::of_table(&path, &zeroed, &running).unwrap();
        assert!(
            live.figures()[0]
                .svg
                .contains("pale cells: not computed yet (2)")
        );
        // A table without the counts (a mesh) marks only the rows it lacks.
        let keep: Vec<usize> = (0..schema.fields().len())
            .filter(|&i| !["realizations", "failed"].contains(&schema.field(i).name().as_str()))
            .collect();
        let no_counts = vec![rows[0].project(&keep).unwrap()];
        let mesh = Diagrams::of_table(&path, &no_counts, &meta).unwrap();
        assert!(
            mesh.figures()[0]
                .svg
                .contains("pale cells: no point of the sweep (1)")
        );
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
