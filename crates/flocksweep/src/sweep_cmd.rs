//! `flocksweep sweep`, `plan`, `status` and `merge`.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant, SystemTime};

use anyhow::{Context, anyhow};
use clap::Args;
use flocksweep_model::{Kernel, Neighbours, Params, RunOptions, Seeds, run as run_model};
use flocksweep_sweep::estimate;
use flocksweep_sweep::finalize::{MergeError, RunInfo, merge as merge_folder};
use flocksweep_sweep::frontend::{BATCH_SIZE, CHECKPOINT_EVERY_S, default_out, default_threads};
use flocksweep_sweep::mesh::level0_jobs;
use flocksweep_sweep::overview::{Axis, Overview};
use flocksweep_sweep::refine::{Refine, Rule};
use flocksweep_sweep::session::{Session, SessionEvent, SessionObserver, SessionOptions, Stopper};
use flocksweep_sweep::status::{refine_status, status as read_status};
use flocksweep_sweep::store::StoreError;
use flocksweep_sweep::{FaultInjection, Outcome, RunnerEvent, Shard, Sweep};

use crate::exit::{self, bad};
use crate::hints;
use crate::progress::{ProgressMode, SweepProgress};
use crate::{KernelChoice, tool_info};
use flocksweep_sweep::status::format_secs;

/// Flags of `flocksweep sweep`.
#[derive(Debug, Args)]
pub(crate) struct SweepArgs {
    /// The sweep spec (TOML).
    pub spec: PathBuf,
    /// Output folder [default: results/<name>/].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Worker threads [default: $SLURM_CPUS_PER_TASK, else every core].
    #[arg(long, value_name = "N", value_parser = exit::at_least_one::<usize>())]
    pub threads: Option<usize>,
    /// Move an existing, incompatible output folder aside and start over.
    #[arg(long)]
    pub force: bool,
    /// Run only shard I of N (counted from 1) [default: from $SLURM_ARRAY_TASK_ID, else 1/1].
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Seconds between checkpoints while jobs finish.
    #[arg(long, value_name = "SECS", default_value_t = CHECKPOINT_EVERY_S)]
    pub checkpoint_every: f64,
    /// Also checkpoint whenever this many finished jobs are waiting.
    #[arg(long, value_name = "JOBS", default_value_t = BATCH_SIZE)]
    pub batch_size: usize,
    /// Progress display on stderr.
    #[arg(long, value_enum, default_value = "auto")]
    pub progress: ProgressMode,
    /// Compiled pair loop.
    #[arg(long, value_enum, default_value = "auto", env = "FLOCKSWEEP_KERNEL")]
    pub kernel: KernelChoice,
    /// Neighbour search of the flocking step: `auto` (skip the tiles of agents that cannot
    /// interact) and `all-pairs` (every pair, every step: the reference) give the same bits;
    /// `cells` (the cell list) sums in another order.
    #[arg(long, default_value = "auto", env = "FLOCKSWEEP_NEIGHBOURS")]
    pub neighbours: Neighbours,
    /// Do not draw the default figures into DIR/figures/ when the sweep is complete.
    #[arg(long)]
    pub no_plot: bool,
    /// Refuse the sweep up front if one job's estimated peak memory is over SIZE (e.g. 8G,
    /// 500MB, 2GiB) [default: half the machine's memory].
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    pub max_memory: Option<u64>,
    /// A refining spec: run only the current level (this shard's share), then stop; the
    /// next run decides the next level (what `flocksweep slurm`'s array tasks do).
    #[arg(long)]
    pub one_level: bool,
}

/// Parses `--max-memory`.
pub(crate) fn parse_size(text: &str) -> Result<u64, String> {
    estimate::parse_bytes(text)
}

/// The memory budget of one job: the flag, else half the machine's memory.
pub(crate) fn budget(flag: Option<u64>) -> u64 {
    flag.unwrap_or_else(estimate::default_budget)
}

/// Flags of `flocksweep plan`.
#[derive(Debug, Args)]
pub(crate) struct PlanArgs {
    /// The sweep spec (TOML), or a sweep folder (its spec.toml; a refining sweep's levels
    /// so far, and the rest extrapolated from them).
    pub spec: PathBuf,
    /// Threads to estimate the wall time for [default: every core].
    #[arg(long, value_name = "N", value_parser = exit::at_least_one::<usize>())]
    pub threads: Option<usize>,
    /// Skip the calibration run and print the job count only.
    #[arg(long)]
    pub no_calibrate: bool,
    /// The memory budget the largest job is checked against [default: half the machine's
    /// memory].
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    pub max_memory: Option<u64>,
}

/// Flags of `flocksweep status`.
#[derive(Debug, Args)]
pub(crate) struct StatusArgs {
    /// A sweep output folder.
    pub dir: PathBuf,
}

/// Flags of `flocksweep merge`.
#[derive(Debug, Args)]
pub(crate) struct MergeArgs {
    /// A sweep output folder written by one or more shards.
    pub dir: PathBuf,
}

fn load_spec(path: &Path) -> anyhow::Result<Sweep> {
    Sweep::from_file(path).map_err(bad)
}

/// The thread count: the flag (at least 1: clap checks it), else $SLURM_CPUS_PER_TASK, else
/// every core.
fn threads(flag: Option<usize>) -> anyhow::Result<usize> {
    Ok(flag.unwrap_or_else(default_threads))
}

/// The shard: the flag, else the Slurm array task, else the whole sweep.
fn shard(flag: Option<&str>) -> anyhow::Result<Shard> {
    if let Some(text) = flag {
        return Shard::parse(text).map_err(|e| bad(anyhow!("--shard {e}")));
    }
    let var = |name: &str| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.trim().parse::<u32>().ok())
    };
    let Some(task) = var("SLURM_ARRAY_TASK_ID") else {
        return Ok(Shard::WHOLE);
    };
    let min = var("SLURM_ARRAY_TASK_MIN").unwrap_or(0);
    let count = var("SLURM_ARRAY_TASK_COUNT")
        .or_else(|| var("SLURM_ARRAY_TASK_MAX").map(|max| max - min + 1))
        .ok_or_else(|| bad(anyhow!("SLURM_ARRAY_TASK_ID is set but not SLURM_ARRAY_TASK_COUNT or _MAX: pass --shard I/N")))?;
    let index = task.checked_sub(min).map(|i| i + 1).filter(|&i| i <= count);
    let index = index.ok_or_else(|| {
        bad(anyhow!(
            "SLURM_ARRAY_TASK_ID {task} is outside {min}..{min}+{count}"
        ))
    })?;
    Ok(Shard { index, count })
}

/// The session's options from the flags; every flag is checked before anything is written.
fn session_options(args: &SweepArgs, sweep: &Sweep) -> anyhow::Result<SessionOptions> {
    let kernel = args.kernel.resolve()?;
    let threads = threads(args.threads)?;
    let shard = shard(args.shard.as_deref())?;
    if !(args.checkpoint_every.is_finite() && args.checkpoint_every > 0.0) {
        return Err(bad(anyhow!(
            "--checkpoint-every {}: give a positive number of seconds",
            args.checkpoint_every
        )));
    }
    let out = args.out.clone().unwrap_or_else(|| default_out(sweep));
    let spec_name = args.spec.display().to_string();
    Ok(SessionOptions {
        force: args.force,
        budget: budget(args.max_memory),
        threads,
        kernel,
        neighbours: args.neighbours,
        checkpoint_interval: Duration::from_secs_f64(args.checkpoint_every),
        batch_size: args.batch_size,
        shard,
        one_level: args.one_level,
        // FLOCKSWEEP_FAIL_AFTER_CHECKPOINTS: the e2e tests' way to simulate a full disk.
        faults: FaultInjection::from_env(),
        ..SessionOptions::new(out, &spec_name, tool_info())
    })
}

/// The command line's view of a session: the progress display draws and prints its events,
/// and the figures are drawn unless `--no-plot`.
struct CliObserver<'a> {
    progress: &'a SweepProgress,
    plot: bool,
}

impl SessionObserver for CliObserver<'_> {
    fn event(&self, event: SessionEvent) {
        self.progress.event(&event);
    }

    fn figures(&self, dir: &Path) -> Result<Vec<PathBuf>, String> {
        if !self.plot {
            return Ok(Vec::new());
        }
        flocksweep_plot::default_figures(dir).map_err(|e| format!("{e:#}"))
    }
}

/// The first SIGINT or SIGTERM stops starting jobs (running ones finish and are saved); the
/// second abandons them.
fn stop_on_signals(stopper: Stopper) -> anyhow::Result<()> {
    let signals = AtomicU32::new(0);
    ctrlc::set_handler(move || {
        if signals.fetch_add(1, Ordering::SeqCst) == 0 {
            stopper.stop();
            eprintln!(
                "\nstopping: running jobs finish and are saved (signal again to abandon them)"
            );
        } else {
            stopper.abandon();
        }
    })
    .context("cannot install the signal handler")
}

/// Runs `flocksweep sweep`: a sweep session, drawn by the progress display.
pub(crate) fn sweep(args: SweepArgs) -> anyhow::Result<u8> {
    let sweep = load_spec(&args.spec)?;
    let options = session_options(&args, &sweep)?;
    let progress = SweepProgress::new(args.progress);
    let observer = CliObserver {
        progress: &progress,
        plot: !args.no_plot,
    };
    let session = Session::prepare(sweep, options, &observer).map_err(hints::session)?;
    stop_on_signals(session.stopper())?;
    let ended = session.run(&observer);
    progress.finish();
    let ended = ended.map_err(hints::session)?;
    Ok(report_end(&args, &session, &ended.outcome))
}

/// What the command says when a session has ended, and its exit code.
fn report_end(args: &SweepArgs, session: &Session, outcome: &Outcome) -> u8 {
    let (dir, shard) = (session.dir().display(), session.shard());
    let refining = session.sweep().refine.is_some();
    if outcome.interrupted {
        let out = args
            .out
            .as_ref()
            .map_or(String::new(), |o| format!(" --out {}", o.display()));
        eprintln!(
            "interrupted: {} of {} jobs saved in {dir}; resume with: flocksweep sweep {}{out}",
            outcome.done,
            outcome.total,
            args.spec.display(),
        );
        return exit::INTERRUPTED;
    }
    if outcome.finalized {
        // The final files and figures are the session's events, printed already.
    } else if refining && shard.is_whole() {
        eprintln!(
            "level done (--one-level): run the same command again for the next level; the \
             diagram so far is in {}",
            session.dir().join("mesh.parquet").display()
        );
    } else if refining {
        eprintln!(
            "shard {}/{} done with its share of the current level; when every shard is done, run the same command again for the next level (or `flocksweep merge {dir}` once every level is done)",
            shard.index, shard.count,
        );
    } else {
        eprintln!(
            "shard {}/{} done; when every shard is done: flocksweep merge {dir}",
            shard.index, shard.count,
        );
    }
    if outcome.failed > 0 {
        exit::JOBS_FAILED
    } else {
        exit::OK
    }
}

/// Most pilot runs of one `plan`: past this many distinct (model, N, r), pilots are spread
/// evenly over them and the others take the nearest pilot's cost.
const MAX_PILOTS: usize = 64;

/// Steps of a pilot run at most (about 10 ms at N = 100; the share of tiles the default
/// skips is set within the first thousand steps of a Fig. 5 run, see docs/PERFORMANCE.md).
const PILOT_STEPS: u64 = 2000;

/// Timed repeats of each pilot; `plan` takes their median, so that one slow moment of a busy
/// machine does not set the estimate.
const PILOT_REPEATS: usize = 5;

/// One pilot: seconds per step of a whole run (pair loop, skipping, sampling and all) of
/// `params`, measured on this machine over up to [`PILOT_STEPS`] steps and about a tenth of a
/// second, from the job's own start (its packed initial condition, as the jobs run): the
/// median of [`PILOT_REPEATS`] timings, and their spread (max − min) over the median.
fn seconds_per_step(kernel: Kernel, params: &Params) -> (f64, f64) {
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

/// Estimated CPU seconds of every job: each point's steps times the cost of a step measured
/// in a short pilot run of the first point of its (model, N, r); with the pilots (N, r and
/// seconds per step) and the largest spread of a pilot's repeats.
fn estimate_cpu_seconds(sweep: &Sweep, kernel: Kernel) -> (f64, Vec<(usize, f64, f64)>, f64) {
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
    let shown = pilots.iter().map(|q| (q.0.1, q.1, q.2)).collect();
    (per_realization * sweep.realizations as f64, shown, spread)
}

/// A number as `plan` prints it: 1e-5 rather than 0.00001, 1.2 rather than the
/// 1.2000000000000002 a `range` axis computes (12 decimals at most); text as it is.
fn readable(text: &str) -> String {
    let Ok(x) = text.parse::<f64>() else {
        return text.to_string();
    };
    if x.fract() == 0.0 && x.abs() < 1e15 {
        return text.to_string();
    }
    if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) {
        return format!("{x:e}");
    }
    let fixed = format!("{x:.12}");
    fixed
        .trim_end_matches('0')
        .trim_end_matches('.')
        .to_string()
}

/// The spec `plan` reads, and the folder when it was given one.
fn plan_source(path: &Path) -> anyhow::Result<(Option<PathBuf>, PathBuf)> {
    if !path.is_dir() {
        return Ok((None, path.to_path_buf()));
    }
    let spec = path.join("spec.toml");
    if !spec.is_file() {
        return Err(bad(anyhow!(
            "{}: not a sweep folder (no spec.toml): give a spec, or the folder that \
             `flocksweep sweep SPEC --out DIR` wrote",
            path.display()
        )));
    }
    Ok((Some(path.to_path_buf()), spec))
}

/// Runs `flocksweep plan`: the spec's overview, a refining spec's levels, then the
/// calibrated cost.
pub(crate) fn plan(args: PlanArgs) -> anyhow::Result<u8> {
    let (folder, spec) = plan_source(&args.spec)?;
    let sweep = load_spec(&spec)?;
    let threads = threads(args.threads)?;
    print_overview(&Overview::of(&sweep), budget(args.max_memory));
    let refine = sweep.refine.as_ref().map(|r| print_refine(&sweep, r));
    if let (Some(dir), Some(r)) = (&folder, &sweep.refine) {
        print_folder_levels(dir, &sweep, r, threads)?;
    }
    if !args.no_calibrate {
        print_calibration(&sweep, threads, refine);
    }
    Ok(exit::OK)
}

/// Prints the overview: name, axes, points, realizations, jobs, the largest job against the
/// memory budget.
fn print_overview(o: &Overview, budget: u64) {
    println!("sweep {:?}: {}", o.name, o.description);
    print_axes(&o.axes);
    let plural = if o.cases == 1 { "" } else { "s" };
    println!("points: {} ({} case{plural})", o.points, o.cases);
    println!(
        "realizations: {} ({}, seed {})",
        o.realizations,
        match o.seeding {
            flocksweep_sweep::Seeding::Common =>
                "common random numbers: every point runs realization k from the same streams",
            flocksweep_sweep::Seeding::Independent =>
                "independent seeding: every point draws its own streams",
        },
        o.seed
    );
    println!("jobs: {}", o.jobs);
    if let Some(e) = &o.largest {
        println!("largest job: {e}");
        println!(
            "memory budget per job: {} ({})",
            estimate::format_bytes(budget as f64),
            if e.peak_bytes > budget as f64 {
                "OVER: `flocksweep sweep` refuses this spec"
            } else {
                "within"
            }
        );
    }
}

/// Prints the calibration runs and the estimated cost (for a refining spec, with level 0's
/// jobs and the one-line guide of [`refine_range`]).
fn print_calibration(sweep: &Sweep, threads: usize, refine: Option<(u64, u64)>) {
    let kernel = Kernel::detect();
    let (cpu_s, pilots, spread) = estimate_cpu_seconds(sweep, kernel);
    let mut ns: Vec<usize> = pilots.iter().map(|p| p.0).collect();
    ns.dedup();
    for n in ns {
        let of_n: Vec<&(usize, f64, f64)> = pilots.iter().filter(|p| p.0 == n).collect();
        let (lo, hi) = of_n.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
            (lo.min(p.2), hi.max(p.2))
        });
        // r to four decimals (a linspace value like 4.954545454545455 reads as 4.9545).
        let short = |r: f64| {
            format!("{:.4}", r)
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_string()
        };
        let (r0, r1) = (short(of_n[0].1), short(of_n[of_n.len() - 1].1));
        let rs = if of_n.len() == 1 {
            format!("r = {r0}")
        } else {
            format!("r = {r0} … {r1}")
        };
        println!(
            "calibration ({} kernel, N = {n}): {} pilot run{} ({rs}, from the jobs' start): {:.2} to {:.2} µs per step",
            kernel.name(),
            of_n.len(),
            if of_n.len() == 1 { "" } else { "s" },
            lo * 1e6,
            hi * 1e6
        );
    }
    println!(
        "calibration noise: each pilot is the median of {PILOT_REPEATS} timings, which spread by up \
         to {:.0} % of it{}",
        100.0 * spread,
        if spread > 0.25 {
            " (a busy machine: run plan again when it is idle)"
        } else {
            ""
        }
    );
    let on = format!("on {threads} thread{}", if threads == 1 { "" } else { "s" });
    match refine {
        None => println!(
            "estimated cost: {:.2} CPU-hours; {} {on}",
            cpu_s / 3600.0,
            format_secs(cpu_s / threads as f64),
        ),
        Some((level0, line)) => {
            // Level 0 samples the mesh evenly, so a job costs about the mesh's average.
            let per_job = cpu_s / sweep.job_count().max(1) as f64;
            let wall = |jobs: u64| format_secs(per_job * jobs as f64 / threads as f64);
            println!(
                "estimated cost: about {:.2} CPU-hours; {} {on} for about {line} jobs, if each \
                 plane holds one boundary line (level 0 alone: {level0} jobs, {}; the full mesh: \
                 {} jobs, {}); once level 0 or 1 is done, `flocksweep plan DIR` extrapolates \
                 from the folder",
                per_job * line as f64 / 3600.0,
                wall(line),
                wall(level0),
                sweep.job_count(),
                wall(sweep.job_count())
            );
        }
    }
}

/// Prints a spec's axes with their values (all of them when few, else the ends).
fn print_axes(axes: &[Axis]) {
    println!("axes (expansion order, last fastest):");
    for axis in axes {
        let mut distinct: Vec<String> = axis
            .values
            .iter()
            .map(|v| readable(&v.to_string()))
            .collect();
        distinct.sort();
        distinct.dedup();
        let shown = if distinct.len() <= 6 {
            distinct.join(", ")
        } else {
            format!(
                "{} … {}",
                readable(&axis.first.to_string()),
                readable(&axis.last.to_string())
            )
        };
        println!("  {:<12} {:>6} values: {shown}", axis.name, distinct.len());
    }
}

/// Prints what a refining spec will compute and returns level 0's jobs and the one-line
/// guide (see [`refine_range`]).
fn print_refine(sweep: &Sweep, r: &Refine) -> (u64, u64) {
    let range = refine_range(sweep, r);
    let (shape, what) = match r.axes.as_slice() {
        [a] => (format!("{a} ({} values)", r.shape.0), "line"),
        _ => (
            format!(
                "{} × {} ({} × {} values)",
                r.axes[0], r.axes[1], r.shape.0, r.shape.1
            ),
            "plane",
        ),
    };
    println!(
        "refine: {shape}, {} {what}{}, levels 0 to {}, halo {}, split {}, on {}",
        r.planes.len(),
        if r.planes.len() == 1 { "" } else { "s" },
        r.levels,
        r.halo,
        r.split.name(),
        r.criteria
            .iter()
            .map(|c| {
                let (rule, x) = match c.rule {
                    Rule::Threshold(t) => ("threshold", t),
                    Rule::Delta(d) => ("delta", d),
                    Rule::Tolerance(t) => ("tolerance", t),
                };
                let conf = c.confidence.map_or(String::new(), |p| {
                    format!(", confidence {}", readable(&p.to_string()))
                });
                format!("{} ({rule} {}{conf})", c.obs, readable(&x.to_string()))
            })
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "  level 0 jobs: {} ({:.1} % of the full mesh's {} jobs)",
        range.0,
        100.0 * range.0 as f64 / sweep.job_count() as f64,
        sweep.job_count()
    );
    println!(
        "  estimated jobs: {} to {} (one boundary {}: about {}; every cell refined: {})",
        range.0,
        sweep.job_count(),
        if what == "line" {
            "point on each line"
        } else {
            "line across each plane"
        },
        range.1,
        sweep.job_count()
    );
    range
}

/// `plan DIR` on a refining sweep's folder: the levels finished and decided, the rest
/// extrapolated from them ([`flocksweep_sweep::mesh::Plan::extrapolate`]), and the time left
/// at the folder's own CPU time per finished job.
fn print_folder_levels(
    dir: &Path,
    sweep: &Sweep,
    r: &Refine,
    threads: usize,
) -> anyhow::Result<()> {
    let collected = flocksweep_sweep::finalize::collect_records(sweep, dir, &|_| {})
        .with_context(|| format!("{}: reading the checkpoints", dir.display()))?;
    let plan = flocksweep_sweep::mesh::plan(sweep, r, &collected.records);
    let mesh_jobs = sweep.job_count();
    let done: u64 = collected
        .records
        .iter()
        .filter(|rec| plan.computed(rec.point))
        .count() as u64;
    let levels: Vec<String> = plan
        .per_level
        .iter()
        .enumerate()
        .map(|(l, j)| format!("{l}: {j}"))
        .collect();
    println!(
        "folder {}: jobs per level decided so far: {}; {done} of them done",
        dir.display(),
        levels.join(", ")
    );
    if plan.complete {
        println!(
            "  every level finished: {} jobs of the full mesh's {mesh_jobs}",
            plan.jobs_so_far
        );
        return Ok(());
    }
    let e = plan.extrapolate(mesh_jobs);
    if !e.levels.is_empty() {
        println!(
            "  levels {}–{} extrapolated at ×{:.2} jobs per level ({}): {}",
            e.levels[0].0,
            plan.levels,
            e.growth,
            if plan.per_level.len() >= 2 {
                format!("level {} over level {}", plan.level, plan.level - 1)
            } else {
                "a boundary line's doubling, until level 1 is decided".to_string()
            },
            e.levels
                .iter()
                .map(|(l, j)| format!("level {l} about {j}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let left = e.total.saturating_sub(done);
    let cpu: Vec<f64> = collected.records.iter().map(|rec| rec.wall_s).collect();
    let per_job = cpu.iter().sum::<f64>() / cpu.len().max(1) as f64;
    println!(
        "  estimated total: about {} of the full mesh's {mesh_jobs} jobs ({:.1} %); remaining \
         about {left} jobs, {} on {threads} thread{} at this folder's {:.3} CPU-s per finished \
         job",
        e.total,
        100.0 * e.total as f64 / mesh_jobs.max(1) as f64,
        format_secs(per_job * left as f64 / threads as f64),
        if threads == 1 { "" } else { "s" },
        per_job
    );
    Ok(())
}

/// Level 0's jobs, and the jobs of a refinement that follows one straight boundary across
/// each plane (a guide between level 0 and the full mesh).
fn refine_range(sweep: &Sweep, r: &Refine) -> (u64, u64) {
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

/// Runs `flocksweep status`.
pub(crate) fn status(args: StatusArgs) -> anyhow::Result<u8> {
    let spec = args.dir.join("spec.toml");
    if !spec.exists() {
        return Err(bad(anyhow!(
            "{}: not a sweep folder (no spec.toml; a sweep writes one when it starts): give \
             the folder that `flocksweep sweep SPEC --out DIR` wrote",
            args.dir.display()
        )));
    }
    let sweep = load_spec(&spec)?;
    let report = read_status(&args.dir, &sweep)?;
    let pct = 100.0 * report.done as f64 / report.total.max(1) as f64;
    println!(
        "{}: {}/{} jobs done ({pct:.1} %), {} failed",
        args.dir.display(),
        report.done,
        report.total,
        report.failed
    );
    if let Some(levels) = refine_status(&args.dir, &sweep)? {
        println!(
            "refine: level {} of {}: {}/{} jobs done, {} queued; total so far {} of the full mesh's {} jobs ({:.1} %){}",
            levels.level,
            levels.levels,
            levels.level_jobs - levels.outstanding,
            levels.level_jobs,
            levels.outstanding,
            levels.jobs_so_far,
            levels.mesh_jobs,
            100.0 * levels.jobs_so_far as f64 / levels.mesh_jobs.max(1) as f64,
            if levels.complete {
                "; every level done"
            } else {
                ""
            }
        );
    }
    println!(
        "checkpoints: {} file{}",
        report.parts,
        if report.parts == 1 { "" } else { "s" }
    );
    for (tag, rows) in &report.rows_by_shard {
        println!("  {tag}: {rows} rows");
    }
    if let Some(t) = report.last_checkpoint {
        let ago = SystemTime::now()
            .duration_since(t)
            .map_or(0.0, |d| d.as_secs_f64());
        println!(
            "last checkpoint: {} ({} ago)",
            humantime_rfc3339(t),
            format_secs(ago)
        );
    }
    match report.throughput {
        Some(t) => println!(
            "throughput: {t:.2} jobs/s while jobs ran ({} run{}; gaps between runs left out); \
             estimated time left: {}",
            report.sessions,
            if report.sessions == 1 { "" } else { "s" },
            report.eta_secs().map_or("-".into(), format_secs)
        ),
        None => println!("throughput: not enough checkpoints to measure"),
    }
    let running = flocksweep_sweep::lock::live_holder(&args.dir);
    if let Some((_, holder)) = &running {
        println!(
            "running: {} (pid {} on {}, since {})",
            holder.what, holder.pid, holder.host, holder.since
        );
    }
    if report.finalized {
        println!("final files: written");
    } else if running.is_some() {
        println!("final files: not yet (written when the run finishes)");
    } else {
        println!(
            "final files: not yet; to resume: flocksweep sweep {} --out {}",
            crate::slurm::shell_quote(&spec.display().to_string()),
            crate::slurm::shell_quote(&args.dir.display().to_string())
        );
    }
    Ok(exit::OK)
}

fn humantime_rfc3339(t: SystemTime) -> String {
    humantime::format_rfc3339_seconds(t).to_string()
}

/// Runs `flocksweep merge`.
pub(crate) fn merge(args: MergeArgs) -> anyhow::Result<u8> {
    let spec = args.dir.join("spec.toml");
    if !spec.exists() {
        return Err(bad(anyhow!(
            "{}: not a sweep folder (no spec.toml)",
            args.dir.display()
        )));
    }
    let sweep = load_spec(&spec)?;
    let run = RunInfo {
        tool: tool_info(),
        threads: 0,
        kernel: Kernel::detect(),
        started: SystemTime::now(),
    };
    let merged = merge_folder(&sweep, &args.dir, &run, &|e| match e {
        RunnerEvent::CorruptCheckpoint { path, reason } => eprintln!(
            "warning: unreadable checkpoint set aside as {} ({reason})",
            path.display()
        ),
        RunnerEvent::StaleLock { path, holder } => eprintln!(
            "note: took over the lock {} left by a process that is gone ({holder})",
            path.display()
        ),
        _ => {}
    });
    let merged = match merged {
        Ok(m) => m,
        Err(MergeError::Locked(e)) => return Err(bad(e)),
        Err(MergeError::Store(e @ StoreError::ForeignPart { .. })) => {
            return Err(bad(anyhow!(e).context(format!(
                "{}: merge refused: parts/ holds a part of another sweep or engine",
                args.dir.display()
            ))));
        }
        Err(MergeError::Store(e)) => return Err(e.into()),
    };
    if let Some(p) = &merged.pending {
        eprintln!(
            "error: level {} of {} is not finished: {} of its {} jobs are missing, for example:",
            p.level, p.levels, p.outstanding, p.level_jobs
        );
        for job in &p.outstanding_sample {
            eprintln!(
                "  job {} (point {}, realization {}, key {})",
                job.index, job.point, job.realization, job.key
            );
        }
        eprintln!(
            "run level {} (`flocksweep sweep {}` there, or its shards) and merge again",
            p.level,
            spec.display()
        );
        return Ok(exit::JOBS_FAILED);
    }
    if !merged.written {
        eprintln!(
            "error: {} of {} jobs are missing, for example:",
            merged.total - merged.done,
            merged.total
        );
        for job in &merged.missing_sample {
            eprintln!(
                "  job {} (point {}, realization {}, key {})",
                job.index, job.point, job.realization, job.key
            );
        }
        eprintln!(
            "run the missing shards (or `flocksweep sweep {}` there) and merge again",
            spec.display()
        );
        return Ok(exit::JOBS_FAILED);
    }
    let failed = merged.failed;
    eprintln!(
        "merged {} jobs ({failed} failed) into {}",
        merged.done,
        args.dir.display()
    );
    Ok(if failed > 0 {
        exit::JOBS_FAILED
    } else {
        exit::OK
    })
}
