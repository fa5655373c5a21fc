//! Which compiled version of the hot loops runs: the kernel families ([`Kernel`], the one
//! table of them, from which every front end takes its list), the instruction sets that build
//! them ([`Isa`], one module each), and the one place that picks a build at run time
//! ([`Kernel::dispatch`]).
//!
//! The shape is pulp's: an instruction set is a zero-sized **token** that only its detection
//! (`try_new`) makes, so holding one is the proof that the CPU has the instructions. A loop is a
//! [`Job`], written once and generic over the token; the token's [`Isa::vectorize`] is the
//! instruction set's one `#[target_feature]` site, which runs the job with the instructions
//! enabled, so the whole inlined loop is compiled for them. Hand-written intrinsics (the
//! tiles' passes, see [`crate::tiles::TileIsa`]) are methods of the token and need no other
//! proof. Every build of a family gives the same bits (see [`crate::lanes`]).
//!
//! Adding an instruction set: one module beside `avx2.rs` (its token, `try_new`, and
//! `impl Isa` and `impl TileIsa`), one variant of [`Kernel`], and one line in
//! [`Kernel::native`]; docs/PERFORMANCE.md, "How to add a kernel", says what the tests then
//! check on their own.

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;

use crate::lanes::newton;
use crate::rsqrt14::rsqrt14_lane;
use crate::tiles::TileIsa;

/// A kernel family: which compiled version of the pair loops runs. The portable and AVX2
/// builds give identical results; the AVX-512 build's all-pairs loop seeds 1/|d| with
/// `vrsqrt14pd` and agrees with them to rounding (identical bits among AVX-512 CPUs whose
/// estimate matches Intel's, which [`Kernel::is_supported`] checks). Listed slowest first:
/// [`Kernel::detect`] takes the last one the CPU runs.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    strum::IntoStaticStr,
    strum::VariantArray,
    strum::EnumMessage,
)]
#[strum(serialize_all = "lowercase")]
pub enum Kernel {
    /// Baseline x86-64 (SSE2) or any other target.
    #[strum(message = "Baseline instructions only (the fallback)")]
    Portable,
    /// x86-64 with AVX2 and FMA enabled (FMA only where the source writes `fma`).
    #[strum(message = "AVX2 + FMA")]
    Avx2,
    /// x86-64 with AVX-512F enabled.
    #[strum(message = "AVX-512F, with a vrsqrt14pd that matches Intel's specification")]
    Avx512,
}

impl Kernel {
    /// Every family, slowest first (the CLI's, Python's and the benchmark's list).
    pub const ALL: &'static [Kernel] = <Kernel as strum::VariantArray>::VARIANTS;

    /// The fastest family this CPU can run.
    pub fn detect() -> Kernel {
        Kernel::ALL
            .iter()
            .rev()
            .copied()
            .find(|k| k.is_supported())
            .unwrap_or(Kernel::Portable)
    }

    /// Whether this CPU can run `self` (for AVX-512, that includes the check that its
    /// `vrsqrt14pd` gives the bits of [`crate::rsqrt14::rsqrt14`]).
    pub fn is_supported(self) -> bool {
        self.native(Nothing).is_ok()
    }

    /// Lower-case name (`portable`, `avx2`, `avx512`).
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// What the family needs of the CPU, in a few words (for help texts and errors).
    pub fn needs(self) -> &'static str {
        strum::EnumMessage::get_message(&self).unwrap_or("")
    }

    /// Parses [`Kernel::name`].
    pub fn from_name(name: &str) -> Option<Kernel> {
        Kernel::ALL.iter().copied().find(|k| k.name() == name)
    }

    /// The names of [`Kernel::ALL`], comma-separated (for error messages).
    pub fn names() -> String {
        let names: Vec<_> = Kernel::ALL.iter().map(|k| k.name()).collect();
        names.join(", ")
    }

    /// Runs `job` in the build of `self`: with [`Kernel::native`] and [`Kernel::fallback`],
    /// the only `match` on a kernel in the hot loops. A family this CPU lacks runs its
    /// fallback (for AVX-512, the tiles give the family's bits; every other loop gives the
    /// same bits in every build, so it loses speed, not results).
    #[inline]
    pub(crate) fn dispatch<J: Job>(self, job: J) -> J::Output {
        match self.native(job) {
            Ok(out) => out,
            Err(job) => self.fallback(job),
        }
    }

    /// Runs `job` in the build that stands in for `self` where the CPU lacks it, with the
    /// family's bits: the AVX-512 family's emulation, the portable build for the others (the
    /// oracle each family is tested against).
    #[inline]
    pub(crate) fn fallback<J: Job>(self, job: J) -> J::Output {
        match self {
            Kernel::Avx512 => Emulated.vectorize(job),
            _ => Portable.vectorize(job),
        }
    }

    /// The detection: runs `job` on the instruction set of `self` if this CPU has it, else
    /// hands it back. One line per family.
    #[inline]
    fn native<J: Job>(self, job: J) -> Result<J::Output, J> {
        match self {
            Kernel::Portable => on(Some(Portable), job),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => on(avx2::Avx2::try_new(), job),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => on(avx512::Avx512::try_new(), job),
            #[cfg(not(target_arch = "x86_64"))]
            _ => Err(job),
        }
    }
}

/// `job` on `isa` if there is one, else `job` back.
#[inline(always)]
fn on<S: Isa, J: Job>(isa: Option<S>, job: J) -> Result<J::Output, J> {
    match isa {
        Some(isa) => Ok(isa.vectorize(job)),
        None => Err(job),
    }
}

impl std::str::FromStr for Kernel {
    type Err = String;

    /// [`Kernel::from_name`], with an error that names the value and the choices.
    fn from_str(s: &str) -> Result<Kernel, String> {
        Kernel::from_name(s).ok_or_else(|| format!("unknown kernel {s:?} ({})", Kernel::names()))
    }
}

/// An instruction set: a token whose value proves that the CPU has it (made only by its
/// detection, or by [`Portable`], which needs nothing). The tiles' hand-written passes come
/// with it ([`TileIsa`]; the defaults are the lane code).
pub(crate) trait Isa: TileIsa {
    /// Runs `job` compiled with this instruction set enabled: its one `#[target_feature]`
    /// site. `job` is inlined into it (every [`Job::run`] is `#[inline(always)]`).
    fn vectorize<J: Job>(self, job: J) -> J::Output;
}

/// A loop written once for every instruction set (pulp's `WithSimd`): a struct holding its
/// arguments, so that the body is inlined into each [`Isa::vectorize`] (closures are not
/// reliably inlined).
pub(crate) trait Job {
    /// What the loop returns.
    type Output;
    /// The loop, on `isa`; `#[inline(always)]` in every implementation.
    fn run<S: Isa>(self, isa: S) -> Self::Output;
}

/// Baseline instructions: the build every CPU runs, and the fallback.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Portable;

impl Isa for Portable {
    #[inline(always)]
    fn vectorize<J: Job>(self, job: J) -> J::Output {
        job.run(self)
    }
}

impl TileIsa for Portable {}

/// The AVX-512 family's arithmetic without its instructions: the lane code with the estimate
/// `vrsqrt14pd` emulated ([`crate::rsqrt14::rsqrt14_lane`]) and two Newton steps, the bits of
/// the AVX-512 build, slowly. Runs the AVX-512 family where the CPU lacks it (and is the
/// oracle the AVX-512 build is tested against).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Emulated;

impl Isa for Emulated {
    #[inline(always)]
    fn vectorize<J: Job>(self, job: J) -> J::Output {
        job.run(self)
    }
}

impl TileIsa for Emulated {
    #[inline(always)]
    fn inv_start(d2: f64, h: f64) -> f64 {
        newton(rsqrt14_lane(d2), h)
    }

    #[inline(always)]
    fn inv_finish(y: f64, h: f64) -> f64 {
        newton(y, h)
    }
}

/// The job that does nothing: [`Kernel::is_supported`] asks [`Kernel::native`] whether it
/// would run.
struct Nothing;

impl Job for Nothing {
    type Output = ();
    #[inline(always)]
    fn run<S: Isa>(self, _: S) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_names_parse_back_and_the_fastest_supported_family_is_detected() {
        for &k in Kernel::ALL {
            assert_eq!(k.name().parse::<Kernel>(), Ok(k));
            assert!(!k.needs().is_empty());
        }
        assert_eq!(Kernel::names(), "portable, avx2, avx512");
        let err = "sse9".parse::<Kernel>().unwrap_err();
        assert_eq!(err, "unknown kernel \"sse9\" (portable, avx2, avx512)");
        let detected = Kernel::detect();
        assert!(detected.is_supported() && Kernel::Portable.is_supported());
        let after = &Kernel::ALL[Kernel::ALL.iter().position(|&k| k == detected).unwrap() + 1..];
        assert!(
            after.iter().all(|k| !k.is_supported()),
            "{detected:?} is not the fastest"
        );
        #[cfg(target_arch = "x86_64")]
        assert_eq!(
            Kernel::Avx2.is_supported(),
            std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
        );
    }

    /// A job that says which build ran it.
    struct Which;

    impl Job for Which {
        type Output = &'static str;
        #[inline(always)]
        fn run<S: Isa>(self, _: S) -> &'static str {
            std::any::type_name::<S>().rsplit("::").next().unwrap()
        }
    }

    #[test]
    fn each_family_runs_its_own_build_or_its_fallback() {
        assert_eq!(Kernel::Portable.dispatch(Which), "Portable");
        let avx2 = if Kernel::Avx2.is_supported() {
            "Avx2"
        } else {
            "Portable"
        };
        assert_eq!(Kernel::Avx2.dispatch(Which), avx2);
        #[cfg(target_arch = "x86_64")]
        {
            let avx512 = if Kernel::Avx512.is_supported() {
                "Avx512"
            } else {
                "Emulated"
            };
            assert_eq!(Kernel::Avx512.dispatch(Which), avx512);
        }
    }
}
