//! Shared helpers of the end-to-end tests: the binary, its exit checks, temporary folders,
//! Parquet tables.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::Duration;

use arrow::util::display::{ArrayFormatter, FormatOptions};
use assert_cmd::Command;
use assert_cmd::assert::{Assert, OutputAssertExt};

/// The path of the `flocksweep` binary of this workspace, built (or brought up to date) once
/// per test process with the same profile as the tests: this package is not the binary's own,
/// so cargo neither builds it for these tests nor sets `CARGO_BIN_EXE_flocksweep`.
pub(crate) fn binary() -> PathBuf {
    static BINARY: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BINARY
        .get_or_init(|| {
            if let Some(path) = std::env::var_os("CARGO_BIN_EXE_flocksweep") {
                return PathBuf::from(path);
            }
            // target/<profile>/deps/<test binary> → target/<profile>/flocksweep
            let exe = std::env::current_exe().unwrap();
            let profile_dir = exe.parent().and_then(Path::parent).unwrap().to_path_buf();
            let release = profile_dir.file_name().is_some_and(|n| n == "release");
            let target_dir = profile_dir.parent().unwrap();
            let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
            let mut build = std::process::Command::new(cargo);
            build
                .args([
                    "build",
                    "--quiet",
                    "-p",
                    "flocksweep",
                    "--bin",
                    "flocksweep",
                ])
                .arg("--target-dir")
                .arg(target_dir);
            if release {
                build.arg("--release");
            }
            build.current_dir(repo_root()).assert().success();
            profile_dir.join(format!("flocksweep{}", std::env::consts::EXE_SUFFIX))
        })
        .clone()
}

/// The `flocksweep` binary, with the environment variables it reads cleared.
pub(crate) fn flocksweep() -> Command {
    let mut cmd = Command::new(binary());
    cmd.env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_CPUS_PER_TASK")
        .env_remove("FLOCKSWEEP_KERNEL")
        .env_remove("FLOCKSWEEP_NEIGHBOURS");
    cmd
}

/// Runs `cmd` and checks that it exits 0. When it does not, assert_cmd's panic message shows
/// the command line, the exit status, stdout and stderr, so no test has to print them itself.
pub(crate) fn ok(cmd: &mut Command) -> Assert {
    cmd.assert().success()
}

/// Runs `cmd` and checks that it exits with `code` (2 for bad input, 3 for failed or missing
/// jobs, 130 for an interruption), with the same panic message as [`ok`] when it does not.
pub(crate) fn exits(cmd: &mut Command, code: i32) -> Assert {
    cmd.assert().code(code)
}

/// What a finished command wrote to stdout, as text.
pub(crate) fn stdout_of(assert: &Assert) -> String {
    String::from_utf8_lossy(&assert.get_output().stdout).into_owned()
}

/// What a finished command wrote to stderr, as text.
pub(crate) fn stderr_of(assert: &Assert) -> String {
    String::from_utf8_lossy(&assert.get_output().stderr).into_owned()
}

/// The root of the repository (for `sweeps/`).
pub(crate) fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// A whole Parquet file as column name → values rendered exactly (floats round-trip).
pub(crate) fn table(path: &Path) -> BTreeMap<String, Vec<String>> {
    let (batches, _) =
        flocksweep_sweep::folder::store::read_parquet(path).unwrap_or_else(|e| panic!("{e}"));
    let mut out: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for batch in &batches {
        let schema = batch.schema();
        for (field, col) in schema.fields().iter().zip(batch.columns()) {
            let fmt =
                ArrayFormatter::try_new(col.as_ref(), &FormatOptions::default().with_null("null"))
                    .unwrap();
            let values = out.entry(field.name().clone()).or_default();
            for i in 0..col.len() {
                values.push(fmt.value(i).to_string());
            }
        }
    }
    out
}

/// A table without its timing column, for value-for-value comparisons.
pub(crate) fn without_timing(
    mut t: BTreeMap<String, Vec<String>>,
) -> BTreeMap<String, Vec<String>> {
    t.remove("wall_s");
    t
}

/// Writes a spec into `dir` and returns its path.
pub(crate) fn write_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// Files under `dir`, recursively, relative to it.
pub(crate) fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(
                    files_under(&p)
                        .into_iter()
                        .map(|f| Path::new(e.file_name().to_str().unwrap()).join(f)),
                );
            } else {
                out.push(PathBuf::from(e.file_name()));
            }
        }
    }
    out.sort();
    out
}

/// Jobs saved in the checkpoint parts of `out` (0 before it has any).
pub(crate) fn rows_in_parts(out: &Path) -> usize {
    if !out.join("parts").is_dir() {
        return 0;
    }
    flocksweep_sweep::folder::checkpoint::load_completed(out, &|_| {})
        .unwrap()
        .len()
}

/// Waits until the running `child` has saved more than `above` jobs into `out`'s parts (a
/// checkpoint of its own), polling every 2 ms; false if it exited first. Tests interrupt a
/// sweep at this event, plus a random delay, never at a fixed time: however fast or slow the
/// machine, the sweep has saved some jobs and has jobs left.
pub(crate) fn wait_for_saved_jobs(child: &mut Child, out: &Path, above: usize) -> bool {
    loop {
        if rows_in_parts(out) > above {
            return true;
        }
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}
