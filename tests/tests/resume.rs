//! Interrupt-proof sweeps end to end: kill -9, SIGINT, SIGTERM, corrupt checkpoints, changed
//! and extended specs, bad input, write failures. Every resumed result is compared value for
//! value with an uninterrupted run.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use assert_cmd::assert::OutputAssertExt;

use crate::common::{
    binary, exits, files_under, flocksweep, ok, rows_in_parts, stderr_of, table,
    wait_for_saved_jobs, without_timing, write_spec,
};

/// 400 short jobs (about 15 ms each) with checkpoints every 0.1 s or 8 jobs, so that an
/// interruption at any moment finds some jobs saved and some not.
const SPEC: &str = r#"
version = 1
name = "resume"
seed = 3
realizations = 8
[model]
n = 80
t_end = 20.0
[grid]
r = { linspace = [0.5, 4.0, 10] }
k = [0.2, 0.6, 1.0, 1.4, 1.8]
"#;

/// The uninterrupted run of [`SPEC`], computed once for every test of this file.
fn reference() -> &'static Path {
    static REFERENCE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    REFERENCE.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let spec = write_spec(&dir, "resume", SPEC);
        let out = dir.join("reference");
        run_to_end(&spec, &out);
        out
    })
}

fn spawn_sweep(spec: &Path, out: &Path) -> Child {
    Command::new(binary())
        .arg("sweep")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args([
            "--progress",
            "none",
            "--no-plot",
            "--threads",
            "2",
            "--checkpoint-every",
            "0.1",
            "--batch-size",
            "8",
        ])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn run_to_end(spec: &Path, out: &Path) -> String {
    let output = spawn_sweep(spec, out).wait_with_output().unwrap();
    stderr_of(&output.assert().success())
}

fn assert_same_results(a: &Path, b: &Path) {
    for file in ["runs.parquet", "summary.parquet"] {
        assert_eq!(
            without_timing(table(&a.join(file))),
            without_timing(table(&b.join(file))),
            "{file} differs"
        );
    }
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) on the PID of a child this test spawned and has not yet reaped.
    assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
}

#[test]
fn kill_9_at_random_moments_loses_nothing_finished() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "resume", SPEC);
    let (reference, killed) = (reference(), dir.path().join("killed"));

    // A small LCG seeded by the clock picks the moments; they are printed for a rerun.
    let mut state = Instant::now().elapsed().as_nanos() as u64 ^ std::process::id() as u64;
    let mut kills = 0;
    let mut saved = Vec::new();
    while kills < 6 {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        // After this run's first checkpoint, 0 to 60 ms on: any moment of the next batch,
        // its write included.
        let delay = Duration::from_millis((state >> 33) % 60);
        let before = rows_in_parts(&killed);
        let mut child = spawn_sweep(&spec, &killed);
        if !wait_for_saved_jobs(&mut child, &killed, before) {
            break; // Finished before the kill: nothing left to interrupt.
        }
        std::thread::sleep(delay);
        if child.try_wait().unwrap().is_some() {
            break;
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        kills += 1;
        saved.push((delay.as_millis(), rows_in_parts(&killed)));
    }
    eprintln!("kill -9 after (ms past the run's first checkpoint, jobs saved so far): {saved:?}");
    assert!(
        kills >= 5,
        "the sweep finished too fast to be killed 5 times: {saved:?}"
    );
    assert!(
        saved.windows(2).all(|w| w[1].1 >= w[0].1),
        "saved jobs never decrease: {saved:?}"
    );
    let stderr = run_to_end(&spec, &killed);
    assert!(stderr.contains("resuming:"), "{stderr}");
    assert_same_results(reference, &killed);
}

#[test]
fn sigint_and_sigterm_stop_cleanly_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "resume", SPEC);
    let reference = reference();
    for (sig, name) in [(libc::SIGINT, "int"), (libc::SIGTERM, "term")] {
        let out = dir.path().join(name);
        let mut child = spawn_sweep(&spec, &out);
        // At the sweep's first checkpoint, not at a fixed time: some jobs saved, most left.
        assert!(
            wait_for_saved_jobs(&mut child, &out, 0),
            "{name}: exited early"
        );
        signal(&child, sig);
        let stopped = child.wait_with_output().unwrap().assert().code(130);
        let stderr = stderr_of(&stopped);
        assert!(
            stderr.contains("resume with: flocksweep sweep"),
            "{name}: {stderr}"
        );
        assert!(
            !out.join("runs.parquet").exists(),
            "{name}: final files written early"
        );
        let done = rows_in_parts(&out);
        assert!(done > 0 && done < 400, "{name}: {done} jobs saved");
        let status = flocksweep().arg("status").arg(&out).output().unwrap();
        let text = String::from_utf8_lossy(&status.stdout);
        assert!(text.contains(&format!("{done}/400 jobs done")), "{text}");
        let stderr = run_to_end(&spec, &out);
        assert!(
            stderr.contains(&format!("resuming: {done} of 400 jobs already done")),
            "{stderr}"
        );
        assert_same_results(reference, &out);
    }
}

#[test]
fn a_corrupt_checkpoint_is_detected_and_its_jobs_rerun() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "resume", SPEC);
    let (reference, damaged) = (reference(), dir.path().join("damaged"));
    run_to_end(&spec, &damaged);
    let parts = flocksweep_sweep::folder::checkpoint::part_files(&damaged).unwrap();
    assert!(parts.len() >= 3);
    // A crash mid-write: half a file. And garbage bytes in another.
    let half = std::fs::read(&parts[0]).unwrap();
    std::fs::write(&parts[0], &half[..half.len() / 2]).unwrap();
    let mut bytes = std::fs::read(&parts[1]).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid..mid + 16].fill(0xAB);
    std::fs::write(&parts[1], &bytes).unwrap();
    std::fs::remove_file(damaged.join("runs.parquet")).unwrap();
    let status = flocksweep().arg("status").arg(&damaged).output().unwrap();
    let text = String::from_utf8_lossy(&status.stdout).to_string();
    assert!(
        !text.contains("400/400"),
        "the damaged parts must not count as done: {text}"
    );
    let stderr = run_to_end(&spec, &damaged);
    assert!(
        stderr.contains("unreadable checkpoint set aside"),
        "{stderr}"
    );
    assert!(parts[0].with_extension("parquet.corrupt").exists());
    assert!(
        parts[1].with_extension("parquet.corrupt").exists(),
        "damage inside a file is caught by its hash"
    );
    assert_same_results(reference, &damaged);
}

#[test]
fn changed_specs_are_refused_and_extensions_run_only_new_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "resume", SPEC);
    let out = dir.path().join("out");
    run_to_end(&spec, &out);
    let before = std::fs::read(out.join("runs.parquet")).unwrap();

    let changed = write_spec(
        dir.path(),
        "changed",
        &SPEC.replace("t_end = 20.0", "t_end = 19.0"),
    );
    let refused = exits(
        flocksweep()
            .arg("sweep")
            .arg(&changed)
            .arg("--out")
            .arg(&out),
        2,
    );
    let stderr = stderr_of(&refused);
    assert!(
        stderr.contains("parameter t_end changed from 20 to 19") && stderr.contains("--force"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(out.join("runs.parquet")).unwrap(),
        before,
        "nothing overwritten"
    );
    let reseeded = write_spec(
        dir.path(),
        "reseeded",
        &SPEC.replace("seed = 3", "seed = 4"),
    );
    let refused = exits(
        flocksweep()
            .arg("sweep")
            .arg(&reseeded)
            .arg("--out")
            .arg(&out),
        2,
    );
    assert!(stderr_of(&refused).contains("seed changed from 3 to 4"));

    // More realizations and a new K column: only the new jobs run.
    let extended_text = SPEC
        .replace("realizations = 8", "realizations = 10")
        .replace("1.8]", "1.8, 2.2]");
    let extended = write_spec(dir.path(), "extended", &extended_text);
    let stderr = run_to_end(&extended, &out);
    assert!(
        stderr.contains("resuming: 400 of 600 jobs already done"),
        "{stderr}"
    );
    let fresh = dir.path().join("fresh");
    run_to_end(&write_spec(dir.path(), "fresh", &extended_text), &fresh);
    assert_same_results(&fresh, &out);

    // --force moves the folder aside and starts over.
    ok(flocksweep()
        .arg("sweep")
        .arg(&changed)
        .arg("--out")
        .arg(&out)
        .args(["--force", "--no-plot", "--progress", "none"]));
    let aside: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with("out.old-"))
        .collect();
    assert_eq!(aside.len(), 1, "{aside:?}");
    assert!(dir.path().join(&aside[0]).join("runs.parquet").exists());
}

#[test]
fn a_write_failure_is_reported_and_the_folder_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "resume", SPEC);
    let (reference, out) = (reference(), dir.path().join("out"));
    let failed = exits(
        flocksweep()
            .arg("sweep")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .args(["--progress", "none", "--no-plot", "--batch-size", "16"])
            .env("FLOCKSWEEP_FAIL_AFTER_CHECKPOINTS", "3"),
        1,
    );
    let stderr = stderr_of(&failed);
    assert!(
        stderr.contains("no space left on device")
            && stderr.contains("rerun the same command to resume"),
        "{stderr}"
    );
    assert_eq!(
        rows_in_parts(&out),
        48,
        "three checkpoints of 16 jobs survive"
    );
    assert!(
        files_under(&out.join("parts"))
            .iter()
            .all(|f| !f.to_string_lossy().contains(".tmp")),
        "no temporary files left"
    );
    let stderr = run_to_end(&spec, &out);
    assert!(stderr.contains("resuming: 48 of 400"), "{stderr}");
    assert_same_results(reference, &out);
}

#[test]
fn failed_jobs_are_recorded_counted_and_left_out_of_averages() {
    let dir = tempfile::tempdir().unwrap();
    let text = SPEC.replace(
        "k = [0.2, 0.6, 1.0, 1.4, 1.8]",
        "k = [1.0]\nv = [0.1, 1e308]",
    );
    let spec = write_spec(dir.path(), "failing", &text);
    let out = dir.path().join("out");
    let finished = exits(
        flocksweep()
            .arg("sweep")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .args(["--progress", "none", "--no-plot"]),
        3,
    );
    let stderr = stderr_of(&finished);
    assert!(stderr.contains("80 failed"), "{stderr}");
    let runs = table(&out.join("runs.parquet"));
    let failed: Vec<usize> = (0..runs["status"].len())
        .filter(|&i| runs["status"][i] != "ok")
        .collect();
    assert_eq!(failed.len(), 80);
    assert!(
        failed
            .iter()
            .all(|&i| runs["v"][i] == "1e308" && runs["status"][i].contains("non-finite state"))
    );
    assert!(failed.iter().all(|&i| runs["theta_err"][i] == "null"));
    let summary = table(&out.join("summary.parquet"));
    for p in 0..summary["point"].len() {
        let fast = summary["v"][p] == "1e308";
        assert_eq!(summary["failed"][p], if fast { "8" } else { "0" });
        assert_eq!(summary["theta_err_mean"][p] == "null", fast);
    }
}

#[test]
fn a_table_of_bad_inputs_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("a-file");
    std::fs::write(&blocker, "not a folder").unwrap();
    let spec_cases: Vec<(&str, String, &str)> = vec![
        (
            "malformed",
            SPEC.replace("[grid]", "[grid"),
            "malformed.toml",
        ),
        (
            "unknown_top",
            SPEC.replace("seed = 3", "sed = 3"),
            "unknown field `sed`",
        ),
        (
            "unknown_model",
            SPEC.replace("n = 80", "agents = 80"),
            "model.agents",
        ),
        (
            "wrong_type",
            SPEC.replace("seed = 3", "seed = \"three\""),
            "seed",
        ),
        (
            "version",
            SPEC.replace("version = 1", "version = 7"),
            "version = 7",
        ),
        (
            "zero_realizations",
            SPEC.replace("realizations = 8", "realizations = 0"),
            "realizations = 0",
        ),
        (
            "empty_axis",
            SPEC.replace("k = [0.2, 0.6, 1.0, 1.4, 1.8]", "k = []"),
            "grid.k = []: the axis is empty",
        ),
        (
            "nan_axis",
            SPEC.replace("k = [0.2, 0.6, 1.0, 1.4, 1.8]", "k = [0.2, nan]"),
            "grid.k",
        ),
        (
            "inf_logspace",
            SPEC.replace(
                "k = [0.2, 0.6, 1.0, 1.4, 1.8]",
                "k = { logspace = [0, 400, 3] }",
            ),
            "not finite",
        ),
        (
            "one_agent",
            SPEC.replace("n = 80", "n = 1"),
            "model.n = 1: n = 1 is invalid: must be a whole number >= 2",
        ),
        (
            "fractional_count",
            SPEC.replace("n = 80", "n = 10.5"),
            "model.n = 10.5: n = 10.5 is invalid: must be a whole number >= 2",
        ),
        (
            "fixed_and_swept",
            SPEC.replace("n = 80", "n = 80\nk = 0.5"),
            "k is also fixed in [model] (k = 0.5): set it in one place",
        ),
        (
            "unknown_noise_scheme",
            SPEC.replace("n = 80", "n = 80\nnoise_scheme = \"ito\""),
            "model.noise_scheme",
        ),
        (
            "numeric_noise_scheme",
            SPEC.replace("n = 80", "n = 80\nnoise_scheme = 2"),
            "noise_scheme is \"euler-maruyama\", \"drift-d\", \"drift-sqrt2d\"",
        ),
        (
            "window_above_one",
            SPEC.replace("n = 80", "n = 80\nwindow = 1.5"),
            "model.window = 1.5",
        ),
        (
            "zero_radius",
            SPEC.replace("[0.5, 4.0, 10]", "[0.0, 4.0, 10]"),
            "grid.r = 0",
        ),
        (
            "negative_dt",
            SPEC.replace("t_end = 20.0", "t_end = 20.0\ndt = -0.01"),
            "model.dt = -0.01",
        ),
        (
            "not_whole_steps",
            SPEC.replace("t_end = 20.0", "t_end = 20.005"),
            "model.t_end = 20.005",
        ),
        (
            "negative_noise",
            SPEC.replace("t_end = 20.0", "t_end = 20.0\nnoise = -0.1"),
            "model.noise = -0.1",
        ),
        (
            "unknown_axis",
            SPEC.replace("k = [0.2", "kappa = [0.2"),
            "grid.kappa",
        ),
        (
            "zero_num",
            SPEC.replace("[0.5, 4.0, 10]", "[0.5, 4.0, 0]"),
            "num must be",
        ),
        (
            "zero_step",
            SPEC.replace(
                "{ linspace = [0.5, 4.0, 10] }",
                "{ range = [0.5, 4.0, 0.0] }",
            ),
            "step > 0",
        ),
        (
            "bad_model",
            SPEC.replace("n = 80", "n = 80\nmodel = \"flock\""),
            "model.model",
        ),
        (
            "fractional_n",
            SPEC.replace("n = 80", "n = 80.5"),
            "model.n = 80.5",
        ),
        (
            "axis_in_model",
            SPEC.replace("n = 80", "n = [40, 50]"),
            "put axes in [grid]",
        ),
        (
            "bad_name",
            SPEC.replace("name = \"resume\"", "name = \"a/b\""),
            "name = \"a/b\"",
        ),
        (
            "unknown_seeding",
            SPEC.replace("seed = 3", "seed = 3\nseeding = \"random\""),
            "seeding",
        ),
    ];
    let mut checked = 0;
    for (name, text, needle) in &spec_cases {
        let spec = write_spec(dir.path(), name, text);
        let out = dir.path().join(format!("out-{name}"));
        let refused = exits(
            flocksweep().arg("sweep").arg(&spec).arg("--out").arg(&out),
            2,
        );
        let stderr = stderr_of(&refused);
        assert!(
            stderr.contains(&format!("{name}.toml")),
            "{name}: no file name in {stderr}"
        );
        assert!(
            stderr.contains(needle),
            "{name}: {needle:?} not in {stderr}"
        );
        assert!(!out.exists(), "{name}: wrote {}", out.display());
        checked += 1;
    }
    let good = write_spec(dir.path(), "good", SPEC);
    let flag_cases: Vec<(&str, Vec<String>, &str)> = vec![
        (
            "missing_spec",
            vec![
                "sweep".into(),
                dir.path().join("nope.toml").display().to_string(),
            ],
            "nope.toml: cannot read the spec",
        ),
        (
            "threads_zero",
            vec![
                "sweep".into(),
                good.display().to_string(),
                "--threads".into(),
                "0".into(),
            ],
            "--threads 0",
        ),
        (
            "bad_shard",
            vec![
                "sweep".into(),
                good.display().to_string(),
                "--shard".into(),
                "3/2".into(),
            ],
            "--shard \"3/2\"",
        ),
        (
            "bad_interval",
            vec![
                "sweep".into(),
                good.display().to_string(),
                "--checkpoint-every".into(),
                "0".into(),
            ],
            "--checkpoint-every 0",
        ),
        (
            "unwritable_out",
            vec![
                "sweep".into(),
                good.display().to_string(),
                "--out".into(),
                blocker.join("sub").display().to_string(),
            ],
            "cannot write the output folder",
        ),
    ];
    for (name, args, needle) in &flag_cases {
        let out = dir.path().join(format!("out-{name}"));
        let mut cmd = flocksweep();
        cmd.args(args);
        if !args.iter().any(|a| a == "--out") {
            cmd.arg("--out").arg(&out);
        }
        let stderr = stderr_of(&exits(&mut cmd, 2));
        assert!(
            stderr.contains(needle),
            "{name}: {needle:?} not in {stderr}"
        );
        assert!(!out.exists(), "{name}: wrote {}", out.display());
        checked += 1;
    }
    assert!(!blocker.join("sub").exists());
    assert!(checked >= 20);
    // A folder holding something else is not touched.
    let foreign = dir.path().join("foreign");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("thesis.tex"), "precious").unwrap();
    let refused = exits(
        flocksweep()
            .arg("sweep")
            .arg(&good)
            .arg("--out")
            .arg(&foreign),
        2,
    );
    assert!(stderr_of(&refused).contains("holds no flocksweep sweep"));
    assert_eq!(files_under(&foreign), [PathBuf::from("thesis.tex")]);
}

/// Copies the tree `from` into `to`.
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

#[test]
fn a_folder_made_by_the_previous_engine_is_refused_and_left_as_it_was() {
    // tests/data/old-release/folder: shard 1 of 2 of its spec, written by flocksweep 0.1.0 at
    // commit b5cd134, engine 1 (before the canonical agent order). Today's engine gives other
    // bits for the same jobs, so resuming must refuse, naming the engine change, and change
    // nothing; the job keys in the old part must still be today's keys.
    let data = crate::common::repo_root().join("tests/data/old-release");
    let spec = data.join("spec.toml");
    let tmp = tempfile::tempdir().unwrap();
    let old = tmp.path().join("old");
    copy_tree(&data.join("folder"), &old);
    let contents = |dir: &Path| -> Vec<(PathBuf, Vec<u8>)> {
        files_under(dir)
            .into_iter()
            .map(|f| (f.clone(), std::fs::read(dir.join(&f)).unwrap()))
            .collect()
    };
    let before = contents(&old);
    for args in [vec!["sweep"], vec!["merge"]] {
        let mut cmd = flocksweep();
        cmd.args(&args);
        if args[0] == "sweep" {
            cmd.arg(&spec)
                .arg("--out")
                .arg(&old)
                .args(["--progress", "none"]);
        } else {
            cmd.arg(&old);
        }
        let stderr = stderr_of(&exits(&mut cmd, 2));
        for needle in [
            "part-s0001of0002-000000-17ee0b93d2fde29a.parquet",
            "engine 1",
            "this is engine 2",
            "canonical",
            "new folder",
        ] {
            assert!(
                stderr.contains(needle),
                "{args:?}: {needle:?} missing: {stderr}"
            );
        }
        assert_eq!(contents(&old), before, "{args:?}: the folder changed");
    }
    // The keys stay valid: every job of the old part is a job of a fresh run, by its key.
    let fresh = tmp.path().join("fresh");
    run_to_end(&spec, &fresh);
    let part = old.join("parts/part-s0001of0002-000000-17ee0b93d2fde29a.parquet");
    let old_keys = table(&part).remove("job_key").unwrap();
    let new_keys = table(&fresh.join("runs.parquet"))
        .remove("job_key")
        .unwrap();
    assert_eq!(old_keys.len(), 4);
    assert!(
        old_keys.iter().all(|k| new_keys.contains(k)),
        "{old_keys:?}"
    );
}

#[test]
fn a_folder_made_by_the_release_before_noise_scheme_resumes_to_the_same_results() {
    // tests/data/engine2-release/folder: shard 1 of 2 (7 of its 8 jobs, with noise), written
    // by the binary of commit 35e5363, before `noise_scheme` and `window` were parameters.
    // Both stay out of the job key at their defaults, so today's binary must take those jobs
    // as done, run only the missing one, and end with the runs of a fresh folder, value for
    // value. The old part has no noise_scheme or window column; the final files have both.
    let data = crate::common::repo_root().join("tests/data/engine2-release");
    let spec = data.join("spec.toml");
    let tmp = tempfile::tempdir().unwrap();
    let old = tmp.path().join("old");
    copy_tree(&data.join("folder"), &old);
    let stderr = run_to_end(&spec, &old);
    assert!(
        stderr.contains("7 of 8 jobs already done"),
        "the old jobs were not taken as done: {stderr}"
    );
    let fresh = tmp.path().join("fresh");
    run_to_end(&spec, &fresh);
    // The observables added since are null for the 7 old jobs (their parts lack them) and the
    // fresh folder's for the one job run now; every other column is the fresh folder's.
    let added = ["cluster_heading_spread", "theta_err_trend"];
    let (mut runs, mut want) = (
        without_timing(table(&old.join("runs.parquet"))),
        without_timing(table(&fresh.join("runs.parquet"))),
    );
    for name in added {
        let (got, all) = (runs.remove(name).unwrap(), want.remove(name).unwrap());
        let new: Vec<usize> = (0..got.len()).filter(|&i| got[i] != "null").collect();
        assert_eq!(new.len(), 1, "{name}: {got:?}");
        assert_eq!(got[new[0]], all[new[0]], "{name}");
    }
    assert_eq!(runs, want, "runs.parquet differs");
    assert_eq!(runs["noise_scheme"], vec!["euler-maruyama"; 8]);
    assert_eq!(runs["window"], vec!["0.05"; 8]);
}

#[test]
fn status_after_an_interrupt_and_a_pause_reports_the_running_throughput_and_how_to_resume() {
    // Interrupted, left for 5 s, then resumed: the throughput must be the rate at which jobs
    // ran, not the jobs over first-to-last checkpoint (which would count the 5 s), and the
    // interrupted folder's status must give the command that resumes it.
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "resume", SPEC);
    let out = dir.path().join("paused");
    let mut child = spawn_sweep(&spec, &out);
    assert!(
        wait_for_saved_jobs(&mut child, &out, 0),
        "the sweep exited early"
    );
    signal(&child, libc::SIGINT);
    child.wait_with_output().unwrap().assert().code(130);
    let status = || {
        let output = flocksweep().arg("status").arg(&out).output().unwrap();
        String::from_utf8_lossy(&output.stdout).into_owned()
    };
    let text = status();
    // The folder's own spec.toml (the spec a folder was made from is not recorded elsewhere),
    // which resumes it: the same text, so the same keys.
    let resume = format!(
        "final files: not yet; to resume: flocksweep sweep {} --out {}",
        out.join("spec.toml").display(),
        out.display()
    );
    assert!(text.contains(&resume), "{text}");
    std::thread::sleep(Duration::from_secs(5));
    run_to_end(&spec, &out);
    let text = status();
    let rate: f64 = text
        .split("throughput: ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no throughput in {text}"));
    assert!(
        text.contains("(2 runs; gaps between runs left out)"),
        "{text}"
    );
    // The jobs' own rate: both workers busy, each job taking its recorded wall time.
    let walls: Vec<f64> = table(&out.join("runs.parquet"))["wall_s"]
        .iter()
        .map(|w| w.parse().unwrap())
        .collect();
    let own = 2.0 * walls.len() as f64 / walls.iter().sum::<f64>();
    assert!(
        rate > own / 1.5 && rate < own * 1.5,
        "status says {rate:.1} jobs/s, the jobs ran at {own:.1}: {text}"
    );
    assert!(text.contains("final files: written"), "{text}");
}
