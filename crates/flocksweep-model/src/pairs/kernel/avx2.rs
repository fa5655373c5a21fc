//! The AVX2 (+ FMA) instruction set: its token, and the tiles' two passes in intrinsics (the
//! lane code's selects became masks), operation for operation as the lane code of
//! [`crate::pairs::tiles`], so that they give its bits. Every other loop is the lane code, compiled
//! with AVX2 and FMA enabled by [`super::dispatch!`].
//!
//! The intrinsics are safe inside the `#[target_feature]` functions below (Rust 1.87); calling
//! those from the generic tile loop takes the token, which only [`Avx2::try_new`] makes.

use std::arch::x86_64::*;

use super::Isa;
use crate::pairs::tiles::{Block, JSide, Tile, TileIsa};

/// The proof that this CPU has AVX2 and FMA: made only by [`Avx2::try_new`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx2(());

impl Avx2 {
    /// The token, if this CPU has AVX2 and FMA.
    #[inline]
    pub(crate) fn try_new() -> Option<Avx2> {
        (is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")).then_some(Avx2(()))
    }
}

impl Isa for Avx2 {}

impl TileIsa for Avx2 {
    #[inline(always)]
    fn pass1<const H: u8>(self, t: &mut Tile, k: usize, _: usize, xj: &Block, yj: &Block) {
        // SAFETY: the token proves AVX2 and FMA.
        unsafe { pass1_avx2::<H>(t, k, xj, yj) }
    }

    #[inline(always)]
    fn near_rotations<const H: u8>(self, t: &Tile, ks: std::ops::Range<usize>, hr2: f64) -> u32 {
        // SAFETY: the token proves AVX2 and FMA.
        unsafe { near_rotations_avx2::<H>(t, ks, hr2) }
    }

    #[inline(always)]
    fn pass2<const H: u8>(self, t: &mut Tile, k: usize, hr2: f64, j: JSide<'_>) {
        // SAFETY: the token proves AVX2 and FMA.
        unsafe { pass2_avx2::<H>(t, k, hr2, j.cs, j.sums, j.mins) }
    }

    #[inline(always)]
    fn pass2_of<const H: u8>(self, t: &mut Tile, near: u32, hr2: f64, j: JSide<'_>) {
        // SAFETY: the token proves AVX2 and FMA.
        unsafe { pass2_of_avx2::<H>(t, near, hr2, j.cs, j.sums, j.mins) }
    }
}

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

/// [`crate::pairs::lanes::newton`].
#[inline]
#[target_feature(enable = "avx2,fma")]
fn newton(y: __m256d, h: __m256d) -> __m256d {
    let hy = _mm256_mul_pd(h, y);
    let u = _mm256_fnmadd_pd(hy, y, _mm256_set1_pd(0.5));
    _mm256_fmadd_pd(y, u, y)
}

/// [`TileIsa::pass1`] of the lane code, operation for operation.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn pass1_avx2<const H: u8>(t: &mut Tile, k: usize, xj: &Block, yj: &Block) {
    for half in (0..2).filter(|h| H >> h & 1 != 0) {
        let dx = _mm256_sub_pd(ld(xj, half), ld(&t.rot[0][k], half));
        let dy = _mm256_sub_pd(ld(yj, half), ld(&t.rot[1][k], half));
        let d2 = _mm256_fmadd_pd(dx, dx, _mm256_mul_pd(dy, dy));
        let h = _mm256_mul_pd(_mm256_set1_pd(0.5), d2);
        let bits = _mm256_srli_epi64::<1>(_mm256_castpd_si256(d2));
        let magic = _mm256_set1_epi64x(crate::pairs::lanes::RSQRT_MAGIC as i64);
        let seed = _mm256_castsi256_pd(_mm256_sub_epi64(magic, bits));
        st(&mut t.pass[0][k], half, dx);
        st(&mut t.pass[1][k], half, dy);
        st(&mut t.pass[2][k], half, h);
        st(&mut t.pass[3][k], half, newton(newton(seed, h), h));
    }
}

/// [`TileIsa::near_rotations`] of the lane code.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn near_rotations_avx2<const H: u8>(t: &Tile, ks: std::ops::Range<usize>, half_r2: f64) -> u32 {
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

/// [`TileIsa::pass2_of`], kept out of line: the tile loop's code stays as it is without it.
#[inline(never)]
#[target_feature(enable = "avx2,fma")]
fn pass2_of_avx2<const H: u8>(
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

/// [`TileIsa::pass2`] of the lane code, operation for operation.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn pass2_avx2<const H: u8>(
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
