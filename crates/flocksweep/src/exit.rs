//! Exit codes, documented in README.md.

/// Everything asked for was done.
pub(crate) const OK: u8 = 0;
/// An unexpected failure (I/O error while running, a bug).
pub(crate) const FAILURE: u8 = 1;
/// Bad input: a spec, flag, file or output folder that cannot be used; nothing was written.
pub(crate) const BAD_INPUT: u8 = 2;
/// The sweep finished but some jobs failed (recorded with their status).
pub(crate) const JOBS_FAILED: u8 = 3;
/// Interrupted by SIGINT or SIGTERM; finished jobs are saved and the sweep resumes.
pub(crate) const INTERRUPTED: u8 = 130;

/// An error caused by the user's input: reported with exit code [`BAD_INPUT`].
#[derive(Debug)]
pub(crate) struct BadInput(pub anyhow::Error);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:#}", self.0)
    }
}

impl std::error::Error for BadInput {}

/// Marks an error as bad input.
pub(crate) fn bad(e: impl Into<anyhow::Error>) -> anyhow::Error {
    anyhow::Error::new(BadInput(e.into()))
}
