//! `flocksweep replay`: one job of a sweep folder rerun exactly as the sweep ran it, into a
//! run folder (an adapter over `flocksweep_sweep::inspect::replay`).

use std::path::PathBuf;

use clap::Args;
use flocksweep_sweep::JobKey;
use flocksweep_sweep::inspect::compare::compare;
use flocksweep_sweep::inspect::replay::{Target, locate, parse_key, replay_into};

use crate::KernelChoice;
use crate::exit::{self, bad};
use crate::run_cmd::{StepBar, print_line};

/// Flags of `flocksweep replay`.
#[derive(Debug, Args)]
pub(crate) struct ReplayArgs {
    /// A sweep folder (it holds spec.toml): finished, still running, or one shard's.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Grid point, as runs.parquet's `point` column numbers it (the full grid's index, in a
    /// refined sweep too).
    #[arg(long, value_name = "P", required_unless_present = "key")]
    pub point: Option<u32>,
    /// Realization [default: 0].
    #[arg(long, value_name = "R", requires = "point")]
    pub realization: Option<u32>,
    /// The job with this key (runs.parquet's `job_key` column, 32 hex digits), instead of
    /// --point and --realization.
    #[arg(long, value_name = "JOB_KEY", value_parser = key_flag, conflicts_with_all = ["point", "realization"])]
    pub key: Option<JobKey>,
    /// Also record the state every M steps (step 0 and the final step are always recorded).
    #[arg(long, value_name = "M")]
    pub record_every: Option<u64>,
    /// Output folder [default: DIR-replays/point-P-realization-R, beside DIR] (created;
    /// refused if it holds results, unless --force, and inside DIR).
    #[arg(long, value_name = "RUN_DIR")]
    pub out: Option<PathBuf>,
    /// Overwrite results already in the output folder.
    #[arg(long)]
    pub force: bool,
    /// Compiled pair loop.
    #[arg(long, value_enum, default_value = "auto", env = "FLOCKSWEEP_KERNEL")]
    pub kernel: KernelChoice,
    /// Exit 1 unless the replay matches the folder's row bit for bit (without it, a
    /// difference is said and the exit is 0).
    #[arg(long)]
    pub check: bool,
}

/// Parses `--key`.
fn key_flag(text: &str) -> Result<JobKey, String> {
    parse_key(text).ok_or_else(|| {
        "not a job key: give the 32 hex digits of runs.parquet's job_key column".to_string()
    })
}

/// Runs `flocksweep replay`: the job is located and every input checked before anything is
/// written; then the run folder is written as `flocksweep run` writes it, the record printed
/// as one line, and stderr says whether it matches the folder's row (or why there is none to
/// compare). `--check` makes anything but a match exit 1.
pub(crate) fn replay(args: ReplayArgs) -> anyhow::Result<u8> {
    let kernel = args.kernel.resolve()?;
    if args.record_every == Some(0) {
        return Err(bad(anyhow::anyhow!(
            "--record-every 0: give a number of steps >= 1"
        )));
    }
    let target = match (args.key, args.point) {
        (Some(key), _) => Target::Key(key),
        (None, Some(point)) => Target::Point {
            point,
            realization: args.realization.unwrap_or(0),
        },
        (None, None) => unreachable!("clap requires --point or --key"),
    };
    let replay = locate(&args.dir, &target).map_err(crate::hints::replay)?;
    let out = args.out.clone().unwrap_or_else(|| replay.default_out());
    let mut bar = StepBar::new(replay.params.steps());
    let record = replay_into(
        &replay,
        &out,
        args.record_every,
        kernel,
        args.force,
        &mut |step, _| bar.set(step),
    )
    .map_err(crate::hints::replay)?;
    drop(bar);
    let job = &replay.job;
    eprintln!(
        "replayed point {} realization {} (key {}) into {}",
        job.point,
        job.realization,
        job.key,
        out.display()
    );
    print_line(&serde_json::to_string(&serde_json::Value::Object(
        record.clone(),
    ))?)?;
    let against = compare(&replay, &record).map_err(crate::hints::replay)?;
    let matches = match &against {
        Some(c) => {
            eprintln!("{}", c.describe());
            c.matches()
        }
        None => {
            if let Some(note) = replay.note() {
                eprintln!("note: {note}");
            }
            false
        }
    };
    let status = record.get("status").and_then(|s| s.as_str()).unwrap_or("");
    if status != flocksweep_sweep::folder::record::STATUS_OK {
        eprintln!("error: the run failed: {status}");
        return Ok(exit::JOBS_FAILED);
    }
    if args.check && !matches {
        return Ok(exit::FAILURE);
    }
    Ok(exit::OK)
}
