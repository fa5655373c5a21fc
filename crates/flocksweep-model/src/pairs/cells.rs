//! The cell list: a uniform grid of square cells of side r (a hair more, see [`CELL_SLACK`]),
//! so that each agent meets only the agents of its own and the neighbouring cells.
//!
//! The plane is unbounded, so the grid is not an array over a bounding box: agents are sorted
//! by cell key (row, column), which makes every occupied cell a contiguous run and every row
//! of cells a contiguous stretch. Each pair is visited once through the half shell of a cell:
//! the rest of its own cell plus the cell to its right (contiguous when occupied), and the
//! three cells above it (contiguous too). Both are ranges of later positions, which is exactly
//! what the row loop of [`crate::pairs::rows`] takes, so the cell list runs that loop, in the compiled
//! version of the step's kernel, on sorted copies of the buffers, then scatters the sums back.
//!
//! Results equal all-pairs up to the order of summation. Everything here is integer or
//! exactly rounded arithmetic on the state, so the same state gives the same bits everywhere.

use crate::pairs::kernel::Kernel;
use crate::pairs::lanes::{Buffers, PairBuffers, padded};

/// The cell side is r·(1 + CELL_SLACK), so that rounding in ⌊x/side⌋ can never put two
/// agents closer than r two cells apart (for |x|/r below [`MAX_CELL_COORD`]).
pub(crate) const CELL_SLACK: f64 = 1e-9;

/// Agents farther than this many cells from the origin make the step use all-pairs.
pub(crate) const MAX_CELL_COORD: f64 = 1e6;

/// Sorted copies and the row ranges of the last build; reused from step to step.
#[derive(Debug, Clone, Default)]
pub(crate) struct CellList {
    pub(crate) in_use: bool,
    order: Vec<(u64, u32)>,
    cells: Vec<(u64, u32, u32)>,
    rows: Vec<[u32; 4]>,
    bufs: Buffers,
}

fn key(cx: i64, cy: i64) -> u64 {
    const OFFSET: i64 = 1 << 31;
    (((cy + OFFSET) as u64) << 32) | ((cx + OFFSET) as u64)
}

impl CellList {
    /// Sorts the agents into cells and computes every row's ranges. Returns false (and builds
    /// nothing) when the cell list cannot be used: r not finite and positive, or an agent
    /// farther than [`MAX_CELL_COORD`] cells from the origin (or not finite).
    pub(crate) fn build(&mut self, x: &[f64], y: &[f64], radius: f64) -> bool {
        let n = x.len();
        if !(radius > 0.0 && radius.is_finite()) {
            return false;
        }
        let side = radius * (1.0 + CELL_SLACK);
        self.order.clear();
        for (i, (&xi, &yi)) in x.iter().zip(y).enumerate() {
            let (cx, cy) = ((xi / side).floor(), (yi / side).floor());
            if !(cx.abs() < MAX_CELL_COORD && cy.abs() < MAX_CELL_COORD) {
                return false;
            }
            self.order.push((key(cx as i64, cy as i64), i as u32));
        }
        self.order.sort_unstable();
        self.cells.clear();
        for (p, &(k, _)) in self.order.iter().enumerate() {
            match self.cells.last_mut() {
                Some(last) if last.0 == k => last.2 = p as u32 + 1,
                _ => self.cells.push((k, p as u32, p as u32 + 1)),
            }
        }
        let n32 = n as u32;
        self.rows.clear();
        for (c, &(k, start, end)) in self.cells.iter().enumerate() {
            let right = match self.cells.get(c + 1) {
                Some(&(k2, _, end2)) if k2 == k + 1 => end2,
                _ => end,
            };
            // The three cells above: row + 1, columns − 1 ..= + 1.
            let above_lo = k + (1 << 32) - 1;
            let above_hi = k + (1 << 32) + 1;
            let a = self.cells.partition_point(|cell| cell.0 < above_lo);
            let b = self.cells.partition_point(|cell| cell.0 <= above_hi);
            let (lo2, hi2) = if a < b {
                (self.cells[a].1, self.cells[b - 1].2)
            } else {
                (n32, n32)
            };
            for p in start..end {
                self.rows.push([p + 1, right, lo2, hi2]);
            }
        }
        true
    }
}

/// Where the padding ghosts of the sorted copies sit: far from everyone (so d² is large and
/// normal, never subnormal), and masked out of every sum anyway.
const GHOST: f64 = 1e10;

impl CellList {
    /// The flocking pair sums of [`crate::pairs::rows::flocking_pairs`] through the cell list built
    /// last (by [`CellList::build`] on this `x`, `y`): gathers sorted copies of positions and
    /// headings (`cos`, `sin` in agent order), runs the row loop on the cells' ranges with the
    /// pass buffers `chunk`, scatters the sums back into `sums` = [fx, fy, ft, count] in agent
    /// order. Returns the smallest squared neighbour distance (∞ if none).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn flocking_pairs(
        &mut self,
        kernel: Kernel,
        x: &[f64],
        y: &[f64],
        [cos, sin]: [&[f64]; 2],
        radius: f64,
        [sfx, sfy, sft, scount]: [&mut [f64]; 4],
        chunk: &mut PairBuffers,
    ) -> f64 {
        let n = x.len();
        let m = padded(n);
        if self.bufs.len() != m {
            self.bufs = Buffers::new(m, GHOST);
        }
        let [cx, cy, ccos, csin, fx, fy, ft, count] = self.bufs.parts();
        for (p, &(_, a)) in self.order.iter().enumerate() {
            let a = a as usize;
            cx[p] = x[a];
            cy[p] = y[a];
            ccos[p] = cos[a];
            csin[p] = sin[a];
        }
        let min_d2 = crate::pairs::rows::flocking_pairs(
            kernel,
            cx,
            cy,
            ccos,
            csin,
            &self.rows,
            radius * radius,
            [&mut *fx, &mut *fy, &mut *ft, &mut *count],
            chunk,
        );
        for (p, &(_, a)) in self.order.iter().enumerate() {
            let a = a as usize;
            sfx[a] = fx[p];
            sfy[a] = fy[p];
            sft[a] = ft[p];
            scount[a] = count[p];
        }
        self.in_use = true;
        min_d2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;
    use std::collections::BTreeSet;

    /// Every pair (a, b), a < b by agent index, that the rows of a build visit.
    fn visited(c: &CellList) -> Vec<(usize, usize)> {
        let agents: Vec<usize> = c.order.iter().map(|&(_, a)| a as usize).collect();
        let mut pairs = vec![];
        for (p, row) in c.rows.iter().enumerate() {
            for (lo, hi) in [(row[0], row[1]), (row[2], row[3])] {
                for q in lo..hi {
                    let (a, b) = (agents[p], agents[q as usize]);
                    pairs.push((a.min(b), a.max(b)));
                }
            }
        }
        pairs
    }

    #[test]
    fn the_half_shells_visit_every_close_pair_exactly_once() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        // Uniform, clustered (many agents per cell) and spread over a huge area.
        for (n, spread, radius) in [(300, 10.0, 1.0), (200, 0.5, 0.3), (250, 1e5, 2.0)] {
            let centres: Vec<(f64, f64)> = (0..5)
                .map(|_| (spread * rng.random::<f64>(), spread * rng.random::<f64>()))
                .collect();
            let (mut x, mut y) = (vec![], vec![]);
            for i in 0..n {
                let (cx, cy) = if i % 2 == 0 {
                    centres[i % 5]
                } else {
                    (0.0, 0.0)
                };
                x.push(cx + spread * 0.1 * rng.random::<f64>());
                y.push(cy + spread * 0.1 * rng.random::<f64>() - 3.0);
            }
            let mut c = CellList::default();
            assert!(c.build(&x, &y, radius));
            let pairs = visited(&c);
            let unique: BTreeSet<_> = pairs.iter().copied().collect();
            assert_eq!(unique.len(), pairs.len(), "a pair visited twice");
            assert!(
                pairs.iter().all(|&(a, b)| a != b),
                "an agent paired with itself"
            );
            let r2 = radius * radius;
            for a in 0..n {
                for b in a + 1..n {
                    let (dx, dy) = (x[b] - x[a], y[b] - y[a]);
                    if dx * dx + dy * dy < r2 {
                        assert!(unique.contains(&(a, b)), "close pair ({a}, {b}) missed");
                    }
                }
            }
            // Rows only name later positions, which the kernel relies on.
            for (p, row) in c.rows.iter().enumerate() {
                assert!(row[0] as usize > p && (row[2] as usize > p || row[2] >= row[3]));
            }
        }
    }

    #[test]
    fn far_or_non_finite_agents_or_a_bad_radius_refuse_the_build() {
        let mut c = CellList::default();
        assert!(!c.build(&[0.0, 2e7], &[0.0, 0.0], 1.0));
        assert!(!c.build(&[0.0, f64::NAN], &[0.0, 0.0], 1.0));
        assert!(!c.build(&[0.0, 1.0], &[0.0, 0.0], 0.0));
        assert!(!c.build(&[0.0, 1.0], &[0.0, 0.0], f64::INFINITY));
        assert!(c.build(&[0.0, 1.0], &[0.0, 0.0], 1.0));
    }
}
