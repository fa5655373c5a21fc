//! sin and cos of every heading, once per step, in a form the compiler vectorizes.
//!
//! `f64::sin_cos` is a scalar call into the platform's libm: at N = 100 it was about a quarter
//! of a step. This is the classic Cephes method (Moshier, `sin.c`): reduction by a multiple of
//! π/2 split into three parts (Cody–Waite), then the Cephes minimax polynomials on [−π/4, π/4],
//! written branch-free over plain slices so that LLVM turns it into SIMD code. It uses only
//! `+ − ×`, comparisons and bit operations, so it gives the same bits on every CPU and
//! instruction set (and does not depend on which libm the machine has). Its error is within a
//! couple of units in the last place of the true value (checked against `f64::sin`/`cos` in the
//! tests below); for |θ| ≥ [`REDUCTION_LIMIT`] (never reached by a heading in practice) and
//! for non-finite θ it falls back to `f64::sin_cos`.

// The constants are quoted with the digits Cephes publishes; each parses to the intended f64.
#![allow(clippy::excessive_precision)]

use crate::pairs::kernel::{Isa, Kernel, dispatch};

/// Above this |θ| the three-part reduction is no longer exact and `f64::sin_cos` is used.
pub(crate) const REDUCTION_LIMIT: f64 = 1.0e8;

// π/2 = P1 + P2 + P3; P1 has 24 significant bits, so q·P1 is exact for q < 2^29.
const P1: f64 = 1.570_796_251_296_997_070_31;
const P2: f64 = 7.549_789_415_861_596_353_35e-8;
const P3: f64 = 5.390_302_858_158_119_052_90e-15;
const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
// Adding 1.5·2^52 rounds a value in [0, 2^51) to the nearest integer, which then sits in the
// low bits of the sum's mantissa.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

const SIN: [f64; 6] = [
    1.589_623_015_765_465_680_60e-10,
    -2.505_074_776_285_780_728_66e-8,
    2.755_731_362_138_572_452_13e-6,
    -1.984_126_982_958_953_859_96e-4,
    8.333_333_333_322_118_588_78e-3,
    -1.666_666_666_666_663_072_95e-1,
];
const COS: [f64; 6] = [
    -1.135_853_652_138_768_173_00e-11,
    2.087_570_084_197_473_167_78e-9,
    -2.755_731_417_929_673_881_12e-7,
    2.480_158_728_885_170_453_48e-5,
    -1.388_888_888_887_305_641_16e-3,
    4.166_666_666_666_659_292_18e-2,
];

#[inline(always)]
fn horner(c: &[f64; 6], z: f64) -> f64 {
    ((((c[0] * z + c[1]) * z + c[2]) * z + c[3]) * z + c[4]) * z + c[5]
}

/// (sin θ, cos θ) for |θ| < [`REDUCTION_LIMIT`]; garbage (but no panic) otherwise.
#[inline(always)]
fn sin_cos_reduced(theta: f64) -> (f64, f64) {
    let x = theta.abs();
    let t = x * FRAC_2_PI + ROUNDER;
    let quadrant = t.to_bits() & 3;
    let q = t - ROUNDER;
    let z = ((x - q * P1) - q * P2) - q * P3;
    let zz = z * z;
    let ps = z + z * (zz * horner(&SIN, zz));
    let pc = (1.0 - 0.5 * zz) + zz * zz * horner(&COS, zz);
    let swap = quadrant & 1 != 0;
    let (s, c) = if swap { (pc, ps) } else { (ps, pc) };
    let s = if quadrant & 2 != 0 { -s } else { s };
    let c = if (quadrant + 1) & 2 != 0 { -c } else { c };
    let s = if theta.is_sign_negative() { -s } else { s };
    (s, c)
}

/// Whether the fast reduction is exact for θ (false for NaN and ±∞).
#[inline(always)]
fn in_range(theta: f64) -> bool {
    theta.abs() < REDUCTION_LIMIT
}

/// Writes sin θ_i and cos θ_i of every heading into `sin` and `cos`, with the instruction set of
/// `kernel` (all give the same bits: the same operations, lane by lane).
pub(crate) fn sin_cos_with(kernel: Kernel, theta: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    dispatch!(kernel.build();
        fn(theta: &[f64], sin: &mut [f64], cos: &mut [f64]);
        sin_cos_in,
    )
}

/// [`sin_cos_inline`] in the build `S`.
#[inline(always)]
fn sin_cos_in<S: Isa>(_: S, theta: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    sin_cos_inline(theta, sin, cos)
}

/// Writes sin θ_i and cos θ_i of every heading into `sin` and `cos` (baseline instructions).
#[cfg(test)]
fn sin_cos(theta: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    sin_cos_inline(theta, sin, cos)
}

#[inline(always)]
fn sin_cos_inline(theta: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    assert!(sin.len() == theta.len() && cos.len() == theta.len());
    let mut wide = false;
    for ((t, s), c) in theta.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
        let (sv, cv) = sin_cos_reduced(*t);
        *s = sv;
        *c = cv;
        wide |= !in_range(*t);
    }
    if wide {
        for (i, t) in theta.iter().enumerate() {
            if !in_range(*t) {
                (sin[i], cos[i]) = t.sin_cos();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn check(thetas: &[f64]) -> f64 {
        let mut s = vec![0.0; thetas.len()];
        let mut c = vec![0.0; thetas.len()];
        sin_cos(thetas, &mut s, &mut c);
        let mut worst: f64 = 0.0;
        for (i, &t) in thetas.iter().enumerate() {
            worst = worst
                .max((s[i] - t.sin()).abs())
                .max((c[i] - t.cos()).abs());
        }
        worst
    }

    #[test]
    fn matches_libm_to_a_few_ulp_over_the_range_headings_take() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        for scale in [1.0, 10.0, 1e3, 1e5, 1e7] {
            let t: Vec<f64> = (0..200_000)
                .map(|_| scale * (2.0 * rng.random::<f64>() - 1.0))
                .collect();
            // Two units in the last place of 1 (2.2e-16 each).
            let worst = check(&t);
            assert!(worst <= 4.5e-16, "|θ| < {scale}: worst error {worst:e}");
        }
    }

    #[test]
    fn exact_points_signs_and_quadrant_edges() {
        use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
        let mut t = vec![
            0.0,
            -0.0,
            FRAC_PI_4,
            -FRAC_PI_4,
            FRAC_PI_2,
            PI,
            -PI,
            1.5 * PI,
        ];
        for k in -40..40 {
            let edge = (k as f64 + 0.5) * FRAC_PI_2;
            t.extend([edge, edge.next_up(), edge.next_down()]);
        }
        assert!(check(&t) <= 4.5e-16);
        let mut s = [9.0; 3];
        let mut c = [9.0; 3];
        sin_cos(&[0.0, -0.0, 1e-300], &mut s, &mut c);
        assert_eq!(s, [0.0, 0.0, 1e-300]);
        assert_eq!(c, [1.0, 1.0, 1.0]);
        assert!(s[1].is_sign_negative(), "sin(−0) = −0");
    }

    #[test]
    fn huge_and_non_finite_headings_fall_back_to_libm() {
        let t = [1e9, -3e12, f64::INFINITY, f64::NAN, 0.5];
        let mut s = [0.0; 5];
        let mut c = [0.0; 5];
        sin_cos(&t, &mut s, &mut c);
        for i in [0, 1] {
            assert_eq!((s[i], c[i]), t[i].sin_cos(), "θ = {}", t[i]);
        }
        assert!((s[4] - 0.5f64.sin()).abs() < 3e-16 && (c[4] - 0.5f64.cos()).abs() < 3e-16);
        assert!(s[2].is_nan() && c[2].is_nan() && s[3].is_nan() && c[3].is_nan());
    }
}
