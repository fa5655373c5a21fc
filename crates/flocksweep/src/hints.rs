//! The command line's words for the sweep library's errors: each says what is wrong, and this
//! adds the flag that gets past it (Python adds its keyword instead).

use anyhow::anyhow;
use flocksweep_sweep::exec::estimate::OverBudget;
use flocksweep_sweep::exec::resume::OutputError;
use flocksweep_sweep::exec::session::SessionError;
use flocksweep_sweep::inspect::replay::ReplayError;
use flocksweep_sweep::inspect::run_folder::RunFolderError;

use crate::exit::bad;

/// A job over the memory budget: bad input, with `--max-memory`.
pub(crate) fn over_budget(e: OverBudget) -> anyhow::Error {
    bad(anyhow!(
        "{e}, or pass --max-memory (default: half the machine's memory)"
    ))
}

/// An output folder that cannot be used: bad input, with `--force` where it helps.
pub(crate) fn output(e: OutputError) -> anyhow::Error {
    match e {
        OutputError::Occupied { .. } => {
            bad(anyhow!("{e}; pass --force to move it aside and start over"))
        }
        OutputError::BadSpec { .. } => bad(anyhow!("{e}; pass --force to move the folder aside")),
        e => bad(e),
    }
}

/// A run folder that cannot be used: bad input, with `--force` where it helps.
pub(crate) fn run_folder(e: RunFolderError) -> anyhow::Error {
    match e {
        RunFolderError::Occupied { .. } => bad(anyhow!("{e}; pass --force to overwrite them")),
        e => bad(e),
    }
}

/// A replay that cannot be located or written: bad input naming the flag and its value
/// (`--point`, `--realization`, `--key`, `--out`, `--force`); a file that failed to be read
/// or written is a failure.
pub(crate) fn replay(e: ReplayError) -> anyhow::Error {
    match e {
        ReplayError::PointOutOfRange { point, .. } => bad(anyhow!("--point {point}: {e}")),
        ReplayError::RealizationOutOfRange { realization, .. } => {
            bad(anyhow!("--realization {realization}: {e}"))
        }
        ReplayError::UnknownKey { key, .. } => bad(anyhow!("--key {key}: {e}")),
        ReplayError::RecordEveryZero => {
            bad(anyhow!("--record-every 0: give a number of steps >= 1"))
        }
        ReplayError::InsideSweep { .. } => bad(anyhow!("--out: {e}")),
        ReplayError::Folder(e) => run_folder(e),
        e if e.is_bad_input() => bad(e),
        e => e.into(),
    }
}

/// A sweep session's error: a refusal is bad input (exit 2); a sweep that stopped is a
/// failure (exit 1) that the same command resumes.
pub(crate) fn session(e: SessionError) -> anyhow::Error {
    match e {
        SessionError::OverBudget(e) => over_budget(*e),
        SessionError::Output(e) => output(*e),
        SessionError::Stopped { dir, source } => {
            // The library's words (what stopped, where the jobs are), then the command's.
            let text = SessionError::stopped_text(&dir);
            anyhow::Error::new(source).context(format!(
                "{text}: fix the cause and rerun the same command to resume"
            ))
        }
        e => bad(e),
    }
}
