//! Model parameters (docs/MODEL.md §1 and §2), their validation, and [`PARAMS`], the one table that
//! names them.
//!
//! Every other place that needs a parameter's name, type, default or label (sweep specs, job
//! keys, Parquet columns, `flocksweep run`'s flags, plot labels) reads it from [`PARAMS`], so
//! adding a parameter is one row there, a field of [`Params`] and its check in the row's
//! [`Domain`].

use std::fmt;

use thiserror::Error;

use crate::models::{ModelKind, ModelSet};

/// How the rotational noise enters one Euler step (docs/MODEL.md §1.3). The paper writes the
/// noise as white noise of strength D and does not show its discretization; the schemes other
/// than the default are readings of the paper tested in docs/REPRODUCTION.md, not corrections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NoiseScheme {
    /// Euler–Maruyama: a Gaussian increment of standard deviation √(2 D dt) per step (the
    /// default, and the scheme of every release before the parameter existed).
    EulerMaruyama,
    /// Noise of standard deviation D integrated like a drift: D·dt·ξ per step.
    DriftD,
    /// The white noise's √(2D) integrated like a drift: √(2D)·dt·ξ per step.
    DriftSqrt2D,
}

impl NoiseScheme {
    /// Every scheme, the default first.
    pub const ALL: [NoiseScheme; 3] = [
        NoiseScheme::EulerMaruyama,
        NoiseScheme::DriftD,
        NoiseScheme::DriftSqrt2D,
    ];

    /// The names of [`NoiseScheme::ALL`], as specs, flags and output files write them.
    pub const NAMES: [&'static str; 3] = ["euler-maruyama", "drift-d", "drift-sqrt2d"];

    /// The name used in specs, on the command line and in output files.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The scheme called `name`.
    pub fn from_name(name: &str) -> Option<NoiseScheme> {
        Self::NAMES
            .iter()
            .position(|&n| n == name)
            .map(|i| Self::ALL[i])
    }

    /// The standard deviation s of one step's heading increment s·ξ for noise strength D and
    /// step dt. The default's expression is the one every release has evaluated, so its bits
    /// are unchanged.
    pub fn increment_sd(self, noise: f64, dt: f64) -> f64 {
        match self {
            NoiseScheme::EulerMaruyama => (2.0 * noise * dt).sqrt(),
            NoiseScheme::DriftD => noise * dt,
            NoiseScheme::DriftSqrt2D => (2.0 * noise).sqrt() * dt,
        }
    }

    /// The diffusion coefficient the scheme amounts to, D_eff = s²/(2 dt): a random walk of
    /// these increments has Var Δθ = 2 D_eff t. D for Euler–Maruyama, D²·dt/2 for `drift-d`,
    /// D·dt for `drift-sqrt2d`.
    pub fn effective_diffusion(self, noise: f64, dt: f64) -> f64 {
        match self {
            NoiseScheme::EulerMaruyama => noise,
            NoiseScheme::DriftD => noise * noise * dt / 2.0,
            NoiseScheme::DriftSqrt2D => noise * dt,
        }
    }

    /// The Ornstein–Uhlenbeck estimate of θ_err for a synchronized flock on a complete graph
    /// (docs/MODEL.md §1.3 and §6): each heading deviates from the mean by an OU process of
    /// variance D_eff/K, θ_err is the mean |θ_j − θ_ref| of two such, over N agents of which
    /// the reference contributes 0:
    ///
    /// θ_err ≈ (2/√π)·√(D_eff/K)·(N − 1)/N, with D_eff = [`NoiseScheme::effective_diffusion`].
    ///
    /// `None` where the estimate has no value: K ≤ 0 (no restoring force) or no agents.
    pub fn ou_theta_err(self, noise: f64, dt: f64, coupling: f64, n_agents: usize) -> Option<f64> {
        if coupling <= 0.0 || n_agents == 0 {
            return None;
        }
        let n = n_agents as f64;
        let d_eff = self.effective_diffusion(noise, dt);
        Some(std::f64::consts::FRAC_2_SQRT_PI * (d_eff / coupling).sqrt() * (n - 1.0) / n)
    }
}

/// Parameters of one run. Fields are public; call [`Params::validate`] once after building one.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Which model is integrated.
    pub model: ModelKind,
    /// Number of agents N.
    pub n_agents: usize,
    /// Side L of the initial square [0, L)² (flocking only; aggregation starts in [−1, 1)²).
    pub box_side: f64,
    /// Speed v of every agent.
    pub speed: f64,
    /// Sensing radius r; j is a neighbour of i iff |x_j − x_i| < r (strict).
    pub radius: f64,
    /// Directional coupling K.
    pub coupling: f64,
    /// Rotational noise strength D (D_θ): ⟨η_i(t) η_j(t')⟩ = 2 D δ_ij δ(t − t').
    pub noise: f64,
    /// Euler step dt.
    pub dt: f64,
    /// Final time; the run takes t_end / dt steps, which must be a whole number.
    pub t_end: f64,
    /// Sampling stride e (in steps) of the time averages over the averaging window.
    pub sample_every: u64,
    /// Attraction strength A of the aggregation model.
    pub attraction: f64,
    /// Repulsion strength B of the aggregation model.
    pub repulsion: f64,
    /// How the noise enters a step (flocking only).
    pub noise_scheme: NoiseScheme,
    /// The averaged fraction of the run: time averages are taken over the last `window`·t_end.
    pub window: f64,
}

/// A parameter outside its domain. `field` is the name used on the command line and in specs.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamsError {
    /// The value is outside the allowed range.
    #[error("{field} = {value} is invalid: {requirement}")]
    OutOfRange {
        /// Parameter name (CLI and spec spelling).
        field: &'static str,
        /// The offending value, as written.
        value: String,
        /// What the value must satisfy.
        requirement: &'static str,
    },
    /// t_end is not a whole number of steps.
    #[error(
        "t_end = {t_end} is not a whole number of steps of dt = {dt}: choose t_end as a multiple of dt"
    )]
    NotWholeSteps {
        /// Final time.
        t_end: f64,
        /// Step size.
        dt: f64,
    },
}

impl ParamsError {
    /// The parameter at fault, named as in [`PARAMS`]; a step count that is not whole blames
    /// t_end, the value a user picks to be a multiple of dt.
    pub fn field(&self) -> &'static str {
        match self {
            ParamsError::OutOfRange { field, .. } => field,
            ParamsError::NotWholeSteps { .. } => T_END.name,
        }
    }
}

impl Params {
    /// The paper's defaults (§II–III: N = 100, L = 10, v = 0.1, dt = 0.01, D = 0), with
    /// r = 2, K = 1 and t_end = 500 (the paper's usual run length), A = B = 1, e = 10, the
    /// Euler–Maruyama noise and the window of the last 5 % (the paper's Fig. 4 caption).
    pub fn paper_defaults() -> Params {
        Params {
            model: ModelKind::Flocking,
            n_agents: 100,
            box_side: 10.0,
            speed: 0.1,
            radius: 2.0,
            coupling: 1.0,
            noise: 0.0,
            dt: 0.01,
            t_end: 500.0,
            sample_every: 10,
            attraction: 1.0,
            repulsion: 1.0,
            noise_scheme: NoiseScheme::EulerMaruyama,
            window: DEFAULT_WINDOW,
        }
    }

    /// Whether `self` and `other` integrate the same trajectory from the same seeds: every
    /// parameter equal but those that only read it ([`ParamDef::reading`]: t_end, window,
    /// sample_every).
    pub fn same_trajectory(&self, other: &Params) -> bool {
        PARAMS
            .iter()
            .filter(|def| !def.reading)
            .all(|def| def.get(self) == def.get(other))
    }

    /// The number of Euler steps S = t_end / dt. Only meaningful after [`Params::validate`].
    pub fn steps(&self) -> u64 {
        (self.t_end / self.dt).round() as u64
    }

    /// Checks every field against its row's [`Domain`] in [`PARAMS`], then that t_end is a
    /// whole number of steps.
    pub fn validate(&self) -> Result<(), ParamsError> {
        // The first failing check is the one reported, so the domains are visited in a fixed
        // order (counts, then reals from the strictest requirement down), each in table order.
        const ORDER: [Domain; 6] = [
            Domain::Agents,
            Domain::Positive,
            Domain::NonNegative,
            Domain::Finite,
            Domain::AtLeastOne,
            Domain::Fraction,
        ];
        for domain in ORDER {
            for def in PARAMS.iter().filter(|d| d.domain == domain) {
                def.check(self)?;
            }
        }
        let steps = (self.t_end / self.dt).round();
        if !(1.0..=1e15).contains(&steps)
            || (steps * self.dt - self.t_end).abs() > 1e-9 * self.t_end
        {
            return Err(ParamsError::NotWholeSteps {
                t_end: self.t_end,
                dt: self.dt,
            });
        }
        Ok(())
    }
}

/// One value of a parameter, of the type its [`ParamField`] holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamValue {
    /// A model kind.
    Model(ModelKind),
    /// A whole number (agents, a stride in steps).
    Count(u64),
    /// A real number.
    Real(f64),
    /// One of the names a [`ParamField::Choice`] parameter lists.
    Choice(&'static str),
}

impl fmt::Display for ParamValue {
    /// The value as messages and specs spell it: the model's name, the count, or the shortest
    /// decimal that reads back as the same f64.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Model(m) => f.write_str(m.name()),
            ParamValue::Count(n) => write!(f, "{n}"),
            ParamValue::Real(x) => write!(f, "{x}"),
            ParamValue::Choice(name) => f.write_str(name),
        }
    }
}

/// How a parameter is read from and written to [`Params`], and so its type.
///
/// Counts are read and written as u64 whatever the field's width, so that a value too large
/// for the field reaches [`Params::validate`] and is refused there with its name, not cut.
#[derive(Clone, Copy)]
pub enum ParamField {
    /// The model kind.
    Model(fn(&Params) -> ModelKind, fn(&mut Params, ModelKind)),
    /// A whole number that [`Params::validate`] keeps within 32 bits.
    U32(fn(&Params) -> u64, fn(&mut Params, u64)),
    /// A whole number of 64 bits.
    U64(fn(&Params) -> u64, fn(&mut Params, u64)),
    /// A real number.
    F64(fn(&Params) -> f64, fn(&mut Params, f64)),
    /// One of a fixed list of names (written as text), read and written by index in the list.
    Choice(
        &'static [&'static str],
        fn(&Params) -> usize,
        fn(&mut Params, usize),
    ),
}

/// The values a parameter may take; [`Params::validate`] checks each row's domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Domain {
    /// Every value of the type (the model kind).
    Any,
    /// A number of agents: at least 2, since the observables compare pairs.
    Agents,
    /// A whole number >= 1.
    AtLeastOne,
    /// A finite real > 0.
    Positive,
    /// A finite real >= 0.
    NonNegative,
    /// A finite real.
    Finite,
    /// A fraction: a real > 0 and <= 1.
    Fraction,
}

impl Domain {
    /// What a count must be, as every front end says it for a value that is no whole number
    /// (10.5, -1, "50") and for one out of the domain (n = 0) alike.
    pub fn count_requirement(self) -> &'static str {
        match self {
            Domain::Agents | Domain::AtLeastOne => self.requirement(),
            _ => "must be a whole number >= 0",
        }
    }

    /// What a value of the domain must satisfy, as error messages say it.
    pub fn requirement(self) -> &'static str {
        match self {
            Domain::Any => "any value",
            Domain::Agents => "must be a whole number >= 2 (the observables compare agents)",
            Domain::AtLeastOne => "must be a whole number >= 1",
            Domain::Positive => "must be finite and > 0",
            Domain::NonNegative => "must be finite and >= 0",
            Domain::Finite => "must be finite",
            Domain::Fraction => "must be > 0 and <= 1",
        }
    }
}

/// One parameter: everything the rest of the project needs to name, read, write, check and
/// describe it.
#[derive(Clone, Copy)]
pub struct ParamDef {
    /// The name in specs, on the command line (`_` written `-`), in Parquet columns, in
    /// `observables.json` and in job keys. Never rename one: job keys hash it.
    pub name: &'static str,
    /// The field of [`Params`] it reads and writes, and so its type.
    pub field: ParamField,
    /// The values it may take.
    pub domain: Domain,
    /// The models whose motion it enters (their equations of motion or initial condition).
    pub acts_on: ModelSet,
    /// A human label for plot axes, e.g. "coupling K".
    pub label: &'static str,
    /// The paper's symbol, for legends and titles, e.g. "K".
    pub symbol: &'static str,
    /// Its unit; the model is dimensionless, so only strides in steps have one.
    pub unit: Option<&'static str>,
    /// One line of help, for `flocksweep run --help`.
    pub help: &'static str,
    /// Other spellings a user may type for it in plot options (compared in lower case).
    pub aliases: &'static [&'static str],
    /// Whether the job key's text holds it always or only away from its default.
    pub in_key: InKey,
    /// Whether it only says how a trajectory is read (how long, which window, which samples),
    /// not the trajectory: runs that differ only in such parameters, with the same seeds,
    /// integrate the same steps, so one integration serves them all ([`crate::run_readings`]).
    pub reading: bool,
}

/// How a parameter enters the canonical text that job keys hash.
///
/// The twelve parameters of the first release are always in it. A parameter added later is
/// left out while it holds its default: a run that does not set it is the run an older
/// release made, so every existing folder's job keys stay valid and it resumes; a run that
/// sets it gets a new key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InKey {
    /// Always written.
    Always,
    /// Written only when the value differs from [`ParamDef::default_value`].
    UnlessDefault,
}

impl fmt::Debug for ParamDef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ParamDef")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

impl ParamDef {
    /// The value of this parameter in `p`.
    pub fn get(&self, p: &Params) -> ParamValue {
        match self.field {
            ParamField::Model(get, _) => ParamValue::Model(get(p)),
            ParamField::U32(get, _) | ParamField::U64(get, _) => ParamValue::Count(get(p)),
            ParamField::F64(get, _) => ParamValue::Real(get(p)),
            ParamField::Choice(names, get, _) => ParamValue::Choice(names[get(p)]),
        }
    }

    /// Sets this parameter of `p` to `value`.
    ///
    /// # Panics
    /// If `value` is not of the parameter's type: values come from [`ParamDef::get`] or from a
    /// parser that checked the type against [`ParamDef::field`], so a mismatch is a bug.
    pub fn set(&self, p: &mut Params, value: ParamValue) {
        match (self.field, value) {
            (ParamField::Model(_, set), ParamValue::Model(m)) => set(p, m),
            (ParamField::U32(_, set) | ParamField::U64(_, set), ParamValue::Count(n)) => set(p, n),
            (ParamField::F64(_, set), ParamValue::Real(x)) => set(p, x),
            (ParamField::Choice(names, _, set), ParamValue::Choice(name))
                if names.contains(&name) =>
            {
                set(p, names.iter().position(|&n| n == name).expect("listed"))
            }
            (_, value) => panic!("parameter {} cannot hold {value:?}", self.name),
        }
    }

    /// The default, read from [`Params::paper_defaults`].
    pub fn default_value(&self) -> ParamValue {
        self.get(&Params::paper_defaults())
    }

    /// The label with its unit, for an axis: "sampling stride (steps)".
    pub fn axis_label(&self) -> String {
        match self.unit {
            Some(unit) => format!("{} ({unit})", self.label),
            None => self.label.to_string(),
        }
    }

    /// Whether `p` holds a value of this parameter's domain (and, for a 32-bit count, width).
    fn check(&self, p: &Params) -> Result<(), ParamsError> {
        let bad = |requirement: &'static str| ParamsError::OutOfRange {
            field: self.name,
            value: self.get(p).to_string(),
            requirement,
        };
        let ok = match (self.domain, self.get(p)) {
            (Domain::Any, _) => true,
            (Domain::Agents, ParamValue::Count(n)) => n >= 2,
            (Domain::AtLeastOne, ParamValue::Count(n)) => n >= 1,
            (Domain::Positive, ParamValue::Real(x)) => x.is_finite() && x > 0.0,
            (Domain::NonNegative, ParamValue::Real(x)) => x.is_finite() && x >= 0.0,
            (Domain::Finite, ParamValue::Real(x)) => x.is_finite(),
            (Domain::Fraction, ParamValue::Real(x)) => x > 0.0 && x <= 1.0,
            (domain, value) => panic!("parameter {}: {domain:?} cannot hold {value:?}", self.name),
        };
        if !ok {
            return Err(bad(self.domain.requirement()));
        }
        if let ParamField::U32(get, _) = self.field
            && get(p) > u32::MAX as u64
        {
            return Err(bad("must fit in 32 bits"));
        }
        Ok(())
    }
}

impl Params {
    /// The side of the square the initial positions are drawn in (`State::random`): L for
    /// the flocking model, 2 for aggregation (its agents start in [−1, 1]²). The cost and
    /// memory estimates take the start density from it.
    pub fn start_side(&self) -> f64 {
        match self.model {
            ModelKind::Flocking => self.box_side,
            ModelKind::Aggregation => 2.0,
        }
    }
}

impl ModelKind {
    /// The parameters that act on this model, in [`PARAMS`] order.
    pub fn params(self) -> impl Iterator<Item = &'static ParamDef> {
        PARAMS.iter().filter(move |d| d.acts_on.contains(self))
    }
}

/// The default averaging window, the last 5 % of the run (the paper's Fig. 4 caption).
pub const DEFAULT_WINDOW: f64 = 0.05;

/// The t_end row, which [`ParamsError::NotWholeSteps`] blames.
const T_END: ParamDef = PARAMS[row("t_end")];

/// The index of the row called `name`; a name not in the table stops the build.
const fn row(name: &str) -> usize {
    let mut i = 0;
    while i < PARAMS.len() {
        let (a, b) = (PARAMS[i].name.as_bytes(), name.as_bytes());
        let mut same = a.len() == b.len();
        let mut j = 0;
        while same && j < a.len() {
            same = a[j] == b[j];
            j += 1;
        }
        if same {
            return i;
        }
        i += 1;
    }
    panic!("no such parameter")
}

/// Every parameter, in canonical order: the order of spec grids' expansion (the last axis
/// varying fastest), of Parquet columns, of `observables.json` and of `flocksweep run --help`.
/// Reordering rows reorders existing sweeps' jobs; append new parameters at the end.
pub const PARAMS: [ParamDef; 14] = [
    ParamDef {
        name: "model",
        field: ParamField::Model(|p| p.model, |p, v| p.model = v),
        domain: Domain::Any,
        acts_on: ModelSet::ALL,
        label: "model",
        symbol: "model",
        unit: None,
        help: "Model",
        aliases: &[],
        in_key: InKey::Always,
        reading: false,
    },
    ParamDef {
        name: "n",
        field: ParamField::U32(|p| p.n_agents as u64, |p, v| p.n_agents = v as usize),
        domain: Domain::Agents,
        acts_on: ModelSet::ALL,
        label: "agents N",
        symbol: "N",
        unit: None,
        help: "Number of agents N",
        aliases: &[],
        in_key: InKey::Always,
        reading: false,
    },
    ParamDef {
        name: "l",
        field: ParamField::F64(|p| p.box_side, |p, v| p.box_side = v),
        domain: Domain::Positive,
        acts_on: ModelSet::WITH_HEADINGS,
        label: "initial square side L",
        symbol: "L",
        unit: None,
        help: "Side L of the initial square",
        aliases: &[],
        in_key: InKey::Always,
        reading: false,
    },
    ParamDef {
        name: "v",
        field: ParamField::F64(|p| p.speed, |p, v| p.speed = v),
        domain: Domain::NonNegative,
        acts_on: ModelSet::WITH_HEADINGS,
        label: "speed v",
        symbol: "v",
        unit: None,
        help: "Speed v",
        aliases: &["speed"],
        in_key: InKey::Always,
        reading: false,
    },
    ParamDef {
        name: "r",
        field: ParamField::F64(|p| p.radius, |p, v| p.radius = v),
        domain: Domain::Positive,
        // The aggregation model ignores r in its motion, but its graph observables use it.
        acts_on: ModelSet::WITH_HEADINGS,
        label: "interaction radius r",
        symbol: "r",
        unit: None,
        help: "Sensing radius r (neighbours: |d| < r)",
        aliases: &["radius"],
        in_key: InKey::Always,
        reading: false,
    },
    ParamDef {
        name: "k",
        field: ParamField::F64(|p| p.coupling, |p, v| p.coupling = v),
        domain: Domain::Finite,
        acts_on: ModelSet::WITH_HEADINGS,
        label: "coupling K",
        symbol: "K",
        unit: None,
        help: "Directional coupling K",
        aliases: &["coupling"],
        in_key: InKey::Always,
        reading: false,
    },
    ParamDef {
        name: "noise",
        field: ParamField::F64(|p| p.noise, |p, v| p.noise = v),
        domain: Domain::NonNegative,
        acts_on: ModelSet::WITH_HEADINGS,
        label: "noise D_θ",
        symbol: "D_θ",
        unit: None,
        help: "Rotational noise strength D",
        aliases: &["d", "d_theta", "dθ", "d_θ"],
        in_key: InKey::Always,
        reading: false,
    },
    ParamDef {
        name: "dt",
        field: ParamField::F64(|p| p.dt, |p, v| p.dt = v),
        domain: Domain::Positive,
        acts_on: ModelSet::ALL,
        label: "time step dt",
        symbol: "dt",
        unit: None,
        help: "Euler step dt",
        aliases: &[],
        in_key: InKey::Always,
        reading: false,
    },
    ParamDef {
        name: "t_end",
        field: ParamField::F64(|p| p.t_end, |p, v| p.t_end = v),
        domain: Domain::Positive,
        acts_on: ModelSet::ALL,
        label: "final time t",
        symbol: "t",
        unit: None,
        help: "Final time; t_end/dt must be a whole number",
        aliases: &[],
        in_key: InKey::Always,
        reading: true,
    },
    ParamDef {
        name: "sample_every",
        field: ParamField::U64(|p| p.sample_every, |p, v| p.sample_every = v),
        domain: Domain::AtLeastOne,
        acts_on: ModelSet::ALL,
        label: "sampling stride",
        symbol: "sample_every",
        unit: Some("steps"),
        help: "Sampling stride (steps) of the averages over the last 5 % of the run",
        aliases: &[],
        in_key: InKey::Always,
        reading: true,
    },
    ParamDef {
        name: "a",
        field: ParamField::F64(|p| p.attraction, |p, v| p.attraction = v),
        domain: Domain::NonNegative,
        acts_on: ModelSet::of(&[ModelKind::Aggregation]),
        label: "attraction A",
        symbol: "A",
        unit: None,
        help: "Aggregation attraction A",
        aliases: &[],
        in_key: InKey::Always,
        reading: false,
    },
    ParamDef {
        name: "b",
        field: ParamField::F64(|p| p.repulsion, |p, v| p.repulsion = v),
        domain: Domain::NonNegative,
        acts_on: ModelSet::of(&[ModelKind::Aggregation]),
        label: "repulsion B",
        symbol: "B",
        unit: None,
        help: "Aggregation repulsion B",
        aliases: &[],
        in_key: InKey::Always,
        reading: false,
    },
    ParamDef {
        name: "noise_scheme",
        field: ParamField::Choice(
            &NoiseScheme::NAMES,
            |p| p.noise_scheme as usize,
            |p, i| p.noise_scheme = NoiseScheme::ALL[i],
        ),
        domain: Domain::Any,
        acts_on: ModelSet::WITH_HEADINGS,
        label: "noise scheme",
        symbol: "noise scheme",
        unit: None,
        help: "How the noise enters a step: euler-maruyama (sqrt(2 D dt) xi), drift-d \
               (D dt xi) or drift-sqrt2d (sqrt(2 D) dt xi)",
        aliases: &["scheme"],
        in_key: InKey::UnlessDefault,
        reading: false,
    },
    ParamDef {
        name: "window",
        field: ParamField::F64(|p| p.window, |p, v| p.window = v),
        domain: Domain::Fraction,
        acts_on: ModelSet::ALL,
        label: "averaged fraction of the run",
        symbol: "window",
        unit: None,
        help: "Fraction of the run, at its end, over which the time averages are taken",
        aliases: &[],
        in_key: InKey::UnlessDefault,
        reading: true,
    },
];

/// The names of [`PARAMS`], in its order.
pub const PARAM_NAMES: [&str; PARAMS.len()] = {
    let mut names = [""; PARAMS.len()];
    let mut i = 0;
    while i < PARAMS.len() {
        names[i] = PARAMS[i].name;
        i += 1;
    }
    names
};

/// The row of the parameter called `name` (spec spelling), if there is one.
pub fn param(name: &str) -> Option<&'static ParamDef> {
    PARAMS.iter().find(|d| d.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ParamKind;
    use crate::models::MODELS;

    /// Hand values of (2/√π)·√(D_eff/K)·(N − 1)/N, one per scheme.
    #[test]
    fn the_ou_estimate_of_theta_err_is_its_formula() {
        let close = |a: Option<f64>, b: f64| {
            let a = a.expect("a value at K > 0");
            assert!((a / b - 1.0).abs() < 1e-12, "{a} vs {b}");
        };
        // D = 0.04, dt = 0.01, N = 100: D_eff = 0.04, 8·10⁻⁶ and 4·10⁻⁴.
        close(
            NoiseScheme::EulerMaruyama.ou_theta_err(0.04, 0.01, 1.0, 100),
            0.223_419_075_084_911_5,
        );
        close(
            NoiseScheme::DriftD.ou_theta_err(0.04, 0.01, 1.0, 100),
            0.003_159_622_860_779_347,
        );
        close(
            NoiseScheme::DriftSqrt2D.ou_theta_err(0.04, 0.01, 2.0, 100),
            0.015_798_114_303_896_733,
        );
        assert_eq!(
            NoiseScheme::EulerMaruyama.ou_theta_err(0.04, 0.01, 0.0, 100),
            None
        );
        assert_eq!(
            NoiseScheme::EulerMaruyama.ou_theta_err(0.04, 0.01, 1.0, 0),
            None
        );
    }

    #[test]
    fn each_kind_parses_one_way_and_formats_back() {
        for def in &PARAMS {
            let default = def.default_value();
            // The text every front end writes a value as reads back as the value.
            assert_eq!(
                def.parse_text(&default.to_string()),
                Ok(default),
                "{}",
                def.name
            );
            match def.kind() {
                ParamKind::Model | ParamKind::Choice(_) => {
                    assert!(!def.names().is_empty());
                    for name in def.names() {
                        let v = def.value_of_name(name).unwrap();
                        assert_eq!(v.to_string(), name);
                    }
                    assert_eq!(def.value_of_name("no-such-name"), None);
                    assert!(def.parse_text("no-such-name").is_err());
                }
                ParamKind::Count => {
                    assert_eq!(def.count_of(7.0), Ok(ParamValue::Count(7)));
                    for bad in [-1.0, 10.5, f64::NAN, 1e300] {
                        assert_eq!(def.count_of(bad), Err(def.domain.count_requirement()));
                    }
                    let err = def.parse_text("10.5").unwrap_err();
                    assert!(err.contains(def.domain.count_requirement()), "{err}");
                    assert_eq!(def.value_of_name("1"), None);
                }
                ParamKind::Real => {
                    assert_eq!(def.parse_text("0.25"), Ok(ParamValue::Real(0.25)));
                    assert!(def.parse_text("abc").is_err());
                    assert!(def.names().is_empty());
                }
            }
        }
    }

    #[test]
    fn paper_defaults_are_valid_and_take_50000_steps() {
        let p = Params::paper_defaults();
        p.validate().unwrap();
        assert_eq!(p.steps(), 50_000);
    }

    #[test]
    fn rejects_out_of_domain_values() {
        let base = Params::paper_defaults();
        let cases: Vec<(Params, &str)> = vec![
            (
                Params {
                    n_agents: 1,
                    ..base.clone()
                },
                "n = 1",
            ),
            (
                Params {
                    radius: 0.0,
                    ..base.clone()
                },
                "r = 0",
            ),
            (
                Params {
                    dt: -0.1,
                    ..base.clone()
                },
                "dt = -0.1",
            ),
            (
                Params {
                    noise: -1.0,
                    ..base.clone()
                },
                "noise = -1",
            ),
            (
                Params {
                    coupling: f64::NAN,
                    ..base.clone()
                },
                "k = NaN",
            ),
            (
                Params {
                    sample_every: 0,
                    ..base.clone()
                },
                "sample_every = 0",
            ),
            (
                Params {
                    t_end: 1.005,
                    ..base.clone()
                },
                "whole number",
            ),
        ];
        for (p, needle) in cases {
            let msg = p.validate().unwrap_err().to_string();
            assert!(msg.contains(needle), "{msg:?} should mention {needle:?}");
        }
    }

    /// How many rows the first release had: the rows whose names, order and checks the tests
    /// below hold to what they were before the table.
    const FIRST_RELEASE: usize = 12;

    #[test]
    fn the_table_names_every_field_once_in_canonical_order() {
        // The first release's twelve, in the order that fixes every existing spec's expansion
        // and always in the job key; a row added later comes after them and enters the key
        // only away from its default, so existing folders keep their keys.
        assert_eq!(
            PARAM_NAMES[..FIRST_RELEASE],
            [
                "model",
                "n",
                "l",
                "v",
                "r",
                "k",
                "noise",
                "dt",
                "t_end",
                "sample_every",
                "a",
                "b"
            ]
        );
        for (i, def) in PARAMS.iter().enumerate() {
            let rule = if i < FIRST_RELEASE {
                InKey::Always
            } else {
                InKey::UnlessDefault
            };
            assert_eq!(def.in_key, rule, "{}", def.name);
        }
        assert_eq!(T_END.name, "t_end");
        // Setting one row to a value other than its default must change that row alone, so
        // no two rows share a field and no row misses its own.
        let base = Params::paper_defaults();
        for def in &PARAMS {
            let other = match def.default_value() {
                ParamValue::Model(_) => ParamValue::Model(ModelKind::Aggregation),
                ParamValue::Count(n) => ParamValue::Count(n + 7),
                ParamValue::Real(x) => ParamValue::Real(x + 0.25),
                ParamValue::Choice(name) => match def.field {
                    ParamField::Choice(names, ..) => {
                        ParamValue::Choice(names.iter().find(|&&n| n != name).unwrap())
                    }
                    _ => unreachable!("a choice comes from a choice field"),
                },
            };
            assert_ne!(other, def.default_value(), "{}", def.name);
            let mut p = base.clone();
            def.set(&mut p, other);
            for d in &PARAMS {
                let want = if d.name == def.name {
                    other
                } else {
                    d.default_value()
                };
                assert_eq!(d.get(&p), want, "setting {} touched {}", def.name, d.name);
            }
            assert_eq!(param(def.name).map(|d| d.name), Some(def.name));
        }
        assert!(param("bogus").is_none());
    }

    #[test]
    fn values_print_as_specs_write_them_and_labels_carry_units() {
        let p = Params::paper_defaults();
        let text: Vec<String> = PARAMS[..FIRST_RELEASE]
            .iter()
            .map(|d| d.get(&p).to_string())
            .collect();
        assert_eq!(
            text,
            [
                "flocking", "100", "10", "0.1", "2", "1", "0", "0.01", "500", "10", "1", "1"
            ]
        );
        let stride = param("sample_every").unwrap();
        assert_eq!(stride.axis_label(), "sampling stride (steps)");
        assert_eq!(param("k").unwrap().axis_label(), "coupling K");
    }

    #[test]
    fn the_model_table_names_each_kind_once_in_its_place() {
        for (i, def) in MODELS.iter().enumerate() {
            assert_eq!(def.kind as usize, i, "{}", def.name);
            assert_eq!(ModelKind::from_name(def.name), Some(def.kind));
            assert_eq!(def.kind.def().name, def.name);
        }
        // The first two rows, whose names every existing folder and job key holds.
        assert_eq!(
            ModelKind::ALL[..2],
            [ModelKind::Flocking, ModelKind::Aggregation]
        );
        assert_eq!(ModelKind::from_name("Flocking"), None);
        assert_eq!(
            ModelSet::ALL.iter().collect::<Vec<_>>(),
            ModelKind::ALL.to_vec()
        );
        for m in ModelKind::ALL {
            assert_eq!(ModelSet::WITH_HEADINGS.contains(m), m.def().headings);
        }
        assert!(ModelSet::WITH_HEADINGS.contains(ModelKind::Flocking));
        assert!(!ModelSet::WITH_HEADINGS.contains(ModelKind::Aggregation));
    }

    #[test]
    fn the_parameter_sets_are_the_lists_they_replace() {
        // The old `only_for`: l, v, k, noise and noise_scheme for flocking, a and b for
        // aggregation; and r, which figures.rs's `["v", "r", "k", "noise"]` left out of the
        // aggregation subtitles because the aggregation motion ignores it.
        let (flocking, aggregation) = (ModelKind::Flocking, ModelKind::Aggregation);
        let only = |m: ModelKind, not: ModelKind| -> Vec<&str> {
            PARAMS
                .iter()
                .filter(|d| d.acts_on.contains(m) && !d.acts_on.contains(not))
                .map(|d| d.name)
                .collect()
        };
        assert_eq!(
            only(flocking, aggregation),
            ["l", "v", "r", "k", "noise", "noise_scheme"]
        );
        assert_eq!(only(aggregation, flocking), ["a", "b"]);
        let subtitle = ["n", "v", "r", "k", "noise", "t_end"];
        let shown: Vec<&str> = subtitle
            .into_iter()
            .filter(|p| param(p).unwrap().acts_on.contains(aggregation))
            .collect();
        assert_eq!(shown, ["n", "t_end"]);
        let flocking_only = only(flocking, aggregation);
        assert!(
            aggregation
                .params()
                .all(|d| !flocking_only.contains(&d.name))
        );
    }

    #[test]
    fn agent_counts_beyond_32_bits_are_refused_not_cut() {
        let p = Params {
            n_agents: u32::MAX as usize + 1,
            ..Params::paper_defaults()
        };
        let msg = p.validate().unwrap_err().to_string();
        assert_eq!(msg, "n = 4294967296 is invalid: must fit in 32 bits");
    }

    /// `Params::validate` as it was written before the table, field by field.
    fn validate_before_the_table(p: &Params) -> Result<(), ParamsError> {
        fn bad(
            field: &'static str,
            value: impl ToString,
            requirement: &'static str,
        ) -> ParamsError {
            ParamsError::OutOfRange {
                field,
                value: value.to_string(),
                requirement,
            }
        }
        if p.n_agents < 2 {
            return Err(bad(
                "n",
                p.n_agents,
                "must be a whole number >= 2 (the observables compare agents)",
            ));
        }
        if p.n_agents > u32::MAX as usize {
            return Err(bad("n", p.n_agents, "must fit in 32 bits"));
        }
        for (field, value) in [
            ("l", p.box_side),
            ("r", p.radius),
            ("dt", p.dt),
            ("t_end", p.t_end),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(bad(field, value, "must be finite and > 0"));
            }
        }
        for (field, value) in [
            ("v", p.speed),
            ("noise", p.noise),
            ("a", p.attraction),
            ("b", p.repulsion),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(bad(field, value, "must be finite and >= 0"));
            }
        }
        if !p.coupling.is_finite() {
            return Err(bad("k", p.coupling, "must be finite"));
        }
        if p.sample_every == 0 {
            return Err(bad("sample_every", 0, "must be a whole number >= 1"));
        }
        let steps = (p.t_end / p.dt).round();
        if !(1.0..=1e15).contains(&steps) || (steps * p.dt - p.t_end).abs() > 1e-9 * p.t_end {
            return Err(ParamsError::NotWholeSteps {
                t_end: p.t_end,
                dt: p.dt,
            });
        }
        Ok(())
    }

    #[test]
    fn validation_reports_the_same_first_error_as_before_the_table() {
        // One bad value per parameter (the model has none), tried alone and in every pair, so
        // the order in which fields are checked is pinned down too.
        let bad = |name: &str| match name {
            "n" => vec![ParamValue::Count(1), ParamValue::Count(u32::MAX as u64 + 1)],
            "sample_every" => vec![ParamValue::Count(0)],
            "k" => vec![ParamValue::Real(f64::INFINITY)],
            "model" => vec![],
            _ => vec![ParamValue::Real(-1.0), ParamValue::Real(f64::NAN)],
        };
        let mut cases = vec![Params::paper_defaults()];
        for a in &PARAMS[..FIRST_RELEASE] {
            for va in bad(a.name) {
                let mut p = Params::paper_defaults();
                a.set(&mut p, va);
                cases.push(p.clone());
                for b in &PARAMS[..FIRST_RELEASE] {
                    for vb in bad(b.name) {
                        let mut q = p.clone();
                        b.set(&mut q, vb);
                        cases.push(q);
                    }
                }
            }
        }
        cases.push(Params {
            t_end: 1.005,
            ..Params::paper_defaults()
        });
        for p in &cases {
            assert_eq!(p.validate(), validate_before_the_table(p), "{p:?}");
        }
    }
}
