//! Adaptive refinement of 2-D planes and 1-D lines of the grid (`[refine]`): the spec table,
//! the criteria and the cell logic.
//!
//! A plane is the mesh of two grid axes (`nx × ny` nodes, one node per grid point); a line is
//! a plane whose second axis has one value (`ny = 1`). Level 0 computes every `2^levels`-th
//! value of each axis, both ends included. The cells of a level are rectangles whose corners
//! are computed; a cell that a criterion finds not yet resolved is split, and so are the cells
//! within `halo` cells of it; the next level computes every corner of the halves. The decision
//! at each level reads only nodes of earlier levels, so it is the same wherever and whenever it
//! is made. This module knows nothing of jobs or files: the caller hands it each node's value
//! and interval ([`Estimate`]).
//!
//! - [`table`]: reading `[refine]` (keys, values and their errors).
//! - [`interval`]: the confidence intervals a criterion compares (Wilson, Student t).
//! - [`schedule`]: [`PlaneSchedule`], the levels of one plane, and the fill of the rest.

mod interval;
pub mod mesh;
mod schedule;
mod table;

pub use interval::{student_t_interval, wilson_interval};
pub use schedule::PlaneSchedule;
pub use table::parse_table;

use flocksweep_model::obs_table::{self, Space};

/// `node_level` of a node that no level computes.
pub const NOT_COMPUTED: u8 = u8::MAX;

/// The most levels a spec may ask for (2^16 + 1 values per axis).
pub const MAX_LEVELS: u32 = 16;

/// Whether `column` is a fraction column of `summary.parquet` (`sync_fraction`, …), which a
/// criterion may name besides the observables with a `<obs>_mean`.
pub fn is_fraction(column: &str) -> bool {
    obs_table::fraction_of(column).is_some()
}

/// Whether the means of the observable `obs` are interpolated, and their tolerances compared,
/// in log space (its row's [`obs_table::ObsDef::fill`]: θ_err, which spans decades).
pub fn is_log(obs: &str) -> bool {
    obs_table::observable(obs).is_some_and(|o| o.fill == Space::Log)
}

/// The confidence of `mesh.parquet`'s intervals when no criterion names one.
pub const DEFAULT_CONFIDENCE: f64 = 0.95;

/// How a criterion judges a cell from its corners.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// Corners on different sides of the threshold (`value < threshold` or not) disagree.
    Threshold(f64),
    /// Corners whose values are further apart than `delta` disagree.
    Delta(f64),
    /// The fill must be accurate to this (in log space for the observables [`is_log`] names):
    /// a cell is split while its corners differ by more than it and, below level 0, its
    /// parent's fill missed one of the parent's new nodes by more than it.
    Tolerance(f64),
}

/// One `[[refine.on]]` entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Criterion {
    /// The observable as written (`theta_err`, `sync_fraction`, …).
    pub obs: String,
    /// The `summary.parquet` column it reads (`theta_err_mean`, `sync_fraction`, …).
    pub column: String,
    /// The comparison.
    pub rule: Rule,
    /// With a confidence, values are compared through their intervals at that level (Wilson
    /// for fractions, Student t from the realizations for means); without, as they are.
    pub confidence: Option<f64>,
}

/// A node's value and its interval, as a criterion reads it (`lo == hi == value` without a
/// confidence; an unbounded side where the interval is undefined, e.g. one realization).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The per-point value (`<obs>_mean` or the fraction).
    pub value: f64,
    /// The interval's lower end.
    pub lo: f64,
    /// The interval's upper end.
    pub hi: f64,
}

impl Estimate {
    /// A value without an interval.
    pub fn exact(value: f64) -> Estimate {
        Estimate {
            value,
            lo: value,
            hi: value,
        }
    }

    /// The estimate in log space (for the observables [`is_log`] names; `value > 0`); an
    /// interval reaching 0 becomes unbounded below.
    fn ln(self) -> Estimate {
        Estimate {
            value: self.value.ln(),
            lo: if self.lo > 0.0 {
                self.lo.ln()
            } else {
                f64::NEG_INFINITY
            },
            hi: self.hi.ln(),
        }
    }

    /// How far `x` lies outside the interval (0 inside it).
    fn outside(&self, x: f64) -> f64 {
        (self.lo - x).max(x - self.hi).max(0.0)
    }
}

/// Which side of a threshold an estimate lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Below,
    Above,
    /// The interval straddles the threshold: on no side.
    Unsure,
}

impl Criterion {
    /// Whether this criterion compares in log space.
    pub fn log(&self) -> bool {
        is_log(&self.obs)
    }

    /// Whether two corners disagree. A corner without a value disagrees with one that has a
    /// value; two without agree. `log`: every corner of the cell is positive, so that a
    /// tolerance on a log observable compares logarithms. A [`Rule::Tolerance`] compares like a
    /// delta; its parent condition is the schedule's.
    pub fn pair_disagrees(&self, a: Option<Estimate>, b: Option<Estimate>, log: bool) -> bool {
        let (a, b) = match (a, b) {
            (None, None) => return false,
            (Some(a), Some(b)) => (a, b),
            _ => return true,
        };
        match self.rule {
            Rule::Threshold(t) => {
                let side = |e: Estimate| {
                    if e.hi < t {
                        Side::Below
                    } else if e.lo >= t {
                        Side::Above
                    } else {
                        Side::Unsure
                    }
                };
                let (sa, sb) = (side(a), side(b));
                sa != sb && sa != Side::Unsure && sb != Side::Unsure
            }
            Rule::Delta(d) | Rule::Tolerance(d) => {
                // A tolerance is in log space for the log observables; a delta never is.
                let log = log && matches!(self.rule, Rule::Tolerance(_));
                let (a, b) = if log { (a.ln(), b.ln()) } else { (a, b) };
                let (hi, lo) = if a.value >= b.value { (a, b) } else { (b, a) };
                // The difference's interval: the two sides facing each other, combined.
                let margin = (hi.value - hi.lo).hypot(lo.hi - lo.value);
                hi.value - lo.value - d > margin
            }
        }
    }

    /// Whether the fill value `fill` (in the criterion's space) misses the node `node` by more
    /// than the tolerance: beyond the node's interval with a confidence.
    pub fn misses(&self, fill: f64, node: Estimate, log: bool) -> bool {
        let Rule::Tolerance(tol) = self.rule else {
            return false;
        };
        let node = if log { node.ln() } else { node };
        node.outside(fill) > tol
    }
}

/// How a cell that is not resolved is split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Split {
    /// Along both axes, whatever the criteria found (the rule of every folder before `split`
    /// existed).
    #[default]
    Both,
    /// Along the axes on which the cell is not resolved: corners that disagree along one axis
    /// only (or a fill that misses along one axis only) halve that axis alone.
    AsNeeded,
}

impl Split {
    /// The name in the spec.
    pub fn name(self) -> &'static str {
        match self {
            Split::Both => "both",
            Split::AsNeeded => "as-needed",
        }
    }
}

/// The `[refine]` table, validated, and the planes of the sweep it applies to.
#[derive(Debug, Clone, PartialEq)]
pub struct Refine {
    /// The grid axes: two for a plane (the first indexes rows `i`, the second columns `j`),
    /// one for a line.
    pub axes: Vec<&'static str>,
    /// The finest level; level 0 computes every `2^levels`-th value.
    pub levels: u8,
    /// Cells next to a split cell (up to this many cells away) are split too.
    pub halo: u32,
    /// How a cell is split.
    pub split: Split,
    /// A cell is split when any of these finds it not resolved.
    pub criteria: Vec<Criterion>,
    /// Values of the axes: `(nx, ny)`, `ny = 1` for a line.
    pub shape: (usize, usize),
    /// One entry per plane (per combination of the other axes and cases): the grid point index
    /// of node `(i, j)` at `i * ny + j`.
    pub planes: Vec<Vec<u32>>,
}

impl Refine {
    /// The confidence of `mesh.parquet`'s intervals: the largest a criterion names, else
    /// [`DEFAULT_CONFIDENCE`].
    pub fn mesh_confidence(&self) -> f64 {
        self.criteria
            .iter()
            .filter_map(|c| c.confidence)
            .reduce(f64::max)
            .unwrap_or(DEFAULT_CONFIDENCE)
    }

    /// A new schedule for one plane.
    pub fn schedule(&self) -> PlaneSchedule {
        let (nx, ny) = self.shape;
        PlaneSchedule::new(nx, ny, self.levels, self.halo, self.split)
    }
}

/// Why a `[refine]` table is refused: the key (below `refine`), the value and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct RefineError {
    /// Dotted key, e.g. `refine.levels` or `refine.on[1].delta`.
    pub key: String,
    /// The value as written.
    pub value: String,
    /// What is wrong.
    pub message: String,
}

/// The `[refine]` table as read, before the planes are known.
#[derive(Debug, Clone, PartialEq)]
pub struct RefineTable {
    /// The axes (as written), `None` for the default.
    pub axes: Option<Vec<String>>,
    /// Levels.
    pub levels: u8,
    /// Halo.
    pub halo: u32,
    /// Split.
    pub split: Split,
    /// Criteria.
    pub criteria: Vec<Criterion>,
}

/// The observables a criterion may name: every numeric observable column, then the
/// fractions.
pub fn criterion_observables() -> Vec<&'static str> {
    obs_table::with_stats()
        .map(|o| o.name)
        .chain(obs_table::fractions().map(|(_, f)| f.column))
        .collect()
}

/// Checks that `levels` fits an axis of `n` values: level 0 must step by at most the
/// whole axis, `2^levels <= n - 1`.
pub fn check_levels(levels: u8, n: usize) -> Result<(), String> {
    if n < 3 {
        return Err(format!(
            "an axis to refine needs at least 3 values, it has {n}"
        ));
    }
    if (1usize << levels) > n - 1 {
        let most = usize::BITS - 1 - (n - 1).leading_zeros();
        return Err(format!(
            "levels = {levels} is too large for an axis of {n} values: level 0 would step by \
             2^{levels} = {} values; use at most {most}",
            1usize << levels
        ));
    }
    Ok(())
}

/// The coordinates (node indices) of one axis of `n` nodes at a level that steps by `stride`:
/// every `stride`-th index and the last one.
pub fn coords(n: usize, stride: usize) -> Vec<usize> {
    let mut c: Vec<usize> = (0..n).step_by(stride).collect();
    if *c.last().expect("n >= 1") != n - 1 {
        c.push(n - 1);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use flocksweep_model::obs;

    /// Whether any two of `values` disagree (the rule of a cell split along both axes).
    fn disagree(c: &Criterion, values: &[Option<f64>]) -> bool {
        let e: Vec<Option<Estimate>> = values
            .iter()
            .map(|v| v.filter(|x| !x.is_nan()).map(Estimate::exact))
            .collect();
        let log = c.log() && e.iter().all(|v| v.is_some_and(|v| v.value > 0.0));
        (0..e.len()).any(|i| (i + 1..e.len()).any(|j| c.pair_disagrees(e[i], e[j], log)))
    }

    fn criterion(rule: Rule, confidence: Option<f64>) -> Criterion {
        Criterion {
            obs: obs::CLUSTERS.name().into(),
            column: format!("{}_mean", obs::CLUSTERS),
            rule,
            confidence,
        }
    }

    #[test]
    fn criteria_compare_corners() {
        let t = Criterion {
            obs: obs::THETA_ERR.name().into(),
            column: format!("{}_mean", obs::THETA_ERR),
            rule: Rule::Threshold(1e-5),
            confidence: None,
        };
        assert!(!disagree(
            &t,
            &[Some(1e-6), Some(2e-6), Some(0.0), Some(9e-6)]
        ));
        assert!(disagree(
            &t,
            &[Some(1e-6), Some(2e-5), Some(0.0), Some(9e-6)]
        ));
        assert!(disagree(&t, &[Some(1e-6), None, Some(0.0), Some(9e-6)]));
        assert!(!disagree(&t, &[None, None, None, None]));
        let d = Criterion {
            rule: Rule::Delta(0.5),
            ..t
        };
        assert!(!disagree(&d, &[Some(1.0), Some(1.5), Some(1.2), Some(1.0)]));
        assert!(disagree(&d, &[Some(1.0), Some(1.51), Some(1.2), Some(1.0)]));
    }

    /// With a confidence, a corner whose interval straddles the threshold is on no side, and
    /// a difference counts only beyond delta plus the combined interval.
    #[test]
    fn intervals_widen_what_counts_as_agreement() {
        let t = criterion(Rule::Threshold(0.5), Some(0.95));
        let e = |v: f64, lo: f64, hi: f64| Some(Estimate { value: v, lo, hi });
        assert!(t.pair_disagrees(e(0.0, 0.0, 0.3), e(1.0, 0.7, 1.0), false));
        assert!(!t.pair_disagrees(e(0.0, 0.0, 0.3), e(0.6, 0.3, 0.85), false));
        assert!(!t.pair_disagrees(e(0.4, 0.15, 0.7), e(1.0, 0.7, 1.0), false));
        let d = criterion(Rule::Delta(1.0), Some(0.95));
        // Difference 2, delta 1, margin hypot(0.6, 0.8) = 1: not beyond it.
        assert!(!d.pair_disagrees(e(3.0, 2.4, 3.6), e(1.0, 0.2, 1.8), false));
        assert!(d.pair_disagrees(e(3.1, 2.5, 3.7), e(1.0, 0.2, 1.8), false));
        let tol = criterion(Rule::Tolerance(0.5), None);
        assert!(tol.misses(2.0, Estimate::exact(2.6), false));
        assert!(!tol.misses(2.0, Estimate::exact(2.4), false));
        let tol = criterion(Rule::Tolerance(0.5), Some(0.95));
        assert!(!tol.misses(
            2.0,
            Estimate {
                value: 2.6,
                lo: 2.3,
                hi: 2.9
            },
            false
        ));
        assert!(tol.misses(
            2.0,
            Estimate {
                value: 2.8,
                lo: 2.55,
                hi: 3.0
            },
            false
        ));
    }
}
