//! Exit codes, documented in docs/guide/commands.md (Exit codes).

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

/// The value parser of a count flag (`--threads`, `--tasks`, `--cpus-per-task`): clap's range
/// `1..`, so a bad value exits [`BAD_INPUT`] while the flags are parsed, with a message naming
/// the flag and the value (`--threads 0: give at least 1`).
pub(crate) fn at_least_one<T>() -> AtLeastOne<T> {
    AtLeastOne(std::marker::PhantomData)
}

/// See [`at_least_one`].
#[derive(Debug)]
pub(crate) struct AtLeastOne<T>(std::marker::PhantomData<T>);

impl<T> Clone for AtLeastOne<T> {
    fn clone(&self) -> Self {
        at_least_one()
    }
}

impl<T> clap::builder::TypedValueParser for AtLeastOne<T>
where
    T: TryFrom<u64> + Clone + Send + Sync + 'static,
    <T as TryFrom<u64>>::Error: Send + Sync + 'static + std::error::Error + ToString,
{
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<T, clap::Error> {
        clap::builder::RangedU64ValueParser::<T>::new()
            .range(1..)
            .parse_ref(cmd, arg, value)
            .map_err(|e| {
                // clap's own text for 0 ("0 is not in 1..=18446744073709551615") names the
                // flag's placeholder, not the flag as typed; other values keep clap's text.
                if value.to_str().and_then(|v| v.parse::<u64>().ok()) != Some(0) {
                    return e;
                }
                let flag = arg
                    .and_then(clap::Arg::get_long)
                    .map_or_else(String::new, |long| format!("--{long} "));
                clap::Error::raw(
                    clap::error::ErrorKind::ValueValidation,
                    format!("{flag}0: give at least 1\n"),
                )
                .with_cmd(cmd)
            })
    }
}
