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
//! [`crate::pairs::tiles::TileIsa`]) are methods of the token and need no other proof. Every build
//! of a family gives the same bits (see [`crate::pairs::lanes`]).
//!
//! Adding an instruction set is one module beside `avx2.rs` (its token, `try_new`, and
//! `impl Isa` and `impl TileIsa`) and one entry in the list of [`instruction_sets!`] below,
//! from which the macro writes the module's declaration, the variants of [`Kernel`] and
//! [`Build`], the detection line of [`Kernel::native`], the arm of [`Kernel::fallback`], and
//! the instruction set's `#[target_feature]` function and arm in [`dispatch!`];
//! docs/PERFORMANCE.md, "How to add a kernel", says what the tests then check on their own.

use crate::pairs::lanes::newton;
use crate::pairs::rsqrt14::rsqrt14_lane;
use crate::pairs::tiles::TileIsa;

// The instruction sets, slowest first (after the portable build): the one list of them.
instruction_sets! {
    /// x86-64 with AVX2 and FMA enabled (FMA only where the source writes `fma`).
    Avx2 { module: avx2, cfg: target_arch = "x86_64", enable: "avx2,fma", fallback: Portable,
           needs: "AVX2 + FMA" },
    /// x86-64 with AVX-512F enabled.
    Avx512 { module: avx512, cfg: target_arch = "x86_64", enable: "avx512f", fallback: Emulated,
             needs: "AVX-512F, with a vrsqrt14pd that matches Intel's specification" },
}

/// Writes everything that names the instruction sets from their one list (above): for each
/// entry `Name { module, cfg, enable, fallback, needs }`, the module `module` (compiled where
/// `cfg` holds), whose token is `module::Name`; the variant `Kernel::Name` (its doc and
/// [`Kernel::needs`] from the entry) and `Build::Name` (holding the token); the detection
/// line of [`Kernel::native`] (`Name::try_new`); the arm of [`Kernel::fallback`]; and in
/// [`dispatch!`] the `#[target_feature(enable = …)]` function and its arm. The portable build
/// and the AVX-512 family's emulation, which need no instructions, are written out here.
/// `enable` names what `Name::try_new` checks: the `unsafe` call of the `#[target_feature]`
/// function rests on it.
///
/// The first rule passes a `$` to the second, which writes it as `$d` in `dispatch!`, a macro
/// of its own (stable Rust has no other way to write a macro that writes a macro).
macro_rules! instruction_sets {
    (@with ($d:tt) $(
        $(#[doc = $doc:literal])*
        $isa:ident {
            module: $module:ident, cfg: $cfg:meta, enable: $features:literal,
            fallback: $fallback:ident, needs: $needs:literal $(,)?
        }
    ),* $(,)?) => {
        $(
            #[cfg($cfg)]
            mod $module;
            #[cfg($cfg)]
            pub(crate) use $module::$isa;
        )*

        /// A kernel family: which compiled version of the pair loops runs. The portable and
        /// AVX2 builds give identical results; the AVX-512 build's all-pairs loop seeds 1/|d|
        /// with `vrsqrt14pd` and agrees with them to rounding (identical bits among AVX-512
        /// CPUs whose estimate matches Intel's, which [`Kernel::is_supported`] checks). Listed
        /// slowest first: [`Kernel::detect`] takes the last one the CPU runs.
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
            $(
                $(#[doc = $doc])*
                #[strum(message = $needs)]
                $isa,
            )*
        }

        /// A compiled version of the loops, holding the token that proves the CPU runs it.
        #[derive(Debug, Clone, Copy)]
        pub(crate) enum Build {
            /// Baseline instructions.
            Portable(Portable),
            /// The AVX-512 family's arithmetic on baseline instructions.
            Emulated(Emulated),
            $(
                #[doc = concat!("Compiled with `", $features, "` enabled.")]
                #[cfg($cfg)]
                $isa($isa),
            )*
        }

        impl Kernel {
            /// The detection: the build of `self`, holding its token, if this CPU has the
            /// instructions. One line per family.
            #[inline]
            fn native(self) -> Option<Build> {
                match self {
                    Kernel::Portable => Some(Build::Portable(Portable)),
                    $(
                        #[cfg($cfg)]
                        Kernel::$isa => $isa::try_new().map(Build::$isa),
                    )*
                    // The families not compiled for this target.
                    #[allow(unreachable_patterns)]
                    _ => None,
                }
            }

            /// The build that stands in for `self` where the CPU lacks it, with the family's
            /// bits: the AVX-512 family's emulation, the portable build for the others (the
            /// oracle each family is tested against).
            #[inline]
            pub(crate) fn fallback(self) -> Build {
                match self {
                    Kernel::Portable => Build::Portable(Portable),
                    $(Kernel::$isa => Build::$fallback($fallback),)*
                }
            }
        }

        /// Runs one loop in a [`Build`]: the only `match` on a build of the crate, and the one
        /// place that enables each instruction set. The loop is a generic `#[inline(always)]`
        /// function whose first argument is the build's token (`S:` [`Isa`]); the others are
        /// the caller's variables of the names listed, passed on as they are:
        ///
        /// ```text
        /// dispatch!(kernel.build(); fn(x: &[f64], r2: f64) -> f64; loop_fn)
        /// ```
        ///
        /// For each instruction set the macro writes one `#[target_feature]` function with
        /// those arguments, which takes the token (so that only detection can lead to it) and
        /// inlines the loop, so the whole loop is compiled with the instructions enabled. (Not
        /// one generic function per instruction set taking the arguments in a struct: the
        /// slices would lose the no-alias facts that function arguments carry, and with them
        /// the vectorized row loop, 2.3 times slower in the AVX2 build.)
        macro_rules! dispatch {
            (
                $d build:expr;
                fn($d($d arg:ident: $d ty:ty),* $d(,)?) $d(-> $d ret:ty)?;
                $d loop:path $d(,)?
            ) => {{
                $(
                    #[cfg($cfg)]
                    #[target_feature(enable = $features)]
                    #[allow(clippy::too_many_arguments)]
                    fn $module(isa: $crate::pairs::kernel::$isa, $d($d arg: $d ty),*) $d(-> $d ret)? {
                        $d loop(isa, $d($d arg),*)
                    }
                )*
                match $d build {
                    $crate::pairs::kernel::Build::Portable(isa) => $d loop(isa, $d($d arg),*),
                    $crate::pairs::kernel::Build::Emulated(isa) => $d loop(isa, $d($d arg),*),
                    $(
                        // SAFETY: the token exists only where its `try_new` found the
                        // instructions enabled here.
                        #[cfg($cfg)]
                        $crate::pairs::kernel::Build::$isa(isa) => unsafe { $module(isa, $d($d arg),*) },
                    )*
                }
            }};
        }
        pub(crate) use dispatch;
    };
    ($($entries:tt)*) => {
        instruction_sets! { @with ($) $($entries)* }
    };
}
// Imported, so that the list above, written before the macro, resolves it by path.
use instruction_sets;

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

    /// The family whose bits this one gives: [`Kernel::Portable`] for a family that computes
    /// the portable build's bits (its fallback is the portable build), itself for a family
    /// with bits of its own (whose fallback emulates it).
    pub fn bits_of(self) -> Kernel {
        match self.fallback() {
            Build::Portable(_) => Kernel::Portable,
            _ => self,
        }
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
}

/// Why [`Kernel::resolve`] refused a name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KernelError {
    /// No family has this name.
    #[error("not a kernel (auto, {})", Kernel::names())]
    Unknown(String),
    /// This CPU cannot run the family.
    #[error("this CPU does not support it ({})", .0.needs())]
    Unsupported(Kernel),
}

impl Kernel {
    /// The one place that picks a kernel for a front end: `None` or `"auto"` is the fastest
    /// family this CPU runs ([`Kernel::detect`]); any other name is that family, refused
    /// where this CPU lacks it. Front ends prefix the error with their flag or keyword.
    pub fn resolve(name: Option<&str>) -> Result<Kernel, KernelError> {
        let name = match name {
            None | Some("auto") => return Ok(Kernel::detect()),
            Some(name) => name,
        };
        let kernel = Kernel::from_name(name).ok_or_else(|| KernelError::Unknown(name.into()))?;
        if !kernel.is_supported() {
            return Err(KernelError::Unsupported(kernel));
        }
        Ok(kernel)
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
/// detection, or, for [`Portable`] and [`Emulated`], which need nothing, by anyone). The tiles'
/// hand-written passes come with it ([`TileIsa`]; the defaults are the lane code).
pub(crate) trait Isa: TileIsa {}

/// Baseline instructions: the build every CPU runs, and the fallback.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Portable;

impl Isa for Portable {}

impl TileIsa for Portable {}

/// The AVX-512 family's arithmetic without its instructions: the lane code with the estimate
/// `vrsqrt14pd` emulated ([`crate::pairs::rsqrt14::rsqrt14_lane`]) and two Newton steps, the bits of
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
        let names: Vec<&str> = Kernel::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(Kernel::names(), names.join(", "));
        let err = "sse9".parse::<Kernel>().unwrap_err();
        assert_eq!(
            err,
            format!("unknown kernel \"sse9\" ({})", names.join(", "))
        );
        assert_eq!(Kernel::resolve(None), Ok(Kernel::detect()));
        assert_eq!(Kernel::resolve(Some("auto")), Ok(Kernel::detect()));
        assert_eq!(
            Kernel::resolve(Some("sse9")),
            Err(KernelError::Unknown("sse9".into()))
        );
        for &k in Kernel::ALL {
            let want = if k.is_supported() {
                Ok(k)
            } else {
                Err(KernelError::Unsupported(k))
            };
            assert_eq!(Kernel::resolve(Some(k.name())), want);
        }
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

    /// The guide's kernel table (docs/guide/reproducibility.md, between its `generated:
    /// kernels` markers) lists every family of [`Kernel::ALL`], in order, with what it needs
    /// and whose bits it gives.
    #[test]
    fn the_guide_lists_every_kernel() {
        let page = include_str!("../../../../docs/guide/reproducibility.md");
        let start = page
            .find("<!-- generated: kernels -->")
            .expect("the kernel table's marker");
        let table = &page[start..];
        let table = &table[..table.find("<!-- end generated -->").expect("its end")];
        let rows: Vec<String> = table
            .lines()
            .filter(|l| l.starts_with("| `"))
            .map(str::to_string)
            .collect();
        let want: Vec<String> = Kernel::ALL
            .iter()
            .map(|k| {
                format!(
                    "| `{}` | {} | `{}` |",
                    k.name(),
                    k.needs(),
                    k.bits_of().name()
                )
            })
            .collect();
        assert_eq!(rows, want, "docs/guide/reproducibility.md's kernel table");
    }

    /// Which build `isa` is.
    #[inline(always)]
    fn which<S: Isa>(_: S) -> &'static str {
        std::any::type_name::<S>().rsplit("::").next().unwrap()
    }

    #[test]
    fn each_family_runs_its_own_build_or_its_fallback() {
        let run = |k: Kernel| dispatch!(k.build(); fn() -> &'static str; which);
        // A build's name is its variant's (`Avx2(Avx2)` is the build `Avx2`).
        let variant = |b: Build| format!("{b:?}").split('(').next().unwrap().to_string();
        for &k in Kernel::ALL {
            let want = if k.is_supported() {
                format!("{k:?}")
            } else {
                variant(k.fallback())
            };
            assert_eq!(run(k), want, "{k:?}");
        }
        assert_eq!(run(Kernel::Portable), "Portable");
    }

    #[test]
    fn a_family_that_gives_the_portable_bits_gives_them_in_a_run() {
        // Big and long enough that the AVX-512 family's rounding shows (its spread differs in
        // the last digit here), so a family mapped to the wrong bits fails.
        let p = crate::Params {
            n_agents: 100,
            t_end: 20.0,
            radius: 3.0,
            noise: 0.01,
            ..crate::Params::paper_defaults()
        };
        let run = |k: Kernel| {
            crate::run(
                &p,
                &crate::Seeds::common(5, 1),
                crate::RunOptions::new(k),
                &mut |_| {},
            )
            .unwrap()
        };
        let portable = run(Kernel::Portable);
        for &k in Kernel::ALL {
            assert_eq!(k.bits_of().bits_of(), k.bits_of(), "{k:?}");
            if k.bits_of() == Kernel::Portable {
                assert_eq!(run(k), portable, "{k:?}");
            }
        }
    }
}
