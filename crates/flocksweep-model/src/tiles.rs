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
//! rotation runs in two passes, as the row loop of [`crate::rows`] does: d,
//! d²/2 and the first part of 1/|d|, then the rest of 1/|d| and the sums.
//!
//! 1/|d| comes in two arithmetics (two "families" of bits):
//! - the **AVX-512 build** starts from the hardware estimate `vrsqrt14pd` (relative error
//!   below 2⁻¹⁴, specified bit for bit by Intel, emulated in [`crate::rsqrt14`]) and refines
//!   it with two Newton steps: 28 operations per block of 8 pairs instead of 35;
//! - the **portable and AVX2 builds** start from the bit-level guess of
//!   [`crate::kernel::rsqrt_seed`] and take four Newton steps (emulating the estimate
//!   costs the AVX2 build more than the two steps it saves: it has no fast table lookup).
//!
//! Both are within a few ulp of 1/|d|. Every sum has an order fixed by the source alone
//! (agent a of block B receives: the tiles (I, B) of the blocks I < B in order of I, each
//! rotation in order; then the diagonal tile; then its own block's rotations, each summed over
//! J in order and the eight rotations added in order 0..8), so builds of one family give the
//! same bits: the portable and AVX2 builds always, the AVX-512 build and its emulation (the
//! `R14` lane code, tested against each other bit for bit). The AVX-512 build is written in
//! intrinsics, operation for operation as that lane code: LLVM's vectorizers make poor code
//! of the tile loop in its lane form.
//!
//! Ghost lanes hold NaN positions: every comparison with NaN is false, so a pair with a ghost
//! is never near, never the smallest distance, and its terms are selected away (each term is
//! computed first and selected after, so NaN never reaches a sum).

use crate::blocks::{BOTH_HALVES, Partners};
use crate::kernel::{
    Kernel, LANES, check_and_clear, dispatch, fma, newton, rsqrt_seed, smallest_neighbour_d2,
};
use crate::rsqrt14::rsqrt14_lane;

type Block = [f64; LANES];

/// The per-block-I buffers of the lane tile loop, on cache lines (2 KiB each; the pass buffer
/// 256 bytes further on, so that a rotation's pass-1 stores do not alias, modulo 4 KiB, the
/// rotated block and sums that pass 2 loads next; see [`crate::kernel::Buffers`]).
#[repr(C, align(64))]
struct Tile {
    /// Block I rotated: `rot[q][k][l]` is quantity q (x, y, cos θ, sin θ) of agent
    /// 8I + (l + k) mod 8.
    rot: [[Block; LANES]; 4],
    /// Block I's sums per rotation, in the lanes of `rot`: Σ coef·dx, Σ coef·dy, Σ sin, |N|.
    acc: [[Block; LANES]; 4],
    _gap: [f64; 32],
    /// Pass 1 of the current tile per rotation: dx, dy, h = d²/2 and 1/|d| partly refined
    /// ([`pass1`]).
    pass: [[Block; LANES]; 4],
}

/// `a` rotated by `k` lanes: lane l gets `a[(l + k) mod 8]`. With a constant `k` (every
/// caller below) this is one shuffle.
#[inline(always)]
fn rotated(a: &Block, k: usize) -> Block {
    std::array::from_fn(|l| a[(l + k) % LANES])
}

#[inline(always)]
fn block(s: &[f64], b: usize) -> &Block {
    s[b * LANES..(b + 1) * LANES].try_into().unwrap()
}

#[inline(always)]
fn block_mut(s: &mut [f64], b: usize) -> &mut Block {
    (&mut s[b * LANES..(b + 1) * LANES]).try_into().unwrap()
}

/// The lanes of block J's halves `H` (bit 0: lanes 0–3, bit 1: lanes 4–7; one of them or
/// both), out of `lanes` = [`LANES`].
#[inline(always)]
const fn lanes_of<const H: u8>(lanes: usize) -> (usize, usize) {
    match H {
        0b01 => (0, lanes / 2),
        0b10 => (lanes / 2, lanes),
        _ => (0, lanes),
    }
}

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

/// Pass 1 of rotation `k`: d = x_j − x_i (j in block J's lane, i rotated), h = d²/2 and 1/|d|
/// partly refined, into `pass[..][k]`: with `R14`, the estimate [`crate::rsqrt14::rsqrt14`]
/// and the first of two Newton steps (the AVX-512 family); without, the bit-level guess of
/// [`crate::kernel::rsqrt_seed`] and the first two of four.
///
/// `lanes` is [`LANES`], passed as a value the compiler cannot see (`black_box`): with a known
/// trip count of 8, LLVM unrolls this loop and its SLP vectorizer splits the Newton chain into
/// pieces of registers (2.5 times slower); as a loop of unknown length it is vectorized whole,
/// eight lanes at a time, as the row loop's pass 1 is.
/// Only the lanes of block J's halves `H` are computed (see [`lanes_of`]).
#[inline(always)]
fn pass1<const R14: bool, const AVX2: bool, const H: u8>(
    t: &mut Tile,
    k: usize,
    lanes: usize,
    xj: &Block,
    yj: &Block,
) {
    #[cfg(target_arch = "x86_64")]
    if AVX2 && !R14 {
        // SAFETY: only the AVX2 build sets AVX2 (the `avx2` trampoline of
        // `flocking_all_pairs`, compiled with AVX2 and FMA).
        unsafe { x86::pass1_avx2::<H>(t, k, xj, yj) };
        return;
    }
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
        *pinv = if R14 {
            newton(rsqrt14_lane(d2), h)
        } else {
            newton(newton(rsqrt_seed(d2), h), h)
        };
    }
}

/// Pass 2 of rotation `k`: the last two Newton steps, then, where near = h < r²/2, the terms
/// (coef·dx, coef·dy, sin θ_j cos θ_i − cos θ_j sin θ_i, 1) with coef = 1/|d| − 1/|d|², added to
/// block I's rotated sums and subtracted from block J's (`jf`); the smallest h lane-wise. Only
/// the lanes of block J's halves `H`.
#[inline(always)]
fn pass2<const R14: bool, const AVX2: bool, const H: u8>(
    t: &mut Tile,
    k: usize,
    half_r2: f64,
    (cj, sj): (&Block, &Block),
    jf: &mut [Block; 4],
    mins: &mut Block,
) {
    #[cfg(target_arch = "x86_64")]
    if AVX2 && !R14 {
        // SAFETY: only the AVX2 build sets AVX2 (the `avx2` trampoline of
        // `flocking_all_pairs`, compiled with AVX2 and FMA).
        unsafe { x86::pass2_avx2::<H>(t, k, half_r2, (cj, sj), jf, mins) };
        return;
    }
    let [dx, dy, h, inv] = &t.pass;
    let (ci, si) = (&t.rot[2][k], &t.rot[3][k]);
    let [ax, ay, at, an] = &mut t.acc;
    let [jx, jy, jt, jn] = jf;
    let (lo, hi) = lanes_of::<H>(LANES);
    for l in lo..hi {
        let hh = h[k][l];
        mins[l] = if hh < mins[l] { hh } else { mins[l] };
        let near = hh < half_r2;
        let y = if R14 {
            newton(inv[k][l], hh)
        } else {
            newton(newton(inv[k][l], hh), hh)
        };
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
    fn count(&mut self, near: u32, of: u32) -> u32 {
        self.tested += u64::from(of);
        self.left_out += u64::from(of - near.count_ones());
        near
    }
}

/// The rotations `ks` of the tile in `t.pass` that hold a pair closer than r (h < `half_r2`):
/// bit k set for rotation k. The others' terms are all a selected-away +0, so their pass 2 can
/// be left out without changing a bit (see [`crate::blocks`]).
/// Only the lanes of block J's halves `H` are looked at (the others were not computed).
#[inline(always)]
fn near_rotations<const AVX2: bool, const H: u8>(
    t: &Tile,
    ks: std::ops::Range<usize>,
    half_r2: f64,
) -> u32 {
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        // SAFETY: only the AVX2 build sets AVX2 (the `avx2` trampoline of
        // `flocking_all_pairs`, compiled with AVX2 and FMA).
        return unsafe { x86::near_rotations_avx2::<H>(t, ks, half_r2) };
    }
    let (lo, hi) = lanes_of::<H>(LANES);
    ks.filter(|&k| t.pass[2][k][lo..hi].iter().any(|&h| h < half_r2))
        .fold(0, |m, k| m | 1 << k)
}

/// [`pass2`] of the rotations set in `near`, in order.
#[inline(always)]
fn pass2_of<const R14: bool, const AVX2: bool, const H: u8>(
    t: &mut Tile,
    near: u32,
    half_r2: f64,
    cs_j: (&Block, &Block),
    jf: &mut [Block; 4],
    mins: &mut Block,
) {
    #[cfg(target_arch = "x86_64")]
    if AVX2 && !R14 {
        // SAFETY: only the AVX2 build sets AVX2 (the `avx2` trampoline of
        // `flocking_all_pairs`, compiled with AVX2 and FMA).
        unsafe { x86::pass2_of_avx2::<H>(t, near, half_r2, cs_j, jf, mins) };
        return;
    }
    each!(K in [0, 1, 2, 3, 4, 5, 6, 7] {
        if near >> K & 1 != 0 {
            pass2::<R14, AVX2, H>(t, K, half_r2, cs_j, jf, mins);
        }
    });
}

/// The flocking pair sums over all pairs of the `x.len()` agents (a multiple of
/// [`LANES`]; ghosts beyond the real agents hold NaN positions): for every agent i,
/// Σ_j d_ij (1/|d| − 1/|d|²), Σ_j sin(θ_j − θ_i) and |N_i| over its neighbours, written into
/// `fx`, `fy`, `ft`, `count`. Returns the smallest squared neighbour distance (∞ if none).
#[allow(clippy::too_many_arguments)]
pub(crate) fn flocking_all_pairs(
    kernel: Kernel,
    x: &[f64],
    y: &[f64],
    cos: &[f64],
    sin: &[f64],
    r2: f64,
    fx: &mut [f64],
    fy: &mut [f64],
    ft: &mut [f64],
    count: &mut [f64],
    partners: Partners<'_>,
    sparse: &mut Sparse,
) -> f64 {
    dispatch!(kernel;
        fn(
            x: &[f64],
            y: &[f64],
            cos: &[f64],
            sin: &[f64],
            r2: f64,
            fx: &mut [f64],
            fy: &mut [f64],
            ft: &mut [f64],
            count: &mut [f64],
            partners: Partners<'_>,
            sparse: &mut Sparse,
        ) -> f64;
        avx512: avx512::flocking_tiles,
        avx2: flocking_tiles::<false, true>,
        // The AVX-512 family's arithmetic where the instruction is missing (or differs from
        // Intel's): the same bits, slowly.
        emulated: flocking_tiles::<true, false>,
        portable: flocking_tiles::<false, false>,
    )
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! The AVX2 build's two passes of [`super::flocking_tiles`] in intrinsics (the lane code's
    //! selects became `vmaskmovpd` loads).
    use super::{Block, Tile};
    use std::arch::x86_64::*;

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn ld(b: &Block, half: usize) -> __m256d {
        // SAFETY: four f64 of the eight.
        unsafe { _mm256_loadu_pd(b[4 * half..].as_ptr()) }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn st(b: &mut Block, half: usize, v: __m256d) {
        // SAFETY: four f64 of the eight.
        unsafe { _mm256_storeu_pd(b[4 * half..].as_mut_ptr(), v) }
    }

    /// [`crate::kernel::newton`].
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn newton(y: __m256d, h: __m256d) -> __m256d {
        let hy = _mm256_mul_pd(h, y);
        let u = _mm256_fnmadd_pd(hy, y, _mm256_set1_pd(0.5));
        _mm256_fmadd_pd(y, u, y)
    }

    /// [`super::pass1`] without `R14`, operation for operation.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn pass1_avx2<const H: u8>(t: &mut Tile, k: usize, xj: &Block, yj: &Block) {
        for half in (0..2).filter(|h| H >> h & 1 != 0) {
            let dx = _mm256_sub_pd(ld(xj, half), ld(&t.rot[0][k], half));
            let dy = _mm256_sub_pd(ld(yj, half), ld(&t.rot[1][k], half));
            let d2 = _mm256_fmadd_pd(dx, dx, _mm256_mul_pd(dy, dy));
            let h = _mm256_mul_pd(_mm256_set1_pd(0.5), d2);
            let bits = _mm256_srli_epi64::<1>(_mm256_castpd_si256(d2));
            let magic = _mm256_set1_epi64x(crate::kernel::RSQRT_MAGIC as i64);
            let seed = _mm256_castsi256_pd(_mm256_sub_epi64(magic, bits));
            st(&mut t.pass[0][k], half, dx);
            st(&mut t.pass[1][k], half, dy);
            st(&mut t.pass[2][k], half, h);
            st(&mut t.pass[3][k], half, newton(newton(seed, h), h));
        }
    }

    /// [`super::near_rotations`].
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn near_rotations_avx2<const H: u8>(
        t: &Tile,
        ks: std::ops::Range<usize>,
        half_r2: f64,
    ) -> u32 {
        let hr = _mm256_set1_pd(half_r2);
        let mut mask = 0;
        for k in ks {
            let h = &t.pass[2][k];
            // Each half compared on its own: a NaN (ghost) lane must not hide a near one.
            let near = match H {
                0b01 => _mm256_cmp_pd::<_CMP_LT_OQ>(ld(h, 0), hr),
                0b10 => _mm256_cmp_pd::<_CMP_LT_OQ>(ld(h, 1), hr),
                _ => _mm256_or_pd(
                    _mm256_cmp_pd::<_CMP_LT_OQ>(ld(h, 0), hr),
                    _mm256_cmp_pd::<_CMP_LT_OQ>(ld(h, 1), hr),
                ),
            };
            mask |= u32::from(_mm256_movemask_pd(near) != 0) << k;
        }
        mask
    }

    /// [`super::pass2_of`], kept out of line: the tile loop's code stays as it is without it.
    #[inline(never)]
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn pass2_of_avx2<const H: u8>(
        t: &mut Tile,
        near: u32,
        half_r2: f64,
        cs_j: (&Block, &Block),
        jf: &mut [Block; 4],
        mins: &mut Block,
    ) {
        let mut m = near;
        while m != 0 {
            pass2_avx2::<H>(t, m.trailing_zeros() as usize, half_r2, cs_j, jf, mins);
            m &= m - 1;
        }
    }

    /// [`super::pass2`] without `R14`, operation for operation.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn pass2_avx2<const H: u8>(
        t: &mut Tile,
        k: usize,
        half_r2: f64,
        (cj, sj): (&Block, &Block),
        jf: &mut [Block; 4],
        mins: &mut Block,
    ) {
        for half in (0..2).filter(|h| H >> h & 1 != 0) {
            let h = ld(&t.pass[2][k], half);
            let m = _mm256_min_pd(h, ld(mins, half));
            st(mins, half, m);
            let near = _mm256_cmp_pd::<_CMP_LT_OQ>(h, _mm256_set1_pd(half_r2));
            let y = newton(newton(ld(&t.pass[3][k], half), h), h);
            let coef = _mm256_fnmadd_pd(y, y, y);
            let px = _mm256_and_pd(_mm256_mul_pd(coef, ld(&t.pass[0][k], half)), near);
            let py = _mm256_and_pd(_mm256_mul_pd(coef, ld(&t.pass[1][k], half)), near);
            let (ci, si) = (ld(&t.rot[2][k], half), ld(&t.rot[3][k], half));
            let cjsi = _mm256_mul_pd(ld(cj, half), si);
            let pt = _mm256_and_pd(_mm256_fmsub_pd(ld(sj, half), ci, cjsi), near);
            let pn = _mm256_and_pd(_mm256_set1_pd(1.0), near);
            for (q, p) in [px, py, pt, pn].into_iter().enumerate() {
                let a = _mm256_add_pd(ld(&t.acc[q][k], half), p);
                st(&mut t.acc[q][k], half, a);
            }
            for (q, p) in [px, py, pt].into_iter().enumerate() {
                let v = _mm256_sub_pd(ld(&jf[q], half), p);
                st(&mut jf[q], half, v);
            }
            let n = _mm256_add_pd(ld(&jf[3], half), pn);
            st(&mut jf[3], half, n);
        }
    }
}

/// [`flocking_tiles`]`::<true>` written out in AVX-512 intrinsics, operation for operation
/// (the same sums in the same order, so the same bits). LLVM's vectorizers make poor code of
/// the tile loop in its lane form (partial registers, general-purpose register spills); here
/// each block of eight lanes is one register and each lane operation one instruction, and
/// pass 1 of the next rotation runs beside pass 2 of this one, in registers.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    #![allow(clippy::too_many_arguments)]
    use super::{
        Block, LANES, Partners, Sparse, block, block_mut, check_and_clear, smallest_neighbour_d2,
    };

    /// The per-block-I buffers: block I twice over, so that rotation k of it is the eight
    /// values from position k (an unaligned load instead of a shuffle and a copy per
    /// rotation), and block I's sums per rotation, as in [`super::Tile`].
    #[repr(C, align(64))]
    struct Tile {
        rot: [[f64; 2 * LANES]; 4],
        acc: [[Block; LANES]; 4],
    }

    /// Rotation `k` of quantity `q` of block I.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn rot(t: &Tile, q: usize, k: usize) -> __m512d {
        let r: &Block = t.rot[q][k..k + LANES].try_into().unwrap();
        ld(r)
    }
    use std::arch::x86_64::*;

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn ld(p: &Block) -> __m512d {
        // SAFETY: a Block is eight f64, the width of the load.
        unsafe { _mm512_loadu_pd(p.as_ptr()) }
    }

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn st(p: &mut Block, v: __m512d) {
        // SAFETY: a Block is eight f64, the width of the store.
        unsafe { _mm512_storeu_pd(p.as_mut_ptr(), v) }
    }

    /// [`crate::kernel::newton`]: y + y·(1/2 − h·y·y), fused.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn newton(y: __m512d, h: __m512d) -> __m512d {
        let hy = _mm512_mul_pd(h, y);
        let u = _mm512_fnmadd_pd(hy, y, _mm512_set1_pd(0.5));
        _mm512_fmadd_pd(y, u, y)
    }

    /// `rotated(b, k)` of every lane: lane l gets `b[(l + k) mod 8]`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn rotate(b: __m512d, k: usize) -> __m512d {
        let iota = _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0);
        let idx = _mm512_and_si512(
            _mm512_add_epi64(iota, _mm512_set1_epi64(k as i64)),
            _mm512_set1_epi64(LANES as i64 - 1),
        );
        _mm512_permutexvar_pd(idx, b)
    }

    /// [`super::pass1`] of rotation `k`, kept in registers: [dx, dy, h, 1/|d| after the
    /// estimate `vrsqrt14pd` and one Newton step].
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn pass1(t: &Tile, k: usize, xj: __m512d, yj: __m512d) -> [__m512d; 4] {
        let dx = _mm512_sub_pd(xj, rot(t, 0, k));
        let dy = _mm512_sub_pd(yj, rot(t, 1, k));
        let d2 = _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy));
        let h = _mm512_mul_pd(_mm512_set1_pd(0.5), d2);
        [dx, dy, h, newton(_mm512_rsqrt14_pd(d2), h)]
    }

    /// [`super::pass2`] of rotation `k`, given its [`pass1`]: the second Newton step and the
    /// sums.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn pass2(
        t: &mut Tile,
        k: usize,
        [dx, dy, h, inv]: [__m512d; 4],
        half_r2: __m512d,
        (cj, sj): (__m512d, __m512d),
        jf: &mut [__m512d; 4],
        mins: &mut __m512d,
    ) {
        *mins = _mm512_min_pd(h, *mins);
        let near = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(h, half_r2);
        let y = newton(inv, h);
        let coef = _mm512_fnmadd_pd(y, y, y);
        let px = _mm512_maskz_mul_pd(near, coef, dx);
        let py = _mm512_maskz_mul_pd(near, coef, dy);
        let (ci, si) = (rot(t, 2, k), rot(t, 3, k));
        let pt = _mm512_maskz_fmsub_pd(near, sj, ci, _mm512_mul_pd(cj, si));
        for (q, p) in [px, py, pt].into_iter().enumerate() {
            let a = _mm512_add_pd(ld(&t.acc[q][k]), p);
            st(&mut t.acc[q][k], a);
        }
        // The count: + 1 where near (the lane code adds 1 or 0; a count is never −0, so
        // adding 0 leaves its bits alone).
        let one = _mm512_set1_pd(1.0);
        let n = ld(&t.acc[3][k]);
        st(&mut t.acc[3][k], _mm512_mask_add_pd(n, near, n, one));
        jf[0] = _mm512_sub_pd(jf[0], px);
        jf[1] = _mm512_sub_pd(jf[1], py);
        jf[2] = _mm512_sub_pd(jf[2], pt);
        jf[3] = _mm512_mask_add_pd(jf[3], near, jf[3], one);
    }

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn load_sums(sums: &[&mut [f64]; 4], b: usize) -> [__m512d; 4] {
        std::array::from_fn(|q| ld(block(sums[q], b)))
    }

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn store_sums(sums: &mut [&mut [f64]; 4], b: usize, v: [__m512d; 4]) {
        for (s, v) in sums.iter_mut().zip(v) {
            st(block_mut(s, b), v);
        }
    }

    /// [`super::flocking_tiles`].
    #[target_feature(enable = "avx512f")]
    pub(super) fn flocking_tiles(
        x: &[f64],
        y: &[f64],
        cos: &[f64],
        sin: &[f64],
        r2: f64,
        fx: &mut [f64],
        fy: &mut [f64],
        ft: &mut [f64],
        count: &mut [f64],
        partners: Partners<'_>,
        _sparse: &mut Sparse,
    ) -> f64 {
        let nb = check_and_clear(
            [x, y, cos, sin],
            [&mut *fx, &mut *fy, &mut *ft, &mut *count],
        );
        let mut sums = [fx, fy, ft, count];
        let half_r2 = _mm512_set1_pd(0.5 * r2);
        let mut mins = _mm512_set1_pd(f64::INFINITY);
        let mut t = Tile {
            rot: [[0.0; 2 * LANES]; 4],
            acc: [[[0.0; LANES]; LANES]; 4],
        };
        for bi in 0..nb {
            for (q, src) in [x, y, cos, sin].into_iter().enumerate() {
                let b = *block(src, bi);
                t.rot[q][..LANES].copy_from_slice(&b);
                t.rot[q][LANES..].copy_from_slice(&b);
            }
            let zero = _mm512_setzero_pd();
            for acc in t.acc.iter_mut().flatten() {
                st(acc, zero);
            }

            let (xj, yj) = (ld(block(x, bi)), ld(block(y, bi)));
            let cs_j = (ld(block(cos, bi)), ld(block(sin, bi)));
            let mut jf = load_sums(&sums, bi);
            // Pass 1 of the next rotation beside pass 2 of this one, in registers.
            let mut cur = pass1(&t, 1, xj, yj);
            for k in 1..LANES / 2 {
                let mut next = pass1(&t, k + 1, xj, yj);
                if k + 1 == LANES / 2 {
                    next[2] = _mm512_mask_mov_pd(next[2], 0xf0, _mm512_set1_pd(f64::INFINITY));
                }
                pass2(&mut t, k, cur, half_r2, cs_j, &mut jf, &mut mins);
                cur = next;
            }
            pass2(&mut t, LANES / 2, cur, half_r2, cs_j, &mut jf, &mut mins);
            store_sums(&mut sums, bi, jf);

            for &bj in partners.of(bi) {
                let bj = bj as usize;
                let (xj, yj) = (ld(block(x, bj)), ld(block(y, bj)));
                let cs_j = (ld(block(cos, bj)), ld(block(sin, bj)));
                let mut jf = load_sums(&sums, bj);
                // Pass 1 of the next rotation beside pass 2 of this one, in registers.
                let mut cur = pass1(&t, 0, xj, yj);
                for k in 0..LANES - 1 {
                    let next = pass1(&t, k + 1, xj, yj);
                    pass2(&mut t, k, cur, half_r2, cs_j, &mut jf, &mut mins);
                    cur = next;
                }
                pass2(&mut t, LANES - 1, cur, half_r2, cs_j, &mut jf, &mut mins);
                store_sums(&mut sums, bj, jf);
            }

            for (q, dst) in sums.iter_mut().enumerate() {
                let mut total = ld(&t.acc[q][0]);
                for k in 1..LANES {
                    total = _mm512_add_pd(total, rotate(ld(&t.acc[q][k]), LANES - k));
                }
                let own = _mm512_add_pd(ld(block(dst, bi)), total);
                st(block_mut(dst, bi), own);
            }
        }
        let mut lanes = [0.0; LANES];
        st(&mut lanes, mins);
        smallest_neighbour_d2(&lanes, r2)
    }
}

/// The tile loop, inlined into each compiled version. `R14`: 1/|d| from the estimate
/// `vrsqrt14pd` (emulated) and two Newton steps, the arithmetic of the AVX-512 build; else the
/// bit-level guess and four Newton steps, that of the portable and AVX2 builds.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn flocking_tiles<const R14: bool, const AVX2: bool>(
    x: &[f64],
    y: &[f64],
    cos: &[f64],
    sin: &[f64],
    r2: f64,
    fx: &mut [f64],
    fy: &mut [f64],
    ft: &mut [f64],
    count: &mut [f64],
    partners: Partners<'_>,
    sparse: &mut Sparse,
) -> f64 {
    // Two copies of the loop: with the test, and without it (as fast as before the test
    // existed; one copy with a branch on it was measured 2–5 % slower on dense states).
    if sparse.on {
        tile_loop::<R14, AVX2, true>(x, y, cos, sin, r2, fx, fy, ft, count, partners, sparse)
    } else {
        tile_loop::<R14, AVX2, false>(x, y, cos, sin, r2, fx, fy, ft, count, partners, sparse)
    }
}

/// [`flocking_tiles`], with the test of [`Sparse`] (`SPARSE`) or without.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn tile_loop<const R14: bool, const AVX2: bool, const SPARSE: bool>(
    x: &[f64],
    y: &[f64],
    cos: &[f64],
    sin: &[f64],
    r2: f64,
    fx: &mut [f64],
    fy: &mut [f64],
    ft: &mut [f64],
    count: &mut [f64],
    partners: Partners<'_>,
    sparse: &mut Sparse,
) -> f64 {
    let nb = check_and_clear(
        [x, y, cos, sin],
        [&mut *fx, &mut *fy, &mut *ft, &mut *count],
    );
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
        // are never −0; see `crate::blocks`).
        let alone = partners.of(bi).is_empty();
        for (q, src) in [x, y, cos, sin].into_iter().enumerate() {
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

        // The diagonal tile: rotations 1, 2, 3 pair every lane with the lane k after it; the
        // first four lanes of rotation 4 pair l with l + 4.
        {
            let (xj, yj) = (*block(x, bi), *block(y, bi));
            let (cj, sj) = (*block(cos, bi), *block(sin, bi));
            let mut jf = [
                *block(fx, bi),
                *block(fy, bi),
                *block(ft, bi),
                *block(count, bi),
            ];
            each!(K in [1, 2, 3, 4] {
                pass1::<R14, AVX2, BOTH_HALVES>(&mut t, K, lanes, &xj, &yj);
            });
            for l in LANES / 2..LANES {
                t.pass[2][4][l] = f64::INFINITY;
            }
            let near = if SPARSE {
                sparse.count(near_rotations::<AVX2, BOTH_HALVES>(&t, 1..5, half_r2), 4)
            } else {
                0b11110
            };
            each!(K in [1, 2, 3, 4] {
                if near >> K & 1 != 0 {
                    let cs_j = (&cj, &sj);
                    pass2::<R14, AVX2, BOTH_HALVES>(&mut t, K, half_r2, cs_j, &mut jf, &mut mins);
                }
            });
            *block_mut(fx, bi) = jf[0];
            *block_mut(fy, bi) = jf[1];
            *block_mut(ft, bi) = jf[2];
            *block_mut(count, bi) = jf[3];
        }

        let halves = partners.halves_of(bi);
        for (p, &bj) in partners.of(bi).iter().enumerate() {
            let bj = bj as usize;
            let (xj, yj) = (block(x, bj), block(y, bj));
            let cs_j = (block(cos, bj), block(sin, bj));
            let mut jf = [
                *block(fx, bj),
                *block(fy, bj),
                *block(ft, bj),
                *block(count, bj),
            ];
            // One compiled tile per set of halves: the usual one (both) has no branch on it.
            let j = (xj, yj);
            let (t, jf, mins) = (&mut t, &mut jf, &mut mins);
            match halves.map_or(BOTH_HALVES, |h| h[p]) {
                0b01 => {
                    tile::<R14, AVX2, SPARSE, 0b01>(t, j, cs_j, jf, mins, half_r2, lanes, sparse)
                }
                0b10 => {
                    tile::<R14, AVX2, SPARSE, 0b10>(t, j, cs_j, jf, mins, half_r2, lanes, sparse)
                }
                _ => tile::<R14, AVX2, SPARSE, BOTH_HALVES>(
                    t, j, cs_j, jf, mins, half_r2, lanes, sparse,
                ),
            }
            *block_mut(fx, bj) = jf[0];
            *block_mut(fy, bj) = jf[1];
            *block_mut(ft, bj) = jf[2];
            *block_mut(count, bj) = jf[3];
        }

        // Block I's own sums, rotated back: acc[q][k][l] belongs to agent 8I + (l + k) mod 8.
        for (q, dst) in [&mut *fx, &mut *fy, &mut *ft, &mut *count]
            .into_iter()
            .enumerate()
        {
            let add_back = |total: &mut Block, acc: &Block, k: usize| {
                let back = rotated(acc, LANES - k);
                for l in 0..LANES {
                    total[l] += back[l];
                }
            };
            // Alone: +0 + s = s for the rotation 0 left out, s + (+0) = s for 5, 6, 7.
            let mut total = rotated(&t.acc[q][1], LANES - 1);
            if !alone {
                total = t.acc[q][0];
                add_back(&mut total, &t.acc[q][1], 1);
            }
            each!(K in [2, 3, 4] {
                add_back(&mut total, &t.acc[q][K], K);
            });
            if !alone {
                each!(K in [5, 6, 7] {
                    add_back(&mut total, &t.acc[q][K], K);
                });
            }
            let own = block_mut(dst, bi);
            for l in 0..LANES {
                own[l] += total[l];
            }
        }
    }
    smallest_neighbour_d2(&mins, r2)
}

/// One tile (I, J) of [`tile_loop`], block I in `t`, block J's lanes of halves `H` only:
/// pass 1 for the eight rotations, then pass 2 (measured faster than interleaving them, in
/// this lane form; the AVX-512 build interleaves, in registers).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn tile<const R14: bool, const AVX2: bool, const SPARSE: bool, const H: u8>(
    t: &mut Tile,
    (xj, yj): (&Block, &Block),
    cs_j: (&Block, &Block),
    jf: &mut [Block; 4],
    mins: &mut Block,
    half_r2: f64,
    lanes: usize,
    sparse: &mut Sparse,
) {
    for k in 0..LANES {
        pass1::<R14, AVX2, H>(t, k, lanes, xj, yj);
    }
    let near = if SPARSE {
        sparse.count(
            near_rotations::<AVX2, H>(t, 0..LANES, half_r2),
            LANES as u32,
        )
    } else {
        0xff
    };
    if near == 0xff {
        for k in 0..LANES {
            pass2::<R14, AVX2, H>(t, k, half_r2, cs_j, jf, mins);
        }
    } else {
        pass2_of::<R14, AVX2, H>(t, near, half_r2, cs_j, jf, mins);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blocks::Skipping;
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
        let m = a[0].len();
        let mut s = [vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]];
        let [fx, fy, ft, count] = &mut s;
        let (x, y, c, sn) = (&a[0][..], &a[1][..], &a[2][..], &a[3][..]);
        let mut skipping = Skipping::default();
        let p = match skip {
            None => skipping.all(m / LANES),
            Some(n) => skipping.partners(x, y, n, r2.sqrt(), true),
        };
        let f = &mut Sparse {
            on: skip.is_some(),
            ..Sparse::default()
        };
        let min = match r14 {
            None => flocking_all_pairs(kernel, x, y, c, sn, r2, fx, fy, ft, count, p, f),
            Some(true) => flocking_tiles::<true, false>(x, y, c, sn, r2, fx, fy, ft, count, p, f),
            Some(false) => flocking_tiles::<false, false>(x, y, c, sn, r2, fx, fy, ft, count, p, f),
        };
        let left_out = f.left_out;
        (
            min,
            s.iter().flatten().map(|v| v.to_bits()).collect(),
            left_out,
        )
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
        crate::blocks::hilbert_sort(&x, &y, &mut order);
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
    }
}
