//! Adaptive refinement of 2-D planes of the grid (`[refine]`): the spec table and the cell
//! logic.
//!
//! A plane is the mesh of two grid axes (`nx × ny` nodes, one node per grid point). Level 0
//! computes every `2^levels`-th value of each axis, both ends included. The cells of a level are
//! the rectangles between consecutive coordinates of that level; a cell is *active* when every
//! corner is computed. An active cell whose corners disagree on a criterion is refined, and so
//! are the cells within `halo` cells of it (Chebyshev distance, in the cell grid of that level);
//! the next level halves the spacing inside the refined cells and computes every node of their
//! sub-cells. The decision at each level reads only nodes of earlier levels, so it is the same
//! wherever and whenever it is made. This module knows nothing of jobs or files: the caller
//! says whether a cell's corners disagree.

use crate::record::{OBSERVABLE_COLUMNS, ObsColumn};

/// `node_level` of a node that no level computes.
pub const NOT_COMPUTED: u8 = u8::MAX;

/// The most levels a spec may ask for (2^16 + 1 values per axis).
pub const MAX_LEVELS: u32 = 16;

/// Summary columns besides `<obs>_mean` that a criterion may use (fractions of realizations).
pub const FRACTION_COLUMNS: [&str; 2] = ["sync_fraction", "stable_fraction"];

/// Observables whose means are interpolated in log space (they span decades).
pub const LOG_INTERPOLATED: [&str; 2] = ["theta_err", "theta_err_raw"];

/// How a criterion compares the corners of a cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// Corners on different sides of the threshold (`value < threshold` or not) disagree.
    Threshold(f64),
    /// Corners whose values are further apart than `delta` disagree.
    Delta(f64),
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
}

impl Criterion {
    /// Whether the values at a cell's corners disagree. A corner without a value (no
    /// successful realization, or an observable that was not defined) disagrees with one that
    /// has a value; corners that all lack one agree.
    pub fn disagree(&self, values: &[Option<f64>]) -> bool {
        let known: Vec<f64> = values
            .iter()
            .filter_map(|v| v.filter(|x| !x.is_nan()))
            .collect();
        if known.is_empty() {
            return false;
        }
        if known.len() < values.len() {
            return true;
        }
        match self.rule {
            Rule::Threshold(t) => {
                let below = known[0] < t;
                known.iter().any(|&v| (v < t) != below)
            }
            Rule::Delta(d) => {
                let lo = known.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = known.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                hi - lo > d
            }
        }
    }
}

/// The `[refine]` table, validated, and the planes of the sweep it applies to.
#[derive(Debug, Clone, PartialEq)]
pub struct Refine {
    /// The two grid axes of each plane: the first indexes rows (`i`), the second columns (`j`).
    pub axes: [&'static str; 2],
    /// The finest level; level 0 computes every `2^levels`-th value.
    pub levels: u8,
    /// Cells next to a refined cell (up to this many cells away) are refined too.
    pub halo: u32,
    /// A cell is refined when its corners disagree on any of these.
    pub criteria: Vec<Criterion>,
    /// Values of the two axes: `(nx, ny)`.
    pub shape: (usize, usize),
    /// One entry per plane (per combination of the other axes and cases): the grid point index
    /// of node `(i, j)` at `i * ny + j`.
    pub planes: Vec<Vec<u32>>,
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

fn refused(key: &str, value: impl std::fmt::Display, message: impl Into<String>) -> RefineError {
    RefineError {
        key: key.to_string(),
        value: value.to_string(),
        message: message.into(),
    }
}

/// The `[refine]` table as read, before the planes are known.
#[derive(Debug, Clone, PartialEq)]
pub struct RefineTable {
    /// The axes (as written), `None` for the default.
    pub axes: Option<[String; 2]>,
    /// Levels.
    pub levels: u8,
    /// Halo.
    pub halo: u32,
    /// Criteria.
    pub criteria: Vec<Criterion>,
}

/// The observables a criterion may name: every numeric observable column, then the
/// fractions.
pub fn criterion_observables() -> Vec<&'static str> {
    OBSERVABLE_COLUMNS
        .iter()
        .filter(|(_, c)| matches!(c, ObsColumn::F64(..) | ObsColumn::U32(..)))
        .map(|(n, _)| *n)
        .chain(FRACTION_COLUMNS)
        .collect()
}

/// Reads a `[refine]` table (its keys named `refine.…` in errors).
pub fn parse_table(table: &toml::Table) -> Result<RefineTable, RefineError> {
    for (key, value) in table {
        if !["axes", "levels", "halo", "on"].contains(&key.as_str()) {
            return Err(refused(
                &format!("refine.{key}"),
                value,
                "unknown key (known: axes, levels, halo, on)",
            ));
        }
    }
    let axes = match table.get("axes") {
        None => None,
        Some(v) => {
            let names: Option<Vec<String>> = v
                .as_array()
                .map(|a| a.iter().map(|x| x.as_str().map(String::from)).collect())
                .unwrap_or(None);
            match names {
                Some(n) if n.len() == 2 => Some([n[0].clone(), n[1].clone()]),
                _ => {
                    return Err(refused(
                        "refine.axes",
                        v,
                        "give the two grid axes of the plane, e.g. [\"k\", \"r\"]",
                    ));
                }
            }
        }
    };
    let levels = match table.get("levels") {
        None => return Err(refused("refine.levels", "(missing)", "give levels >= 1")),
        Some(v) => match v.as_integer() {
            Some(l) if (1..=MAX_LEVELS as i64).contains(&l) => l as u8,
            _ => {
                return Err(refused(
                    "refine.levels",
                    v,
                    format!("give a whole number from 1 to {MAX_LEVELS}"),
                ));
            }
        },
    };
    let halo = match table.get("halo") {
        None => 1,
        Some(v) => match v.as_integer() {
            Some(h) if (0..=1000).contains(&h) => h as u32,
            _ => return Err(refused("refine.halo", v, "give a whole number >= 0")),
        },
    };
    let known = criterion_observables();
    let entries = match table.get("on") {
        None => {
            return Err(refused(
                "refine.on",
                "(missing)",
                "give at least one [[refine.on]] criterion",
            ));
        }
        Some(toml::Value::Array(a)) if !a.is_empty() => a,
        Some(v) => {
            return Err(refused(
                "refine.on",
                v,
                "give at least one [[refine.on]] criterion",
            ));
        }
    };
    let mut criteria = Vec::new();
    for (n, entry) in entries.iter().enumerate() {
        let at = |k: &str| format!("refine.on[{n}].{k}");
        let Some(t) = entry.as_table() else {
            return Err(refused(
                &format!("refine.on[{n}]"),
                entry,
                "expected a table",
            ));
        };
        for (key, value) in t {
            if !["obs", "threshold", "delta"].contains(&key.as_str()) {
                return Err(refused(
                    &at(key),
                    value,
                    "unknown key (known: obs, threshold, delta)",
                ));
            }
        }
        let obs = match t.get("obs") {
            Some(toml::Value::String(s)) => s.clone(),
            Some(v) => return Err(refused(&at("obs"), v, "give an observable name")),
            None => return Err(refused(&at("obs"), "(missing)", "give an observable name")),
        };
        let number = |key: &str| -> Result<Option<f64>, RefineError> {
            match t.get(key) {
                None => Ok(None),
                Some(v) => match v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) {
                    Some(x) if x.is_finite() => Ok(Some(x)),
                    _ => Err(refused(&at(key), v, "give a finite number")),
                },
            }
        };
        let (threshold, delta) = (number("threshold")?, number("delta")?);
        let rule_key = if threshold.is_some() {
            "threshold"
        } else {
            "delta"
        };
        if !known.contains(&obs.as_str()) {
            let flag = OBSERVABLE_COLUMNS.iter().any(|(name, c)| {
                *name == obs && matches!(c, ObsColumn::Bool(..) | ObsColumn::U64(..))
            });
            let message = if flag {
                format!(
                    "{obs} has no per-point mean to compare (it is not a numeric observable); \
                     use one of: {}",
                    known.join(", ")
                )
            } else {
                format!("unknown observable (known: {})", known.join(", "))
            };
            let key = if flag && (threshold.is_some() || delta.is_some()) {
                at(rule_key)
            } else {
                at("obs")
            };
            return Err(refused(&key, format!("{obs:?}"), message));
        }
        let rule = match (threshold, delta) {
            (Some(t), None) => Rule::Threshold(t),
            (None, Some(d)) if d >= 0.0 => Rule::Delta(d),
            (None, Some(d)) => return Err(refused(&at("delta"), d, "give a delta >= 0")),
            (None, None) => {
                return Err(refused(
                    &format!("refine.on[{n}]"),
                    format!("{obs:?}"),
                    "give threshold or delta",
                ));
            }
            (Some(_), Some(_)) => {
                return Err(refused(
                    &format!("refine.on[{n}]"),
                    format!("{obs:?}"),
                    "give threshold or delta, not both (use two [[refine.on]] entries)",
                ));
            }
        };
        let column = if FRACTION_COLUMNS.contains(&obs.as_str()) {
            obs.clone()
        } else {
            format!("{obs}_mean")
        };
        criteria.push(Criterion { obs, column, rule });
    }
    Ok(RefineTable {
        axes,
        levels,
        halo,
        criteria,
    })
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

/// One level's cells: the coordinates of both axes, which cells are active (all corners
/// computed) and, once the next level is decided, which are refined.
#[derive(Debug, Clone)]
struct LevelCells {
    xs: Vec<usize>,
    ys: Vec<usize>,
    active: Vec<bool>,
    refined: Option<Vec<bool>>,
}

impl LevelCells {
    fn cells(&self) -> (usize, usize) {
        (self.xs.len() - 1, self.ys.len() - 1)
    }
}

/// The levels of one plane decided so far.
#[derive(Debug, Clone)]
pub struct PlaneSchedule {
    nx: usize,
    ny: usize,
    levels: u8,
    halo: usize,
    /// The level at which each node (`i * ny + j`) is first computed, or [`NOT_COMPUTED`].
    pub node_level: Vec<u8>,
    steps: Vec<LevelCells>,
}

impl PlaneSchedule {
    /// Level 0 of an `nx × ny` plane refined to `levels` with `halo`.
    pub fn new(nx: usize, ny: usize, levels: u8, halo: u32) -> PlaneSchedule {
        let stride = 1usize << levels;
        let (xs, ys) = (coords(nx, stride), coords(ny, stride));
        let mut node_level = vec![NOT_COMPUTED; nx * ny];
        for &x in &xs {
            for &y in &ys {
                node_level[x * ny + y] = 0;
            }
        }
        let count = (xs.len() - 1) * (ys.len() - 1);
        PlaneSchedule {
            nx,
            ny,
            levels,
            halo: halo as usize,
            node_level,
            steps: vec![LevelCells {
                xs,
                ys,
                active: vec![true; count],
                refined: None,
            }],
        }
    }

    /// The deepest level decided.
    pub fn level(&self) -> u8 {
        (self.steps.len() - 1) as u8
    }

    /// Whether the finest level is decided.
    pub fn is_final(&self) -> bool {
        self.level() == self.levels
    }

    /// The nodes first computed at `level`, in index order.
    pub fn nodes_at(&self, level: u8) -> impl Iterator<Item = usize> + '_ {
        (0..self.node_level.len()).filter(move |&n| self.node_level[n] == level)
    }

    /// The corner nodes of cell `(a, b)` of a level.
    fn corners(&self, step: &LevelCells, a: usize, b: usize) -> [usize; 4] {
        let ny = self.ny;
        let (x0, x1, y0, y1) = (step.xs[a], step.xs[a + 1], step.ys[b], step.ys[b + 1]);
        [x0 * ny + y0, x0 * ny + y1, x1 * ny + y0, x1 * ny + y1]
    }

    /// Decides the next level: the active cells of the deepest level whose corners disagree
    /// (`disagree` gets their four corner nodes), with their halo, are refined, and every node
    /// of their sub-cells is computed at the next level. Does nothing at the finest level.
    pub fn advance(&mut self, disagree: impl Fn([usize; 4]) -> bool) {
        if self.is_final() {
            return;
        }
        let l = self.steps.len() - 1;
        let cur = &self.steps[l];
        let (cx, cy) = cur.cells();
        let mut marked = vec![false; cx * cy];
        for a in 0..cx {
            for b in 0..cy {
                if cur.active[a * cy + b] && disagree(self.corners(cur, a, b)) {
                    marked[a * cy + b] = true;
                }
            }
        }
        let h = self.halo;
        let mut refined = vec![false; cx * cy];
        for a in 0..cx {
            for b in 0..cy {
                if marked[a * cy + b] {
                    for ra in a.saturating_sub(h)..=(a + h).min(cx - 1) {
                        for rb in b.saturating_sub(h)..=(b + h).min(cy - 1) {
                            refined[ra * cy + rb] = true;
                        }
                    }
                }
            }
        }
        let stride = 1usize << (self.levels as usize - l - 1);
        let (xs, ys) = (coords(self.nx, stride), coords(self.ny, stride));
        // The cell of the coarser level that holds each finer cell.
        let parents = |fine: &[usize], coarse: &[usize]| -> Vec<usize> {
            let mut p = Vec::with_capacity(fine.len() - 1);
            let mut c = 0;
            for &f in &fine[..fine.len() - 1] {
                while coarse[c + 1] <= f {
                    c += 1;
                }
                p.push(c);
            }
            p
        };
        let (px, py) = (parents(&xs, &cur.xs), parents(&ys, &cur.ys));
        let mut next = LevelCells {
            active: vec![false; (xs.len() - 1) * (ys.len() - 1)],
            xs,
            ys,
            refined: None,
        };
        let (nx_cells, ny_cells) = next.cells();
        let level = (l + 1) as u8;
        for a in 0..nx_cells {
            for b in 0..ny_cells {
                if refined[px[a] * cy + py[b]] {
                    next.active[a * ny_cells + b] = true;
                    for node in self.corners(&next, a, b) {
                        if self.node_level[node] == NOT_COMPUTED {
                            self.node_level[node] = level;
                        }
                    }
                }
            }
        }
        self.steps[l].refined = Some(refined);
        self.steps.push(next);
    }

    /// Every node's value: `values[node]` where the node is computed, otherwise bilinear
    /// interpolation between the corners of the deepest active cell that holds it (whose
    /// corners agree, or it would have been refined). With `log`, interpolates the logarithm
    /// when all four corners are positive. A corner without a value leaves the node without one.
    pub fn fill(&self, values: &[Option<f64>], log: bool) -> Vec<Option<f64>> {
        let ny = self.ny;
        let mut out: Vec<Option<f64>> = (0..self.node_level.len())
            .map(|n| {
                if self.node_level[n] == NOT_COMPUTED {
                    None
                } else {
                    values[n]
                }
            })
            .collect();
        for step in &self.steps {
            let (cx, cy) = step.cells();
            for a in 0..cx {
                for b in 0..cy {
                    if !step.active[a * cy + b] {
                        continue;
                    }
                    let c = self.corners(step, a, b);
                    let v: Option<Vec<f64>> = c.iter().map(|&n| values[n]).collect();
                    let (x0, x1, y0, y1) = (step.xs[a], step.xs[a + 1], step.ys[b], step.ys[b + 1]);
                    let use_log = log
                        && v.as_ref()
                            .is_some_and(|v| v.iter().all(|&x| x > 0.0 && x.is_finite()));
                    for x in x0..=x1 {
                        for y in y0..=y1 {
                            if self.node_level[x * ny + y] != NOT_COMPUTED {
                                continue;
                            }
                            out[x * ny + y] = v.as_ref().map(|v| {
                                let u = (x - x0) as f64 / (x1 - x0) as f64;
                                let w = (y - y0) as f64 / (y1 - y0) as f64;
                                let f = |q: f64| if use_log { q.ln() } else { q };
                                let g = (1.0 - u) * (1.0 - w) * f(v[0])
                                    + (1.0 - u) * w * f(v[1])
                                    + u * (1.0 - w) * f(v[2])
                                    + u * w * f(v[3]);
                                if use_log { g.exp() } else { g }
                            });
                        }
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs every level of an `nx × ny` plane on the classes `class(i, j)`: a cell disagrees
    /// when its corners' classes differ.
    fn schedule(
        nx: usize,
        ny: usize,
        levels: u8,
        halo: u32,
        class: impl Fn(usize, usize) -> bool,
    ) -> PlaneSchedule {
        let mut s = PlaneSchedule::new(nx, ny, levels, halo);
        while !s.is_final() {
            s.advance(|c| {
                let k: Vec<bool> = c.iter().map(|&n| class(n / ny, n % ny)).collect();
                k.iter().any(|&x| x != k[0])
            });
        }
        s
    }

    #[test]
    fn level_zero_takes_every_stride_th_value_and_both_ends() {
        assert_eq!(coords(9, 4), [0, 4, 8]);
        assert_eq!(coords(10, 4), [0, 4, 8, 9]);
        assert_eq!(coords(5, 1), [0, 1, 2, 3, 4]);
        let s = PlaneSchedule::new(10, 9, 2, 1);
        let level0: Vec<(usize, usize)> = s.nodes_at(0).map(|n| (n / 9, n % 9)).collect();
        let want: Vec<(usize, usize)> = [0, 4, 8, 9]
            .iter()
            .flat_map(|&x| [0, 4, 8].map(|y| (x, y)))
            .collect();
        assert_eq!(level0, want);
        assert!(check_levels(2, 5).is_ok());
        assert!(check_levels(3, 5).unwrap_err().contains("at most 2"));
        assert!(check_levels(1, 2).unwrap_err().contains("at least 3"));
        assert!(check_levels(6, 100).is_ok() && check_levels(7, 100).is_err());
    }

    /// A circle crosses the plane: every finest cell the curve crosses ends up with all four
    /// corners computed, so nothing near the boundary is interpolated.
    #[test]
    fn every_cell_the_boundary_crosses_is_refined_to_the_finest_level() {
        for (nx, ny, levels) in [(33, 33, 4), (37, 30, 3), (100, 100, 4), (21, 50, 2)] {
            let (cx, cy, rad) = (0.45 * nx as f64, 0.6 * ny as f64, 0.35 * nx.min(ny) as f64);
            let f = |i: usize, j: usize| (i as f64 - cx).hypot(j as f64 - cy) - rad;
            let inside = |i: usize, j: usize| f(i, j) < 0.0;
            for halo in [0, 1] {
                let s = schedule(nx, ny, levels, halo, inside);
                assert!(s.is_final());
                let mut crossed = 0;
                for i in 0..nx - 1 {
                    for j in 0..ny - 1 {
                        let k = [
                            inside(i, j),
                            inside(i, j + 1),
                            inside(i + 1, j),
                            inside(i + 1, j + 1),
                        ];
                        if k.iter().all(|&x| x == k[0]) {
                            continue;
                        }
                        crossed += 1;
                        for (x, y) in [(i, j), (i, j + 1), (i + 1, j), (i + 1, j + 1)] {
                            assert_ne!(
                                s.node_level[x * ny + y],
                                NOT_COMPUTED,
                                "{nx}x{ny} levels {levels} halo {halo}: cell ({i}, {j}) is crossed"
                            );
                        }
                    }
                }
                assert!(crossed > 0);
                let computed = s.node_level.iter().filter(|&&l| l != NOT_COMPUTED).count();
                assert!(
                    computed < nx * ny,
                    "{nx}x{ny}: refinement computed everything"
                );
                // Interpolating the class as 0/1 gives every node its true class.
                let values: Vec<Option<f64>> = (0..nx * ny)
                    .map(|n| Some(f64::from(u8::from(inside(n / ny, n % ny)))))
                    .collect();
                let filled = s.fill(&values, false);
                for n in 0..nx * ny {
                    assert_eq!(filled[n], values[n], "node {n}");
                }
            }
        }
    }

    /// Halo 1 adds exactly the neighbouring cells of a disagreeing cell at each level.
    #[test]
    fn halo_refines_the_neighbouring_cells() {
        // One disagreeing node in the middle of a 17 × 17 plane at level 0 (stride 8 with 2
        // levels is not allowed: use 3 levels, stride 8).
        let class = |i: usize, j: usize| (i, j) == (8, 8);
        let plain = {
            let mut s = PlaneSchedule::new(17, 17, 3, 0);
            s.advance(|c| c.iter().any(|&n| class(n / 17, n % 17)));
            s
        };
        // Level 0 has 2 × 2 cells, all touching (8, 8): all are refined either way.
        assert_eq!(plain.nodes_at(1).count(), 25 - 9);
        // A corner node of a 33 × 33 plane at stride 8: only the corner cell disagrees.
        let class = |i: usize, j: usize| (i, j) == (0, 0);
        for (halo, cells) in [(0u32, 1usize), (1, 4), (2, 9)] {
            let mut s = PlaneSchedule::new(33, 33, 3, halo);
            s.advance(|c| c.iter().any(|&n| class(n / 33, n % 33)));
            let side = 2 * cells.isqrt() + 1; // nodes per side of the refined square, stride 4
            assert_eq!(
                s.nodes_at(1).count(),
                side * side - (cells.isqrt() + 1).pow(2),
                "halo {halo}"
            );
        }
    }

    /// An axis whose length is not 2^levels + 1: the last cell is shorter, and is carried to
    /// the next level whole when the next stride adds no coordinate inside it.
    #[test]
    fn short_edge_cells_at_the_end_of_an_axis() {
        // 11 values, 3 levels: level 0 at 0, 8, 10; level 1 at 0, 4, 8, 10; level 2 at 0, 2,
        // …, 10; level 3 every value.
        let class = |_: usize, j: usize| j >= 9;
        let s = schedule(3, 11, 1, 0, class);
        assert!(s.is_final());
        let s = schedule(11, 11, 3, 0, class);
        for i in 0..11 {
            for j in 8..11 {
                assert_ne!(s.node_level[i * 11 + j], NOT_COMPUTED, "({i}, {j})");
            }
        }
        // The boundary lies in the short cell [8, 10] only: nothing left of 8 but level 0 and
        // the nodes of the cells that touch [8, 10] is computed.
        for i in 0..11 {
            for j in 0..8 {
                let l = s.node_level[i * 11 + j];
                assert!(
                    l == NOT_COMPUTED || j == 0 || j % 4 == 0 || j >= 8,
                    "({i}, {j}) at {l}"
                );
            }
        }
        assert_eq!(s.node_level[10 * 11 + 10], 0);
        assert_eq!(s.node_level[9 * 11 + 9], 3);
    }

    #[test]
    fn fill_is_bilinear_and_log_linear() {
        // No refinement (everything agrees): every node comes from the level-0 corners.
        let s = {
            let mut s = PlaneSchedule::new(5, 5, 2, 0);
            s.advance(|_| false);
            s.advance(|_| false);
            s
        };
        assert_eq!(s.node_level.iter().filter(|&&l| l == 0).count(), 4);
        let lin = |i: usize, j: usize| 1.0 + 2.0 * i as f64 + 3.0 * j as f64;
        let values: Vec<Option<f64>> = (0..25).map(|n| Some(lin(n / 5, n % 5))).collect();
        let filled = s.fill(&values, false);
        for n in 0..25 {
            assert!((filled[n].unwrap() - values[n].unwrap()).abs() < 1e-12);
        }
        let exp = |i: usize, j: usize| (-(i as f64) - 2.0 * j as f64).exp();
        let values: Vec<Option<f64>> = (0..25).map(|n| Some(exp(n / 5, n % 5))).collect();
        let filled = s.fill(&values, true);
        for n in 0..25 {
            let (a, b) = (filled[n].unwrap(), values[n].unwrap());
            assert!((a / b - 1.0).abs() < 1e-12, "{n}: {a} {b}");
        }
        let mut holes = values.clone();
        holes[0] = None;
        assert_eq!(s.fill(&holes, true)[6], None);
    }

    #[test]
    fn criteria_compare_corners() {
        let t = Criterion {
            obs: "theta_err".into(),
            column: "theta_err_mean".into(),
            rule: Rule::Threshold(1e-5),
        };
        assert!(!t.disagree(&[Some(1e-6), Some(2e-6), Some(0.0), Some(9e-6)]));
        assert!(t.disagree(&[Some(1e-6), Some(2e-5), Some(0.0), Some(9e-6)]));
        assert!(t.disagree(&[Some(1e-6), None, Some(0.0), Some(9e-6)]));
        assert!(!t.disagree(&[None, None, None, None]));
        let d = Criterion {
            rule: Rule::Delta(0.5),
            ..t
        };
        assert!(!d.disagree(&[Some(1.0), Some(1.5), Some(1.2), Some(1.0)]));
        assert!(d.disagree(&[Some(1.0), Some(1.51), Some(1.2), Some(1.0)]));
    }

    fn table(text: &str) -> Result<RefineTable, RefineError> {
        parse_table(&toml::from_str(text).unwrap())
    }

    #[test]
    fn bad_tables_are_refused_naming_the_key() {
        let ok = "levels = 2\n[[on]]\nobs = \"clusters\"\ndelta = 0.5\n";
        let t = table(ok).unwrap();
        assert_eq!((t.levels, t.halo, t.axes.clone()), (2, 1, None));
        assert_eq!(t.criteria[0].column, "clusters_mean");
        for (text, key) in [
            (
                "levels = 0\n[[on]]\nobs = \"clusters\"\ndelta = 0.5\n",
                "refine.levels",
            ),
            ("levels = 2\n", "refine.on"),
            ("levels = 2\non = []\n", "refine.on"),
            (
                "levels = 2\n[[on]]\nobs = \"nope\"\ndelta = 0.5\n",
                "refine.on[0].obs",
            ),
            (
                "levels = 2\n[[on]]\nobs = \"synchronized\"\nthreshold = 0.5\n",
                "refine.on[0].threshold",
            ),
            (
                "levels = 2\n[[on]]\nobs = \"clusters\"\ndelta = -0.5\n",
                "refine.on[0].delta",
            ),
            ("levels = 2\n[[on]]\nobs = \"clusters\"\n", "refine.on[0]"),
            (
                "levels = 2\naxes = [\"k\"]\n[[on]]\nobs = \"clusters\"\ndelta = 1\n",
                "refine.axes",
            ),
            (
                "levels = 2\nbogus = 1\n[[on]]\nobs = \"clusters\"\ndelta = 1\n",
                "refine.bogus",
            ),
        ] {
            let e = table(text).unwrap_err();
            assert_eq!(e.key, key, "{text}: {e:?}");
        }
    }
}
