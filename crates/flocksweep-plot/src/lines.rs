//! Line plots of one observable against one grid axis, a line per value of a series
//! parameter, with error bars and an optional right-hand axis (paper Figs. 4, 8 and the
//! spread figure).

use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::element::{EmptyElement, PathElement, Polygon, Text};
use plotters::prelude::{
    Color, DashedLineSeries, DrawingArea, DrawingBackend, ErrorBar, LineSeries, PointSeries,
    RGBColor, SeriesLabelPosition, ShapeStyle, WHITE,
};
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::axes::{
    Axis, Chart, Scale, build, draw_mesh, font, frame_style, max_ticks, tick_len, x_label_area,
    y_label_area,
};
use crate::error::Result;
use crate::error::draw_err;
use crate::header::{Header, draw_notes, notes_height, pad};
use crate::heatmap::is_geometric;
use crate::render::{Figure, Frame};
use crate::style::{GREY, INK, PINK, SERIES, Sizes, fmt_num, text_width};

/// One line: points (x, y, error bar half-length).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Series {
    /// Legend text.
    pub(crate) label: String,
    /// Points, ascending in x.
    pub(crate) points: Vec<(f64, f64, Option<f64>)>,
    /// Which points a refined line filled from its neighbours rather than computed (empty:
    /// every point computed): the line runs through them, with no marker or error bar.
    pub(crate) filled: Vec<bool>,
}

/// A line-plot figure.
#[derive(Debug, Clone)]
pub(crate) struct Lines {
    /// Title line.
    pub(crate) title: String,
    /// Line under the title.
    pub(crate) subtitle: String,
    /// Label of the horizontal axis.
    pub(crate) x_label: String,
    /// Label of the left axis.
    pub(crate) y_label: String,
    /// Logarithmic left axis.
    pub(crate) log: bool,
    /// The lines on the left axis.
    pub(crate) series: Vec<Series>,
    /// A line on a right-hand axis, with its axis label.
    pub(crate) right: Option<(String, Series)>,
    /// The right-hand axis is logarithmic (its values ≤ 0 drawn on its bottom edge).
    pub(crate) right_log: bool,
    /// A dashed line at this value of the right-hand axis, with its label (λ₂ = 0.1).
    pub(crate) right_reference: Option<(f64, String)>,
    /// A dashed horizontal reference line on the left axis, with its label (θ_T).
    pub(crate) reference: Option<(f64, String)>,
    /// Lines of notes under the figure.
    pub(crate) notes: Vec<String>,
}

/// Plot box size in pixels.
const PLOT: (f64, f64) = (600.0, 440.0);

struct Layout {
    sizes: Sizes,
    header: Header,
    size: (u32, u32),
    /// Space above the plot box.
    top: f64,
    /// Width of the y label area.
    left: f64,
    /// Width of the right-hand axis's label area (0 without one).
    right_w: f64,
    x: Scale,
    y: Scale,
    right: Option<Scale>,
    /// Legend entries (marker shape, colour, text): the series, then the right-hand one.
    legend: Vec<(usize, RGBColor, String)>,
    notes: Vec<String>,
}

/// A y scale for points with error bars; on a log scale, values ≤ 0 are left out of the
/// range (and drawn at its bottom) and the count is returned.
fn y_scale(series: &[&Series], log: bool, extra: Option<f64>) -> (Scale, usize) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut clamped = 0;
    for s in series {
        for &(_, y, e) in &s.points {
            let e = e.unwrap_or(0.0).abs();
            if log {
                if y <= 0.0 {
                    clamped += 1;
                    continue;
                }
                lo = lo.min(if y - e > 0.0 { y - e } else { y });
            } else {
                lo = lo.min(y - e);
            }
            hi = hi.max(y + e);
        }
    }
    if let Some(v) = extra.filter(|v| !log || *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (
            if log {
                Scale::log_decades(0.1, 1.0)
            } else {
                Scale::linear(0.0, 1.0)
            },
            clamped,
        );
    }
    if log {
        // Whole decades, then a margin, so points and a reference line at a decade stay off
        // the frame.
        let d = Scale::log_decades(lo, hi);
        let pad = 10f64.powf((d.hi / d.lo).log10() * 0.04);
        (
            Scale {
                lo: d.lo / pad,
                hi: d.hi * pad,
                log: true,
            },
            clamped,
        )
    } else {
        (Scale::padded(lo, hi, 0.05), clamped)
    }
}

fn x_scale(series: &[&Series]) -> Scale {
    let mut xs: Vec<f64> = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    if xs.is_empty() {
        return Scale::linear(0.0, 1.0);
    }
    let (lo, hi) = (xs[0], xs[xs.len() - 1]);
    if is_geometric(&xs) {
        let pad = (hi / lo).powf(0.04);
        Scale {
            lo: lo / pad,
            hi: hi * pad,
            log: true,
        }
    } else {
        Scale::padded(lo, hi, 0.04)
    }
}

impl Lines {
    /// Every x of every series, ascending, once each (the grid values of the x axis).
    fn xs(&self) -> Vec<f64> {
        let mut xs: Vec<f64> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.0))
            .collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        xs
    }

    fn layout(&self) -> Layout {
        let sizes = Sizes::for_width(900);
        let mut notes = self.notes.clone();
        let all: Vec<&Series> = self.series.iter().collect();
        let mut with_right = all.clone();
        if let Some((_, r)) = &self.right {
            with_right.push(r);
        }
        let x = x_scale(&with_right);
        let (y, clamped) = y_scale(&all, self.log, self.reference.as_ref().map(|r| r.0));
        if clamped > 0 {
            notes.push(format!(
                "{clamped} point{} with value 0 drawn on the bottom axis (log scale)",
                if clamped == 1 { "" } else { "s" }
            ));
        }
        let right = self.right.as_ref().map(|(_, r)| {
            let extra = self.right_reference.as_ref().map(|r| r.0);
            let (scale, clamped) = y_scale(&[r], self.right_log, extra);
            if clamped > 0 {
                notes.push(format!(
                    "{clamped} right-axis value{} of 0 drawn on its bottom edge (log scale)",
                    if clamped == 1 { "" } else { "s" }
                ));
            }
            scale
        });
        let mut legend = Vec::new();
        if self.series.len() > 1 || self.right.is_some() {
            for (i, s) in self.series.iter().enumerate() {
                legend.push((i, SERIES[i % SERIES.len()], s.label.clone()));
            }
        }
        if let Some((_, r)) = &self.right {
            legend.push((0, PINK, format!("{} (right axis)", r.label)));
        }
        let (pw, ph) = PLOT;
        let pad = pad(&sizes);
        let left = y_label_area(&Axis::new(y, max_ticks(ph, &sizes)), &sizes);
        let right_w = right.map_or(0.0, |r| {
            y_label_area(&Axis::new(r, max_ticks(ph, &sizes)), &sizes)
        });
        let width = pad + left + pw + right_w.max(sizes.tick) + pad;
        let header = Header::new(&self.title, &self.subtitle, &sizes, width);
        let top = header.height(&sizes) + sizes.title * 0.7;
        let height = top + ph + x_label_area(&sizes) + notes_height(notes.len(), &sizes) + pad;
        Layout {
            sizes,
            header,
            size: (width.ceil() as u32, height.ceil() as u32),
            top,
            left,
            right_w,
            x,
            y,
            right,
            legend,
            notes,
        }
    }
}

/// Marker shapes, in the order series use them: circle, diamond, triangle, square, inverted
/// triangle.
const MARKERS: usize = 5;

/// The outline of marker `shape` (mod [`MARKERS`]) of radius `r`, in pixels around its centre.
///
/// plotters' point elements are a circle, a triangle and a cross, of different types; one
/// polygon per shape gives every series a marker of the same element type, in the plot and in
/// the legend.
fn marker_outline(shape: usize, r: f64) -> Vec<(i32, i32)> {
    let p = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    match shape % MARKERS {
        0 => (0..20)
            .map(|k| {
                let a = k as f64 / 20.0 * std::f64::consts::TAU;
                p(r * a.cos(), r * a.sin())
            })
            .collect(),
        1 => {
            let d = r * 1.3;
            vec![p(0.0, -d), p(d, 0.0), p(0.0, d), p(-d, 0.0)]
        }
        3 => {
            let d = r * 0.9;
            vec![p(-d, -d), p(d, -d), p(d, d), p(-d, d)]
        }
        k => {
            // Triangles pointing up (2) or down (4).
            let (d, u) = (r * 1.35, if k == 2 { 1.0 } else { -1.0 });
            vec![
                p(0.0, -d * u),
                p(d * 0.87, d * 0.5 * u),
                p(-d * 0.87, d * 0.5 * u),
            ]
        }
    }
}

/// A point to draw: x, y and the ends of its error bar, if it has one.
type BarPoint = (f64, f64, Option<(f64, f64)>);

/// Points (x, y, error bar half-length) as [`BarPoint`]s; bars of no length are left out.
fn bar_ends(points: &[(f64, f64, Option<f64>)]) -> Vec<BarPoint> {
    points
        .iter()
        .map(|&(x, y, e)| {
            let e = e.filter(|e| *e > 0.0 && e.is_finite());
            (x, y, e.map(|e| (y - e, y + e)))
        })
        .collect()
}

/// Width of a legend symbol.
fn legend_width(sizes: &Sizes) -> i32 {
    (sizes.marker * 3.4).round() as i32
}

/// Draws a series (its line, dashed on the right-hand axis, error bars and markers) on a chart
/// whose y axis is `scale`, with a legend entry if `legend` is given. Points are (x, y, the
/// error bar's ends); a point `filled` (a refined line's, not computed) gets neither bar nor
/// marker, only the line.
#[allow(clippy::too_many_arguments)]
fn draw_series<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    points: &[BarPoint],
    filled: &[bool],
    scale: &Scale,
    sizes: &Sizes,
    shape: usize,
    color: RGBColor,
    dashed: bool,
    legend: Option<&str>,
) -> Result<()> {
    // On a log axis, values ≤ 0 are drawn on the bottom edge (the notes count them).
    let floor = |y: f64| if scale.log { y.max(scale.lo) } else { y };
    let pts: Vec<(f64, f64)> = points.iter().map(|&(x, y, _)| (x, floor(y))).collect();
    let width = sizes.line.div_ceil(2);
    let line = ShapeStyle::from(color.mix(0.7)).stroke_width(width);
    if dashed {
        let dash = (sizes.tick * 0.3).round() as i32;
        chart.draw_series(DashedLineSeries::new(pts.clone(), dash, dash, line))
    } else {
        chart.draw_series(LineSeries::new(pts.clone(), line))
    }
    .map_err(draw_err)?;
    // plotters' error bar also rings its middle value with a circle of half the cap width;
    // the marker drawn on top covers it.
    let cap = (sizes.marker * 1.3).round() as u32;
    let bar = ShapeStyle::from(color).stroke_width(width);
    let computed = |i: &usize| !filled.get(*i).copied().unwrap_or(false);
    chart
        .draw_series(
            points
                .iter()
                .enumerate()
                .filter_map(|(i, &(x, y, bar_ends))| {
                    let (lo, hi) = bar_ends.filter(|_| computed(&i))?;
                    Some(ErrorBar::new_vertical(
                        x,
                        floor(lo),
                        floor(y),
                        floor(hi),
                        bar,
                        cap,
                    ))
                }),
        )
        .map_err(draw_err)?;
    let outline = marker_outline(shape, sizes.marker);
    let make = |c: (f64, f64), _: i32, st: ShapeStyle| {
        EmptyElement::at(c) + Polygon::new(outline.clone(), st)
    };
    let marked: Vec<(f64, f64)> = pts
        .iter()
        .enumerate()
        .filter(|(i, _)| computed(i))
        .map(|(_, &p)| p)
        .collect();
    let anno = chart
        .draw_series(PointSeries::of_element(marked, 0, color.filled(), &make))
        .map_err(draw_err)?;
    if let Some(text) = legend {
        label(anno, text, sizes, shape, color);
    }
    Ok(())
}

/// Gives a series its legend entry: a short line through its marker, and `text`.
fn label<'a, DB: DrawingBackend + 'a>(
    anno: &mut SeriesAnno<'a, DB>,
    text: &str,
    sizes: &Sizes,
    shape: usize,
    color: RGBColor,
) {
    let sym = legend_width(sizes);
    let line = ShapeStyle::from(color.mix(0.7)).stroke_width(sizes.line.div_ceil(2));
    let outline: Vec<(i32, i32)> = marker_outline(shape, sizes.marker)
        .iter()
        .map(|&(u, v)| (u + sym / 2, v))
        .collect();
    anno.label(text).legend(move |(x, y)| {
        EmptyElement::at((x, y))
            + PathElement::new(vec![(0, 0), (sym, 0)], line)
            + Polygon::new(outline.clone(), color.filled())
    });
}

/// Where the legend box (`boxes`, width and height) goes in the plot box (`plot`): the place
/// on a 7 × 7 grid that covers the fewest data points, nearest to an edge among equals, as
/// matplotlib's "best" does.
fn legend_position(
    boxes: (f64, f64),
    plot: (f64, f64),
    points: &[(f64, f64)],
) -> SeriesLabelPosition {
    const STEPS: usize = 7;
    let (w, h) = boxes;
    let (room_x, room_y) = ((plot.0 - w - 10.0).max(0.0), (plot.1 - h - 10.0).max(0.0));
    let covered = |x0: f64, y0: f64| {
        points
            .iter()
            .filter(|(x, y)| {
                (x0 - 8.0..=x0 + w + 8.0).contains(x) && (y0 - 8.0..=y0 + h + 8.0).contains(y)
            })
            .count()
    };
    let mut best = (usize::MAX, f64::INFINITY, (5.0, 5.0));
    for i in 0..STEPS {
        for j in 0..STEPS {
            let (fx, fy) = (i as f64 / (STEPS - 1) as f64, j as f64 / (STEPS - 1) as f64);
            let (x, y) = (5.0 + room_x * fx, 5.0 + room_y * fy);
            let edge = fx.min(1.0 - fx) * room_x + fy.min(1.0 - fy) * room_y;
            let n = covered(x, y);
            if (n, edge) < (best.0, best.1) {
                best = (n, edge, (x, y));
            }
        }
    }
    let (x, y) = best.2;
    SeriesLabelPosition::Coordinate(x.round() as i32, y.round() as i32)
}

impl Figure for Lines {
    fn size(&self) -> (u32, u32) {
        self.layout().size
    }

    /// One chart drawn layer by layer: the reference line, the series, the right axis, the
    /// legend, then the notes.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<Frame> {
        let l = self.layout();
        let s = &l.sizes;
        let (pw, ph) = PLOT;
        let w = l.size.0 as f64;
        let area = l
            .header
            .draw_with_chart_area(root, s, w, (l.left, l.top, l.right_w), PLOT)?;
        let xs = self.xs();
        let mut chart = build(
            &area,
            (l.left, l.top, l.right_w, x_label_area(s)),
            Axis::of_grid(l.x, &xs, max_ticks(pw, s)),
            Axis::new(l.y, max_ticks(ph, s)),
        )?;
        let frame = Frame::of(&chart, l.x, l.y);
        if let Some((v, label)) = &self.reference {
            draw_reference(&mut chart, &l, *v, label, GREY)?;
        }
        if let (Some((v, label)), Some(scale)) = (&self.right_reference, &l.right) {
            draw_reference(&mut chart, &l, to_left(&l, scale, *v), label, PINK)?;
        }
        let pixels = self.legend_avoids(&l);
        self.draw_lines(&mut chart, &l)?;
        if let (Some((label, _)), Some(scale)) = (&self.right, &l.right) {
            let mut dual = chart.set_secondary_coord(
                Axis::new(l.x, max_ticks(pw, s)),
                Axis::new(*scale, max_ticks(ph, s)),
            );
            dual.configure_secondary_axes()
                .label_style(font(s.tick, &PINK))
                .axis_desc_style(font(s.label, &PINK))
                .axis_style(frame_style(s, &PINK))
                .set_all_tick_mark_size(tick_len(s))
                .y_desc(label.as_str())
                .draw()
                .map_err(draw_err)?;
            finish(&mut dual, &l, &self.x_label, &self.y_label, &pixels)?;
        } else {
            finish(&mut chart, &l, &self.x_label, &self.y_label, &pixels)?;
        }
        let notes_top = l.top + ph + x_label_area(s) + s.note * 0.2;
        draw_notes(root, &l.notes, notes_top, s, w)?;
        Ok(frame)
    }
}

impl Lines {
    /// What the legend should not cover, in plot-box pixels: markers, error bar ends, the
    /// middle of each line segment and the reference line's label.
    fn legend_avoids(&self, l: &Layout) -> Vec<(f64, f64)> {
        let s = &l.sizes;
        let (pw, ph) = PLOT;
        let mut pixels: Vec<(f64, f64)> = Vec::new();
        if let Some((v, label)) = &self.reference {
            let y = (1.0 - l.y.frac(*v)) * ph;
            let w = text_width(label, s.note);
            pixels.extend((0..5).map(|k| (pw - w * k as f64 / 4.0, y)));
        }
        let mut project = |scale: &Scale, series: &Series| {
            let at = |x: f64, y: f64| {
                let y = if scale.log { y.max(scale.lo) } else { y };
                (l.x.frac(x) * pw, (1.0 - scale.frac(y)) * ph)
            };
            for (i, &(x, y, e)) in series.points.iter().enumerate() {
                pixels.push(at(x, y));
                if let Some(e) = e.filter(|e| e.is_finite()) {
                    let (lo, hi) = (at(x, y - e), at(x, y + e));
                    pixels.extend((0..=4).map(|k| (lo.0, lo.1 + (hi.1 - lo.1) * k as f64 / 4.0)));
                }
                if let Some(&(x1, y1, _)) = series.points.get(i + 1) {
                    let (a, b) = (at(x, y), at(x1, y1));
                    pixels.push(((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0));
                }
            }
        };
        if let (Some((_, r)), Some(scale)) = (&self.right, &l.right) {
            project(scale, r);
        }
        for series in &self.series {
            project(&l.y, series);
        }
        pixels
    }

    /// The right-hand series (first, under the others), every series with its error bars,
    /// and the right-hand series' legend entry (last).
    fn draw_lines<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut Chart<'a, DB>,
        l: &Layout,
    ) -> Result<()> {
        let s = &l.sizes;
        let legend = |i: usize| l.legend.get(i).map(|e| e.2.as_str());
        if let (Some((_, r)), Some(scale)) = (&self.right, &l.right) {
            // The right-hand series is drawn in the left axis's coordinates, at the same
            // height as on its own axis, so that every series goes through one drawing path.
            let to_left = |v: f64| to_left(l, scale, v);
            let points: Vec<_> = bar_ends(&r.points)
                .into_iter()
                .map(|(x, y, e)| (x, to_left(y), e.map(|(lo, hi)| (to_left(lo), to_left(hi)))))
                .collect();
            draw_series(chart, &points, &r.filled, &l.y, s, 0, PINK, true, None)?;
        }
        for (i, series) in self.series.iter().enumerate() {
            let color = SERIES[i % SERIES.len()];
            let points = bar_ends(&series.points);
            draw_series(
                chart,
                &points,
                &series.filled,
                &l.y,
                s,
                i,
                color,
                false,
                legend(i),
            )?;
        }
        if let (Some(_), Some((shape, color, text))) = (&self.right, l.legend.last()) {
            let anno = chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(draw_err)?;
            label(anno, text, s, *shape, *color);
        }
        Ok(())
    }
}

/// The height in the left axis's coordinates of value `v` of the right axis `scale` (on a
/// log axis, values ≤ 0 at its bottom edge).
fn to_left(l: &Layout, scale: &Scale, v: f64) -> f64 {
    let v = if scale.log { v.max(scale.lo) } else { v };
    l.y.at(scale.frac(v))
}

/// The dashed reference line at `v` across the plot in `colour`, its label at the right end.
fn draw_reference<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    l: &Layout,
    v: f64,
    label: &str,
    colour: RGBColor,
) -> Result<()> {
    let s = &l.sizes;
    let style = ShapeStyle::from(colour).stroke_width(s.line.div_ceil(2));
    let dash = (s.tick * 0.5).round() as i32;
    chart
        .draw_series(DashedLineSeries::new(
            [(l.x.lo, v), (l.x.hi, v)],
            dash,
            dash,
            style,
        ))
        .map_err(draw_err)?;
    let offset = (
        -(s.note * 0.4).round() as i32,
        -(s.note * 0.35).round() as i32,
    );
    let text = EmptyElement::at((l.x.hi, v))
        + Text::new(
            label.to_string(),
            offset,
            font(s.note, &colour).pos(Pos::new(HPos::Right, VPos::Bottom)),
        );
    chart.plotting_area().draw(&text).map_err(draw_err)?;
    Ok(())
}

/// Draws the mesh of the left and bottom axes and the legend, in the corner that covers the
/// fewest of the data points (`pixels`, in plot-box pixels).
fn finish<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    l: &Layout,
    x_label: &str,
    y_label: &str,
    pixels: &[(f64, f64)],
) -> Result<()> {
    let s = &l.sizes;
    draw_mesh(chart, s, Some(x_label), y_label, &INK)?;
    if l.legend.is_empty() {
        return Ok(());
    }
    let margin = (s.note * 0.5).round();
    let sym = legend_width(s) as f64 + s.marker * 1.2;
    let text_w = l
        .legend
        .iter()
        .map(|(_, _, t)| text_width(t, s.note))
        .fold(0.0, f64::max);
    let boxes = (
        text_w + sym + 2.0 * margin,
        l.legend.len() as f64 * s.note * 1.25 + 2.0 * margin,
    );
    chart
        .configure_series_labels()
        .position(legend_position(boxes, PLOT, pixels))
        .legend_area_size(sym.round() as i32)
        .margin(margin as i32)
        .label_font(font(s.note, &INK))
        .background_style(WHITE.mix(0.85))
        .border_style(GREY.mix(0.6))
        .draw()
        .map_err(draw_err)
}

/// "θ_err = 10⁻⁵" style label of a reference value.
pub(crate) fn reference_label(symbol: &str, v: f64) -> String {
    format!("{symbol} = {}", fmt_num(v, 3))
}
