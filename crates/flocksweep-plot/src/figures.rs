//! `flocksweep plot`: a sweep's figures from its `summary.parquet` alone, chosen by its axes.
//!
//! One file over 700 lines on purpose: the options (`PlotOptions`), the plan they make against a
//! summary's axes (`plan_heatmaps`, `plan_lines`) and the refusals that name a bad option are
//! one decision, read top to bottom; split, each refusal would sit apart from the choice it
//! guards. Which rows a laid-out figure draws (`--fix`, the axes held or settled by the others)
//! is `selection.rs`'s.

use std::path::{Path, PathBuf};

use flocksweep_model::obs_table::{Display, observable};
use flocksweep_model::params::param;

use crate::error::{PlotError, Result};
use crate::heatmap::{Guide, Heatmap, Layers};
use crate::lines::{Lines, Series, reference_label};
use crate::overlays::{
    OU_NOTE, Theory, check_log, ou_prediction, parse_lines, refuse_on_heatmap, refuse_on_lines,
};
use plotters::coord::Shift;
use plotters::prelude::{DrawingArea, DrawingBackend};

use crate::render::{Figure, Frame, save};
use crate::selection::{Drawn, Fix, Levels, Selection, Source, fixed_rows, parse_fixes, select};
use crate::style::{Cmap, fmt_num, param_label, param_symbol};
use crate::summary::{Axis, ErrorBars, Obs, Summary, index_of};

/// Which kind of figure to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Kind {
    /// Heatmaps for two many-valued axes, else line plots.
    Auto,
    /// One heatmap per observable over --x and --y.
    Heatmap,
    /// One line per value of --series, against --x.
    Lines,
}

/// Scale of the observable's axis or colour bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum ScaleArg {
    /// Logarithmic for θ_err (values span 10⁻¹⁵ to 1) and for C_a on heatmaps, linear
    /// otherwise.
    Auto,
    /// Logarithmic; values ≤ 0 are drawn at the bottom and counted in a note.
    Log,
    /// Linear.
    Linear,
}

/// Flags of `flocksweep plot`.
#[derive(Debug)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct PlotArgs {
    /// A sweep output folder (reads its summary.parquet; nothing is recomputed).
    pub dir: PathBuf,
    /// Observables to draw, one figure each (repeat or separate with commas): theta_err,
    /// clusters (C_a), spread, lambda2_g0, polarization, sync_fraction, …, or a statistic
    /// column such as theta_err_max [default: theta_err,clusters; radius for aggregation].
    #[cfg_attr(feature = "clap", arg(long, value_name = "OBS", value_delimiter = ','))]
    pub z: Vec<String>,
    /// Grid axis on the horizontal axis (r, k, v, noise, n, …) [default: the axis with the
    /// most values; for heatmaps, the one that is not r].
    #[cfg_attr(feature = "clap", arg(long, value_name = "PARAM"))]
    pub x: Option<String>,
    /// Grid axis on the vertical axis of heatmaps (implies --kind heatmap) [default: r].
    #[cfg_attr(feature = "clap", arg(long, value_name = "PARAM"))]
    pub y: Option<String>,
    /// Grid axis drawn as one line per value, a number or a text such as noise_scheme (implies
    /// --kind lines) [default: the axis with fewer values].
    #[cfg_attr(feature = "clap", arg(long, value_name = "PARAM"))]
    pub series: Option<String>,
    /// Figure kind; auto draws lines when one axis has at most 4 values and the other many.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "auto"))]
    pub kind: Kind,
    /// Scale of the observable.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "auto"))]
    pub scale: ScaleArg,
    /// Error bars of line plots.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "sem"))]
    pub errors: ErrorBars,
    /// Observable on a right-hand axis of line plots, or "none" [default: lambda2_g0 when x
    /// is r, as in the paper's Fig. 4].
    #[cfg_attr(feature = "clap", arg(long, value_name = "OBS"))]
    pub right: Option<String>,
    /// Hold a further grid axis at one of its values, e.g. --fix noise=0.04 or --fix
    /// noise_scheme=drift-d (repeatable) [default: its first value, unless the other axes
    /// settle it].
    #[cfg_attr(feature = "clap", arg(long, value_name = "PARAM=VALUE"))]
    pub fix: Vec<String>,
    /// Colour map of heatmaps.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "viridis"))]
    pub cmap: Cmap,
    /// Output folder [default: DIR/figures].
    #[cfg_attr(feature = "clap", arg(long, value_name = "DIR"))]
    pub out: Option<PathBuf>,
    /// Overlay on heatmaps: `computed` draws a dot at each point a refining sweep computed
    /// (read from mesh.parquet's level column).
    #[cfg_attr(feature = "clap", arg(long, value_enum, value_name = "WHAT"))]
    pub show: Option<Show>,
    /// A dashed grey horizontal line at Y on the left axis of line plots, labelled LABEL (or
    /// Y) above its right end, e.g. --hline "1e-3=paper's floor 10⁻³" (repeatable).
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "Y[=LABEL]", allow_hyphen_values = true)
    )]
    pub hline: Vec<String>,
    /// A dashed grey vertical line at X on line plots, labelled LABEL (or X) near the top,
    /// e.g. --vline "0.08=K_c = 2D" (repeatable).
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "X[=LABEL]", allow_hyphen_values = true)
    )]
    pub vline: Vec<String>,
    /// A prediction dashed over each line, in its colour: `ou`, the Ornstein–Uhlenbeck
    /// estimate of θ_err from each line's n, dt, noise and noise_scheme, at K > 0. Only on
    /// θ_err against k; without other flags it draws that line plot (--z theta_err --x k
    /// --kind lines).
    #[cfg_attr(feature = "clap", arg(long, value_enum, value_name = "THEORY"))]
    pub theory: Option<Theory>,
    /// The top of heatmaps' colour scale: larger values take the top colour and are counted
    /// in a note, e.g. --z theta_err_trend --zmax 1 to see where θ_err still fell, whatever
    /// the runs whose clusters changed in the window [default: the largest value drawn].
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "V", allow_hyphen_values = true)
    )]
    pub zmax: Option<f64>,
}

/// What `--show` overlays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Show {
    /// A dot at each computed point of a refining sweep's mesh.
    Computed,
}

impl PlotArgs {
    /// The flags of a plain `flocksweep plot DIR`.
    pub fn defaults(dir: &Path) -> PlotArgs {
        PlotArgs {
            dir: dir.to_path_buf(),
            z: Vec::new(),
            x: None,
            y: None,
            series: None,
            kind: Kind::Auto,
            scale: ScaleArg::Auto,
            errors: ErrorBars::Sem,
            right: None,
            fix: Vec::new(),
            cmap: Cmap::Viridis,
            out: None,
            show: None,
            hline: Vec::new(),
            vline: Vec::new(),
            theory: None,
            zmax: None,
        }
    }
}

/// What a figure plots against what.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Layout {
    /// A heatmap over x and y.
    Heatmap {
        /// Horizontal axis.
        x: String,
        /// Vertical axis.
        y: String,
    },
    /// Lines against x, one per series value.
    Lines {
        /// Horizontal axis.
        x: String,
        /// Series parameter, if any.
        series: Option<String>,
    },
}

/// A figure laid out, with its file stem and how a click on it picks a summary row.
pub(crate) struct Planned {
    /// File name without extension (`theta_err_k-r`).
    pub(crate) stem: String,
    /// The observable drawn (`theta_err`, `sync_fraction`), as `--z` names it.
    pub(crate) observable: String,
    /// The column drawn (`theta_err_mean`).
    pub(crate) column: String,
    /// The figure.
    pub(crate) drawing: Drawing,
    /// What a click on its plot box means.
    pub(crate) picking: Picking,
}

/// One of the two kinds of phase-diagram figure.
#[derive(Debug)]
pub(crate) enum Drawing {
    /// A heatmap over two axes.
    Heatmap(Heatmap),
    /// Lines against one axis.
    Lines(Lines),
}

impl Figure for Drawing {
    fn size(&self) -> (u32, u32) {
        match self {
            Drawing::Heatmap(h) => h.size(),
            Drawing::Lines(l) => l.size(),
        }
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<Frame> {
        match self {
            Drawing::Heatmap(h) => h.draw(area),
            Drawing::Lines(l) => l.draw(area),
        }
    }
}

/// How a click on a figure's plot box picks a row of the summary.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Picking {
    /// The cell under the click: the row whose `x` and `y` are the grid values nearest it.
    Cells {
        /// Horizontal axis.
        x: String,
        /// Vertical axis.
        y: String,
        /// The rows drawn (held axes at their values).
        rows: Vec<usize>,
    },
    /// The drawn point nearest the click, in the plot box's proportions.
    Points {
        /// Horizontal axis.
        x: String,
        /// The column on the left axis.
        column: String,
        /// The rows drawn.
        rows: Vec<usize>,
    },
}

/// Runs `flocksweep plot`: draws the figures the flags ask for and returns the paths written.
pub fn plot(args: &PlotArgs) -> Result<Vec<PathBuf>> {
    draw(args)
}

/// Draws the default figures of a finished sweep folder into `dir/figures/` and returns their
/// paths; `flocksweep sweep` calls it after writing summary.parquet. A sweep of a single
/// point has no figure.
pub fn default_figures(dir: &Path) -> Result<Vec<PathBuf>> {
    let summary = Summary::read(dir)?;
    if !summary.has_numeric_axis() {
        return Ok(Vec::new());
    }
    draw_summary(&summary, &PlotArgs::defaults(dir))
}

fn draw(args: &PlotArgs) -> Result<Vec<PathBuf>> {
    let summary = Summary::read(&args.dir)?;
    draw_summary(&summary, args)
}

/// Chooses the layout from the axes and the flags (already resolved to axis names): `axes`
/// are the candidates (each with the values the rows drawn hold), `linked(a, b)` whether two
/// axes go one to one (so that a second axis is never one that goes with the first). Text
/// axes are only ever the series.
pub(crate) fn choose_layout(
    axes: &[Axis],
    kind: Kind,
    (x, y, series): (Option<&str>, Option<&str>, Option<&str>),
    linked: &dyn Fn(&str, &str) -> bool,
) -> Result<Layout, String> {
    let count = |n: &str| axes.iter().find(|a| a.name == n).map_or(0, Axis::count);
    let is_text = |n: &str| axes.iter().any(|a| a.name == n && a.is_text());
    // Axes by number of values, most first; ties keep canonical order.
    let mut ranked: Vec<&str> = axes.iter().map(|a| a.name.as_str()).collect();
    ranked.sort_by_key(|n| std::cmp::Reverse(count(n)));
    let numeric: Vec<&str> = ranked.iter().copied().filter(|n| !is_text(n)).collect();
    // The first of `from` that is not taken and goes with no taken axis.
    let pick = |from: &[&str], taken: &[&str]| -> Option<String> {
        from.iter()
            .copied()
            .find(|n| !taken.contains(n) && !taken.iter().any(|t| linked(t, n)))
            .map(str::to_string)
    };
    let no_x = || {
        let texts: Vec<&str> = ranked.iter().copied().filter(|n| is_text(n)).collect();
        let text = if texts.is_empty() {
            String::new()
        } else {
            format!(" ({} has text values)", texts.join(", "))
        };
        format!("no numeric grid axis is left to draw along{text}; free one from --fix")
    };
    let kind = match (kind, y, series) {
        (Kind::Auto, Some(_), _) => Kind::Heatmap,
        (Kind::Auto, None, Some(_)) => Kind::Lines,
        (k, _, _) => k,
    };
    if kind == Kind::Heatmap && series.is_some() {
        return Err("--series draws line plots; give --y (or --kind heatmap) without it".into());
    }
    if kind == Kind::Lines && y.is_some() {
        return Err("--y draws heatmaps; use --series for line plots".into());
    }
    let kind = if kind == Kind::Auto {
        let a = x.map(str::to_string).or_else(|| pick(&numeric, &[]));
        let a = a.ok_or_else(no_x)?;
        match pick(&ranked, &[a.as_str()]) {
            Some(b) if !is_text(&b) => {
                let (big, small) = (count(&a).max(count(&b)), count(&a).min(count(&b)));
                if small <= 4 && big >= (2 * small).max(5) {
                    Kind::Lines
                } else {
                    Kind::Heatmap
                }
            }
            _ => Kind::Lines,
        }
    } else {
        kind
    };
    let same = |a: Option<&str>, b: Option<&str>| a.is_some() && a == b;
    if same(x, y) || same(x, series) {
        return Err("--x and --y/--series name the same axis".into());
    }
    if kind == Kind::Heatmap {
        let second = |taken: &str| {
            pick(&numeric, &[taken]).ok_or_else(|| {
                format!(
                    "a heatmap needs two numeric grid axes that vary apart, and this sweep has \
                     {} ({}); give --kind lines",
                    numeric.len(),
                    numeric.join(", ")
                )
            })
        };
        let (x, y) = match (x, y) {
            (Some(x), Some(y)) => (x.to_string(), y.to_string()),
            (Some(x), None) => (x.to_string(), second(x)?),
            (None, Some(y)) => (second(y)?, y.to_string()),
            (None, None) => {
                let a = pick(&numeric, &[]).ok_or_else(no_x)?;
                let b = second(&a)?;
                // The paper puts r on the vertical axis (Figs. 5 and 6).
                if a == "r" { (b, a) } else { (a, b) }
            }
        };
        return Ok(Layout::Heatmap { x, y });
    }
    let x = match x {
        Some(x) => x.to_string(),
        None => pick(&numeric, &series.into_iter().collect::<Vec<_>>()).ok_or_else(no_x)?,
    };
    // The other axis with the fewest values makes the fewest lines.
    let series = match series {
        Some(s) => Some(s.to_string()),
        None => ranked
            .iter()
            .rev()
            .find(|n| **n != x && !linked(&x, n))
            .map(|n| n.to_string()),
    };
    Ok(Layout::Lines { x, series })
}

/// The observables drawn without --z: the model's `default_plots` that hold a value.
fn default_obs(summary: &Summary) -> Vec<String> {
    summary
        .model
        .default_plots()
        .iter()
        .filter(|o| {
            summary
                .column(&format!("{o}_mean"))
                .is_some_and(|c| c.iter().any(Option::is_some))
        })
        .map(|o| o.to_string())
        .collect()
}

/// Whether `obs` is drawn on a log scale: as its row's [`Display`] says (θ_err always, C_a on
/// a heatmap) unless the flags choose.
fn use_log(obs: &Obs, scale: ScaleArg, heatmap: bool) -> bool {
    match scale {
        ScaleArg::Log => true,
        ScaleArg::Linear => false,
        ScaleArg::Auto => observable(&obs.base).is_some_and(|def| match def.display {
            Display::Log => true,
            Display::LogOnHeatmaps => heatmap,
            Display::Linear => false,
        }),
    }
}

/// The threshold marked on the figures of `obs` (θ_T for θ_err), where the sweep's model has
/// the observable.
fn threshold(summary: &Summary, obs: &Obs) -> Option<f64> {
    observable(&obs.base)
        .filter(|def| def.models.contains(summary.model))
        .and_then(|def| def.threshold)
}

/// Whether the parameter `name` acts on the sweep's model (the subtitle names only those, and
/// the r_c guide is drawn only where r moves the agents).
fn acts_on_model(summary: &Summary, name: &str) -> bool {
    param(name).is_some_and(|def| def.acts_on.contains(summary.model))
}

/// The subtitle: the sweep's name, the fixed parameters (the sweep's, then the axes the figure
/// holds at one value) and the realization count.
fn subtitle(summary: &Summary, sel: &Selection) -> String {
    let mut parts = vec![summary.name.clone()];
    let mut fixed = Vec::new();
    for p in ["n", "v", "r", "k", "noise", "t_end"] {
        if !acts_on_model(summary, p) {
            continue;
        }
        if let Some(v) = summary.fixed_value(p) {
            fixed.push(Summary::describe(p, v));
        }
    }
    fixed.extend(sel.held.iter().map(|h| {
        let value = summary.axis(&h.name).expect("an axis").describe(h.at);
        match h.source {
            Source::Fixed(Some(asked)) => {
                format!("{value} (the grid value nearest {})", fmt_num(asked, 6))
            }
            _ => value,
        }
    }));
    if !fixed.is_empty() {
        parts.push(fixed.join(", "));
    }
    if let Some((level, levels)) = summary.partial {
        parts.push(format!(
            "levels 0–{level} of 0–{levels} so far (the sweep is still running)"
        ));
    }
    if let Some((done, total)) = summary.running {
        parts.push(format!("{done} of {total} jobs so far"));
    }
    if let Some((lo, hi)) = summary.realizations() {
        parts.push(if lo == hi {
            format!("{lo} realization{}", if lo == 1.0 { "" } else { "s" })
        } else {
            format!("{lo}–{hi} realizations")
        });
    }
    parts.join(" · ")
}

/// The title of a figure that draws `what`: the part of the spec's description before its
/// first colon, where the presets name their experiment ("Fig. 8a: θ_err vs K …"), then
/// `what`. The rest of a description names the quantities of every figure of the sweep, so
/// it is left out, as is a description without a colon: either may name a quantity this
/// figure does not draw.
fn title(summary: &Summary, what: &str) -> String {
    match summary.description.split_once(": ") {
        Some((head, _)) if !head.trim().is_empty() => format!("{}: {what}", head.trim()),
        _ => what.to_string(),
    }
}

/// What a line plot draws: "θ_err against K, one line per noise D_θ, λ₂(G₀) on the right
/// axis".
fn lines_title(o: &Obs, right: Option<&Obs>, x: &str, series: Option<&str>) -> String {
    let mut what = format!("{} against {}", o.symbol, param_symbol(x));
    if let Some(s) = series {
        what.push_str(&format!(", one line per {}", param_symbol(s)));
    }
    if let Some(r) = right {
        what.push_str(&format!(", {} on the right axis", r.symbol));
    }
    what
}

/// The notes of the axes held at their first value, and of those that change with an axis
/// the figure is drawn along.
fn held_notes(summary: &Summary, sel: &Selection) -> Vec<String> {
    let held = sel.held.iter().filter_map(|h| match h.source {
        Source::First(count) => Some(format!(
            "{} held at {} (the first of its {count} values; choose with --fix {}=VALUE)",
            param_symbol(&h.name),
            summary.axis(&h.name).expect("an axis").show(h.at),
            h.name
        )),
        _ => None,
    });
    let along = sel.along.iter().map(|(a, d)| {
        let (a, d) = (param_symbol(a), param_symbol(d));
        format!("{a} changes with {d} (one {a} for each {d})")
    });
    held.chain(along).collect()
}

/// The file name's part for the axes fixed or held: `_noise0.04`, `_noise_scheme-drift-d`.
fn held_suffix(summary: &Summary, sel: &Selection) -> String {
    sel.held
        .iter()
        .filter(|h| h.source != Source::Settled)
        .map(|h| {
            let axis = summary.axis(&h.name).expect("an axis");
            if axis.is_text() {
                format!("_{}-{}", h.name, axis.texts[h.at])
            } else {
                format!("_{}{}", h.name, axis.values[h.at])
            }
        })
        .collect()
}

/// The λ2(G0) that defines r_c (paper Fig. 4): λ2 figures draw a line there.
const R_C_LAMBDA2: f64 = 0.1;

/// r_c, where the mean λ2(G0) first reaches 0.1 along r (paper Fig. 4), by linear
/// interpolation; None if it never crosses.
fn critical_radius(summary: &Summary, rows: &[usize]) -> Option<f64> {
    let r = summary.column("r")?;
    let l2 = summary.column(&format!("{}_mean", flocksweep_model::obs::LAMBDA2_G0))?;
    let rs = summary.axis("r")?;
    let mut mean = vec![(0.0, 0usize); rs.values.len()];
    for &i in rows {
        if let (Some(rv), Some(lv)) = (r[i], l2[i])
            && let Some(k) = index_of(&rs.values, rv)
        {
            mean[k].0 += lv;
            mean[k].1 += 1;
        }
    }
    let pts: Vec<(f64, f64)> = rs
        .values
        .iter()
        .zip(&mean)
        .filter(|(_, m)| m.1 > 0)
        .map(|(r, m)| (*r, m.0 / m.1 as f64))
        .collect();
    const LEVEL: f64 = R_C_LAMBDA2;
    pts.windows(2).find_map(|w| {
        let ((r0, a), (r1, b)) = (w[0], w[1]);
        (a < LEVEL && b >= LEVEL).then(|| r0 + (LEVEL - a) / (b - a) * (r1 - r0))
    })
}

fn draw_summary(summary: &Summary, args: &PlotArgs) -> Result<Vec<PathBuf>> {
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| summary.path.with_file_name("figures"));
    let mut paths = Vec::new();
    for fig in plan_figures(summary, args)? {
        for ext in ["png", "svg"] {
            let path = out_dir.join(format!("{}.{ext}", fig.stem));
            save(&fig.drawing, &path)?;
            paths.push(path);
        }
    }
    Ok(paths)
}

/// The figures the flags ask for, laid out but not yet drawn, each with how a click on it
/// picks a row of the summary.
pub(crate) fn plan_figures(summary: &Summary, args: &PlotArgs) -> Result<Vec<Planned>> {
    if !summary.has_numeric_axis() {
        return Err(PlotError::NothingVaries {
            path: summary.path.clone(),
            texts: summary.axes.iter().map(|a| a.name.clone()).collect(),
        });
    }
    let levels = Levels::new(summary);
    let fixes = parse_fixes(summary, &args.fix)?;
    let fixed = fixed_rows(&levels, &fixes)?;
    let layout = plan_layout(summary, args, &levels, &fixes, &fixed)?;
    let obs = observables(summary, args)?;
    match &layout {
        Layout::Heatmap { x, y } => {
            let drawn = Drawn {
                x,
                y: Some(y),
                series: None,
            };
            let sel = select(&levels, &drawn, &fixes, fixed)?;
            plan_heatmaps(summary, args, &obs, (x, y), &sel)
        }
        Layout::Lines { x, series } => {
            let series = series.as_deref();
            let drawn = Drawn { x, y: None, series };
            let sel = select(&levels, &drawn, &fixes, fixed)?;
            plan_lines(summary, args, &obs, (x, series), &sel)
        }
    }
}

/// The grid axis `--x` or `--y` names, which must have numbers to be drawn along.
fn along_axis(summary: &Summary, given: Option<&str>, flag: &str) -> Result<Option<String>> {
    let Some(given) = given else {
        return Ok(None);
    };
    let name = summary.param(given, flag)?;
    let axis = summary.axis(&name).expect("resolved to an axis");
    if !axis.is_text() {
        return Ok(Some(name));
    }
    let all: Vec<usize> = (0..axis.count()).collect();
    Err(PlotError::NotAnAxis {
        path: summary.path.clone(),
        flag: flag.to_string(),
        name: given.to_string(),
        why: format!(
            "{name}'s values are text ({}), so no axis is drawn along it; give --series {name} \
             for a line each, or --fix {name}={}",
            axis.list(&all),
            axis.texts[0]
        ),
        axes: summary.axis_names(),
    })
}

/// The layout the flags ask for, chosen among the axes that vary on the rows of the fixes.
fn plan_layout(
    summary: &Summary,
    args: &PlotArgs,
    levels: &Levels,
    fixes: &[Fix],
    fixed: &[usize],
) -> Result<Layout> {
    let x = along_axis(summary, args.x.as_deref(), "--x")?;
    let y = along_axis(summary, args.y.as_deref(), "--y")?;
    let series = args
        .series
        .as_deref()
        .map(|v| summary.param(v, "--series"))
        .transpose()?;
    // --theory ou is of θ_err against K: without other flags, that is the figure it draws.
    let theory = args.theory.is_some();
    let kind = match args.kind {
        Kind::Auto if theory && y.is_none() => Kind::Lines,
        kind => kind,
    };
    let k_free = summary.axis("k").is_some() && !fixes.iter().any(|f| f.name == "k");
    let x =
        x.or_else(|| (theory && k_free && series.as_deref() != Some("k")).then(|| "k".to_string()));
    let named = [x.as_deref(), y.as_deref(), series.as_deref()];
    for (at, name) in named.iter().enumerate() {
        if let Some(f) = name.and_then(|n| fixes.iter().find(|f| f.name == n)) {
            let axis = if at == 0 {
                "the x axis"
            } else {
                "an axis of the figure"
            };
            return Err(PlotError::Fix {
                path: summary.path.clone(),
                fix: f.given.clone(),
                problem: format!(
                    "{name} is drawn on {axis}; for the line at {given}, leave {name} out of \
                     --x, --y and --series",
                    name = f.name,
                    given = f.given
                ),
            });
        }
    }
    let live = levels.axes_over(fixed, fixes);
    choose_layout(&live, kind, (named[0], named[1], named[2]), &|a, b| {
        levels.linked(a, b, fixed)
    })
    .map_err(|message| PlotError::Layout {
        path: summary.path.clone(),
        message,
    })
}

/// The observables the flags ask for (`--z`, else θ_err for `--theory`, else the model's
/// defaults).
fn observables(summary: &Summary, args: &PlotArgs) -> Result<Vec<Obs>> {
    let obs_names = if args.z.is_empty() && args.theory.is_some() {
        vec![flocksweep_model::obs::THETA_ERR.name().to_string()]
    } else if args.z.is_empty() {
        default_obs(summary)
    } else {
        args.z.clone()
    };
    if obs_names.is_empty() {
        return Err(PlotError::NoDefaultObservable {
            path: summary.path.clone(),
            known: summary.observables(),
        });
    }
    obs_names
        .iter()
        .map(|n| summary.obs(n.trim(), args.errors))
        .collect()
}

/// One heatmap over `x` and `y` per observable.
fn plan_heatmaps(
    summary: &Summary,
    args: &PlotArgs,
    obs: &[Obs],
    (x, y): (&str, &str),
    sel: &Selection,
) -> Result<Vec<Planned>> {
    refuse_on_heatmap(summary, (&args.hline, &args.vline, args.theory), (x, y))?;
    Ok(obs
        .iter()
        .map(|o| Planned {
            stem: format!("{}_{x}-{y}{}", stem_of(o), held_suffix(summary, sel)),
            observable: o.base.clone(),
            column: o.column.clone(),
            drawing: Drawing::Heatmap(heatmap(summary, args, o, (x, y), sel)),
            picking: Picking::Cells {
                x: x.to_string(),
                y: y.to_string(),
                rows: sel.rows.clone(),
            },
        })
        .collect())
}

/// One line plot against `x` per observable, a line per value of `series`.
fn plan_lines(
    summary: &Summary,
    args: &PlotArgs,
    obs: &[Obs],
    (x, series): (&str, Option<&str>),
    sel: &Selection,
) -> Result<Vec<Planned>> {
    refuse_on_lines(summary, args.zmax, x)?;
    let right = match args.right.as_deref() {
        Some("none") => None,
        Some(name) => Some(summary.obs(name, args.errors)?),
        None if x == "r"
            && summary
                .column(&format!("{}_mean", flocksweep_model::obs::LAMBDA2_G0))
                .is_some() =>
        {
            Some(summary.obs(flocksweep_model::obs::LAMBDA2_G0.name(), args.errors)?)
        }
        None => None,
    };
    let by = series.map_or(String::new(), |s| format!("_by_{s}"));
    obs.iter()
        .map(|o| {
            let right = right.as_ref().filter(|r| r.column != o.column);
            let mut drawing = lines(summary, args, o, right, (x, series), sel);
            add_overlays(summary, args, o, x, &mut drawing, &sel.groups)?;
            Ok(Planned {
                stem: format!("{}_vs_{x}{by}{}", stem_of(o), held_suffix(summary, sel)),
                observable: o.base.clone(),
                column: o.column.clone(),
                drawing: Drawing::Lines(drawing),
                picking: Picking::Points {
                    x: x.to_string(),
                    column: o.column.clone(),
                    rows: sel.rows.clone(),
                },
            })
        })
        .collect()
}

/// Adds the `--hline`s, `--vline`s and `--theory` prediction to the line plot `lines` of `o`
/// against `x`, whose lines draw `groups`, or refuses what it cannot draw.
fn add_overlays(
    summary: &Summary,
    args: &PlotArgs,
    o: &Obs,
    x: &str,
    lines: &mut Lines,
    groups: &[(String, Vec<usize>)],
) -> Result<()> {
    let (x_log, y_log) = lines.log_axes();
    lines.hlines = parse_lines(summary, "--hline", &args.hline)?;
    check_log(
        summary,
        "--hline",
        &lines.hlines,
        &args.hline,
        (y_log, "left axis"),
    )?;
    lines.vlines = parse_lines(summary, "--vline", &args.vline)?;
    let x_axis = format!("{} axis", param_symbol(x));
    check_log(
        summary,
        "--vline",
        &lines.vlines,
        &args.vline,
        (x_log, &x_axis),
    )?;
    if let Some(Theory::Ou) = args.theory {
        let named: Vec<(String, Vec<usize>)> = groups
            .iter()
            .map(|(label, rows)| {
                let label = if label.is_empty() { &o.symbol } else { label };
                (label.clone(), rows.clone())
            })
            .collect();
        lines.prediction = Some(ou_prediction(summary, o, x, &named, x_log)?);
        lines.notes.insert(0, OU_NOTE.to_string());
    }
    Ok(())
}

fn stem_of(o: &Obs) -> String {
    if o.column == format!("{}_mean", o.base) {
        o.base.clone()
    } else {
        o.column.clone()
    }
}

fn heatmap(
    summary: &Summary,
    args: &PlotArgs,
    o: &Obs,
    (x, y): (&str, &str),
    sel: &Selection,
) -> Heatmap {
    let rows = &sel.rows;
    let xs = summary.axis(x).expect("an axis").values.clone();
    let ys = summary.axis(y).expect("an axis").values.clone();
    let (xc, yc) = (
        summary.column(x).expect("axis column"),
        summary.column(y).expect("axis column"),
    );
    let zc = summary.column(&o.column).expect("resolved column");
    let mut z = vec![None; xs.len() * ys.len()];
    let mut absent = vec![true; z.len()];
    // A row that says none of its realizations has finished (a running sweep's summary
    // holds every point) is as absent as a missing one; a table without the counts (a mesh)
    // says nothing of the kind.
    let count = |name: &str, i: usize| summary.column(name).map(|c| c[i].unwrap_or(0.0));
    for &i in rows {
        if let (Some(xv), Some(yv)) = (xc[i], yc[i])
            && let (Some(ix), Some(iy)) = (index_of(&xs, xv), index_of(&ys, yv))
        {
            z[iy * xs.len() + ix] = zc[i];
            absent[iy * xs.len() + ix] = count("realizations", i) == Some(0.0)
                && count("failed", i).is_none_or(|f| f == 0.0);
        }
    }
    let log = use_log(o, args.scale, true);
    let mut notes = Vec::new();
    let threshold = threshold(summary, o);
    let guide = if acts_on_model(summary, "r") && (x == "r" || y == "r") {
        critical_radius(summary, rows).map(|rc| Guide {
            vertical: x == "r",
            value: rc,
            label: format!("r_c = {}", fmt_num(rc, 3)),
        })
    } else {
        None
    };
    // The contour is noted only where one is drawn.
    let contour = threshold.filter(|&t| crate::heatmap::crosses(&z, xs.len(), t));
    match (threshold, contour, &guide) {
        (_, Some(t), Some(_)) => notes.push(format!(
            "solid line: θ_err = θ_T = {}; dashed: r_c, where λ₂(G₀) reaches 0.1",
            fmt_num(t, 2)
        )),
        (_, Some(t), None) => notes.push(format!("white line: θ_err = θ_T = {}", fmt_num(t, 2))),
        (Some(t), None, g) => notes.push(format!(
            "θ_err never crosses θ_T = {} here{}",
            fmt_num(t, 2),
            if g.is_some() {
                "; dashed line: r_c, where λ₂(G₀) reaches 0.1"
            } else {
                ""
            }
        )),
        (None, _, Some(_)) => notes.push("dashed line: r_c, where λ₂(G₀) reaches 0.1".into()),
        (None, _, None) => {}
    }
    notes.extend(held_notes(summary, sel));
    let dots = if args.show == Some(Show::Computed) {
        computed_dots(summary, x, y, rows, &mut notes)
    } else {
        Vec::new()
    };
    let what = format!(
        "{} over {} and {}",
        o.symbol,
        param_symbol(x),
        param_symbol(y)
    );
    Heatmap {
        title: title(summary, &what),
        subtitle: subtitle(summary, sel),
        x_label: param_label(x),
        y_label: param_label(y),
        z_label: o.label.clone(),
        xs,
        ys,
        z,
        absent,
        running: summary.running.is_some(),
        log,
        cmap: args.cmap,
        threshold,
        guide,
        notes,
        dots,
        zmax: args.zmax,
        layers: Layers::All,
    }
}

/// A refining sweep's computed points of the plane (`--show computed`), from mesh.parquet's
/// `level` (null where a point was filled in), with their note.
fn computed_dots(
    summary: &Summary,
    x: &str,
    y: &str,
    rows: &[usize],
    notes: &mut Vec<String>,
) -> Vec<(f64, f64)> {
    let Some(levels) = summary.column("level") else {
        return Vec::new();
    };
    let (xc, yc) = (
        summary.column(x).expect("axis column"),
        summary.column(y).expect("axis column"),
    );
    let dots: Vec<(f64, f64)> = rows
        .iter()
        .filter(|&&i| levels[i].is_some())
        .filter_map(|&i| Some((xc[i]?, yc[i]?)))
        .collect();
    notes.push(format!(
        "dots: the {} of {} points computed; the rest filled from their cell's corners",
        dots.len(),
        rows.len()
    ));
    dots
}

/// A line's point: x, y and its error bar's half-length.
type Point = (f64, f64, Option<f64>);

/// The points of `o` against `x` over `rows`, ascending in x, and which of them a refined
/// line filled rather than computed (its mesh's `level` is null there; empty for a table
/// without levels).
fn points_of(summary: &Summary, o: &Obs, x: &str, rows: &[usize]) -> (Vec<Point>, Vec<bool>) {
    let xc = summary.column(x).expect("axis column");
    let yc = summary.column(&o.column).expect("resolved column");
    let levels = summary.column("level");
    let mut pts: Vec<(Point, bool)> = rows
        .iter()
        .filter_map(|&i| {
            let filled = levels.is_some_and(|l| l[i].is_none());
            let bar = if filled {
                None
            } else {
                bar_half(summary, o, i)
            };
            Some(((xc[i]?, yc[i]?, bar), filled))
        })
        .collect();
    pts.sort_by(|a, b| a.0.0.total_cmp(&b.0.0));
    let filled = if levels.is_some() {
        pts.iter().map(|p| p.1).collect()
    } else {
        Vec::new()
    };
    (pts.into_iter().map(|p| p.0).collect(), filled)
}

/// Half the error bar of `o` at row `i`: its `err` column (sem or std over realizations),
/// else, on a refining sweep's mesh, half the computed node's own interval of the mean
/// (`<column>_lo` to `<column>_hi`, symmetric about it: x̄ ± t·sem).
fn bar_half(summary: &Summary, o: &Obs, i: usize) -> Option<f64> {
    if let Some(e) = o.err.as_deref().and_then(|e| summary.column(e)) {
        return e[i];
    }
    let (lo, hi) = o.bounds.as_ref()?;
    Some((summary.column(hi)?[i]? - summary.column(lo)?[i]?) / 2.0)
}

/// The right-hand series (λ2(G0)), averaged over the series: per x, the mean of the rows
/// computed there, if any, else of the filled ones (then drawn as filled: the line alone).
fn right_series(summary: &Summary, r: &Obs, x: &str, rows: &[usize]) -> Series {
    let (pts, filled) = points_of(summary, r, x, rows);
    let mut merged: Vec<(Point, bool, usize)> = Vec::new();
    for (i, (px, py, pe)) in pts.into_iter().enumerate() {
        let fill = filled.get(i).copied().unwrap_or(false);
        match merged.last_mut() {
            Some(last) if last.0.0 == px => {
                if last.1 && !fill {
                    *last = ((px, py, pe), false, 1);
                } else if last.1 == fill {
                    last.0.1 += py;
                    last.0.2 = last.0.2.zip(pe).map(|(a, b)| a + b);
                    last.2 += 1;
                }
            }
            _ => merged.push(((px, py, pe), fill, 1)),
        }
    }
    let points = merged
        .iter()
        .map(|&((px, py, pe), _, n)| (px, py / n as f64, pe.map(|e| e / n as f64)))
        .collect();
    let filled = if filled.is_empty() {
        Vec::new()
    } else {
        merged.iter().map(|m| m.1).collect()
    };
    Series {
        label: r.symbol.clone(),
        points,
        filled,
    }
}

/// A refined line's mesh: how much of it was computed (`level` is null where filled).
fn computed_note(summary: &Summary, rows: &[usize]) -> Option<String> {
    let levels = summary.column("level")?;
    let computed = rows.iter().filter(|&&i| levels[i].is_some()).count();
    (computed < rows.len()).then(|| {
        format!(
            "markers: the {computed} of {} points computed (the line alone: filled)",
            rows.len()
        )
    })
}

fn lines(
    summary: &Summary,
    args: &PlotArgs,
    o: &Obs,
    right: Option<&Obs>,
    (x, series): (&str, Option<&str>),
    sel: &Selection,
) -> Lines {
    let rows = &sel.rows;
    let all: Vec<Series> = sel
        .groups
        .iter()
        .map(|(label, sub)| {
            let (points, filled) = points_of(summary, o, x, sub);
            Series {
                label: if label.is_empty() {
                    o.symbol.clone()
                } else {
                    label.clone()
                },
                points,
                filled,
            }
        })
        .collect();
    // The right-hand observable is averaged over the series: λ2(G0) depends on the initial
    // condition and r only, so with common seeding every series has the same values.
    // λ2(G0) on a log axis, where its r_c criterion 0.1 shows as a line (it spans 0 and
    // 10⁻³ to N; on a linear axis 0.1 is the bottom edge).
    let lambda2 = right.is_some_and(|r| r.base == flocksweep_model::obs::LAMBDA2_G0.name());
    let right_reference = lambda2.then(|| {
        (
            R_C_LAMBDA2,
            format!("λ₂ = {} (r_c)", fmt_num(R_C_LAMBDA2, 2)),
        )
    });
    let right_obs = right;
    let right = right.map(|r| (r.label.clone(), right_series(summary, r, x, rows)));
    let log = use_log(o, args.scale, false);
    let reference = threshold(summary, o)
        .filter(|_| log)
        .map(|t| (t, reference_label("θ_T", t)));
    let mut notes = Vec::new();
    // Say what the bars are only where some are drawn (one realization has none).
    let bars = all.iter().any(|s| {
        s.points
            .iter()
            .any(|p| p.2.is_some_and(|e| e.is_finite() && e > 0.0))
    });
    if (o.err.is_some() || o.bounds.is_some()) && bars {
        notes.push(if o.err.is_some() {
            format!(
                "error bars: {} over realizations",
                match args.errors {
                    ErrorBars::Std => "standard deviation",
                    _ => "standard error of the mean",
                }
            )
        } else {
            "error bars: each computed point's interval of the mean (mesh.parquet's _lo to _hi)"
                .to_string()
        });
    }
    notes.extend(computed_note(summary, rows));
    notes.extend(held_notes(summary, sel));
    Lines {
        title: title(summary, &lines_title(o, right_obs, x, series)),
        subtitle: subtitle(summary, sel),
        x_label: param_label(x),
        y_label: o.label.clone(),
        log,
        series: all,
        right,
        right_log: lambda2,
        right_reference,
        reference,
        hlines: Vec::new(),
        vlines: Vec::new(),
        prediction: None,
        notes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::{render_rgb, render_svg};
    use crate::style::GREY;
    use crate::testutil::{Pixels, bad_message, read_png, write_summary, write_summary_described};
    use flocksweep_model::{NoiseScheme, obs};

    fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
            .collect()
    }

    fn names(paths: &[PathBuf]) -> Vec<String> {
        paths
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    }

    #[test]
    fn two_many_valued_axes_give_heatmaps_of_theta_err_and_c_a() {
        let dir = tempfile::tempdir().unwrap();
        write_summary(
            dir.path(),
            &[("r", linspace(0.5, 5.0, 10)), ("k", linspace(0.0, 2.0, 8))],
        );
        let paths = default_figures(dir.path()).unwrap();
        assert_eq!(
            names(&paths),
            [
                "theta_err_k-r.png",
                "theta_err_k-r.svg",
                "clusters_k-r.png",
                "clusters_k-r.svg"
            ]
        );
        for p in &paths {
            assert!(p.starts_with(dir.path().join("figures")), "{}", p.display());
            if p.extension().unwrap() == "png" {
                let img = read_png(p);
                img.assert_drawn(&p.display().to_string());
                // The title is text: dark pixels in the top rows show the font renders.
                assert!(
                    img.dark_in_rows(0, 45) > 300,
                    "no title text in {}",
                    p.display()
                );
            } else {
                let svg = std::fs::read_to_string(p).unwrap();
                assert!(svg.len() > 10_000, "{}: {} bytes", p.display(), svg.len());
                // The title says what the figure draws; the description has no colon, so
                // none of it is in the title (it may name what this figure does not draw).
                assert!(svg.contains(" over K and r"), "title in {}", p.display());
                assert!(
                    !svg.contains("A made-up sweep for tests"),
                    "{}",
                    p.display()
                );
                assert!(svg.contains("interaction radius r") && svg.contains("coupling K"));
                assert!(
                    svg.matches("<rect").count() >= 80,
                    "cells in {}",
                    p.display()
                );
            }
        }
    }

    #[test]
    fn an_axis_with_few_values_becomes_the_series_of_line_plots() {
        let dir = tempfile::tempdir().unwrap();
        write_summary(
            dir.path(),
            &[("r", linspace(0.4, 5.0, 12)), ("k", vec![0.05, 0.2])],
        );
        let paths = default_figures(dir.path()).unwrap();
        assert_eq!(
            names(&paths),
            [
                "theta_err_vs_r_by_k.png",
                "theta_err_vs_r_by_k.svg",
                "clusters_vs_r_by_k.png",
                "clusters_vs_r_by_k.svg"
            ]
        );
        let img = read_png(&paths[0]);
        img.assert_drawn("theta_err lines");
        let svg = std::fs::read_to_string(&paths[1]).unwrap();
        assert!(
            svg.contains("K = 0.05") && svg.contains("K = 0.2"),
            "legend"
        );
        assert!(svg.contains("λ₂(G₀)"), "the right-hand λ2 axis");
    }

    #[test]
    fn flags_choose_observables_axes_and_the_output_folder() {
        let dir = tempfile::tempdir().unwrap();
        write_summary(
            dir.path(),
            &[
                ("r", linspace(0.5, 3.0, 6)),
                ("k", linspace(0.0, 2.0, 5)),
                ("noise", vec![0.0, 0.04]),
            ],
        );
        let out = dir.path().join("elsewhere");
        let args = PlotArgs {
            z: vec![obs::SPREAD.name().into(), obs::POLARIZATION.name().into()],
            x: Some("K".into()),
            series: Some("D".into()),
            fix: vec!["r=2".into()],
            right: Some("none".into()),
            out: Some(out.clone()),
            ..PlotArgs::defaults(dir.path())
        };
        let paths = draw(&args).unwrap();
        assert_eq!(
            names(&paths),
            [
                "spread_vs_k_by_noise_r2.png",
                "spread_vs_k_by_noise_r2.svg",
                "polarization_vs_k_by_noise_r2.png",
                "polarization_vs_k_by_noise_r2.svg"
            ]
        );
        assert!(paths.iter().all(|p| p.starts_with(&out)));
        read_png(&paths[0]).assert_drawn("spread lines");

        // Without --fix the third axis is held at its first value, and the figure says so.
        let args = PlotArgs {
            z: vec![format!("{}_max", obs::THETA_ERR)],
            ..PlotArgs::defaults(dir.path())
        };
        let paths = draw(&args).unwrap();
        assert_eq!(names(&paths)[0], "theta_err_max_k-r_noise0.png");
        let svg = std::fs::read_to_string(&paths[1]).unwrap();
        assert!(svg.contains("held at 0"), "note about the held axis");
        read_png(&paths[0]).assert_drawn("theta_err_max heatmap");
    }

    #[test]
    fn a_single_axis_gives_lines_and_a_single_point_nothing() {
        let dir = tempfile::tempdir().unwrap();
        write_summary(dir.path(), &[("k", linspace(0.0, 2.0, 9))]);
        let paths = default_figures(dir.path()).unwrap();
        assert_eq!(names(&paths)[0], "theta_err_vs_k.png");
        read_png(&paths[0]).assert_drawn("single-axis lines");

        let one = tempfile::tempdir().unwrap();
        write_summary(one.path(), &[]);
        assert!(default_figures(one.path()).unwrap().is_empty());
        let msg = bad_message(draw(&PlotArgs::defaults(one.path())).unwrap_err());
        assert!(msg.contains("no parameter varies"), "{msg}");
    }

    #[test]
    fn bad_input_names_the_file_the_flag_and_the_value() {
        let dir = tempfile::tempdir().unwrap();
        let missing = bad_message(draw(&PlotArgs::defaults(dir.path())).unwrap_err());
        assert!(missing.contains("summary.parquet: not found"), "{missing}");

        write_summary(
            dir.path(),
            &[("r", linspace(0.5, 3.0, 6)), ("k", linspace(0.0, 2.0, 5))],
        );
        let try_args = |args: PlotArgs| bad_message(draw(&args).unwrap_err());
        let msg = try_args(PlotArgs {
            z: vec!["nope".into()],
            ..PlotArgs::defaults(dir.path())
        });
        assert!(
            msg.contains("summary.parquet: --z nope: no such observable"),
            "{msg}"
        );
        assert!(
            msg.contains(obs::THETA_ERR.name()) && msg.contains(obs::CLUSTERS.name()),
            "{msg}"
        );
        let msg = try_args(PlotArgs {
            x: Some("v".into()),
            ..PlotArgs::defaults(dir.path())
        });
        assert!(msg.contains("--x v: v is fixed at 0.1"), "{msg}");
        assert!(msg.contains("axes are: r, k"), "{msg}");
        let msg = try_args(PlotArgs {
            fix: vec!["r=2.2".into()],
            kind: Kind::Lines,
            x: Some("k".into()),
            series: Some("r".into()),
            ..PlotArgs::defaults(dir.path())
        });
        assert!(msg.contains("r is drawn on an axis"), "{msg}");
        let three = tempfile::tempdir().unwrap();
        write_summary(
            three.path(),
            &[
                ("r", vec![1.0, 2.0]),
                ("k", vec![0.0, 1.0]),
                ("noise", vec![0.0, 0.04]),
            ],
        );
        // --fix on the axis a line plot would draw as its series draws the one line there.
        let summary = Summary::read(three.path()).unwrap();
        let planned = plan_figures(
            &summary,
            &PlotArgs {
                kind: Kind::Lines,
                x: Some("r".into()),
                fix: vec!["k=0.9".into(), "noise=0.04".into()],
                ..PlotArgs::defaults(three.path())
            },
        )
        .unwrap();
        let Drawing::Lines(one) = &planned[0].drawing else {
            panic!("a line plot");
        };
        assert_eq!(one.series.len(), 1);
        assert!(
            one.subtitle.contains("K = 1 (the grid value nearest 0.9)"),
            "{}",
            one.subtitle
        );
        // A value between grid values draws the nearest, and the subtitle says so.
        let levels = Levels::new(&summary);
        let fixes = parse_fixes(&summary, &["noise=0.05".into()]).unwrap();
        assert_eq!((fixes[0].at, fixes[0].asked), (1, Some(0.05)));
        let drawn = Drawn {
            x: "r",
            y: Some("k"),
            series: None,
        };
        let rows = fixed_rows(&levels, &fixes).unwrap();
        let sel = select(&levels, &drawn, &fixes, rows).unwrap();
        let sub = subtitle(&summary, &sel);
        assert!(sub.contains("(the grid value nearest 0.05)"), "{sub}");
        assert!(
            draw(&PlotArgs {
                fix: vec!["noise=0.05".into()],
                ..PlotArgs::defaults(three.path())
            })
            .is_ok()
        );
    }

    /// The paper's Fig. 5 is a 100 × 100 mesh: regenerating both heatmaps (PNG and SVG) must
    /// stay interactive. The bound is loose so that slow machines pass; it catches a drawing
    /// cost that grows faster than the cell count.
    #[test]
    fn a_100_by_100_diagram_is_drawn_quickly() {
        let dir = tempfile::tempdir().unwrap();
        write_summary(
            dir.path(),
            &[
                ("r", linspace(0.5, 5.0, 100)),
                ("k", linspace(0.0, 2.0, 100)),
            ],
        );
        let start = std::time::Instant::now();
        let paths = default_figures(dir.path()).unwrap();
        let took = start.elapsed();
        assert_eq!(paths.len(), 4);
        read_png(&paths[0]).assert_drawn("100 × 100 heatmap");
        assert!(took.as_secs_f64() < 10.0, "took {took:?}");
    }

    fn axes(spec: &[(&str, usize)]) -> Vec<Axis> {
        spec.iter()
            .map(|(n, k)| Axis {
                name: n.to_string(),
                values: (0..*k).map(|i| i as f64).collect(),
                texts: Vec::new(),
            })
            .collect()
    }

    fn heat(x: &str, y: &str) -> Layout {
        Layout::Heatmap {
            x: x.into(),
            y: y.into(),
        }
    }

    fn lines(x: &str, s: Option<&str>) -> Layout {
        Layout::Lines {
            x: x.into(),
            series: s.map(Into::into),
        }
    }

    /// The layout of `axes` for the flags, no two axes linked.
    fn choose(
        axes: &[Axis],
        kind: Kind,
        x: Option<&str>,
        y: Option<&str>,
        series: Option<&str>,
    ) -> Result<Layout, String> {
        choose_layout(axes, kind, (x, y, series), &|_, _| false)
    }

    #[test]
    fn layouts_follow_the_axes() {
        let auto = |a: &[(&str, usize)]| choose(&axes(a), Kind::Auto, None, None, None);
        assert_eq!(auto(&[("r", 12)]), Ok(lines("r", None)));
        assert_eq!(auto(&[("r", 12), ("k", 10)]), Ok(heat("k", "r")));
        assert_eq!(auto(&[("v", 20), ("r", 20)]), Ok(heat("v", "r")));
        assert_eq!(auto(&[("r", 30), ("k", 2)]), Ok(lines("r", Some("k"))));
        assert_eq!(
            auto(&[("k", 40), ("noise", 3)]),
            Ok(lines("k", Some("noise")))
        );
        assert_eq!(auto(&[("r", 3), ("k", 3)]), Ok(heat("k", "r")));
        assert_eq!(auto(&[("k", 6), ("noise", 5)]), Ok(heat("k", "noise")));
        assert_eq!(
            choose(
                &axes(&[("r", 12), ("k", 10)]),
                Kind::Auto,
                None,
                None,
                Some("k")
            ),
            Ok(lines("r", Some("k")))
        );
        assert_eq!(
            choose(
                &axes(&[("r", 12), ("k", 10)]),
                Kind::Auto,
                Some("r"),
                Some("k"),
                None
            ),
            Ok(heat("r", "k"))
        );
        assert_eq!(
            choose(
                &axes(&[("r", 12), ("k", 2)]),
                Kind::Lines,
                Some("k"),
                None,
                None
            ),
            Ok(lines("k", Some("r")))
        );
        assert!(choose(&axes(&[("r", 12)]), Kind::Heatmap, None, None, None).is_err());
    }

    /// The line plot planned for `args` (the first figure), with its pixels and frame.
    fn rendered(args: &PlotArgs) -> (Lines, Pixels, Frame) {
        let summary = Summary::read(&args.dir).unwrap();
        let planned = plan_figures(&summary, args).unwrap();
        let Drawing::Lines(lines) = &planned[0].drawing else {
            panic!("a line plot");
        };
        let (w, h) = lines.size();
        let rgb = render_rgb(lines).unwrap();
        let frame = render_svg(lines).unwrap().1;
        let pixels = Pixels {
            width: w,
            height: h,
            rgb,
        };
        (lines.clone(), pixels, frame)
    }

    /// The share of grey (reference-line) pixels in the plot box's pixel row at value `v` of
    /// the left axis.
    fn grey_row(pixels: &Pixels, frame: &Frame, v: f64) -> f64 {
        let y = frame.pixel(0.0, frame.y.frac(v)).1.round() as u32;
        let (x0, x1) = (frame.x_px.0 as u32 + 2, frame.x_px.1 as u32 - 2);
        // The line is a pixel or two wide: the row at its centre, or the one beside it.
        (y - 1..=y + 1)
            .map(|row| pixels.share_of([GREY.0, GREY.1, GREY.2], (x0, row), (x1, row)))
            .fold(0.0, f64::max)
    }

    fn grey_column(pixels: &Pixels, frame: &Frame, v: f64) -> f64 {
        let x = frame.pixel(frame.x.frac(v), 0.0).0.round() as u32;
        let (y0, y1) = (frame.y_px.0 as u32 + 2, frame.y_px.1 as u32 - 2);
        (x - 1..=x + 1)
            .map(|col| pixels.share_of([GREY.0, GREY.1, GREY.2], (col, y0), (col, y1)))
            .fold(0.0, f64::max)
    }

    #[test]
    fn an_hline_is_a_dashed_grey_row_at_its_value_on_log_and_linear_axes() {
        let dir = tempfile::tempdir().unwrap();
        write_summary(
            dir.path(),
            &[("noise", vec![0.01, 0.04]), ("k", linspace(0.0, 2.0, 9))],
        );
        // θ_err on its log axis: a dashed line at 10⁻³ (about half its pixels grey: dashes),
        // none a decade away.
        let args = PlotArgs {
            z: vec![obs::THETA_ERR.name().into()],
            hline: vec!["1e-3=paper's floor 10⁻³".into()],
            ..PlotArgs::defaults(dir.path())
        };
        let (lines, pixels, frame) = rendered(&args);
        assert!(frame.y.log);
        assert_eq!(lines.hlines, [(1e-3, "paper's floor 10⁻³".to_string())]);
        let on = grey_row(&pixels, &frame, 1e-3);
        assert!((0.3..0.8).contains(&on), "share of grey on the line: {on}");
        assert!(grey_row(&pixels, &frame, 1e-2) < 0.05);
        let svg = render_svg(&lines).unwrap().0;
        assert!(svg.contains("floor 10⁻³"), "its label");
        // Polarization on its linear axis, labelled with its value where no label is given.
        let args = PlotArgs {
            z: vec![obs::POLARIZATION.name().into()],
            hline: vec!["0.5".into()],
            ..PlotArgs::defaults(dir.path())
        };
        let (lines, pixels, frame) = rendered(&args);
        assert!(!frame.y.log);
        assert_eq!(lines.hlines, [(0.5, "0.5".to_string())]);
        assert!(grey_row(&pixels, &frame, 0.5) > 0.3);
        // A value below the axis's range widens it.
        let args = PlotArgs {
            z: vec![obs::POLARIZATION.name().into()],
            hline: vec!["-0.25=below".into()],
            ..PlotArgs::defaults(dir.path())
        };
        let (_, pixels, frame) = rendered(&args);
        assert!(frame.y.lo < -0.25);
        assert!(grey_row(&pixels, &frame, -0.25) > 0.3);
    }

    #[test]
    fn a_vline_is_a_dashed_grey_column_at_its_value() {
        let dir = tempfile::tempdir().unwrap();
        write_summary(
            dir.path(),
            &[("noise", vec![0.01, 0.04]), ("k", linspace(0.0, 2.0, 9))],
        );
        let args = PlotArgs {
            z: vec![obs::THETA_ERR.name().into()],
            vline: vec!["0.08=K_c = 2D".into(), "1.3".into()],
            ..PlotArgs::defaults(dir.path())
        };
        let (lines, pixels, frame) = rendered(&args);
        assert_eq!(
            lines.vlines,
            [(0.08, "K_c = 2D".to_string()), (1.3, "1.3".to_string())]
        );
        for v in [0.08, 1.3] {
            let on = grey_column(&pixels, &frame, v);
            assert!((0.3..0.8).contains(&on), "share of grey at K = {v}: {on}");
        }
        assert!(grey_column(&pixels, &frame, 0.7) < 0.05);
        let svg = render_svg(&lines).unwrap().0;
        assert!(svg.contains("K_c = 2D"), "its label");
    }

    #[test]
    fn reference_lines_that_cannot_be_drawn_are_refused_naming_the_flag() {
        let dir = tempfile::tempdir().unwrap();
        write_summary(
            dir.path(),
            &[("noise", vec![0.01, 0.04]), ("k", linspace(0.0, 2.0, 9))],
        );
        let refused = |args: PlotArgs| bad_message(draw(&args).unwrap_err());
        let msg = refused(PlotArgs {
            z: vec![obs::THETA_ERR.name().into()],
            hline: vec!["0=zero".into()],
            ..PlotArgs::defaults(dir.path())
        });
        assert!(
            msg.contains("--hline 0=zero: the left axis is logarithmic"),
            "{msg}"
        );
        let msg = refused(PlotArgs {
            vline: vec!["abc".into()],
            ..PlotArgs::defaults(dir.path())
        });
        assert!(
            msg.contains("--vline abc: \"abc\" is not a number"),
            "{msg}"
        );
        let heat = tempfile::tempdir().unwrap();
        write_summary(
            heat.path(),
            &[("r", linspace(0.5, 3.0, 6)), ("k", linspace(0.0, 2.0, 6))],
        );
        let msg = refused(PlotArgs {
            hline: vec!["1".into()],
            ..PlotArgs::defaults(heat.path())
        });
        assert!(msg.contains("--hline 1: draws on line plots"), "{msg}");
        // And the other way: a colour scale's top on a line plot.
        let msg = refused(PlotArgs {
            zmax: Some(1.0),
            ..PlotArgs::defaults(dir.path())
        });
        assert!(
            msg.contains("--zmax 1: sets the colour scale of heatmaps")
                && msg.contains("line plot against k"),
            "{msg}"
        );
    }

    #[test]
    fn theory_ou_draws_each_lines_estimate_from_its_own_parameters() {
        let dir = tempfile::tempdir().unwrap();
        let ks = vec![0.0, 0.5, 1.0, 2.0];
        write_summary(dir.path(), &[("noise", vec![0.01, 0.04]), ("k", ks)]);
        // --theory alone: θ_err against K, a line per D (the 4 × 2 grid would be a heatmap).
        let args = PlotArgs {
            theory: Some(Theory::Ou),
            ..PlotArgs::defaults(dir.path())
        };
        let summary = Summary::read(dir.path()).unwrap();
        let planned = plan_figures(&summary, &args).unwrap();
        assert_eq!(planned.len(), 1, "θ_err only");
        assert_eq!(planned[0].stem, "theta_err_vs_k_by_noise");
        let Drawing::Lines(lines) = &planned[0].drawing else {
            panic!("a line plot");
        };
        let p = lines.prediction.as_ref().expect("the OU lines");
        assert_eq!(p.label, "OU estimate (dashed)");
        assert_eq!(p.lines.len(), 2);
        // write_summary's rows hold n = 100, dt = 0.01 and the default scheme.
        for ((i, points), d) in p.lines.iter().zip([0.01, 0.04]) {
            let (first, last) = (points[0], points[points.len() - 1]);
            assert_eq!((first.0, last.0), (0.5, 2.0), "K > 0 only, line {i}");
            for (k, v) in [first, last] {
                let want = NoiseScheme::EulerMaruyama.ou_theta_err(d, 0.01, k, 100);
                assert_eq!(Some(v), want, "D = {d}, K = {k}");
            }
        }
        assert_eq!(
            p.lines.iter().map(|l| l.0).collect::<Vec<_>>(),
            [0, 1],
            "each in its series' colour"
        );
        assert!(lines.notes[0].starts_with("dashed: OU estimate"));
        let svg = render_svg(lines).unwrap().0;
        assert!(svg.contains("OU estimate (dashed)"), "one legend entry");
        assert_eq!(svg.matches("OU estimate (dashed)").count(), 1);
        // With D held, the one line gets its estimate too.
        let args = PlotArgs {
            theory: Some(Theory::Ou),
            fix: vec!["noise=0.04".into()],
            ..PlotArgs::defaults(dir.path())
        };
        let (lines, ..) = rendered(&args);
        assert_eq!(lines.series.len(), 1);
        let p = lines.prediction.unwrap();
        let want = NoiseScheme::EulerMaruyama.ou_theta_err(0.04, 0.01, 0.5, 100);
        assert_eq!(Some(p.lines[0].1[0].1), want);
    }

    #[test]
    fn theory_ou_refuses_a_figure_it_is_not_of_naming_the_flag() {
        let dir = tempfile::tempdir().unwrap();
        write_summary(
            dir.path(),
            &[("r", vec![1.0, 2.0]), ("k", linspace(0.0, 2.0, 9))],
        );
        let refused = |args: PlotArgs| bad_message(draw(&args).unwrap_err());
        let ou = |args: PlotArgs| PlotArgs {
            theory: Some(Theory::Ou),
            ..args
        };
        let msg = refused(ou(PlotArgs {
            z: vec![obs::CLUSTERS.name().into()],
            ..PlotArgs::defaults(dir.path())
        }));
        assert!(
            msg.contains("--theory ou: the OU estimate is of θ_err's mean"),
            "{msg}"
        );
        assert!(msg.contains("clusters_mean") && msg.contains("--z theta_err"));
        let msg = refused(ou(PlotArgs {
            x: Some("r".into()),
            ..PlotArgs::defaults(dir.path())
        }));
        assert!(
            msg.contains("--theory ou") && msg.contains("x axis is r"),
            "{msg}"
        );
        let msg = refused(ou(PlotArgs {
            kind: Kind::Heatmap,
            ..PlotArgs::defaults(dir.path())
        }));
        assert!(msg.contains("--theory ou: draws on line plots"), "{msg}");
        // A summary without the dt column has no estimate.
        let summary = Summary::read(dir.path()).unwrap();
        let (mut batches, meta) = flocksweep_sweep::folder::store::read_parquet(&summary.path)
            .map_err(PlotError::Read)
            .unwrap();
        let at = batches[0].schema().index_of("dt").unwrap();
        batches[0].remove_column(at);
        let no_dt = Summary::from_batches(summary.path.clone(), &batches, &meta).unwrap();
        let err = plan_figures(&no_dt, &ou(PlotArgs::defaults(dir.path())))
            .err()
            .unwrap();
        let msg = bad_message(err);
        assert!(
            msg.contains("--theory ou: summary.parquet has no dt column"),
            "{msg}"
        );
    }

    #[test]
    fn titles_name_only_what_the_figure_draws() {
        let dir = tempfile::tempdir().unwrap();
        write_summary_described(
            dir.path(),
            &[("k", vec![0.05, 0.2]), ("r", linspace(0.5, 5.0, 12))],
            "Fig. 4: θ_err, C_a and λ2(G0) vs r for K = 0.05 and 0.2",
        );
        let summary = Summary::read(dir.path()).unwrap();
        let titles = |args: &PlotArgs| -> Vec<String> {
            plan_figures(&summary, args)
                .unwrap()
                .iter()
                .map(|p| match &p.drawing {
                    Drawing::Lines(l) => l.title.clone(),
                    Drawing::Heatmap(h) => h.title.clone(),
                })
                .collect()
        };
        // The description's experiment, then what each figure draws: C_a's figure names
        // neither θ_err nor anything else it does not draw.
        let t = titles(&PlotArgs::defaults(dir.path()));
        assert_eq!(
            t,
            [
                "Fig. 4: θ_err against r, one line per K, λ₂(G₀) on the right axis",
                "Fig. 4: Cₐ against r, one line per K, λ₂(G₀) on the right axis"
            ]
        );
        // No right axis, no λ₂ in the title.
        let t = titles(&PlotArgs {
            right: Some("none".into()),
            z: vec![obs::THETA_ERR.name().into()],
            ..PlotArgs::defaults(dir.path())
        });
        assert_eq!(t, ["Fig. 4: θ_err against r, one line per K"]);
        let t = titles(&PlotArgs {
            kind: Kind::Heatmap,
            z: vec![obs::CLUSTERS.name().into()],
            ..PlotArgs::defaults(dir.path())
        });
        assert_eq!(t, ["Fig. 4: Cₐ over K and r"]);
    }
}
