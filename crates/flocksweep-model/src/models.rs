//! The models, and [`MODELS`], the one table that names them: what the rest of the project
//! needs to name and describe a model outside its equations of motion (`step.rs`,
//! `state.rs`). Which parameters act on a model and which observables it has are the sets in
//! the rows of [`PARAMS`](crate::PARAMS) and of [`OBSERVABLES`](crate::OBSERVABLES).

/// Which equations of motion a run integrates: one row of [`MODELS`] each, in its order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ModelKind {
    /// The flocking–swarming model, paper eqs. 12–13 (docs/MODEL.md §1).
    Flocking = 0,
    /// The all-to-all aggregation model, paper eq. 2 (docs/MODEL.md §2).
    Aggregation = 1,
}

/// One model: everything outside its equations of motion (`step.rs`, `state.rs`) that the
/// rest of the project needs to name and describe it. Which parameters act on it and which
/// observables it has are the sets in the rows of [`PARAMS`](crate::PARAMS) and of
/// [`crate::obs_table::OBSERVABLES`]; `ModelKind::params` and
/// [`ModelKind::observables`] read them.
#[derive(Debug, Clone, Copy)]
pub struct ModelDef {
    /// The variant the row describes; `MODELS[i].kind as usize == i`.
    pub kind: ModelKind,
    /// The name on the command line, in specs, in `observables.json` and in Parquet's `model`
    /// column. Never rename one: job keys hash it.
    pub name: &'static str,
    /// One line saying which equations it integrates, for help texts.
    pub summary: &'static str,
    /// Whether its agents carry a heading θ (and so move at speed v and have the heading
    /// observables); the rows of every such model share [`ModelSet::WITH_HEADINGS`].
    pub headings: bool,
}

/// Every model, in the order they are listed to users.
pub const MODELS: [ModelDef; 2] = [
    ModelDef {
        kind: ModelKind::Flocking,
        name: "flocking",
        summary: "Flocking–swarming, paper eqs. 12–13",
        headings: true,
    },
    ModelDef {
        kind: ModelKind::Aggregation,
        name: "aggregation",
        summary: "All-to-all aggregation, paper eq. 2",
        headings: false,
    },
];

impl ModelKind {
    /// Every model kind, in the order of [`MODELS`].
    pub const ALL: [ModelKind; MODELS.len()] = {
        let mut all = [ModelKind::Flocking; MODELS.len()];
        let mut i = 0;
        while i < MODELS.len() {
            all[i] = MODELS[i].kind;
            i += 1;
        }
        all
    };

    /// Its row of [`MODELS`].
    pub const fn def(self) -> &'static ModelDef {
        &MODELS[self as usize]
    }

    /// The name used on the command line, in specs and in output files.
    pub fn name(self) -> &'static str {
        self.def().name
    }

    /// Parses the name written by [`ModelKind::name`].
    pub fn from_name(name: &str) -> Option<ModelKind> {
        MODELS.iter().find(|m| m.name == name).map(|m| m.kind)
    }

    /// One line saying which equations the kind integrates, for help texts.
    pub fn summary(self) -> &'static str {
        self.def().summary
    }
}

/// A set of models, for the rows of [`PARAMS`](crate::PARAMS) and of the observable table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelSet(u32);

impl ModelSet {
    /// Every model.
    pub const ALL: ModelSet = ModelSet::of(&ModelKind::ALL);

    /// Every model whose agents carry a heading ([`ModelDef::headings`]): what the flocking
    /// parameters act on and the heading observables exist for.
    pub const WITH_HEADINGS: ModelSet = {
        let mut bits = 0;
        let mut i = 0;
        while i < MODELS.len() {
            if MODELS[i].headings {
                bits |= 1 << i;
            }
            i += 1;
        }
        ModelSet(bits)
    };

    /// The set of `models`.
    pub const fn of(models: &[ModelKind]) -> ModelSet {
        let mut bits = 0;
        let mut i = 0;
        while i < models.len() {
            bits |= 1 << models[i] as u32;
            i += 1;
        }
        ModelSet(bits)
    }

    /// Whether `model` is in the set.
    pub const fn contains(self, model: ModelKind) -> bool {
        self.0 & (1 << model as u32) != 0
    }

    /// The models of the set, in [`MODELS`] order.
    pub fn iter(self) -> impl Iterator<Item = ModelKind> {
        ModelKind::ALL
            .into_iter()
            .filter(move |&m| self.contains(m))
    }
}
