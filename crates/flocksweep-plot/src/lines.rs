//! Line plots of one observable against one grid axis, a line per value of a series
//! parameter, with error bars and an optional right-hand axis (paper Figs. 4, 8 and the
//! spread figure), dashed reference lines (θ_T, `--hline`, `--vline`) and a dashed prediction
//! per series (`--theory`).

use plotters::coord::Shift;
use plotters::element::{EmptyElement, PathElement, Polygon};
use plotters::prelude::{
    Color, DashedLineSeries, DrawingArea, DrawingBackend, ErrorBar, LineSeries, PointSeries,
    RGBColor, Rectangle, ShapeStyle, WHITE,
};
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::axes::{
    Axis, Chart, Scale, build, draw_mesh, font, frame_style, max_ticks, tick_len, x_label_area,
    y_label_area,
};
use crate::error::Result;
use crate::error::draw_err;
use crate::header::{Header, draw_notes, notes_height, pad, wrap_notes};
use crate::heatmap::is_geometric;
use crate::legend::{Place, Rect, around};
use crate::reflines::{RefLine, draw_hline, draw_label, draw_vline, hline_labels, vline_labels};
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
    /// Dashed grey horizontal lines on the left axis (`--hline`), with their labels.
    pub(crate) hlines: Vec<(f64, String)>,
    /// Dashed grey vertical lines (`--vline`), with their labels.
    pub(crate) vlines: Vec<(f64, String)>,
    /// A prediction drawn dashed over the series (`--theory`).
    pub(crate) prediction: Option<Prediction>,
    /// Lines of notes under the figure.
    pub(crate) notes: Vec<String>,
}

/// A prediction per series, each a dashed line in its series' colour, with one legend entry
/// for all.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Prediction {
    /// Legend text ("OU estimate (dashed)").
    pub(crate) label: String,
    /// The lines: the index of the series whose colour each takes, and its points, ascending
    /// in x.
    pub(crate) lines: Vec<(usize, Vec<(f64, f64)>)>,
}

/// What a legend entry shows before its text.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Symbol {
    /// A short line through marker `shape`.
    Marker(usize),
    /// A short dashed line.
    Dashed,
}

/// One entry of the legend.
#[derive(Debug, Clone, PartialEq)]
struct Entry {
    symbol: Symbol,
    color: RGBColor,
    text: String,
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
    /// Legend entries: the series, then the right-hand one, then the prediction's.
    legend: Vec<Entry>,
    /// Where the legend box goes (None: no legend).
    legend_place: Option<Place>,
    /// Horizontal reference lines (on the left axis's values) and vertical ones.
    hrefs: Vec<RefLine>,
    vrefs: Vec<RefLine>,
    /// Their labels' boxes in plot-box pixels: the horizontal ones', then the vertical ones'.
    ref_labels: Vec<Rect>,
    notes: Vec<String>,
}

/// A y scale for points with error bars; on a log scale, values ≤ 0 are left out of the
/// range (and drawn at its bottom) and the count is returned.
fn y_scale(series: &[&Series], log: bool, extra: &[f64]) -> (Scale, usize) {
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
    for &v in extra
        .iter()
        .filter(|v| v.is_finite() && (!log || **v > 0.0))
    {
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

/// The x scale of the grid values of `series`: logarithmic where they are geometric, widened
/// to take in `extra` values (vertical lines; on a log scale those > 0).
fn x_scale(series: &[&Series], extra: &[f64]) -> Scale {
    let mut xs: Vec<f64> = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    if xs.is_empty() {
        return Scale::linear(0.0, 1.0);
    }
    let log = is_geometric(&xs);
    let (mut lo, mut hi) = (xs[0], xs[xs.len() - 1]);
    for &v in extra
        .iter()
        .filter(|v| v.is_finite() && (!log || **v > 0.0))
    {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if log {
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

    /// Whether the x axis and the left axis are logarithmic, as the figure will draw them.
    pub(crate) fn log_axes(&self) -> (bool, bool) {
        let all: Vec<&Series> = self
            .series
            .iter()
            .chain(self.right.iter().map(|r| &r.1))
            .collect();
        (x_scale(&all, &[]).log, self.log)
    }

    /// The x, left and right scales, each widened to what is drawn on it, with a note for
    /// each count of values ≤ 0 drawn on the bottom edge of a log axis.
    fn scales(&self, notes: &mut Vec<String>) -> (Scale, Scale, Option<Scale>) {
        let all: Vec<&Series> = self.series.iter().collect();
        let mut with_right = all.clone();
        if let Some((_, r)) = &self.right {
            with_right.push(r);
        }
        let vs: Vec<f64> = self.vlines.iter().map(|v| v.0).collect();
        let x = x_scale(&with_right, &vs);
        let mut extra: Vec<f64> = self.reference.iter().map(|r| r.0).collect();
        extra.extend(self.hlines.iter().map(|h| h.0));
        if let Some(p) = &self.prediction {
            extra.extend(p.lines.iter().flat_map(|l| l.1.iter().map(|q| q.1)));
        }
        let (y, clamped) = y_scale(&all, self.log, &extra);
        if clamped > 0 {
            notes.push(format!(
                "{clamped} point{} with value 0 drawn on the bottom axis (log scale)",
                if clamped == 1 { "" } else { "s" }
            ));
        }
        let right = self.right.as_ref().map(|(_, r)| {
            let extra: Vec<f64> = self.right_reference.iter().map(|r| r.0).collect();
            let (scale, clamped) = y_scale(&[r], self.right_log, &extra);
            if clamped > 0 {
                notes.push(format!(
                    "{clamped} right-axis value{} of 0 drawn on its bottom edge (log scale)",
                    if clamped == 1 { "" } else { "s" }
                ));
            }
            scale
        });
        (x, y, right)
    }

    /// The legend's entries: every series (where there are several, a right-hand series or a
    /// prediction to tell apart), the right-hand series, the prediction.
    fn legend_entries(&self) -> Vec<Entry> {
        let mut legend = Vec::new();
        if self.series.len() > 1 || self.right.is_some() || self.prediction.is_some() {
            for (i, s) in self.series.iter().enumerate() {
                legend.push(Entry {
                    symbol: Symbol::Marker(i),
                    color: SERIES[i % SERIES.len()],
                    text: s.label.clone(),
                });
            }
        }
        if let Some((_, r)) = &self.right {
            legend.push(Entry {
                symbol: Symbol::Marker(0),
                color: PINK,
                text: format!("{} (right axis)", r.label),
            });
        }
        if let Some(p) = &self.prediction {
            legend.push(Entry {
                symbol: Symbol::Dashed,
                color: INK,
                text: p.label.clone(),
            });
        }
        legend
    }

    /// The reference lines (θ_T, the right axis's λ₂ = 0.1 at its left-axis height, the
    /// `--hline`s; the `--vline`s) and their labels' boxes, placed clear of `avoid` where they
    /// can be.
    fn references(
        &self,
        s: &Sizes,
        (x, y): (&Scale, &Scale),
        right: Option<&Scale>,
        avoid: &[Rect],
    ) -> (Vec<RefLine>, Vec<RefLine>, Vec<Rect>) {
        let (pw, ph) = PLOT;
        let line = |value: f64, label: &str, colour: RGBColor| RefLine {
            value,
            label: label.to_string(),
            colour,
        };
        let mut hrefs: Vec<RefLine> = self
            .reference
            .iter()
            .map(|(v, t)| line(*v, t, GREY))
            .collect();
        if let (Some((v, t)), Some(scale)) = (&self.right_reference, right) {
            hrefs.push(line(to_left(y, scale, *v), t, PINK));
        }
        hrefs.extend(self.hlines.iter().map(|(v, t)| line(*v, t, GREY)));
        let vrefs: Vec<RefLine> = self.vlines.iter().map(|(v, t)| line(*v, t, GREY)).collect();
        let at_y: Vec<(f64, &str)> = hrefs
            .iter()
            .map(|r| ((1.0 - y.frac(r.value)) * ph, r.label.as_str()))
            .collect();
        let mut labels = hline_labels(&at_y, s, (pw, ph), avoid);
        let at_x: Vec<(f64, &str)> = vrefs
            .iter()
            .map(|r| (x.frac(r.value) * pw, r.label.as_str()))
            .collect();
        labels.extend(vline_labels(&at_x, s, (pw, ph), (avoid, &labels)));
        (hrefs, vrefs, labels)
    }

    fn layout(&self) -> Layout {
        let sizes = Sizes::for_width(900);
        let mut notes = self.notes.clone();
        let (x, y, right) = self.scales(&mut notes);
        let lines = self.pixel_lines((&x, &y), right.as_ref());
        let mut drawn = self.drawn(&sizes, (&x, &y), right.as_ref(), &lines);
        let traced = [drawn.as_slice(), &trace(&lines, sizes.line as f64)].concat();
        let (hrefs, vrefs, ref_labels) = self.references(&sizes, (&x, &y), right.as_ref(), &traced);
        let legend = self.legend_entries();
        let legend_box = legend_size(&legend, &sizes);
        let legend_place = (!legend.is_empty()).then(|| {
            drawn.extend(&ref_labels);
            let behind = crossing((&hrefs, &vrefs), (&x, &y));
            crate::legend::place(legend_box, PLOT, &drawn, &behind)
        });
        let (pw, ph) = PLOT;
        let pad = pad(&sizes);
        let left = y_label_area(&Axis::new(y, max_ticks(ph, &sizes)), &sizes);
        let right_w = right.map_or(0.0, |r| {
            y_label_area(&Axis::new(r, max_ticks(ph, &sizes)), &sizes)
        });
        let outside = match legend_place {
            Some(Place::Outside) => legend_gap(&sizes) + legend_box.0,
            _ => 0.0,
        };
        let width = pad + left + pw + right_w.max(sizes.tick) + outside + pad;
        let header = Header::new(&self.title, &self.subtitle, &sizes, width);
        let notes = wrap_notes(&notes, &sizes, width);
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
            legend_place,
            hrefs,
            vrefs,
            ref_labels,
            notes,
        }
    }
}

/// Where the reference lines `hrefs` (horizontal) and `vrefs` (vertical) cross the plot box,
/// as thin rectangles in its pixels.
fn crossing((hrefs, vrefs): (&[RefLine], &[RefLine]), (x, y): (&Scale, &Scale)) -> Vec<Rect> {
    let (pw, ph) = PLOT;
    let across = hrefs.iter().map(|r| {
        let at = (1.0 - y.frac(r.value)) * ph;
        (0.0, at - 1.0, pw, at + 1.0)
    });
    let down = vrefs.iter().map(|r| {
        let at = x.frac(r.value) * pw;
        (at - 1.0, 0.0, at + 1.0, ph)
    });
    across.chain(down).collect()
}

/// Pixels between the plot box (or its right-hand axis's labels) and a legend outside it.
fn legend_gap(sizes: &Sizes) -> f64 {
    sizes.note
}

/// Margin inside the legend box.
fn legend_margin(sizes: &Sizes) -> f64 {
    (sizes.note * 0.5).round()
}

/// Width of the legend's symbol column.
fn legend_symbol(sizes: &Sizes) -> f64 {
    legend_width(sizes) as f64 + sizes.marker * 1.2
}

/// The legend box's width and height: the widest text, the symbol column and the margins; a
/// line of 1.25 font sizes per entry.
fn legend_size(legend: &[Entry], s: &Sizes) -> (f64, f64) {
    let margin = legend_margin(s);
    let text_w = legend
        .iter()
        .map(|e| text_width(&e.text, s.note))
        .fold(0.0, f64::max);
    (
        text_w + legend_symbol(s) + 2.0 * margin,
        legend.len() as f64 * s.note * 1.25 + 2.0 * margin,
    )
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
/// whose y axis is `scale`. Points are (x, y, the error bar's ends); a point `filled` (a
/// refined line's, not computed) gets neither bar nor marker, only the line.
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
    chart
        .draw_series(PointSeries::of_element(marked, 0, color.filled(), &make))
        .map_err(draw_err)?;
    Ok(())
}

/// Draws the symbol of a legend entry with its left end at `(x, y)`: a short line through the
/// series' marker, or a short dashed line.
fn draw_symbol<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    entry: &Entry,
    sizes: &Sizes,
    (x, y): (i32, i32),
) -> Result<()> {
    let sym = legend_width(sizes);
    let line = ShapeStyle::from(entry.color.mix(0.7)).stroke_width(sizes.line.div_ceil(2));
    match entry.symbol {
        Symbol::Marker(shape) => {
            root.draw(&PathElement::new(vec![(x, y), (x + sym, y)], line))
                .map_err(draw_err)?;
            let outline: Vec<(i32, i32)> = marker_outline(shape, sizes.marker)
                .iter()
                .map(|&(u, v)| (x + sym / 2 + u, y + v))
                .collect();
            root.draw(&Polygon::new(outline, entry.color.filled()))
                .map_err(draw_err)
        }
        Symbol::Dashed => {
            // Three dashes, as the dashed lines are drawn.
            let dash = (sym / 5).max(1);
            for (a, b) in [(0, dash), (2 * dash, 3 * dash), (4 * dash, sym)] {
                root.draw(&PathElement::new(vec![(x + a, y), (x + b, y)], line))
                    .map_err(draw_err)?;
            }
            Ok(())
        }
    }
}

/// Draws the legend where the layout placed it: a box, and per entry its symbol and text. It
/// is drawn on the whole canvas `root`, since plotters clamps what a chart draws to the chart's
/// area and a legend outside the plot box lies beyond it; `frame` says where the plot box is.
fn draw_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    l: &Layout,
    frame: &Frame,
) -> Result<()> {
    let Some(place) = l.legend_place else {
        return Ok(());
    };
    let s = &l.sizes;
    let (w, h) = legend_size(&l.legend, s);
    let (px, py) = (frame.x_px.0 as f64, frame.y_px.0 as f64);
    let (x0, y0) = match place {
        Place::Inside(x, y) => (px + x, py + y),
        Place::Outside => (px + PLOT.0 + l.right_w.max(s.tick) + legend_gap(s), py),
    };
    let at = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    let corners = [at(x0, y0), at(x0 + w, y0 + h)];
    root.draw(&Rectangle::new(corners, WHITE.mix(0.85).filled()))
        .map_err(draw_err)?;
    root.draw(&Rectangle::new(corners, GREY.mix(0.6)))
        .map_err(draw_err)?;
    let margin = legend_margin(s);
    let text = font(s.note, &INK).pos(Pos::new(HPos::Left, VPos::Center));
    for (j, entry) in l.legend.iter().enumerate() {
        let y = y0 + margin + (j as f64 + 0.5) * s.note * 1.25;
        draw_symbol(root, entry, s, at(x0 + margin, y))?;
        root.draw_text(&entry.text, &text, at(x0 + margin + legend_symbol(s), y))
            .map_err(draw_err)?;
    }
    Ok(())
}

impl Figure for Lines {
    fn size(&self) -> (u32, u32) {
        self.layout().size
    }

    /// One chart drawn layer by layer: the reference lines, the predictions, the series, the
    /// right axis, the labels of the reference lines, the legend, then the notes.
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
        for line in &l.hrefs {
            draw_hline(&mut chart, line, &l.x, s)?;
        }
        for line in &l.vrefs {
            draw_vline(&mut chart, line, &l.y, s)?;
        }
        self.draw_prediction(&mut chart, &l)?;
        self.draw_lines(&mut chart, &l)?;
        for (line, at) in l.hrefs.iter().chain(&l.vrefs).zip(&l.ref_labels) {
            draw_label(&chart, *at, &line.label, line.colour, s)?;
        }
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
            finish(&mut dual, &l, &self.x_label, &self.y_label)?;
        } else {
            finish(&mut chart, &l, &self.x_label, &self.y_label)?;
        }
        draw_legend(root, &l, &frame)?;
        let notes_top = l.top + ph + x_label_area(s) + s.note * 0.2;
        draw_notes(root, &l.notes, notes_top, s, w)?;
        Ok(frame)
    }
}

impl Lines {
    /// Every line drawn, in plot-box pixels: each series', the right-hand series' (at its
    /// height on the right axis) and each prediction's, as their points are joined.
    fn pixel_lines(&self, (x, y): (&Scale, &Scale), right: Option<&Scale>) -> Vec<Vec<(f64, f64)>> {
        let mut lines: Vec<Vec<(f64, f64)>> = Vec::new();
        if let (Some((_, r)), Some(scale)) = (&self.right, right) {
            lines.push(
                r.points
                    .iter()
                    .map(|p| pixel((x, scale), p.0, p.1))
                    .collect(),
            );
        }
        for series in &self.series {
            lines.push(
                series
                    .points
                    .iter()
                    .map(|p| pixel((x, y), p.0, p.1))
                    .collect(),
            );
        }
        if let Some(p) = &self.prediction {
            for (_, points) in &p.lines {
                let shown = points.iter().filter(|q| !y.log || q.1 > 0.0);
                lines.push(shown.map(|q| pixel((x, y), q.0, q.1)).collect());
            }
        }
        lines
    }

    /// What the legend must not cover, in plot-box pixels: each point's marker (or, where it
    /// has none, its line vertex) and error bar, of every series and the right-hand one, and
    /// each vertex of the other `lines` (a prediction's).
    fn drawn(
        &self,
        s: &Sizes,
        (x, y): (&Scale, &Scale),
        right: Option<&Scale>,
        lines: &[Vec<(f64, f64)>],
    ) -> Vec<Rect> {
        let (marker, cap) = (s.marker * 1.4, s.marker * 0.7);
        let mut drawn: Vec<Rect> = Vec::new();
        let mut project = |scale: &Scale, series: &Series| {
            for &(px, py, e) in &series.points {
                drawn.push(around(pixel((x, scale), px, py), marker));
                if let Some(e) = e.filter(|e| e.is_finite() && *e > 0.0) {
                    let (lo, hi) = (pixel((x, scale), px, py - e), pixel((x, scale), px, py + e));
                    drawn.push((lo.0 - cap, lo.1, hi.0 + cap, hi.1));
                }
            }
        };
        if let (Some((_, r)), Some(scale)) = (&self.right, right) {
            project(scale, r);
        }
        for series in &self.series {
            project(y, series);
        }
        let data = self.series.len() + usize::from(self.right.is_some() && right.is_some());
        let vertices = lines.iter().skip(data).flatten();
        drawn.extend(vertices.map(|&p| around(p, s.line as f64)));
        drawn
    }

    /// The predictions: a dashed line per series, in its colour, under the series.
    fn draw_prediction<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut Chart<'a, DB>,
        l: &Layout,
    ) -> Result<()> {
        let Some(p) = &self.prediction else {
            return Ok(());
        };
        let s = &l.sizes;
        let dash = (s.tick * 0.3).round() as i32;
        for (i, points) in &p.lines {
            let color = SERIES[i % SERIES.len()];
            let style = ShapeStyle::from(color.mix(0.9)).stroke_width(s.line.div_ceil(2));
            let pts = points.iter().copied().filter(|q| !l.y.log || q.1 > 0.0);
            chart
                .draw_series(DashedLineSeries::new(pts, dash, dash, style))
                .map_err(draw_err)?;
        }
        Ok(())
    }

    /// The right-hand series (first, under the others), then every series with its error
    /// bars.
    fn draw_lines<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut Chart<'a, DB>,
        l: &Layout,
    ) -> Result<()> {
        let s = &l.sizes;
        if let (Some((_, r)), Some(scale)) = (&self.right, &l.right) {
            // The right-hand series is drawn in the left axis's coordinates, at the same
            // height as on its own axis, so that every series goes through one drawing path.
            let to_left = |v: f64| to_left(&l.y, scale, v);
            let points: Vec<_> = bar_ends(&r.points)
                .into_iter()
                .map(|(x, y, e)| (x, to_left(y), e.map(|(lo, hi)| (to_left(lo), to_left(hi)))))
                .collect();
            draw_series(chart, &points, &r.filled, &l.y, s, 0, PINK, true)?;
        }
        for (i, series) in self.series.iter().enumerate() {
            let color = SERIES[i % SERIES.len()];
            let points = bar_ends(&series.points);
            draw_series(chart, &points, &series.filled, &l.y, s, i, color, false)?;
        }
        Ok(())
    }
}

/// Where the point (`px`, `py`) of the axes `x` and `y` falls in the plot box, in pixels from
/// its top-left corner (on a log axis, values ≤ 0 at its bottom edge).
fn pixel((x, y): (&Scale, &Scale), px: f64, py: f64) -> (f64, f64) {
    let py = if y.log { py.max(y.lo) } else { py };
    let (pw, ph) = PLOT;
    (x.frac(px) * pw, (1.0 - y.frac(py)) * ph)
}

/// Squares of half-side `r` every few pixels along each of `lines`: where their segments run.
fn trace(lines: &[Vec<(f64, f64)>], r: f64) -> Vec<Rect> {
    let step = (2.0 * r).max(2.0);
    let mut out = Vec::new();
    for w in lines.iter().flat_map(|l| l.windows(2)) {
        let (a, b) = (w[0], w[1]);
        let n = ((b.0 - a.0).hypot(b.1 - a.1) / step)
            .ceil()
            .clamp(1.0, 10_000.0) as usize;
        out.extend((0..=n).map(|k| {
            let t = k as f64 / n as f64;
            around((a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t), r)
        }));
    }
    out
}

/// The height in the left axis's coordinates `y` of value `v` of the right axis `scale` (on a
/// log axis, values ≤ 0 at its bottom edge).
fn to_left(y: &Scale, scale: &Scale, v: f64) -> f64 {
    let v = if scale.log { v.max(scale.lo) } else { v };
    y.at(scale.frac(v))
}

/// Draws the mesh of the left and bottom axes.
fn finish<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    l: &Layout,
    x_label: &str,
    y_label: &str,
) -> Result<()> {
    draw_mesh(chart, &l.sizes, Some(x_label), y_label, &INK)
}

/// "θ_err = 10⁻⁵" style label of a reference value.
pub(crate) fn reference_label(symbol: &str, v: f64) -> String {
    format!("{symbol} = {}", fmt_num(v, 3))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A line plot of `series` (x, y points, no error bars) on linear axes.
    fn plot(series: &[Vec<(f64, f64)>]) -> Lines {
        Lines {
            title: "t".into(),
            subtitle: String::new(),
            x_label: "x".into(),
            y_label: "y".into(),
            log: false,
            series: series
                .iter()
                .enumerate()
                .map(|(i, points)| Series {
                    label: format!("series {i}"),
                    points: points.iter().map(|&(x, y)| (x, y, None)).collect(),
                    filled: Vec::new(),
                })
                .collect(),
            right: None,
            right_log: false,
            right_reference: None,
            reference: None,
            hlines: Vec::new(),
            vlines: Vec::new(),
            prediction: None,
            notes: Vec::new(),
        }
    }

    fn row(x0: f64, x1: f64, y: f64) -> Vec<(f64, f64)> {
        (0..=10)
            .map(|i| (x0 + (x1 - x0) * i as f64 / 10.0, y))
            .collect()
    }

    #[test]
    fn the_legend_keeps_off_the_points_or_goes_outside() {
        // Points along the bottom and filling the upper right: the legend goes upper left.
        let mut series = vec![row(0.0, 1.0, 0.0), row(0.6, 1.0, 1.0), row(0.6, 1.0, 0.9)];
        let fig = plot(&series);
        let l = fig.layout();
        assert_eq!(l.legend_place, Some(Place::Inside(5.0, 5.0)));
        let (w, h) = legend_size(&l.legend, &l.sizes);
        let boxed = (5.0, 5.0, 5.0 + w, 5.0 + h);
        let drawn = fig.drawn(&l.sizes, (&l.x, &l.y), None, &[]);
        assert!(
            drawn
                .iter()
                .all(|r| r.2 < boxed.0 || r.0 > boxed.2 || r.3 < boxed.1 || r.1 > boxed.3)
        );
        // Points in every corner: outside the plot box, the figure wider by the legend.
        let inside = l.size.0;
        series.push(row(0.0, 0.3, 1.0));
        let l = plot(&series).layout();
        assert_eq!(l.legend_place, Some(Place::Outside));
        assert!(
            l.size.0 as f64 >= inside as f64 + w,
            "{} vs {inside}",
            l.size.0
        );
        // One series and nothing else: no legend.
        assert_eq!(plot(&series[..1]).layout().legend_place, None);
    }
}
