//! What a run measures: [`Observables`], and [`OBSERVABLES`], the one table that names them.
//!
//! Every other place that needs an observable's name, type, label or scale (`runs.parquet`
//! and `summary.parquet` columns, `observables.json`, the refinement's criteria and fill, plot
//! labels and scales) reads it from [`OBSERVABLES`], as the parameters are read from
//! [`crate::params::PARAMS`]. Adding an observable is one entry of the list here (which makes
//! its field of [`Observables`], its row and its constant in [`obs`]) and the line in `run.rs`
//! that computes it.

use std::fmt;

use crate::models::{ModelKind, ModelSet};

pub use obs::Obs;

/// The one list of observables: it generates [`Observables`] (a field per entry, after the
/// `extra` fields that are no column), [`Observables::blank`], [`OBSERVABLES`] (a row per
/// entry, in order) and the typed constants of [`obs`]. An entry is
/// `CONSTANT field: Kind { the rest of its ObsDef }`; its kind sets the field's type and how
/// its row reads and writes it.
macro_rules! observable_list {
    (
        $(#[$smeta:meta])*
        extra { $( $(#[$xmeta:meta])* $xname:ident: $xty:ty = $xblank:expr, )* }
        $( $(#[$meta:meta])* $konst:ident $name:ident: $kind:ident { $($row:tt)* }, )*
    ) => {
        $(#[$smeta])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct Observables {
            $( $(#[$xmeta])* pub $xname: $xty, )*
            $( $(#[$meta])* pub $name: kind_type!($kind), )*
        }

        impl Observables {
            /// Observables with every field zero or absent, to be filled from columns.
            pub fn blank() -> Observables {
                Observables {
                    $( $xname: $xblank, )*
                    $( $name: kind_blank!($kind), )*
                }
            }
        }

        /// Every observable column of `runs.parquet`, in order, named as in
        /// `observables.json`; the statistics of `summary.parquet` follow the same order, then
        /// the fractions. Reordering rows reorders existing files' columns; append new
        /// observables at the end.
        pub const OBSERVABLES: &[ObsDef] = &[
            $( ObsDef { name: stringify!($name), field: kind_field!($kind, $name), $($row)* }, )*
        ];

        /// The observables by name, as typed constants: code that needs one names it so,
        /// never by a string (`model.has(obs::THETA_ERR)`, `obs::THETA_ERR.name()`).
        pub mod obs {
            /// An observable, named by its constant here: its row of
            /// [`OBSERVABLES`](super::OBSERVABLES).
            #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
            pub struct Obs(usize);

            impl Obs {
                /// Its row.
                pub fn def(self) -> &'static super::ObsDef {
                    &super::OBSERVABLES[self.0]
                }

                /// Its column name.
                pub fn name(self) -> &'static str {
                    self.def().name
                }
            }

            impl std::fmt::Display for Obs {
                /// Its column name.
                fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                    f.write_str(self.name())
                }
            }

            #[allow(non_camel_case_types, clippy::upper_case_acronyms)]
            enum Index { $( $name, )* }

            $(
                #[doc = concat!("The row of `", stringify!($name), "`.")]
                pub const $konst: Obs = Obs(Index::$name as usize);
            )*
        }
    };
}

/// The field type of an entry's kind.
macro_rules! kind_type {
    (Real) => { f64 };
    (MaybeReal) => { Option<f64> };
    (Count) => { u32 };
    (Steps) => { u64 };
    (Flag) => { bool };
    (MaybeFlag) => { Option<bool> };
}

/// The blank value of an entry's kind.
macro_rules! kind_blank {
    (Real) => {
        0.0
    };
    (MaybeReal) => {
        None
    };
    (Count) => {
        0
    };
    (Steps) => {
        0
    };
    (Flag) => {
        false
    };
    (MaybeFlag) => {
        None
    };
}

/// How an entry's row reads and writes its field: a value that cannot be absent is read as
/// `Some` and written from `None` as NaN or false.
macro_rules! kind_field {
    (Real, $f:ident) => {
        ObsField::F64(|o| Some(o.$f), |o, v| o.$f = v.unwrap_or(f64::NAN))
    };
    (MaybeReal, $f:ident) => {
        ObsField::F64(|o| o.$f, |o, v| o.$f = v)
    };
    (Count, $f:ident) => {
        ObsField::U32(|o| o.$f, |o, v| o.$f = v)
    };
    (Steps, $f:ident) => {
        ObsField::U64(|o| o.$f, |o, v| o.$f = v)
    };
    (Flag, $f:ident) => {
        ObsField::Bool(|o| Some(o.$f), |o, v| o.$f = v.unwrap_or(false))
    };
    (MaybeFlag, $f:ident) => {
        ObsField::Bool(|o| o.$f, |o, v| o.$f = v)
    };
}

/// How an observable is read from and written to [`Observables`], and so its type. A value
/// the field cannot be absent from is read as `Some` and written from `None` as NaN or false.
#[derive(Clone, Copy)]
pub enum ObsField {
    /// A real number.
    F64(
        fn(&Observables) -> Option<f64>,
        fn(&mut Observables, Option<f64>),
    ),
    /// A count of 32 bits.
    U32(fn(&Observables) -> u32, fn(&mut Observables, u32)),
    /// A count of 64 bits (the step count, the same for every realization of a point).
    U64(fn(&Observables) -> u64, fn(&mut Observables, u64)),
    /// A flag.
    Bool(
        fn(&Observables) -> Option<bool>,
        fn(&mut Observables, Option<bool>),
    ),
}

impl ObsField {
    /// Whether `summary.parquet` has its statistics (`_mean`, `_std`, `_sem`, `_min`,
    /// `_max`): the reals and the 32-bit counts. A flag is summarised by its fraction, if its
    /// row names one; the step count is fixed by the parameters.
    pub fn has_stats(self) -> bool {
        matches!(self, ObsField::F64(..) | ObsField::U32(..))
    }

    /// The value in `o` as a real, for a field with statistics.
    pub fn real(self, o: &Observables) -> Option<f64> {
        match self {
            ObsField::F64(get, _) => get(o),
            ObsField::U32(get, _) => Some(get(o) as f64),
            ObsField::U64(get, _) => Some(get(o) as f64),
            ObsField::Bool(..) => None,
        }
    }
}

/// How figures scale an observable's axis or colour bar by default.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Display {
    /// Linear.
    Linear,
    /// Logarithmic (the values span decades).
    Log,
    /// Logarithmic on heatmaps, whose colour scale must resolve small values next to large
    /// ones, linear on line plots.
    LogOnHeatmaps,
}

/// The space in which the refinement interpolates (fills) an observable's means and compares
/// its tolerances.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Space {
    /// The values themselves.
    Linear,
    /// Their logarithms (the values are positive and span decades).
    Log,
}

/// The `summary.parquet` column of a flag: the share of the successful realizations (among
/// those that define the flag) where it holds.
#[derive(Debug, Clone, Copy)]
pub struct Fraction {
    /// The column's name; `<name>_fraction` for a new flag (the first release's two are
    /// `sync_fraction` and `stable_fraction`).
    pub column: &'static str,
    /// A human label for plot axes.
    pub label: &'static str,
    /// A short symbol for legends and titles.
    pub symbol: &'static str,
}

/// How `observables.json` writes an observable of a run whose model does not have it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Absent {
    /// As null (the heading observables, written so by every release).
    Null,
    /// Left out (the aggregation model's disc observables, as every release has left them out
    /// of a flocking run's record).
    Omitted,
}

/// One observable: everything the rest of the project needs to store, read back, summarise,
/// refine on, label and scale it.
#[derive(Clone, Copy)]
pub struct ObsDef {
    /// The name of its `runs.parquet` column and `observables.json` key, and the stem of its
    /// `summary.parquet` columns. Never rename one: existing folders are read by name.
    pub name: &'static str,
    /// The field of [`Observables`] it reads and writes, and so its type.
    pub field: ObsField,
    /// A human label for plot axes, e.g. "synchronization error θ_err".
    pub label: &'static str,
    /// The paper's symbol, for legends and titles, e.g. "θ_err".
    pub symbol: &'static str,
    /// Its unit; the model is dimensionless.
    pub unit: Option<&'static str>,
    /// The models that have it; for the others its value is absent (null in Parquet).
    pub models: ModelSet,
    /// How `observables.json` writes it for a model that does not have it.
    pub absent: Absent,
    /// The default scale of its figures.
    pub display: Display,
    /// Where the refinement interpolates it.
    pub fill: Space,
    /// For a flag: its fraction in `summary.parquet`, if it has one.
    pub fraction: Option<Fraction>,
    /// A value its figures mark (θ_T on the θ_err figures), if any.
    pub threshold: Option<f64>,
    /// Other spellings a user may type for it in plot options (compared in lower case).
    pub aliases: &'static [&'static str],
}

impl fmt::Debug for ObsDef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ObsDef")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

impl ObsDef {
    /// The label with its unit, for an axis.
    pub fn axis_label(&self) -> String {
        match self.unit {
            Some(unit) => format!("{} ({unit})", self.label),
            None => self.label.to_string(),
        }
    }
}

impl ModelKind {
    /// The observables this model has, in [`OBSERVABLES`] order.
    pub fn observables(self) -> impl Iterator<Item = &'static ObsDef> {
        OBSERVABLES.iter().filter(move |o| o.models.contains(self))
    }

    /// The observables `flocksweep plot` draws for this model when none is asked for, in
    /// order.
    pub fn default_plots(self) -> &'static [Obs] {
        match self {
            ModelKind::Flocking => &[obs::THETA_ERR, obs::CLUSTERS],
            ModelKind::Aggregation => &[obs::RADIUS, obs::MEAN_NN_DISTANCE],
        }
    }

    /// Whether this model has the observable `obs`.
    pub fn has(self, obs: Obs) -> bool {
        obs.def().models.contains(self)
    }
}

/// θ_T: a run is synchronized when θ_err < θ_T (docs/MODEL.md §3).
pub const SYNC_THRESHOLD: f64 = 1e-5;

/// The models with headings (the flocking family), which the heading observables exist for.
const HEADINGS: ModelSet = ModelSet::WITH_HEADINGS;

/// The row defaults of a real observable of every model, drawn linearly: rows spell out the
/// rest.
const REAL: ObsDef = ObsDef {
    name: "",
    field: ObsField::F64(|_| None, |_, _| {}),
    label: "",
    symbol: "",
    unit: None,
    models: ModelSet::ALL,
    absent: Absent::Null,
    display: Display::Linear,
    fill: Space::Linear,
    fraction: None,
    threshold: None,
    aliases: &[],
};

/// The rows of the first release, which every folder's files hold. A row added after them
/// may be missing from an older folder's parts, which then read back without it (absent), so
/// such a row's field must be an `Option`.
pub const FIRST_RELEASE: usize = 14;

observable_list! {
    /// The observables of docs/MODEL.md §3 for one run.
    ///
    /// Heading observables are `None` for the aggregation model, which has no headings; `radius`
    /// and `mean_nn_distance` are `Some` only for it ([`ObsDef::models`] says which model has
    /// which).
    extra {
        /// Samples in the averaging window (a count of the window, not a result: no column).
        samples: u64 = 0,
    }
    /// Steps S = t_end / dt.
    STEPS steps: Steps {
        label: "steps",
        symbol: "S",
        ..REAL
    },
    /// λ2(G0).
    LAMBDA2_G0 lambda2_g0: Real {
        label: "algebraic connectivity λ₂(G₀)",
        symbol: "λ₂(G₀)",
        aliases: &["lambda2", "λ2", "lambda_2", "λ₂"],
        ..REAL
    },
    /// Components of G0.
    CLUSTERS_G0 clusters_g0: Count {
        label: "clusters of G₀, C(G₀)",
        symbol: "C(G₀)",
        ..REAL
    },
    /// C: components of G(t_end).
    CLUSTERS clusters: Count {
        label: "mean number of clusters Cₐ",
        symbol: "Cₐ",
        // A heatmap's colour scale must resolve 1 to 10 next to the 100 of isolated agents
        // (the range the paper's "C_a ≈ 4" is about).
        display: Display::LogOnHeatmaps,
        aliases: &["c_a", "ca", "c"],
        ..REAL
    },
    /// θ_err with the circular distance, averaged over the window.
    THETA_ERR theta_err: MaybeReal {
        label: "synchronization error θ_err",
        symbol: "θ_err",
        models: HEADINGS,
        // It spans 10⁻¹⁵ to 1.
        display: Display::Log,
        fill: Space::Log,
        threshold: Some(SYNC_THRESHOLD),
        aliases: &["theta", "θ_err"],
        ..REAL
    },
    /// θ_err with the literal (unwrapped) difference.
    THETA_ERR_RAW theta_err_raw: MaybeReal {
        label: "θ_err, unwrapped angles",
        symbol: "θ_err (unwrapped)",
        models: HEADINGS,
        display: Display::Log,
        fill: Space::Log,
        threshold: Some(SYNC_THRESHOLD),
        ..REAL
    },
    /// θ_err < θ_T.
    SYNCHRONIZED synchronized: MaybeFlag {
        label: "synchronized (θ_err < θ_T)",
        symbol: "θ_err < θ_T",
        models: HEADINGS,
        fraction: Some(Fraction {
            column: "sync_fraction",
            label: "fraction synchronized (θ_err < θ_T)",
            symbol: "P(θ_err < θ_T)",
        }),
        ..REAL
    },
    /// The cluster partition was the same at every sample of the window.
    CLUSTERS_STABLE clusters_stable: Flag {
        label: "stable clusters",
        symbol: "stable clusters",
        fraction: Some(Fraction {
            column: "stable_fraction",
            label: "fraction with stable clusters",
            symbol: "P(stable clusters)",
        }),
        ..REAL
    },
    /// Spread 𝒟 at t_end.
    SPREAD spread: Real {
        label: "spread D (largest centroid distance)",
        // The paper's script 𝒟, which DejaVu Sans lacks, so a plain D.
        symbol: "spread D",
        ..REAL
    },
    /// Polarization averaged over the window.
    POLARIZATION polarization: MaybeReal {
        label: "polarization |⟨exp(iθ)⟩|",
        symbol: "polarization",
        models: HEADINGS,
        ..REAL
    },
    /// Size of the largest cluster at t_end.
    LARGEST_CLUSTER largest_cluster: Count {
        label: "size of the largest cluster",
        symbol: "largest cluster",
        ..REAL
    },
    /// Smallest distance of a pair closer than r over every state of the run.
    MIN_DISTANCE min_distance: MaybeReal {
        label: "smallest distance |d_ij| < r",
        symbol: "min. distance",
        ..REAL
    },
    /// Aggregation: largest distance from the centroid at t_end.
    RADIUS radius: MaybeReal {
        label: "disc radius R",
        symbol: "disc radius R",
        models: ModelSet::of(&[ModelKind::Aggregation]),
        absent: Absent::Omitted,
        ..REAL
    },
    /// Aggregation: mean nearest-neighbour distance at t_end.
    MEAN_NN_DISTANCE mean_nn_distance: MaybeReal {
        label: "mean nearest-neighbour distance",
        symbol: "mean NN distance",
        models: ModelSet::of(&[ModelKind::Aggregation]),
        absent: Absent::Omitted,
        ..REAL
    },
    /// The circular variance of the clusters' mean headings at t_end: 1 − |⟨e^{iφ_c}⟩_c|
    /// over the clusters c, each φ_c the direction of Σ_{i∈c} e^{iθ_i}; 0 when one cluster
    /// holds every agent or all clusters head the same way, 1 when their headings cancel.
    CLUSTER_HEADING_SPREAD cluster_heading_spread: MaybeReal {
        label: "spread of the clusters' headings",
        symbol: "cluster heading spread",
        models: HEADINGS,
        ..REAL
    },
    /// θ_err's trend over the averaging window: its last sample over its first (1: flat;
    /// below 1: still falling at t_end; 1 when both are 0, absent when only the first is).
    THETA_ERR_TREND theta_err_trend: MaybeReal {
        label: "θ_err trend (last / first in the window)",
        symbol: "θ_err trend",
        models: HEADINGS,
        display: Display::Log,
        fill: Space::Log,
        ..REAL
    },

}

/// The row of the observable called `name`, if there is one.
pub fn observable(name: &str) -> Option<&'static ObsDef> {
    OBSERVABLES.iter().find(|o| o.name == name)
}

/// The observables with statistics in `summary.parquet` ([`ObsField::has_stats`]), in order.
pub fn with_stats() -> impl Iterator<Item = &'static ObsDef> {
    OBSERVABLES.iter().filter(|o| o.field.has_stats())
}

/// The flags with a fraction in `summary.parquet`, in order, with their fractions.
pub fn fractions() -> impl Iterator<Item = (&'static ObsDef, &'static Fraction)> {
    OBSERVABLES
        .iter()
        .filter_map(|o| o.fraction.as_ref().map(|f| (o, f)))
}

/// The row whose fraction column is `column`, if one is.
pub fn fraction_of(column: &str) -> Option<(&'static ObsDef, &'static Fraction)> {
    fractions().find(|(_, f)| f.column == column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    // Moved from the sweep crate's record.rs (`every_observable_column_reads_back_what_it_wrote`).
    fn every_row_reads_back_what_it_wrote_and_names_a_field_of_its_own() {
        let mut seen = std::collections::HashSet::new();
        for (i, def) in OBSERVABLES.iter().enumerate() {
            assert!(seen.insert(def.name), "{} twice", def.name);
            assert!(
                !def.label.is_empty() && !def.symbol.is_empty(),
                "{}",
                def.name
            );
            let mut o = Observables::blank();
            match def.field {
                ObsField::F64(get, set) => {
                    set(&mut o, Some(1.25));
                    assert_eq!(get(&o), Some(1.25), "{}", def.name);
                }
                ObsField::U32(get, set) => {
                    set(&mut o, 7);
                    assert_eq!(get(&o), 7, "{}", def.name);
                }
                ObsField::U64(get, set) => {
                    set(&mut o, 1 << 40);
                    assert_eq!(get(&o), 1 << 40, "{}", def.name);
                }
                ObsField::Bool(get, set) => {
                    set(&mut o, Some(true));
                    assert_eq!(get(&o), Some(true), "{}", def.name);
                }
            }
            assert_ne!(o, Observables::blank(), "{} sets nothing", def.name);
            // A fraction is a flag's.
            assert!(
                def.fraction.is_none() || matches!(def.field, ObsField::Bool(..)),
                "{}",
                def.name
            );
            if i >= FIRST_RELEASE {
                // An older folder's parts lack the column: the field must be able to be absent.
                let blank = Observables::blank();
                let absent = match def.field {
                    ObsField::F64(get, _) => get(&blank).is_none(),
                    ObsField::Bool(get, _) => get(&blank).is_none(),
                    ObsField::U32(..) | ObsField::U64(..) => false,
                };
                assert!(
                    absent,
                    "{} is added after the first release: make it an Option",
                    def.name
                );
            }
            assert_eq!(observable(def.name).map(|d| d.name), Some(def.name));
        }
        assert!(observable("bogus").is_none());
        // Every field but `samples` (a count of the window, not a result) has a column: the
        // fields counted in the Debug text, which names each once.
        let fields = format!("{:?}", Observables::blank()).matches(": ").count();
        assert_eq!(OBSERVABLES.len(), fields - 1);
        assert!(OBSERVABLES.len() >= FIRST_RELEASE);
    }

    #[test]
    fn the_derived_lists_are_the_hand_kept_ones_they_replace() {
        let names = |it: &mut dyn Iterator<Item = &'static str>| it.collect::<Vec<_>>();
        // The first release's rows: a row added later comes after them.
        let first = &OBSERVABLES[..FIRST_RELEASE];
        // record.rs's OBSERVABLE_COLUMNS, in its order.
        assert_eq!(
            names(&mut first.iter().map(|o| o.name)),
            [
                "steps",
                "lambda2_g0",
                "clusters_g0",
                "clusters",
                "theta_err",
                "theta_err_raw",
                "synchronized",
                "clusters_stable",
                "spread",
                "polarization",
                "largest_cluster",
                "min_distance",
                "radius",
                "mean_nn_distance"
            ]
        );
        // refine's FRACTION_COLUMNS and LOG_INTERPOLATED.
        assert_eq!(
            names(
                &mut first
                    .iter()
                    .filter_map(|o| o.fraction.as_ref().map(|f| f.column))
            ),
            ["sync_fraction", "stable_fraction"]
        );
        assert_eq!(
            names(
                &mut first
                    .iter()
                    .filter(|o| o.fill == Space::Log)
                    .map(|o| o.name)
            ),
            ["theta_err", "theta_err_raw"]
        );
        // figures.rs's use_log: θ_err always (`starts_with("theta_err")`), C_a on heatmaps.
        for o in first {
            let log = o.name.starts_with("theta_err");
            assert_eq!(o.display == Display::Log, log, "{}", o.name);
            assert_eq!(
                o.display == Display::LogOnHeatmaps,
                o.name == "clusters",
                "{}",
                o.name
            );
            assert_eq!(o.threshold.is_some(), log, "{}", o.name);
        }
        // run.rs's `flocking` flag: the heading observables for flocking, the disc for the rest.
        let (flocking, aggregation) = (ModelKind::Flocking, ModelKind::Aggregation);
        let only = |m: ModelKind, not: ModelKind| -> Vec<&str> {
            first
                .iter()
                .filter(|o| o.models.contains(m) && !o.models.contains(not))
                .map(|o| o.name)
                .collect()
        };
        assert_eq!(
            only(flocking, aggregation),
            ["theta_err", "theta_err_raw", "synchronized", "polarization"]
        );
        assert_eq!(only(aggregation, flocking), ["radius", "mean_nn_distance"]);
        assert!(
            ModelKind::Flocking.has(obs::THETA_ERR) && !ModelKind::Aggregation.has(obs::THETA_ERR)
        );
        // frontend.rs: only the disc observables are left out of observables.json.
        assert_eq!(
            names(
                &mut first
                    .iter()
                    .filter(|o| o.absent == Absent::Omitted)
                    .map(|o| o.name)
            ),
            ["radius", "mean_nn_distance"]
        );
    }
}
