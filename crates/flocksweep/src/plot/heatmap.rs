//! Heatmaps of one observable over two grid axes, with a colour bar (paper Figs. 5 and 6).

use plotters::prelude::{Color, DrawingBackend, RGBColor, WHITE};

use crate::plot::axes::{
    Frame, Scale, bottom_margin, colour_bar_margin, draw_colour_bar, draw_frame, left_margin,
};
use crate::plot::canvas::{CAP, Canvas, Figure, HAlign, VAlign};
use crate::plot::header::{Header, draw_notes, notes_height, pad};
use crate::plot::style::{Cmap, INK, NO_DATA, Sizes, superscript, text_width};

/// A line drawn across the map at a fixed value of one axis, e.g. r = r_c.
#[derive(Debug, Clone, PartialEq)]
pub struct Guide {
    /// True: a vertical line at x = value; false: horizontal at y = value.
    pub vertical: bool,
    /// Where.
    pub value: f64,
    /// Label drawn beside it.
    pub label: String,
}

/// A heatmap figure.
#[derive(Debug, Clone)]
pub struct Heatmap {
    /// Title line.
    pub title: String,
    /// Line under the title.
    pub subtitle: String,
    /// Label of the horizontal axis.
    pub x_label: String,
    /// Label of the vertical axis.
    pub y_label: String,
    /// Label of the colour bar.
    pub z_label: String,
    /// Grid values along x (ascending), the centres of the cells.
    pub xs: Vec<f64>,
    /// Grid values along y (ascending).
    pub ys: Vec<f64>,
    /// Values, row-major: `z[iy * xs.len() + ix]`; None draws a grey cell.
    pub z: Vec<Option<f64>>,
    /// Logarithmic colour scale.
    pub log: bool,
    /// Colour map.
    pub cmap: Cmap,
    /// A contour drawn between cells below and at-or-above this value (θ_T).
    pub threshold: Option<f64>,
    /// A guide line (r_c).
    pub guide: Option<Guide>,
    /// Lines of notes under the figure (what the lines mean, clamped values).
    pub notes: Vec<String>,
}

/// Pixel layout of a heatmap.
struct Layout {
    sizes: Sizes,
    header: Header,
    size: (u32, u32),
    frame: Frame,
    z: Scale,
    bar: ((f64, f64), (f64, f64)),
    bottom_label: Option<String>,
    notes: Vec<String>,
}

/// Cell edges around ascending centres: midpoints (geometric on a log axis), half a step
/// beyond the ends.
pub fn edges(values: &[f64], log: bool) -> Vec<f64> {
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
pub fn is_geometric(values: &[f64]) -> bool {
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

impl Heatmap {
    fn layout(&self) -> Layout {
        let sizes = Sizes::for_width(900);
        let mut notes = self.notes.clone();
        let values: Vec<f64> = self.z.iter().flatten().copied().collect();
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
        if self.z.iter().any(|v| v.is_none()) {
            notes.push(
                "grey cells: no data (every realization failed or the point is missing)".into(),
            );
        }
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
        let (pw, ph) = (560.0, 500.0);
        let pad = pad(&sizes);
        let x0 = pad + left_margin(&y, ph, &sizes);
        let bar_x0 = x0 + pw + sizes.label * 0.8;
        let bar_x1 = bar_x0 + sizes.tick * 1.3;
        let width =
            bar_x1 + colour_bar_margin(&z, ph, &sizes, bottom_label.as_deref().unwrap_or("")) + pad;
        let header = Header::new(&self.title, &self.subtitle, &sizes, width);
        let top = header.height(&sizes) + sizes.title * 0.9;
        let frame = Frame {
            x0,
            y0: top,
            x1: x0 + pw,
            y1: top + ph,
            x,
            y,
        };
        let bar = ((bar_x0, frame.y0), (bar_x1, frame.y1));
        let height = frame.y1 + bottom_margin(&sizes) + notes_height(notes.len(), &sizes) + pad;
        Layout {
            sizes,
            header,
            size: (width.ceil() as u32, height.ceil() as u32),
            frame,
            z,
            bar,
            bottom_label,
            notes,
        }
    }

    fn colour(&self, l: &Layout, v: f64) -> RGBColor {
        let v = if l.z.log { v.max(l.z.lo) } else { v };
        self.cmap.at(l.z.frac(v))
    }
}

impl Figure for Heatmap {
    fn size(&self) -> (u32, u32) {
        self.layout().size
    }

    fn draw<DB: DrawingBackend>(&self, c: &Canvas<DB>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let l = self.layout();
        let (f, s) = (&l.frame, &l.sizes);
        c.fill(&WHITE)?;
        let w = l.size.0 as f64;
        l.header.draw(c, s, w)?;

        let (xlog, ylog) = (f.x.log, f.y.log);
        let xe: Vec<f64> = edges(&self.xs, xlog).iter().map(|&v| f.px_x(v)).collect();
        let ye: Vec<f64> = edges(&self.ys, ylog).iter().map(|&v| f.px_y(v)).collect();
        let nx = self.xs.len();
        // Cells meet on rounded pixel edges, so adjacent cells never leave a seam.
        for (iy, row) in self.z.chunks(nx).enumerate() {
            for (ix, v) in row.iter().enumerate() {
                let a = (xe[ix].round(), ye[iy + 1].round());
                let b = (xe[ix + 1].round(), ye[iy].round());
                match v {
                    Some(v) => c.rect(a, b, &self.colour(&l, *v))?,
                    None => c.rect(a, b, &NO_DATA)?,
                }
            }
        }

        if let Some(t) = self.threshold {
            let below = |v: &Option<f64>| v.map(|v| v < t);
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
                for seg in &segments {
                    c.line(seg, &color, width)?;
                }
            }
        }

        if let Some(g) = &self.guide {
            let (a, b, label_at, h) = if g.vertical {
                let x = f.px_x(g.value);
                (
                    (x, f.y0),
                    (x, f.y1),
                    (x + s.note * 0.4, f.y0 + s.note * 0.6),
                    HAlign::Left,
                )
            } else {
                let y = f.px_y(g.value);
                (
                    (f.x0, y),
                    (f.x1, y),
                    (f.x1 - s.note * 0.5, y - s.note * 0.5),
                    HAlign::Right,
                )
            };
            c.dashed(a, b, &INK, s.line + 2, s.tick * 0.6)?;
            c.dashed(a, b, &WHITE, s.line, s.tick * 0.6)?;
            let v = if g.vertical {
                VAlign::Top
            } else {
                VAlign::Baseline
            };
            let tw = text_width(&g.label, s.note);
            let (bx, by) = label_at;
            let bx0 = if h == HAlign::Right { bx - tw } else { bx };
            let by0 = if v == VAlign::Top {
                by
            } else {
                by - s.note * CAP
            };
            c.rect(
                (bx0 - 3.0, by0 - 3.0),
                (bx0 + tw + 3.0, by0 + s.note * CAP + 4.0),
                &WHITE.mix(0.8),
            )?;
            c.text(&g.label, (bx, by), s.note, h, v, &INK)?;
        }

        draw_frame(c, f, s, &self.x_label, &self.y_label)?;
        draw_colour_bar(
            c,
            l.bar.0,
            l.bar.1,
            &l.z,
            |t| self.cmap.at(t),
            s,
            &self.z_label,
            l.bottom_label.as_deref(),
        )?;
        draw_notes(c, &l.notes, f.y1 + bottom_margin(s) + s.note * 0.2, s, w)?;
        Ok(())
    }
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
}
