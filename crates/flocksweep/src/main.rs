//! The `flocksweep` command line: one run, sweeps, status, plots and benchmarks.

mod bench;
mod exit;
mod figure_cmd;
mod hints;
mod merge_cmd;
mod plan_cmd;
mod progress;
mod replay_cmd;
mod run_cmd;
mod serve_cmd;
mod slurm;
mod status_cmd;
mod sweep_cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use flocksweep_model::Kernel;

use crate::exit::{BadInput, bad};

/// Parameter sweeps of the Sar & Ghosh (Chaos 2023) flocking–swarming model.
#[derive(Debug, Parser)]
#[command(
    name = "flocksweep",
    version,
    long_version = concat!(env!("CARGO_PKG_VERSION"), " (commit ", env!("FLOCKSWEEP_GIT_COMMIT"), ")"),
    about,
    propagate_version = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one simulation and write DIR/observables.json and DIR/states.parquet.
    #[command(allow_negative_numbers = true)]
    Run(run_cmd::RunArgs),
    /// Rerun one job of a sweep folder exactly as the sweep ran it, into a run folder
    /// (observables.json equals the job's row of runs.parquet, wall_s aside).
    Replay(replay_cmd::ReplayArgs),
    /// Run (or resume) a sweep spec on every core and write runs.parquet and summary.parquet.
    Sweep(sweep_cmd::SweepArgs),
    /// Print a spec's axes, job count and estimated cost, without running anything.
    Plan(plan_cmd::PlanArgs),
    /// Show how far a sweep folder is: done/total, failed, last checkpoint, throughput, ETA.
    Status(status_cmd::StatusArgs),
    /// Check that every job of a (sharded) sweep folder is present and write the final files.
    Merge(merge_cmd::MergeArgs),
    /// Draw a sweep's figures (heatmaps or line plots) from its summary.parquet.
    Plot(flocksweep_plot::PlotArgs),
    /// Draw the agents of a run at one step, coloured by cluster.
    Snapshot(flocksweep_plot::SnapshotArgs),
    /// Render a recorded run as an animated GIF.
    Animate(flocksweep_plot::AnimateArgs),
    /// Write (and optionally submit) a Slurm array job and its merge job for a spec.
    Slurm(slurm::SlurmArgs),
    /// Serve a live local web page of the sweep folders under DIR (default results/).
    Serve(serve_cmd::ServeArgs),
    /// Measure the kernels (ns per pair, steps/s) on this machine; --bare SPEC times a spec's jobs without the engine.
    Bench(bench::BenchArgs),
}

/// Which compiled pair loop to use: `auto` or one of the model's kernel families
/// ([`Kernel::ALL`], whose names and help the choices are).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelChoice {
    /// The fastest one this CPU supports.
    Auto,
    /// This family.
    Family(Kernel),
}

impl ValueEnum for KernelChoice {
    fn value_variants<'a>() -> &'a [Self] {
        static ALL: std::sync::LazyLock<Vec<KernelChoice>> = std::sync::LazyLock::new(|| {
            let families = Kernel::ALL.iter().map(|&k| KernelChoice::Family(k));
            std::iter::once(KernelChoice::Auto)
                .chain(families)
                .collect()
        });
        &ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(match self {
            KernelChoice::Auto => {
                clap::builder::PossibleValue::new("auto").help("The fastest one this CPU supports")
            }
            KernelChoice::Family(k) => clap::builder::PossibleValue::new(k.name()).help(k.needs()),
        })
    }
}

impl KernelChoice {
    /// The kernel, or an error if this CPU cannot run it ([`Kernel::resolve`], the one place
    /// that picks one).
    pub fn resolve(self) -> anyhow::Result<Kernel> {
        let name = match self {
            KernelChoice::Auto => None,
            KernelChoice::Family(k) => Some(k.name()),
        };
        Kernel::resolve(name)
            .map_err(|e| bad(anyhow::anyhow!("--kernel {}: {e}", name.unwrap_or("auto"))))
    }
}

/// A closed pipe (`flocksweep status DIR | head -1`) ends the command quietly with the status
/// a shell reports for it (141, killed by SIGPIPE), as coreutils do, instead of a panic in
/// `println!`. `serve` keeps Rust's default (ignored), so that a client that hangs up cannot
/// stop the server; a sweep stopped this way resumes as after `kill -9`.
fn end_quietly_on_a_closed_pipe() {
    #[cfg(unix)]
    // SAFETY: called first thing on the main thread, before any other thread exists;
    // SIG_DFL is a valid disposition of SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// The version and git commit of this build.
pub fn tool_info() -> (String, Option<String>) {
    let commit = env!("FLOCKSWEEP_GIT_COMMIT");
    (
        format!("flocksweep {}", env!("CARGO_PKG_VERSION")),
        (!commit.is_empty()).then(|| commit.to_string()),
    )
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Serve(_)) {
        end_quietly_on_a_closed_pipe();
    }
    let result = match cli.command {
        Command::Run(args) => run_cmd::run(args),
        Command::Replay(args) => replay_cmd::replay(args),
        Command::Sweep(args) => sweep_cmd::sweep(args),
        Command::Plan(args) => plan_cmd::plan(args),
        Command::Status(args) => status_cmd::status(args),
        Command::Merge(args) => merge_cmd::merge(args),
        Command::Plot(args) => figure_cmd::plot(&args),
        Command::Snapshot(args) => figure_cmd::snapshot(&args),
        Command::Animate(args) => figure_cmd::animate(&args),
        Command::Slurm(args) => slurm::slurm(args),
        Command::Serve(args) => serve_cmd::serve(args),
        Command::Bench(args) => bench::bench(args),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(err) => {
            if err.chain().any(|e| {
                e.downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) {
                return ExitCode::from(exit::OK);
            }
            if let Some(b) = err.downcast_ref::<BadInput>() {
                eprintln!("error: {b}");
                return ExitCode::from(exit::BAD_INPUT);
            }
            eprintln!("error: {err:#}");
            ExitCode::from(exit::FAILURE)
        }
    }
}
