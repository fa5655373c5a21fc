//! Line plots of one observable against one grid axis, a line per value of a series
//! parameter, with error bars and an optional right-hand axis (paper Figs. 4, 8 and the
//! spread figure).

use plotters::prelude::{Color, DrawingBackend, RGBColor, WHITE};

use crate::plot::axes::{
    Frame, LegendItem, Scale, bottom_margin, draw_frame, draw_legend_row, draw_right_axis,
    left_margin, marker, right_axis_margin,
};
use crate::plot::canvas::{Canvas, Figure, HAlign, VAlign};
use crate::plot::header::{Header, draw_notes, notes_height, pad};
use crate::plot::heatmap::is_geometric;
use crate::plot::style::{GREY, PINK, SERIES, Sizes, fmt_num};

/// One line: points (x, y, error bar half-length).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points, ascending in x.
    pub points: Vec<(f64, f64, Option<f64>)>,
}

/// A line-plot figure.
#[derive(Debug, Clone)]
pub struct Lines {
    /// Title line.
    pub title: String,
    /// Line under the title.
    pub subtitle: String,
    /// Label of the horizontal axis.
    pub x_label: String,
    /// Label of the left axis.
    pub y_label: String,
    /// Logarithmic left axis.
    pub log: bool,
    /// The lines on the left axis.
    pub series: Vec<Series>,
    /// A line on a right-hand axis, with its axis label.
    pub right: Option<(String, Series)>,
    /// A dashed horizontal reference line on the left axis, with its label (θ_T).
    pub reference: Option<(f64, String)>,
    /// Lines of notes under the figure.
    pub notes: Vec<String>,
}

struct Layout {
    sizes: Sizes,
    header: Header,
    size: (u32, u32),
    frame: Frame,
    right: Option<Scale>,
    legend: Vec<LegendItem>,
    legend_y: f64,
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
    fn all_series(&self) -> Vec<&Series> {
        self.series.iter().collect()
    }

    fn layout(&self) -> Layout {
        let sizes = Sizes::for_width(900);
        let mut notes = self.notes.clone();
        let all = self.all_series();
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
        let right = self
            .right
            .as_ref()
            .map(|(_, r)| y_scale(&[r], false, None).0);
        let mut legend: Vec<LegendItem> = Vec::new();
        if self.series.len() > 1 || self.right.is_some() {
            for (i, s) in self.series.iter().enumerate() {
                legend.push(LegendItem {
                    shape: i,
                    color: SERIES[i % SERIES.len()],
                    text: s.label.clone(),
                });
            }
        }
        if let Some((_, r)) = &self.right {
            legend.push(LegendItem {
                shape: 0,
                color: PINK,
                text: format!("{} (right axis)", r.label),
            });
        }
        let (pw, ph) = (600.0, 440.0);
        let pad = pad(&sizes);
        let x0 = pad + left_margin(&y, ph, &sizes);
        let right_w = match &right {
            Some(r) => right_axis_margin(r, ph, &sizes),
            None => sizes.tick,
        };
        let width = x0 + pw + right_w + pad;
        let header = Header::new(&self.title, &self.subtitle, &sizes, width);
        let mut top = header.height(&sizes) + sizes.title * 0.7;
        let legend_y = top + sizes.note * 0.5;
        if !legend.is_empty() {
            top += sizes.note * 1.8;
        }
        let frame = Frame {
            x0,
            y0: top,
            x1: x0 + pw,
            y1: top + ph,
            x,
            y,
        };
        let height = frame.y1 + bottom_margin(&sizes) + notes_height(notes.len(), &sizes) + pad;
        Layout {
            sizes,
            header,
            size: (width.ceil() as u32, height.ceil() as u32),
            frame,
            right,
            legend,
            legend_y,
            notes,
        }
    }
}

/// Draws a series: connecting line, error bars, markers.
#[allow(clippy::too_many_arguments)]
fn draw_series<DB: DrawingBackend>(
    c: &Canvas<DB>,
    f: &Frame,
    s: &Series,
    sizes: &Sizes,
    shape: usize,
    color: &RGBColor,
    dashed: bool,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let floor = |y: f64| if f.y.log { y.max(f.y.lo) } else { y };
    let pts: Vec<(f64, f64)> = s
        .points
        .iter()
        .map(|&(x, y, _)| f.px(x, floor(y)))
        .collect();
    if dashed {
        for w in pts.windows(2) {
            c.dashed(
                w[0],
                w[1],
                &color.mix(0.7),
                sizes.line.div_ceil(2),
                sizes.tick * 0.3,
            )?;
        }
    } else {
        c.line(&pts, &color.mix(0.7), sizes.line.div_ceil(2))?;
    }
    let cap = sizes.marker * 0.8;
    for &(x, y, e) in &s.points {
        let Some(e) = e.filter(|e| *e > 0.0 && e.is_finite()) else {
            continue;
        };
        let px = f.px_x(x);
        let (top, bottom) = (f.px_y(floor(y + e)), f.px_y(floor(y - e)));
        let w = sizes.line.div_ceil(2);
        c.line(&[(px, top), (px, bottom)], color, w)?;
        c.line(&[(px - cap, top), (px + cap, top)], color, w)?;
        c.line(&[(px - cap, bottom), (px + cap, bottom)], color, w)?;
    }
    for &p in &pts {
        marker(c, shape, p, sizes.marker, color)?;
    }
    Ok(())
}

impl Figure for Lines {
    fn size(&self) -> (u32, u32) {
        self.layout().size
    }

    fn draw<DB: DrawingBackend>(&self, c: &Canvas<DB>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let l = self.layout();
        let (f, s) = (&l.frame, &l.sizes);
        let (w, _) = l.size;
        let w = w as f64;
        c.fill(&WHITE)?;
        l.header.draw(c, s, w)?;
        if !l.legend.is_empty() {
            draw_legend_row(c, ((f.x0 + f.x1) / 2.0, l.legend_y), &l.legend, s)?;
        }
        if let Some((v, label)) = &self.reference {
            let y = f.px_y(*v);
            c.dashed(
                (f.x0, y),
                (f.x1, y),
                &GREY,
                s.line.div_ceil(2),
                s.tick * 0.5,
            )?;
            c.text(
                label,
                (f.x1 - s.note * 0.4, y - s.note * 0.35),
                s.note,
                HAlign::Right,
                VAlign::Baseline,
                &GREY,
            )?;
        }
        if let (Some((label, r)), Some(scale)) = (&self.right, &l.right) {
            let fr = Frame { y: *scale, ..*f };
            draw_series(c, &fr, r, s, 0, &PINK, true)?;
            draw_right_axis(c, f, scale, s, label, &PINK)?;
        }
        for (i, series) in self.series.iter().enumerate() {
            draw_series(c, f, series, s, i, &SERIES[i % SERIES.len()], false)?;
        }
        draw_frame(c, f, s, &self.x_label, &self.y_label)?;
        draw_notes(c, &l.notes, f.y1 + bottom_margin(s) + s.note * 0.2, s, w)?;
        Ok(())
    }
}

/// "θ_err = 10⁻⁵" style label of a reference value.
pub fn reference_label(symbol: &str, v: f64) -> String {
    format!("{symbol} = {}", fmt_num(v, 3))
}
