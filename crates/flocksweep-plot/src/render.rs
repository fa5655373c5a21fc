//! Rendering a [`Figure`] as PNG, SVG or raw RGB, through plotters' bitmap and SVG backends.
//!
//! Figures lay themselves out in pixels (they know their text sizes from the embedded font),
//! so the same drawing code writes the PNG and the SVG and they look alike.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::{
    BitMapBackend, DrawingArea, DrawingAreaErrorKind, DrawingBackend, IntoDrawingArea, SVGBackend,
};

use crate::error::{PlotError, Result};
use crate::style::init_fonts;

/// Something that draws itself on a drawing area of its own size.
pub(crate) trait Figure {
    /// Canvas size in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws the figure.
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>;
}

/// A plotters drawing error as a [`PlotError`].
pub(crate) fn draw_err<E: std::error::Error + Send + Sync>(
    e: DrawingAreaErrorKind<E>,
) -> PlotError {
    PlotError::render("drawing failed", e)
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

/// Renders `fig` as SVG text.
pub(crate) fn render_svg(fig: &impl Figure) -> Result<String> {
    init_fonts();
    let mut text = String::new();
    {
        let area = SVGBackend::with_string(&mut text, fig.size()).into_drawing_area();
        fig.draw(&area)?;
        area.present().map_err(draw_err)?;
    }
    Ok(text)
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
        "svg" => render_svg(fig)?.into_bytes(),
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
    flocksweep_sweep::store::atomic_write(path, |f| {
        use std::io::Write;
        f.write_all(bytes)
            .map_err(|source| flocksweep_sweep::store::StoreError::Io {
                path: path.to_path_buf(),
                source,
            })
    })
    .map_err(PlotError::Write)
}

/// A PNG of an RGB buffer.
fn encode_png(rgb: &[u8], w: u32, h: u32) -> std::result::Result<Vec<u8>, png::EncodingError> {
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
