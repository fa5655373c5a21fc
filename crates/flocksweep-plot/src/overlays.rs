//! What `--hline`, `--vline` and `--theory` add to a line plot: reference lines at values the
//! user gives, and a prediction per series computed from the sweep's own parameters.
//!
//! The prediction's formula lives in the model crate
//! ([`flocksweep_model::NoiseScheme::ou_theta_err`]); this module only finds each line's
//! parameters in `summary.parquet` and refuses a figure the prediction is not of.

use flocksweep_model::NoiseScheme;
use flocksweep_model::obs::THETA_ERR;

use crate::error::{PlotError, Result};
use crate::lines::Prediction;
use crate::style::fmt_num;
use crate::summary::{Obs, Summary};

/// A prediction `--theory` draws over line plots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Theory {
    /// The Ornstein–Uhlenbeck estimate θ_err ≈ (2/√π)·√(D_eff/K)·(N − 1)/N of each line's n,
    /// dt, noise and noise_scheme (docs/MODEL.md §1.3), at K > 0; θ_err against k only.
    Ou,
}

impl Theory {
    /// The name on the command line.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Theory::Ou => "ou",
        }
    }
}

/// The legend entry of the OU estimate's lines.
pub(crate) const OU_LEGEND: &str = "OU estimate (dashed)";

/// The note under a figure with the OU estimate.
pub(crate) const OU_NOTE: &str = "dashed: OU estimate (2/√π)·√(D_eff/K)·(N − 1)/N (MODEL.md §1.3)";

/// Points of each dashed prediction line.
const SAMPLES: usize = 48;

/// The error of `flag` (with its value) on `summary`.
fn refusal(summary: &Summary, flag: String, problem: String) -> PlotError {
    PlotError::Overlay {
        path: summary.path.clone(),
        flag,
        problem,
    }
}

/// Parses every `Y[=LABEL]` of `flag` (`--hline`, `--vline`): the value, and the label (the
/// value written briefly where none is given).
pub(crate) fn parse_lines(
    summary: &Summary,
    flag: &str,
    given: &[String],
) -> Result<Vec<(f64, String)>> {
    given
        .iter()
        .map(|text| {
            let (value, label) = match text.split_once('=') {
                Some((v, l)) => (v.trim(), Some(l.trim())),
                None => (text.trim(), None),
            };
            let v: f64 = value
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    refusal(
                        summary,
                        format!("{flag} {text}"),
                        format!(
                            "{value:?} is not a number; write VALUE or VALUE=LABEL, e.g. 1e-3=floor"
                        ),
                    )
                })?;
            let label = label
                .filter(|l| !l.is_empty())
                .map_or_else(|| fmt_num(v, 3), str::to_string);
            Ok((v, label))
        })
        .collect()
}

/// Refuses reference lines at values ≤ 0 on a logarithmic axis (`log`), which has no place
/// for them.
pub(crate) fn check_log(
    summary: &Summary,
    flag: &str,
    lines: &[(f64, String)],
    given: &[String],
    (log, axis): (bool, &str),
) -> Result<()> {
    // --scale chooses the left axis's scale; a grid axis is logarithmic where its values are
    // geometric.
    let hint = if flag == "--hline" {
        " (or give --scale linear)"
    } else {
        ""
    };
    match lines.iter().zip(given).find(|((v, _), _)| log && *v <= 0.0) {
        Some((_, text)) => Err(refusal(
            summary,
            format!("{flag} {text}"),
            format!("the {axis} is logarithmic, so the value must be > 0{hint}"),
        )),
        None => Ok(()),
    }
}

/// Refuses every overlay flag on a heatmap: they draw on line plots only.
pub(crate) fn refuse_on_heatmap(
    summary: &Summary,
    (hlines, vlines, theory): (&[String], &[String], Option<Theory>),
    (x, y): (&str, &str),
) -> Result<()> {
    let flag = match (hlines.first(), vlines.first(), theory) {
        (_, _, Some(t)) => format!("--theory {}", t.name()),
        (Some(h), _, _) => format!("--hline {h}"),
        (None, Some(v), _) => format!("--vline {v}"),
        (None, None, None) => return Ok(()),
    };
    Err(refusal(
        summary,
        flag,
        format!(
            "draws on line plots, and this figure is a heatmap over {x} and {y}; give --kind \
             lines (with --series for the lines)"
        ),
    ))
}

/// Refuses `--zmax` (a heatmap's colour scale) on a line plot against `x`.
pub(crate) fn refuse_on_lines(summary: &Summary, zmax: Option<f64>, x: &str) -> Result<()> {
    match zmax {
        Some(m) => Err(refusal(
            summary,
            format!("--zmax {m}"),
            format!(
                "sets the colour scale of heatmaps, and this figure is a line plot against {x};                  give --kind heatmap (with --y for its second axis)"
            ),
        )),
        None => Ok(()),
    }
}

/// The OU estimate over a line plot of `o` against `x` whose lines are `groups` (each its
/// legend label and the summary rows it draws), the line of group i in series i's colour:
/// refused unless the figure is θ_err's mean against k.
pub(crate) fn ou_prediction(
    summary: &Summary,
    o: &Obs,
    x: &str,
    groups: &[(String, Vec<usize>)],
    x_log: bool,
) -> Result<Prediction> {
    let flag = || format!("--theory {}", Theory::Ou.name());
    if o.column != format!("{THETA_ERR}_mean") {
        return Err(refusal(
            summary,
            flag(),
            format!(
                "the OU estimate is of θ_err's mean, and this figure draws {}; give --z {THETA_ERR}",
                o.column
            ),
        ));
    }
    if x != "k" {
        return Err(refusal(
            summary,
            flag(),
            format!(
                "the OU estimate is a function of the coupling K, and this figure's x axis is \
                 {x}; give --x k"
            ),
        ));
    }
    let mut lines = Vec::new();
    for (i, (label, rows)) in groups.iter().enumerate() {
        let line = ou_line(summary, label, rows, x_log).map_err(|p| refusal(summary, flag(), p))?;
        lines.extend(line.map(|l| (i, l)));
    }
    Ok(Prediction {
        label: OU_LEGEND.to_string(),
        lines,
    })
}

/// The parameters the OU estimate takes from a row: n, dt, noise, noise_scheme.
type OuParams = (f64, f64, f64, NoiseScheme);

/// The OU estimate along the rows `rows` of the line `label`, sampled between its smallest
/// K > 0 and its largest (evenly on the x scale, geometric where `x_log`); None where it has
/// no K > 0.
fn ou_line(
    summary: &Summary,
    label: &str,
    rows: &[usize],
    x_log: bool,
) -> Result<Option<Vec<(f64, f64)>>, String> {
    let column = |name: &str| {
        summary.column(name).ok_or_else(|| {
            format!("summary.parquet has no {name} column, which the OU estimate needs")
        })
    };
    let (k, n, dt, noise) = (column("k")?, column("n")?, column("dt")?, column("noise")?);
    let mut params: Vec<OuParams> = Vec::new();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &i in rows {
        let Some(kv) = k[i].filter(|v| *v > 0.0) else {
            continue;
        };
        let value = |col: &[Option<f64>], name: &str| {
            col[i].ok_or_else(|| format!("the line {label} has a row without {name}"))
        };
        let p = (
            value(n, "n")?,
            value(dt, "dt")?,
            value(noise, "noise")?,
            scheme_of(summary, i)?,
        );
        if !params.contains(&p) {
            params.push(p);
        }
        (lo, hi) = (lo.min(kv), hi.max(kv));
    }
    let Some(&(n, dt, noise, scheme)) = params.first() else {
        return Ok(None);
    };
    if params.len() > 1 {
        // Every axis, noise_scheme's text too, is held, fixed or the series unless it goes
        // with K along the line (as `[[cases]]` blocks may set them together).
        return Err(format!(
            "the line {label} holds rows of more than one {}, so it has no one OU estimate; \
             hold that axis with --fix, or draw it as the series",
            differing(&params)
        ));
    }
    let steps = if hi > lo { SAMPLES } else { 1 };
    let points = (0..steps)
        .filter_map(|j| {
            let t = if steps > 1 {
                j as f64 / (steps - 1) as f64
            } else {
                0.0
            };
            let kv = if x_log {
                lo * (hi / lo).powf(t)
            } else {
                lo + (hi - lo) * t
            };
            Some((kv, scheme.ou_theta_err(noise, dt, kv, n as usize)?))
        })
        .collect();
    Ok(Some(points))
}

/// The noise scheme of row `i`: its `noise_scheme` column, or the default where the file
/// has none (folders written before the parameter existed ran the default scheme).
fn scheme_of(summary: &Summary, i: usize) -> Result<NoiseScheme, String> {
    let Some(col) = summary.text("noise_scheme") else {
        return Ok(NoiseScheme::ALL[0]);
    };
    let name = col[i].as_deref().unwrap_or("");
    NoiseScheme::from_name(name).ok_or_else(|| {
        format!(
            "noise_scheme {name:?} is none of {}",
            NoiseScheme::NAMES.join(", ")
        )
    })
}

/// The names of the parameters (n, dt, noise, noise_scheme) that differ among `params`.
fn differing(params: &[OuParams]) -> String {
    let first = params[0];
    let mut names = Vec::new();
    if params.iter().any(|p| p.0 != first.0) {
        names.push("n");
    }
    if params.iter().any(|p| p.1 != first.1) {
        names.push("dt");
    }
    if params.iter().any(|p| p.2 != first.2) {
        names.push("noise");
    }
    if params.iter().any(|p| p.3 != first.3) {
        names.push("noise_scheme");
    }
    names.join(", ")
}
