//! The confidence intervals the refinement compares: Wilson's score interval for a fraction of
//! realizations, Student's t interval for a mean over realizations.

use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

use super::Estimate;

/// Wilson's score interval of a fraction `p` observed in `n` trials, at `confidence`
/// (two-sided). Zero trials give the whole of [0, 1].
pub fn wilson_interval(p: f64, n: u32, confidence: f64) -> Estimate {
    if n == 0 {
        return Estimate {
            value: p,
            lo: 0.0,
            hi: 1.0,
        };
    }
    let z = Normal::standard().inverse_cdf(0.5 + confidence / 2.0);
    let n = f64::from(n);
    let z2n = z * z / n;
    let centre = (p + z2n / 2.0) / (1.0 + z2n);
    let half = z / (1.0 + z2n) * (p * (1.0 - p) / n + z2n / (4.0 * n)).sqrt();
    // The interval holds p exactly (at p = 0 or 1 the two terms cancel up to rounding).
    Estimate {
        value: p,
        lo: (centre - half).clamp(0.0, p),
        hi: (centre + half).clamp(p, 1.0),
    }
}

/// Student's t interval of a mean over `n` realizations with standard error `sem`, at
/// `confidence` (two-sided). Fewer than two realizations leave it unbounded.
pub fn student_t_interval(mean: f64, sem: Option<f64>, n: u32, confidence: f64) -> Estimate {
    let Some(sem) = sem.filter(|s| s.is_finite() && n >= 2) else {
        return Estimate {
            value: mean,
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
        };
    };
    let t = StudentsT::new(0.0, 1.0, f64::from(n - 1))
        .expect("n - 1 >= 1 degrees of freedom")
        .inverse_cdf(0.5 + confidence / 2.0);
    Estimate {
        value: mean,
        lo: mean - t * sem,
        hi: mean + t * sem,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against published values: Wilson 95 % for 0/10 is [0, 0.2775], for 5/10
    /// [0.2366, 0.7634]; t(0.975, 9) = 2.2622.
    #[test]
    fn intervals_match_tabulated_values() {
        let w = wilson_interval(0.0, 10, 0.95);
        assert_eq!(w.lo, 0.0);
        assert!((w.hi - 0.2775).abs() < 1e-4, "{w:?}");
        let w = wilson_interval(0.5, 10, 0.95);
        assert!(
            (w.lo - 0.2366).abs() < 1e-4 && (w.hi - 0.7634).abs() < 1e-4,
            "{w:?}"
        );
        let t = student_t_interval(1.0, Some(0.1), 10, 0.95);
        assert!((t.hi - 1.0 - 0.22622).abs() < 1e-4, "{t:?}");
        assert!((1.0 - t.lo - 0.22622).abs() < 1e-4);
        for n in [1, 3, 10, 7919] {
            let (zero, all) = (wilson_interval(0.0, n, 0.99), wilson_interval(1.0, n, 0.99));
            assert_eq!((zero.lo, all.hi), (0.0, 1.0), "n = {n}");
            assert!(zero.hi > 0.0 && all.lo < 1.0);
        }
        let one = student_t_interval(1.0, None, 1, 0.95);
        assert!(one.lo.is_infinite() && one.hi.is_infinite());
        assert_eq!(wilson_interval(0.3, 0, 0.9).hi, 1.0);
    }
}
