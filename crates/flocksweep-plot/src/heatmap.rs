//! Heatmaps of one observable over two grid axes, with a colour bar (paper Figs. 5 and 6).

use plotters::coord::Shift;
use plotters::element::{Circle, EmptyElement, PathElement, Rectangle, Text};
use plotters::prelude::{Color, DashedLineSeries, DrawingArea, DrawingBackend, RGBColor, WHITE};
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::axes::{
    Axis, Chart, Scale, build, draw_mesh, font, max_ticks, x_label_area, y_label_area,
};
use crate::error::Result;
use crate::error::draw_err;
use crate::header::{CAP, Header, draw_notes, notes_height, pad, wrap_notes};
use crate::render::{Figure, Frame};
use crate::style::{Cmap, INK, NO_DATA, NOT_COMPUTED, Sizes, superscript, text_width};

/// A line drawn across the map at a fixed value of one axis, e.g. r = r_c.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Guide {
    /// True: a vertical line at x = value; false: horizontal at y = value.
    pub(crate) vertical: bool,
    /// Where.
    pub(crate) value: f64,
    /// Label drawn beside it.
    pub(crate) label: String,
}

/// A heatmap figure.
#[derive(Debug, Clone)]
pub(crate) struct Heatmap {
    /// Title line.
    pub(crate) title: String,
    /// Line under the title.
    pub(crate) subtitle: String,
    /// Label of the horizontal axis.
    pub(crate) x_label: String,
    /// Label of the vertical axis.
    pub(crate) y_label: String,
    /// Label of the colour bar.
    pub(crate) z_label: String,
    /// Grid values along x (ascending), the centres of the cells.
    pub(crate) xs: Vec<f64>,
    /// Grid values along y (ascending).
    pub(crate) ys: Vec<f64>,
    /// Values, row-major: `z[iy * xs.len() + ix]`; None draws a grey cell (every
    /// realization failed) or, where `absent`, a pale one.
    pub(crate) z: Vec<Option<f64>>,
    /// Cells with no row in the table: not computed yet (a running sweep's), or no point of
    /// the sweep.
    pub(crate) absent: Vec<bool>,
    /// The table is a running sweep's, so an absent cell is one not computed yet.
    pub(crate) running: bool,
    /// Logarithmic colour scale.
    pub(crate) log: bool,
    /// Colour map.
    pub(crate) cmap: Cmap,
    /// A contour drawn between cells below and at-or-above this value (θ_T).
    pub(crate) threshold: Option<f64>,
    /// A guide line (r_c).
    pub(crate) guide: Option<Guide>,
    /// Lines of notes under the figure (what the lines mean, clamped values).
    pub(crate) notes: Vec<String>,
    /// A dot at each of these (x, y): the points a refining sweep computed (`--show computed`).
    pub(crate) dots: Vec<(f64, f64)>,
    /// The top of the colour scale (`--zmax`): larger values take the top colour.
    pub(crate) zmax: Option<f64>,
    /// Which layers to draw (all, but for a web page's raster cell layer).
    pub(crate) layers: Layers,
}

/// Which layers of a heatmap are drawn: a web page draws many cells as one raster image
/// under the vector rest (`web.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Layers {
    /// Every layer.
    All,
    /// Every layer but the cells.
    NoCells,
    /// The cells alone.
    CellsOnly,
}

/// Plot box size in pixels.
const PLOT: (f64, f64) = (560.0, 500.0);

/// Whether the θ_T contour of `z` (rows of `nx` values) exists: two neighbouring cells with
/// values on either side of `t`, as [`Heatmap`] draws it between them.
pub(crate) fn crosses(z: &[Option<f64>], nx: usize, t: f64) -> bool {
    let side = |i: usize| z[i].map(|v| v < t);
    (0..z.len()).any(|i| {
        let here = side(i);
        let right = (i % nx + 1 < nx).then(|| side(i + 1)).flatten();
        let up = (i + nx < z.len()).then(|| side(i + nx)).flatten();
        here.is_some() && [right, up].iter().any(|n| n.is_some() && *n != here)
    })
}

/// Pixel layout of a heatmap.
struct Layout {
    sizes: Sizes,
    header: Header,
    size: (u32, u32),
    /// Space above the plot box.
    top: f64,
    /// Width of the y label area, left of the plot box.
    left: f64,
    /// Left edge of the colour bar and its width.
    bar: (f64, f64),
    /// Width of the colour bar's label area.
    bar_labels: f64,
    x: Scale,
    y: Scale,
    z: Scale,
    bottom_label: Option<String>,
    /// The `--zmax` tick's label ("≥1") and value, when values above it are clamped.
    top_label: Option<(f64, String)>,
    notes: Vec<String>,
}

/// Cell edges around ascending centres: midpoints (geometric on a log axis), half a step
/// beyond the ends.
pub(crate) fn edges(values: &[f64], log: bool) -> Vec<f64> {
    let t: Vec<f64> = if log {
        values.iter().map(|v| v.ln()).collect()
    } else {
        values.to_vec()
    };
    let n = t.len();
    let mut e = Vec::with_capacity(n + 1);
    if n == 1 {
        e.extend([t[0] - 0.5, t[0] + 0.5]);
    } else {
        e.push(t[0] - (t[1] - t[0]) / 2.0);
        for i in 0..n - 1 {
            e.push((t[i] + t[i + 1]) / 2.0);
        }
        e.push(t[n - 1] + (t[n - 1] - t[n - 2]) / 2.0);
    }
    if log {
        e.iter().map(|v| v.exp()).collect()
    } else {
        e
    }
}

/// Whether ascending `values` are evenly spaced in log but not in linear terms (a `logspace`
/// axis), so the axis is drawn logarithmic.
pub(crate) fn is_geometric(values: &[f64]) -> bool {
    if values.len() < 3 || values[0] <= 0.0 {
        return false;
    }
    let even = |v: &[f64]| {
        let d0 = v[1] - v[0];
        v.windows(2)
            .all(|w| ((w[1] - w[0]) - d0).abs() <= 1e-6 * d0.abs().max(1e-300))
    };
    let logs: Vec<f64> = values.iter().map(|v| v.ln()).collect();
    even(&logs) && !even(values)
}

/// A colour scale, the label of its lowest tick where zeros are clamped to it, and the value
/// and label of its top where values above `--zmax` are.
type ZScale = (Scale, Option<String>, Option<(f64, String)>);

impl Heatmap {
    fn layout(&self) -> Layout {
        let sizes = Sizes::for_width(900);
        let mut notes = self.notes.clone();
        let (z, bottom_label, top_label) = self.z_scale(&mut notes);
        self.missing_notes(&mut notes);
        let (xlog, ylog) = (is_geometric(&self.xs), is_geometric(&self.ys));
        let xe = edges(&self.xs, xlog);
        let ye = edges(&self.ys, ylog);
        let x = Scale {
            lo: xe[0],
            hi: xe[xe.len() - 1],
            log: xlog,
        };
        let y = Scale {
            lo: ye[0],
            hi: ye[ye.len() - 1],
            log: ylog,
        };
        let (pw, ph) = PLOT;
        let pad = pad(&sizes);
        let left = y_label_area(&Axis::of_grid(y, &self.ys, max_ticks(ph, &sizes)), &sizes);
        let bar_x0 = pad + left + pw + sizes.label * 0.8;
        let bar_w = sizes.tick * 1.3;
        let bar_labels = y_label_area(&self.z_axis(z, (&bottom_label, &top_label), &sizes), &sizes);
        let width = bar_x0 + bar_w + bar_labels + pad;
        let header = Header::new(&self.title, &self.subtitle, &sizes, width);
        let notes = wrap_notes(&notes, &sizes, width);
        let top = header.height(&sizes) + sizes.title * 0.9;
        let height = top + ph + x_label_area(&sizes) + notes_height(notes.len(), &sizes) + pad;
        Layout {
            sizes,
            header,
            size: (width.ceil() as u32, height.ceil() as u32),
            top,
            left,
            bar: (bar_x0, bar_w),
            bar_labels,
            x,
            y,
            z,
            bottom_label,
            top_label,
            notes,
        }
    }

    /// The colour scale of the cells (values above `--zmax` clamped to it, zeros of a log
    /// scale to the decade below the smallest value), with the labels of the clamped ends and
    /// a note for each.
    fn z_scale(&self, notes: &mut Vec<String>) -> ZScale {
        let mut top_label = None;
        let mut values: Vec<f64> = self.z.iter().flatten().copied().collect();
        if let Some(m) = self.zmax {
            let above = values.iter().filter(|v| **v > m).count();
            if above > 0 {
                let label = format!("≥{}", crate::style::fmt_num(m, 3));
                notes.push(format!(
                    "{above} cell{} above {} drawn in the top colour ({label})",
                    if above == 1 { "" } else { "s" },
                    crate::style::fmt_num(m, 3),
                ));
                top_label = Some((m, label));
            }
            for v in &mut values {
                *v = v.min(m);
            }
        }
        let positive: Vec<f64> = values.iter().copied().filter(|v| *v > 0.0).collect();
        let mut bottom_label = None;
        let z = if self.log && !positive.is_empty() {
            let lo = positive.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = positive.iter().copied().fold(0.0, f64::max);
            let clamped = values.len() - positive.len();
            // Zeros get the decade below the smallest value, so they stay distinguishable.
            let floor = if clamped > 0 { lo / 10.0 } else { lo };
            let s = Scale::log_decades(floor, hi);
            if clamped > 0 {
                let label = format!("≤10{}", superscript(s.lo.log10().round() as i32));
                notes.push(format!(
                    "{clamped} cell{} with value 0 drawn in the lowest colour ({label})",
                    if clamped == 1 { "" } else { "s" },
                ));
                bottom_label = Some(label);
            }
            s
        } else {
            let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if values.is_empty() {
                Scale::linear(0.0, 1.0)
            } else {
                Scale::linear(lo, hi)
            }
        };
        (z, bottom_label, top_label)
    }

    /// The notes on the cells without a value: not computed (yet), or every realization failed.
    fn missing_notes(&self, notes: &mut Vec<String>) {
        let absent = self.absent.iter().filter(|a| **a).count();
        if absent > 0 {
            notes.push(if self.running {
                format!("pale cells: not computed yet ({absent})")
            } else {
                format!("pale cells: no point of the sweep ({absent})")
            });
        }
        let failed = self
            .z
            .iter()
            .zip(&self.absent)
            .filter(|(v, a)| v.is_none() && !**a)
            .count();
        if failed > 0 {
            notes.push(format!(
                "grey cells: every realization failed, or the value is undefined ({failed})"
            ));
        }
    }

    /// The colour bar's axis, its lowest tick relabelled when zeros are clamped to it and the
    /// `--zmax` tick when values above it are.
    fn z_axis(
        &self,
        z: Scale,
        (bottom, top): (&Option<String>, &Option<(f64, String)>),
        sizes: &Sizes,
    ) -> Axis {
        let mut axis = Axis::new(z, max_ticks(PLOT.1, sizes));
        if let Some(label) = bottom {
            axis = axis.relabel(z.lo, label);
        }
        if let Some((m, label)) = top {
            axis = axis.relabel(*m, label);
        }
        axis
    }

    fn colour(&self, z: &Scale, v: f64) -> RGBColor {
        let v = self.zmax.map_or(v, |m| v.min(m));
        let v = if z.log { v.max(z.lo) } else { v };
        self.cmap.at(z.frac(v))
    }
}

impl Figure for Heatmap {
    fn size(&self) -> (u32, u32) {
        self.layout().size
    }

    /// One chart drawn layer by layer (cells, contour, dots, guide), then the colour bar and
    /// the notes.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<Frame> {
        let l = self.layout();
        let s = &l.sizes;
        let (pw, ph) = PLOT;
        let w = l.size.0 as f64;
        let area = l
            .header
            .draw_with_chart_area(root, s, w, (l.left, l.top, 0.0), PLOT)?;
        let margins = (l.left, l.top, 0.0, x_label_area(s));
        let mut chart = build(
            &area,
            margins,
            Axis::of_grid(l.x, &self.xs, max_ticks(pw, s)),
            Axis::of_grid(l.y, &self.ys, max_ticks(ph, s)),
        )?;
        let frame = Frame::of(&chart, l.x, l.y);
        let edges = (edges(&self.xs, l.x.log), edges(&self.ys, l.y.log));
        if self.layers != Layers::NoCells {
            self.draw_cells(&mut chart, &l, &edges)?;
        }
        if self.layers == Layers::CellsOnly {
            return Ok(frame);
        }
        if let Some(t) = self.threshold {
            self.draw_contour(&mut chart, s, &edges, t)?;
        }
        self.draw_dots(&mut chart)?;
        if let Some(g) = &self.guide {
            draw_guide(&mut chart, &l, g)?;
        }
        draw_mesh(&mut chart, s, Some(&self.x_label), &self.y_label, &INK)?;
        self.draw_bar(root, &l, area.dim_in_pixel().1)?;
        let notes_top = l.top + ph + x_label_area(s) + s.note * 0.2;
        draw_notes(root, &l.notes, notes_top, s, w)?;
        Ok(frame)
    }
}

/// The cell edges along x and along y.
type Edges = (Vec<f64>, Vec<f64>);

impl Heatmap {
    /// One rectangle per grid point, in its colour (or the no-data grey).
    fn draw_cells<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        l: &Layout,
        (xe, ye): &Edges,
    ) -> Result<()> {
        let nx = self.xs.len();
        // Neighbouring cells share their edge values, which map to the same pixel: no seams.
        let cells = self.z.chunks(nx).enumerate().flat_map(|(iy, row)| {
            row.iter().enumerate().map(move |(ix, v)| {
                let colour = match v {
                    _ if self.absent[iy * nx + ix] => NOT_COMPUTED,
                    Some(v) => self.colour(&l.z, *v),
                    None => NO_DATA,
                };
                Rectangle::new(
                    [(xe[ix], ye[iy]), (xe[ix + 1], ye[iy + 1])],
                    colour.filled(),
                )
            })
        });
        chart.draw_series(cells).map_err(draw_err)?;
        Ok(())
    }

    /// The contour of `threshold`: the cell edges between a value below it and one not below.
    fn draw_contour<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        s: &Sizes,
        (xe, ye): &Edges,
        threshold: f64,
    ) -> Result<()> {
        let nx = self.xs.len();
        let below = |v: &Option<f64>| v.map(|v| v < threshold);
        let mut segments = Vec::new();
        for iy in 0..self.ys.len() {
            for ix in 0..nx {
                let here = below(&self.z[iy * nx + ix]);
                if ix + 1 < nx {
                    let right = below(&self.z[iy * nx + ix + 1]);
                    if here.is_some() && right.is_some() && here != right {
                        segments.push([(xe[ix + 1], ye[iy]), (xe[ix + 1], ye[iy + 1])]);
                    }
                }
                if iy + 1 < self.ys.len() {
                    let up = below(&self.z[(iy + 1) * nx + ix]);
                    if here.is_some() && up.is_some() && here != up {
                        segments.push([(xe[ix], ye[iy + 1]), (xe[ix + 1], ye[iy + 1])]);
                    }
                }
            }
        }
        // A white line with a black rim stays visible on every colour of the map.
        for (color, width) in [(INK, s.line + 2), (WHITE, s.line)] {
            chart
                .draw_series(
                    segments
                        .iter()
                        .map(|seg| PathElement::new(seg.to_vec(), color.stroke_width(width))),
                )
                .map_err(draw_err)?;
        }
        Ok(())
    }

    /// A dot at each computed point, if any are given.
    fn draw_dots<DB: DrawingBackend>(&self, chart: &mut Chart<'_, DB>) -> Result<()> {
        if self.dots.is_empty() {
            return Ok(());
        }
        let (pw, ph) = PLOT;
        // Small enough that a 100 × 100 mesh's dots stay apart; a dark dot with a white rim
        // shows on every colour.
        let cell = (pw / self.xs.len().max(1) as f64).min(ph / self.ys.len().max(1) as f64);
        let r = (cell * 0.22).clamp(1.0, 4.0).round() as i32;
        for (style, radius) in [(WHITE.filled(), r + 1), (INK.filled(), r)] {
            chart
                .draw_series(self.dots.iter().map(|&p| Circle::new(p, radius, style)))
                .map_err(draw_err)?;
        }
        Ok(())
    }

    /// The colour bar, a chart of its own: x spans the bar's width, y is the colour scale,
    /// with its ticks and label on the right.
    fn draw_bar<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        l: &Layout,
        chart_h: u32,
    ) -> Result<()> {
        let s = &l.sizes;
        let (bar_x0, bar_w) = l.bar;
        let bar_area = root.clone().shrink(
            (bar_x0.round() as i32, 0),
            ((bar_w + l.bar_labels).round() as u32, chart_h),
        );
        let z_axis = self.z_axis(l.z, (&l.bottom_label, &l.top_label), s);
        let mut bar = build(
            &bar_area,
            (0.0, l.top, l.bar_labels, x_label_area(s)),
            Axis::new(Scale::linear(0.0, 1.0), 2),
            z_axis,
        )?;
        let rows = PLOT.1.round() as usize;
        bar.draw_series((0..rows).map(|i| {
            let (t0, t1) = (i as f64 / rows as f64, (i + 1) as f64 / rows as f64);
            let colour = self.cmap.at((t0 + t1) / 2.0);
            Rectangle::new([(0.0, l.z.at(t0)), (1.0, l.z.at(t1))], colour.filled())
        }))
        .map_err(draw_err)?;
        draw_mesh(&mut bar, s, None, &self.z_label, &INK)?;
        Ok(())
    }
}

/// A dashed line across the map at the guide's value, its label on a pale box at the line's
/// far end.
fn draw_guide<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, l: &Layout, g: &Guide) -> Result<()> {
    let s = &l.sizes;
    let (a, b) = if g.vertical {
        ((g.value, l.y.lo), (g.value, l.y.hi))
    } else {
        ((l.x.lo, g.value), (l.x.hi, g.value))
    };
    let dash = (s.tick * 0.6).round() as i32;
    for (color, width) in [(INK, s.line + 2), (WHITE, s.line)] {
        chart
            .draw_series(DashedLineSeries::new(
                [a, b],
                dash,
                dash,
                color.stroke_width(width),
            ))
            .map_err(draw_err)?;
    }
    // Inside the top edge beside a vertical line, above a horizontal one at the right edge.
    let tw = text_width(&g.label, s.note);
    let (anchor, (bx, by)) = if g.vertical {
        (b, (s.note * 0.4, s.note * 0.6))
    } else {
        (b, (-s.note * 0.5 - tw, -s.note * (0.5 + CAP)))
    };
    let (bx, by) = (bx.round() as i32, by.round() as i32);
    let (tw, th) = (tw.round() as i32, (s.note * CAP).round() as i32);
    let label = EmptyElement::at(anchor)
        + Rectangle::new(
            [(bx - 3, by - 3), (bx + tw + 3, by + th + 4)],
            WHITE.mix(0.8).filled(),
        )
        + Text::new(
            g.label.clone(),
            (bx, by),
            font(s.note, &INK).pos(Pos::new(HPos::Left, VPos::Top)),
        );
    chart.plotting_area().draw(&label).map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_span_midpoints() {
        assert_eq!(edges(&[0.0, 1.0, 2.0], false), [-0.5, 0.5, 1.5, 2.5]);
        let e = edges(&[1.0, 10.0, 100.0], true);
        assert!((e[1] - 10f64.sqrt()).abs() < 1e-9);
        assert!(is_geometric(&[1.0, 10.0, 100.0]));
        assert!(!is_geometric(&[1.0, 2.0, 3.0]));
    }

    fn map(z: Vec<Option<f64>>, zmax: Option<f64>) -> Heatmap {
        Heatmap {
            title: "t".into(),
            subtitle: String::new(),
            x_label: "x".into(),
            y_label: "y".into(),
            z_label: "z".into(),
            xs: vec![0.0, 1.0],
            ys: vec![0.0, 1.0],
            absent: vec![false; z.len()],
            z,
            running: false,
            log: true,
            cmap: Cmap::Viridis,
            threshold: None,
            guide: None,
            notes: Vec::new(),
            dots: Vec::new(),
            zmax,
            layers: Layers::All,
        }
    }

    #[test]
    fn zmax_tops_the_colour_scale_and_counts_what_it_clamps() {
        // Ratios about a floor: two far above 1, which would stretch the scale to 10⁸.
        let z = vec![Some(0.02), Some(0.5), Some(3.0e7), Some(40.0)];
        let free = map(z.clone(), None).layout();
        assert_eq!(free.z.hi, 1e8);
        let m = map(z, Some(1.0));
        let l = m.layout();
        assert_eq!((l.z.lo, l.z.hi), (0.01, 1.0));
        assert!(
            l.notes
                .iter()
                .any(|n| n.contains("2 cells above 1 drawn in the top colour (≥1)")),
            "{:?}",
            l.notes
        );
        // The colour bar's top tick says so.
        let (svg, _) = crate::render::render_svg(&m).unwrap();
        assert!(svg.lines().any(|l| l.trim() == "≥1"), "no ≥1 tick");
        // A clamped value takes the colour of the top, a value below it its own.
        assert_eq!(m.colour(&l.z, 3.0e7), m.colour(&l.z, 1.0));
        assert_ne!(m.colour(&l.z, 0.5), m.colour(&l.z, 1.0));
        // Nothing above it: no note, no relabelled tick.
        let none = map(vec![Some(0.2); 4], Some(1.0)).layout();
        assert!(none.top_label.is_none() && none.notes.is_empty());
    }
}
