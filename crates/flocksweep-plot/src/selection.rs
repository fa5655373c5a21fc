//! Which rows of a summary a figure draws: the `--fix` values, the grid axes held at their
//! first value, the axes the others settle, and the refusal of a figure left with nothing to
//! draw.
//!
//! `[[cases]]` blocks vary axes together (one block per (n, l) pair), so an axis that is
//! neither drawn nor fixed may need no value of its own: where it takes one value on each line
//! (on the figure, for a heatmap), or goes one to one with an axis the figure is drawn along
//! (L with N, along N), the rows left settle it. Only the axes that still vary are held, one at
//! a time in canonical order, at the first of the values the rows left hold. Text axes
//! (`noise_scheme`) are held, fixed and drawn as a series as numbers are.

use crate::error::{PlotError, Result};
use crate::style::param_symbol;
use crate::summary::{Axis, Summary};

/// Each row's value of each grid axis as an index into the axis's values, computed once per
/// plan, so that matching and grouping compare integers, for numbers and text alike.
pub(crate) struct Levels<'a> {
    summary: &'a Summary,
    /// Per axis of `summary.axes`, per row.
    of: Vec<Vec<Option<usize>>>,
}

impl<'a> Levels<'a> {
    /// The levels of every row of `summary`.
    pub(crate) fn new(summary: &'a Summary) -> Levels<'a> {
        let of = summary.axes.iter().map(|a| summary.levels(a)).collect();
        Levels { summary, of }
    }

    /// The position of the axis `name` among the summary's axes.
    fn index(&self, name: &str) -> Option<usize> {
        self.summary.axes.iter().position(|a| a.name == name)
    }

    fn axis(&self, a: usize) -> &Axis {
        &self.summary.axes[a]
    }

    /// The values (indices, ascending) that axis `a` takes on `rows`.
    fn distinct(&self, a: usize, rows: &[usize]) -> Vec<usize> {
        let mut seen = vec![false; self.axis(a).count()];
        for &i in rows {
            if let Some(v) = self.of[a][i] {
                seen[v] = true;
            }
        }
        (0..seen.len()).filter(|&v| seen[v]).collect()
    }

    /// The rows of `rows` where axis `a` has value `v`.
    fn with(&self, a: usize, v: usize, rows: &[usize]) -> Vec<usize> {
        rows.iter()
            .copied()
            .filter(|&i| self.of[a][i] == Some(v))
            .collect()
    }

    /// The rows of `rows` that hold every fixed value.
    fn matching(&self, rows: &[usize], fixes: &[&Fix]) -> Vec<usize> {
        let fixed: Vec<(usize, usize)> = fixes
            .iter()
            .filter_map(|f| Some((self.index(&f.name)?, f.at)))
            .collect();
        rows.iter()
            .copied()
            .filter(|&i| fixed.iter().all(|&(a, v)| self.of[a][i] == Some(v)))
            .collect()
    }

    /// Whether, on `rows`, the value of axis `a` sets that of axis `b`.
    fn sets(&self, a: usize, b: usize, rows: &[usize]) -> bool {
        let mut seen: Vec<Option<usize>> = vec![None; self.axis(a).count()];
        rows.iter().all(|&i| match (self.of[a][i], self.of[b][i]) {
            (Some(va), Some(vb)) => *seen[va].get_or_insert(vb) == vb,
            _ => true,
        })
    }

    fn linked_at(&self, a: usize, b: usize, rows: &[usize]) -> bool {
        self.sets(a, b, rows) && self.sets(b, a, rows)
    }

    /// Whether the axes `a` and `b` go one to one on `rows` (as `[[cases]]` blocks n = 50,
    /// l = 7.07 and n = 100, l = 10 set them), so that drawing one draws the other.
    pub(crate) fn linked(&self, a: &str, b: &str, rows: &[usize]) -> bool {
        match (self.index(a), self.index(b)) {
            (Some(a), Some(b)) => self.linked_at(a, b, rows),
            _ => false,
        }
    }

    /// The axis of `along` that axis `a` goes one to one with on every line of `rows` where it
    /// varies; None where it varies on no line.
    fn goes_with(
        &self,
        a: usize,
        along: &[usize],
        series: Option<usize>,
        rows: &[usize],
    ) -> Option<usize> {
        let lines = self.lines(series, rows);
        let varying: Vec<&Vec<usize>> = lines
            .iter()
            .filter(|l| self.distinct(a, l).len() > 1)
            .collect();
        if varying.is_empty() {
            return None;
        }
        along
            .iter()
            .copied()
            .find(|&d| varying.iter().all(|l| self.linked_at(a, d, l)))
    }

    /// `rows` split by the value of axis `series` (one group without a series).
    fn lines(&self, series: Option<usize>, rows: &[usize]) -> Vec<Vec<usize>> {
        match series {
            Some(s) => self
                .distinct(s, rows)
                .into_iter()
                .map(|v| self.with(s, v, rows))
                .collect(),
            None => vec![rows.to_vec()],
        }
    }

    /// The axes other than the fixed ones that vary on `rows`, each with the values it takes
    /// there: what a figure's layout is chosen from.
    pub(crate) fn axes_over(&self, rows: &[usize], fixes: &[Fix]) -> Vec<Axis> {
        (0..self.of.len())
            .filter(|&a| !fixes.iter().any(|f| f.name == self.axis(a).name))
            .filter_map(|a| {
                let values = self.distinct(a, rows);
                let axis = self.axis(a);
                (values.len() > 1).then(|| Axis {
                    name: axis.name.clone(),
                    values: values
                        .iter()
                        .filter_map(|&v| axis.values.get(v).copied())
                        .collect(),
                    texts: values
                        .iter()
                        .filter_map(|&v| axis.texts.get(v).cloned())
                        .collect(),
                })
            })
            .collect()
    }
}

/// A `--fix NAME=VALUE`, resolved to a value of a grid axis.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Fix {
    /// The flag's value as given (`noise=0.05`), for messages.
    pub(crate) given: String,
    /// The axis, as the summary's axes name it.
    pub(crate) name: String,
    /// The index of its value among the axis's values.
    pub(crate) at: usize,
    /// The number asked for, where the grid has none there and `at` is the nearest.
    pub(crate) asked: Option<f64>,
}

/// Resolves every `--fix NAME=VALUE`: a number to the grid value nearest it, a text to the
/// value spelled so.
pub(crate) fn parse_fixes(summary: &Summary, fix: &[String]) -> Result<Vec<Fix>> {
    let mut fixes: Vec<Fix> = Vec::new();
    for f in fix {
        let fix = parse_fix(summary, f)?;
        if let Some(first) = fixes.iter().find(|g| g.name == fix.name) {
            return Err(PlotError::Fix {
                path: summary.path.clone(),
                fix: f.clone(),
                problem: format!(
                    "{} is fixed already (--fix {}); give it one value",
                    fix.name, first.given
                ),
            });
        }
        fixes.push(fix);
    }
    Ok(fixes)
}

fn parse_fix(summary: &Summary, f: &str) -> Result<Fix> {
    let fix_error = |problem: String| PlotError::Fix {
        path: summary.path.clone(),
        fix: f.to_string(),
        problem,
    };
    let (name, value) = f
        .split_once('=')
        .ok_or_else(|| fix_error("write PARAM=VALUE, e.g. noise=0.04".into()))?;
    let name = summary.param(name.trim(), "--fix")?;
    let axis = summary.axis(&name).expect("resolved above");
    let value = value.trim();
    let (at, asked) = if axis.is_text() {
        let at = axis.texts.iter().position(|t| t == value).ok_or_else(|| {
            let all: Vec<usize> = (0..axis.count()).collect();
            fix_error(format!(
                "{value:?} is not a value of {name} in this sweep; its values are {}",
                axis.list(&all)
            ))
        })?;
        (at, None)
    } else {
        let v: f64 = value
            .parse()
            .map_err(|_| fix_error(format!("{value:?} is not a number")))?;
        let gap = |i: usize| (axis.values[i] - v).abs();
        let at = (0..axis.values.len())
            .min_by(|&a, &b| gap(a).total_cmp(&gap(b)))
            .expect("an axis has values");
        let tol = 1e-9 * v.abs().max(1e-12);
        (at, (gap(at) > tol).then_some(v))
    };
    Ok(Fix {
        given: f.to_string(),
        name,
        at,
        asked,
    })
}

/// How an axis the figure is not drawn along has its one value.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Source {
    /// `--fix`, with the number asked for where the grid has none there (the nearest is
    /// drawn).
    Fixed(Option<f64>),
    /// Held at the first of the values (this many) the rows left held: no `--fix` chose one.
    First(usize),
    /// The only value of the rows drawn: the fixed and held axes set it (L = 10 at N = 100).
    Settled,
}

/// A grid axis at one value over a whole figure.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Held {
    /// The axis's name.
    pub(crate) name: String,
    /// Its position among the summary's axes.
    axis: usize,
    /// The index of its value among the axis's values.
    pub(crate) at: usize,
    /// Why it has that value.
    pub(crate) source: Source,
}

/// What a figure is drawn along: its x axis, and its y axis (a heatmap) or series (lines).
pub(crate) struct Drawn<'a> {
    /// The horizontal axis.
    pub(crate) x: &'a str,
    /// A heatmap's vertical axis.
    pub(crate) y: Option<&'a str>,
    /// A line plot's series.
    pub(crate) series: Option<&'a str>,
}

/// The rows a figure draws and what holds the axes it is not drawn along.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Selection {
    /// The axes at one value, in canonical order.
    pub(crate) held: Vec<Held>,
    /// Axes that go one to one with an axis the figure is drawn along: (that axis, the drawn
    /// one).
    pub(crate) along: Vec<(String, String)>,
    /// The rows drawn.
    pub(crate) rows: Vec<usize>,
    /// The lines: each one's legend label (empty for the one line of a plot without series)
    /// and its rows.
    pub(crate) groups: Vec<(String, Vec<usize>)>,
}

/// Chooses the rows of a figure drawn along `drawn` among `fixed` (the rows that hold every
/// fix): axes that vary on a line (on the figure, for a heatmap), and go with no axis drawn
/// along, are held at their first value. A line left without rows is refused.
pub(crate) fn select(
    levels: &Levels,
    drawn: &Drawn,
    fixes: &[Fix],
    fixed: Vec<usize>,
) -> Result<Selection> {
    let s = levels.summary;
    let series = drawn.series.and_then(|n| levels.index(n));
    let along: Vec<usize> = [Some(drawn.x), drawn.y]
        .into_iter()
        .flatten()
        .filter_map(|n| levels.index(n))
        .collect();
    let free: Vec<usize> = (0..s.axes.len())
        .filter(|a| !along.contains(a) && Some(*a) != series)
        .filter(|&a| !fixes.iter().any(|f| f.name == s.axes[a].name))
        .collect();
    let mut held: Vec<Held> = fixes
        .iter()
        .filter_map(|f| {
            Some(Held {
                name: f.name.clone(),
                axis: levels.index(&f.name)?,
                at: f.at,
                source: Source::Fixed(f.asked),
            })
        })
        .collect();
    // Per line, the axis takes one value or goes with an axis drawn along.
    let settled = |a: usize, rows: &[usize]| {
        levels.lines(series, rows).iter().all(|line| {
            levels.distinct(a, line).len() <= 1
                || along.iter().any(|&d| levels.linked_at(a, d, line))
        })
    };
    let mut rows = fixed.clone();
    for &a in &free {
        let values = levels.distinct(a, &rows);
        if values.is_empty() || settled(a, &rows) {
            continue;
        }
        rows = levels.with(a, values[0], &rows);
        held.push(Held {
            name: s.axes[a].name.clone(),
            axis: a,
            at: values[0],
            source: Source::First(values.len()),
        });
    }
    let mut linked = Vec::new();
    let unheld: Vec<usize> = free
        .iter()
        .copied()
        .filter(|&a| !held.iter().any(|h| h.axis == a))
        .collect();
    for a in unheld {
        match levels.distinct(a, &rows)[..] {
            [only] => held.push(Held {
                name: s.axes[a].name.clone(),
                axis: a,
                at: only,
                source: Source::Settled,
            }),
            _ => linked.extend(
                levels
                    .goes_with(a, &along, series, &rows)
                    .map(|d| (s.axes[a].name.clone(), s.axes[d].name.clone())),
            ),
        }
    }
    held.sort_by_key(|h| h.axis);
    let groups = match series {
        Some(sa) => lines_of(levels, sa, fixes, &held, &fixed, &rows)?,
        None => vec![(String::new(), rows.clone())],
    };
    Ok(Selection {
        held,
        along: linked,
        rows,
        groups,
    })
}

/// The lines of the series axis `sa`: one per value it takes on `fixed` (the rows of the
/// fixes), each with its rows among `rows` (the rows left after holding), or the refusal of a
/// line left without any.
fn lines_of(
    levels: &Levels,
    sa: usize,
    fixes: &[Fix],
    held: &[Held],
    fixed: &[usize],
    rows: &[usize],
) -> Result<Vec<(String, Vec<usize>)>> {
    let axis = levels.axis(sa);
    let mut lines = Vec::new();
    for v in levels.distinct(sa, fixed) {
        let label = if axis.is_text() {
            axis.texts[v].clone()
        } else {
            Summary::describe(&axis.name, axis.values[v])
        };
        let line = levels.with(sa, v, rows);
        if line.is_empty() {
            return Err(empty_line(levels, (sa, v), fixes, held, fixed));
        }
        lines.push((label, line));
    }
    Ok(lines)
}

/// The refusal of the line at value `v` of the series axis `sa`, which the held axes left
/// without rows: what is held, the fixes in force and the values the held axes take there.
fn empty_line(
    levels: &Levels,
    (sa, v): (usize, usize),
    fixes: &[Fix],
    held: &[Held],
    fixed: &[usize],
) -> PlotError {
    let line = levels.axis(sa).describe(v);
    let there = levels.with(sa, v, fixed);
    let first: Vec<&Held> = held
        .iter()
        .filter(|h| matches!(h.source, Source::First(_)))
        .collect();
    let at: Vec<String> = first
        .iter()
        .map(|h| levels.axis(h.axis).describe(h.at))
        .collect();
    let takes: Vec<String> = first
        .iter()
        .map(|h| {
            let values = levels.distinct(h.axis, &there);
            format!(
                "{} takes {} (choose with --fix {}=VALUE)",
                param_symbol(&h.name),
                levels.axis(h.axis).list(&values),
                h.name
            )
        })
        .collect();
    PlotError::NothingToDraw {
        path: levels.summary.path.clone(),
        what: format!(" for the line {line}"),
        problem: format!(
            "it has no row with {}, held at the first of the values ({}); where {line}, {}",
            at.join(" and "),
            in_force(fixes),
            takes.join("; ")
        ),
    }
}

/// The fixes as given: "--fix n=10 --fix l=4.47", or "no --fix".
fn in_force(fixes: &[Fix]) -> String {
    if fixes.is_empty() {
        return "no --fix".to_string();
    }
    let given: Vec<String> = fixes.iter().map(|f| format!("--fix {}", f.given)).collect();
    given.join(" ")
}

/// The rows that hold every fix, or the refusal naming the fixes and, for each, the values
/// its axis takes where the others hold.
pub(crate) fn fixed_rows(levels: &Levels, fixes: &[Fix]) -> Result<Vec<usize>> {
    let all: Vec<usize> = (0..levels.summary.rows).collect();
    let every: Vec<&Fix> = fixes.iter().collect();
    let rows = levels.matching(&all, &every);
    if !rows.is_empty() {
        return Ok(rows);
    }
    let describe = |fs: &[&Fix]| -> String {
        let parts: Vec<String> = fs
            .iter()
            .filter_map(|f| Some(levels.axis(levels.index(&f.name)?).describe(f.at)))
            .collect();
        parts.join(" and ")
    };
    // One fix matches rows (its value is one a row holds), so the others are never none.
    let have: Vec<String> = fixes
        .iter()
        .enumerate()
        .filter_map(|(i, f)| {
            let others: Vec<&Fix> = every
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, g)| *g)
                .collect();
            let a = levels.index(&f.name)?;
            let values = levels.distinct(a, &levels.matching(&all, &others));
            let list = if values.is_empty() {
                "no value".to_string()
            } else {
                levels.axis(a).list(&values)
            };
            Some(format!(
                "where {}, {} takes {list}",
                describe(&others),
                param_symbol(&f.name)
            ))
        })
        .collect();
    Err(PlotError::NothingToDraw {
        path: levels.summary.path.clone(),
        what: String::new(),
        problem: format!(
            "no row has {} ({}); {}",
            describe(&every),
            in_force(fixes),
            have.join("; ")
        ),
    })
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use flocksweep_model::NoiseScheme;

    use super::*;
    use crate::figures::{Drawing, Picking, Planned, plan_figures};
    use crate::lines::Lines;
    use crate::testutil::{Val, bad_message, nums, texts, write_cases};
    use crate::{PlotArgs, Theory, default_figures};

    const SCHEMES: [&str; 2] = ["drift-d", "drift-sqrt2d"];

    /// θ_err alone, without a right-hand axis.
    fn theta(dir: &Path) -> PlotArgs {
        PlotArgs {
            z: vec!["theta_err".into()],
            right: Some("none".into()),
            ..PlotArgs::defaults(dir)
        }
    }

    /// A sweep over k × noise_scheme at D = 0.04.
    fn schemes(dir: &Path) -> Summary {
        let grid = [
            ("k", nums(&[0.0, 0.25, 0.5, 1.0, 1.5, 2.0])),
            ("noise", nums(&[0.04])),
            ("noise_scheme", texts(&SCHEMES)),
        ];
        write_cases(dir, &grid, &[]);
        Summary::read(dir).unwrap()
    }

    /// n and l set together by three `[[cases]]` blocks, crossed with `grid`.
    fn sizes(dir: &Path, grid: &[(&str, Vec<Val>)]) -> Summary {
        let case = |n: f64, l: f64| vec![("n", nums(&[n])), ("l", nums(&[l]))];
        let cases = [case(50.0, 7.07), case(100.0, 10.0), case(200.0, 14.14)];
        write_cases(dir, grid, &cases);
        Summary::read(dir).unwrap()
    }

    fn lines(planned: &Planned) -> &Lines {
        match &planned.drawing {
            Drawing::Lines(l) => l,
            Drawing::Heatmap(_) => panic!("{}: a heatmap", planned.stem),
        }
    }

    fn points(lines: &Lines, i: usize) -> Vec<(f64, f64)> {
        lines.series[i].points.iter().map(|p| (p.0, p.1)).collect()
    }

    fn picked(planned: &Planned) -> &[usize] {
        match &planned.picking {
            Picking::Points { rows, .. } | Picking::Cells { rows, .. } => rows,
        }
    }

    /// (k, mean θ_err) of the rows whose noise_scheme is `scheme`, ascending in k.
    fn rows_of(summary: &Summary, scheme: &str) -> Vec<(f64, f64)> {
        let (k, y) = (
            summary.column("k").unwrap(),
            summary.column("theta_err_mean").unwrap(),
        );
        let text = summary.text("noise_scheme").unwrap();
        let mut rows: Vec<(f64, f64)> = (0..summary.rows)
            .filter(|&i| text[i].as_deref() == Some(scheme))
            .map(|i| (k[i].unwrap(), y[i].unwrap()))
            .collect();
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        rows
    }

    #[test]
    fn a_text_axis_is_fixed_by_its_value_and_only_its_rows_are_drawn() {
        let dir = tempfile::tempdir().unwrap();
        let summary = schemes(dir.path());
        assert!(summary.axis("noise_scheme").is_some_and(Axis::is_text));
        assert!(summary.axis("model").is_none(), "the model is no axis");
        assert_ne!(rows_of(&summary, SCHEMES[0]), rows_of(&summary, SCHEMES[1]));
        for (given, scheme) in [
            ("noise_scheme=drift-d", "drift-d"),
            ("scheme=drift-sqrt2d", "drift-sqrt2d"),
        ] {
            let args = PlotArgs {
                fix: vec![given.into()],
                ..theta(dir.path())
            };
            let planned = plan_figures(&summary, &args).unwrap();
            let l = lines(&planned[0]);
            assert_eq!(l.series.len(), 1, "{given}");
            assert_eq!(points(l, 0), rows_of(&summary, scheme), "{given}");
            assert_eq!(picked(&planned[0]).len(), 6, "{given}");
            assert!(
                l.subtitle.contains(&format!("noise scheme = {scheme}")),
                "{}",
                l.subtitle
            );
            assert!(!l.notes.iter().any(|n| n.contains("held at")), "{l:?}");
            let stem = format!("theta_err_vs_k_noise_scheme-{scheme}");
            assert_eq!(planned[0].stem, stem);
        }
        let args = PlotArgs {
            fix: vec!["noise_scheme=drift".into()],
            ..theta(dir.path())
        };
        let msg = bad_message(plan_figures(&summary, &args).err().unwrap());
        assert!(
            msg.contains("--fix noise_scheme=drift: \"drift\" is not a value of noise_scheme"),
            "{msg}"
        );
        assert!(
            msg.contains("its values are drift-d, drift-sqrt2d"),
            "{msg}"
        );
    }

    #[test]
    fn a_text_axis_is_a_series_of_lines_labelled_with_its_values() {
        let dir = tempfile::tempdir().unwrap();
        let summary = schemes(dir.path());
        // Asked for, and chosen without flags: the only other axis, and text can be no x.
        let asked = PlotArgs {
            series: Some("noise_scheme".into()),
            ..theta(dir.path())
        };
        for args in [asked, theta(dir.path())] {
            let planned = plan_figures(&summary, &args).unwrap();
            assert_eq!(planned[0].stem, "theta_err_vs_k_by_noise_scheme");
            let l = lines(&planned[0]);
            let labels: Vec<&str> = l.series.iter().map(|s| s.label.as_str()).collect();
            assert_eq!(labels, SCHEMES);
            for (i, scheme) in SCHEMES.iter().enumerate() {
                assert_eq!(points(l, i), rows_of(&summary, scheme), "{scheme}");
            }
            assert!(
                l.title.ends_with("one line per noise scheme"),
                "{}",
                l.title
            );
        }
        let x = PlotArgs {
            x: Some("noise_scheme".into()),
            ..theta(dir.path())
        };
        let y = PlotArgs {
            y: Some("scheme".into()),
            ..theta(dir.path())
        };
        for (flag, args) in [("--x noise_scheme", x), ("--y scheme", y)] {
            let msg = bad_message(plan_figures(&summary, &args).err().unwrap());
            let why = "noise_scheme's values are text (drift-d, drift-sqrt2d)";
            assert!(msg.contains(&format!("{flag}: {why}")), "{msg}");
            assert!(msg.contains("give --series noise_scheme"), "{msg}");
        }
    }

    #[test]
    fn a_free_text_axis_is_held_at_its_first_value_with_a_note() {
        let dir = tempfile::tempdir().unwrap();
        let grid = [
            ("r", nums(&[1.0, 2.0, 3.0, 4.0, 5.0])),
            ("k", nums(&[0.5, 1.0, 1.5, 2.0, 2.5])),
            ("noise_scheme", texts(&SCHEMES)),
        ];
        write_cases(dir.path(), &grid, &[]);
        let summary = Summary::read(dir.path()).unwrap();
        let planned = plan_figures(&summary, &theta(dir.path())).unwrap();
        assert_eq!(planned[0].stem, "theta_err_k-r_noise_scheme-drift-d");
        let Drawing::Heatmap(h) = &planned[0].drawing else {
            panic!("a heatmap");
        };
        let note = "noise scheme held at drift-d (the first of its 2 values; choose with --fix \
                    noise_scheme=VALUE)";
        assert!(h.notes.iter().any(|n| n == note), "{:?}", h.notes);
        assert!(
            h.subtitle.contains("noise scheme = drift-d"),
            "{}",
            h.subtitle
        );
        let text = summary.text("noise_scheme").unwrap();
        let rows = picked(&planned[0]);
        assert_eq!(rows.len(), 25);
        assert!(rows.iter().all(|&i| text[i].as_deref() == Some("drift-d")));
    }

    #[test]
    fn theory_ou_draws_each_schemes_estimate_on_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let summary = schemes(dir.path());
        let ou = |fix: Vec<String>| PlotArgs {
            theory: Some(Theory::Ou),
            fix,
            ..PlotArgs::defaults(dir.path())
        };
        let schemes = [NoiseScheme::DriftD, NoiseScheme::DriftSqrt2D];
        let planned = plan_figures(&summary, &ou(Vec::new())).unwrap();
        let p = lines(&planned[0]).prediction.clone().expect("the OU lines");
        assert_eq!(p.lines.len(), 2);
        for ((i, line), scheme) in p.lines.iter().zip(schemes) {
            let (k, v) = line[line.len() - 1];
            assert_eq!(Some(v), scheme.ou_theta_err(0.04, 0.01, k, 100), "line {i}");
        }
        let planned = plan_figures(&summary, &ou(vec!["noise_scheme=drift-sqrt2d".into()]));
        let planned = planned.unwrap();
        let p = lines(&planned[0]).prediction.clone().expect("the OU line");
        let (k, v) = p.lines[0].1[0];
        assert_eq!(Some(v), schemes[1].ou_theta_err(0.04, 0.01, k, 100));
    }

    #[test]
    fn an_axis_the_fixes_settle_is_named_not_held() {
        let dir = tempfile::tempdir().unwrap();
        let grid = [
            ("k", nums(&[0.1, 0.5, 1.0, 2.0])),
            ("t_end", nums(&[1.0, 2.0])),
        ];
        let summary = sizes(dir.path(), &grid);
        let args = PlotArgs {
            x: Some("k".into()),
            series: Some("t_end".into()),
            fix: vec!["n=100".into()],
            ..theta(dir.path())
        };
        let planned = plan_figures(&summary, &args).unwrap();
        assert_eq!(planned[0].stem, "theta_err_vs_k_by_t_end_n100");
        let l = lines(&planned[0]);
        assert_eq!(l.series.len(), 2);
        assert!(l.series.iter().all(|s| s.points.len() == 4), "{l:?}");
        assert!(l.subtitle.contains("N = 100, L = 10"), "{}", l.subtitle);
        assert!(!l.notes.iter().any(|n| n.contains("held at")), "{l:?}");
        let (n, l) = (summary.column("n").unwrap(), summary.column("l").unwrap());
        let rows = picked(&planned[0]);
        assert_eq!(rows.len(), 8);
        assert!(
            rows.iter()
                .all(|&i| n[i] == Some(100.0) && l[i] == Some(10.0))
        );
    }

    #[test]
    fn an_axis_that_goes_with_the_series_or_the_x_axis_is_not_held() {
        let dir = tempfile::tempdir().unwrap();
        let grid = [("r", nums(&[1.0, 2.0, 3.0, 4.0])), ("k", nums(&[0.1, 0.5]))];
        let summary = sizes(dir.path(), &grid);
        let args = PlotArgs {
            x: Some("r".into()),
            series: Some("n".into()),
            ..theta(dir.path())
        };
        let planned = plan_figures(&summary, &args).unwrap();
        let l = lines(&planned[0]);
        let labels: Vec<&str> = l.series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["N = 50", "N = 100", "N = 200"]);
        assert!(l.series.iter().all(|s| s.points.len() == 4), "{l:?}");
        let held: Vec<&String> = l.notes.iter().filter(|n| n.contains("held at")).collect();
        assert_eq!(held.len(), 1, "{:?}", l.notes);
        assert!(held[0].starts_with("K held at 0.1 (the first of its 2 values"));
        assert!(!l.subtitle.contains("L ="), "{}", l.subtitle);
        // Along N, L changes with it: one line per K, each over the three sizes.
        let args = PlotArgs {
            x: Some("n".into()),
            series: Some("k".into()),
            fix: vec!["r=2".into()],
            ..theta(dir.path())
        };
        let planned = plan_figures(&summary, &args).unwrap();
        assert_eq!(planned[0].stem, "theta_err_vs_n_by_k_r2");
        let l = lines(&planned[0]);
        assert_eq!(l.series.len(), 2);
        assert!(l.series.iter().all(|s| s.points.len() == 3), "{l:?}");
        let along = "L changes with N (one L for each N)".to_string();
        assert_eq!(l.notes[l.notes.len() - 1], along, "{:?}", l.notes);
        // Without flags: a heatmap over N and r (never over N and L, which go together).
        let planned = plan_figures(&summary, &theta(dir.path())).unwrap();
        assert_eq!(planned[0].stem, "theta_err_n-r_k0.1");
    }

    #[test]
    fn axes_that_any_cases_vary_together_are_linked() {
        let dir = tempfile::tempdir().unwrap();
        let case = |k: f64, d: f64| vec![("k", nums(&[k])), ("noise", nums(&[d]))];
        let cases = [case(0.1, 0.01), case(0.2, 0.02)];
        write_cases(dir.path(), &[("r", nums(&[1.0, 2.0, 3.0]))], &cases);
        let summary = Summary::read(dir.path()).unwrap();
        let args = PlotArgs {
            series: Some("k".into()),
            ..theta(dir.path())
        };
        let planned = plan_figures(&summary, &args).unwrap();
        let l = lines(&planned[0]);
        assert_eq!(l.series.len(), 2);
        assert!(l.series.iter().all(|s| s.points.len() == 3), "{l:?}");
        assert!(!l.notes.iter().any(|n| n.contains("held at")), "{l:?}");
        let args = PlotArgs {
            fix: vec!["noise=0.02".into()],
            ..theta(dir.path())
        };
        let planned = plan_figures(&summary, &args).unwrap();
        let l = lines(&planned[0]);
        assert_eq!((l.series.len(), l.series[0].points.len()), (1, 3));
        assert!(
            l.subtitle.contains("K = 0.2, noise D_θ = 0.02"),
            "{}",
            l.subtitle
        );
    }

    #[test]
    fn fixes_that_leave_no_row_are_refused_and_nothing_is_written() {
        let dir = tempfile::tempdir().unwrap();
        sizes(dir.path(), &[("k", nums(&[0.1, 0.5, 1.0]))]);
        let out = dir.path().join("figs");
        let args = PlotArgs {
            fix: vec!["n=50".into(), "l=10".into()],
            out: Some(out.clone()),
            ..theta(dir.path())
        };
        let msg = bad_message(crate::plot(&args).unwrap_err());
        assert!(
            msg.contains(
                "summary.parquet: nothing to draw: no row has N = 50 and L = 10 (--fix n=50 \
                 --fix l=10)"
            ),
            "{msg}"
        );
        assert!(msg.contains("where L = 10, N takes 100"), "{msg}");
        assert!(msg.contains("where N = 50, L takes 7.07"), "{msg}");
        assert!(!out.exists(), "a figure was written");
    }

    #[test]
    fn a_line_the_held_axes_leave_without_rows_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            vec![("n", nums(&[10.0])), ("noise", nums(&[0.0, 0.1]))],
            vec![("n", nums(&[20.0])), ("noise", nums(&[0.05]))],
        ];
        write_cases(dir.path(), &[("k", nums(&[0.5, 1.0, 2.0]))], &cases);
        let out = dir.path().join("figs");
        let args = PlotArgs {
            series: Some("n".into()),
            out: Some(out.clone()),
            ..theta(dir.path())
        };
        let msg = bad_message(crate::plot(&args).unwrap_err());
        assert!(msg.contains("nothing to draw for the line N = 20"), "{msg}");
        assert!(msg.contains("noise D_θ = 0, held at the first"), "{msg}");
        assert!(msg.contains("(no --fix)"), "{msg}");
        assert!(
            msg.contains("where N = 20, noise D_θ takes 0.05 (choose with --fix noise=VALUE)"),
            "{msg}"
        );
        assert!(!out.exists(), "a figure was written");
        // Fixed there, the one line is drawn.
        let summary = Summary::read(dir.path()).unwrap();
        let args = PlotArgs {
            fix: vec!["noise=0.05".into()],
            ..args
        };
        let planned = plan_figures(&summary, &args).unwrap();
        let l = lines(&planned[0]);
        assert_eq!(l.series.len(), 1);
        assert_eq!(
            (l.series[0].label.as_str(), l.series[0].points.len()),
            ("N = 20", 3)
        );
    }

    #[test]
    fn a_sweep_over_text_values_alone_has_nothing_to_plot_against() {
        let dir = tempfile::tempdir().unwrap();
        write_cases(dir.path(), &[("noise_scheme", texts(&SCHEMES))], &[]);
        assert!(default_figures(dir.path()).unwrap().is_empty());
        let msg = bad_message(crate::plot(&PlotArgs::defaults(dir.path())).unwrap_err());
        assert!(
            msg.contains("only noise_scheme varies over this sweep, and its values are text"),
            "{msg}"
        );
    }
}
