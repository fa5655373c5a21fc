//! Which compiled version of the hot loops runs: the kernel families ([`Kernel`], the one
//! table of them, from which every front end takes its list), the builds that run them
//! ([`Build`], each holding an instruction set's token, one module each), and the one place
//! that enables each instruction set ([`dispatch!`]).
//!
//! The shape is pulp's: an instruction set is a zero-sized **token** that only its detection
//! (`try_new`) makes, so holding one is the proof that the CPU has the instructions. A loop is
//! written once, as an `#[inline(always)]` function generic over the token (`S:` [`Isa`]);
//! [`dispatch!`] compiles it once per instruction set inside a `#[target_feature]` function
//! that takes the token. Hand-written intrinsics (the tiles' passes, see
//! [`crate::tiles::TileIsa`]) are methods of the token and need no other proof. Every build
//! of a family gives the same bits (see [`crate::lanes`]).
//!
//! Adding an instruction set: one module beside `avx2.rs` (its token, `try_new`, and
//! `impl Isa` and `impl TileIsa`), one variant of [`Kernel`] and of [`Build`], one line in
//! [`Kernel::native`] (the detection), and its `#[target_feature]` function and arm in
//! [`dispatch!`]; docs/PERFORMANCE.md, "How to add a kernel", says what the tests then check
//! on their own.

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
    /// `vrsqrt14pd` gives the bits of its emulation, `rsqrt14.rs`).
    pub fn is_supported(self) -> bool {
        self.native().is_some()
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

    /// The build that runs `self` on this CPU ([`dispatch!`] takes it): its own where the CPU
    /// has it, else its [`Kernel::fallback`] (for AVX-512, the tiles give the family's bits;
    /// every other loop gives the same bits in every build, so it loses speed, not results).
    #[inline]
    pub(crate) fn build(self) -> Build {
        self.native().unwrap_or_else(|| self.fallback())
    }

    /// The detection: the build of `self`, holding its token, if this CPU has the
    /// instructions. One line per family.
    #[inline]
    fn native(self) -> Option<Build> {
        match self {
            Kernel::Portable => Some(Build::Portable(Portable)),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => avx2::Avx2::try_new().map(Build::Avx2),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => avx512::Avx512::try_new().map(Build::Avx512),
            #[cfg(not(target_arch = "x86_64"))]
            _ => None,
        }
    }

    /// The build that stands in for `self` where the CPU lacks it, with the family's bits:
    /// the AVX-512 family's emulation, the portable build for the others (the oracle each
    /// family is tested against).
    #[inline]
    pub(crate) fn fallback(self) -> Build {
        match self {
            Kernel::Avx512 => Build::Emulated(Emulated),
            _ => Build::Portable(Portable),
        }
    }
}

/// A compiled version of the loops, holding the token that proves the CPU runs it.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Build {
    /// Baseline instructions.
    Portable(Portable),
    /// The AVX-512 family's arithmetic on baseline instructions.
    Emulated(Emulated),
    /// AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    Avx2(avx2::Avx2),
    /// AVX-512F.
    #[cfg(target_arch = "x86_64")]
    Avx512(avx512::Avx512),
}

/// Runs one loop in a [`Build`]: the only `match` on a build of the crate, and the one place
/// that enables each instruction set. The loop is a generic `#[inline(always)]` function
/// whose first argument is the build's token (`S:` [`Isa`]); the others are the caller's
/// variables of the names listed, passed on as they are:
///
/// ```text
/// dispatch!(kernel.build(); fn(x: &[f64], r2: f64) -> f64; loop_fn)
/// ```
///
/// For each instruction set the macro writes one `#[target_feature]` function with those
/// arguments, which takes the token (so that only detection can lead to it) and inlines the
/// loop, so the whole loop is compiled with the instructions enabled. (Not one generic
/// function per instruction set taking the arguments in a struct: the slices would lose the
/// no-alias facts that function arguments carry, and with them the vectorized row loop, 2.3
/// times slower in the AVX2 build.)
macro_rules! dispatch {
    ($build:expr; fn($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)?; $loop:path $(,)?) => {{
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        #[allow(clippy::too_many_arguments)]
        fn avx2(isa: $crate::kernel::Avx2, $($arg: $ty),*) $(-> $ret)? {
            $loop(isa, $($arg),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f")]
        #[allow(clippy::too_many_arguments)]
        fn avx512(isa: $crate::kernel::Avx512, $($arg: $ty),*) $(-> $ret)? {
            $loop(isa, $($arg),*)
        }
        match $build {
            $crate::kernel::Build::Portable(isa) => $loop(isa, $($arg),*),
            $crate::kernel::Build::Emulated(isa) => $loop(isa, $($arg),*),
            // SAFETY: an `Avx2` exists only where the CPU has AVX2 and FMA (its `try_new`).
            #[cfg(target_arch = "x86_64")]
            $crate::kernel::Build::Avx2(isa) => unsafe { avx2(isa, $($arg),*) },
            // SAFETY: an `Avx512` exists only where the CPU has AVX-512F (its `try_new`).
            #[cfg(target_arch = "x86_64")]
            $crate::kernel::Build::Avx512(isa) => unsafe { avx512(isa, $($arg),*) },
        }
    }};
}
pub(crate) use dispatch;

#[cfg(target_arch = "x86_64")]
pub(crate) use {avx2::Avx2, avx512::Avx512};

impl std::str::FromStr for Kernel {
    type Err = String;

    /// [`Kernel::from_name`], with an error that names the value and the choices.
    fn from_str(s: &str) -> Result<Kernel, String> {
        Kernel::from_name(s).ok_or_else(|| format!("unknown kernel {s:?} ({})", Kernel::names()))
    }
}

/// An instruction set: a token whose value proves that the CPU has it (made only by its
/// detection, or, for [`Portable`] and [`Emulated`], which need nothing, by anyone). The tiles'
/// hand-written passes come with it ([`TileIsa`]; the defaults are the lane code).
pub(crate) trait Isa: TileIsa {}

/// Baseline instructions: the build every CPU runs, and the fallback.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Portable;

impl Isa for Portable {}

impl TileIsa for Portable {}

/// The AVX-512 family's arithmetic without its instructions: the lane code with the estimate
/// `vrsqrt14pd` emulated ([`crate::rsqrt14::rsqrt14_lane`]) and two Newton steps, the bits of
/// the AVX-512 build, slowly. Runs the AVX-512 family where the CPU lacks it (and is the
/// oracle the AVX-512 build is tested against).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Emulated;

impl Isa for Emulated {}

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

    /// Which build `isa` is.
    #[inline(always)]
    fn which<S: Isa>(_: S) -> &'static str {
        std::any::type_name::<S>().rsplit("::").next().unwrap()
    }

    #[test]
    fn each_family_runs_its_own_build_or_its_fallback() {
        let run = |k: Kernel| dispatch!(k.build(); fn() -> &'static str; which);
        assert_eq!(run(Kernel::Portable), "Portable");
        let avx2 = if Kernel::Avx2.is_supported() {
            "Avx2"
        } else {
            "Portable"
        };
        assert_eq!(run(Kernel::Avx2), avx2);
        let avx512 = if Kernel::Avx512.is_supported() {
            "Avx512"
        } else {
            "Emulated"
        };
        assert_eq!(run(Kernel::Avx512), avx512);
    }
}
