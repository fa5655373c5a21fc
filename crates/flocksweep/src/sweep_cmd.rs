//! `flocksweep sweep`: a session with a progress display, stopped by Ctrl-C or SIGTERM.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use anyhow::{Context, anyhow};
use clap::Args;
use flocksweep_model::Neighbours;
use flocksweep_sweep::exec::estimate;
use flocksweep_sweep::exec::frontend::{
    BATCH_SIZE, CHECKPOINT_EVERY_S, default_out, default_threads,
};
use flocksweep_sweep::exec::session::{
    Session, SessionEvent, SessionObserver, SessionOptions, Stopper,
};
use flocksweep_sweep::folder::SweepDir;
use flocksweep_sweep::{FaultInjection, Outcome, Shard, Sweep};

use crate::exit::{self, bad};
use crate::hints;
use crate::progress::{ProgressMode, SweepProgress};
use crate::{KernelChoice, tool_info};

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

pub(crate) fn load_spec(path: &Path) -> anyhow::Result<Sweep> {
    Sweep::from_file(path).map_err(bad)
}

/// The thread count: the flag (at least 1: clap checks it), else $SLURM_CPUS_PER_TASK, else
/// every core.
pub(crate) fn threads(flag: Option<usize>) -> anyhow::Result<usize> {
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

/// `flocksweep sweep DIR` on a sweep folder resumes that folder from its own `spec.toml`; any
/// other folder is refused with what to give instead.
fn resolve_folder(mut args: SweepArgs) -> anyhow::Result<SweepArgs> {
    if !args.spec.is_dir() {
        return Ok(args);
    }
    let dir = args.spec.clone();
    let folder = SweepDir::of(&dir);
    if !folder.is_sweep() {
        return Err(bad(anyhow!(
            "{}: a folder, not a spec: give a spec file (e.g. sweeps/quick.toml), or a sweep \
             folder, one that holds spec.toml",
            dir.display()
        )));
    }
    if let Some(out) = args.out.as_ref().filter(|out| **out != dir) {
        return Err(bad(anyhow!(
            "--out {}: {} is a sweep folder, which resumes into itself; to run its spec \
             elsewhere, give {} and --out",
            out.display(),
            dir.display(),
            folder.spec().display()
        )));
    }
    eprintln!(
        "{} is a sweep folder: resuming it from its {}",
        dir.display(),
        flocksweep_sweep::folder::SPEC_FILE
    );
    args.spec = folder.spec();
    args.out = Some(dir);
    Ok(args)
}

/// Runs `flocksweep sweep`: a sweep session, drawn by the progress display.
pub(crate) fn sweep(args: SweepArgs) -> anyhow::Result<u8> {
    let args = resolve_folder(args)?;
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
            SweepDir::of(session.dir()).mesh().display()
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
