//! The text around a figure's chart: the title (wrapped), the subtitle and the notes.
//!
//! plotters' chart caption is a single line, so titles that wrap, subtitles and notes are
//! laid out here and drawn as plain text on the figure's drawing area.

use plotters::coord::Shift;
use plotters::prelude::{DrawingArea, DrawingBackend, RGBColor, WHITE};
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::axes::{font, x_label_area};
use crate::error::Result;
use crate::error::draw_err;
use crate::style::{GREY, INK, Sizes, text_width};

/// Cap height of DejaVu Sans as a fraction of the font size.
pub(crate) const CAP: f64 = 0.6;

/// Draws one line of text centred on `x`, its top at `y`.
pub(crate) fn centred_text<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    (x, y): (f64, f64),
    size: f64,
    color: &RGBColor,
) -> Result<()> {
    let style = font(size, color).pos(Pos::new(HPos::Center, VPos::Top));
    area.draw_text(text, &style, (x.round() as i32, y.round() as i32))
        .map_err(draw_err)
}

/// Margin around the canvas edge.
pub(crate) fn pad(sizes: &Sizes) -> f64 {
    sizes.title * 0.6
}

/// Trims `text` with "…" to fit `width` pixels.
pub(crate) fn fit(text: &str, size: f64, width: f64) -> String {
    if text_width(text, size) <= width {
        return text.to_string();
    }
    let mut chars: Vec<char> = text.chars().collect();
    while !chars.is_empty() {
        chars.pop();
        let t: String = chars.iter().collect::<String>() + "…";
        if text_width(&t, size) <= width {
            return t;
        }
    }
    String::new()
}

/// Breaks `text` at spaces into at most `max_lines` lines of `width` pixels; the last line is
/// trimmed with "…" if the text is longer still.
pub(crate) fn wrap(text: &str, size: f64, width: f64, max_lines: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    let mut words = text.split(' ').peekable();
    while let Some(word) = words.next() {
        let candidate = if line.is_empty() {
            word.to_string()
        } else {
            format!("{line} {word}")
        };
        if text_width(&candidate, size) <= width || line.is_empty() {
            line = candidate;
            continue;
        }
        if lines.len() + 1 == max_lines {
            let rest: Vec<&str> = std::iter::once(word).chain(words.by_ref()).collect();
            line = format!("{line} {}", rest.join(" "));
            break;
        }
        lines.push(std::mem::take(&mut line));
        line = word.to_string();
    }
    lines.push(line);
    lines.into_iter().map(|l| fit(&l, size, width)).collect()
}

/// The most lines a title wraps into; a spec's description is a sentence, which four lines
/// of a figure's width hold whole (only a longer one is trimmed with "…").
const TITLE_LINES: usize = 4;

/// The most lines a subtitle wraps into.
const SUBTITLE_LINES: usize = 3;

/// A title of up to [`TITLE_LINES`] lines and a subtitle, centred over the canvas.
#[derive(Debug, Clone)]
pub(crate) struct Header {
    title: Vec<String>,
    subtitle: Vec<String>,
}

impl Header {
    /// The header for a canvas `width` pixels wide.
    pub(crate) fn new(title: &str, subtitle: &str, sizes: &Sizes, width: f64) -> Header {
        Header::with_lines(title, subtitle, sizes, width, 1)
    }

    /// The header with at least `min_lines` title lines (blank ones at the end), so that the
    /// frames of an animation keep one height when their titles wrap differently.
    pub(crate) fn with_lines(
        title: &str,
        subtitle: &str,
        sizes: &Sizes,
        width: f64,
        min_lines: usize,
    ) -> Header {
        let room = width - 2.0 * pad(sizes);
        let mut title = wrap(title, sizes.title, room, TITLE_LINES);
        while title.len() < min_lines.min(TITLE_LINES) {
            title.push(String::new());
        }
        Header {
            title,
            subtitle: wrap(subtitle, sizes.note, room, SUBTITLE_LINES),
        }
    }

    /// Number of title lines.
    pub(crate) fn title_lines(&self) -> usize {
        self.title.len()
    }

    /// From the canvas top to the bottom of the subtitle.
    pub(crate) fn height(&self, sizes: &Sizes) -> f64 {
        pad(sizes)
            + self.title.len() as f64 * sizes.title * (CAP + 0.55)
            + self.subtitle.len() as f64 * sizes.note * 1.35
            - sizes.note * (1.35 - CAP)
    }

    /// Draws the header.
    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        sizes: &Sizes,
        width: f64,
    ) -> Result<()> {
        let mut y = pad(sizes);
        for line in &self.title {
            centred_text(area, line, (width / 2.0, y), sizes.title, &INK)?;
            y += sizes.title * (CAP + 0.55);
        }
        for line in &self.subtitle {
            centred_text(area, line, (width / 2.0, y), sizes.note, &GREY)?;
            y += sizes.note * 1.35;
        }
        Ok(())
    }

    /// Fills `root` white, draws the header across `width`, and returns the area of the chart
    /// below it: `left` pixels of y labels, the plotting box of `plot` pixels at `top`, `right`
    /// pixels of labels beside it (0 for none), and the x labels under it.
    pub(crate) fn draw_with_chart_area<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        sizes: &Sizes,
        width: f64,
        (left, top, right): (f64, f64, f64),
        (pw, ph): (f64, f64),
    ) -> Result<DrawingArea<DB, Shift>> {
        root.fill(&WHITE).map_err(draw_err)?;
        self.draw(root, sizes, width)?;
        let chart_h = top + ph + x_label_area(sizes);
        Ok(root.clone().shrink(
            (pad(sizes).round() as i32, 0),
            ((left + pw + right).round() as u32, chart_h.round() as u32),
        ))
    }
}

/// Height of `n` note lines.
pub(crate) fn notes_height(n: usize, sizes: &Sizes) -> f64 {
    n as f64 * sizes.note * 1.35
}

/// The notes under a figure `width` pixels wide, each broken into at most two lines where it
/// is too long for one (a held text axis's note names its flag in full).
pub(crate) fn wrap_notes(notes: &[String], sizes: &Sizes, width: f64) -> Vec<String> {
    notes
        .iter()
        .flat_map(|n| wrap(n, sizes.note, width - 2.0 * pad(sizes), 2))
        .collect()
}

/// Draws note lines, centred, the first with its top at `top`.
pub(crate) fn draw_notes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    notes: &[String],
    top: f64,
    sizes: &Sizes,
    width: f64,
) -> Result<()> {
    let mut y = top;
    for note in notes {
        let line = fit(note, sizes.note, width - 2.0 * pad(sizes));
        centred_text(area, &line, (width / 2.0, y), sizes.note, &GREY)?;
        y += sizes.note * 1.35;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_titles_wrap_into_two_lines_and_then_trim() {
        let size = 20.0;
        let one = wrap("short title", size, 500.0, 2);
        assert_eq!(one, ["short title"]);
        let long = "a rather long title that will not fit on one line of this width at all";
        let two = wrap(long, size, 200.0, 2);
        assert_eq!(two.len(), 2);
        assert!(two.iter().all(|l| text_width(l, size) <= 200.0), "{two:?}");
        assert!(two[1].ends_with('…'), "{two:?}");
        let width = text_width("two short", size).max(text_width("lines here", size)) + 1.0;
        let fits = wrap("two short lines here", size, width, 2);
        assert_eq!(fits, ["two short", "lines here"]);
    }
}
