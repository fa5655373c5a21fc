//! What a sweep will cost on this machine, before it runs (`flocksweep plan`, and every front
//! end that prints an estimate): a pilot run of each (model, N, r), with the kernel the sweep
//! would use, times the job's own run from its start for a fraction of a second; each job's
//! cost is read off that curve at its step count, and past the curve's end extrapolated at the
//! rate of its last stretch (far-pair skipping makes later steps cheaper than the first ones
//! once the flock has formed, so the first steps alone overestimate long runs). A refining spec
//! is costed for the jobs of a refinement that follows one straight boundary per plane
//! ([`refine_range`]).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use flocksweep_model::{Event, Kernel, Params, RunOptions, Seeds, run as run_model};

use crate::refine::Refine;
use crate::refine::mesh::level0_jobs;
use crate::spec::Sweep;

/// One pilot's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Pilot {
    /// Its N.
    pub n_agents: usize,
    /// Its r.
    pub radius: f64,
    /// Seconds per step over the whole stretch timed (pair loop, skipping, sampling and all).
    pub seconds_per_step: f64,
    /// Seconds per step of its second half (the median stretch): what later steps cost.
    pub tail_seconds_per_step: f64,
    /// Cumulative seconds at each 1024 steps of the run, from its start (setup included).
    curve: Vec<(u64, f64)>,
}

impl Pilot {
    /// Steps timed (0 for a job too large to reach the first mark).
    pub fn steps(&self) -> u64 {
        self.curve.last().map_or(0, |m| m.0)
    }

    /// Estimated seconds of a job of `steps` steps: the curve at `steps`, or its end plus the
    /// tail rate for the steps beyond.
    pub fn seconds_for(&self, steps: u64) -> f64 {
        let Some(&(last_step, last_s)) = self.curve.last() else {
            return self.seconds_per_step * steps as f64;
        };
        if steps >= last_step {
            return last_s + (steps - last_step) as f64 * self.tail_seconds_per_step;
        }
        let after = self.curve.partition_point(|m| m.0 < steps);
        let (s0, t0) = if after == 0 {
            (0, 0.0)
        } else {
            self.curve[after - 1]
        };
        let (s1, t1) = self.curve[after];
        t0 + (t1 - t0) * (steps - s0) as f64 / (s1 - s0).max(1) as f64
    }
}

/// The calibrated cost of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The kernel the pilots ran.
    pub kernel: Kernel,
    /// Estimated CPU seconds of every job of the spec.
    pub cpu_seconds: f64,
    /// The pilots, by (model, N) then r.
    pub pilots: Vec<Pilot>,
    /// The largest spread (max − min over the min) of a pilot's repeats, over the stretch
    /// both timed.
    pub spread: f64,
}

impl Calibration {
    /// CPU seconds of `jobs` of `sweep`'s jobs at the mesh's average cost per job (level 0
    /// samples a refining mesh evenly, so its jobs cost about that).
    pub fn cpu_seconds_of(&self, sweep: &Sweep, jobs: u64) -> f64 {
        self.cpu_seconds / sweep.job_count().max(1) as f64 * jobs as f64
    }
}

/// Most pilot runs of one `plan`: past this many distinct (model, N, r), pilots are spread
/// evenly over them and the others take the nearest pilot's cost.
pub const MAX_PILOTS: usize = 64;

/// Seconds one repeat of a pilot runs at most (it stops at the first 1024-step mark past
/// this, or at the job's end).
pub const PILOT_SECONDS: f64 = 0.15;

/// Timed repeats of each pilot, one after the other; `plan` takes the least time of each
/// 1024-step stretch, so that a slow moment of a busy machine does not set the estimate.
pub const PILOT_REPEATS: usize = 3;

/// One timed run of `params` from the job's own start (its packed initial condition, as the
/// jobs run), stopped at the first 1024-step mark past [`PILOT_SECONDS`]: the cumulative
/// seconds at each mark, and at the end if it got there.
fn timed_run(kernel: Kernel, params: &Params) -> Vec<(u64, f64)> {
    let stop = Arc::new(AtomicBool::new(false));
    let options = RunOptions {
        stop: Some(Arc::clone(&stop)),
        ..RunOptions::new(kernel)
    };
    let mut curve = Vec::new();
    let start = Instant::now();
    let ended = run_model(params, &Seeds::common(0, 0), options, &mut |event| {
        if let Event::Progress { step, .. } = event {
            let t = start.elapsed().as_secs_f64();
            curve.push((step, t));
            if t >= PILOT_SECONDS {
                stop.store(true, Ordering::Relaxed);
            }
        }
    });
    if ended.is_ok() {
        curve.push((params.steps(), start.elapsed().as_secs_f64()));
    }
    curve
}

/// Seconds per step of a short run of `steps` steps (a job so large that 1024 steps take
/// longer than a pilot may).
fn short_run(kernel: Kernel, params: &Params, steps: u64) -> f64 {
    let p = Params {
        t_end: steps as f64 * params.dt,
        ..params.clone()
    };
    let start = Instant::now();
    let _ = run_model(
        &p,
        &Seeds::common(0, 0),
        RunOptions::new(kernel),
        &mut |_| {},
    );
    start.elapsed().as_secs_f64() / steps as f64
}

/// The pilot of `params` (N, r and the run it times): [`PILOT_REPEATS`] timed runs, the least
/// time of each stretch they share, and their spread over it.
pub fn pilot(kernel: Kernel, params: &Params) -> (Pilot, f64) {
    // Seconds per step without the run's setup (λ2 of G0 and all): 40 steps less 20.
    let (t20, t40) = (
        20.0 * short_run(kernel, params, 20),
        40.0 * short_run(kernel, params, 40),
    );
    let probe = ((t40 - t20) / 20.0).max(t40 / 40.0 * 1e-3);
    let make = |curve: Vec<(u64, f64)>, per_step: f64, tail: f64| Pilot {
        n_agents: params.n_agents,
        radius: params.radius,
        seconds_per_step: per_step,
        tail_seconds_per_step: tail,
        curve,
    };
    if probe * 1024.0 > PILOT_SECONDS {
        // Too large to reach a mark: time a few steps, as many as fit.
        let steps = ((PILOT_SECONDS / probe) as u64).clamp(1, 1023);
        let mut t: Vec<f64> = (0..PILOT_REPEATS)
            .map(|_| short_run(kernel, params, steps))
            .collect();
        t.sort_by(f64::total_cmp);
        let spread = (t[t.len() - 1] - t[0]) / t[0];
        return (make(Vec::new(), t[0], t[0]), spread);
    }
    let runs: Vec<Vec<(u64, f64)>> = (0..PILOT_REPEATS)
        .map(|_| timed_run(kernel, params))
        .collect();
    let shared = runs.iter().map(Vec::len).min().unwrap_or(0);
    if shared == 0 {
        return (make(Vec::new(), probe, probe), 0.0);
    }
    // Each stretch between marks (the first with the run's setup) at its least time over the
    // repeats, and the curve that adds them up.
    let duration = |r: &[(u64, f64)], i: usize| r[i].1 - if i == 0 { 0.0 } else { r[i - 1].1 };
    let least: Vec<f64> = (0..shared)
        .map(|i| {
            runs.iter()
                .map(|r| duration(r, i))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let mut curve = Vec::with_capacity(shared);
    let mut total = 0.0;
    for (i, d) in least.iter().enumerate() {
        total += d;
        curve.push((runs[0][i].0, total));
    }
    let (last_step, last_s) = curve[shared - 1];
    // The rate of later steps: the median rate of the stretches of the second half (a few
    // slow ones, a moment of a busy machine, move it little).
    let mut rates: Vec<f64> = (shared / 2..shared)
        .filter(|&i| i > 0)
        .map(|i| least[i] / (curve[i].0 - curve[i - 1].0).max(1) as f64)
        .collect();
    rates.sort_by(f64::total_cmp);
    let tail = rates
        .get(rates.len() / 2)
        .copied()
        .unwrap_or(last_s / last_step as f64);
    let ends: Vec<f64> = runs.iter().map(|r| r[shared - 1].1).collect();
    let (lo, hi) = ends.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &t| {
        (lo.min(t), hi.max(t))
    });
    (make(curve, last_s / last_step as f64, tail), (hi - lo) / lo)
}

/// What a pilot stands for, with its r: jobs of one model, N and r cost about the same per
/// step.
fn pilot_kind(p: &Params) -> (u8, usize) {
    (p.model as u8, p.n_agents)
}

/// Calibrates the cost of `sweep` on this machine with `kernel`: each point's cost read off
/// the pilot of its (model, N, r), run on the point of that group with the most steps (so
/// that its curve covers as much of the group's runs as it can). An untimed run first wakes
/// the core from idle, whose first tenths of a second run slower.
pub fn calibrate(sweep: &Sweep, kernel: Kernel) -> Calibration {
    // (model, N), r and the point with the most steps of each distinct (model, N, r).
    let mut groups: Vec<((u8, usize), f64, usize)> = Vec::new();
    let mut index = std::collections::HashMap::new();
    for (i, p) in sweep.points.iter().enumerate() {
        let kind = pilot_kind(&p.params);
        match index.entry((kind, p.params.radius.to_bits())) {
            std::collections::hash_map::Entry::Vacant(v) => {
                v.insert(groups.len());
                groups.push((kind, p.params.radius, i));
            }
            std::collections::hash_map::Entry::Occupied(o) => {
                let g = &mut groups[*o.get()];
                if p.params.steps() > sweep.points.params(g.2).steps() {
                    g.2 = i;
                }
            }
        }
    }
    groups.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    if let Some(g) = groups.first() {
        let _ = timed_run(kernel, &sweep.points.params(g.2));
    }
    let every = groups.len().div_ceil(MAX_PILOTS).max(1);
    let timed: Vec<((u8, usize), Pilot, f64)> = groups
        .iter()
        .step_by(every)
        .map(|&(kind, _, i)| {
            let (pilot, spread) = pilot(kernel, &sweep.points.params(i));
            (kind, pilot, spread)
        })
        .collect();
    let spread = timed.iter().map(|t| t.2).fold(0.0, f64::max);
    // The pilot of the same (model, N) nearest in r.
    let cost = |p: &Params| {
        let kind = pilot_kind(p);
        timed
            .iter()
            .filter(|q| q.0 == kind)
            .min_by(|a, b| {
                (a.1.radius - p.radius)
                    .abs()
                    .total_cmp(&(b.1.radius - p.radius).abs())
            })
            .map_or_else(
                || {
                    // No pilot of this N (more than MAX_PILOTS groups): scale by pairs.
                    let q = &timed[0].1;
                    let (n0, n) = (q.n_agents as f64, p.n_agents as f64);
                    q.seconds_for(p.steps()) * (n * (n - 1.0)) / (n0 * (n0 - 1.0)).max(1.0)
                },
                |q| q.1.seconds_for(p.steps()),
            )
    };
    let per_realization: f64 = sweep.points.iter().map(|p| cost(&p.params)).sum();
    Calibration {
        kernel,
        cpu_seconds: per_realization * sweep.realizations as f64,
        pilots: timed.into_iter().map(|t| t.1).collect(),
        spread,
    }
}

/// Level 0's jobs, and the jobs of a refinement that follows one straight boundary across
/// each plane (a guide between level 0 and the full mesh).
pub fn refine_range(sweep: &Sweep, r: &Refine) -> (u64, u64) {
    let level0 = level0_jobs(sweep, r);
    let (nx, ny) = r.shape;
    // Per level l ≥ 1: the boundary crosses about max(cells per axis) cells of level l − 1;
    // with the halo a strip (2·halo + 1) cells wide is refined, each adding about 3 nodes.
    // On a line the boundary is a point: a strip of (2·halo + 1) intervals, a node each.
    let mut nodes = 0u64;
    for l in 1..=r.levels as u32 {
        let stride = 1usize << (r.levels as u32 - l + 1);
        let (cells, per_cell) = if ny == 1 {
            (1, 1)
        } else {
            (nx.div_ceil(stride).max(ny.div_ceil(stride)) as u64, 3)
        };
        nodes += cells * (2 * r.halo as u64 + 1) * per_cell;
    }
    let line = level0 + nodes * r.planes.len() as u64 * sweep.realizations as u64;
    (level0, line.min(sweep.job_count()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_job_is_read_off_the_pilots_curve_and_extrapolated_at_its_tail_rate() {
        // 1 s of setup, then 1 ms per step for 2048 steps.
        let pilot = Pilot {
            n_agents: 10,
            radius: 1.0,
            seconds_per_step: 3.048 / 2048.0,
            tail_seconds_per_step: 1e-3,
            curve: vec![(1024, 2.024), (2048, 3.048)],
        };
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(pilot.seconds_for(1024), 2.024));
        assert!(close(pilot.seconds_for(1536), 2.536));
        assert!(
            close(pilot.seconds_for(512), 1.012),
            "from (0, 0) to the first mark"
        );
        assert!(close(pilot.seconds_for(10_048), 3.048 + 8.0));
    }

    #[test]
    fn a_pilot_times_a_run_from_its_start_and_prices_longer_runs_above_it() {
        let params = Params {
            n_agents: 20,
            t_end: 100.0,
            ..Params::paper_defaults()
        };
        let (p, spread) = pilot(Kernel::Portable, &params);
        assert!(
            p.steps() > 0 && p.steps() <= params.steps(),
            "{}",
            p.steps()
        );
        assert!(spread >= 0.0 && p.tail_seconds_per_step > 0.0);
        let (a, b) = (p.seconds_for(p.steps()), p.seconds_for(2 * p.steps()));
        assert!(b > a && a > 0.0, "{a} {b}");
    }
}
