//! The all-pairs flocking sums in tiles of 8 × 8 agents: the hot loop at small and moderate N.
//!
//! The agents are split into blocks of [`LANES`] (the last one padded with NaN ghosts). For
//! every pair of blocks I < J the tile pairs block J's lane l with agent 8I + (l + k) mod 8 of
//! block I, for the eight rotations k = 0..8: 64 pairs in eight full registers, with no masked
//! row ends, no per-row loop starts and no lane reductions. A diagonal tile (I, I) takes the
//! rotations k = 1, 2, 3 and the first half of k = 4, which is each pair of the block once.
//!
//! Block J's side of its sums stays in registers through a tile; block I's side is kept per
//! rotation (in the lanes it was computed in) and rotated back once, after all J. Each
//! rotation runs in two passes, as the row loop of [`crate::pairs::rows`] does: d,
//! d²/2 and the first part of 1/|d|, then the rest of 1/|d| and the sums.
//!
//! 1/|d| comes in two arithmetics (two "families" of bits):
//! - the **AVX-512 family** starts from the hardware estimate `vrsqrt14pd` (relative error
//!   below 2⁻¹⁴, specified bit for bit by Intel) and refines it with two Newton steps: 28
//!   operations per block of 8 pairs instead of 35. Its builds: the instruction (the AVX-512
//!   build, `kernel/avx512.rs`), or the emulation [`crate::pairs::rsqrt14::rsqrt14_lane`] in this
//!   lane code (`kernel::avx512::Emulated`, where the instruction is missing or differs);
//! - the **portable and AVX2 builds** start from the bit-level guess of
//!   [`crate::pairs::lanes::rsqrt_seed`] and take four Newton steps (emulating the estimate
//!   costs the AVX2 build more than the two steps it saves: it has no fast table lookup).
//!
//! Both are within a few ulp of 1/|d|. Every sum has an order fixed by the source alone
//! (agent a of block B receives: the tiles (I, B) of the blocks I < B in order of I, each
//! rotation in order; then the diagonal tile; then its own block's rotations, each summed over
//! J in order and the eight rotations added in order 0..8), so builds of one family give the
//! same bits: the portable and AVX2 builds always, the AVX-512 build and its emulation (tested
//! against each other bit for bit).
//!
//! The loop is written once, here, generic over [`TileIsa`]: an instruction set may replace
//! its passes by intrinsics (the AVX2 build, `kernel/avx2.rs`) or the whole loop (the AVX-512
//! build, `kernel/avx512.rs`, which keeps the passes in registers); the defaults are the lane
//! code below. LLVM's vectorizers make poor code of the tile loop in its lane form, hence the
//! intrinsics.
//!
//! Ghost lanes hold NaN positions: every comparison with NaN is false, so a pair with a ghost
//! is never near, never the smallest distance, and its terms are selected away (each term is
//! computed first and selected after, so NaN never reaches a sum).

use crate::pairs::blocks::{BOTH_HALVES, Partners};
use crate::pairs::lanes::{LANES, check_and_clear, fma, newton, rsqrt_seed, smallest_neighbour_d2};

pub(crate) type Block = [f64; LANES];

/// Runs `$body` with `$k` bound to each of the constants listed (so every rotation index is a
/// compile-time constant and every rotation one shuffle, whatever LLVM decides to unroll).
macro_rules! each {
    ($k:ident in [$($v:literal),*] $body:block) => {
        $({
            const $k: usize = $v;
            $body
        })*
    };
}

/// The arguments of the tile sums: positions and headings `[x, y, cos θ, sin θ]` (padded to
/// whole blocks; ghosts hold NaN positions), r², the sums `[fx, fy, ft, count]` they write, the
/// partner blocks of each block, and the rotation test's state.
pub(crate) struct TileSums<'a> {
    pub(crate) pos: [&'a [f64]; 4],
    pub(crate) r2: f64,
    pub(crate) sums: [&'a mut [f64]; 4],
    pub(crate) partners: Partners<'a>,
    pub(crate) sparse: &'a mut Sparse,
}

/// What an instruction set brings to the tiles: each method defaults to the lane code, and
/// an instruction set overrides those it writes in intrinsics. The arithmetic of 1/|d| is that
/// of the portable family unless overridden (the AVX-512 family's emulation does).
pub(crate) trait TileIsa: Copy {
    /// Pass 1's part of 1/|d| from d² and h = d²/2: the bit-level guess and two Newton steps.
    #[inline(always)]
    fn inv_start(d2: f64, h: f64) -> f64 {
        newton(newton(rsqrt_seed(d2), h), h)
    }

    /// Pass 2's part: the last two Newton steps.
    #[inline(always)]
    fn inv_finish(y: f64, h: f64) -> f64 {
        newton(newton(y, h), h)
    }

    /// Pass 1 of rotation `k`, block J's halves `H` ([`pass1`]).
    #[inline(always)]
    fn pass1<const H: u8>(self, t: &mut Tile, k: usize, lanes: usize, xj: &Block, yj: &Block) {
        pass1::<Self, H>(t, k, lanes, xj, yj)
    }

    /// The rotations `ks` with a near pair ([`near_rotations`]).
    #[inline(always)]
    fn near_rotations<const H: u8>(self, t: &Tile, ks: std::ops::Range<usize>, hr2: f64) -> u32 {
        near_rotations::<H>(t, ks, hr2)
    }

    /// Pass 2 of rotation `k` ([`pass2`]).
    #[inline(always)]
    fn pass2<const H: u8>(self, t: &mut Tile, k: usize, hr2: f64, j: JSide<'_>) {
        pass2::<Self, H>(t, k, hr2, j)
    }

    /// Pass 2 of the rotations set in `near`, in order.
    #[inline(always)]
    fn pass2_of<const H: u8>(self, t: &mut Tile, near: u32, hr2: f64, j: JSide<'_>) {
        let JSide { cs, sums, mins } = j;
        each!(K in [0, 1, 2, 3, 4, 5, 6, 7] {
            if near >> K & 1 != 0 {
                self.pass2::<H>(t, K, hr2, JSide { cs, sums: &mut *sums, mins: &mut *mins });
            }
        });
    }

    /// The whole tile sums ([`flocking_tiles`]); returns the smallest squared neighbour
    /// distance (∞ if none).
    #[inline(always)]
    fn flocking_tiles(self, a: TileSums<'_>) -> f64 {
        flocking_tiles(self, a)
    }
}

/// Block J's side of a tile in pass 2: its cos θ and sin θ, its sums (fx, fy, ft, count;
/// kept in registers through the tile), and the smallest h lane-wise.
pub(crate) struct JSide<'a> {
    pub(crate) cs: (&'a Block, &'a Block),
    pub(crate) sums: &'a mut [Block; 4],
    pub(crate) mins: &'a mut Block,
}

/// The per-block-I buffers of the lane tile loop, on cache lines (2 KiB each; the pass buffer
/// 256 bytes further on, so that a rotation's pass-1 stores do not alias, modulo 4 KiB, the
/// rotated block and sums that pass 2 loads next; see [`crate::pairs::lanes::Buffers`]).
#[repr(C, align(64))]
pub(crate) struct Tile {
    /// Block I rotated: `rot[q][k][l]` is quantity q (x, y, cos θ, sin θ) of agent
    /// 8I + (l + k) mod 8.
    pub(crate) rot: [[Block; LANES]; 4],
    /// Block I's sums per rotation, in the lanes of `rot`: Σ coef·dx, Σ coef·dy, Σ sin, |N|.
    pub(crate) acc: [[Block; LANES]; 4],
    _gap: [f64; 32],
    /// Pass 1 of the current tile per rotation: dx, dy, h = d²/2 and 1/|d| partly refined
    /// ([`pass1`]).
    pub(crate) pass: [[Block; LANES]; 4],
}

/// `a` rotated by `k` lanes: lane l gets `a[(l + k) mod 8]`. With a constant `k` (every
/// caller below) this is one shuffle.
#[inline(always)]
fn rotated(a: &Block, k: usize) -> Block {
    std::array::from_fn(|l| a[(l + k) % LANES])
}

#[inline(always)]
pub(crate) fn block(s: &[f64], b: usize) -> &Block {
    s[b * LANES..(b + 1) * LANES].try_into().unwrap()
}

#[inline(always)]
pub(crate) fn block_mut(s: &mut [f64], b: usize) -> &mut Block {
    (&mut s[b * LANES..(b + 1) * LANES]).try_into().unwrap()
}

/// The lanes of block J's halves `H` (bit 0: lanes 0–3, bit 1: lanes 4–7; one of them or
/// both), out of `lanes` = [`LANES`].
#[inline(always)]
pub(crate) const fn lanes_of<const H: u8>(lanes: usize) -> (usize, usize) {
    match H {
        0b01 => (0, lanes / 2),
        0b10 => (lanes / 2, lanes),
        _ => (0, lanes),
    }
}

/// Pass 1 of rotation `k`: d = x_j − x_i (j in block J's lane, i rotated), h = d²/2 and 1/|d|
/// partly refined ([`TileIsa::inv_start`]), into `pass[..][k]`.
///
/// `lanes` is [`LANES`], passed as a value the compiler cannot see (`black_box`): with a known
/// trip count of 8, LLVM unrolls this loop and its SLP vectorizer splits the Newton chain into
/// pieces of registers (2.5 times slower); as a loop of unknown length it is vectorized whole,
/// eight lanes at a time, as the row loop's pass 1 is.
/// Only the lanes of block J's halves `H` are computed (see [`lanes_of`]).
#[inline(always)]
fn pass1<S: TileIsa, const H: u8>(t: &mut Tile, k: usize, lanes: usize, xj: &Block, yj: &Block) {
    let (lo, hi) = lanes_of::<H>(lanes);
    let (xr, yr) = (&t.rot[0][k][lo..hi], &t.rot[1][k][lo..hi]);
    let [pdx, pdy, ph, pinv] = &mut t.pass;
    let it = xj[lo..hi]
        .iter()
        .zip(&yj[lo..hi])
        .zip(xr)
        .zip(yr)
        .zip(&mut pdx[k][lo..hi])
        .zip(&mut pdy[k][lo..hi])
        .zip(&mut ph[k][lo..hi])
        .zip(&mut pinv[k][lo..hi]);
    for (((((((xj, yj), xi), yi), pdx), pdy), ph), pinv) in it {
        let dx = xj - xi;
        let dy = yj - yi;
        let d2 = fma(dx, dx, dy * dy);
        let h = 0.5 * d2;
        *pdx = dx;
        *pdy = dy;
        *ph = h;
        *pinv = S::inv_start(d2, h);
    }
}

/// Pass 2 of rotation `k`: 1/|d| finished ([`TileIsa::inv_finish`]), then, where near =
/// h < r²/2, the terms (coef·dx, coef·dy, sin θ_j cos θ_i − cos θ_j sin θ_i, 1) with
/// coef = 1/|d| − 1/|d|², added to block I's rotated sums and subtracted from block J's; the
/// smallest h lane-wise. Only the lanes of block J's halves `H`.
#[inline(always)]
fn pass2<S: TileIsa, const H: u8>(t: &mut Tile, k: usize, half_r2: f64, j: JSide<'_>) {
    let JSide {
        cs: (cj, sj),
        sums: jf,
        mins,
    } = j;
    let [dx, dy, h, inv] = &t.pass;
    let (ci, si) = (&t.rot[2][k], &t.rot[3][k]);
    let [ax, ay, at, an] = &mut t.acc;
    let [jx, jy, jt, jn] = jf;
    let (lo, hi) = lanes_of::<H>(LANES);
    for l in lo..hi {
        let hh = h[k][l];
        mins[l] = if hh < mins[l] { hh } else { mins[l] };
        let near = hh < half_r2;
        let y = S::inv_finish(inv[k][l], hh);
        let coef = fma(-y, y, y);
        let px = if near { coef * dx[k][l] } else { 0.0 };
        let py = if near { coef * dy[k][l] } else { 0.0 };
        let sn = fma(sj[l], ci[l], -(cj[l] * si[l]));
        let pt = if near { sn } else { 0.0 };
        let pn = if near { 1.0 } else { 0.0 };
        ax[k][l] += px;
        ay[k][l] += py;
        at[k][l] += pt;
        an[k][l] += pn;
        jx[l] -= px;
        jy[l] -= py;
        jt[l] -= pt;
        jn[l] += pn;
    }
}

/// Whether the tiles leave out pass 2 of the rotations that hold no pair closer than r (which
/// changes no bit, see [`near_rotations`]), and the rotations tested and left out while on.
/// Testing costs about 5 % of a tile, so it stays on only where it pays (where many kept tiles
/// are only partly near: spread-out states, small r): see [`Sparse::begin`].
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Sparse {
    pub(crate) on: bool,
    pub(crate) tested: u64,
    pub(crate) left_out: u64,
    /// Steps to go before trying again, after a step where it did not pay.
    wait: u32,
}

/// A step whose test left out fewer than one rotation in this many turns the test off...
const PAYS_FROM: u64 = 8;
/// ... for this many steps, then it is tried again.
const RETRY_AFTER: u32 = 64;

impl Sparse {
    /// Starts a step: on if `wanted` and the last step's test paid (or the last trial is
    /// [`RETRY_AFTER`] steps back). Which rotations are left out never changes a bit.
    pub(crate) fn begin(&mut self, wanted: bool) {
        if self.on && self.left_out * PAYS_FROM < self.tested.max(1) {
            self.wait = RETRY_AFTER;
        }
        self.on = wanted && self.wait == 0;
        self.wait = self.wait.saturating_sub(1);
        (self.tested, self.left_out) = (0, 0);
    }

    /// Counts a tile's test of `of` rotations (`near`, as [`near_rotations`] gives it).
    #[inline(always)]
    pub(crate) fn count(&mut self, near: u32, of: u32) -> u32 {
        self.tested += u64::from(of);
        self.left_out += u64::from(of - near.count_ones());
        near
    }
}

/// The rotations `ks` of the tile in `t.pass` that hold a pair closer than r (h < `half_r2`):
/// bit k set for rotation k. The others' terms are all a selected-away +0, so their pass 2 can
/// be left out without changing a bit (see [`crate::pairs::blocks`]).
/// Only the lanes of block J's halves `H` are looked at (the others were not computed).
#[inline(always)]
fn near_rotations<const H: u8>(t: &Tile, ks: std::ops::Range<usize>, half_r2: f64) -> u32 {
    let (lo, hi) = lanes_of::<H>(LANES);
    ks.filter(|&k| t.pass[2][k][lo..hi].iter().any(|&h| h < half_r2))
        .fold(0, |m, k| m | 1 << k)
}

/// The tile loop of the lane code ([`TileIsa::flocking_tiles`]'s default).
#[inline(always)]
fn flocking_tiles<S: TileIsa>(isa: S, a: TileSums<'_>) -> f64 {
    // Two copies of the loop: with the test, and without it (as fast as before the test
    // existed; one copy with a branch on it was measured 2–5 % slower on dense states).
    if a.sparse.on {
        tile_loop::<S, true>(isa, a)
    } else {
        tile_loop::<S, false>(isa, a)
    }
}

/// [`flocking_tiles`], with the test of [`Sparse`] (`SPARSE`) or without: for each block I,
/// its rotations, its diagonal tile, its tiles with the partner blocks J, and its own sums
/// rotated back.
#[inline(always)]
fn tile_loop<S: TileIsa, const SPARSE: bool>(isa: S, a: TileSums<'_>) -> f64 {
    let TileSums {
        pos,
        r2,
        sums: [fx, fy, ft, count],
        partners,
        sparse,
    } = a;
    let nb = check_and_clear(pos, [&mut *fx, &mut *fy, &mut *ft, &mut *count]);
    let mut sums = [fx, fy, ft, count];
    let half_r2 = 0.5 * r2;
    let mut mins = [f64::INFINITY; LANES];
    let lanes = std::hint::black_box(LANES);
    let mut t = Tile {
        rot: [[[0.0; LANES]; LANES]; 4],
        acc: [[[0.0; LANES]; LANES]; 4],
        _gap: [0.0; 32],
        pass: [[[0.0; LANES]; LANES]; 4],
    };
    for bi in 0..nb {
        // A block with no partner (every tile of it skipped) has only its diagonal tile,
        // rotations 1 to 4: the other rotations are neither copied, cleared nor added back.
        // Their sums would be +0 throughout, and leaving out a +0 changes no bit (the sums
        // are never −0; see `crate::pairs::blocks`).
        let alone = partners.of(bi).is_empty();
        load_block(&mut t, pos, bi, alone);
        {
            let mut j = load_j(pos, &sums, bi);
            let near = diagonal::<S, SPARSE>(isa, &mut t, &j, half_r2, lanes, sparse);
            let cs = (&j.2, &j.3);
            each!(K in [1, 2, 3, 4] {
                if near >> K & 1 != 0 {
                    let j = JSide { cs, sums: &mut j.4, mins: &mut mins };
                    isa.pass2::<BOTH_HALVES>(&mut t, K, half_r2, j);
                }
            });
            store_j(&mut sums, bi, &j.4);
        }
        let halves = partners.halves_of(bi);
        for (p, &bj) in partners.of(bi).iter().enumerate() {
            let bj = bj as usize;
            let [x, y, cos, sin] = pos;
            let (xj, yj) = (block(x, bj), block(y, bj));
            let cs = (block(cos, bj), block(sin, bj));
            let mut jf = std::array::from_fn(|q| *block(sums[q], bj));
            let j = JSide {
                cs,
                sums: &mut jf,
                mins: &mut mins,
            };
            // One compiled tile per set of halves: the usual one (both) has no branch on it.
            let (t, xy) = (&mut t, (xj, yj));
            match halves.map_or(BOTH_HALVES, |h| h[p]) {
                0b01 => tile::<S, SPARSE, 0b01>(isa, t, xy, j, half_r2, lanes, sparse),
                0b10 => tile::<S, SPARSE, 0b10>(isa, t, xy, j, half_r2, lanes, sparse),
                _ => tile::<S, SPARSE, BOTH_HALVES>(isa, t, xy, j, half_r2, lanes, sparse),
            }
            store_j(&mut sums, bj, &jf);
        }
        add_back(&t, &mut sums, bi, alone);
    }
    smallest_neighbour_d2(&mins, r2)
}

/// Block `bi`'s quantities and sums as block J: x, y, cos θ, sin θ, and the four sums.
type JBlock = (Block, Block, Block, Block, [Block; 4]);

#[inline(always)]
fn load_j(pos: [&[f64]; 4], sums: &[&mut [f64]; 4], b: usize) -> JBlock {
    let [x, y, cos, sin] = pos;
    let jf = std::array::from_fn(|q| *block(sums[q], b));
    (
        *block(x, b),
        *block(y, b),
        *block(cos, b),
        *block(sin, b),
        jf,
    )
}

#[inline(always)]
fn store_j(sums: &mut [&mut [f64]; 4], b: usize, jf: &[Block; 4]) {
    for (s, v) in sums.iter_mut().zip(jf) {
        *block_mut(s, b) = *v;
    }
}

/// Block I's rotations into `t` (only 1 to 4 when it is `alone`), its sums per rotation
/// cleared.
#[inline(always)]
fn load_block(t: &mut Tile, pos: [&[f64]; 4], bi: usize, alone: bool) {
    for (q, src) in pos.into_iter().enumerate() {
        let b = block(src, bi);
        each!(K in [1, 2, 3, 4] {
            t.rot[q][K] = rotated(b, K);
        });
        if !alone {
            each!(K in [0, 5, 6, 7] {
                t.rot[q][K] = rotated(b, K);
            });
        }
    }
    // Cleared in place (an assignment of a zero array compiles to a copy of one).
    if alone {
        for acc in &mut t.acc {
            acc[1..5].fill([0.0; LANES]);
        }
    } else {
        t.acc.as_flattened_mut().fill([0.0; LANES]);
    }
}

/// Pass 1 of the diagonal tile (I, I), block I as J (`j`): rotations 1, 2, 3 pair every lane
/// with the lane k after it; the first four lanes of rotation 4 pair l with l + 4 (the others
/// are set far). Returns the rotations whose pass 2 is to run (bits 1 to 4).
#[inline(always)]
fn diagonal<S: TileIsa, const SPARSE: bool>(
    isa: S,
    t: &mut Tile,
    j: &JBlock,
    half_r2: f64,
    lanes: usize,
    sparse: &mut Sparse,
) -> u32 {
    each!(K in [1, 2, 3, 4] {
        isa.pass1::<BOTH_HALVES>(t, K, lanes, &j.0, &j.1);
    });
    for l in LANES / 2..LANES {
        t.pass[2][4][l] = f64::INFINITY;
    }
    if SPARSE {
        sparse.count(isa.near_rotations::<BOTH_HALVES>(t, 1..5, half_r2), 4)
    } else {
        0b11110
    }
}

/// Block I's own sums, rotated back into `sums`: `acc[q][k][l]` belongs to agent
/// 8I + (l + k) mod 8, and the rotations are added in order 0..8.
#[inline(always)]
fn add_back(t: &Tile, sums: &mut [&mut [f64]; 4], bi: usize, alone: bool) {
    for (q, dst) in sums.iter_mut().enumerate() {
        let add = |total: &mut Block, acc: &Block, k: usize| {
            let back = rotated(acc, LANES - k);
            for l in 0..LANES {
                total[l] += back[l];
            }
        };
        // Alone: +0 + s = s for the rotation 0 left out, s + (+0) = s for 5, 6, 7.
        let mut total = rotated(&t.acc[q][1], LANES - 1);
        if !alone {
            total = t.acc[q][0];
            add(&mut total, &t.acc[q][1], 1);
        }
        each!(K in [2, 3, 4] {
            add(&mut total, &t.acc[q][K], K);
        });
        if !alone {
            each!(K in [5, 6, 7] {
                add(&mut total, &t.acc[q][K], K);
            });
        }
        let own = block_mut(dst, bi);
        for l in 0..LANES {
            own[l] += total[l];
        }
    }
}

/// One tile (I, J) of [`tile_loop`], block I in `t`, block J's lanes of halves `H` only:
/// pass 1 for the eight rotations, then pass 2 (measured faster than interleaving them, in
/// this lane form; the AVX-512 build interleaves, in registers).
#[inline(always)]
fn tile<S: TileIsa, const SPARSE: bool, const H: u8>(
    isa: S,
    t: &mut Tile,
    (xj, yj): (&Block, &Block),
    j: JSide<'_>,
    half_r2: f64,
    lanes: usize,
    sparse: &mut Sparse,
) {
    for k in 0..LANES {
        isa.pass1::<H>(t, k, lanes, xj, yj);
    }
    let near = if SPARSE {
        let near = isa.near_rotations::<H>(t, 0..LANES, half_r2);
        sparse.count(near, LANES as u32)
    } else {
        0xff
    };
    if near == 0xff {
        let JSide { cs, sums, mins } = j;
        for k in 0..LANES {
            let j = JSide {
                cs,
                sums: &mut *sums,
                mins: &mut *mins,
            };
            isa.pass2::<H>(t, k, half_r2, j);
        }
    } else {
        isa.pass2_of::<H>(t, near, half_r2, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pairs::blocks::Skipping;
    use crate::pairs::kernel::{Emulated, Kernel, Portable};
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Padded positions and headings of `n` agents in a square of side `side` (NaN ghosts),
    /// with a few agents placed on top of each other's neighbourhoods.
    fn agents(n: usize, side: f64, seed: u64) -> [Vec<f64>; 4] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let m = n.div_ceil(LANES) * LANES;
        let mut a = [
            vec![f64::NAN; m],
            vec![f64::NAN; m],
            vec![0.0; m],
            vec![0.0; m],
        ];
        for i in 0..n {
            a[0][i] = side * rng.random::<f64>();
            a[1][i] = side * rng.random::<f64>();
            let theta: f64 = 6.0 * rng.random::<f64>();
            a[2][i] = theta.cos();
            a[3][i] = theta.sin();
        }
        a
    }

    fn sums(kernel: Kernel, r14: Option<bool>, a: &[Vec<f64>; 4], r2: f64) -> (f64, Vec<u64>) {
        let (min, bits, _) = sums_over(kernel, r14, a, r2, None);
        (min, bits)
    }

    /// [`sums`] over every tile, or (`Some(n)`, the real agents) over the tiles
    /// [`Skipping::partners`] keeps with the rotations of [`Sparse`] left out; and how many
    /// rotations were left out.
    fn sums_over(
        kernel: Kernel,
        r14: Option<bool>,
        a: &[Vec<f64>; 4],
        r2: f64,
        skip: Option<usize>,
    ) -> (f64, Vec<u64>, u64) {
        let run = |t: TileSums<'_>| match r14 {
            None => crate::step::tiles_in(kernel.build(), t),
            Some(true) => Emulated.flocking_tiles(t),
            Some(false) => Portable.flocking_tiles(t),
        };
        sums_with(run, a, r2, skip)
    }

    /// `n` agents, padded, in the canonical order: a lattice of spacing r (pairs exactly r
    /// apart), tight clusters bigger than a block, isolated agents far out, near-coincident
    /// pairs, spread-out agents.
    fn awkward(n: usize, r: f64, seed: u64) -> [Vec<f64>; 4] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let (mut x, mut y) = (vec![], vec![]);
        for i in 0..n {
            let u: f64 = rng.random();
            let (a, b) = match i % 6 {
                0 => ((i / 6 % 11) as f64 * r, (i / 66) as f64 * r),
                1 | 2 => (
                    30.0 + (i % 3) as f64 * 4.0 * r + 0.3 * u,
                    0.2 * rng.random::<f64>(),
                ),
                3 => (-1e3 * (1.0 + i as f64), 7.0),
                4 => (15.0 + 1e-12 * u, 15.0),
                _ => (50.0 * u, 50.0 * rng.random::<f64>()),
            };
            x.push(a);
            y.push(b);
        }
        let mut order = vec![];
        crate::pairs::blocks::hilbert_sort(&x, &y, &mut order);
        let mut a = agents(n, 1.0, seed);
        for (p, &i) in order.iter().enumerate() {
            a[0][p] = x[i as usize];
            a[1][p] = y[i as usize];
        }
        a
    }

    #[test]
    fn skipping_tiles_gives_the_bits_of_every_tile() {
        for (n, r) in [(9, 1.0), (100, 1.0), (200, 0.5), (300, 2.0), (700, 1.0)] {
            let a = awkward(n, r, n as u64);
            let (mut skipped_any, mut left_out_any, mut halves_any) = (false, false, false);
            for (r14, kernel) in [
                (Some(false), Kernel::Portable),
                (Some(true), Kernel::Portable),
                (None, Kernel::Avx2),
                (None, Kernel::detect()),
            ] {
                if !kernel.is_supported() {
                    continue;
                }
                let every = sums_over(kernel, r14, &a, r * r, None);
                let skipping = sums_over(kernel, r14, &a, r * r, Some(n));
                assert_eq!(
                    every.0.to_bits(),
                    skipping.0.to_bits(),
                    "n = {n}: smallest d²"
                );
                assert!(every.1 == skipping.1, "n = {n}, {kernel:?}: sums differ");
                let mut s = Skipping::default();
                let p = s.partners(&a[0], &a[1], n, r, true);
                let nb = n.div_ceil(LANES);
                halves_any |= (0..nb).any(|b| p.halves_of(b).unwrap().iter().any(|&h| h != 3));
                skipped_any |= s.tiles < (nb * (nb - 1) / 2) as u64;
                left_out_any |= skipping.2 > 0;
            }
            assert!(skipped_any || n < 16, "n = {n}: some tiles were skipped");
            assert!(left_out_any, "n = {n}: some far rotations were left out");
            assert!(halves_any, "n = {n}: some halves were left out");
        }
    }

    #[test]
    fn the_rotation_test_stays_on_only_while_it_pays() {
        let mut sp = Sparse::default();
        sp.begin(false);
        assert!(!sp.on, "never on for all-pairs");
        sp.begin(true);
        assert!(sp.on);
        // A step that left out half of what it tested: stays on.
        (sp.tested, sp.left_out) = (800, 400);
        sp.begin(true);
        assert!(sp.on);
        // One that left out 1 in 10: off for RETRY_AFTER steps, then tried again.
        (sp.tested, sp.left_out) = (800, 80);
        let off = (0..10 * RETRY_AFTER).position(|_| {
            sp.begin(true);
            sp.on
        });
        assert_eq!(off, Some(RETRY_AFTER as usize));
    }

    /// The plain double loop over i < j: the sums the tiles must reproduce.
    fn reference(a: &[Vec<f64>; 4], n: usize, r2: f64) -> (f64, [Vec<f64>; 4]) {
        let mut s = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        let mut min = f64::INFINITY;
        for i in 0..n {
            for j in i + 1..n {
                let (dx, dy) = (a[0][j] - a[0][i], a[1][j] - a[1][i]);
                let d2 = dx * dx + dy * dy;
                if d2 < r2 {
                    min = min.min(d2);
                    let d = d2.sqrt();
                    let coef = 1.0 / d - 1.0 / d2;
                    let sn = a[3][j] * a[2][i] - a[2][j] * a[3][i];
                    for (q, v) in [coef * dx, coef * dy, sn, 1.0].into_iter().enumerate() {
                        s[q][i] += v;
                        s[q][j] -= if q == 3 { -v } else { v };
                    }
                }
            }
        }
        (min, s)
    }

    #[test]
    fn tiles_match_the_plain_double_loop() {
        for (n, side, r) in [
            (1, 1.0, 2.0),
            (5, 1.0, 0.7),
            (8, 3.0, 1.0),
            (9, 3.0, 1.5),
            (37, 5.0, 2.0),
            (64, 8.0, 1.0),
            (100, 10.0, 2.0),
        ] {
            let a = agents(n, side, n as u64);
            let (rmin, rs) = reference(&a, n, r * r);
            for (r14, kernel) in [
                (Some(false), Kernel::Portable),
                (Some(true), Kernel::Portable),
                (None, Kernel::Avx2),
                (None, Kernel::detect()),
            ] {
                let (min, bits) = sums(kernel, r14, &a, r * r);
                let m = a[0].len();
                assert_eq!(min == f64::INFINITY, rmin == f64::INFINITY);
                assert!(
                    min == rmin || (min - rmin).abs() <= 1e-14 * rmin,
                    "n = {n}: {min} vs {rmin}"
                );
                for q in 0..4 {
                    for i in 0..n {
                        let v = f64::from_bits(bits[q * m + i]);
                        let w = rs[q][i];
                        assert!(
                            (v - w).abs() <= 1e-12 * w.abs().max(1.0),
                            "n = {n}, q = {q}, i = {i}: {v} vs {w}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn avx2_tiles_give_the_bits_of_the_portable_ones() {
        if !Kernel::Avx2.is_supported() {
            eprintln!("skipped: this CPU lacks AVX2 and FMA");
            return;
        }
        for (n, side, r) in [
            (1, 1.0, 2.0),
            (7, 1.0, 0.7),
            (9, 3.0, 1.5),
            (37, 5.0, 2.0),
            (100, 10.0, 2.0),
        ] {
            let a = agents(n, side, 3 * n as u64);
            let avx2 = sums(Kernel::Avx2, None, &a, r * r);
            let portable = sums(Kernel::Portable, None, &a, r * r);
            assert_eq!(avx2.0.to_bits(), portable.0.to_bits(), "n = {n}");
            assert!(avx2.1 == portable.1, "n = {n}: sums differ");
        }
    }

    #[test]
    fn avx512_tiles_give_the_bits_of_their_emulation() {
        if !Kernel::Avx512.is_supported() {
            eprintln!("skipped: this CPU lacks AVX-512F with Intel's vrsqrt14pd");
            return;
        }
        for (n, side, r) in [
            (1, 1.0, 2.0),
            (7, 1.0, 0.7),
            (8, 3.0, 1.0),
            (9, 3.0, 1.5),
            (37, 5.0, 2.0),
            (100, 10.0, 2.0),
            (250, 10.0, 0.5),
        ] {
            let a = agents(n, side, 7 * n as u64);
            let hardware = sums(Kernel::Avx512, None, &a, r * r);
            let emulated = sums(Kernel::Portable, Some(true), &a, r * r);
            assert_eq!(hardware.0.to_bits(), emulated.0.to_bits(), "n = {n}");
            assert!(hardware.1 == emulated.1, "n = {n}: sums differ");
        }
        // With the skipping (tiles, lone blocks, far rotations): the bits of the emulation
        // over every tile, and the same rotations left out as the emulation's.
        for (n, r) in [(9, 1.0), (100, 1.0), (200, 0.5), (300, 2.0), (700, 1.0)] {
            let a = awkward(n, r, n as u64);
            let every = sums_over(Kernel::Portable, Some(true), &a, r * r, None);
            let emulated = sums_over(Kernel::Portable, Some(true), &a, r * r, Some(n));
            let hardware = sums_over(Kernel::Avx512, None, &a, r * r, Some(n));
            assert_eq!(
                hardware.0.to_bits(),
                every.0.to_bits(),
                "n = {n}: smallest d²"
            );
            assert!(
                hardware.1 == every.1,
                "n = {n}: sums differ from every tile's"
            );
            assert_eq!(hardware.2, emulated.2, "n = {n}: rotations left out");
            assert!(hardware.2 > 0, "n = {n}: some far rotations were left out");
        }
    }

    /// Writes past the test harness's capture, so that a family this CPU lacks is reported
    /// in every run, not only in a failing one.
    fn report(line: &str) {
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), "{line}");
    }

    #[test]
    fn every_family_the_cpu_has_gives_the_bits_of_its_fallback_with_and_without_skipping() {
        // The fallback is the portable build, or the AVX-512 family's emulation: the lane
        // code, which `tiles_match_the_plain_double_loop` checks against the plain loop.
        let mut checked = 0;
        for &kernel in Kernel::ALL {
            if !kernel.is_supported() {
                report(&format!(
                    "tiles: skipped the {} family: this CPU lacks it ({})",
                    kernel.name(),
                    kernel.needs()
                ));
                continue;
            }
            let fallback = |a: TileSums<'_>| crate::step::tiles_in(kernel.fallback(), a);
            for (n, r) in [
                (1, 2.0),
                (9, 1.5),
                (37, 2.0),
                (100, 1.0),
                (300, 2.0),
                (700, 1.0),
            ] {
                let a = awkward(n, r, 11 * n as u64);
                for skip in [None, Some(n)] {
                    let own = sums_over(kernel, None, &a, r * r, skip);
                    let oracle = sums_with(fallback, &a, r * r, skip);
                    let what = format!("{kernel:?}, n = {n}, skipping: {}", skip.is_some());
                    assert_eq!(own.0.to_bits(), oracle.0.to_bits(), "{what}: smallest d²");
                    assert!(own.1 == oracle.1, "{what}: sums differ");
                    assert_eq!(own.2, oracle.2, "{what}: rotations left out");
                }
            }
            checked += 1;
        }
        assert!(checked >= 1, "the portable family runs everywhere");
    }

    /// [`sums_over`] through any build `run`.
    fn sums_with(
        run: impl FnOnce(TileSums<'_>) -> f64,
        a: &[Vec<f64>; 4],
        r2: f64,
        skip: Option<usize>,
    ) -> (f64, Vec<u64>, u64) {
        let m = a[0].len();
        let mut s = [vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]];
        let [fx, fy, ft, count] = &mut s;
        let (x, y, c, sn) = (&a[0][..], &a[1][..], &a[2][..], &a[3][..]);
        let mut skipping = Skipping::default();
        let partners = match skip {
            None => skipping.all(m / LANES),
            Some(n) => skipping.partners(x, y, n, r2.sqrt(), true),
        };
        let sparse = &mut Sparse {
            on: skip.is_some(),
            ..Sparse::default()
        };
        let min = run(TileSums {
            pos: [x, y, c, sn],
            r2,
            sums: [fx, fy, ft, count],
            partners,
            sparse,
        });
        let left_out = sparse.left_out;
        (
            min,
            s.iter().flatten().map(|v| v.to_bits()).collect(),
            left_out,
        )
    }
}
