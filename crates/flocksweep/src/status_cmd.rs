//! `flocksweep status`: how far a sweep folder is.

use std::path::PathBuf;
use std::time::SystemTime;

use anyhow::anyhow;
use clap::Args;
use flocksweep_sweep::inspect::status::{
    LevelReport, StatusReport, refine_status, status as read_status, time_left,
};

use crate::exit::{self, bad};
use flocksweep_sweep::inspect::status::{format_rate, format_secs, format_time};

use crate::sweep_cmd::load_spec;

/// Flags of `flocksweep status`.
#[derive(Debug, Args)]
pub(crate) struct StatusArgs {
    /// A sweep output folder.
    pub dir: PathBuf,
}

/// Runs `flocksweep status`.
pub(crate) fn status(args: StatusArgs) -> anyhow::Result<u8> {
    let spec = args.dir.join(flocksweep_sweep::folder::SPEC_FILE);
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
    if report.unsaved > 0 {
        println!(
            "  of them {} finished since the running shard's last checkpoint (its progress \
             file; saved at the next checkpoint)",
            report.unsaved
        );
    }
    let levels = refine_status(&args.dir, &sweep)?;
    if let Some(levels) = &levels {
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
            format_time(t),
            format_secs(ago)
        );
    }
    print_throughput(&report, levels.as_ref());
    let running = flocksweep_sweep::folder::lock::live_holder(&args.dir);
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
            flocksweep_sweep::exec::slurm::shell_quote(&spec.display().to_string()),
            flocksweep_sweep::exec::slurm::shell_quote(&args.dir.display().to_string())
        );
    }
    // What the next run would say of the parts, said as it says it; a folder it refuses is
    // refused here too (exit 2), a damaged part is a warning.
    for problem in &report.problems {
        eprintln!("warning: {}", problem.describe());
    }
    if report.refused() {
        return Err(bad(anyhow!(
            "{}: parts/ holds a part of another sweep or engine (above): move it out, then \
             resume",
            args.dir.display()
        )));
    }
    Ok(exit::OK)
}

/// The throughput line (the running shards' rate while they run, else the checkpoints') and
/// the time left.
fn print_throughput(report: &StatusReport, levels: Option<&LevelReport>) {
    match report.throughput {
        Some(t) if !report.live.is_empty() => println!(
            "throughput: {} jobs/s (the running {} own rate)",
            format_rate(t),
            if report.live.len() == 1 {
                "shard's"
            } else {
                "shards'"
            },
        ),
        Some(t) => println!(
            "throughput: {} jobs/s while jobs ran ({} run{}; gaps between runs left out)",
            format_rate(t),
            report.sessions,
            if report.sessions == 1 { "" } else { "s" },
        ),
        None => println!("throughput: not enough checkpoints to measure"),
    }
    println!("{}", time_left_line(report, levels));
}

/// The time-left line `status` and `plan DIR` print, from the one estimate ([`time_left`]).
pub(crate) fn time_left_line(report: &StatusReport, levels: Option<&LevelReport>) -> String {
    let what = match levels {
        Some(l) if !l.complete => format!(
            " ({} jobs: this level's {} queued and about {} of the levels after it, \
             extrapolated)",
            l.jobs_left().saturating_sub(report.unsaved),
            l.outstanding.saturating_sub(report.unsaved),
            l.later_jobs
        ),
        _ => String::new(),
    };
    match time_left(report, levels) {
        Some(0.0) => "estimated time left: 0 (every job is done)".to_string(),
        Some(s) => format!("estimated time left: {}{what}", format_secs(s)),
        None => format!("estimated time left: - (no throughput measured yet){what}"),
    }
}
