//! What a sweep will cost on this machine, before it runs (`flocksweep plan`, and every front
//! end that prints an estimate): a pilot run of each group of points alike but for t_end and
//! window (at most [`MAX_PILOTS`]), with the kernel the sweep would use, on as many threads as
//! the sweep, times the job's own run from its start for a fraction of a second; each job's
//! cost is read off the nearest pilot's curve at its step count, and past the curve's end
//! extrapolated at the rate of its last stretch (far-pair skipping makes later steps cheaper
//! than the first ones once the flock has formed, so the first steps alone overestimate long
//! runs). A refining spec is costed for the jobs of a refinement that follows one straight
//! boundary per plane ([`refine_range`]).

use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use flocksweep_model::params::{PARAMS, ParamValue};
use flocksweep_model::{Event, Kernel, Params, RunOptions, Seeds, run as run_model};

use crate::refine::Refine;
use crate::refine::mesh::level0_jobs;
use crate::spec::Sweep;
use crate::spec::job::canonical_params;
use crate::spec::trajectories::Trajectories;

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
    /// The point it ran, to find the pilot nearest a job.
    params: Params,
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
    /// Estimated CPU seconds of every job of the spec, as the runner runs them: the jobs of
    /// one trajectory (t_end, window and sample_every aside) integrated once, to the longest
    /// ([`Trajectories`]).
    pub cpu_seconds: f64,
    /// The same jobs run apart, each integrating its own trajectory: `cpu_seconds` when no
    /// two jobs share one.
    pub apart_cpu_seconds: f64,
    /// The pilots, by (model, N) then r.
    pub pilots: Vec<Pilot>,
    /// How far the machine moved while the pilots ran: the spread (max − min over the min) of
    /// the estimates that each pass over the pilots alone would have given.
    pub spread: f64,
}

impl Calibration {
    /// CPU seconds of `jobs` of `sweep`'s jobs at the mesh's average cost per job (level 0
    /// samples a refining mesh evenly, so its jobs cost about that).
    pub fn cpu_seconds_of(&self, sweep: &Sweep, jobs: u64) -> f64 {
        self.cpu_seconds / sweep.job_count().max(1) as f64 * jobs as f64
    }
}

/// Most pilot runs of one `plan`: past this many groups of points (alike but for t_end and
/// window), pilots run on a sample of them and the others take the nearest pilot's cost.
pub const MAX_PILOTS: usize = 64;

/// Seconds one repeat of a pilot runs at most (it stops at the first 1024-step mark past
/// this, or at the job's end).
pub const PILOT_SECONDS: f64 = 0.1;

/// Seconds of untimed runs before the pilots: the core's first tenths of a second after
/// idle run slower (a preset of one-step jobs was estimated 60 % higher on its first call
/// than on the next without it).
pub const WARM_UP_SECONDS: f64 = 0.3;

/// Timed repeats of each pilot, in passes over all of them; `plan` takes the least time of
/// each 1024-step stretch, so that a slow moment of a busy machine does not set the estimate.
pub const PILOT_REPEATS: usize = 5;

/// Seconds of CPU time of the calling thread since [`ThreadClock::start`] (where the platform
/// has a per-thread CPU clock; elsewhere wall time): a pilot runs on one thread, and the time
/// the system gives to other programs, or a virtual machine's host to other guests, is not its
/// cost (a busy login node would otherwise inflate the estimate). What it cannot remove is the
/// machine's own speed, which here moves by ±5 % within a minute and by more over an hour.
struct ThreadClock(f64);

impl ThreadClock {
    fn start() -> ThreadClock {
        ThreadClock(Self::now())
    }

    fn seconds(&self) -> f64 {
        Self::now() - self.0
    }

    #[cfg(unix)]
    fn now() -> f64 {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid timespec to write; the clock id is a constant of libc.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        if rc == 0 {
            ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
        } else {
            Self::wall()
        }
    }

    #[cfg(not(unix))]
    fn now() -> f64 {
        Self::wall()
    }

    /// Wall seconds since the first call in this process.
    fn wall() -> f64 {
        static ORIGIN: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
        ORIGIN.get_or_init(Instant::now).elapsed().as_secs_f64()
    }
}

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
    let start = ThreadClock::start();
    let ended = run_model(params, &Seeds::common(0, 0), options, &mut |event| {
        if let Event::Progress { step, .. } = event {
            let t = start.seconds();
            curve.push((step, t));
            if t >= PILOT_SECONDS {
                stop.store(true, Ordering::Relaxed);
            }
        }
    });
    if ended.is_ok() {
        curve.push((params.steps(), start.seconds()));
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
    let start = ThreadClock::start();
    let _ = run_model(
        &p,
        &Seeds::common(0, 0),
        RunOptions::new(kernel),
        &mut |_| {},
    );
    start.seconds() / steps as f64
}

/// One timed run: the cumulative seconds at each 1024-step mark (and at the end).
type Curve = Vec<(u64, f64)>;

/// One pass of a pilot: its timed runs (more than one for a job of a few milliseconds).
type Pass = Vec<Curve>;

/// How one pilot is timed, from a probe of its cost per step.
enum Plan {
    /// A job so large that 1024 steps take longer than a pilot may: this many steps, timed
    /// whole.
    Short(u64),
    /// The job's own run from its start, to the first 1024-step mark past [`PILOT_SECONDS`]
    /// (or its end).
    Curve,
}

/// The probe of `params`: seconds per step without the run's setup (λ2 of G0 and all), as
/// 40 steps less 20, and how the pilot is then timed.
fn probe(kernel: Kernel, params: &Params) -> (f64, Plan) {
    let (t20, t40) = (
        20.0 * short_run(kernel, params, 20),
        40.0 * short_run(kernel, params, 40),
    );
    let probe = ((t40 - t20) / 20.0).max(t40 / 40.0 * 1e-3);
    if probe * 1024.0 > PILOT_SECONDS {
        let steps = ((PILOT_SECONDS / probe) as u64).clamp(1, 1023);
        (probe, Plan::Short(steps))
    } else {
        (probe, Plan::Curve)
    }
}

/// One pass of a pilot: its timed runs. A job that ends well within [`PILOT_SECONDS`] (a
/// run of a few milliseconds, whose timings jitter by tens of per cent) is run again, up to
/// 16 times or a quarter of a pilot's time, so that its least time is a steady one.
fn pass(kernel: Kernel, params: &Params, plan: &Plan) -> Pass {
    if let Plan::Short(steps) = *plan {
        let per_step = short_run(kernel, params, steps);
        return vec![vec![(steps, per_step * steps as f64)]];
    }
    let first = timed_run(kernel, params);
    let ended = first.last().is_some_and(|m| m.0 == params.steps());
    let total = first.last().map_or(0.0, |m| m.1);
    let mut runs = vec![first];
    if ended && total > 0.0 {
        let again = ((PILOT_SECONDS / 4.0 / total) as usize).min(15);
        runs.extend((0..again).map(|_| timed_run(kernel, params)));
    }
    runs
}

/// A pilot from its passes' runs: the least time of each stretch they share, and the spread
/// of the passes (each pass's least total over the stretch, max − min over the min).
fn combine(params: &Params, probe: f64, plan: &Plan, passes: &[Pass]) -> (Pilot, f64) {
    let make = |curve: Vec<(u64, f64)>, per_step: f64, tail: f64| Pilot {
        n_agents: params.n_agents,
        radius: params.radius,
        seconds_per_step: per_step,
        tail_seconds_per_step: tail,
        curve,
        params: params.clone(),
    };
    let runs: Vec<&Vec<(u64, f64)>> = passes.iter().flatten().collect();
    let shared = runs.iter().map(|r| r.len()).min().unwrap_or(0);
    if shared == 0 {
        return (make(Vec::new(), probe, probe), 0.0);
    }
    let spread_at = |i: usize| {
        let least: Vec<f64> = passes
            .iter()
            .map(|p| p.iter().map(|r| r[i].1).fold(f64::INFINITY, f64::min))
            .collect();
        let (lo, hi) = least.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &t| {
            (lo.min(t), hi.max(t))
        });
        (hi - lo) / lo
    };
    if let Plan::Short(steps) = *plan {
        let least = runs.iter().map(|r| r[0].1).fold(f64::INFINITY, f64::min);
        let per_step = least / steps as f64;
        return (make(Vec::new(), per_step, per_step), spread_at(0));
    }
    // Each stretch between marks (the first with the run's setup) at its least time over the
    // runs, and the curve that adds them up.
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
    (
        make(curve, last_s / last_step as f64, tail),
        spread_at(shared - 1),
    )
}

/// The pilot of `params` (N, r and the run it times) alone: [`PILOT_REPEATS`] passes back to
/// back, the least time of each stretch they share, and their spread over it.
pub fn pilot(kernel: Kernel, params: &Params) -> (Pilot, f64) {
    let (probe, plan) = probe(kernel, params);
    let passes: Vec<_> = (0..PILOT_REPEATS)
        .map(|_| pass(kernel, params, &plan))
        .collect();
    combine(params, probe, &plan, &passes)
}

/// Runs `params` untimed, again and again, until `stop` is set (a run in progress stops at
/// its next step).
fn untimed_until(kernel: Kernel, params: &Params, stop: &Arc<AtomicBool>) {
    while !stop.load(Ordering::Relaxed) {
        let options = RunOptions {
            stop: Some(Arc::clone(stop)),
            ..RunOptions::new(kernel)
        };
        let _ = run_model(params, &Seeds::common(0, 0), options, &mut |_| {});
    }
}

/// The [`PILOT_REPEATS`] passes over the pilots, timed on `threads` threads at once (at most
/// one per core): each thread takes the next timing of the queue, pass by pass, so a pilot's
/// repeats lie a pass apart and a slow spell of the machine spoils one timing of many pilots,
/// not every timing of one. The sweep runs a job on every thread, and where cores share caches,
/// memory bandwidth or (on a virtual machine) physical cores, a job runs more slowly while the
/// others are busy; so every thread first runs [`WARM_UP_SECONDS`] untimed (which also wakes
/// the cores from idle), and a thread whose queue is empty keeps running untimed until the last
/// timing is done: every timing sees the machine as loaded as the sweep will. (On the 2-core
/// development machine the quick preset took 77.8 CPU-s on one thread and 79.6 on two: little
/// there.) It also makes `plan` as many times faster as it has threads. Result: per pilot, its
/// passes' runs, in pass order.
fn loaded_passes(
    kernel: Kernel,
    chosen: &[((u8, usize), Params)],
    probes: &[(f64, Plan)],
    threads: usize,
) -> Vec<Vec<Pass>> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.clamp(1, cores);
    let tasks: Vec<(usize, usize)> = (0..PILOT_REPEATS)
        .flat_map(|k| (0..chosen.len()).map(move |i| (k, i)))
        .collect();
    let next = AtomicUsize::new(0);
    let left = AtomicUsize::new(tasks.len());
    let (warm, fill) = (
        Arc::new(AtomicBool::new(false)),
        Arc::new(AtomicBool::new(false)),
    );
    let done: Mutex<Vec<(usize, usize, Pass)>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        scope.spawn(|| {
            let start = Instant::now();
            while start.elapsed().as_secs_f64() < WARM_UP_SECONDS {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            warm.store(true, Ordering::Relaxed);
            while left.load(Ordering::Acquire) > 0 {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            fill.store(true, Ordering::Relaxed);
        });
        for t in 0..threads {
            let (next, left, done, warm, fill, tasks) = (&next, &left, &done, &warm, &fill, &tasks);
            scope.spawn(move || {
                untimed_until(kernel, &chosen[t % chosen.len()].1, warm);
                while let Some(&(k, i)) = tasks.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let runs = pass(kernel, &chosen[i].1, &probes[i].1);
                    done.lock().expect("no timing panics").push((k, i, runs));
                    left.fetch_sub(1, Ordering::Release);
                }
                untimed_until(kernel, &chosen[t % chosen.len()].1, fill);
            });
        }
    });
    let mut done = done.into_inner().expect("no timing panics");
    done.sort_unstable_by_key(|d| (d.1, d.0));
    let mut passes: Vec<Vec<Pass>> = vec![Vec::new(); chosen.len()];
    for (_, i, runs) in done {
        passes[i].push(runs);
    }
    passes
}

/// What a pilot stands for, with its r: jobs of one model, N and r cost about the same per
/// step.
fn pilot_kind(p: &Params) -> (u8, usize) {
    (p.model as u8, p.n_agents)
}

/// Calibrates the cost of `sweep` on this machine with `kernel`: each point's cost read off
/// the pilot of its (model, N, r), run on the point of that group with the most steps (so
/// that its curve covers as much of the group's runs as it can), on `threads` threads at once
/// as the sweep would load the machine (at most one per core: see [`loaded_passes`]).
pub fn calibrate(sweep: &Sweep, kernel: Kernel, threads: usize) -> Calibration {
    // Per distinct point but for t_end and window (what sets the cost of a step): (model, N),
    // r, and the point of the group with the most steps.
    let mut groups: Vec<((u8, usize), f64, usize)> = Vec::new();
    let mut index = std::collections::HashMap::new();
    for (i, p) in sweep.points.iter().enumerate() {
        let kind = pilot_kind(&p.params);
        match index.entry(canonical_params(&per_step(&p.params))) {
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
    // Past MAX_PILOTS groups, a sample of them that a grid's regular order cannot alias (a
    // stride through a K × r grid would pick one K only): the groups of least hash of their
    // point. Then by (model, N) and r, to print.
    if groups.len() > MAX_PILOTS {
        let hash = |i: usize| {
            use std::hash::{Hash, Hasher};
            let mut h = std::collections::hash_map::DefaultHasher::new();
            canonical_params(&sweep.points.params(i)).hash(&mut h);
            h.finish()
        };
        groups.sort_by_cached_key(|g| hash(g.2));
        groups.truncate(MAX_PILOTS);
    }
    groups.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(&b.2)));
    let chosen: Vec<((u8, usize), Params)> = groups
        .iter()
        .map(|&(kind, _, i)| (kind, sweep.points.params(i)))
        .collect();
    if chosen.is_empty() {
        return Calibration {
            kernel,
            cpu_seconds: 0.0,
            apart_cpu_seconds: 0.0,
            pilots: Vec::new(),
            spread: 0.0,
        };
    }
    let probes: Vec<(f64, Plan)> = chosen.iter().map(|c| probe(kernel, &c.1)).collect();
    let passes = loaded_passes(kernel, &chosen, &probes, threads);
    let pilots_of = |passes_of: &dyn Fn(&[Pass]) -> Vec<Pass>| {
        chosen
            .iter()
            .zip(&probes)
            .zip(&passes)
            .map(|((c, (probe, plan)), runs)| {
                (c.0, combine(&c.1, *probe, plan, &passes_of(runs)).0)
            })
            .collect::<Vec<_>>()
    };
    let timed = pilots_of(&|runs| runs.to_vec());
    let nearest = nearest_pilots(sweep, &timed);
    let trajectories = Trajectories::of(sweep);
    // What each pass alone would have said: how far the machine moved while `plan` ran.
    let alone: Vec<f64> = (0..PILOT_REPEATS)
        .map(|k| {
            let pilots = pilots_of(&|runs| runs[k..=k].to_vec());
            cpu_seconds(sweep, &nearest, &pilots, Some(&trajectories))
        })
        .collect();
    let (lo, hi) = alone.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &t| {
        (lo.min(t), hi.max(t))
    });
    Calibration {
        kernel,
        cpu_seconds: cpu_seconds(sweep, &nearest, &timed, Some(&trajectories)),
        apart_cpu_seconds: cpu_seconds(sweep, &nearest, &timed, None),
        pilots: timed.into_iter().map(|t| t.1).collect(),
        spread: if lo > 0.0 { (hi - lo) / lo } else { 0.0 },
    }
}

/// `p` with what sets only how many steps a run takes and which it samples (t_end, window)
/// at a fixed value: two points with the same `per_step` cost the same per step.
fn per_step(p: &Params) -> Params {
    Params {
        t_end: 1.0,
        window: 0.0,
        ..p.clone()
    }
}

/// How far apart two points are for their cost per step: the squared differences of their
/// real parameters (t_end and window aside), each over its range in the sweep, plus one per
/// other parameter that differs.
fn distance(a: &Params, b: &Params, ranges: &[(usize, f64)]) -> f64 {
    let (a, b) = (per_step(a), per_step(b));
    PARAMS
        .iter()
        .enumerate()
        .map(|(row, def)| match (def.get(&a), def.get(&b)) {
            (ParamValue::Real(x), ParamValue::Real(y)) => {
                let range = ranges.iter().find(|r| r.0 == row).map_or(0.0, |r| r.1);
                if range > 0.0 {
                    ((x - y) / range).powi(2)
                } else {
                    0.0
                }
            }
            (x, y) => f64::from(u8::from(x != y)),
        })
        .sum()
}

/// For each point of `sweep`, the pilot of the same (model, N) nearest to it ([`distance`]),
/// or None where no pilot has its (model, N). Every pass prices the same pilots' points, so
/// this is found once.
fn nearest_pilots(sweep: &Sweep, timed: &[((u8, usize), Pilot)]) -> Vec<Option<usize>> {
    // Each real parameter's range over the sweep.
    let mut bounds: Vec<(usize, f64, f64)> = Vec::new();
    for p in sweep.points.iter() {
        for (row, def) in PARAMS.iter().enumerate() {
            if let ParamValue::Real(x) = def.get(&p.params) {
                match bounds.iter_mut().find(|b| b.0 == row) {
                    Some(b) => (b.1, b.2) = (b.1.min(x), b.2.max(x)),
                    None => bounds.push((row, x, x)),
                }
            }
        }
    }
    let ranges: Vec<(usize, f64)> = bounds.iter().map(|b| (b.0, b.2 - b.1)).collect();
    sweep
        .points
        .iter()
        .map(|p| {
            let kind = pilot_kind(&p.params);
            (0..timed.len())
                .filter(|&q| timed[q].0 == kind)
                .min_by(|&a, &b| {
                    distance(&timed[a].1.params, &p.params, &ranges).total_cmp(&distance(
                        &timed[b].1.params,
                        &p.params,
                        &ranges,
                    ))
                })
        })
        .collect()
}

/// Estimated CPU seconds of every job of `sweep`, each read off its pilot in `nearest`: with
/// `shared`, the jobs of one trajectory cost one integration to the longest of them (read
/// off that longest job's pilot); without, each job its own.
fn cpu_seconds(
    sweep: &Sweep,
    nearest: &[Option<usize>],
    timed: &[((u8, usize), Pilot)],
    shared: Option<&Trajectories>,
) -> f64 {
    let cost = |p: &Params, q: Option<usize>| match q {
        Some(q) => timed[q].1.seconds_for(p.steps()),
        None => {
            // No pilot of this N (more than MAX_PILOTS groups): scale by pairs.
            let q = &timed[0].1;
            let (n0, n) = (q.n_agents as f64, p.n_agents as f64);
            q.seconds_for(p.steps()) * (n * (n - 1.0)) / (n0 * (n0 - 1.0)).max(1.0)
        }
    };
    let points: Vec<Params> = sweep.points.iter().map(|p| p.params).collect();
    let per_realization: f64 = match shared.filter(|t| t.any_shared()) {
        None => points.iter().zip(nearest).map(|(p, q)| cost(p, *q)).sum(),
        Some(t) => {
            // Per trajectory, its longest point.
            let mut longest: std::collections::BTreeMap<usize, usize> = Default::default();
            for (i, p) in points.iter().enumerate() {
                let e = longest.entry(t.first_point(i)).or_insert(i);
                if p.steps() > points[*e].steps() {
                    *e = i;
                }
            }
            longest
                .values()
                .map(|&i| cost(&points[i], nearest[i]))
                .sum()
        }
    };
    per_realization * sweep.realizations as f64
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
            params: Params::paper_defaults(),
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
    fn one_pilot_per_point_but_t_end_and_window_on_its_longest_job_nearest_each_job() {
        let spec = "version = 1\nname = \"p\"\nrealizations = 2\n[model]\nn = 12\n\
                    [grid]\nk = [0.0, 1.0]\nt_end = [0.5, 1.0]\nwindow = [0.2, 0.4]\n";
        let sweep = Sweep::from_str(spec, "p.toml").unwrap();
        let cal = calibrate(&sweep, Kernel::Portable, 2);
        assert_eq!(cal.pilots.len(), 2, "one per K");
        for p in &cal.pilots {
            assert_eq!(p.params.t_end, 1.0, "the group's longest job");
            assert_eq!(
                p.steps(),
                p.params.steps(),
                "a short job is timed to its end"
            );
        }
        assert!(cal.pilots[0].params.coupling != cal.pilots[1].params.coupling);
        // Each job read off its own K's pilot: the sum over jobs, by hand.
        let by_hand: f64 = sweep
            .points
            .iter()
            .map(|pt| {
                let q = cal
                    .pilots
                    .iter()
                    .find(|q| q.params.coupling == pt.params.coupling);
                q.unwrap().seconds_for(pt.params.steps())
            })
            .sum::<f64>()
            * 2.0;
        assert!(
            (cal.apart_cpu_seconds - by_hand).abs() <= 1e-12 * by_hand,
            "{cal:?}"
        );
        // As the runner runs them: per K and realization, one integration to t_end = 1, read
        // at both t_end and both windows.
        let shared: f64 = cal
            .pilots
            .iter()
            .map(|q| q.seconds_for(q.params.steps()))
            .sum::<f64>()
            * 2.0;
        assert!(
            (cal.cpu_seconds - shared).abs() <= 1e-12 * shared,
            "{cal:?}"
        );
        assert!(cal.cpu_seconds < cal.apart_cpu_seconds);
        assert!(cal.spread >= 0.0);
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
