//! Linear and logarithmic scales, their ticks (the one tick routine every axis and colour bar
//! uses), and the plotters coordinate and mesh that draw them.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::combinators::{IntoLogRange, LogCoord};
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::{
    ChartBuilder, ChartContext, DrawingArea, DrawingBackend, IntoFont, RGBColor, Rectangle,
    ShapeStyle, TextStyle,
};

use crate::error::Result;
use crate::error::draw_err;
use crate::style::{FONT, INK, Sizes, fmt_num, superscript, text_width};

/// A map from data values to [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Scale {
    /// Value at 0.
    pub(crate) lo: f64,
    /// Value at 1.
    pub(crate) hi: f64,
    /// Logarithmic (lo, hi > 0).
    pub(crate) log: bool,
}

/// A tick.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Tick {
    /// Where it is.
    pub(crate) value: f64,
    /// Its label; empty for the decades between labelled ones on a long log axis.
    pub(crate) label: String,
}

/// The smallest "nice" step (1, 2 or 5 × 10ⁿ) at least `raw`.
fn nice_step(raw: f64) -> f64 {
    let mag = 10f64.powf(raw.log10().floor());
    let n = raw / mag;
    let m = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .find(|m| *m >= n * (1.0 - 1e-9))
        .unwrap_or(10.0);
    m * mag
}

impl Scale {
    /// A linear scale over [lo, hi] exactly; an empty range is widened around its value, or
    /// to [0, 1] when it is 0 (a share or count that never left 0, not a signed value).
    pub(crate) fn linear(lo: f64, hi: f64) -> Scale {
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else if lo == 0.0 {
            (0.0, 1.0)
        } else {
            let pad = lo.abs() * 0.1;
            (lo - pad, lo + pad)
        };
        Scale { lo, hi, log: false }
    }

    /// A linear scale with `pad` of the span added on both sides, so that no data point sits
    /// on the frame.
    pub(crate) fn padded(lo: f64, hi: f64, pad: f64) -> Scale {
        let s = Scale::linear(lo, hi);
        let p = (s.hi - s.lo) * pad;
        Scale::linear(s.lo - p, s.hi + p)
    }

    /// A logarithmic scale widened to whole decades around [lo, hi] (both > 0).
    pub(crate) fn log_decades(lo: f64, hi: f64) -> Scale {
        let a = lo.log10().floor();
        let mut b = hi.log10().ceil();
        if b <= a {
            b = a + 1.0;
        }
        Scale {
            lo: 10f64.powf(a),
            hi: 10f64.powf(b),
            log: true,
        }
    }

    /// Where `v` falls, 0 at lo and 1 at hi (not clamped).
    pub(crate) fn frac(&self, v: f64) -> f64 {
        if self.log {
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    /// The value at fraction `t` of the range, the inverse of [`Scale::frac`].
    pub(crate) fn at(&self, t: f64) -> f64 {
        if self.log {
            self.lo * (self.hi / self.lo).powf(t)
        } else {
            self.lo + (self.hi - self.lo) * t
        }
    }

    /// Ticks inside the range, at most about `max` of them labelled: round numbers on a linear
    /// scale; on a log scale every decade, labelled all or every 2nd, 3rd, 5th, …, and over
    /// three decades or fewer also 2 and 5 times each decade (see [`Scale::short_log_ticks`]).
    pub(crate) fn ticks(&self, max: usize) -> Vec<Tick> {
        let max = max.max(2);
        if self.log {
            let a = (self.lo.log10() - 1e-9).ceil() as i32;
            let b = (self.hi.log10() + 1e-9).floor() as i32;
            if b - a <= 3 {
                return self.short_log_ticks(a, b, max);
            }
            let count = (b - a + 1).max(1) as usize;
            let stride = [1, 2, 3, 5, 10, 20, 50]
                .into_iter()
                .find(|s| count.div_ceil(*s) <= max)
                .unwrap_or(100);
            return (a..=b)
                .map(|d| Tick {
                    value: 10f64.powi(d),
                    label: if d.rem_euclid(stride as i32) == 0 {
                        format!("10{}", superscript(d))
                    } else {
                        String::new()
                    },
                })
                .collect();
        }
        let step = nice_step((self.hi - self.lo) / max as f64);
        let decimals = (-(step.log10() + 1e-9).floor()).max(0.0) as usize;
        let big = self.lo.abs().max(self.hi.abs()) >= 1e5;
        let first = (self.lo / step - 1e-9).ceil() as i64;
        let last = (self.hi / step + 1e-9).floor() as i64;
        (first..=last)
            .map(|i| {
                let v = i as f64 * step;
                let label = if big {
                    fmt_num(v, 3)
                } else if i == 0 {
                    "0".to_string()
                } else {
                    format!("{v:.decimals$}").replace('-', "−")
                };
                Tick { value: v, label }
            })
            .collect()
    }
}

impl Scale {
    /// Log ticks over decades `a..=b` (three or fewer): 1, 2 and 5 times each decade, so that a
    /// range such as C_a's 1–100 reads at 1, 2, 5, 10, 20, 50, 100. All are labelled when they
    /// are at most `max` + 2, else only the decades. Between 10⁻³ and 10⁴ labels are plain decimals.
    fn short_log_ticks(&self, a: i32, b: i32, max: usize) -> Vec<Tick> {
        let plain = 10f64.powi(a - 1) >= 1e-3 && 10f64.powi(b) <= 1e4;
        let mut ticks = Vec::new();
        for d in (a - 1)..=b {
            for m in [1.0, 2.0, 5.0] {
                let v = m * 10f64.powi(d);
                if v >= self.lo * (1.0 - 1e-9) && v <= self.hi * (1.0 + 1e-9) {
                    ticks.push((v, d, m == 1.0));
                }
            }
        }
        // Two more than `max`: the 1-2-5 labels are short, and on a colour bar (vertical) the
        // room they need is a line of text each.
        let all = ticks.len() <= max + 2;
        ticks
            .into_iter()
            .map(|(value, d, decade)| Tick {
                value,
                label: match (all || decade, plain) {
                    (false, _) => String::new(),
                    (true, true) => fmt_num(value, 1),
                    (true, false) if decade => format!("10{}", superscript(d)),
                    (true, false) => format!("{}·10{}", value / 10f64.powi(d), superscript(d)),
                },
            })
            .collect()
    }
}

/// The most values a grid axis may have for its ticks to be its values.
pub(crate) const FEW_VALUES: usize = 6;

/// Length of ticks in pixels.
pub(crate) fn tick_len(sizes: &Sizes) -> i32 {
    (sizes.tick * 0.4).round() as i32
}

/// Most labelled ticks on an axis `pixels` long.
pub(crate) fn max_ticks(pixels: f64, sizes: &Sizes) -> usize {
    ((pixels / (sizes.tick * 3.0)) as usize).clamp(4, 10)
}

/// One axis of a chart: a [`Scale`] drawn through plotters' linear or logarithmic coordinate,
/// with the ticks of [`Scale::ticks`] as the mesh's key points and labels.
///
/// plotters' own key points cannot be used: on a log axis they mix decades and in-between
/// values, and its labels are `Debug` numbers, not "10⁻⁹" or "0.5".
pub(crate) struct Axis {
    scale: Scale,
    ticks: Vec<Tick>,
    coord: Coord,
}

enum Coord {
    Linear(RangedCoordf64),
    Log(LogCoord<f64>),
}

impl Axis {
    /// The axis of `scale`, with about `max` labelled ticks.
    pub(crate) fn new(scale: Scale, max: usize) -> Axis {
        let Scale { lo, hi, log } = scale;
        let coord = if log {
            Coord::Log((lo..hi).log_scale().into())
        } else {
            Coord::Linear((lo..hi).into())
        };
        Axis {
            scale,
            ticks: scale.ticks(max),
            coord,
        }
    }

    /// The axis of a grid axis of `values` on `scale`: with few values (at most
    /// [`FEW_VALUES`]) the ticks are the grid values themselves, so that no tick reads as a
    /// value the grid does not have; otherwise about `max` round ones.
    pub(crate) fn of_grid(scale: Scale, values: &[f64], max: usize) -> Axis {
        let mut axis = Axis::new(scale, max);
        if !values.is_empty() && values.len() <= FEW_VALUES {
            axis.ticks = values
                .iter()
                .map(|&v| Tick {
                    value: v,
                    label: fmt_num(v, 3).replace('-', "−"),
                })
                .collect();
        }
        axis
    }

    /// Replaces the label of the tick at `value`, if there is one (the colour bar's "≤10⁻¹⁶").
    pub(crate) fn relabel(mut self, value: f64, label: &str) -> Axis {
        for t in &mut self.ticks {
            if (t.value - value).abs() <= value.abs() * 1e-9 {
                t.label = label.to_string();
            }
        }
        self
    }

    /// Width in pixels of the widest tick label at font size `size`.
    pub(crate) fn label_width(&self, size: f64) -> f64 {
        self.ticks
            .iter()
            .map(|t| text_width(&t.label, size))
            .fold(0.0, f64::max)
    }
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        match &self.coord {
            Coord::Linear(c) => c.map(value, limit),
            Coord::Log(c) => c.map(value, limit),
        }
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        // The mesh asks once for light points (grid lines only) and once for bold ones (ticks
        // and labels); figures draw no grid, so only the labelled ticks are key points.
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.iter().map(|t| t.value).collect()
        }
    }

    fn range(&self) -> Range<f64> {
        self.scale.lo..self.scale.hi
    }
}

impl ValueFormatter<f64> for Axis {
    fn format_ext(&self, value: &f64) -> String {
        self.ticks
            .iter()
            .find(|t| t.value == *value)
            .map_or_else(|| fmt_num(*value, 3), |t| t.label.clone())
    }
}

/// A chart over two [`Axis`].
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Axis, Axis>>;

/// Text of `size` pixels in `color`.
pub(crate) fn font(size: f64, color: &RGBColor) -> TextStyle<'static> {
    (FONT, size).into_font().color(color)
}

/// Line style of frames and ticks.
pub(crate) fn frame_style(sizes: &Sizes, color: &RGBColor) -> ShapeStyle {
    ShapeStyle {
        color: (*color).into(),
        filled: false,
        stroke_width: sizes.line.div_ceil(2).max(1),
    }
}

/// Pixels between an axis and its tick labels: plotters puts them two tick lengths away.
fn label_dist(sizes: &Sizes) -> f64 {
    2.0 * tick_len(sizes) as f64
}

/// Height of the area below a chart for its x tick labels and x label.
pub(crate) fn x_label_area(sizes: &Sizes) -> f64 {
    label_dist(sizes) + sizes.tick + 0.2 * sizes.label + sizes.label
}

/// Width of the area beside a chart for the tick labels of `axis` and its label.
pub(crate) fn y_label_area(axis: &Axis, sizes: &Sizes) -> f64 {
    label_dist(sizes) + axis.label_width(sizes.tick) + 0.5 * sizes.label + sizes.label
}

/// Builds a chart on `area` with the plotting box at `(left, top)`–`(right, bottom)` pixels
/// from its edges (the label areas around it).
pub(crate) fn build<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    (left, top, right, bottom): (f64, f64, f64, f64),
    x: Axis,
    y: Axis,
) -> Result<Chart<'a, DB>> {
    let mut b = ChartBuilder::on(area);
    b.margin_top(top.round() as i32)
        .x_label_area_size(bottom.round() as i32)
        .y_label_area_size(left.round() as i32);
    if right > 0.0 {
        b.right_y_label_area_size(right.round() as i32);
    }
    b.build_cartesian_2d(x, y).map_err(draw_err)
}

/// Draws the mesh of `chart` (ticks, tick labels, axis labels; no grid) in `color`, and the
/// box around the plot.
pub(crate) fn draw_mesh<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    sizes: &Sizes,
    x_label: Option<&str>,
    y_label: &str,
    color: &RGBColor,
) -> Result<()> {
    let mut mesh = chart.configure_mesh();
    mesh.disable_mesh()
        .label_style(font(sizes.tick, color))
        .axis_desc_style(font(sizes.label, color))
        .axis_style(frame_style(sizes, color))
        .set_all_tick_mark_size(tick_len(sizes))
        .y_desc(y_label);
    match x_label {
        Some(l) => mesh.x_desc(l),
        None => mesh.disable_x_axis(),
    };
    mesh.draw().map_err(draw_err)?;
    // plotters' mesh draws an axis line only where its labels are; the box closes the frame.
    let area = chart.plotting_area().strip_coord_spec();
    let (w, h) = area.dim_in_pixel();
    area.draw(&Rectangle::new(
        [(0, 0), (w as i32 - 1, h as i32 - 1)],
        frame_style(sizes, &INK),
    ))
    .map_err(draw_err)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(ticks: &[Tick]) -> Vec<&str> {
        ticks
            .iter()
            .map(|t| t.label.as_str())
            .filter(|l| !l.is_empty())
            .collect()
    }

    #[test]
    fn an_empty_range_widens_around_its_value_and_zero_upwards() {
        let z = Scale::linear(0.0, 0.0);
        assert_eq!((z.lo, z.hi), (0.0, 1.0));
        let c = Scale::linear(2.0, 2.0);
        assert!((c.lo - 1.8).abs() < 1e-12 && (c.hi - 2.2).abs() < 1e-12);
        let n = Scale::linear(-3.0, -3.0);
        assert!(n.lo < -3.0 && n.hi > -3.0);
    }

    #[test]
    fn linear_ticks_are_round_numbers_inside_the_range() {
        let s = Scale::linear(0.5, 6.0);
        assert_eq!(labels(&s.ticks(6)), ["1", "2", "3", "4", "5", "6"]);
        let s = Scale::linear(0.0, 1.8);
        assert_eq!(labels(&s.ticks(5)), ["0", "0.5", "1.0", "1.5"]);
        let s = Scale::linear(-0.02, 0.03);
        assert_eq!(
            labels(&s.ticks(5)),
            ["−0.02", "−0.01", "0", "0.01", "0.02", "0.03"]
        );
    }

    #[test]
    fn log_ticks_label_decades_and_thin_out_over_many() {
        let s = Scale::log_decades(3e-16, 0.4);
        assert_eq!((s.lo, s.hi), (1e-16, 1.0));
        let l = s.ticks(6);
        assert_eq!(
            labels(&l),
            ["10⁻¹⁵", "10⁻¹²", "10⁻⁹", "10⁻⁶", "10⁻³", "10⁰"]
        );
        assert_eq!(l.len(), 17, "a tick at every decade, every third labelled");
        // Three decades or fewer: 1, 2 and 5 times each, in plain decimals, all labelled
        // when they fit, else the decades only.
        let s = Scale::log_decades(0.02, 0.5);
        let t = s.ticks(5);
        assert_eq!(
            labels(&t),
            ["0.01", "0.02", "0.05", "0.1", "0.2", "0.5", "1"]
        );
        let t = s.ticks(4);
        assert_eq!(labels(&t), ["0.01", "0.1", "1"]);
        assert_eq!(t.len(), 7, "the 2s and 5s are still ticked, unlabelled");
        let c = Scale::log_decades(1.0, 100.0).ticks(10);
        assert_eq!(labels(&c), ["1", "2", "5", "10", "20", "50", "100"]);
        assert!((s.frac(0.1) - 0.5).abs() < 1e-12);
        assert!((s.at(0.5) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn padding_widens_both_sides_and_empty_ranges() {
        let s = Scale::padded(0.0, 10.0, 0.05);
        assert_eq!((s.lo, s.hi), (-0.5, 10.5));
        let s = Scale::padded(3.0, 3.0, 0.05);
        assert!(s.lo < 3.0 && s.hi > 3.0);
    }

    /// The chart's axis maps the ends of its scale to the ends of the pixel range, on both
    /// kinds of scale, and labels its key points with the tick labels.
    #[test]
    fn the_plotters_axis_maps_and_labels_like_the_scale() {
        // Four decades: a tick per decade (three or fewer also get 2 and 5 times each).
        let log = Axis::new(Scale::log_decades(1e-4, 1.0), 6);
        assert_eq!(log.map(&1e-4, (0, 400)), 0);
        assert_eq!(log.map(&1e-2, (0, 400)), 200);
        assert_eq!(log.map(&1.0, (0, 400)), 400);
        let keys = log.key_points(plotters::coord::ranged1d::BoldPoints(6));
        assert_eq!(keys.len(), 5);
        assert_eq!(log.format_ext(&keys[1]), "10⁻³");
        let short = Axis::new(Scale::log_decades(1.0, 100.0), 8);
        let keys = short.key_points(plotters::coord::ranged1d::BoldPoints(8));
        assert_eq!(keys.len(), 7);
        assert_eq!(short.format_ext(&keys[1]), "2");
        let lin = Axis::new(Scale::linear(0.0, 2.0), 5).relabel(0.0, "≤0");
        assert_eq!(lin.map(&1.0, (0, 100)), 50);
        assert_eq!(lin.format_ext(&0.0), "≤0");
    }
}
