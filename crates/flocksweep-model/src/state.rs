//! The agents' state as a structure of arrays.

use std::f64::consts::TAU;

use rand::RngExt;
use thiserror::Error;

use crate::models::ModelKind;
use crate::params::Params;
use crate::rng::{STREAM_INITIAL, Seeds};

/// Positions and headings of N agents, one array per coordinate.
///
/// Invariant: `x`, `y` and `theta` have the same length N ≥ 1.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    x: Vec<f64>,
    y: Vec<f64>,
    theta: Vec<f64>,
}

/// Why a user-supplied state was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StateError {
    /// The columns have different lengths.
    #[error("columns have different lengths (x: {x}, y: {y}, theta: {theta})")]
    Ragged {
        /// Length of x.
        x: usize,
        /// Length of y.
        y: usize,
        /// Length of theta.
        theta: usize,
    },
    /// Fewer than two agents.
    #[error("{0} agent(s) given: the model needs at least 2")]
    TooFew(usize),
    /// A value is NaN or infinite.
    #[error("column {column}, row {row} (agent {row}) is {value}: every value must be finite")]
    NonFinite {
        /// Column name.
        column: &'static str,
        /// Row (agent index).
        row: usize,
        /// The value.
        value: f64,
    },
    /// Two agents at one point make d/|d| undefined (docs/MODEL.md §1).
    #[error(
        "agents {first} and {second} are at the same point ({x}, {y}): d/|d| is undefined; move one of them"
    )]
    Coincident {
        /// Lower index.
        first: usize,
        /// Higher index.
        second: usize,
        /// Shared x.
        x: f64,
        /// Shared y.
        y: f64,
    },
}

impl State {
    /// Builds a state from columns, refusing ragged, short, non-finite or coincident input.
    pub fn from_columns(x: Vec<f64>, y: Vec<f64>, theta: Vec<f64>) -> Result<State, StateError> {
        if x.len() != y.len() || x.len() != theta.len() {
            return Err(StateError::Ragged {
                x: x.len(),
                y: y.len(),
                theta: theta.len(),
            });
        }
        if x.len() < 2 {
            return Err(StateError::TooFew(x.len()));
        }
        for (column, values) in [("x", &x), ("y", &y), ("theta", &theta)] {
            if let Some(row) = values.iter().position(|v| !v.is_finite()) {
                return Err(StateError::NonFinite {
                    column,
                    row,
                    value: values[row],
                });
            }
        }
        // Sorting by (x, y) finds coincident agents in O(N log N).
        let mut order: Vec<usize> = (0..x.len()).collect();
        order.sort_by(|&a, &b| x[a].total_cmp(&x[b]).then(y[a].total_cmp(&y[b])));
        for pair in order.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            if x[a] == x[b] && y[a] == y[b] {
                return Err(StateError::Coincident {
                    first: a.min(b),
                    second: a.max(b),
                    x: x[a],
                    y: y[a],
                });
            }
        }
        Ok(State { x, y, theta })
    }

    /// The random initial condition of docs/MODEL.md §1–2, drawn from the initial-condition stream.
    ///
    /// Flocking: per agent, in index order, x = L·u, y = L·u, θ = 2π·u with u uniform in [0, 1).
    /// Aggregation: x = 2u − 1, y = 2u − 1 and θ = 0. Agent i's draws do not depend on N, so a
    /// smaller N gives a prefix of a larger one; nothing depends on r, K, v or D.
    pub fn random(params: &Params, seeds: &Seeds) -> State {
        let n = params.n_agents;
        let mut rng = seeds.stream(STREAM_INITIAL);
        let mut state = State {
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            theta: Vec::with_capacity(n),
        };
        for _ in 0..n {
            let (u, w) = (rng.random::<f64>(), rng.random::<f64>());
            match params.model {
                ModelKind::Flocking => {
                    state.x.push(params.box_side * u);
                    state.y.push(params.box_side * w);
                    state.theta.push(TAU * rng.random::<f64>());
                }
                ModelKind::Aggregation => {
                    state.x.push(2.0 * u - 1.0);
                    state.y.push(2.0 * w - 1.0);
                    state.theta.push(0.0);
                }
            }
        }
        state
    }

    /// Number of agents N.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Always false: a state has at least one agent.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// x coordinates.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// y coordinates.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// Headings θ (unwrapped).
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// Mutable views of all three columns at once, for the integrator.
    pub(crate) fn columns_mut(&mut self) -> (&mut [f64], &mut [f64], &mut [f64]) {
        (&mut self.x, &mut self.y, &mut self.theta)
    }

    /// The first agent with a non-finite coordinate, if any.
    pub fn first_non_finite(&self) -> Option<usize> {
        (0..self.len()).find(|&i| {
            !(self.x[i].is_finite() && self.y[i].is_finite() && self.theta[i].is_finite())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_bad_columns() {
        let ok = || vec![0.0, 1.0, 2.0];
        assert!(matches!(
            State::from_columns(ok(), vec![0.0, 1.0], ok()),
            Err(StateError::Ragged { .. })
        ));
        assert!(matches!(
            State::from_columns(vec![1.0], vec![1.0], vec![1.0]),
            Err(StateError::TooFew(1))
        ));
        assert!(matches!(
            State::from_columns(ok(), vec![0.0, f64::NAN, 1.0], ok()),
            Err(StateError::NonFinite {
                column: "y",
                row: 1,
                ..
            })
        ));
        assert!(matches!(
            State::from_columns(vec![0.0, 5.0, 0.0], vec![1.0, 2.0, 1.0], ok()),
            Err(StateError::Coincident {
                first: 0,
                second: 2,
                ..
            })
        ));
        assert!(State::from_columns(ok(), ok(), ok()).is_ok());
    }

    #[test]
    fn random_initial_condition_is_in_the_box() {
        let p = Params::paper_defaults();
        let s = State::random(&p, &Seeds::common(3, 4));
        assert_eq!(s.len(), 100);
        assert!(s.x().iter().chain(s.y()).all(|&v| (0.0..10.0).contains(&v)));
        assert!(s.theta().iter().all(|&v| (0.0..TAU).contains(&v)));
    }

    #[test]
    fn every_model_starts_in_a_square_of_its_start_side() {
        for model in crate::ModelKind::ALL {
            let p = Params {
                model,
                ..Params::paper_defaults()
            };
            let s = State::random(&p, &Seeds::common(3, 4));
            let side = p.start_side();
            let span = |v: &[f64]| {
                v.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))
                    - v.iter().fold(f64::INFINITY, |a, &b| a.min(b))
            };
            // 100 uniform draws span most of the side and never more.
            for v in [s.x(), s.y()] {
                assert!(span(v) <= side && span(v) > 0.8 * side, "{model:?}");
            }
        }
    }
}
