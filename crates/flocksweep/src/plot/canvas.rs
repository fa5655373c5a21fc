//! A pixel canvas over any plotters backend, and saving a [`Figure`] as PNG, SVG or raw RGB.
//!
//! Figures lay themselves out in pixels (they know their text sizes from the embedded font), so
//! the same drawing code writes the PNG and the SVG and they look alike.

use std::path::Path;

use anyhow::{Context, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::exit::bad;
use crate::plot::style::{FONT, init_fonts};

/// Cap height of DejaVu Sans as a fraction of the font size, on both backends.
pub const CAP: f64 = 0.6;

/// Horizontal alignment of text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HAlign {
    /// The text starts at x.
    Left,
    /// The text is centred on x.
    Center,
    /// The text ends at x.
    Right,
}

/// Vertical alignment of text, by its capital letters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VAlign {
    /// The tops of capitals are at y.
    Top,
    /// The middle of capitals is at y.
    Middle,
    /// The baseline is at y.
    Baseline,
}

/// A drawing area in pixel coordinates (origin top left, y down).
pub struct Canvas<DB: DrawingBackend> {
    area: DrawingArea<DB, Shift>,
    /// Where the baseline falls below a top-anchored text, as a fraction of the font size: the
    /// bitmap (ab_glyph) and SVG backends place text differently, and this evens it out.
    baseline: f64,
}

/// Something that draws itself on a [`Canvas`] of its own size.
pub trait Figure {
    /// Canvas size in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws the figure.
    fn draw<DB: DrawingBackend>(&self, c: &Canvas<DB>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static;
}

fn err<T, E: std::error::Error + Send + Sync + 'static>(
    r: Result<T, DrawingAreaErrorKind<E>>,
) -> anyhow::Result<T> {
    r.map_err(|e| anyhow!("drawing failed: {e}"))
}

fn style(color: &impl Color, filled: bool, width: u32) -> ShapeStyle {
    ShapeStyle {
        color: color.to_rgba(),
        filled,
        stroke_width: width,
    }
}

fn ipt((x, y): (f64, f64)) -> (i32, i32) {
    (x.round() as i32, y.round() as i32)
}

impl<DB: DrawingBackend> Canvas<DB>
where
    DB::ErrorType: 'static,
{
    fn new(area: DrawingArea<DB, Shift>, baseline: f64) -> Canvas<DB> {
        init_fonts();
        Canvas { area, baseline }
    }

    /// Fills the whole canvas.
    pub fn fill(&self, color: &impl Color) -> anyhow::Result<()> {
        err(self.area.fill(color))
    }

    /// A filled rectangle between two corners.
    pub fn rect(&self, a: (f64, f64), b: (f64, f64), color: &impl Color) -> anyhow::Result<()> {
        err(self
            .area
            .draw(&Rectangle::new([ipt(a), ipt(b)], style(color, true, 1))))
    }

    /// A rectangle outline.
    pub fn outline(
        &self,
        a: (f64, f64),
        b: (f64, f64),
        color: &impl Color,
        width: u32,
    ) -> anyhow::Result<()> {
        err(self.area.draw(&Rectangle::new(
            [ipt(a), ipt(b)],
            style(color, false, width),
        )))
    }

    /// A polyline.
    pub fn line(
        &self,
        points: &[(f64, f64)],
        color: &impl Color,
        width: u32,
    ) -> anyhow::Result<()> {
        if points.len() < 2 {
            return Ok(());
        }
        let pts: Vec<(i32, i32)> = points.iter().map(|&p| ipt(p)).collect();
        err(self
            .area
            .draw(&PathElement::new(pts, style(color, false, width))))
    }

    /// A dashed straight line.
    pub fn dashed(
        &self,
        a: (f64, f64),
        b: (f64, f64),
        color: &impl Color,
        width: u32,
        dash: f64,
    ) -> anyhow::Result<()> {
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let n = (len / (2.0 * dash)).ceil().max(1.0) as usize;
        for i in 0..n {
            let t0 = (2 * i) as f64 * dash / len;
            let t1 = ((2 * i + 1) as f64 * dash / len).min(1.0);
            if t0 >= 1.0 {
                break;
            }
            let at = |t: f64| (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            self.line(&[at(t0), at(t1)], color, width)?;
        }
        Ok(())
    }

    /// A circle of radius `r` pixels.
    pub fn circle(
        &self,
        centre: (f64, f64),
        r: f64,
        color: &impl Color,
        filled: bool,
    ) -> anyhow::Result<()> {
        err(self.area.draw(&Circle::new(
            ipt(centre),
            r.round().max(1.0) as i32,
            style(color, filled, 1),
        )))
    }

    /// A filled polygon.
    pub fn polygon(&self, points: &[(f64, f64)], color: &impl Color) -> anyhow::Result<()> {
        let pts: Vec<(i32, i32)> = points.iter().map(|&p| ipt(p)).collect();
        err(self.area.draw(&Polygon::new(pts, style(color, true, 1))))
    }

    /// Horizontal text.
    pub fn text(
        &self,
        text: &str,
        (x, y): (f64, f64),
        size: f64,
        h: HAlign,
        v: VAlign,
        color: &RGBColor,
    ) -> anyhow::Result<()> {
        let baseline = match v {
            VAlign::Top => y + CAP * size,
            VAlign::Middle => y + CAP * size / 2.0,
            VAlign::Baseline => y,
        };
        let hpos = match h {
            HAlign::Left => HPos::Left,
            HAlign::Center => HPos::Center,
            HAlign::Right => HPos::Right,
        };
        let font = TextStyle::from((FONT, size).into_font())
            .color(color)
            .pos(Pos::new(hpos, VPos::Top));
        err(self
            .area
            .draw_text(text, &font, ipt((x, baseline - self.baseline * size))))
    }

    /// Text turned 90° anticlockwise (read bottom to top), centred on `y`, the tops of its
    /// capitals at `x`; y-axis labels.
    pub fn vtext(
        &self,
        text: &str,
        (x, y): (f64, f64),
        size: f64,
        color: &RGBColor,
    ) -> anyhow::Result<()> {
        let font = TextStyle::from((FONT, size).into_font())
            .transform(FontTransform::Rotate270)
            .color(color)
            .pos(Pos::new(HPos::Center, VPos::Top));
        let x_anchor = x - (self.baseline - CAP) * size;
        err(self.area.draw_text(text, &font, ipt((x_anchor, y))))
    }
}

/// Renders `fig` into an RGB buffer (width × height × 3 bytes).
pub fn render_rgb(fig: &impl Figure) -> anyhow::Result<Vec<u8>> {
    let (w, h) = fig.size();
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let area = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let c = Canvas::new(area, 0.5);
        fig.draw(&c)?;
        err(c.area.present())?;
    }
    Ok(buf)
}

/// Renders `fig` as SVG text.
pub fn render_svg(fig: &impl Figure) -> anyhow::Result<String> {
    let mut text = String::new();
    {
        let area = SVGBackend::with_string(&mut text, fig.size()).into_drawing_area();
        // SVG places a top-anchored baseline 0.76 em below, and its em is size / 1.24.
        let c = Canvas::new(area, 0.76 / 1.24);
        fig.draw(&c)?;
        err(c.area.present())?;
    }
    Ok(text)
}

/// The image format of an output path, from its extension; anything else is bad input.
pub fn format_of(path: &Path) -> anyhow::Result<&'static str> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("png") => Ok("png"),
        Some("svg") => Ok("svg"),
        _ => Err(bad(anyhow!(
            "{}: unknown image format; name the file .png or .svg",
            path.display()
        ))),
    }
}

/// Saves `fig` as PNG or SVG, chosen by the extension of `path`, through a temporary file.
pub fn save(fig: &impl Figure, path: &Path) -> anyhow::Result<()> {
    let format = format_of(path)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
    }
    let bytes = match format {
        "svg" => render_svg(fig)?.into_bytes(),
        _ => {
            let (w, h) = fig.size();
            encode_png(&render_rgb(fig)?, w, h)
                .with_context(|| format!("{}: cannot encode the PNG", path.display()))?
        }
    };
    flocksweep_sweep::store::atomic_write(path, |f| {
        use std::io::Write;
        f.write_all(&bytes)
            .map_err(|source| flocksweep_sweep::store::StoreError::Io {
                path: path.to_path_buf(),
                source,
            })
    })?;
    Ok(())
}

/// A PNG of an RGB buffer.
fn encode_png(rgb: &[u8], w: u32, h: u32) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Default);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(rgb)?;
        writer.finish()?;
    }
    Ok(out)
}
