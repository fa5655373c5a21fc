//! Rendering a [`Figure`] as PNG, SVG or raw RGB, through plotters' bitmap and SVG backends.
//!
//! Figures lay themselves out in pixels (they know their text sizes from the embedded font),
//! so the same drawing code writes the PNG and the SVG and they look alike.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::{BitMapBackend, DrawingArea, DrawingBackend, IntoDrawingArea, SVGBackend};

use crate::axes::{Chart, Scale};
use crate::error::{PlotError, Result, draw_err};
use crate::style::init_fonts;

/// Something that draws itself on a drawing area of its own size.
pub(crate) trait Figure {
    /// Canvas size in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws the figure and says where its plot box is.
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<Frame>;
}

/// Where a figure's plot box lies in its pixels and which values its edges stand for: what a
/// page needs to turn a click on the image into data coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Frame {
    /// Left and right edges of the plot box, in pixels of the figure.
    pub(crate) x_px: (i32, i32),
    /// Top and bottom edges.
    pub(crate) y_px: (i32, i32),
    /// The horizontal axis.
    pub(crate) x: Scale,
    /// The vertical (left) axis.
    pub(crate) y: Scale,
}

impl Frame {
    /// The frame of `chart`, whose axes are `x` and `y`, as plotters laid it out.
    pub(crate) fn of<DB: DrawingBackend>(chart: &Chart<'_, DB>, x: Scale, y: Scale) -> Frame {
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        Frame {
            x_px: (xr.start, xr.end),
            y_px: (yr.start, yr.end),
            x,
            y,
        }
    }

    /// Where the pixel `(px, py)` falls in the plot box, as fractions of its axes (0 at the
    /// low end, 1 at the high end; outside the box, outside [0, 1]).
    pub(crate) fn fractions(&self, px: f64, py: f64) -> (f64, f64) {
        let (x0, x1) = (self.x_px.0 as f64, self.x_px.1 as f64);
        let (y0, y1) = (self.y_px.0 as f64, self.y_px.1 as f64);
        ((px - x0) / (x1 - x0), (y1 - py) / (y1 - y0))
    }

    /// The pixel at fractions `(fx, fy)` of the axes, the inverse of [`Frame::fractions`].
    pub(crate) fn pixel(&self, fx: f64, fy: f64) -> (f64, f64) {
        let (x0, x1) = (self.x_px.0 as f64, self.x_px.1 as f64);
        let (y0, y1) = (self.y_px.0 as f64, self.y_px.1 as f64);
        (x0 + fx * (x1 - x0), y1 - fy * (y1 - y0))
    }

    /// Whether the pixel lies in the plot box.
    pub(crate) fn contains(&self, px: f64, py: f64) -> bool {
        let (fx, fy) = self.fractions(px, py);
        (0.0..=1.0).contains(&fx) && (0.0..=1.0).contains(&fy)
    }
}

/// Renders `fig` into an RGB buffer (width × height × 3 bytes).
pub(crate) fn render_rgb(fig: &impl Figure) -> Result<Vec<u8>> {
    init_fonts();
    let (w, h) = fig.size();
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let area = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        fig.draw(&area)?;
        area.present().map_err(draw_err)?;
    }
    Ok(buf)
}

/// Renders `fig` as SVG text, with its frame.
pub(crate) fn render_svg(fig: &impl Figure) -> Result<(String, Frame)> {
    init_fonts();
    let mut text = String::new();
    let frame = {
        let area = SVGBackend::with_string(&mut text, fig.size()).into_drawing_area();
        let frame = fig.draw(&area)?;
        area.present().map_err(draw_err)?;
        frame
    };
    Ok((text, frame))
}

/// The image format of an output path, from its extension; anything else is bad input.
pub(crate) fn format_of(path: &Path) -> Result<&'static str> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("png") => Ok("png"),
        Some("svg") => Ok("svg"),
        _ => Err(PlotError::OutputFormat {
            path: path.to_path_buf(),
            expected: "unknown image format; name the file .png or .svg",
        }),
    }
}

/// Saves `fig` as PNG or SVG, chosen by the extension of `path`, through a temporary file.
pub(crate) fn save(fig: &impl Figure, path: &Path) -> Result<()> {
    let format = format_of(path)?;
    let bytes = match format {
        "svg" => render_svg(fig)?.0.into_bytes(),
        _ => {
            let (w, h) = fig.size();
            encode_png(&render_rgb(fig)?, w, h).map_err(|e| {
                PlotError::render(format!("{}: cannot encode the PNG", path.display()), e)
            })?
        }
    };
    write_file(path, &bytes)
}

/// Writes `bytes` to `path` through a temporary file, creating its folder.
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|io| PlotError::CreateDir {
            path: dir.to_path_buf(),
            io,
        })?;
    }
    flocksweep_sweep::folder::store::atomic_write(path, |f| {
        use std::io::Write;
        f.write_all(bytes)
            .map_err(|source| flocksweep_sweep::folder::store::StoreError::Io {
                path: path.to_path_buf(),
                error: source,
            })
    })
    .map_err(PlotError::Write)
}

/// A PNG of an RGB buffer.
pub(crate) fn encode_png(
    rgb: &[u8],
    w: u32,
    h: u32,
) -> std::result::Result<Vec<u8>, png::EncodingError> {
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
