//! What `flocksweep plan` says, as lines of text, so that every front end says the same: a
//! spec's overview, a refining spec's levels, a folder's levels so far, and the calibrated
//! cost ([`crate::exec::cost`]).

use std::path::Path;

use crate::Sweep;
use crate::exec::cost::{Calibration, PILOT_REPEATS, Pilot, refine_range};
use crate::exec::estimate;
use crate::folder::checkpoint::Damaged;
use crate::folder::finalize::collect_records_as;
use crate::folder::store::StoreError;
use crate::inspect::overview::{Axis, Overview};
use crate::inspect::status::{format_rate, format_secs};
use crate::refine::{Refine, Rule};

/// A number as `plan` prints it: 1e-5 rather than 0.00001, 1.2 rather than the
/// 1.2000000000000002 a `range` axis computes (12 decimals at most); text as it is.
pub fn readable(text: &str) -> String {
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

/// The overview's lines: name, axes, points, realizations, jobs, the largest job against the
/// memory budget.
pub fn overview_lines(o: &Overview, budget: u64) -> Vec<String> {
    let mut out = Vec::new();
    out.push(format!("sweep {:?}: {}", o.name, o.description));
    out.extend(axes_lines(&o.axes));
    let plural = if o.cases == 1 { "" } else { "s" };
    out.push(format!("points: {} ({} case{plural})", o.points, o.cases));
    out.push(format!(
        "realizations: {} ({}, seed {})",
        o.realizations,
        match o.seeding {
            crate::Seeding::Common =>
                "common random numbers: every point runs realization k from the same streams",
            crate::Seeding::Independent => "independent seeding: every point draws its own streams",
        },
        o.seed
    ));
    out.push(format!("jobs: {}", o.jobs));
    if let Some(e) = &o.largest {
        out.push(format!("largest job: {e}"));
        out.push(format!(
            "memory budget per job: {} ({})",
            estimate::format_bytes(budget as f64),
            if e.peak_bytes > budget as f64 {
                "OVER: `flocksweep sweep` refuses this spec"
            } else {
                "within"
            }
        ));
    }
    out
}

/// A spec's axes with their values (all of them when few, else the ends).
fn axes_lines(axes: &[Axis]) -> Vec<String> {
    let mut out = Vec::new();
    out.push("axes (expansion order, last fastest):".to_string());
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
        out.push(format!(
            "  {:<12} {:>6} values: {shown}",
            axis.name,
            distinct.len()
        ));
    }
    out
}

/// What a refining spec will compute, with level 0's jobs and the one-line
/// guide (see [`refine_range`]).
pub fn refine_lines(sweep: &Sweep, r: &Refine) -> (Vec<String>, (u64, u64)) {
    let mut out = Vec::new();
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
    out.push(format!(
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
    ));
    out.push(format!(
        "  level 0 jobs: {} ({:.1} % of the full mesh's {} jobs)",
        range.0,
        100.0 * range.0 as f64 / sweep.job_count() as f64,
        sweep.job_count()
    ));
    out.push(format!(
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
    ));
    (out, range)
}

/// `plan DIR` on a refining sweep's folder, read without changing it (a damaged part is
/// skipped, not set aside): the levels finished and decided, and the rest
/// extrapolated from them ([`crate::refine::mesh::Plan::extrapolate`]).
pub fn folder_levels_lines(
    dir: &Path,
    sweep: &Sweep,
    r: &Refine,
) -> Result<Vec<String>, StoreError> {
    let mut out = Vec::new();
    let collected = collect_records_as(sweep, dir, Damaged::Skip, &|_| {})?;
    let plan = crate::refine::mesh::plan(sweep, r, &collected.records);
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
    out.push(format!(
        "folder {}: jobs per level decided so far: {}; {done} of them done",
        dir.display(),
        levels.join(", ")
    ));
    if plan.complete {
        out.push(format!(
            "  every level finished: {} jobs of the full mesh's {mesh_jobs}",
            plan.jobs_so_far
        ));
        return Ok(out);
    }
    let e = plan.extrapolate(mesh_jobs);
    if !e.levels.is_empty() {
        out.push(format!(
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
        ));
    }
    out.push(format!(
        "  estimated total: about {} of the full mesh's {mesh_jobs} jobs ({:.1} %); remaining \
         about {} jobs",
        e.total,
        100.0 * e.total as f64 / mesh_jobs.max(1) as f64,
        e.total.saturating_sub(done),
    ));
    Ok(out)
}

/// The calibration runs and the estimated cost (for a refining spec, with level 0's
/// jobs and the one-line guide of [`refine_range`]).
pub fn calibration_lines(
    sweep: &Sweep,
    cal: &Calibration,
    threads: usize,
    refine: Option<(u64, u64)>,
) -> Vec<String> {
    let mut out = Vec::new();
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
        out.push(format!(
            "calibration ({} kernel, N = {n}): {} pilot run{} ({rs}, each the longest job of its \
             point, t_end and window aside, timed from its start for up to {steps} steps): {:.2} to {:.2} µs per step on average, \
             {:.2} to {:.2} in the second half (the rate of the steps beyond)",
            kernel.name(),
            of_n.len(),
            if of_n.len() == 1 { "" } else { "s" },
            lo * 1e6,
            hi * 1e6,
            tail_lo * 1e6,
            tail_hi * 1e6,
        ));
    }
    out.push(format!(
        "calibration noise: the estimate takes each stretch of a pilot at its least time over \
         {PILOT_REPEATS} passes over the pilots; each pass alone would have said within {:.0} \
         % of the others{}",
        100.0 * spread,
        if spread > 0.25 {
            " (a busy machine: run plan again when it is idle)"
        } else {
            ""
        }
    ));
    let on = format!("on {threads} thread{}", if threads == 1 { "" } else { "s" });
    if cal.apart_cpu_seconds > cal.cpu_seconds {
        out.push(format!(
            "shared trajectories: jobs that differ only in t_end, window or sample_every (same \
             seeds) run as one integration to the longest, {} CPU-s in all, {:.0} % of the {} \
             CPU-s they would take run apart",
            format_rate(cpu_s),
            100.0 * cpu_s / cal.apart_cpu_seconds,
            format_rate(cal.apart_cpu_seconds),
        ));
    }
    match refine {
        None => out.push(format!(
            "estimated cost: {} CPU-hours ({} CPU-s); {} {on}",
            format_rate(cpu_s / 3600.0),
            format_rate(cpu_s),
            format_secs(cpu_s / threads as f64),
        )),
        Some((level0, line)) => {
            let wall = |jobs: u64| format_secs(cal.cpu_seconds_of(sweep, jobs) / threads as f64);
            out.push(format!(
                "estimated cost: about {} CPU-hours ({} CPU-s); {} {on} for about {line} jobs, if each \
                 plane holds one boundary line (level 0 alone: {level0} jobs, {}; the full mesh: \
                 {} jobs, {}); once level 0 or 1 is done, `flocksweep plan DIR` extrapolates \
                 from the folder",
                format_rate(cal.cpu_seconds_of(sweep, line) / 3600.0),
                format_rate(cal.cpu_seconds_of(sweep, line)),
                wall(line),
                wall(level0),
                sweep.job_count(),
                wall(sweep.job_count())
            ));
        }
    }
    out
}
