//! What a sweep will cost on this machine, before it runs (`flocksweep plan`, and every front
//! end that prints an estimate): pilot runs time a step of each (model, N, r) with the kernel
//! the sweep would use, and the jobs' steps scale them up. A refining spec is costed for the
//! jobs of a refinement that follows one straight boundary per plane ([`refine_range`]).

use std::time::Instant;

use flocksweep_model::{Kernel, Params, RunOptions, Seeds, run as run_model};

use crate::refine::Refine;
use crate::refine::mesh::level0_jobs;
use crate::spec::Sweep;

/// One pilot run's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pilot {
    /// Its N.
    pub n_agents: usize,
    /// Its r.
    pub radius: f64,
    /// Seconds per step of a whole run (pair loop, skipping, sampling and all).
    pub seconds_per_step: f64,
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
    /// The largest spread (max − min over the median) of a pilot's repeats.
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

/// Steps of a pilot run at most (about 10 ms at N = 100; the share of tiles the default
/// skips is set within the first thousand steps of a Fig. 5 run, see docs/PERFORMANCE.md).
pub const PILOT_STEPS: u64 = 2000;

/// Timed repeats of each pilot; `plan` takes their median, so that one slow moment of a busy
/// machine does not set the estimate.
pub const PILOT_REPEATS: usize = 5;

/// One pilot: seconds per step of a whole run (pair loop, skipping, sampling and all) of
/// `params`, measured on this machine over up to [`PILOT_STEPS`] steps and about a tenth of a
/// second, from the job's own start (its packed initial condition, as the jobs run): the
/// median of [`PILOT_REPEATS`] timings, and their spread (max − min) over the median.
pub fn seconds_per_step(kernel: Kernel, params: &Params) -> (f64, f64) {
    let time = |steps: u64| {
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
        start.elapsed().as_secs_f64()
    };
    let probe = time(20).max(1e-6) / 20.0;
    let steps = ((0.1 / probe) as u64).clamp(20, PILOT_STEPS.min(params.steps().max(20)));
    let mut timings: Vec<f64> = (0..PILOT_REPEATS)
        .map(|_| time(steps) / steps as f64)
        .collect();
    timings.sort_by(f64::total_cmp);
    let median = timings[PILOT_REPEATS / 2];
    (median, (timings[PILOT_REPEATS - 1] - timings[0]) / median)
}

/// What a pilot stands for, with its r: jobs of one model, N and r cost about the same per
/// step.
fn pilot_kind(p: &Params) -> (u8, usize) {
    (p.model as u8, p.n_agents)
}

/// Calibrates the cost of `sweep` on this machine with `kernel`: each point's steps times the
/// cost of a step measured in a short pilot run of the first point of its (model, N, r).
pub fn calibrate(sweep: &Sweep, kernel: Kernel) -> Calibration {
    // (model, N), r and the first point of each distinct (model, N, r), in that order.
    let mut groups: Vec<((u8, usize), f64, usize)> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (i, p) in sweep.points.iter().enumerate() {
        let kind = pilot_kind(&p.params);
        if seen.insert((kind, p.params.radius.to_bits())) {
            groups.push((kind, p.params.radius, i));
        }
    }
    groups.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let every = groups.len().div_ceil(MAX_PILOTS).max(1);
    // (model, N), r and (seconds per step, spread of the repeats) of each pilot.
    type Timed = ((u8, usize), f64, (f64, f64));
    let timed: Vec<Timed> = groups
        .iter()
        .step_by(every)
        .map(|&(kind, r, i)| (kind, r, seconds_per_step(kernel, &sweep.points.params(i))))
        .collect();
    let spread = timed.iter().map(|t| t.2.1).fold(0.0, f64::max);
    let pilots: Vec<((u8, usize), f64, f64)> = timed
        .iter()
        .map(|&(kind, r, (s, _))| (kind, r, s))
        .collect();
    // The pilot of the same (model, N) nearest in r.
    let cost = |p: &Params| {
        let kind = pilot_kind(p);
        pilots
            .iter()
            .filter(|q| q.0 == kind)
            .min_by(|a, b| (a.1 - p.radius).abs().total_cmp(&(b.1 - p.radius).abs()))
            .map_or_else(
                || {
                    // No pilot of this N (more than MAX_PILOTS groups): scale by pairs.
                    let q = &pilots[0];
                    let (n0, n) = (q.0.1 as f64, p.n_agents as f64);
                    q.2 * (n * (n - 1.0)) / (n0 * (n0 - 1.0)).max(1.0)
                },
                |q| q.2,
            )
    };
    let per_realization: f64 = sweep
        .points
        .iter()
        .map(|p| p.params.steps() as f64 * cost(&p.params))
        .sum();
    Calibration {
        kernel,
        cpu_seconds: per_realization * sweep.realizations as f64,
        pilots: pilots
            .iter()
            .map(|q| Pilot {
                n_agents: q.0.1,
                radius: q.1,
                seconds_per_step: q.2,
            })
            .collect(),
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
