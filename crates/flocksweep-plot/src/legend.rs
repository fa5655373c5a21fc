//! Where a line plot's legend goes: in an inner corner of the plot box that hides nothing
//! drawn, else outside the box, to its right.
//!
//! A legend box is opaque enough to hide what lies under it, so it may sit only where no
//! marker, line vertex, error bar or label is. The corners are tried in matplotlib's order
//! (upper right, upper left, lower left, lower right); the first one clear wins (clear of the
//! reference lines too, where a corner is), so the choice is deterministic and depends only on
//! what is drawn.

/// A rectangle in plot-box pixels (y down): left, top, right, bottom.
pub(crate) type Rect = (f64, f64, f64, f64);

/// Where the legend box goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Place {
    /// In the plot box, its top-left corner at these plot-box pixels.
    Inside(f64, f64),
    /// Outside the plot box, to the right of it (and of a right-hand axis), level with its
    /// top.
    Outside,
}

/// Pixels between the legend box and the frame of the plot box, as plotters' named corners
/// leave.
pub(crate) const INSET: f64 = 5.0;

/// Where a legend box of `size` goes in a plot box `plot` (width, height): of the four inner
/// corners (upper right, upper left, lower left, lower right, in that order among equals), one
/// where it overlaps none of `drawn` (data and labels), and among those the one that overlaps
/// the fewest of `behind` (reference lines, which may pass under the legend but read better
/// clear of it); [`Place::Outside`] when every corner overlaps something drawn, or the box
/// does not fit.
pub(crate) fn place(size: (f64, f64), plot: (f64, f64), drawn: &[Rect], behind: &[Rect]) -> Place {
    let (w, h) = size;
    if w + 2.0 * INSET > plot.0 || h + 2.0 * INSET > plot.1 {
        return Place::Outside;
    }
    let (left, right) = (INSET, plot.0 - INSET - w);
    let (top, bottom) = (INSET, plot.1 - INSET - h);
    let count = |(x, y): (f64, f64), of: &[Rect]| {
        of.iter()
            .filter(|r| overlaps((x, y, x + w, y + h), **r))
            .count()
    };
    [(right, top), (left, top), (left, bottom), (right, bottom)]
        .into_iter()
        .filter(|&c| count(c, drawn) == 0)
        .min_by_key(|&c| count(c, behind))
        .map_or(Place::Outside, |(x, y)| Place::Inside(x, y))
}

/// Whether two rectangles share any pixel (touching edges count).
fn overlaps(a: Rect, b: Rect) -> bool {
    let (b0, b1) = (b.0.min(b.2), b.0.max(b.2));
    let (b2, b3) = (b.1.min(b.3), b.1.max(b.3));
    a.0 <= b1 && b0 <= a.2 && a.1 <= b3 && b2 <= a.3
}

/// The square of half-side `r` around a point.
pub(crate) fn around((x, y): (f64, f64), r: f64) -> Rect {
    (x - r, y - r, x + r, y + r)
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLOT: (f64, f64) = (600.0, 440.0);
    const LEGEND: (f64, f64) = (150.0, 80.0);

    /// Points filling the region `x0..x1` × `y0..y1` of the plot box, 10 px apart.
    fn fill(x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<Rect> {
        let mut out = Vec::new();
        let mut x = x0;
        while x <= x1 {
            let mut y = y0;
            while y <= y1 {
                out.push(around((x, y), 4.0));
                y += 10.0;
            }
            x += 10.0;
        }
        out
    }

    #[test]
    fn the_legend_goes_to_the_first_corner_clear_of_what_is_drawn() {
        assert_eq!(place(LEGEND, PLOT, &[], &[]), Place::Inside(445.0, 5.0));
        // Points filling the upper-right corner: the legend goes to the upper left.
        let upper_right = fill(400.0, 600.0, 0.0, 120.0);
        assert_eq!(
            place(LEGEND, PLOT, &upper_right, &[]),
            Place::Inside(5.0, 5.0)
        );
        // Both upper corners taken: the lower left.
        let upper = fill(0.0, 600.0, 0.0, 120.0);
        assert_eq!(place(LEGEND, PLOT, &upper, &[]), Place::Inside(5.0, 355.0));
        // One point in each corner: outside, whatever the count in each.
        let corners: Vec<Rect> = [(20.0, 20.0), (580.0, 20.0), (20.0, 420.0), (580.0, 420.0)]
            .into_iter()
            .map(|p| around(p, 4.0))
            .collect();
        assert_eq!(place(LEGEND, PLOT, &corners, &[]), Place::Outside);
        // Among the corners clear of data, the one crossed by the fewest reference lines: a
        // vertical line through the left corners sends the legend to the lower right; one more
        // through the lower right, and a horizontal one along the bottom, leave the upper left.
        let line = [(100.0, 0.0, 100.0, 440.0)];
        assert_eq!(
            place(LEGEND, PLOT, &upper_right, &line),
            Place::Inside(445.0, 355.0)
        );
        let lines = [
            line[0],
            (500.0, 0.0, 500.0, 440.0),
            (0.0, 400.0, 600.0, 400.0),
        ];
        assert_eq!(
            place(LEGEND, PLOT, &upper_right, &lines),
            Place::Inside(5.0, 5.0)
        );
        // The same points give the same place every time.
        assert_eq!(
            place(LEGEND, PLOT, &upper, &[]),
            place(LEGEND, PLOT, &upper, &[])
        );
    }

    #[test]
    fn a_legend_too_big_for_the_plot_box_goes_outside() {
        assert_eq!(place((700.0, 20.0), PLOT, &[], &[]), Place::Outside);
        assert_eq!(place((100.0, 435.0), PLOT, &[], &[]), Place::Outside);
    }

    #[test]
    fn rectangles_overlap_when_they_share_a_pixel() {
        assert!(overlaps((0.0, 0.0, 10.0, 10.0), (10.0, 10.0, 20.0, 20.0)));
        assert!(!overlaps((0.0, 0.0, 10.0, 10.0), (10.5, 0.0, 20.0, 20.0)));
        // Corners given in either order (an error bar from its low end to its high end).
        assert!(overlaps((0.0, 0.0, 10.0, 10.0), (5.0, 30.0, 5.0, -30.0)));
    }
}
