//! Fonts, colours, colour maps, text sizes and the paper's symbols, shared by every figure.

use std::sync::Once;

use flocksweep_model::obs_table::{fraction_of, observable};
use flocksweep_model::params::param;
use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};
use plotters::style::{FontDesc, FontStyle, RGBColor, register_font};

/// DejaVu Sans (Bitstream Vera licence, `assets/DejaVuSans-LICENSE.txt`). It is embedded because
/// the ab_glyph text backend reads no system fonts, and it covers Greek, sub- and superscripts.
static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family every text is drawn in; SVG files name it, so viewers use their sans-serif.
pub(crate) const FONT: &str = "sans-serif";

/// Registers the embedded font once; every function that measures or draws text calls it.
pub(crate) fn init_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        assert!(
            register_font(FONT, FontStyle::Normal, DEJAVU_SANS).is_ok(),
            "the embedded DejaVu Sans parses"
        );
    });
}

/// Width in pixels of `text` at font size `size`.
pub(crate) fn text_width(text: &str, size: f64) -> f64 {
    init_fonts();
    FontDesc::new(FONT.into(), size, FontStyle::Normal)
        .box_size(text)
        .map_or(text.chars().count() as f64 * size * 0.55, |(w, _)| w as f64)
}

/// Text sizes in pixels, scaled with the canvas so a figure reads the same at any size.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sizes {
    /// Tick labels.
    pub(crate) tick: f64,
    /// Axis labels.
    pub(crate) label: f64,
    /// The title line.
    pub(crate) title: f64,
    /// Subtitles, legends and notes.
    pub(crate) note: f64,
    /// Line width of data lines.
    pub(crate) line: u32,
    /// Marker radius.
    pub(crate) marker: f64,
}

impl Sizes {
    /// Sizes for a canvas `width` pixels wide. At the 900 px reference printed one paper
    /// column wide (8.6 cm, so 1 px ≈ 0.27 pt), tick labels are 6 pt and axis labels 7 pt, the
    /// smallest sizes journals accept.
    pub(crate) fn for_width(width: u32) -> Sizes {
        let s = width as f64 / 900.0;
        Sizes {
            tick: (26.0 * s).max(10.0),
            label: (30.0 * s).max(11.0),
            title: (28.0 * s).max(11.0),
            note: (21.0 * s).max(9.0),
            line: ((2.5 * s).round() as u32).max(1),
            marker: (6.5 * s).max(2.5),
        }
    }
}

/// Black, for frames and text.
pub(crate) const INK: RGBColor = RGBColor(0, 0, 0);
/// Grey, for secondary text and missing cells.
pub(crate) const GREY: RGBColor = RGBColor(110, 110, 110);
/// Light grey: cells without data.
pub(crate) const NO_DATA: RGBColor = RGBColor(215, 215, 215);

/// A heatmap cell with no row yet (a running sweep's point not computed yet): paler than
/// [`NO_DATA`].
pub(crate) const NOT_COMPUTED: RGBColor = RGBColor(243, 243, 243);
/// The paper: λ2(G0) in pink.
pub(crate) const PINK: RGBColor = RGBColor(231, 41, 138);

/// Line colours, in MATLAB's default order as in the paper's figures (blue, red, yellow, …).
pub(crate) const SERIES: [RGBColor; 7] = [
    RGBColor(0, 114, 189),
    RGBColor(217, 83, 25),
    RGBColor(237, 177, 32),
    RGBColor(126, 47, 142),
    RGBColor(119, 172, 48),
    RGBColor(77, 190, 238),
    RGBColor(162, 20, 47),
];

/// Cluster colours of snapshots (tab10), assigned by cluster size, largest first.
pub(crate) const CLUSTERS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// A colour map for heatmaps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Cmap {
    /// Perceptually uniform, readable in grey scale.
    Viridis,
    /// Blue to dark red, as in the paper's Fig. 5.
    Jet,
}

impl Cmap {
    /// The colour at `t` ∈ [0, 1] (clamped; NaN gives the lowest colour).
    pub(crate) fn at(self, t: f64) -> RGBColor {
        let t = if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.0
        };
        match self {
            Cmap::Viridis => ViridisRGB.get_color(t),
            // plotters has no jet; this is MATLAB's piecewise-linear definition.
            Cmap::Jet => {
                let ch = |c: f64| ((1.5 - (4.0 * t - c).abs()).clamp(0.0, 1.0) * 255.0) as u8;
                RGBColor(ch(3.0), ch(2.0), ch(1.0))
            }
        }
    }
}

/// The paper's symbol of a parameter column, with its name: "interaction radius r".
pub(crate) fn param_label(name: &str) -> String {
    param(name).map_or_else(|| name.to_string(), |def| def.axis_label())
}

/// How legends and subtitles name a parameter: its symbol ("K", "t") where the symbol is its
/// spec name's letter or start, else the spec name with the symbol ("noise D_θ"), so that a
/// reader finds it in the spec.
pub(crate) fn param_symbol(name: &str) -> String {
    let Some(def) = param(name) else {
        return name.to_string();
    };
    let spelled = def.symbol.to_lowercase().replace(' ', "_");
    if name.starts_with(&spelled) {
        def.symbol.to_string()
    } else {
        format!("{name} {}", def.symbol)
    }
}

/// The paper's symbol of an observable or fraction (a `summary.parquet` base name), from its
/// row of [`flocksweep_model::OBSERVABLES`]; other names as they are.
pub(crate) fn obs_symbol(base: &str) -> &str {
    if let Some(def) = observable(base) {
        def.symbol
    } else if let Some((_, fraction)) = fraction_of(base) {
        fraction.symbol
    } else {
        base
    }
}

/// The axis label of an observable or fraction from its row of [`flocksweep_model::OBSERVABLES`], e.g.
/// "synchronization error θ_err"; the realization counts of `summary.parquet`; other names as
/// they are.
pub(crate) fn obs_label(base: &str) -> String {
    if let Some(def) = observable(base) {
        return def.axis_label();
    }
    if let Some((_, fraction)) = fraction_of(base) {
        return fraction.label.into();
    }
    match base {
        "realizations" => "realizations".into(),
        "failed" => "failed realizations".into(),
        other => other.into(),
    }
}

/// Exponent `e` in superscript digits: "⁻¹⁵".
pub(crate) fn superscript(e: i32) -> String {
    e.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => "⁰¹²³⁴⁵⁶⁷⁸⁹"
                .chars()
                .nth(d.to_digit(10).unwrap_or(0) as usize)
                .unwrap_or('?'),
        })
        .collect()
}

/// A number for titles and labels: `sig` significant digits, trailing zeros dropped, a true
/// minus sign, and m×10ⁿ outside [10⁻³, 10⁵).
pub(crate) fn fmt_num(v: f64, sig: usize) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return if v.is_nan() {
            "NaN".into()
        } else {
            "∞".into()
        };
    }
    let a = v.abs();
    let text = if (1e-3..1e5).contains(&a) {
        let decimals = (sig as i32 - 1 - a.log10().floor() as i32).max(0) as usize;
        trim_zeros(format!("{v:.decimals$}"))
    } else {
        let mut e = a.log10().floor() as i32;
        let mut m = v / 10f64.powi(e);
        let scale = 10f64.powi(sig as i32 - 1);
        m = (m * scale).round() / scale;
        if m.abs() >= 10.0 {
            m /= 10.0;
            e += 1;
        }
        let mantissa = trim_zeros(format!("{m:.prec$}", prec = sig.saturating_sub(1)));
        match mantissa.as_str() {
            "1" => format!("10{}", superscript(e)),
            "-1" => format!("-10{}", superscript(e)),
            _ => format!("{mantissa}×10{}", superscript(e)),
        }
    };
    text.replace('-', "−")
}

fn trim_zeros(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use flocksweep_model::{OBSERVABLES, obs_table};

    use super::*;

    #[test]
    fn numbers_are_formatted_for_people() {
        assert_eq!(fmt_num(0.0, 3), "0");
        assert_eq!(fmt_num(2.6, 3), "2.6");
        assert_eq!(fmt_num(0.263, 3), "0.263");
        assert_eq!(fmt_num(100.0, 3), "100");
        assert_eq!(fmt_num(-1.5, 3), "−1.5");
        assert_eq!(fmt_num(1e-5, 3), "10⁻⁵");
        assert_eq!(fmt_num(2.34e-9, 3), "2.34×10⁻⁹");
        assert_eq!(fmt_num(9.999e-7, 2), "10⁻⁶");
        assert_eq!(superscript(-15), "⁻¹⁵");
    }

    #[test]
    fn colour_maps_run_from_end_to_end() {
        assert_eq!(Cmap::Viridis.at(0.0), RGBColor(68, 1, 84));
        assert_eq!(Cmap::Viridis.at(1.0), RGBColor(254, 232, 37));
        assert_eq!(Cmap::Viridis.at(f64::NAN), RGBColor(68, 1, 84));
        let (lo, hi) = (Cmap::Jet.at(0.0), Cmap::Jet.at(1.0));
        assert!(lo.2 > 100 && lo.0 == 0, "jet starts blue: {lo:?}");
        assert!(hi.0 > 100 && hi.2 == 0, "jet ends dark red: {hi:?}");
    }

    /// Every label the figures use must be in the embedded font, or it draws as boxes.
    #[test]
    fn the_font_has_every_glyph_of_the_labels() {
        use ab_glyph::{Font, FontRef};
        let font = FontRef::try_from_slice(DEJAVU_SANS).unwrap();
        let mut texts: Vec<String> = Vec::new();
        for p in ["r", "k", "v", "noise", "n", "l", "dt", "t_end", "a", "b"] {
            texts.push(param_label(p));
            texts.push(param_symbol(p));
        }
        let fractions = obs_table::fractions().map(|(_, f)| f.column);
        for o in OBSERVABLES.iter().map(|d| d.name).chain(fractions) {
            texts.push(obs_label(o));
            texts.push(obs_symbol(o).to_string());
        }
        texts.push(superscript(-1234567890));
        texts.push("−×√θ_T ±·…–".into());
        for text in texts {
            // The font draws TeX literally: symbols are written with Unicode, as θ_err's and
            // λ₂'s are.
            assert!(
                !["^{", "_{", "\\"].iter().any(|tex| text.contains(tex)),
                "{text:?} holds TeX markup, drawn literally"
            );
            for c in text.chars() {
                assert_ne!(
                    font.glyph_id(c).0,
                    0,
                    "{c:?} of {text:?} is not in the font"
                );
            }
        }
    }
}
