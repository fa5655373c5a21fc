//! Model parameters (MODEL.md §1 and §2) and their validation.

use thiserror::Error;

/// Which equations of motion a run integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ModelKind {
    /// The flocking–swarming model, paper eqs. 12–13 (MODEL.md §1).
    Flocking,
    /// The all-to-all aggregation model, paper eq. 2 (MODEL.md §2).
    Aggregation,
}

impl ModelKind {
    /// The name used on the command line, in specs and in output files.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Flocking => "flocking",
            ModelKind::Aggregation => "aggregation",
        }
    }

    /// Parses the name written by [`ModelKind::name`].
    pub fn from_name(name: &str) -> Option<ModelKind> {
        match name {
            "flocking" => Some(ModelKind::Flocking),
            "aggregation" => Some(ModelKind::Aggregation),
            _ => None,
        }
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
    /// Sampling stride e (in steps) of the time averages over the last 5 % of the run.
    pub sample_every: u64,
    /// Attraction strength A of the aggregation model.
    pub attraction: f64,
    /// Repulsion strength B of the aggregation model.
    pub repulsion: f64,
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

impl Params {
    /// The paper's defaults (§II–III: N = 100, L = 10, v = 0.1, dt = 0.01, D = 0), with
    /// r = 2, K = 1 and t_end = 500 (the paper's usual run length), A = B = 1, e = 10.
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
        }
    }

    /// The number of Euler steps S = t_end / dt. Only meaningful after [`Params::validate`].
    pub fn steps(&self) -> u64 {
        (self.t_end / self.dt).round() as u64
    }

    /// Checks every field against its domain.
    pub fn validate(&self) -> Result<(), ParamsError> {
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
        if self.n_agents < 2 {
            return Err(bad("n", self.n_agents, "need at least 2 agents"));
        }
        if self.n_agents > u32::MAX as usize {
            return Err(bad("n", self.n_agents, "must fit in 32 bits"));
        }
        let positive = [
            ("l", self.box_side),
            ("r", self.radius),
            ("dt", self.dt),
            ("t_end", self.t_end),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(bad(field, value, "must be finite and > 0"));
            }
        }
        let non_negative = [
            ("v", self.speed),
            ("noise", self.noise),
            ("a", self.attraction),
            ("b", self.repulsion),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(bad(field, value, "must be finite and >= 0"));
            }
        }
        if !self.coupling.is_finite() {
            return Err(bad("k", self.coupling, "must be finite"));
        }
        if self.sample_every == 0 {
            return Err(bad("sample_every", 0, "must be >= 1"));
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
