//! The canonical agent order of the flocking step, and which tiles of it can interact.
//!
//! **The order.** The flocking step sums its pairs in tiles of blocks of [`LANES`] agents
//! ([`crate::pairs::tiles`]). It takes the agents in a canonical order, not in their identities' order:
//! agents sorted along a Hilbert curve over the bounding box of the state (a 2¹⁵ × 2¹⁵ grid,
//! ties by identity), re-sorted at the steps 0, [`RESORT_EVERY`], 2·[`RESORT_EVERY`], … of a
//! run. So each block of eight holds agents close together, and two blocks far apart are far
//! apart agent by agent. The order is a function of the state and of the step number alone, so
//! it is the same for every thread count, shard and resumed run; it is internal (the state
//! keeps agents in identity order, and nothing a user sees is permuted).
//!
//! **The skipping.** A tile whose two blocks' bounding boxes are at least r apart holds no pair
//! closer than r, so every one of its 64 terms is a selected-away +0 (see [`crate::pairs::tiles`]).
//! Skipping it changes no bit: a block's own sums start at +0 and a sum that starts at +0 never
//! becomes −0, so adding +0 leaves it as it is; the other block's sums *subtract* the terms,
//! and s − (+0) = s for every s, −0 included; the count adds 0 or 1 (never −0); and the
//! smallest distance is taken only over pairs closer than r. So [`Partners`] may leave out any
//! tile whose blocks cannot interact, and the sums equal those of every tile, bit for bit, as
//! long as the tiles it keeps are visited in the same order (block J ascending for each block I).
//!
//! Which tiles are kept is decided by a test on bounding boxes that is conservative under
//! rounding ([`may_interact`]). Up to [`DIRECT_BLOCKS`] blocks every pair of blocks is tested
//! at every step; above, the test runs over candidate lists built from a grid of blocks with
//! a skin ([`SKIN`]), like Verlet lists: valid while no agent has moved more than the skin
//! since the build (checked at every step), rebuilt otherwise and after every re-sort. The
//! candidate lists and the test only change how fast the step is, never its bits.

use crate::pairs::lanes::LANES;

/// Steps between two sorts of the canonical order (a sort at step 0, then every this many).
/// Part of the engine's bits: another value sums in another order.
pub(crate) const RESORT_EVERY: u64 = 64;

/// Bits per axis of the Hilbert curve's grid.
const HILBERT_BITS: u8 = 15;

/// Up to this many blocks, every pair of blocks is tested at every step (no candidate lists).
pub(crate) const DIRECT_BLOCKS: usize = 32;

/// The skin of the candidate lists, as a fraction of r: a candidate list holds the blocks
/// within r + 3·skin of each other at its build, which covers every pair closer than r until
/// some agent has moved more than the skin in x or y (each box gap shrinks by at most 2·skin
/// per axis, so the gap between boxes by at most 2√2·skin < 3·skin).
pub(crate) const SKIN: f64 = 0.25;

/// A block whose widened box covers more than this many cells of the candidate grid is tested
/// against every block instead of being entered in the grid.
const WIDE_CELLS: i64 = 16;

/// Sorts the agents of `x`, `y` along the Hilbert curve over their bounding box: `agents[p]` is
/// the agent at position p. Agents with a non-finite coordinate go last; ties (agents in the
/// same cell of the 2¹⁵ × 2¹⁵ grid) by identity, so the order is a function of the state.
pub(crate) fn hilbert_sort(x: &[f64], y: &[f64], agents: &mut Vec<u32>) {
    let n = x.len();
    let finite = |i: usize| x[i].is_finite() && y[i].is_finite();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for i in (0..n).filter(|&i| finite(i)) {
        x0 = x0.min(x[i]);
        x1 = x1.max(x[i]);
        y0 = y0.min(y[i]);
        y1 = y1.max(y[i]);
    }
    let side = (x1 - x0).max(y1 - y0);
    let top = f64::from((1u32 << HILBERT_BITS) - 1);
    let scale = if side > 0.0 && side.is_finite() {
        top / side
    } else {
        0.0
    };
    let mut keys: Vec<u64> = (0..n)
        .map(|i| {
            let curve = if finite(i) {
                // `as` saturates: the grid coordinates are 0 ..= 2¹⁵ − 1, the curve's index
                // below 2³⁰.
                let qx = ((x[i] - x0) * scale) as u16;
                let qy = ((y[i] - y0) * scale) as u16;
                u64::from(fast_hilbert::xy2h(qx, qy, HILBERT_BITS))
            } else {
                1 << 31
            };
            (curve << 32) | i as u64
        })
        .collect();
    keys.sort_unstable();
    agents.clear();
    agents.extend(keys.iter().map(|&k| k as u32));
}

/// A block's bounding box over its agents' coordinates that are not NaN: [x min, x max,
/// y min, y max]; an empty box (+∞, −∞, +∞, −∞) when it has none.
type BoundingBox = [f64; 4];

const EMPTY: BoundingBox = [
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::INFINITY,
    f64::NEG_INFINITY,
];

/// The smaller of `a` and `m`, `m` where `a` is NaN (one `minsd`).
#[inline(always)]
fn lower(a: f64, m: f64) -> f64 {
    if a < m { a } else { m }
}

/// The larger of `a` and `m`, `m` where `a` is NaN (one `maxsd`).
#[inline(always)]
fn higher(a: f64, m: f64) -> f64 {
    if a > m { a } else { m }
}

/// The bounding box of every block of the first `n` agents of `x`, `y`. NaN coordinates are
/// left out (every comparison with NaN is false): a pair with one is never near. An infinite coordinate widens its box to infinity, which only makes the test below
/// keep more tiles (or skip tiles whose agents are all infinitely far, near no one).
fn boxes_of(
    x: &[f64],
    y: &[f64],
    n: usize,
    boxes: &mut Vec<BoundingBox>,
    halves: &mut Vec<[BoundingBox; 2]>,
) {
    boxes.clear();
    halves.clear();
    for b in 0..n.div_ceil(LANES) {
        let mut hb = [EMPTY; 2];
        for (h, bx) in hb.iter_mut().enumerate() {
            let first = b * LANES + h * LANES / 2;
            for i in first..(first + LANES / 2).min(n) {
                *bx = [
                    lower(x[i], bx[0]),
                    higher(x[i], bx[1]),
                    lower(y[i], bx[2]),
                    higher(y[i], bx[3]),
                ];
            }
        }
        boxes.push(union(&hb));
        halves.push(hb);
    }
}

/// The box of a block from the boxes of its two halves.
#[inline(always)]
fn union([a, c]: &[BoundingBox; 2]) -> BoundingBox {
    [
        lower(a[0], c[0]),
        higher(a[1], c[1]),
        lower(a[2], c[2]),
        higher(a[3], c[3]),
    ]
}

/// The gaps between two boxes along x and along y (0 where they overlap; +∞ from an empty box).
#[inline(always)]
fn gaps(a: &BoundingBox, b: &BoundingBox) -> (f64, f64) {
    // NaN (∞ − ∞, from an empty box or infinite coordinates) gives a gap of 0: keep.
    let gx = higher(higher(b[0] - a[1], a[0] - b[1]), 0.0);
    let gy = higher(higher(b[2] - a[3], a[2] - b[3]), 0.0);
    (gx, gy)
}

/// Whether a pair of agents of two boxes can be near (h = d²/2 < `half_r2` as the tiles
/// compute it), given the boxes' `h` from [`box_h`], decided conservatively: false only if
/// every pair's computed h is at least `half_r2`. Rounding is monotone, so each pair's
/// computed |dx| is at least the computed gap, and likewise |dy|; the box's h, computed in
/// plain arithmetic, can exceed the true one by a few units in the last place, which the
/// factor 1 + 10⁻¹² covers.
#[inline(always)]
pub(crate) fn may_interact(h: f64, half_r2: f64) -> bool {
    h < half_r2 * (1.0 + 1e-12)
}

/// Half the squared gap between two boxes, as [`may_interact`] takes it.
#[inline(always)]
fn box_h(a: &BoundingBox, b: &BoundingBox) -> f64 {
    let (gx, gy) = gaps(a, b);
    0.5 * (gx * gx + gy * gy)
}

/// A block's two half boxes laid out for [`halves_h`]: `x` = [x min of half 0, of half 1,
/// −(x max) of half 0, of half 1], `y` likewise. Negation is exact and b − a is b + (−a) bit
/// for bit, so the gaps come out as [`gaps`] computes them, two halves at a time.
#[derive(Debug, Clone, Copy)]
struct PackedHalves {
    x: [f64; 4],
    y: [f64; 4],
}

impl PackedHalves {
    fn of([h0, h1]: &[BoundingBox; 2]) -> PackedHalves {
        PackedHalves {
            x: [h0[0], h1[0], -h0[1], -h1[1]],
            y: [h0[2], h1[2], -h0[3], -h1[3]],
        }
    }
}

/// Box `a` laid out against [`PackedHalves`]: [−(x max), −(x max), x min, x min] and the
/// same for y.
#[inline(always)]
fn against(a: &BoundingBox) -> ([f64; 4], [f64; 4]) {
    ([-a[1], -a[1], a[0], a[0]], [-a[3], -a[3], a[2], a[2]])
}

/// [`box_h`] of box `a` (laid out by [`against`]) and each of block J's two halves, the same
/// operations in the same order for each, in lanes.
#[inline(always)]
fn halves_h((ax, ay): &([f64; 4], [f64; 4]), b: &PackedHalves) -> [f64; 2] {
    let sx: [f64; 4] = std::array::from_fn(|l| b.x[l] + ax[l]);
    let sy: [f64; 4] = std::array::from_fn(|l| b.y[l] + ay[l]);
    std::array::from_fn(|k| {
        let gx = higher(higher(sx[k], sx[k + 2]), 0.0);
        let gy = higher(higher(sy[k], sy[k + 2]), 0.0);
        0.5 * (gx * gx + gy * gy)
    })
}

/// Both halves of block J: lanes 0–3 (bit 0) and lanes 4–7 (bit 1).
pub(crate) const BOTH_HALVES: u8 = 0b11;

/// For each block I, the blocks J > I its tiles are summed with, in ascending order, and
/// which halves of each J (lanes 0–3, bit 0; lanes 4–7, bit 1) can hold a pair closer than r
/// with block I: a half that cannot is left out of the tile, which changes no bit either.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Partners<'a> {
    /// Every block after I (all pairs), both halves; the slice is 0, 1, …, nb − 1.
    All(&'a [u32]),
    /// Lists: block I's partners are `js[start[I] .. start[I + 1]]`, their halves the same
    /// range of `halves`.
    Listed {
        /// Offsets into `js`, one per block and one more.
        start: &'a [u32],
        /// The partners of every block, block after block.
        js: &'a [u32],
        /// The halves of each partner in `js` (never 0).
        halves: &'a [u8],
    },
}

impl Partners<'_> {
    /// Block `bi`'s partners, ascending.
    #[inline(always)]
    pub(crate) fn of(&self, bi: usize) -> &[u32] {
        match self {
            Partners::All(iota) => &iota[bi + 1..],
            Partners::Listed { start, js, .. } => &js[start[bi] as usize..start[bi + 1] as usize],
        }
    }

    /// The halves of each of block `bi`'s partners ([`Partners::of`]); None for both halves
    /// of every one.
    #[inline(always)]
    pub(crate) fn halves_of(&self, bi: usize) -> Option<&[u8]> {
        match self {
            Partners::All(_) => None,
            Partners::Listed { start, halves, .. } => {
                Some(&halves[start[bi] as usize..start[bi + 1] as usize])
            }
        }
    }
}

/// The state of the tile skipping, kept from step to step: the blocks' boxes, the candidate
/// lists and the positions they were built at, this step's partners.
#[derive(Debug, Clone, Default)]
pub(crate) struct Skipping {
    boxes: Vec<BoundingBox>,
    /// The boxes of each block's two halves (lanes 0–3 and 4–7).
    half_boxes: Vec<[BoundingBox; 2]>,
    /// The same, laid out for the test over candidate lists ([`halves_h`]).
    packed: Vec<PackedHalves>,
    /// Candidate lists (block J > I within reach at the build), as [`Partners::Listed`].
    cand_start: Vec<u32>,
    cand: Vec<u32>,
    /// Positions (canonical order) at the build; empty when there are no lists.
    ref_x: Vec<f64>,
    ref_y: Vec<f64>,
    ref_radius: f64,
    start: Vec<u32>,
    js: Vec<u32>,
    halves: Vec<u8>,
    iota: Vec<u32>,
    /// Every tile, for the steps summed without testing: both halves of every block but an
    /// empty second half of the last one (ghosts only: near no one, whatever the agents do).
    every_n: usize,
    every_start: Vec<u32>,
    every_js: Vec<u32>,
    every_halves: Vec<u8>,
    /// Steps left during which every tile is summed without testing, after a test that kept
    /// them all (see [`RETEST_AFTER`]).
    untested: u32,
    /// After a direct test that skipped tiles: the positions then (canonical order) and how
    /// far each agent may move in x and in y before a skipped tile could hold a near pair.
    /// Until then the tiles kept are reused: a superset of the near ones (see [`Skipping::reused`]).
    kept_x: Vec<f64>,
    kept_y: Vec<f64>,
    kept_radius: f64,
    kept_moves: f64,
    /// Tiles (I < J) summed at the last step, candidate-list builds so far, and steps that
    /// reused the last direct test's tiles.
    pub(crate) tiles: u64,
    pub(crate) builds: u64,
    pub(crate) reuses: u64,
}

/// After a step whose test kept every tile (a state where everyone is near everyone), the
/// steps summed whole before testing again: the test costs about 5 % of a step at N = 100,
/// and which tiles are summed never changes the bits, only the time.
const RETEST_AFTER: u32 = 8;

impl Skipping {
    /// Every block after I, for `nb` blocks: [`Partners::All`].
    pub(crate) fn all(&mut self, nb: usize) -> Partners<'_> {
        self.iota_of(nb);
        self.tiles = (nb * nb.saturating_sub(1) / 2) as u64;
        Partners::All(&self.iota)
    }

    /// Keeps `iota` = 0, 1, …, nb − 1.
    fn iota_of(&mut self, nb: usize) {
        if self.iota.len() != nb {
            self.iota = (0..nb as u32).collect();
        }
    }

    /// The tiles of this step's first `n` agents of `x`, `y` (canonical order, padded) that can
    /// hold a pair closer than `radius`; `resorted` says the order changed since the last step.
    pub(crate) fn partners(
        &mut self,
        x: &[f64],
        y: &[f64],
        n: usize,
        radius: f64,
        resorted: bool,
    ) -> Partners<'_> {
        let nb = n.div_ceil(LANES);
        if self.untested > 0 {
            self.untested -= 1;
            return self.every(n);
        }
        if self.reused(x, y, n, radius, resorted) {
            self.reuses += 1;
            return Partners::Listed {
                start: &self.start,
                js: &self.js,
                halves: &self.halves,
            };
        }
        boxes_of(x, y, n, &mut self.boxes, &mut self.half_boxes);
        let half_r2 = 0.5 * radius * radius;
        self.start.clear();
        self.js.clear();
        self.halves.clear();
        self.start.push(0);
        // Every later block up to DIRECT_BLOCKS (or without valid lists), else the candidates.
        let direct = nb <= DIRECT_BLOCKS || !self.lists_valid(x, y, n, radius, resorted);
        let mut nearest_skipped = f64::INFINITY;
        if direct {
            self.iota_of(nb);
            for bi in 0..nb {
                let a = &self.boxes[bi];
                for &bj in &self.iota[bi + 1..] {
                    let h = box_h(a, &self.boxes[bj as usize]);
                    if !may_interact(h, half_r2) {
                        nearest_skipped = nearest_skipped.min(h);
                        continue;
                    }
                    // A half's box can be r away even where the block's is not (the block's gap
                    // takes the smaller gap of the two halves along each axis).
                    let mut halves = 0;
                    for (k, half) in self.half_boxes[bj as usize].iter().enumerate() {
                        let h = box_h(a, half);
                        if may_interact(h, half_r2) {
                            halves |= 1 << k;
                        } else {
                            nearest_skipped = nearest_skipped.min(h);
                        }
                    }
                    if halves != 0 {
                        self.js.push(bj);
                        self.halves.push(halves);
                    }
                }
                self.start.push(self.js.len() as u32);
            }
        } else {
            self.listed(nb, half_r2);
        }
        self.tiles = self.js.len() as u64;
        if self.tiles == (nb * nb.saturating_sub(1) / 2) as u64 && nb > 1 {
            self.untested = RETEST_AFTER - 1;
        }
        self.kept_x.clear();
        self.kept_y.clear();
        if direct && nearest_skipped.is_finite() {
            self.keep_for_reuse(x, y, n, radius, nearest_skipped);
        }
        Partners::Listed {
            start: &self.start,
            js: &self.js,
            halves: &self.halves,
        }
    }

    /// The test over the candidate lists: for each block I, the halves of each candidate J
    /// whose boxes may hold a pair closer than r with block I's box, into `start`, `js` and
    /// `halves`. The block's own box is not tested first: a block whose box is r away has
    /// both halves r away (each half's gap is at least the block's along each axis), so
    /// the halves alone keep the same tiles and halves (with infinite coordinates, where a
    /// gap can come out NaN and be kept as 0, perhaps more, never fewer; either way the same
    /// bits).
    fn listed(&mut self, nb: usize, half_r2: f64) {
        self.packed.clear();
        self.packed
            .extend(self.half_boxes.iter().map(PackedHalves::of));
        for bi in 0..nb {
            let a = against(&self.boxes[bi]);
            let cands = &self.cand[self.cand_start[bi] as usize..self.cand_start[bi + 1] as usize];
            for &bj in cands {
                let [h0, h1] = halves_h(&a, &self.packed[bj as usize]);
                let halves =
                    u8::from(may_interact(h0, half_r2)) | u8::from(may_interact(h1, half_r2)) << 1;
                if halves != 0 {
                    self.js.push(bj);
                    self.halves.push(halves);
                }
            }
            self.start.push(self.js.len() as u32);
        }
    }

    /// Every tile of `n` agents with the halves that hold an agent ([`Skipping::every_halves`]),
    /// built once per `n`.
    fn every(&mut self, n: usize) -> Partners<'_> {
        let nb = n.div_ceil(LANES);
        if self.every_n != n || self.every_start.is_empty() {
            self.every_n = n;
            self.every_start.clear();
            self.every_js.clear();
            self.every_halves.clear();
            self.every_start.push(0);
            // The last block's second half holds ghosts only when n mod 8 is 1 to 4.
            let last = if (1..=LANES / 2).contains(&(n % LANES)) {
                0b01
            } else {
                BOTH_HALVES
            };
            for bi in 0..nb {
                for bj in bi + 1..nb {
                    self.every_js.push(bj as u32);
                    self.every_halves
                        .push(if bj + 1 == nb { last } else { BOTH_HALVES });
                }
                self.every_start.push(self.every_js.len() as u32);
            }
        }
        self.tiles = (nb * nb.saturating_sub(1) / 2) as u64;
        Partners::Listed {
            start: &self.every_start,
            js: &self.every_js,
            halves: &self.every_halves,
        }
    }

    /// Records, after a direct test whose nearest skipped tile had a box gap of h =
    /// `nearest_skipped` (as [`box_h`] computes it), how far the agents may move before that
    /// changes. Each box edge moves with its agents, so a gap shrinks by at most 2√2 times
    /// the largest move in x or y: the tiles kept stay a superset of the near ones while no
    /// agent has moved more than a third of the gap beyond r (less a part in 10⁹ of the
    /// coordinates, which covers the rounding of the boxes, the gaps and the moves).
    fn keep_for_reuse(
        &mut self,
        x: &[f64],
        y: &[f64],
        n: usize,
        radius: f64,
        nearest_skipped: f64,
    ) {
        let largest = self
            .boxes
            .iter()
            .flatten()
            .filter(|v| v.is_finite())
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let beyond = (2.0 * nearest_skipped).sqrt() - radius;
        let moves = (beyond - 1e-9 * (largest + radius)) / 3.0;
        // Non-finite coordinates (boxes of ±∞ or NaN gaps) leave nothing to reuse.
        let finite = x[..n].iter().chain(&y[..n]).all(|v| v.is_finite());
        if moves > 0.0 && finite {
            self.kept_x.extend_from_slice(&x[..n]);
            self.kept_y.extend_from_slice(&y[..n]);
            self.kept_radius = radius;
            self.kept_moves = moves;
        }
    }

    /// Whether the tiles kept at the last direct test still hold every near pair of this
    /// step (see [`Skipping::keep_for_reuse`]): same order, same radius, no agent moved
    /// more than allowed in x or y (a NaN move fails the test).
    fn reused(&self, x: &[f64], y: &[f64], n: usize, radius: f64, resorted: bool) -> bool {
        if resorted || self.kept_x.len() != n || self.kept_radius != radius {
            return false;
        }
        let m = self.kept_moves;
        // Every agent checked (no early exit), so the loop vectorizes.
        x[..n]
            .iter()
            .zip(&self.kept_x)
            .zip(y[..n].iter().zip(&self.kept_y))
            .fold(true, |ok, ((a, a0), (b, b0))| {
                ok & ((a - a0).abs() <= m) & ((b - b0).abs() <= m)
            })
    }

    /// Whether the candidate lists cover this step (building them when they do not and can
    /// be built): false where every pair of blocks must be tested.
    fn lists_valid(&mut self, x: &[f64], y: &[f64], n: usize, radius: f64, resorted: bool) -> bool {
        let skin = SKIN * radius;
        let fresh = !resorted
            && self.ref_radius == radius
            && self.ref_x.len() == n
            && x[..n]
                .iter()
                .zip(&self.ref_x)
                .zip(y[..n].iter().zip(&self.ref_y))
                .all(|((a, a0), (b, b0))| (a - a0).abs() <= skin && (b - b0).abs() <= skin);
        if fresh {
            return true;
        }
        self.ref_x.clear();
        self.ref_y.clear();
        if !self.build(radius + 3.0 * skin) {
            return false;
        }
        self.ref_x.extend_from_slice(&x[..n]);
        self.ref_y.extend_from_slice(&y[..n]);
        self.ref_radius = radius;
        self.builds += 1;
        true
    }

    /// Builds the candidate lists from the current boxes: for each block I, the blocks J > I
    /// whose boxes are less than `reach` apart, ascending. False (and no lists) where the
    /// grid cannot be built: non-finite reach, or boxes so far apart or so large that the
    /// rounding of positions could exceed the skin.
    fn build(&mut self, reach: f64) -> bool {
        let boxes = &self.boxes;
        let nb = boxes.len();
        let live: Vec<usize> = (0..nb).filter(|&b| boxes[b][0] <= boxes[b][1]).collect();
        if live.is_empty() || !(reach > 0.0 && reach.is_finite()) {
            return false;
        }
        let Some(grid) = BlockGrid::new(boxes, &live, reach) else {
            return false;
        };
        let range = |bx: &BoundingBox| grid.range(bx);
        let key = |cx: i64, cy: i64| ((cy as u64) << 32) | cx as u64;
        let mut entries: Vec<(u64, u32)> = Vec::with_capacity(4 * live.len());
        let mut wide: Vec<u32> = Vec::new();
        let mut is_wide = vec![false; nb];
        for &b in &live {
            let (cx0, cx1, cy0, cy1) = range(&boxes[b]);
            if (cx1 - cx0 + 1) * (cy1 - cy0 + 1) > WIDE_CELLS {
                wide.push(b as u32);
                is_wide[b] = true;
                continue;
            }
            for cy in cy0..=cy1 {
                for cx in cx0..=cx1 {
                    entries.push((key(cx, cy), b as u32));
                }
            }
        }
        entries.sort_unstable();
        let reach2 = reach * reach * (1.0 + 1e-9);
        let within = |a: &BoundingBox, b: &BoundingBox| {
            let (gx, gy) = gaps(a, b);
            gx * gx + gy * gy < reach2
        };
        let mut seen = vec![u32::MAX; nb];
        self.cand_start.clear();
        self.cand.clear();
        self.cand_start.push(0);
        for bi in 0..nb {
            let first = self.cand.len();
            let a = &boxes[bi];
            if a[0] <= a[1] {
                if is_wide[bi] {
                    self.cand.extend(
                        (bi + 1..nb)
                            .filter(|&bj| within(a, &boxes[bj]))
                            .map(|bj| bj as u32),
                    );
                } else {
                    let (cx0, cx1, cy0, cy1) = range(a);
                    for cy in cy0..=cy1 {
                        for cx in cx0..=cx1 {
                            let k = key(cx, cy);
                            let lo = entries.partition_point(|&(c, _)| c < k);
                            for &(c, bj) in &entries[lo..] {
                                if c != k {
                                    break;
                                }
                                let j = bj as usize;
                                if j > bi && seen[j] != bi as u32 && within(a, &boxes[j]) {
                                    seen[j] = bi as u32;
                                    self.cand.push(bj);
                                }
                            }
                        }
                    }
                    for &bj in &wide {
                        if bj as usize > bi && within(a, &boxes[bj as usize]) {
                            self.cand.push(bj);
                        }
                    }
                    self.cand[first..].sort_unstable();
                }
            }
            self.cand_start.push(self.cand.len() as u32);
        }
        true
    }
}

/// The grid of the candidate lists ([`Skipping`]'s `build`): square cells of `side` from
/// (`ox`, `oy`), each block entered in every cell its box widened by `e` = reach/2 covers, so
/// that two blocks whose boxes are less than reach apart (in x and in y) share a cell.
struct BlockGrid {
    ox: f64,
    oy: f64,
    side: f64,
    e: f64,
}

impl BlockGrid {
    /// The grid over the `live` blocks' boxes, or None where it cannot be built: boxes so
    /// far apart or so large that the rounding of positions could exceed the skin, or more
    /// than 2·10⁹ cells a side.
    fn new(boxes: &[BoundingBox], live: &[usize], reach: f64) -> Option<BlockGrid> {
        let (mut x0, mut y0, mut x1, mut y1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        let mut extent = 0.0;
        for &b in live {
            let bx = &boxes[b];
            x0 = x0.min(bx[0]);
            x1 = x1.max(bx[1]);
            y0 = y0.min(bx[2]);
            y1 = y1.max(bx[3]);
            extent += (bx[1] - bx[0]).max(bx[3] - bx[2]);
        }
        // Positions rounded to more than a part in 10⁹ of the skin would make the skin's
        // check loose: leave such states to the direct test.
        let largest = x0.abs().max(x1.abs()).max(y0.abs()).max(y1.abs());
        if largest * 1e-9 >= reach {
            return None;
        }
        let e = 0.5 * reach;
        let side = reach.max(extent / live.len() as f64);
        let (ox, oy) = (x0 - e, y0 - e);
        let cells_x = ((x1 + e - ox) / side).floor() + 1.0;
        let cells_y = ((y1 + e - oy) / side).floor() + 1.0;
        if !(cells_x < 2e9 && cells_y < 2e9) {
            return None;
        }
        Some(BlockGrid { ox, oy, side, e })
    }

    /// The cells (x from, x to, y from, y to; inclusive) of box `bx` widened by `e`.
    fn range(&self, bx: &BoundingBox) -> (i64, i64, i64, i64) {
        let cell = |v: f64, o: f64| ((v - o) / self.side).floor() as i64;
        let e = self.e;
        (
            cell(bx[0] - e, self.ox),
            cell(bx[1] + e, self.ox),
            cell(bx[2] - e, self.oy),
            cell(bx[3] + e, self.oy),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn the_hilbert_order_is_a_permutation_that_keeps_neighbours_together() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let n = 4000;
        let x: Vec<f64> = (0..n).map(|_| 63.0 * rng.random::<f64>()).collect();
        let y: Vec<f64> = (0..n).map(|_| 63.0 * rng.random::<f64>()).collect();
        let mut order = vec![];
        hilbert_sort(&x, &y, &mut order);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..n as u32).collect::<Vec<_>>());
        // Consecutive agents along the curve are close: the mean step is a few mean spacings
        // (1 here), where identity order would step ~33 on average.
        let step: f64 = order
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0] as usize, w[1] as usize);
                ((x[a] - x[b]).powi(2) + (y[a] - y[b]).powi(2)).sqrt()
            })
            .sum::<f64>()
            / (n - 1) as f64;
        assert!(step < 2.0, "mean step along the curve {step}");
    }

    #[test]
    fn non_finite_agents_go_last_and_ties_go_by_identity() {
        let x = [1.0, f64::NAN, 1.0, 0.0, f64::INFINITY];
        let y = [1.0, 0.0, 1.0, 0.0, 2.0];
        let mut order = vec![];
        hilbert_sort(&x, &y, &mut order);
        assert_eq!(&order[3..], &[1, 4]);
        let pos = |a: u32| order.iter().position(|&o| o == a).unwrap();
        assert!(
            pos(0) < pos(2),
            "agents 0 and 2 coincide: identity breaks the tie"
        );
    }

    /// Whether block bi and half `half` of block bj hold a pair whose computed h the tiles
    /// would count as near.
    fn truly_near(
        x: &[f64],
        y: &[f64],
        n: usize,
        bi: usize,
        (bj, half): (usize, usize),
        half_r2: f64,
    ) -> bool {
        let first = bj * LANES + half * LANES / 2;
        (bi * LANES..(bi * LANES + LANES).min(n)).any(|i| {
            (first..(first + LANES / 2).min(n)).any(|j| {
                let (dx, dy) = (x[j] - x[i], y[j] - y[i]);
                0.5 * dx.mul_add(dx, dy * dy) < half_r2
            })
        })
    }

    /// Positions on a lattice of spacing `a` with some exactly r apart, clusters, stragglers.
    fn awkward(n: usize, seed: u64, r: f64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let (mut x, mut y) = (vec![], vec![]);
        for i in 0..n {
            let (a, b) = match i % 4 {
                // On a lattice of spacing r: pairs exactly r apart (and at r·√2).
                0 => ((i / 4 % 17) as f64 * r, (i / 68) as f64 * r),
                // Dense clusters.
                1 | 2 => (
                    (i % 5) as f64 * 7.0 + 0.1 * rng.random::<f64>(),
                    (i % 3) as f64 * 5.0 + 0.1 * rng.random::<f64>(),
                ),
                // Spread out.
                _ => (40.0 * rng.random::<f64>(), 40.0 * rng.random::<f64>()),
            };
            x.push(a);
            y.push(b);
        }
        (x, y)
    }

    /// [`awkward`] in the canonical order.
    fn sorted_awkward(n: usize, seed: u64, r: f64) -> (Vec<f64>, Vec<f64>) {
        let (x0, y0) = awkward(n, seed, r);
        let mut order = vec![];
        hilbert_sort(&x0, &y0, &mut order);
        let x = order.iter().map(|&i| x0[i as usize]).collect();
        let y = order.iter().map(|&i| y0[i as usize]).collect();
        (x, y)
    }

    /// Asserts that `p` keeps every tile of block pairs (I < J, ascending) that holds a pair
    /// closer than r, with every half of J that holds one; returns the halves left out of
    /// the tiles kept.
    fn assert_near_tiles_kept(
        p: &Partners,
        x: &[f64],
        y: &[f64],
        n: usize,
        r: f64,
        step: u32,
    ) -> usize {
        let mut left_out = 0;
        for bi in 0..n.div_ceil(LANES) {
            let kept = p.of(bi);
            let halves = p.halves_of(bi).map(<[u8]>::to_vec);
            let halves = halves.unwrap_or(vec![BOTH_HALVES; kept.len()]);
            assert!(kept.windows(2).all(|w| w[0] < w[1]) && kept.iter().all(|&j| j as usize > bi));
            assert!(
                halves.len() == kept.len()
                    && halves.iter().all(|&h| h & !BOTH_HALVES == 0 && h != 0)
            );
            left_out += halves.iter().filter(|&&h| h != BOTH_HALVES).count();
            for bj in bi + 1..n.div_ceil(LANES) {
                for half in 0..2 {
                    if truly_near(x, y, n, bi, (bj, half), 0.5 * r * r) {
                        let at = kept.iter().position(|&j| j as usize == bj);
                        assert!(
                            at.is_some_and(|at| halves[at] >> half & 1 != 0),
                            "n = {n}, step {step}: tile ({bi}, {bj}) or its half {half} left out"
                        );
                    }
                }
            }
        }
        left_out
    }

    #[test]
    fn no_tile_with_a_near_pair_is_left_out() {
        for (n, r, seed) in [(100, 1.0, 1), (250, 0.5, 2), (1000, 1.5, 3), (3000, 0.7, 4)] {
            let (mut x, mut y) = sorted_awkward(n, seed, r);
            let mut skipping = Skipping::default();
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            // Several steps of small random moves, so the candidate lists are reused, then
            // rebuilt when an agent leaves its skin.
            let mut halves_left_out = 0;
            for step in 0..12 {
                let p = skipping.partners(&x, &y, n, r, step == 0);
                halves_left_out += assert_near_tiles_kept(&p, &x, &y, n, r, step);
                for v in x.iter_mut().chain(y.iter_mut()) {
                    *v += 0.2 * r * (rng.random::<f64>() - 0.5);
                }
            }
            assert!(halves_left_out > 0, "n = {n}: no half was left out");
            if n.div_ceil(LANES) > DIRECT_BLOCKS {
                let builds = skipping.builds;
                assert!(
                    (2..12).contains(&builds),
                    "n = {n}: {builds} builds (reused, and rebuilt when agents left the skin)"
                );
            }
        }
    }

    #[test]
    fn the_tiles_kept_are_reused_only_while_they_hold_every_near_pair() {
        for (n, r, seed) in [(100, 1.0, 5), (250, 0.5, 6), (200, 2.0, 7)] {
            let (mut x, mut y) = sorted_awkward(n, seed, r);
            let mut skipping = Skipping::default();
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut tests = 0;
            for step in 0..300 {
                let reuses = skipping.reuses;
                let p = skipping.partners(&x, &y, n, r, step == 0);
                let _ = assert_near_tiles_kept(&p, &x, &y, n, r, step);
                tests += u64::from(skipping.reuses == reuses);
                // Small drifts (as in a run), every agent, and now and then one agent
                // jumping by r towards its neighbours' side.
                for v in x.iter_mut().chain(y.iter_mut()) {
                    *v += 0.002 * r * (rng.random::<f64>() - 0.5);
                }
                if step % 37 == 36 {
                    let i = rng.random_range(0..n);
                    x[i] += r;
                }
            }
            assert!(
                skipping.reuses > 50 && tests > 5,
                "n = {n}: {} steps reused the kept tiles, {tests} tested",
                skipping.reuses
            );
        }
    }

    #[test]
    fn the_packed_halves_test_gives_the_h_of_box_h_and_keeps_the_same_halves() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        // No NaN: a box never holds one ([`boxes_of`] leaves NaN coordinates out).
        let special = [f64::INFINITY, f64::NEG_INFINITY, 0.0, -0.0, 1e300];
        let value = |rng: &mut Xoshiro256PlusPlus| {
            if rng.random::<f64>() < 0.1 {
                special[rng.random_range(0..special.len())]
            } else {
                8.0 * rng.random::<f64>()
            }
        };
        let boxed = |rng: &mut Xoshiro256PlusPlus| -> BoundingBox {
            if rng.random::<f64>() < 0.05 {
                return EMPTY;
            }
            let (x0, y0) = (value(rng), value(rng));
            [x0, x0 + 2.0 * rng.random::<f64>(), y0, y0 + value(rng)]
        };
        let half_r2 = 0.5 * 1.5f64.powi(2);
        let mut kept = 0;
        for _ in 0..20_000 {
            let a = boxed(&mut rng);
            let hb = [boxed(&mut rng), boxed(&mut rng)];
            let whole = union(&hb);
            let got = halves_h(&against(&a), &PackedHalves::of(&hb));
            for k in 0..2 {
                let want = box_h(&a, &hb[k]);
                assert!(
                    got[k].to_bits() == want.to_bits(),
                    "{a:?} against {:?}: {} != {want}",
                    hb[k],
                    got[k]
                );
            }
            // The test over candidate lists leaves out the block's own box: the halves it
            // keeps are those of the block test followed by the halves' test, or more where
            // infinite coordinates make a gap NaN (kept, as 0) for a half and not for the
            // block, which changes only how many tiles are summed.
            let reference = if may_interact(box_h(&a, &whole), half_r2) {
                (0..2)
                    .filter(|&k| may_interact(box_h(&a, &hb[k]), half_r2))
                    .fold(0u8, |m, k| m | 1 << k)
            } else {
                0
            };
            let packed = (0..2)
                .filter(|&k| may_interact(got[k], half_r2))
                .fold(0u8, |m, k| m | 1 << k);
            let finite = a.iter().chain(hb.as_flattened()).all(|v| v.is_finite());
            if finite {
                assert_eq!(packed, reference, "{a:?} against {hb:?}");
            } else {
                assert_eq!(packed & reference, reference, "{a:?} against {hb:?}");
            }
            kept += u32::from(packed != 0);
        }
        assert!((1000..19_000).contains(&kept), "{kept} of 20,000 kept");
    }

    #[test]
    fn far_apart_blocks_are_skipped() {
        // Two clusters of 64 agents 100 apart, r = 1: only the tiles within a cluster are kept.
        let x: Vec<f64> = (0..128)
            .map(|i| {
                if i < 64 {
                    0.01 * i as f64
                } else {
                    100.0 + 0.01 * i as f64
                }
            })
            .collect();
        let y = vec![0.0; 128];
        let mut skipping = Skipping::default();
        skipping.partners(&x, &y, 128, 1.0, true);
        assert_eq!(skipping.tiles, 2 * (8 * 7 / 2));
    }

    #[test]
    fn far_halves_and_ghost_halves_are_left_out() {
        // Block 0 at the origin; block 1's first half beside it, its second half 50 away;
        // block 2 (the last, 2 agents and 6 ghosts) beside block 0.
        let x: Vec<f64> = (0..18)
            .map(|i| match i {
                12..16 => 50.0 + 0.1 * i as f64,
                _ => 0.1 * i as f64,
            })
            .collect();
        let y = vec![0.0; 18];
        let mut skipping = Skipping::default();
        let p = skipping.partners(&x, &y, 18, 1.0, true);
        assert_eq!(p.of(0), &[1, 2]);
        assert_eq!(p.halves_of(0), Some(&[0b01, 0b01][..]));
        assert_eq!(p.of(1), &[2]);
        assert_eq!(p.halves_of(1), Some(&[0b01][..]));
        // Everyone near everyone: every tile, then every tile untested for a while, with the
        // ghost half of the last block left out (n mod 8 = 2), and no other.
        let x: Vec<f64> = (0..18).map(|i| 0.01 * i as f64).collect();
        let p = skipping.partners(&x, &y, 18, 1.0, false);
        assert_eq!(p.halves_of(0), Some(&[0b11, 0b01][..]));
        for _ in 1..RETEST_AFTER {
            let p = skipping.partners(&x, &y, 18, 1.0, false);
            assert_eq!(
                (p.of(0), p.halves_of(0)),
                (&[1, 2][..], Some(&[0b11, 0b01][..]))
            );
            assert_eq!((p.of(1), p.halves_of(1)), (&[2][..], Some(&[0b01][..])));
        }
        // n mod 8 = 5: the last block's second half holds an agent.
        let x: Vec<f64> = (0..21).map(|i| 0.01 * i as f64).collect();
        let y = vec![0.0; 21];
        let mut skipping = Skipping::default();
        for step in 0..RETEST_AFTER {
            let p = skipping.partners(&x, &y, 21, 1.0, step == 0);
            assert_eq!(p.halves_of(0), Some(&[0b11, 0b11][..]));
        }
    }
}
