//! [`PlaneSchedule`]: the levels of one plane (or line), the cells each level splits, and the
//! fill of the nodes no level computes.
//!
//! A cell is a rectangle of node indices whose four corners are computed (on a line, an
//! interval: `y0 == y1 == 0`). Level `l` steps by `2^(levels - l)`; splitting a cell along an
//! axis cuts it at the next level's coordinates inside it. Which cells split:
//!
//! - a cell a criterion finds unresolved ([`PlaneSchedule::advance`]) along the axes it names
//!   (both axes with [`Split::Both`]);
//! - the cells within `halo` cells of it, along the same axes. With [`Split::Both`] every cell
//!   of a level is a square of that level's grid, and the halo also takes the squares of coarser
//!   cells around it (the rule of every folder written before `split` existed); with
//!   [`Split::AsNeeded`] the halo takes the level's own cells only, each reaching `halo` times
//!   its own extent along each axis.

use super::{Criterion, Estimate, NOT_COMPUTED, Rule, Split, coords};

/// Axes along which a cell is to be split.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Wants {
    x: bool,
    y: bool,
}

impl Wants {
    const BOTH: Wants = Wants { x: true, y: true };

    fn any(self) -> bool {
        self.x || self.y
    }

    fn or(self, o: Wants) -> Wants {
        Wants {
            x: self.x || o.x,
            y: self.y || o.y,
        }
    }
}

/// One cell of a level.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Cell {
    x0: usize,
    x1: usize,
    y0: usize,
    y1: usize,
    /// The rectangle `(x0, x1, y0, y1)` it was cut from (a cell of the previous level, or a
    /// square the halo took from a coarser cell); `None` at level 0 (nothing inside computed).
    parent: Option<(usize, usize, usize, usize)>,
    /// Axes along which the parent was to be split but had no coordinate inside it to cut at:
    /// the cell carries that want to the next level.
    carried: Wants,
}

impl Cell {
    /// A cell with nothing computed inside (level 0, or a square the halo takes).
    fn fresh((x0, x1): (usize, usize), (y0, y1): (usize, usize)) -> Cell {
        Cell {
            x0,
            x1,
            y0,
            y1,
            parent: None,
            carried: Wants::default(),
        }
    }
}

/// One level: its stride and its cells, sorted by `(x0, y0)`.
#[derive(Debug, Clone)]
struct Level {
    stride: usize,
    cells: Vec<Cell>,
}

/// The consecutive pairs of `c`, or `(c0, c0)` for a one-value axis.
fn intervals(c: &[usize]) -> Vec<(usize, usize)> {
    if c.len() == 1 {
        vec![(c[0], c[0])]
    } else {
        c.windows(2).map(|w| (w[0], w[1])).collect()
    }
}

/// The pieces of `[a, b]` cut at the coordinates of `c` inside it.
fn cut(a: usize, b: usize, c: &[usize]) -> Vec<(usize, usize)> {
    let inside: Vec<usize> = c.iter().copied().filter(|&v| v > a && v < b).collect();
    let mut bounds = vec![a];
    bounds.extend(inside);
    bounds.push(b);
    if a == b {
        return vec![(a, a)];
    }
    bounds.windows(2).map(|w| (w[0], w[1])).collect()
}

/// The levels of one plane decided so far.
#[derive(Debug, Clone)]
pub struct PlaneSchedule {
    nx: usize,
    ny: usize,
    levels: u8,
    halo: usize,
    split: Split,
    /// The level at which each node (`i * ny + j`) is first computed, or [`NOT_COMPUTED`].
    pub node_level: Vec<u8>,
    steps: Vec<Level>,
}

impl PlaneSchedule {
    /// Level 0 of an `nx × ny` plane (`ny = 1`: a line) refined to `levels` with `halo`.
    pub fn new(nx: usize, ny: usize, levels: u8, halo: u32, split: Split) -> PlaneSchedule {
        let stride = 1usize << levels;
        let (xs, ys) = (coords(nx, stride), coords(ny, stride));
        let mut node_level = vec![NOT_COMPUTED; nx * ny];
        for &x in &xs {
            for &y in &ys {
                node_level[x * ny + y] = 0;
            }
        }
        let mut cells = Vec::new();
        for &x in &intervals(&xs) {
            for &y in &intervals(&ys) {
                cells.push(Cell::fresh(x, y));
            }
        }
        PlaneSchedule {
            nx,
            ny,
            levels,
            halo: halo as usize,
            split,
            node_level,
            steps: vec![Level { stride, cells }],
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

    /// The schedule as it stood once `level` was decided (itself when `level` is deeper).
    pub fn upto(&self, level: u8) -> PlaneSchedule {
        let keep = (level as usize + 1).min(self.steps.len());
        PlaneSchedule {
            node_level: self
                .node_level
                .iter()
                .map(|&l| if l <= level { l } else { NOT_COMPUTED })
                .collect(),
            steps: self.steps[..keep].to_vec(),
            ..self.clone()
        }
    }

    /// The cells of the deepest level.
    #[cfg(test)]
    pub fn cells(&self) -> usize {
        self.steps.last().expect("level 0").cells.len()
    }

    /// The corner nodes of a cell: `(x0, y0)`, `(x0, y1)`, `(x1, y0)`, `(x1, y1)`.
    fn corners(&self, c: &Cell) -> [usize; 4] {
        let ny = self.ny;
        [
            c.x0 * ny + c.y0,
            c.x0 * ny + c.y1,
            c.x1 * ny + c.y0,
            c.x1 * ny + c.y1,
        ]
    }

    /// Decides the next level from the nodes computed so far: `values[k][node]` is criterion
    /// `k`'s estimate at each node (`None`: no value). Does nothing at the finest level.
    pub fn advance(&mut self, criteria: &[Criterion], values: &[Vec<Option<Estimate>>]) {
        if self.is_final() {
            return;
        }
        let l = self.steps.len() - 1;
        let wants: Vec<Wants> = self.steps[l]
            .cells
            .iter()
            .map(|c| self.wants(c, criteria, values))
            .collect();
        let (split, taken) = self.spread(&wants);
        let stride = self.steps[l].stride / 2;
        let (xs, ys) = (coords(self.nx, stride), coords(self.ny, stride));
        let mut next = Vec::new();
        let cur = &self.steps[l].cells;
        for (c, w) in cur.iter().chain(&taken).zip(split) {
            if !w.any() {
                continue;
            }
            let parent = Some((c.x0, c.x1, c.y0, c.y1));
            let along_x = if w.x {
                cut(c.x0, c.x1, &xs)
            } else {
                vec![(c.x0, c.x1)]
            };
            let along_y = if w.y {
                cut(c.y0, c.y1, &ys)
            } else {
                vec![(c.y0, c.y1)]
            };
            let carried = Wants {
                x: w.x && along_x.len() == 1 && c.x1 - c.x0 > 1,
                y: w.y && along_y.len() == 1 && c.y1 - c.y0 > 1,
            };
            for &(x0, x1) in &along_x {
                for &(y0, y1) in &along_y {
                    next.push(Cell {
                        x0,
                        x1,
                        y0,
                        y1,
                        parent,
                        carried,
                    });
                }
            }
        }
        next.sort_by_key(|c| (c.x0, c.y0));
        let level = (l + 1) as u8;
        for c in &next {
            for node in self.corners(c) {
                if self.node_level[node] == NOT_COMPUTED {
                    self.node_level[node] = level;
                }
            }
        }
        self.steps.push(Level {
            stride,
            cells: next,
        });
    }

    /// The axes along which the criteria split cell `c` of level `l`.
    fn wants(&self, c: &Cell, criteria: &[Criterion], values: &[Vec<Option<Estimate>>]) -> Wants {
        let corners = self.corners(c);
        let mut out = Wants::default();
        for (k, crit) in criteria.iter().enumerate() {
            let e = corners.map(|n| values[k][n]);
            let log = crit.log() && e.iter().all(|v| v.is_some_and(|v| v.value > 0.0));
            let any = |pairs: [(usize, usize); 2]| {
                pairs
                    .iter()
                    .any(|&(a, b)| crit.pair_disagrees(e[a], e[b], log))
            };
            let (dx, dy, dd) = (
                any([(0, 2), (1, 3)]),
                any([(0, 1), (2, 3)]),
                any([(0, 3), (1, 2)]),
            );
            let mut w = match self.split {
                Split::Both if dx || dy || dd => Wants::BOTH,
                Split::Both => Wants::default(),
                Split::AsNeeded => Wants {
                    x: dx || (dd && !dy),
                    y: dy || (dd && !dx),
                },
            };
            if matches!(crit.rule, Rule::Tolerance(_)) {
                let evidence = self.evidence(c, crit, &values[k]);
                w = match self.split {
                    Split::Both if !evidence.any() => Wants::default(),
                    Split::Both => w,
                    Split::AsNeeded => Wants {
                        x: w.x && evidence.x,
                        y: w.y && evidence.y,
                    },
                };
            }
            out = out.or(w);
        }
        Wants {
            x: out.x && c.x1 > c.x0,
            y: out.y && c.y1 > c.y0,
        }
    }

    /// Along which axes the fill of cell `c`'s parent missed the parent's new nodes by more than
    /// the tolerance (a node inside the parent along one axis tells of that axis; one inside
    /// along both, of both unless an edge node already says which), with the wants the cell
    /// carries. A cell of level 0 has no computed node inside: its corners decide alone.
    fn evidence(&self, c: &Cell, crit: &Criterion, values: &[Option<Estimate>]) -> Wants {
        let Some((x0, x1, y0, y1)) = c.parent else {
            return Wants::BOTH;
        };
        let parent = &Cell::fresh((x0, x1), (y0, y1));
        let corners = self.corners(parent).map(|n| values[n]);
        let Some(v) = corners
            .iter()
            .map(|e| e.map(|e| e.value))
            .collect::<Option<Vec<f64>>>()
        else {
            return Wants::BOTH;
        };
        let log = crit.log() && v.iter().all(|&x| x > 0.0);
        let f = |q: f64| if log { q.ln() } else { q };
        let (mut mx, mut my, mut mc) = (false, false, false);
        for x in parent.x0..=parent.x1 {
            for y in parent.y0..=parent.y1 {
                let node = x * self.ny + y;
                let inside_x = x > parent.x0 && x < parent.x1;
                let inside_y = y > parent.y0 && y < parent.y1;
                if !(inside_x || inside_y) || self.node_level[node] == NOT_COMPUTED {
                    continue;
                }
                let Some(e) = values[node] else { continue };
                let fill = bilinear(&v, weights(parent, x, y), f);
                if crit.misses(fill, e, log) {
                    match (inside_x, inside_y) {
                        (true, false) => mx = true,
                        (false, true) => my = true,
                        _ => mc = true,
                    }
                }
            }
        }
        Wants {
            x: mx || (mc && !my),
            y: my || (mc && !mx),
        }
        .or(c.carried)
    }

    /// The split of every cell of the deepest level (the criteria's `wants` widened by the
    /// halo), then the squares the halo takes from coarser cells ([`Split::Both`] only), with
    /// theirs.
    fn spread(&self, wants: &[Wants]) -> (Vec<Wants>, Vec<Cell>) {
        let level = self.steps.last().expect("level 0");
        let (xs, ys) = (coords(self.nx, level.stride), coords(self.ny, level.stride));
        let (gx, gy) = (
            xs.len().saturating_sub(1).max(1),
            ys.len().saturating_sub(1).max(1),
        );
        let index = |c: &[usize], v: usize| c.binary_search(&v).expect("cells lie on the grid");
        // Grid squares [ga0, ga1) × [gb0, gb1) of a cell.
        let span = |c: &Cell| {
            let (a0, b0) = (index(&xs, c.x0), index(&ys, c.y0));
            let a1 = if c.x1 > c.x0 {
                index(&xs, c.x1)
            } else {
                a0 + 1
            };
            let b1 = if c.y1 > c.y0 {
                index(&ys, c.y1)
            } else {
                b0 + 1
            };
            (a0, a1, b0, b1)
        };
        // Which cell covers each grid square (cells of a level do not overlap).
        let mut owner: Vec<Option<usize>> = vec![None; gx * gy];
        for (i, c) in level.cells.iter().enumerate() {
            let (a0, a1, b0, b1) = span(c);
            for a in a0..a1 {
                for b in b0..b1 {
                    owner[a * gy + b] = Some(i);
                }
            }
        }
        let mut split = wants.to_vec();
        let mut taken: Vec<Wants> = vec![Wants::default(); gx * gy];
        let h = self.halo;
        for (i, c) in level.cells.iter().enumerate() {
            if !wants[i].any() {
                continue;
            }
            let (a0, a1, b0, b1) = span(c);
            let (ra, rb) = (h * (a1 - a0), h * (b1 - b0));
            for a in a0.saturating_sub(ra)..(a1 + ra).min(gx) {
                for b in b0.saturating_sub(rb)..(b1 + rb).min(gy) {
                    match owner[a * gy + b] {
                        Some(j) => split[j] = split[j].or(wants[i]),
                        None if self.split == Split::Both => {
                            taken[a * gy + b] = taken[a * gy + b].or(wants[i]);
                        }
                        None => {}
                    }
                }
            }
        }
        let mut squares = Vec::new();
        let (ix, iy) = (intervals(&xs), intervals(&ys));
        for a in 0..gx {
            for b in 0..gy {
                if taken[a * gy + b].any() {
                    squares.push(Cell::fresh(ix[a], iy[b]));
                    split.push(taken[a * gy + b]);
                }
            }
        }
        (split, squares)
    }

    /// Every node's value: `values[node]` where the node is computed, otherwise bilinear
    /// interpolation between the corners of the deepest cell that holds it (a cell that was not
    /// split, or it would hold finer ones). With `log`, interpolates the logarithm when all
    /// four corners are positive. A corner without a value leaves the node without one.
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
        for c in self.steps.iter().flat_map(|s| &s.cells) {
            let v: Option<Vec<f64>> = self.corners(c).iter().map(|&n| values[n]).collect();
            let use_log = log
                && v.as_ref()
                    .is_some_and(|v| v.iter().all(|&x| x > 0.0 && x.is_finite()));
            for x in c.x0..=c.x1 {
                for y in c.y0..=c.y1 {
                    if self.node_level[x * ny + y] != NOT_COMPUTED {
                        continue;
                    }
                    out[x * ny + y] = v.as_ref().map(|v| {
                        let f = |q: f64| if use_log { q.ln() } else { q };
                        let g = bilinear(v, weights(c, x, y), f);
                        if use_log { g.exp() } else { g }
                    });
                }
            }
        }
        out
    }
}

/// The bilinear interpolation of `f` of the corners `v` (in [`PlaneSchedule::corners`] order)
/// at weights `(u, w)`.
fn bilinear(v: &[f64], (u, w): (f64, f64), f: impl Fn(f64) -> f64) -> f64 {
    (1.0 - u) * (1.0 - w) * f(v[0])
        + (1.0 - u) * w * f(v[1])
        + u * (1.0 - w) * f(v[2])
        + u * w * f(v[3])
}

/// The bilinear weights of node `(x, y)` in cell `c` (0 along a one-value axis).
fn weights(c: &Cell, x: usize, y: usize) -> (f64, f64) {
    let frac = |v: usize, a: usize, b: usize| {
        if b > a {
            (v - a) as f64 / (b - a) as f64
        } else {
            0.0
        }
    };
    (frac(x, c.x0, c.x1), frac(y, c.y0, c.y1))
}

#[cfg(test)]
#[path = "schedule_tests.rs"]
mod tests;
