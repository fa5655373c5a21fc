//! One whole run: initial condition, integration, sampling and the final observables.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use thiserror::Error;

use crate::graph::{Clusters, connected_proximity_lambda2, proximity_clusters};
use crate::obs_table::{Obs, Observables, SYNC_THRESHOLD, obs};
use crate::observables::{
    cluster_heading_spread, disc_radius, mean_nearest_neighbour_distance,
    min_neighbour_distance_sq, polarization, spread, theta_err_sample,
};
use crate::pairs::kernel::Kernel;
use crate::pairs::neighbours::Neighbours;
use crate::params::{DEFAULT_WINDOW, Params, ParamsError};
use crate::rng::{STREAM_NOISE, Seeds};
use crate::state::State;
use crate::step::{Scratch, step};

/// What the initial proximity graph G0 gives: λ2(G0) and its number of components.
///
/// It depends only on the initial condition and r, so a sweep computes it once per
/// (n, l, r, seed, realization) and passes it in through [`RunOptions::initial_graph`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialGraph {
    /// λ2(G0), exactly 0 when G0 is disconnected.
    pub lambda2: f64,
    /// Number of connected components of G0.
    pub clusters: u32,
}

impl InitialGraph {
    /// λ2 and components of the proximity graph of `state` at radius r.
    /// The edge list is built only for a connected graph's λ2; the components come from the
    /// neighbour search (memory O(N)), and a disconnected G0 has λ2 = 0 exactly.
    pub fn of(state: &State, radius: f64) -> InitialGraph {
        let (x, y) = (state.x(), state.y());
        let clusters = proximity_clusters(x, y, radius).count() as u32;
        let lambda2 = if clusters > 1 || state.len() < 2 {
            0.0
        } else {
            connected_proximity_lambda2(x, y, radius)
        };
        InitialGraph { lambda2, clusters }
    }
}

/// How to run, beyond the parameters.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The compiled pair loop to use.
    pub kernel: Kernel,
    /// Also report the state every this many steps (step 0 and the final step always are).
    pub record_every: Option<u64>,
    /// A user-supplied initial condition instead of the random one; its length must be N.
    pub initial_state: Option<State>,
    /// λ2(G0) computed elsewhere for the same initial condition and r.
    pub initial_graph: Option<InitialGraph>,
    /// How the flocking step finds neighbours (the default skipping tiles, all-pairs, or the
    /// cell list).
    pub neighbours: Neighbours,
    /// A flag another thread sets to stop the run part-way ([`RunError::Stopped`]); it is
    /// read every 1024 steps, at the progress events.
    pub stop: Option<Arc<AtomicBool>>,
}

impl RunOptions {
    /// The detected kernel, nothing recorded, random initial condition.
    pub fn new(kernel: Kernel) -> RunOptions {
        RunOptions {
            kernel,
            record_every: None,
            initial_state: None,
            initial_graph: None,
            neighbours: Neighbours::Auto,
            stop: None,
        }
    }
}

/// What a run reports to its caller while it goes.
#[derive(Debug)]
pub enum Event<'a> {
    /// A state to record: step 0, every `record_every` steps, and the final step.
    State {
        /// Step index.
        step: u64,
        /// The state at that step.
        state: &'a State,
    },
    /// Progress, every 1024 steps.
    Progress {
        /// Steps done.
        step: u64,
        /// Steps in all.
        steps: u64,
    },
}

/// Why a run ended without observables.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RunError {
    /// The parameters are invalid.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// The initial state does not have N agents.
    #[error("the initial state has {got} agents but n = {want}")]
    InitialSize {
        /// N of the parameters.
        want: usize,
        /// Agents in the state.
        got: usize,
    },
    /// The state turned non-finite (docs/MODEL.md §1: recorded as a failure, never a silent NaN).
    #[error("non-finite state at step {step} (agent {agent})")]
    NonFinite {
        /// First step whose state is non-finite.
        step: u64,
        /// First non-finite agent.
        agent: usize,
    },
    /// The stop flag of [`RunOptions::stop`] was set.
    #[error("stopped at step {step}")]
    Stopped {
        /// The step at which the flag was read.
        step: u64,
    },
}

/// Whether step s (of S, stride e) is a sample of the averaging window of the last fraction w
/// of the run: s = S, S − e, S − 2e, … while S − s < w·S (docs/MODEL.md §3.3). At the default
/// w = 0.05 this is decided in integers, 20·s > 19·S, as every release has decided it (0.05 has
/// no exact binary value); another w compares S − s with the rounded product w·S.
pub fn is_sample_step(s: u64, steps: u64, every: u64, window: f64) -> bool {
    let inside = if window == DEFAULT_WINDOW {
        20 * s as u128 > 19 * steps as u128
    } else {
        s <= steps && ((steps - s) as f64) < window * steps as f64
    };
    s <= steps && inside && (steps - s).is_multiple_of(every)
}

/// Runs one simulation. Its results depend only on (params, seeds, initial state): no clock,
/// thread or global state enters.
pub fn run(
    params: &Params,
    seeds: &Seeds,
    options: RunOptions,
    on_event: &mut dyn FnMut(Event),
) -> Result<Observables, RunError> {
    run_readings(std::slice::from_ref(params), seeds, options, on_event)
        .pop()
        .expect("one reading")
}

/// Runs one trajectory and reads it as each of `readings`: parameter sets that differ only in
/// the parameters that say how a trajectory is read ([`crate::params::ParamDef::reading`]:
/// t_end, window, sample_every). The steps are integrated once, to the longest t_end; each
/// reading takes its own window's samples, its own final state and its own closest approach
/// from them. Each result is, bit for bit, what [`run`] gives for that reading alone: the
/// steps up to a reading's end do not depend on the steps after it. A reading whose
/// parameters are invalid gets its error and the others go on; a non-finite state fails the
/// readings not yet ended, as it would fail each alone; a stop fails those not yet ended.
/// Events are the longest reading's: its recorded states and progress.
///
/// # Panics
/// If two valid readings do not share a trajectory ([`Params::same_trajectory`]).
pub fn run_readings(
    readings: &[Params],
    seeds: &Seeds,
    options: RunOptions,
    on_event: &mut dyn FnMut(Event),
) -> Vec<Result<Observables, RunError>> {
    let mut out: Vec<Option<Result<Observables, RunError>>> = readings
        .iter()
        .map(|p| p.validate().err().map(|e| Err(e.into())))
        .collect();
    let valid: Vec<usize> = (0..readings.len()).filter(|&i| out[i].is_none()).collect();
    let Some(&first) = valid.first() else {
        return out
            .into_iter()
            .map(|r| r.expect("every reading failed"))
            .collect();
    };
    let params = &readings[first];
    assert!(
        valid.iter().all(|&i| readings[i].same_trajectory(params)),
        "readings of one trajectory differ in more than t_end, window and sample_every"
    );
    let trajectory = integrate(readings, &valid, seeds, options, on_event);
    for (i, got) in trajectory {
        out[i] = Some(got);
    }
    out.into_iter()
        .map(|r| r.expect("every reading has its result"))
        .collect()
}

/// The steps of [`run_readings`]: each of `valid` (indices into `readings`, every one of
/// them valid) with its result, in the order the readings end.
fn integrate(
    readings: &[Params],
    valid: &[usize],
    seeds: &Seeds,
    options: RunOptions,
    on_event: &mut dyn FnMut(Event),
) -> Vec<(usize, Result<Observables, RunError>)> {
    let params = &readings[valid[0]];
    let mut state = match options.initial_state {
        Some(s) if s.len() != params.n_agents => {
            let err = RunError::InitialSize {
                want: params.n_agents,
                got: s.len(),
            };
            return valid.iter().map(|&i| (i, Err(err.clone()))).collect();
        }
        Some(s) => s,
        None => State::random(params, seeds),
    };
    let g0 = options
        .initial_graph
        .unwrap_or_else(|| InitialGraph::of(&state, params.radius));
    let ends: Vec<u64> = valid.iter().map(|&i| readings[i].steps()).collect();
    let steps = *ends.iter().max().expect("a valid reading");
    let headings = params.model.def().headings;
    let mut noise = seeds.stream(STREAM_NOISE);
    let mut scratch = Scratch::with_neighbours(params.n_agents, options.neighbours);
    on_event(Event::State {
        step: 0,
        state: &state,
    });

    let mut done = Vec::with_capacity(valid.len());
    // The readings not yet ended, with their windows, by position in `valid`.
    let mut open: Vec<(usize, Window)> = (0..valid.len()).map(|j| (j, Window::default())).collect();
    let mut min_d2 = f64::INFINITY;
    for s in 1..=steps {
        let d2 = step(params, options.kernel, &mut state, &mut scratch, &mut noise);
        min_d2 = min_d2.min(d2);
        if let Some(agent) = state.first_non_finite() {
            let err = RunError::NonFinite { step: s, agent };
            done.extend(open.iter().map(|(j, _)| (valid[*j], Err(err.clone()))));
            return done;
        }
        if s == steps || options.record_every.is_some_and(|m| s % m == 0) {
            on_event(Event::State {
                step: s,
                state: &state,
            });
        }
        sample(&mut open, s, (readings, valid, &ends), &state, headings);
        // A reading ends at its own last step, read from the state there.
        open.retain_mut(|(j, window)| {
            if ends[*j] != s {
                return true;
            }
            let p = &readings[valid[*j]];
            let read = finish(p, &state, std::mem::take(window), (min_d2, g0));
            done.push((valid[*j], Ok(read)));
            false
        });
        if s % 1024 == 0 {
            on_event(Event::Progress { step: s, steps });
            if options
                .stop
                .as_ref()
                .is_some_and(|f| f.load(Ordering::Relaxed))
            {
                let err = RunError::Stopped { step: s };
                done.extend(open.iter().map(|(j, _)| (valid[*j], Err(err.clone()))));
                return done;
            }
        }
    }
    on_event(Event::Progress { step: steps, steps });
    done
}

/// Adds step `s`'s sample to each open reading whose window holds it; the step's clusters
/// are found once, whatever the number of readings that sample it.
fn sample(
    open: &mut [(usize, Window)],
    s: u64,
    (readings, valid, ends): (&[Params], &[usize], &[u64]),
    state: &State,
    headings: bool,
) {
    let sampling: Vec<usize> = (0..open.len())
        .filter(|&o| {
            let (j, p) = (open[o].0, &readings[valid[open[o].0]]);
            is_sample_step(s, ends[j], p.sample_every, p.window)
        })
        .collect();
    let Some((&last, rest)) = sampling.split_last() else {
        return;
    };
    let radius = readings[valid[0]].radius;
    let clusters = proximity_clusters(state.x(), state.y(), radius);
    for &o in rest {
        open[o].1.sample(state, clusters.clone(), headings);
    }
    open[last].1.sample(state, clusters, headings);
}

/// A reading's observables from the state at its last step, its window, the closest approach
/// of its steps and the initial graph.
fn finish(
    params: &Params,
    state: &State,
    window: Window,
    (min_d2, g0): (f64, InitialGraph),
) -> Observables {
    // Each observable is computed for the models its row of the table names.
    let has = |o: Obs| params.model.has(o);
    let (x, y) = (state.x(), state.y());
    let min_d2 = min_d2.min(min_neighbour_distance_sq(x, y, params.radius));
    let trend = window.trend();
    let last = window.last.expect("the final step is always a sample");
    let n_samples = window.samples as f64;
    let theta_err = has(obs::THETA_ERR).then(|| window.theta_err / n_samples);
    Observables {
        steps: params.steps(),
        samples: window.samples,
        lambda2_g0: g0.lambda2,
        clusters_g0: g0.clusters,
        clusters: last.count() as u32,
        theta_err,
        theta_err_raw: has(obs::THETA_ERR_RAW).then(|| window.theta_err_raw / n_samples),
        synchronized: theta_err
            .filter(|_| has(obs::SYNCHRONIZED))
            .map(|e| e < SYNC_THRESHOLD),
        clusters_stable: window.stable,
        spread: spread(x, y, &last),
        polarization: has(obs::POLARIZATION).then(|| window.polarization / n_samples),
        largest_cluster: last.largest(),
        min_distance: min_d2.is_finite().then(|| min_d2.sqrt()),
        cluster_heading_spread: has(obs::CLUSTER_HEADING_SPREAD)
            .then(|| cluster_heading_spread(state.theta(), &last)),
        theta_err_trend: trend.filter(|_| has(obs::THETA_ERR_TREND)),
        radius: has(obs::RADIUS).then(|| disc_radius(x, y)),
        mean_nn_distance: has(obs::MEAN_NN_DISTANCE).then(|| mean_nearest_neighbour_distance(x, y)),
    }
}

/// Running sums over the samples of the averaging window.
struct Window {
    samples: u64,
    theta_err: f64,
    /// θ_err at the first sample and at the latest.
    first_err: Option<f64>,
    last_err: f64,
    theta_err_raw: f64,
    polarization: f64,
    stable: bool,
    last: Option<Clusters>,
}

impl Default for Window {
    fn default() -> Window {
        Window {
            samples: 0,
            theta_err: 0.0,
            first_err: None,
            last_err: 0.0,
            theta_err_raw: 0.0,
            polarization: 0.0,
            stable: true,
            last: None,
        }
    }
}

impl Window {
    /// θ_err's last sample over its first: 1 when both are 0, None when only the first is
    /// (or the model has no headings).
    fn trend(&self) -> Option<f64> {
        match self.first_err? {
            0.0 if self.last_err == 0.0 => Some(1.0),
            0.0 => None,
            first => Some(self.last_err / first),
        }
    }

    /// Adds the sample of `state`, whose proximity clusters are `clusters`; `headings`: the
    /// model has the heading observables.
    fn sample(&mut self, state: &State, clusters: Clusters, headings: bool) {
        if headings {
            let err = theta_err_sample(state.theta(), &clusters, true);
            self.theta_err += err;
            self.first_err.get_or_insert(err);
            self.last_err = err;
            self.theta_err_raw += theta_err_sample(state.theta(), &clusters, false);
            self.polarization += polarization(state.theta());
        }
        if let Some(prev) = &self.last {
            self.stable &= prev.labels == clusters.labels;
        }
        self.samples += 1;
        self.last = Some(clusters);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_set_stop_flag_ends_the_run_at_the_next_progress_event() {
        let p = Params {
            n_agents: 10,
            t_end: 30.0,
            ..Params::paper_defaults()
        };
        let flag = Arc::new(AtomicBool::new(true));
        let options = RunOptions {
            stop: Some(flag.clone()),
            ..RunOptions::new(Kernel::Portable)
        };
        let got = run(&p, &Seeds::common(1, 0), options, &mut |_| {});
        assert!(
            matches!(got, Err(RunError::Stopped { step: 1024 })),
            "{got:?}"
        );
        // Unset, the same run goes to the end.
        flag.store(false, Ordering::Relaxed);
        let options = RunOptions {
            stop: Some(flag),
            ..RunOptions::new(Kernel::Portable)
        };
        assert_eq!(
            run(&p, &Seeds::common(1, 0), options, &mut |_| {})
                .unwrap()
                .steps,
            3000
        );
    }

    #[test]
    fn the_trend_is_the_last_windowed_theta_err_over_the_first() {
        use crate::graph::proximity_clusters;
        // K = 0.3 on a dense flock, stopped while θ_err still falls; and with noise, where
        // it has settled to a floor.
        for (noise, falling) in [(0.0, true), (0.1, false)] {
            let p = Params {
                n_agents: 40,
                box_side: 3.0,
                coupling: 0.3,
                noise,
                t_end: 20.0,
                window: 0.5,
                ..Params::paper_defaults()
            };
            let steps = p.steps();
            let mut first = None;
            let mut last = None;
            let options = RunOptions {
                record_every: Some(p.sample_every),
                ..RunOptions::new(Kernel::Portable)
            };
            let got = run(&p, &Seeds::common(3, 0), options, &mut |e| {
                if let Event::State { step, state } = e
                    && is_sample_step(step, steps, p.sample_every, p.window)
                {
                    let c = proximity_clusters(state.x(), state.y(), p.radius);
                    let err = theta_err_sample(state.theta(), &c, true);
                    first.get_or_insert(err);
                    last = Some(err);
                }
            })
            .unwrap();
            let want = last.unwrap() / first.unwrap();
            assert_eq!(got.theta_err_trend, Some(want), "noise {noise}");
            if falling {
                assert!(want < 0.5, "still falling at t_end: {want}");
            } else {
                assert!(want > 0.3 && want < 3.0, "at its noise floor: {want}");
            }
            assert!(
                got.cluster_heading_spread
                    .is_some_and(|s| (0.0..=1.0).contains(&s))
            );
        }
    }

    /// Every t_end × window × sample_every reading of one base, shuffled so that they do not
    /// come in the order they end.
    fn readings(base: &Params) -> Vec<Params> {
        let mut out = Vec::new();
        for t_end in [6.0, 3.0, 12.0] {
            for window in [DEFAULT_WINDOW, 0.5, 1.0] {
                for sample_every in [10, 7] {
                    out.push(Params {
                        t_end,
                        window,
                        sample_every,
                        ..base.clone()
                    });
                }
            }
        }
        out
    }

    #[test]
    fn readings_of_one_trajectory_are_the_runs_alone_bit_for_bit() {
        let kernels: Vec<Kernel> = Kernel::ALL
            .iter()
            .copied()
            .filter(|k| k.is_supported())
            .collect();
        for noise in [0.0, 0.05] {
            let base = Params {
                n_agents: 60,
                box_side: 5.0,
                radius: 1.5,
                coupling: 0.5,
                noise,
                ..Params::paper_defaults()
            };
            let all = readings(&base);
            for &kernel in &kernels {
                let seeds = Seeds::common(4, 2);
                let shared = run_readings(&all, &seeds, RunOptions::new(kernel), &mut |_| {});
                for (p, got) in all.iter().zip(&shared) {
                    let alone = run(p, &seeds, RunOptions::new(kernel), &mut |_| {});
                    // Debug text compares every field, f64s to the last bit ({:?} round-trips).
                    assert_eq!(
                        format!("{got:?}"),
                        format!("{alone:?}"),
                        "noise {noise}, {kernel:?}, t_end {}, window {}, every {}",
                        p.t_end,
                        p.window,
                        p.sample_every
                    );
                }
            }
        }
    }

    #[test]
    fn an_invalid_reading_fails_alone_and_a_foreign_one_is_refused() {
        let base = Params {
            n_agents: 20,
            t_end: 2.0,
            ..Params::paper_defaults()
        };
        let bad = Params {
            t_end: 2.005,
            ..base.clone()
        };
        let got = run_readings(
            &[bad, base.clone()],
            &Seeds::common(1, 0),
            RunOptions::new(Kernel::Portable),
            &mut |_| {},
        );
        assert!(matches!(got[0], Err(RunError::Params(_))), "{:?}", got[0]);
        assert_eq!(got[1].as_ref().unwrap().steps, 200);
        let other = Params {
            coupling: 2.0,
            ..base.clone()
        };
        let refused = std::panic::catch_unwind(|| {
            run_readings(
                &[base.clone(), other.clone()],
                &Seeds::common(1, 0),
                RunOptions::new(Kernel::Portable),
                &mut |_| {},
            )
        });
        assert!(refused.is_err());
        assert!(base.same_trajectory(&Params {
            t_end: 9.0,
            window: 0.3,
            sample_every: 3,
            ..base.clone()
        }));
        assert!(!base.same_trajectory(&other));
    }

    #[test]
    fn the_window_of_50000_steps_has_250_samples_from_47510() {
        let s: Vec<u64> = (0..=50_000)
            .filter(|&s| is_sample_step(s, 50_000, 10, DEFAULT_WINDOW))
            .collect();
        assert_eq!(s.len(), 250);
        assert_eq!(s[0], 47_510);
        assert_eq!(*s.last().unwrap(), 50_000);
        // Short runs still sample the final step.
        assert_eq!(
            (0..=3)
                .filter(|&s| is_sample_step(s, 3, 10, DEFAULT_WINDOW))
                .collect::<Vec<_>>(),
            vec![3]
        );
    }

    #[test]
    fn a_wider_window_samples_the_last_fraction_it_names() {
        // The last half of 1,000 steps at stride 10: 1000, 990, …, 510 (s = 500 is not inside:
        // S − s = 500 is not < 500).
        let s: Vec<u64> = (0..=1000)
            .filter(|&s| is_sample_step(s, 1000, 10, 0.5))
            .collect();
        assert_eq!(s.len(), 50);
        assert_eq!((s[0], *s.last().unwrap()), (510, 1000));
        // The whole run: every stride back to step 10 (step 0, the initial state, is not).
        let all = (0..=1000)
            .filter(|&s| is_sample_step(s, 1000, 10, 1.0))
            .count();
        assert_eq!(all, 100);
        // A window given as 0.05 by another path is the default's integer rule.
        for steps in [20, 50_000, 123_457, 1_000_000] {
            let int: Vec<u64> = (0..=steps)
                .filter(|&s| 20 * s > 19 * steps && (steps - s) % 10 == 0)
                .collect();
            let got: Vec<u64> = (0..=steps)
                .filter(|&s| is_sample_step(s, steps, 10, 0.05))
                .collect();
            assert_eq!(got, int, "S = {steps}");
        }
    }
}
