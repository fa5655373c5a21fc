//! Dashed reference lines of line plots: horizontal ones (θ_T, λ₂ = 0.1 on the right axis,
//! `--hline`) labelled just above their right end, vertical ones (`--vline`) labelled near the
//! top of the plot box beside the line, each label moved clear of the labels placed before it.
//!
//! Label boxes are worked out in plot-box pixels before anything is drawn, so that the legend
//! can keep off them and the drawing puts each text exactly in its box.

use plotters::prelude::{Color, DrawingBackend, RGBColor, Rectangle, ShapeStyle, WHITE};
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::axes::{Chart, Scale, font};
use crate::error::{Result, draw_err};
use crate::legend::Rect;
use crate::style::{Sizes, text_width};

/// A dashed reference line and its label.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RefLine {
    /// Where it is, in data coordinates of the left axis (horizontal) or the x axis (vertical).
    pub(crate) value: f64,
    /// Its label.
    pub(crate) label: String,
    /// Line and label colour.
    pub(crate) colour: RGBColor,
}

/// Whether two rectangles overlap.
fn meet(r: Rect, p: Rect) -> bool {
    r.0 < p.2 && p.0 < r.2 && r.1 < p.3 && p.1 < r.3
}

/// The first of `placed` that `r` overlaps.
fn hits(r: Rect, placed: &[Rect]) -> Option<Rect> {
    placed.iter().copied().find(|p| meet(r, *p))
}

/// Of `candidates`, the first clear of `placed` that overlaps the fewest of `avoid`.
fn least_hidden(
    candidates: impl Iterator<Item = Rect>,
    avoid: &[Rect],
    placed: &[Rect],
) -> Option<Rect> {
    candidates
        .filter(|b| hits(*b, placed).is_none())
        .min_by_key(|b| avoid.iter().filter(|a| meet(*b, **a)).count())
}

/// Label boxes of horizontal lines at plot-box heights (pixels from the top) with their
/// texts, in a plot box `plot` (width, height). A label goes just above its line at the right end,
/// else just below it there, else above or below it further left (eighths of the box at a
/// time): of these places clear of the labels placed before, the first that overlaps the
/// fewest of `avoid` (what is drawn). Where every place overlaps a label, it goes above the
/// right end, moved left of the labels it would overlap.
pub(crate) fn hline_labels(
    lines: &[(f64, &str)],
    sizes: &Sizes,
    (plot_w, plot_h): (f64, f64),
    avoid: &[Rect],
) -> Vec<Rect> {
    let n = sizes.note;
    let mut placed: Vec<Rect> = Vec::new();
    for &(y, label) in lines {
        let w = text_width(label, n);
        let above = (y - 1.35 * n, y - 0.35 * n);
        let below = (y + 0.4 * n, y + 1.4 * n);
        let at = |right: f64, (top, bottom): (f64, f64)| (right - w, top, right, bottom);
        let rights = (0..8)
            .map(|j| plot_w - 0.4 * n - j as f64 * plot_w / 8.0)
            .take_while(|r| r - w >= 0.4 * n);
        let candidates = rights
            .flat_map(|r| [at(r, above), at(r, below)])
            .filter(|b| b.1 >= 2.0 && b.3 <= plot_h - 2.0);
        let clear = least_hidden(candidates, avoid, &placed);
        let fallback = || {
            let side = if above.0 < 2.0 { below } else { above };
            let mut b = at(plot_w - 0.4 * n, side);
            for _ in 0..=placed.len() {
                match hits(b, &placed) {
                    Some(other) => b = at(other.0 - 0.6 * n, side),
                    None => break,
                }
            }
            b
        };
        let b = clear.unwrap_or_else(fallback);
        placed.push(b);
    }
    placed
}

/// Label boxes of vertical lines at plot-box x pixels with their texts: near the top, right
/// of the line (left of it where the text would cross the right edge), else on its other
/// side, else a line lower (down to the middle of the box `plot_h` high): of these places
/// clear of `taken` and the labels placed before, the first that overlaps the fewest of
/// `avoid` (what is drawn). Where every place overlaps a label, it goes on its first side, a
/// line below each label it would overlap.
pub(crate) fn vline_labels(
    lines: &[(f64, &str)],
    sizes: &Sizes,
    (plot_w, plot_h): (f64, f64),
    (avoid, taken): (&[Rect], &[Rect]),
) -> Vec<Rect> {
    let n = sizes.note;
    let mut placed: Vec<Rect> = taken.to_vec();
    let mut out = Vec::new();
    for &(x, label) in lines {
        let (w, gap) = (text_width(label, n), 0.35 * n);
        let right = (x + gap, x + gap + w);
        let left = (x - gap - w, x - gap);
        let sides = if right.1 > plot_w - 4.0 {
            [left, right]
        } else {
            [right, left]
        };
        let at = |(l, r): (f64, f64), top: f64| (l, top, r, top + n);
        let tops = (0..)
            .map(|j| 0.4 * n + j as f64 * 1.25 * n)
            .take_while(|t| t + n < plot_h / 2.0);
        let candidates = tops
            .flat_map(|t| sides.map(|side| at(side, t)))
            .filter(|b| b.0 >= 0.0 && b.2 <= plot_w);
        let clear = least_hidden(candidates, avoid, &placed);
        let fallback = || {
            let mut b = at(sides[0], 0.4 * n);
            for _ in 0..=placed.len() {
                match hits(b, &placed) {
                    Some(_) => b = at(sides[0], b.1 + 1.25 * n),
                    None => break,
                }
            }
            b
        };
        let b = clear.unwrap_or_else(fallback);
        placed.push(b);
        out.push(b);
    }
    out
}

/// Style and dash length of reference lines.
fn dashes(sizes: &Sizes, colour: RGBColor) -> (ShapeStyle, i32) {
    let style = ShapeStyle::from(colour).stroke_width(sizes.line.div_ceil(2));
    (style, (sizes.tick * 0.5).round() as i32)
}

/// Draws a dashed line from `a` to `b` (data coordinates) on `chart`.
pub(crate) fn draw_dashed<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    (a, b): ((f64, f64), (f64, f64)),
    colour: RGBColor,
    sizes: &Sizes,
) -> Result<()> {
    let (style, dash) = dashes(sizes, colour);
    chart
        .draw_series(plotters::prelude::DashedLineSeries::new(
            [a, b],
            dash,
            dash,
            style,
        ))
        .map_err(draw_err)?;
    Ok(())
}

/// The horizontal line `line` across the x axis `x`.
pub(crate) fn draw_hline<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    line: &RefLine,
    x: &Scale,
    sizes: &Sizes,
) -> Result<()> {
    let v = line.value;
    draw_dashed(chart, ((x.lo, v), (x.hi, v)), line.colour, sizes)
}

/// The vertical line `line` across the left axis `y`.
pub(crate) fn draw_vline<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    line: &RefLine,
    y: &Scale,
    sizes: &Sizes,
) -> Result<()> {
    let v = line.value;
    draw_dashed(chart, ((v, y.lo), (v, y.hi)), line.colour, sizes)
}

/// Writes `text` in its box `at` (plot-box pixels), in `colour`.
pub(crate) fn draw_label<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    at: Rect,
    text: &str,
    colour: RGBColor,
    sizes: &Sizes,
) -> Result<()> {
    let area = chart.plotting_area().strip_coord_spec();
    // A pale backing keeps the text legible where no place was clear of the data.
    let pad = 0.15 * sizes.note;
    let corner = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    area.draw(&Rectangle::new(
        [
            corner(at.0 - pad, at.1 - pad),
            corner(at.2 + pad, at.3 + pad),
        ],
        WHITE.mix(0.8).filled(),
    ))
    .map_err(draw_err)?;
    let style = font(sizes.note, &colour).pos(Pos::new(HPos::Left, VPos::Top));
    area.draw_text(text, &style, corner(at.0, at.1))
        .map_err(draw_err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_of_nearby_lines_keep_apart() {
        let s = Sizes::for_width(900);
        let n = s.note;
        // Two horizontal lines 5 px apart: the first label above its line at the right end,
        // the second below its own.
        let h = hline_labels(
            &[(200.0, "first label"), (205.0, "second")],
            &s,
            (600.0, 440.0),
            &[],
        );
        assert!((h[0].2 - (600.0 - 0.4 * n)).abs() < 1e-9, "{h:?}");
        assert!(h[0].3 < 200.0, "above its line: {h:?}");
        assert!(h[1].1 > 205.0, "below its line: {h:?}");
        // A line at the top of the box is labelled below it.
        let top = hline_labels(&[(3.0, "top")], &s, (600.0, 440.0), &[]);
        assert!(top[0].1 > 3.0, "{top:?}");
        // Two vertical lines close together: the second label goes left of its line.
        let v = vline_labels(
            &[(100.0, "K_c = 2D"), (110.0, "other")],
            &s,
            (600.0, 440.0),
            (&[], &[]),
        );
        assert!(v[0].0 > 100.0 && v[1].2 < 110.0, "{v:?}");
        // Near the right edge, the label goes left of its line.
        let r = vline_labels(&[(595.0, "edge")], &s, (600.0, 440.0), (&[], &[]));
        assert!(r[0].2 < 595.0, "{r:?}");
    }

    #[test]
    fn labels_keep_off_what_is_drawn() {
        let s = Sizes::for_width(900);
        let n = s.note;
        // Data over the right end of the line, above and below: the label moves left.
        let data = [(450.0, 150.0, 600.0, 250.0)];
        let h = hline_labels(&[(200.0, "floor")], &s, (600.0, 440.0), &data);
        assert!(h[0].2 <= 450.0 && h[0].3 < 200.0, "{h:?}");
        // Data right of a vertical line's top: the label goes left of it, or lower.
        let data = [(100.0, 0.0, 300.0, 2.0 * n)];
        let v = vline_labels(&[(100.0, "K_c")], &s, (600.0, 440.0), (&data, &[]));
        assert!(v[0].2 <= 100.0 || v[0].1 >= 2.0 * n, "{v:?}");
        // Everywhere covered alike: the label stays at the right end, above its line.
        let everywhere = [(0.0, 0.0, 600.0, 440.0)];
        let h = hline_labels(&[(200.0, "floor")], &s, (600.0, 440.0), &everywhere);
        assert!(
            (h[0].2 - (600.0 - 0.4 * n)).abs() < 1e-9 && h[0].3 < 200.0,
            "{h:?}"
        );
    }
}
