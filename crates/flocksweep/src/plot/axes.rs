//! Linear and logarithmic scales with their ticks, plot frames, colour bars, legends and
//! markers, drawn on a [`Canvas`] in pixels.

use plotters::prelude::{Color, DrawingBackend, RGBColor};

use crate::plot::canvas::{CAP, Canvas, HAlign, VAlign};
use crate::plot::style::{INK, Sizes, fmt_num, superscript, text_width};

/// A map from data values to [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    /// Value at 0.
    pub lo: f64,
    /// Value at 1.
    pub hi: f64,
    /// Logarithmic (lo, hi > 0).
    pub log: bool,
}

/// A tick: labelled (major) or not (minor).
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// Where it is.
    pub value: f64,
    /// Its label; None for a minor tick.
    pub label: Option<String>,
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
    /// A linear scale over [lo, hi] exactly; an empty range is widened around its value.
    pub fn linear(lo: f64, hi: f64) -> Scale {
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            let pad = if lo == 0.0 { 0.5 } else { lo.abs() * 0.1 };
            (lo - pad, lo + pad)
        };
        Scale { lo, hi, log: false }
    }

    /// A linear scale with `pad` of the span added on both sides, so that no data point sits
    /// on the frame.
    pub fn padded(lo: f64, hi: f64, pad: f64) -> Scale {
        let s = Scale::linear(lo, hi);
        let p = (s.hi - s.lo) * pad;
        Scale::linear(s.lo - p, s.hi + p)
    }

    /// A logarithmic scale widened to whole decades around [lo, hi] (both > 0).
    pub fn log_decades(lo: f64, hi: f64) -> Scale {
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
    pub fn frac(&self, v: f64) -> f64 {
        if self.log {
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    /// Ticks inside the range, at most about `max` of them labelled.
    pub fn ticks(&self, max: usize) -> Vec<Tick> {
        let max = max.max(2);
        if self.log {
            return self.log_ticks(max);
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
                Tick {
                    value: v,
                    label: Some(label),
                }
            })
            .collect()
    }

    fn log_ticks(&self, max: usize) -> Vec<Tick> {
        let a = (self.lo.log10() - 1e-9).ceil() as i32;
        let b = (self.hi.log10() + 1e-9).floor() as i32;
        let count = (b - a + 1).max(1) as usize;
        let stride = [1, 2, 3, 5, 10, 20, 50]
            .into_iter()
            .find(|s| count.div_ceil(*s) <= max)
            .unwrap_or(100);
        let mut ticks = Vec::new();
        for d in a..=b {
            let labelled = d.rem_euclid(stride as i32) == 0;
            ticks.push(Tick {
                value: 10f64.powi(d),
                label: labelled.then(|| format!("10{}", superscript(d))),
            });
            if stride == 1 && count <= 6 && d < b {
                for m in 2..10 {
                    ticks.push(Tick {
                        value: m as f64 * 10f64.powi(d),
                        label: None,
                    });
                }
            }
        }
        ticks
    }
}

/// The widest tick label of a scale, in pixels.
pub fn tick_width(scale: &Scale, max: usize, size: f64) -> f64 {
    scale
        .ticks(max)
        .iter()
        .filter_map(|t| t.label.as_deref())
        .map(|l| text_width(l, size))
        .fold(0.0, f64::max)
}

/// A plot frame: a pixel box with an x and a y scale.
#[derive(Debug, Clone, Copy)]
pub struct Frame {
    /// Left edge (pixels).
    pub x0: f64,
    /// Top edge.
    pub y0: f64,
    /// Right edge.
    pub x1: f64,
    /// Bottom edge.
    pub y1: f64,
    /// Horizontal scale.
    pub x: Scale,
    /// Vertical scale (up).
    pub y: Scale,
}

impl Frame {
    /// Pixel position of a data point.
    pub fn px(&self, x: f64, y: f64) -> (f64, f64) {
        (self.px_x(x), self.px_y(y))
    }

    /// Pixel column of `x`.
    pub fn px_x(&self, x: f64) -> f64 {
        self.x0 + self.x.frac(x) * (self.x1 - self.x0)
    }

    /// Pixel row of `y`.
    pub fn px_y(&self, y: f64) -> f64 {
        self.y1 - self.y.frac(y) * (self.y1 - self.y0)
    }
}

/// Length of major ticks in pixels; minor ticks are half as long.
pub fn tick_len(sizes: &Sizes) -> f64 {
    (sizes.tick * 0.4).round()
}

/// Most labelled ticks on an axis `pixels` long.
pub fn max_ticks(pixels: f64, sizes: &Sizes) -> usize {
    ((pixels / (sizes.tick * 3.0)) as usize).clamp(4, 10)
}

/// Draws the frame box, ticks, tick labels and axis labels of `f`.
pub fn draw_frame<DB: DrawingBackend>(
    c: &Canvas<DB>,
    f: &Frame,
    sizes: &Sizes,
    x_label: &str,
    y_label: &str,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let len = tick_len(sizes);
    let width = sizes.line.div_ceil(2).max(1);
    let x_max = max_ticks(f.x1 - f.x0, sizes);
    for t in f.x.ticks(x_max) {
        let x = f.px_x(t.value);
        let l = if t.label.is_some() { len } else { len / 2.0 };
        c.line(&[(x, f.y1), (x, f.y1 + l)], &INK, width)?;
        if let Some(label) = &t.label {
            c.text(
                label,
                (x, f.y1 + len + 0.5 * sizes.tick),
                sizes.tick,
                HAlign::Center,
                VAlign::Top,
                &INK,
            )?;
        }
    }
    let y_max = max_ticks(f.y1 - f.y0, sizes);
    for t in f.y.ticks(y_max) {
        let y = f.px_y(t.value);
        let l = if t.label.is_some() { len } else { len / 2.0 };
        c.line(&[(f.x0 - l, y), (f.x0, y)], &INK, width)?;
        if let Some(label) = &t.label {
            c.text(
                label,
                (f.x0 - len - 0.35 * sizes.tick, y),
                sizes.tick,
                HAlign::Right,
                VAlign::Middle,
                &INK,
            )?;
        }
    }
    c.outline((f.x0, f.y0), (f.x1, f.y1), &INK, width)?;
    c.text(
        x_label,
        ((f.x0 + f.x1) / 2.0, x_label_top(f, sizes)),
        sizes.label,
        HAlign::Center,
        VAlign::Top,
        &INK,
    )?;
    let tw = tick_width(&f.y, y_max, sizes.tick);
    c.vtext(
        y_label,
        (
            f.x0 - len - 0.35 * sizes.tick - tw - 0.5 * sizes.label - CAP * sizes.label,
            (f.y0 + f.y1) / 2.0,
        ),
        sizes.label,
        &INK,
    )?;
    Ok(())
}

/// Top of the x-axis label of a frame.
pub fn x_label_top(f: &Frame, sizes: &Sizes) -> f64 {
    f.y1 + tick_len(sizes) + sizes.tick * (0.5 + CAP + 0.7)
}

/// Pixels needed below a frame for its x tick labels and x label.
pub fn bottom_margin(sizes: &Sizes) -> f64 {
    tick_len(sizes) + sizes.tick * (0.5 + CAP + 0.7) + sizes.label * (CAP + 0.5)
}

/// Pixels needed left of a frame for the y tick labels of `scale` and the y label.
pub fn left_margin(scale: &Scale, pixels: f64, sizes: &Sizes) -> f64 {
    tick_len(sizes)
        + 0.35 * sizes.tick
        + tick_width(scale, max_ticks(pixels, sizes), sizes.tick)
        + sizes.label * (0.5 + CAP + 0.35)
}

/// Pixels needed right of a frame for a right-hand axis of `scale`.
pub fn right_axis_margin(scale: &Scale, pixels: f64, sizes: &Sizes) -> f64 {
    left_margin(scale, pixels, sizes)
}

/// Draws a second y axis on the right of `f`, with scale `scale`, in `color`.
pub fn draw_right_axis<DB: DrawingBackend>(
    c: &Canvas<DB>,
    f: &Frame,
    scale: &Scale,
    sizes: &Sizes,
    label: &str,
    color: &RGBColor,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let len = tick_len(sizes);
    let width = sizes.line.div_ceil(2).max(1);
    let fr = Frame { y: *scale, ..*f };
    let max = max_ticks(f.y1 - f.y0, sizes);
    for t in scale.ticks(max) {
        let y = fr.px_y(t.value);
        let l = if t.label.is_some() { len } else { len / 2.0 };
        c.line(&[(f.x1, y), (f.x1 + l, y)], color, width)?;
        if let Some(label) = &t.label {
            c.text(
                label,
                (f.x1 + len + 0.35 * sizes.tick, y),
                sizes.tick,
                HAlign::Left,
                VAlign::Middle,
                color,
            )?;
        }
    }
    let tw = tick_width(scale, max, sizes.tick);
    c.vtext(
        label,
        (
            f.x1 + len + 0.35 * sizes.tick + tw + 0.5 * sizes.label,
            (f.y0 + f.y1) / 2.0,
        ),
        sizes.label,
        color,
    )
}

/// A vertical colour bar in the box (x0, y0)–(x1, y1), its ticks and label on the right.
#[allow(clippy::too_many_arguments)]
pub fn draw_colour_bar<DB: DrawingBackend>(
    c: &Canvas<DB>,
    (x0, y0): (f64, f64),
    (x1, y1): (f64, f64),
    scale: &Scale,
    colour: impl Fn(f64) -> RGBColor,
    sizes: &Sizes,
    label: &str,
    bottom_label: Option<&str>,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let rows = (y1 - y0).round().max(1.0) as usize;
    for i in 0..rows {
        let t = (i as f64 + 0.5) / rows as f64;
        let y = y1 - i as f64;
        c.rect((x0, y - 1.0), (x1, y), &colour(t))?;
    }
    let f = Frame {
        x0,
        y0,
        x1,
        y1,
        x: *scale,
        y: *scale,
    };
    let len = tick_len(sizes);
    let width = sizes.line.div_ceil(2).max(1);
    let max = max_ticks(y1 - y0, sizes);
    let mut widest: f64 = 0.0;
    for t in scale.ticks(max) {
        let y = f.px_y(t.value);
        let l = if t.label.is_some() { len } else { len / 2.0 };
        c.line(&[(x1, y), (x1 + l, y)], &INK, width)?;
        let label = match (&t.label, bottom_label) {
            (Some(_), Some(b)) if (t.value - scale.lo).abs() <= scale.lo.abs() * 1e-9 => {
                Some(b.to_string())
            }
            (l, _) => l.clone(),
        };
        if let Some(label) = label {
            widest = widest.max(text_width(&label, sizes.tick));
            c.text(
                &label,
                (x1 + len + 0.35 * sizes.tick, y),
                sizes.tick,
                HAlign::Left,
                VAlign::Middle,
                &INK,
            )?;
        }
    }
    c.outline((x0, y0), (x1, y1), &INK, width)?;
    c.vtext(
        label,
        (
            x1 + len + 0.35 * sizes.tick + widest + 0.5 * sizes.label,
            (y0 + y1) / 2.0,
        ),
        sizes.label,
        &INK,
    )
}

/// Pixels a colour bar of `width` needs with its ticks and label.
pub fn colour_bar_margin(scale: &Scale, pixels: f64, sizes: &Sizes, bottom_label: &str) -> f64 {
    let w = tick_width(scale, max_ticks(pixels, sizes), sizes.tick)
        .max(text_width(bottom_label, sizes.tick));
    tick_len(sizes) + 0.35 * sizes.tick + w + sizes.label * (0.5 + CAP + 0.35)
}

/// Marker shapes, in the order series use them: circle, diamond, triangle, square, inverted
/// triangle.
pub const MARKERS: usize = 5;

/// Draws marker `shape` (mod [`MARKERS`]) of radius `r` at `p`.
pub fn marker<DB: DrawingBackend>(
    c: &Canvas<DB>,
    shape: usize,
    p: (f64, f64),
    r: f64,
    color: &impl Color,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let (x, y) = p;
    match shape % MARKERS {
        0 => c.circle(p, r, color, true),
        1 => {
            let d = r * 1.3;
            c.polygon(&[(x, y - d), (x + d, y), (x, y + d), (x - d, y)], color)
        }
        2 => {
            let d = r * 1.35;
            c.polygon(
                &[
                    (x, y - d),
                    (x + d * 0.87, y + d * 0.5),
                    (x - d * 0.87, y + d * 0.5),
                ],
                color,
            )
        }
        3 => {
            let d = r * 0.9;
            c.rect((x - d, y - d), (x + d, y + d), color)
        }
        _ => {
            let d = r * 1.35;
            c.polygon(
                &[
                    (x, y + d),
                    (x + d * 0.87, y - d * 0.5),
                    (x - d * 0.87, y - d * 0.5),
                ],
                color,
            )
        }
    }
}

/// One legend entry: marker shape, colour, text.
#[derive(Debug, Clone)]
pub struct LegendItem {
    /// Marker shape (see [`marker`]).
    pub shape: usize,
    /// Colour.
    pub color: RGBColor,
    /// Text.
    pub text: String,
}

/// Width of one legend entry's symbol (line and marker) and the gap after it.
fn legend_symbol(sizes: &Sizes) -> (f64, f64) {
    (sizes.marker * 3.4, sizes.marker * 1.2)
}

/// Width of a legend row.
pub fn legend_width(items: &[LegendItem], sizes: &Sizes) -> f64 {
    let (sym, gap) = legend_symbol(sizes);
    items
        .iter()
        .map(|i| sym + gap + text_width(&i.text, sizes.note) + sizes.note * 1.5)
        .sum::<f64>()
        - sizes.note * 1.5
}

/// Draws a legend as one row centred on `x`, its text middle at `y`.
pub fn draw_legend_row<DB: DrawingBackend>(
    c: &Canvas<DB>,
    (x, y): (f64, f64),
    items: &[LegendItem],
    sizes: &Sizes,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let (sym, gap) = legend_symbol(sizes);
    let mut at = x - legend_width(items, sizes) / 2.0;
    for item in items {
        c.line(
            &[(at, y), (at + sym, y)],
            &item.color.mix(0.7),
            sizes.line.div_ceil(2),
        )?;
        marker(
            c,
            item.shape,
            (at + sym / 2.0, y),
            sizes.marker,
            &item.color,
        )?;
        at += sym + gap;
        c.text(
            &item.text,
            (at, y),
            sizes.note,
            HAlign::Left,
            VAlign::Middle,
            &INK,
        )?;
        at += text_width(&item.text, sizes.note) + sizes.note * 1.5;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(ticks: &[Tick]) -> Vec<&str> {
        ticks.iter().filter_map(|t| t.label.as_deref()).collect()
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
        let s = Scale::log_decades(0.02, 0.5);
        let t = s.ticks(6);
        assert_eq!(labels(&t), ["10⁻²", "10⁻¹", "10⁰"]);
        assert_eq!(t.len(), 3 + 2 * 8, "minor ticks at 2..9 per decade");
        assert!((s.frac(0.1) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn padding_widens_both_sides_and_empty_ranges() {
        let s = Scale::padded(0.0, 10.0, 0.05);
        assert_eq!((s.lo, s.hi), (-0.5, 10.5));
        let s = Scale::padded(3.0, 3.0, 0.05);
        assert!(s.lo < 3.0 && s.hi > 3.0);
    }
}
