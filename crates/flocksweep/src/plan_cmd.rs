//! `flocksweep plan`: what a spec will compute and what it will cost, before anything runs.

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};
use clap::Args;
use flocksweep_model::Kernel;
use flocksweep_sweep::Sweep;
use flocksweep_sweep::exec::estimate;
use flocksweep_sweep::inspect::overview::{Axis, Overview};
use flocksweep_sweep::refine::{Refine, Rule};

use crate::exit::{self, bad};
use crate::status_cmd::time_left_line;
use flocksweep_sweep::inspect::status::format_secs;
use flocksweep_sweep::inspect::status::{refine_status, status};

use crate::sweep_cmd::{budget, load_spec, parse_size, threads};
use flocksweep_sweep::exec::cost::{PILOT_REPEATS, Pilot, calibrate, refine_range};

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
    let spec = path.join(flocksweep_sweep::folder::SPEC_FILE);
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
    if let Some(dir) = &folder {
        if let Some(r) = &sweep.refine {
            print_folder_levels(dir, &sweep, r)?;
        }
        print_folder_time_left(dir, &sweep)?;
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

/// `plan DIR`: the folder's jobs done and its time left, as `flocksweep status` says it (the
/// one estimate, at the folder's measured throughput).
fn print_folder_time_left(dir: &Path, sweep: &Sweep) -> anyhow::Result<()> {
    let report = status(dir, sweep)?;
    let levels = refine_status(dir, sweep)?;
    println!(
        "folder {}: {}/{} jobs done, {} failed; {}",
        dir.display(),
        report.done,
        report.total,
        report.failed,
        time_left_line(&report, levels.as_ref())
    );
    Ok(())
}

/// Prints the calibration runs and the estimated cost (for a refining spec, with level 0's
/// jobs and the one-line guide of [`refine_range`]).
fn print_calibration(sweep: &Sweep, threads: usize, refine: Option<(u64, u64)>) {
    let cal = calibrate(sweep, Kernel::detect());
    let (kernel, cpu_s, pilots, spread) = (cal.kernel, cal.cpu_seconds, &cal.pilots, cal.spread);
    let mut ns: Vec<usize> = pilots.iter().map(|p| p.n_agents).collect();
    ns.dedup();
    for n in ns {
        let of_n: Vec<&Pilot> = pilots.iter().filter(|p| p.n_agents == n).collect();
        let range = |f: &dyn Fn(&Pilot) -> f64| {
            of_n.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
                (lo.min(f(p)), hi.max(f(p)))
            })
        };
        let (lo, hi) = range(&|p| p.seconds_per_step);
        let (tail_lo, tail_hi) = range(&|p| p.tail_seconds_per_step);
        let steps = of_n.iter().map(|p| p.steps()).max().unwrap_or(0);
        // r to four decimals (a linspace value like 4.954545454545455 reads as 4.9545).
        let short = |r: f64| {
            format!("{:.4}", r)
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_string()
        };
        let (r0, r1) = (short(of_n[0].radius), short(of_n[of_n.len() - 1].radius));
        let rs = if of_n.len() == 1 {
            format!("r = {r0}")
        } else {
            format!("r = {r0} … {r1}")
        };
        println!(
            "calibration ({} kernel, N = {n}): {} pilot run{} ({rs}, each the longest job of its r, \
             timed from its start for up to {steps} steps): {:.2} to {:.2} µs per step on average, \
             {:.2} to {:.2} in the second half (the rate of the steps beyond)",
            kernel.name(),
            of_n.len(),
            if of_n.len() == 1 { "" } else { "s" },
            lo * 1e6,
            hi * 1e6,
            tail_lo * 1e6,
            tail_hi * 1e6,
        );
    }
    println!(
        "calibration noise: each stretch of a pilot is the least of {PILOT_REPEATS} timings, \
         whose totals spread by up to {:.0} %{}",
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
            let wall = |jobs: u64| format_secs(cal.cpu_seconds_of(sweep, jobs) / threads as f64);
            println!(
                "estimated cost: about {:.2} CPU-hours; {} {on} for about {line} jobs, if each \
                 plane holds one boundary line (level 0 alone: {level0} jobs, {}; the full mesh: \
                 {} jobs, {}); once level 0 or 1 is done, `flocksweep plan DIR` extrapolates \
                 from the folder",
                cal.cpu_seconds_of(sweep, line) / 3600.0,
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

/// `plan DIR` on a refining sweep's folder: the levels finished and decided, and the rest
/// extrapolated from them ([`flocksweep_sweep::refine::mesh::Plan::extrapolate`]).
fn print_folder_levels(dir: &Path, sweep: &Sweep, r: &Refine) -> anyhow::Result<()> {
    let collected = flocksweep_sweep::folder::finalize::collect_records(sweep, dir, &|_| {})
        .with_context(|| format!("{}: reading the checkpoints", dir.display()))?;
    let plan = flocksweep_sweep::refine::mesh::plan(sweep, r, &collected.records);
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
    println!(
        "  estimated total: about {} of the full mesh's {mesh_jobs} jobs ({:.1} %); remaining \
         about {} jobs",
        e.total,
        100.0 * e.total as f64 / mesh_jobs.max(1) as f64,
        e.total.saturating_sub(done),
    );
    Ok(())
}
