//! `flocksweep plan`: what a spec will compute and what it will cost, before anything runs.

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};
use clap::Args;
use flocksweep_model::Kernel;
use flocksweep_sweep::Sweep;
use flocksweep_sweep::exec::cost::calibrate;
use flocksweep_sweep::inspect::overview::Overview;
use flocksweep_sweep::inspect::plan::{
    calibration_lines, folder_levels_lines, overview_lines, refine_lines,
};
use flocksweep_sweep::inspect::status::{refine_status, status};

use crate::exit::{self, bad};
use crate::status_cmd::time_left_line;
use crate::sweep_cmd::{budget, load_spec, parse_size, threads};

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
    let say = |lines: Vec<String>| lines.iter().for_each(|l| println!("{l}"));
    say(overview_lines(
        &Overview::of(&sweep),
        budget(args.max_memory),
    ));
    let refine = sweep.refine.as_ref().map(|r| {
        let (lines, range) = refine_lines(&sweep, r);
        say(lines);
        range
    });
    if let Some(dir) = &folder {
        if let Some(r) = &sweep.refine {
            say(folder_levels_lines(dir, &sweep, r)
                .with_context(|| format!("{}: reading the checkpoints", dir.display()))?);
        }
        print_folder_time_left(dir, &sweep)?;
    }
    if !args.no_calibrate {
        let cal = calibrate(&sweep, Kernel::detect(), threads);
        say(calibration_lines(&sweep, &cal, threads, refine));
    }
    Ok(exit::OK)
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
