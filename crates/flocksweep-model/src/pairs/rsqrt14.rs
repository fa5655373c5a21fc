//! The AVX-512 reciprocal-square-root estimate `vrsqrt14pd`, bit for bit, on every CPU.
//!
//! The all-pairs tiles of the AVX-512 family ([`crate::pairs::tiles`]) seed 1/|d| with this estimate
//! (relative error below 2⁻¹⁴) and refine it with two Newton steps, where the bit-level guess
//! of [`crate::pairs::lanes::rsqrt_seed`] needs four. The AVX-512 build uses the instruction. The
//! emulation here ([`rsqrt14`], and its branch-free form `rsqrt14_lane`) computes the same
//! bits, and serves twice: [`hardware_matches`] checks the instruction against it before the
//! AVX-512 build is used, and the AVX-512 family's fallback (`kernel::Emulated`, the lane
//! tiles on the emulated estimate: what `Kernel::Avx512` runs on a CPU without it, and the
//! oracle the AVX-512 build is tested against) computes with it. The portable and AVX2 builds
//! do not use it: they are the other family of bits (bit-level guess, four Newton steps).
//!
//! Intel specifies the instruction exactly (its reference implementation of the "14-bit"
//! approximation instructions): for x scaled by 4ⁿ into [1, 4), segment i of the top five
//! fraction bits, x truncated to 15 fraction bits, the midpoint y_i of the segment,
//! r = trunc₁₆(c_i − s·d_i·(x − y_i)) / 2¹⁹ with s = 256 on [1, 2) and 128 on [2, 4), every
//! step exact in f64, and r = 1 at x = 1. The 64 pairs (c_i, d_i) in `COEFFS` were recovered
//! from the `vrsqrt14pd` of an earlier development machine (Intel Xeon, Ice Lake) by fitting that form to all 1,024
//! inputs of each segment (each pair is the only one that reproduces all of them); the test
//! `emulation_matches_the_instruction` checks every input class against the instruction on
//! any AVX-512 CPU, and [`hardware_matches`] repeats the check at run time before the AVX-512
//! build is used (a CPU whose estimate differs runs the AVX2 build instead).

/// (c_i, d_i) for x in [1, 2) (`COEFFS[0]`) and [2, 4) (`COEFFS[1]`), segment i = the top five
/// fraction bits of x.
const COEFFS: [[(u32, u32); 32]; 2] = [
    [
        (520261, 1001),
        (512437, 955),
        (504953, 915),
        (497790, 877),
        (490922, 841),
        (484331, 807),
        (478001, 775),
        (471909, 747),
        (466046, 719),
        (460397, 693),
        (454947, 669),
        (449688, 647),
        (444606, 625),
        (439694, 603),
        (434939, 585),
        (430335, 567),
        (425875, 549),
        (421551, 533),
        (417355, 517),
        (413284, 501),
        (409329, 487),
        (405487, 473),
        (401748, 461),
        (398111, 449),
        (394571, 437),
        (391127, 425),
        (387770, 415),
        (384498, 403),
        (381307, 393),
        (378194, 385),
        (375155, 375),
        (372190, 367),
    ],
    [
        (367881, 707),
        (362349, 675),
        (357056, 647),
        (351992, 619),
        (347136, 595),
        (342475, 571),
        (337997, 549),
        (333693, 527),
        (329545, 509),
        (325551, 491),
        (321697, 473),
        (317977, 457),
        (314385, 441),
        (310910, 427),
        (307549, 413),
        (304295, 401),
        (301139, 389),
        (298079, 377),
        (295115, 365),
        (292237, 355),
        (289439, 345),
        (286722, 335),
        (284080, 325),
        (281508, 317),
        (279006, 309),
        (276569, 301),
        (274195, 293),
        (271882, 285),
        (269625, 279),
        (267425, 271),
        (265276, 265),
        (263178, 259),
    ],
];

const FRACTION: u64 = (1 << 52) - 1;
const LOW_37: u64 = (1 << 37) - 1;
const LOW_36: u64 = (1 << 36) - 1;
const QUIET: u64 = 1 << 51;

/// The segment tables in the form the lane code reads: c_i and s·d_i as f64, index
/// 32·odd + i.
struct Tables {
    c: [f64; 64],
    sd: [f64; 64],
}

const TABLES: Tables = {
    let mut t = Tables {
        c: [0.0; 64],
        sd: [0.0; 64],
    };
    let mut k = 0;
    while k < 64 {
        let (c, d) = COEFFS[k / 32][k % 32];
        let odd = k / 32;
        t.c[k] = c as f64;
        t.sd[k] = if odd == 0 { 256.0 } else { 128.0 } * d as f64;
        k += 1;
    }
    t
};

/// The estimate for a positive normal `x`: its biased exponent field `e` and fraction `f`.
#[inline(always)]
fn normal(e: u64, f: u64) -> u64 {
    // x = (1 + f/2⁵²)·2^(e − 1023); odd = 1 if the unbiased exponent is odd.
    let odd = 1 - (e & 1);
    let k = (32 * odd + (f >> 47)) as usize;
    let exponent = (1023 + odd) << 52;
    let xs = f64::from_bits(exponent | (f & !LOW_37));
    // The segment's midpoint: its five fraction bits and a half.
    let y = f64::from_bits(exponent | (f & !((1 << 47) - 1)) | (1 << 46));
    // Exact: xs − y has at most 16 significant bits, its product with s·d at most 27, and
    // c − that product stays within 2²⁰ with 2⁻¹⁵ resolution.
    let v = TABLES.c[k] - TABLES.sd[k] * (xs - y);
    let core = if f == 0 && odd == 0 {
        1f64.to_bits()
    } else {
        (v.to_bits() & !LOW_36) - (19 << 52)
    };
    // Divide by 2^n, n = (e − 1023 − odd)/2: subtract n·2⁵² from the bits, which is the even
    // difference e − 1023 − odd shifted by 51 (in wrapping arithmetic, negative n too).
    core.wrapping_sub(e.wrapping_sub(1023 + odd) << 51)
}

/// `vrsqrt14pd` of one value, for every input: NaN → the same NaN made quiet, x < 0 → the
/// default NaN, +∞ → +0, ±0 → ±∞, subnormals as their normalized value.
pub(crate) fn rsqrt14(x: f64) -> f64 {
    let b = x.to_bits();
    let sign = b & (1 << 63);
    let e = (b >> 52) & 0x7ff;
    let f = b & FRACTION;
    if x.is_nan() {
        return f64::from_bits(b | QUIET);
    }
    if x < 0.0 {
        return f64::from_bits(0xfff8_0000_0000_0000);
    }
    if x == f64::INFINITY {
        return 0.0;
    }
    if b & !(1 << 63) == 0 {
        return f64::from_bits(sign | (0x7ff << 52));
    }
    if e == 0 {
        // 2¹⁰⁴·x is normal with the same exponent parity: the estimate scales by 2⁻⁵².
        return rsqrt14(x * f64::from_bits((1023 + 104) << 52)) * f64::from_bits((1023 + 52) << 52);
    }
    f64::from_bits(normal(e, f))
}

/// [`rsqrt14`], branch-free for the values the pair loop meets (positive, zero, subnormal, +∞
/// and NaN; a negative value, which a sum of squares never is, gives an unspecified value),
/// in a form LLVM vectorizes inside an element loop.
#[inline(always)]
pub(crate) fn rsqrt14_lane(x: f64) -> f64 {
    let tiny = x < f64::MIN_POSITIVE;
    let scaled = if tiny {
        x * f64::from_bits((1023 + 104) << 52)
    } else {
        x
    };
    let b = scaled.to_bits();
    let r = f64::from_bits(normal((b >> 52) & 0x7ff, b & FRACTION));
    let r = if tiny {
        r * f64::from_bits((1023 + 52) << 52)
    } else {
        r
    };
    let r = if x == 0.0 {
        f64::INFINITY.copysign(x)
    } else {
        r
    };
    let r = if x == f64::INFINITY { 0.0 } else { r };
    if x.is_nan() {
        f64::from_bits(b | QUIET)
    } else {
        r
    }
}

/// Inputs that cover every class of the estimate: both exponent parities, every value of the
/// sixteen fraction bits that can matter, low bits set and clear, a spread of exponents, and
/// the special values.
pub(crate) fn probe_inputs() -> impl Iterator<Item = f64> {
    let classes = (0..2u64).flat_map(|odd| {
        (0..1u64 << 16).map(move |top| {
            let low = if top % 3 == 0 {
                0
            } else {
                (top * 0x9e37_79b9) & ((1 << 36) - 1)
            };
            // Exponents spread over the whole range, parity kept.
            let e = 1023 + odd + 2 * ((top % 1000) as i64 - 500) as u64;
            f64::from_bits((e << 52) | (top << 36) | low)
        })
    });
    let specials = [
        0.0,
        -0.0,
        1.0,
        2.0,
        4.0,
        0.25,
        f64::MIN_POSITIVE,
        f64::MAX,
        f64::INFINITY,
        5e-324,
        1e-310,
        3.3e-320,
        2.2e-308,
        f64::NAN,
    ];
    classes.chain(specials)
}

/// Whether this CPU's `vrsqrt14pd` agrees with [`rsqrt14`] on every [`probe_inputs`] value
/// (false without AVX-512). Checked once per process.
pub(crate) fn hardware_matches() -> bool {
    static MATCHES: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *MATCHES.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports AVX-512F (checked just above).
                return unsafe { x86::matches() };
            }
        }
        false
    })
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    /// `vrsqrt14pd` of eight values.
    #[target_feature(enable = "avx512f")]
    pub(super) fn hardware(x: &[f64; 8]) -> [f64; 8] {
        let mut out = [0.0; 8];
        // SAFETY: both arrays are eight f64, the width of the load and the store.
        unsafe {
            let r = _mm512_rsqrt14_pd(_mm512_loadu_pd(x.as_ptr()));
            _mm512_storeu_pd(out.as_mut_ptr(), r);
        }
        out
    }

    #[target_feature(enable = "avx512f")]
    pub(super) fn matches() -> bool {
        let inputs: Vec<f64> = super::probe_inputs().collect();
        inputs.chunks(8).all(|c| {
            let mut x = [1.0; 8];
            x[..c.len()].copy_from_slice(c);
            let hw = hardware(&x);
            x.iter()
                .zip(hw)
                .all(|(&v, h)| super::rsqrt14(v).to_bits() == h.to_bits())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimate_is_within_2_to_the_minus_14_and_exact_at_powers_of_4() {
        let mut worst: f64 = 0.0;
        for x in probe_inputs().filter(|x| x.is_finite() && *x > 0.0) {
            let exact = 1.0 / x.sqrt();
            worst = worst.max((rsqrt14(x) - exact).abs() / exact);
        }
        assert!(worst < 2f64.powi(-14), "worst relative error {worst:e}");
        assert_eq!(rsqrt14(1.0), 1.0);
        assert_eq!(rsqrt14(4.0), 0.5);
        assert_eq!(rsqrt14(0.25), 2.0);
        assert_eq!(rsqrt14(0.0), f64::INFINITY);
        assert_eq!(rsqrt14(-0.0), f64::NEG_INFINITY);
        assert_eq!(rsqrt14(f64::INFINITY), 0.0);
        assert!(rsqrt14(f64::NAN).is_nan() && rsqrt14(-1.0).is_nan());
    }

    #[test]
    fn the_estimate_and_two_newton_steps_give_1_over_sqrt_to_a_few_ulp() {
        use crate::pairs::lanes::newton;
        let mut worst: f64 = 0.0;
        let mut state = 1u64;
        for _ in 0..200_000 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // d² over 24 decades.
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            let d2 = 10f64.powf(24.0 * u - 12.0);
            let h = 0.5 * d2;
            let y = newton(newton(rsqrt14(d2), h), h);
            let exact = 1.0 / d2.sqrt();
            worst = worst.max((y - exact).abs() / exact);
        }
        assert!(worst < 4.0 * f64::EPSILON, "worst relative error {worst:e}");
    }

    #[test]
    fn the_branch_free_form_gives_the_same_bits_as_the_scalar_form() {
        let inputs: Vec<f64> = probe_inputs().filter(|x| x.is_nan() || *x >= 0.0).collect();
        for c in inputs.chunks(8) {
            let mut x = [1.0; 8];
            x[..c.len()].copy_from_slice(c);
            for v in x {
                assert_eq!(rsqrt14(v).to_bits(), rsqrt14_lane(v).to_bits(), "x = {v:e}");
            }
        }
    }

    #[test]
    fn emulation_matches_the_instruction() {
        #[cfg(target_arch = "x86_64")]
        {
            if !std::arch::is_x86_feature_detected!("avx512f") {
                eprintln!("skipped: this CPU lacks AVX-512F (no instruction to compare against)");
                return;
            }
            let inputs: Vec<f64> = probe_inputs().collect();
            for c in inputs.chunks(8) {
                let mut x = [1.0; 8];
                x[..c.len()].copy_from_slice(c);
                // SAFETY: the CPU supports AVX-512F (checked above).
                let hw = unsafe { x86::hardware(&x) };
                for (v, h) in x.iter().zip(hw) {
                    assert_eq!(rsqrt14(*v).to_bits(), h.to_bits(), "x = {v:e}");
                }
            }
            assert!(hardware_matches());
        }
        #[cfg(not(target_arch = "x86_64"))]
        eprintln!("skipped: this CPU lacks AVX-512F (not x86-64)");
    }
}
