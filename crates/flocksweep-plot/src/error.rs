//! What can go wrong while drawing figures: each message names the file, flag or value and
//! says what to do next.

use std::path::PathBuf;

use flocksweep_sweep::folder::store::StoreError;

/// An error of `plot`, `snapshot` or `animate`.
///
/// Most variants are bad input (a missing file, a flag that does not fit the data); see
/// [`PlotError::is_bad_input`]. The others are failures while writing or encoding.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A Parquet file that cannot be read.
    #[error(transparent)]
    Read(StoreError),
    /// A figure or animation that cannot be written.
    #[error(transparent)]
    Write(StoreError),
    /// The folder has no `summary.parquet`: a sweep not finished yet (it has a spec.toml), or
    /// no sweep folder at all.
    #[error("{}", no_summary(path, dir))]
    NoSummary {
        /// The file looked for.
        path: PathBuf,
        /// The folder given.
        dir: PathBuf,
    },
    /// A file without rows or states.
    #[error("{}: holds no {what}", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
        /// "rows" or "states".
        what: &'static str,
    },
    /// A column that is missing or not numeric.
    #[error("{}: column {column} {problem}", path.display())]
    Column {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
        /// "cannot be read as numbers", "is missing or not numeric".
        problem: &'static str,
    },
    /// `--z` names no column of the summary.
    #[error(
        "{}: --z {name}: no such observable{} (known: {})",
        path.display(),
        flocksweep_model::suggest::did_you_mean(name, known.iter().map(String::as_str)),
        known.join(", ")
    )]
    UnknownObservable {
        /// The summary file.
        path: PathBuf,
        /// The name given.
        name: String,
        /// The observables the file has.
        known: Vec<String>,
    },
    /// Neither `--z` nor the defaults name an observable of the summary.
    #[error(
        "{}: no default observable found; choose one with --z ({})",
        path.display(),
        known.join(", ")
    )]
    NoDefaultObservable {
        /// The summary file.
        path: PathBuf,
        /// The observables the file has.
        known: Vec<String>,
    },
    /// `--x`, `--y`, `--series` or `--fix` names no grid axis.
    #[error("{}: {flag} {name}: {why} (the grid axes are: {axes})", path.display())]
    NotAnAxis {
        /// The summary file.
        path: PathBuf,
        /// The flag.
        flag: String,
        /// The name given.
        name: String,
        /// Why: fixed at a value, or unknown.
        why: String,
        /// The grid axes, comma separated, or "none".
        axes: String,
    },
    /// A sweep of a single point, or one whose only varying parameters are text.
    #[error("{}: {}", path.display(), nothing_varies(texts))]
    NothingVaries {
        /// The summary file.
        path: PathBuf,
        /// The text parameters that vary (`noise_scheme`), if any.
        texts: Vec<String>,
    },
    /// No row has the values the figure holds (the `--fix` values, the axes held at their
    /// first value), over the whole figure or on one of its lines: no figure is written.
    #[error("{}: nothing to draw{what}: {problem}", path.display())]
    NothingToDraw {
        /// The summary file.
        path: PathBuf,
        /// " for the line N = 20", or empty for the whole figure.
        what: String,
        /// The values asked for, the fixes in force and the values the axes have there.
        problem: String,
    },
    /// Flags that ask for a figure the axes cannot make.
    #[error("{}: {message}", path.display())]
    Layout {
        /// The summary file.
        path: PathBuf,
        /// What does not fit, and what to give instead.
        message: String,
    },
    /// A `--fix PARAM=VALUE` that cannot be used.
    #[error("{}: --fix {fix}: {problem}", path.display())]
    Fix {
        /// The summary file.
        path: PathBuf,
        /// The flag's value.
        fix: String,
        /// What is wrong with it, and what would do.
        problem: String,
    },
    /// A `--hline`, `--vline` or `--theory` that cannot be drawn on the figure asked for.
    #[error("{}: {flag}: {problem}", path.display())]
    Overlay {
        /// The summary file.
        path: PathBuf,
        /// The flag with its value, as given (`--theory ou`, `--hline 1e-3`).
        flag: String,
        /// Why it cannot be drawn, and what would do.
        problem: String,
    },
    /// A run folder's `observables.json` that cannot be used.
    #[error("{}: {problem}", path.display())]
    RunInfo {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        problem: String,
    },
    /// A run folder without `states.parquet`.
    #[error("{}: not found; give a folder written by `flocksweep run`", path.display())]
    NoStates {
        /// The file looked for.
        path: PathBuf,
    },
    /// `--step` names a step that was not recorded.
    #[error(
        "{}: --step {step} was not recorded; recorded steps: {recorded}",
        path.display()
    )]
    NoSuchStep {
        /// The states file.
        path: PathBuf,
        /// The step asked for.
        step: u64,
        /// The recorded steps, abbreviated.
        recorded: String,
    },
    /// An animation of fewer than three recorded states.
    #[error(
        "{}: holds {count} recorded state{} (a run records step 0 and its final step, and \
         more only with --record-every); an animation needs at least 3: rerun with \
         `flocksweep run --record-every M`",
        path.display(),
        if *count == 1 { "" } else { "s" }
    )]
    TooFewStates {
        /// The states file.
        path: PathBuf,
        /// The states it holds.
        count: usize,
    },
    /// An output file whose extension names no format that can be written.
    #[error("{}: {expected}", path.display())]
    OutputFormat {
        /// The output path.
        path: PathBuf,
        /// What to name it instead.
        expected: &'static str,
    },
    /// `--width` too large for the image format.
    #[error("--width {width}: too large for a GIF")]
    TooWide {
        /// The width given.
        width: u32,
    },
    /// An output folder that cannot be created.
    #[error("{}: cannot create the folder: {io}", path.display())]
    CreateDir {
        /// The folder.
        path: PathBuf,
        /// Why (in the message, so that it is not repeated as a source).
        io: std::io::Error,
    },
    /// plotters, the PNG or the GIF encoder failed.
    #[error("{what}: {message}")]
    Render {
        /// What was being made ("drawing", "cannot encode the PNG", …).
        what: String,
        /// The encoder's or backend's message.
        message: String,
    },
}

/// Why a sweep has nothing to plot against: no parameter varies, or only text ones.
fn nothing_varies(texts: &[String]) -> String {
    match texts {
        [] => "no parameter varies over this sweep, so there is nothing to plot against".into(),
        [one] => format!(
            "only {one} varies over this sweep, and its values are text: there is no numeric \
             parameter to plot against"
        ),
        _ => format!(
            "only {} vary over this sweep, and their values are text: there is no numeric \
             parameter to plot against",
            texts.join(", ")
        ),
    }
}

/// What a folder without `summary.parquet` is, and what to do about it.
fn no_summary(path: &std::path::Path, dir: &std::path::Path) -> String {
    let spec = dir.join(flocksweep_sweep::folder::SPEC_FILE);
    if spec.is_file() {
        format!(
            "{}: not found: the sweep in {} is not finished; resume it with `flocksweep sweep {} \
             --out {}` (`flocksweep status {}` says how far it is)",
            path.display(),
            dir.display(),
            spec.display(),
            dir.display(),
            dir.display()
        )
    } else {
        format!(
            "{}: not found, and {} is not a sweep folder (no spec.toml): give the folder that \
             `flocksweep sweep SPEC --out DIR` wrote",
            path.display(),
            dir.display()
        )
    }
}

impl PlotError {
    /// Whether the error is the user's input (exit code 2 in the CLI), not a failure.
    pub fn is_bad_input(&self) -> bool {
        !matches!(
            self,
            PlotError::Write(_) | PlotError::CreateDir { .. } | PlotError::Render { .. }
        )
    }

    /// A rendering failure of `what`.
    pub(crate) fn render(what: impl Into<String>, message: impl std::fmt::Display) -> PlotError {
        PlotError::Render {
            what: what.into(),
            message: message.to_string(),
        }
    }
}

/// Results of this crate.
pub type Result<T, E = PlotError> = std::result::Result<T, E>;

/// A plotters drawing error as a [`PlotError`].
pub(crate) fn draw_err<E: std::error::Error + Send + Sync>(
    e: plotters::prelude::DrawingAreaErrorKind<E>,
) -> PlotError {
    PlotError::render("drawing failed", e)
}
