//! What a newcomer trips on: specs refused with the key, value and a "did you mean", messages
//! said once, a closed pipe, a folder given where a spec goes, another sweep's part seen by
//! `status`, and `replay` saying whether it matches the folder's row.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::Stdio;
use std::sync::Arc;

use arrow::array::{Array, ArrayRef, Float64Array, RecordBatch};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::file::properties::WriterProperties;

use crate::common::{binary, exits, flocksweep, ok, stderr_of, stdout_of, write_spec};

const HEADER: &str = "version = 1\nname = \"n\"\nrealizations = 2\n";

/// A small finished sweep folder (4 jobs) of `spec` in `dir/name`.
fn finished(dir: &Path, name: &str, seed: u64) -> std::path::PathBuf {
    let spec = write_spec(
        dir,
        name,
        &format!(
            "version = 1\nname = \"{name}\"\nseed = {seed}\nrealizations = 2\n[model]\nn = 16\n\
             t_end = 2.0\n[grid]\nr = [1.0, 2.0]\n"
        ),
    );
    let out = dir.join(name);
    ok(flocksweep()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--progress", "none", "--no-plot"]));
    out
}

/// Runs `args`, expects exit 2 and that nothing was written under `dir`'s `out`; returns
/// stderr.
fn refused(dir: &Path, args: &[&str]) -> String {
    let text = stderr_of(&exits(flocksweep().current_dir(dir).args(args), 2));
    assert!(!dir.join("out").exists(), "a refused command wrote nothing");
    text
}

#[test]
fn repeated_values_and_points_are_refused_naming_the_axis_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let axis = write_spec(
        dir.path(),
        "axis",
        &format!("{HEADER}[model]\nn = 10\n[grid]\nr = [1.0, 2.0, 1.0]\n"),
    );
    let text = refused(
        dir.path(),
        &["sweep", axis.to_str().unwrap(), "--out", "out"],
    );
    assert!(
        text.contains(
            "axis.toml: grid.r = [1.0, 2.0, 1.0]: the axis r holds 1 twice (at positions 1 and 3)"
        ),
        "{text}"
    );
    let cases = write_spec(
        dir.path(),
        "cases",
        &format!(
            "{HEADER}[model]\nn = 10\n[grid]\nr = [1.0, 2.0]\n[[cases]]\nk = [0.5, 1.0]\n\
             [[cases]]\nk = [1.0, 2.0]\n"
        ),
    );
    let text = refused(
        dir.path(),
        &["plan", cases.to_str().unwrap(), "--no-calibrate"],
    );
    assert!(
        text.contains("cases[1] = the point r = 1, k = 1: cases[0] holds this point too"),
        "{text}"
    );
}

#[test]
fn typos_get_the_nearest_name_in_specs_and_flags() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_spec(dir.path(), "t", &format!("{HEADER}[model]\nt_ned = 5.0\n"));
    let text = refused(
        dir.path(),
        &["sweep", model.to_str().unwrap(), "--out", "out"],
    );
    assert!(
        text.contains("t.toml: model.t_ned = 5.0: unknown parameter; did you mean `t_end`?"),
        "{text}"
    );
    let grid = write_spec(
        dir.path(),
        "g",
        &format!("{HEADER}[grid]\nK = [0.1, 0.2]\n"),
    );
    let text = refused(dir.path(), &["plan", grid.to_str().unwrap()]);
    assert!(
        text.contains("grid.K = [0.1, 0.2]: unknown parameter; did you mean `k`?"),
        "{text}"
    );
    let top = write_spec(
        dir.path(),
        "top",
        "version = 1\nname = \"n\"\nrelizations = 2\n",
    );
    let text = refused(dir.path(), &["plan", top.to_str().unwrap()]);
    assert!(
        text.contains("unknown field `relizations`")
            && text.contains("; did you mean `realizations`?"),
        "{text}"
    );
    // Flags: clap's tip for a flag, the model's suggestion for a name a flag takes.
    let text = refused(dir.path(), &["run", "--t-ned", "5", "--out", "out"]);
    assert!(
        text.contains("tip: a similar argument exists: '--t-end'"),
        "{text}"
    );
    let folder = finished(dir.path(), "done", 1);
    let text = refused(
        dir.path(),
        &["plot", folder.to_str().unwrap(), "--z", "thetaerr"],
    );
    assert!(
        text.contains("--z thetaerr: no such observable; did you mean `theta_err`?"),
        "{text}"
    );
    let text = refused(dir.path(), &["plot", folder.to_str().unwrap(), "--x", "rr"]);
    assert!(
        text.contains("--x rr: no such parameter; did you mean `r`?"),
        "{text}"
    );
}

#[test]
fn a_missing_spec_says_its_os_error_once_and_a_folder_is_a_sweep_or_refused() {
    let dir = tempfile::tempdir().unwrap();
    let text = refused(dir.path(), &["sweep", "nope.toml", "--out", "out"]);
    assert_eq!(
        text.trim_end(),
        "error: nope.toml: cannot read the spec: No such file or directory (os error 2)"
    );
    std::fs::create_dir(dir.path().join("empty")).unwrap();
    let text = refused(dir.path(), &["sweep", "empty"]);
    assert_eq!(
        text.trim_end(),
        "error: empty: a folder, not a spec: give a spec file (e.g. sweeps/quick.toml), or a \
         sweep folder, one that holds spec.toml"
    );
    // A sweep folder resumes from its own spec, into itself (here: already complete).
    let folder = finished(dir.path(), "done", 1);
    let text = stderr_of(&ok(flocksweep().arg("sweep").arg(&folder).args([
        "--progress",
        "none",
        "--no-plot",
    ])));
    assert!(
        text.contains(&format!(
            "{} is a sweep folder: resuming it from its spec.toml",
            folder.display()
        )) && text.contains("4/4 jobs done"),
        "{text}"
    );
    let text = refused(
        dir.path(),
        &["sweep", folder.to_str().unwrap(), "--out", "elsewhere"],
    );
    assert!(
        text.contains("is a sweep folder, which resumes into itself"),
        "{text}"
    );
}

#[test]
fn a_closed_pipe_ends_the_command_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let spec = crate::common::repo_root().join("sweeps/quick.toml");
    // `plan` prints its header, then calibrates, then prints the rest: by then the reader
    // (`| head -1`) is gone.
    let mut child = std::process::Command::new(binary())
        .arg("plan")
        .arg(&spec)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("sweep \"quick\""), "{first}");
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "{stderr}");
    assert_eq!(stderr, "", "quiet: no panic, no message");
}

#[test]
fn status_reports_another_sweeps_part_as_sweep_refuses_it_and_no_progress_line_precedes() {
    let dir = tempfile::tempdir().unwrap();
    let mine = finished(dir.path(), "mine", 1);
    let other = finished(dir.path(), "other", 2);
    let part = std::fs::read_dir(other.join("parts"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let planted = mine.join("parts").join(part.file_name().unwrap());
    std::fs::copy(&part, &planted).unwrap();
    let status = exits(flocksweep().arg("status").arg(&mine), 2);
    let text = stderr_of(&status);
    assert!(
        text.contains(&format!(
            "warning: {}: none of its 4 jobs is a job of this folder's spec",
            planted.display()
        )) && text.contains("`flocksweep sweep` and `merge` refuse the folder until then"),
        "{text}"
    );
    let text = stderr_of(&exits(
        flocksweep()
            .arg("sweep")
            .arg(mine.join("spec.toml"))
            .arg("--out")
            .arg(&mine)
            .args(["--progress", "counter", "--no-plot"]),
        2,
    ));
    assert!(
        text.contains("none of its 4 jobs is a job of this folder's spec"),
        "{text}"
    );
    assert!(
        !text.contains("jobs done"),
        "no progress line before a refusal: {text}"
    );
}

/// Rewrites `runs.parquet` of `dir` with `column` of row `row` set to `value`, keeping its
/// schema and metadata.
fn edit_row(dir: &Path, column: &str, row: usize, value: f64) {
    let path = dir.join("runs.parquet");
    let builder =
        ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&path).unwrap()).unwrap();
    let meta = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .cloned();
    let schema = builder.schema().clone();
    let batches: Vec<RecordBatch> = builder.build().unwrap().map(Result::unwrap).collect();
    let props = WriterProperties::builder()
        .set_key_value_metadata(meta)
        .build();
    let mut w =
        ArrowWriter::try_new(std::fs::File::create(&path).unwrap(), schema, Some(props)).unwrap();
    let mut offset = 0;
    for b in batches {
        let i = b.schema().index_of(column).unwrap();
        let mut columns: Vec<ArrayRef> = b.columns().to_vec();
        let old = columns[i].as_any().downcast_ref::<Float64Array>().unwrap();
        let edited: Float64Array = (0..old.len())
            .map(|j| {
                if offset + j == row {
                    Some(value)
                } else {
                    old.is_valid(j).then(|| old.value(j))
                }
            })
            .collect();
        columns[i] = Arc::new(edited);
        offset += b.num_rows();
        w.write(&RecordBatch::try_new(b.schema(), columns).unwrap())
            .unwrap();
    }
    w.close().unwrap();
}

#[test]
fn replay_says_whether_it_matches_the_row_and_what_differs() {
    let dir = tempfile::tempdir().unwrap();
    let folder = finished(dir.path(), "done", 3);
    let replay = |extra: &[&str], code: i32| {
        stderr_of(&exits(
            flocksweep()
                .arg("replay")
                .arg(&folder)
                .args(["--point", "1", "--realization", "1", "--force"])
                .args(extra),
            code,
        ))
    };
    let text = replay(&[], 0);
    assert!(
        text.contains("the replay matches runs.parquet: ") && text.contains("bit for bit"),
        "{text}"
    );
    ok(flocksweep().arg("replay").arg(&folder).args([
        "--point",
        "1",
        "--realization",
        "1",
        "--force",
        "--check",
    ]));
    // Row 3 is point 1, realization 1.
    edit_row(&folder, "theta_err", 3, 0.125);
    let text = replay(&[], 0);
    assert!(
        text.contains("the replay differs from runs.parquet in 1 of ")
            && text.contains("(in runs.parquet: 0.125)"),
        "{text}"
    );
    assert!(text.contains("theta_err = "), "{text}");
    replay(&["--check"], 1);
}

#[test]
fn plan_times_one_pilot_per_point_but_t_end_and_window_and_prices_every_job() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(
        dir.path(),
        "p",
        &format!(
            "{HEADER}[model]\nn = 12\n[grid]\nk = [0.0, 1.0]\nr = [1.0, 2.0]\nt_end = [0.5, 1.0]\n"
        ),
    );
    let text = stdout_of(&ok(flocksweep().current_dir(dir.path()).args([
        "plan",
        spec.to_str().unwrap(),
        "--threads",
        "2",
    ])));
    // 2 K × 2 r groups (t_end aside), each timed on its longest job.
    assert!(
        text.contains("4 pilot runs (r = 1 … 2, each the longest job"),
        "{text}"
    );
    let cpu_s: f64 = text
        .split("CPU-hours (")
        .nth(1)
        .and_then(|rest| rest.split(" CPU-s)").next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no estimated CPU-s in {text}"));
    assert!(cpu_s > 0.0 && cpu_s < 60.0, "{cpu_s}");
    assert!(text.contains("on 2 threads"), "{text}");
    assert!(!dir.path().join("out").exists(), "plan writes nothing");
}
