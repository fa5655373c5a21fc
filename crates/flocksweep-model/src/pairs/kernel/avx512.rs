//! The AVX-512F instruction set: its token, and the tiles written out in AVX-512 intrinsics,
//! operation for operation as the lane code of [`crate::pairs::tiles`] with the AVX-512 family's
//! arithmetic (the estimate `vrsqrt14pd` and two Newton steps), so that they give the bits of
//! that lane code on the emulated estimate ([`super::Emulated`]). LLVM's vectorizers make poor
//! code of the tile loop in its lane form (partial registers, general-purpose register
//! spills); here each block of eight lanes is one register and each lane operation one
//! instruction, and pass 1 of the next rotation runs beside pass 2 of this one, in registers.
//! Every other loop is the lane code, compiled with AVX-512F enabled.
//!
//! The tiles skip as the lane code does, with the same bits: the tiles [`Partners`] leaves out,
//! the rotations with no near pair while [`Sparse`] is on (tested on the rotation's h after its
//! pass 1, in the register), and the rotations of a block with no partner. A block is one
//! register here, so leaving out a half of block J would save nothing: a kept tile computes
//! both halves, and the far half's terms are the selected-away +0 that leaving it out means
//! (its pairs are all at h ≥ r²/2, so they change no sum and not the smallest distance).
//! None of this could be timed: the development machine has no AVX-512.

use std::arch::x86_64::*;

use super::Isa;
use crate::pairs::blocks::Partners;
use crate::pairs::lanes::{LANES, check_and_clear, smallest_neighbour_d2};
use crate::pairs::tiles::{Block, Sparse, TileIsa, TileSums, block, block_mut};

/// The proof that this CPU has AVX-512F and a `vrsqrt14pd` with the bits of Intel's
/// specification: made only by [`Avx512::try_new`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx512(());

impl Avx512 {
    /// The token, if this CPU has AVX-512F and its `vrsqrt14pd` matches
    /// [`crate::pairs::rsqrt14::rsqrt14`] (checked once per process): the AVX-512 results depend on
    /// it.
    #[inline]
    pub(crate) fn try_new() -> Option<Avx512> {
        crate::pairs::rsqrt14::hardware_matches().then_some(Avx512(()))
    }
}

impl Isa for Avx512 {}

impl TileIsa for Avx512 {
    // The lane passes are never used by this build (it replaces the whole loop); their
    // arithmetic is set to the family's all the same.
    #[inline(always)]
    fn inv_start(d2: f64, h: f64) -> f64 {
        super::Emulated::inv_start(d2, h)
    }

    #[inline(always)]
    fn inv_finish(y: f64, h: f64) -> f64 {
        super::Emulated::inv_finish(y, h)
    }

    #[inline(always)]
    fn flocking_tiles(self, a: TileSums<'_>) -> f64 {
        // Two copies of the loop, with the rotation test and without, as in the lane code.
        // SAFETY: the token proves AVX-512F.
        unsafe {
            if a.sparse.on {
                flocking_tiles::<true>(a)
            } else {
                flocking_tiles::<false>(a)
            }
        }
    }
}

/// The per-block-I buffers: block I twice over, so that rotation k of it is the eight
/// values from position k (an unaligned load instead of a shuffle and a copy per
/// rotation), and block I's sums per rotation, as in [`crate::pairs::tiles::Tile`].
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

/// [`crate::pairs::lanes::newton`]: y + y·(1/2 − h·y·y), fused.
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

/// Pass 1 of rotation `k`, kept in registers: [dx, dy, h, 1/|d| after the estimate
/// `vrsqrt14pd` and one Newton step].
#[inline]
#[target_feature(enable = "avx512f")]
fn pass1(t: &Tile, k: usize, xj: __m512d, yj: __m512d) -> [__m512d; 4] {
    let dx = _mm512_sub_pd(xj, rot(t, 0, k));
    let dy = _mm512_sub_pd(yj, rot(t, 1, k));
    let d2 = _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy));
    let h = _mm512_mul_pd(_mm512_set1_pd(0.5), d2);
    [dx, dy, h, newton(_mm512_rsqrt14_pd(d2), h)]
}

/// Block J's side of a tile: its cos θ and sin θ, its sums, the smallest h lane-wise, and
/// the rotation test's counts.
struct JSide<'a> {
    cs: (__m512d, __m512d),
    sums: [__m512d; 4],
    mins: &'a mut __m512d,
    sparse: &'a mut Sparse,
}

/// Pass 2 of rotation `k`, given its [`pass1`]: the second Newton step and the sums; with
/// `SPARSE`, left out (the mask of near lanes is empty: every term a selected-away +0) and
/// counted.
#[inline]
#[target_feature(enable = "avx512f")]
fn pass2<const SPARSE: bool>(
    t: &mut Tile,
    k: usize,
    [dx, dy, h, inv]: [__m512d; 4],
    half_r2: __m512d,
    j: &mut JSide<'_>,
) {
    let near = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(h, half_r2);
    if SPARSE && near == 0 {
        j.sparse.left_out += 1;
        return;
    }
    *j.mins = _mm512_min_pd(h, *j.mins);
    let y = newton(inv, h);
    let coef = _mm512_fnmadd_pd(y, y, y);
    let px = _mm512_maskz_mul_pd(near, coef, dx);
    let py = _mm512_maskz_mul_pd(near, coef, dy);
    let (ci, si) = (rot(t, 2, k), rot(t, 3, k));
    let (cj, sj) = j.cs;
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
    let jf = &mut j.sums;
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

/// The tile loop ([`TileIsa::flocking_tiles`]), with the rotation test (`SPARSE`) or
/// without.
#[target_feature(enable = "avx512f")]
fn flocking_tiles<const SPARSE: bool>(a: TileSums<'_>) -> f64 {
    let TileSums {
        pos,
        r2,
        sums: [fx, fy, ft, count],
        partners,
        sparse,
    } = a;
    let nb = check_and_clear(pos, [&mut *fx, &mut *fy, &mut *ft, &mut *count]);
    let mut sums = [fx, fy, ft, count];
    let half_r2 = _mm512_set1_pd(0.5 * r2);
    let mut mins = _mm512_set1_pd(f64::INFINITY);
    let mut t = Tile {
        rot: [[0.0; 2 * LANES]; 4],
        acc: [[[0.0; LANES]; LANES]; 4],
    };
    for bi in 0..nb {
        // A block with no partner has only its diagonal tile, rotations 1 to 4: the sums of
        // the others would be +0 throughout, and leaving out a +0 changes no bit.
        let alone = partners.of(bi).is_empty();
        for (q, src) in pos.into_iter().enumerate() {
            let b = *block(src, bi);
            t.rot[q][..LANES].copy_from_slice(&b);
            t.rot[q][LANES..].copy_from_slice(&b);
        }
        let zero = _mm512_setzero_pd();
        let ks = if alone { 1..LANES / 2 + 1 } else { 0..LANES };
        for acc in &mut t.acc {
            for a in &mut acc[ks.clone()] {
                st(a, zero);
            }
        }
        diagonal::<SPARSE>(&mut t, pos, &mut sums, bi, half_r2, &mut mins, sparse);
        tiles::<SPARSE>(
            &mut t, pos, &mut sums, bi, partners, half_r2, &mut mins, sparse,
        );
        add_back(&t, &mut sums, bi, alone);
    }
    let mut lanes = [0.0; LANES];
    st(&mut lanes, mins);
    smallest_neighbour_d2(&lanes, r2)
}

/// The diagonal tile (I, I): rotations 1, 2, 3 and the first four lanes of rotation 4 (the
/// others set far), pass 1 of the next rotation beside pass 2 of this one.
#[inline]
#[target_feature(enable = "avx512f")]
fn diagonal<const SPARSE: bool>(
    t: &mut Tile,
    [x, y, cos, sin]: [&[f64]; 4],
    sums: &mut [&mut [f64]; 4],
    bi: usize,
    half_r2: __m512d,
    mins: &mut __m512d,
    sparse: &mut Sparse,
) {
    let (xj, yj) = (ld(block(x, bi)), ld(block(y, bi)));
    let cs = (ld(block(cos, bi)), ld(block(sin, bi)));
    let mut j = JSide {
        cs,
        sums: load_sums(sums, bi),
        mins,
        sparse,
    };
    if SPARSE {
        j.sparse.tested += LANES as u64 / 2;
    }
    let mut cur = pass1(t, 1, xj, yj);
    for k in 1..LANES / 2 {
        let mut next = pass1(t, k + 1, xj, yj);
        if k + 1 == LANES / 2 {
            next[2] = _mm512_mask_mov_pd(next[2], 0xf0, _mm512_set1_pd(f64::INFINITY));
        }
        pass2::<SPARSE>(t, k, cur, half_r2, &mut j);
        cur = next;
    }
    pass2::<SPARSE>(t, LANES / 2, cur, half_r2, &mut j);
    store_sums(sums, bi, j.sums);
}

/// Block I's tiles with its partners J, in order, pass 1 of the next rotation beside pass 2
/// of this one.
#[inline]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
fn tiles<const SPARSE: bool>(
    t: &mut Tile,
    [x, y, cos, sin]: [&[f64]; 4],
    sums: &mut [&mut [f64]; 4],
    bi: usize,
    partners: Partners<'_>,
    half_r2: __m512d,
    mins: &mut __m512d,
    sparse: &mut Sparse,
) {
    for &bj in partners.of(bi) {
        let bj = bj as usize;
        let (xj, yj) = (ld(block(x, bj)), ld(block(y, bj)));
        let cs = (ld(block(cos, bj)), ld(block(sin, bj)));
        let mut j = JSide {
            cs,
            sums: load_sums(sums, bj),
            mins: &mut *mins,
            sparse: &mut *sparse,
        };
        if SPARSE {
            j.sparse.tested += LANES as u64;
        }
        let mut cur = pass1(t, 0, xj, yj);
        for k in 0..LANES - 1 {
            let next = pass1(t, k + 1, xj, yj);
            pass2::<SPARSE>(t, k, cur, half_r2, &mut j);
            cur = next;
        }
        pass2::<SPARSE>(t, LANES - 1, cur, half_r2, &mut j);
        store_sums(sums, bj, j.sums);
    }
}

/// Block I's own sums, rotated back (rotations in order 0..8; only 1 to 4 when `alone`, the
/// others being +0, which changes no bit: +0 + s = s and s + (+0) = s for the sums, never
/// −0, that these are).
#[inline]
#[target_feature(enable = "avx512f")]
fn add_back(t: &Tile, sums: &mut [&mut [f64]; 4], bi: usize, alone: bool) {
    for (q, dst) in sums.iter_mut().enumerate() {
        let total = if alone {
            let mut total = rotate(ld(&t.acc[q][1]), LANES - 1);
            for k in 2..LANES / 2 + 1 {
                total = _mm512_add_pd(total, rotate(ld(&t.acc[q][k]), LANES - k));
            }
            total
        } else {
            let mut total = ld(&t.acc[q][0]);
            for k in 1..LANES {
                total = _mm512_add_pd(total, rotate(ld(&t.acc[q][k]), LANES - k));
            }
            total
        };
        let own = _mm512_add_pd(ld(block(dst, bi)), total);
        st(block_mut(dst, bi), own);
    }
}
