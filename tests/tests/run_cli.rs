//! `flocksweep run` end to end: its files, its flags and its refusals.

use crate::common::{exits, files_under, flocksweep, ok, stderr_of, stdout_of, table};

#[test]
fn run_writes_observables_and_recorded_states() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let first = ok(flocksweep()
        .args([
            "run",
            "--n",
            "30",
            "--t-end",
            "2",
            "--record-every",
            "50",
            "--seed",
            "4",
            "--out",
        ])
        .arg(&out));
    let line: serde_json::Value = serde_json::from_slice(&first.get_output().stdout).unwrap();
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("observables.json")).unwrap())
            .unwrap();
    for key in [
        "model",
        "n",
        "l",
        "v",
        "r",
        "k",
        "noise",
        "dt",
        "t_end",
        "sample_every",
        "a",
        "b",
        "seed",
        "realization",
        "steps",
        "wall_s",
        "lambda2_g0",
        "clusters_g0",
        "clusters",
        "theta_err",
        "theta_err_raw",
        "synchronized",
        "clusters_stable",
        "spread",
        "polarization",
        "largest_cluster",
        "min_distance",
    ] {
        assert!(file.get(key).is_some(), "observables.json lacks {key}");
        if key != "wall_s" {
            assert_eq!(file[key], line[key], "stdout and file disagree on {key}");
        }
    }
    assert_eq!(file["steps"], 200);
    assert_eq!(file["n"], 30);
    assert_eq!(file["seed"], 4);
    let states = table(&out.join("states.parquet"));
    // Steps 0, 50, 100, 150, 200, each with 30 agents.
    assert_eq!(states["step"].len(), 5 * 30);
    let mut steps = states["step"].clone();
    steps.dedup();
    assert_eq!(steps, ["0", "50", "100", "150", "200"]);
    let t_last: f64 = states["t"][120].parse().unwrap();
    assert!((t_last - 2.0).abs() < 1e-12, "t of step 200 is {t_last}");
    assert_eq!(states["agent"][..3], ["0", "1", "2"]);
    // The final recorded state is the one the observables describe: same seed, same steps.
    let again = flocksweep()
        .args(["run", "--n", "30", "--t-end", "2", "--seed", "4", "--out"])
        .arg(dir.path().join("again"))
        .output()
        .unwrap();
    let second: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(
        second["theta_err"], line["theta_err"],
        "a repeated run gives the same bits"
    );
}

#[test]
fn aggregation_runs_report_the_disc() {
    let dir = tempfile::tempdir().unwrap();
    let run = ok(flocksweep()
        .args([
            "run",
            "--model",
            "aggregation",
            "--n",
            "60",
            "--t-end",
            "5",
            "--out",
        ])
        .arg(dir.path().join("agg")));
    let obs: serde_json::Value = serde_json::from_slice(&run.get_output().stdout).unwrap();
    assert_eq!(obs["model"], "aggregation");
    assert!(obs["radius"].as_f64().unwrap() > 0.5);
    assert!(obs["mean_nn_distance"].as_f64().unwrap() > 0.0);
    assert!(obs["theta_err"].is_null());
}

#[test]
fn bad_init_files_are_refused_with_exit_2_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "coincident.csv",
            "x,y,theta\n1,1,0\n1,1,2\n3,4,1\n",
            "agents 0 and 1 (line 2 and line 3) are at the same point",
        ),
        (
            "nan.csv",
            "x,y,theta\n1,1,0\n2,NaN,2\n3,4,1\n",
            "column y, line 3 (agent 1) is NaN",
        ),
        ("missing.csv", "x,y\n1,1\n2,2\n", "missing column theta"),
        ("one.csv", "x,y,theta\n1,1,0\n", "1 agent(s) given"),
        (
            "text.csv",
            "x,y,theta\n1,one,0\n2,2,2\n",
            "\"one\" is not a number",
        ),
    ];
    for (name, text, needle) in cases {
        let init = dir.path().join(name);
        std::fs::write(&init, text).unwrap();
        let out = dir.path().join(format!("out-{name}"));
        let refused = exits(
            flocksweep()
                .args(["run", "--t-end", "1", "--init"])
                .arg(&init)
                .arg("--out")
                .arg(&out),
            2,
        );
        let stderr = stderr_of(&refused);
        assert!(
            stderr.contains(name) && stderr.contains(needle),
            "{name}: {stderr}"
        );
        assert!(!out.exists(), "{name}: the output folder was created");
    }
    let out = dir.path().join("unreadable");
    let refused = exits(
        flocksweep()
            .args(["run", "--init", "/nonexistent/init.csv", "--out"])
            .arg(&out),
        2,
    );
    assert!(stderr_of(&refused).contains("/nonexistent/init.csv"));
}

#[test]
fn init_sets_n_and_is_used_as_the_initial_state() {
    let dir = tempfile::tempdir().unwrap();
    let init = dir.path().join("init.csv");
    std::fs::write(&init, "x,y,theta\n0,0,0\n100,0,1.5\n0,100,3\n").unwrap();
    let out = dir.path().join("run");
    let run = ok(flocksweep()
        .args(["run", "--k", "0", "--t-end", "1", "--r", "1", "--init"])
        .arg(&init)
        .arg("--out")
        .arg(&out));
    let obs: serde_json::Value = serde_json::from_slice(&run.get_output().stdout).unwrap();
    assert_eq!(obs["n"], 3);
    assert_eq!(obs["clusters"], 3);
    assert_eq!(obs["lambda2_g0"], 0.0);
    let states = table(&out.join("states.parquet"));
    assert_eq!(states["x"][..3], ["0.0", "100.0", "0.0"]);
    // Isolated agents move straight on at speed v = 0.1 for t = 1.
    let x_final: f64 = states["x"][4].parse().unwrap();
    assert!(
        (x_final - (100.0 + 0.1 * 1.5f64.cos())).abs() < 1e-12,
        "{x_final}"
    );
    exits(
        flocksweep()
            .args(["run", "--n", "5", "--init"])
            .arg(&init)
            .arg("--out")
            .arg(dir.path().join("clash")),
        2,
    );
}

#[test]
fn existing_results_are_not_overwritten_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run = || {
        let mut cmd = flocksweep();
        cmd.args(["run", "--n", "10", "--t-end", "0.5", "--out"])
            .arg(&out);
        cmd
    };
    ok(&mut run());
    let before = std::fs::read(out.join("observables.json")).unwrap();
    let refused = exits(&mut run(), 2);
    assert!(stderr_of(&refused).contains("--force"));
    assert_eq!(std::fs::read(out.join("observables.json")).unwrap(), before);
    ok(flocksweep()
        .args(["run", "--n", "10", "--t-end", "0.5", "--force", "--out"])
        .arg(&out));
    assert_eq!(files_under(&out).len(), 2);
}

#[test]
fn bad_parameters_are_refused_with_exit_2() {
    for (args, needle) in [
        (vec!["--r", "-1"], "r = -1"),
        (vec!["--n", "1"], "n = 1"),
        (vec!["--t-end", "1.005"], "whole number"),
        (vec!["--noise", "-0.1"], "noise = -0.1"),
        (vec!["--dt", "0"], "dt = 0"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("x");
        let refused = exits(
            flocksweep().arg("run").args(&args).arg("--out").arg(&out),
            2,
        );
        let stderr = stderr_of(&refused);
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!out.exists());
    }
}

/// Runs one small flocking job with extra flags and environment, returning its
/// observables (without the timing and the kernel's name) and its recorded states.
fn run_with(
    env: &[(&str, &str)],
    flags: &[&str],
) -> (
    serde_json::Value,
    std::collections::BTreeMap<String, Vec<String>>,
) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut cmd = flocksweep();
    for (k, v) in env {
        cmd.env(k, v);
    }
    // N = 120 at r = 0.7 in L = 10 with noise (`auto` is all-pairs below N = 256).
    ok(cmd
        .args([
            "run", "--n", "120", "--r", "0.7", "--k", "1.5", "--noise", "0.02",
        ])
        .args([
            "--t-end",
            "5",
            "--record-every",
            "100",
            "--seed",
            "9",
            "--out",
        ])
        .arg(&out)
        .args(flags));
    let mut obs: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("observables.json")).unwrap())
            .unwrap();
    obs.as_object_mut().unwrap().remove("wall_s");
    let kernel = obs.as_object_mut().unwrap().remove("kernel").unwrap();
    if env.contains(&("FLOCKSWEEP_KERNEL", "portable")) || flags.contains(&"portable") {
        assert_eq!(kernel, "portable");
    }
    (obs, table(&out.join("states.parquet")))
}

/// The recorded states of two runs agree to `tol` relative, value by value.
fn assert_close(
    a: &std::collections::BTreeMap<String, Vec<String>>,
    b: &std::collections::BTreeMap<String, Vec<String>>,
    tol: f64,
) {
    for column in ["x", "y", "theta"] {
        let (a, b) = (&a[column], &b[column]);
        assert_eq!(a.len(), b.len());
        for (a, b) in a.iter().zip(b) {
            let (a, b): (f64, f64) = (a.parse().unwrap(), b.parse().unwrap());
            assert!(
                (a - b).abs() <= tol * a.abs().max(1.0),
                "{column}: {a} vs {b}"
            );
        }
    }
}

#[test]
fn the_forced_fallback_kernel_and_the_dispatched_one() {
    let default = run_with(&[], &[]);
    let portable = run_with(&[("FLOCKSWEEP_KERNEL", "portable")], &[]);
    // The flag does what the variable does.
    assert_eq!(portable, run_with(&[], &["--kernel", "portable"]));
    // Each family computes the bits its `bits_of` names, or agrees with the portable build to
    // rounding (the AVX-512 family starts 1/|d| from `vrsqrt14pd`); a family this CPU lacks is
    // refused, and the test says so rather than pass in silence.
    for &k in flocksweep_model::Kernel::ALL {
        let probe = flocksweep()
            .args(["run", "--kernel", k.name(), "--t-end", "0.01", "--out"])
            .arg(tempfile::tempdir().unwrap().path().join("probe"))
            .output()
            .unwrap();
        if !probe.status.success() {
            eprintln!(
                "skipped: the {} kernel against the portable one (refused: {})",
                k.name(),
                String::from_utf8_lossy(&probe.stderr).trim()
            );
            continue;
        }
        let got = run_with(&[("FLOCKSWEEP_KERNEL", k.name())], &[]);
        if k.bits_of() == flocksweep_model::Kernel::Portable {
            assert_eq!(portable, got, "{}", k.name());
        } else {
            assert_close(&got.1, &portable.1, 1e-12);
        }
    }
    for (key, a) in default.0.as_object().unwrap() {
        let b = &portable.0[key];
        match (a.as_f64(), b.as_f64()) {
            (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-9 * a.abs().max(1e-3), "{key}"),
            _ => assert_eq!(a, b, "{key}"),
        }
    }
    assert_close(&default.1, &portable.1, 1e-12);
    // Through the cell list every build computes the same bits.
    let cells = ["--neighbours", "cells"];
    assert_eq!(
        run_with(&[], &cells),
        run_with(&[("FLOCKSWEEP_KERNEL", "portable")], &cells)
    );
}

#[test]
fn all_pairs_and_the_cell_list_agree_to_1e_12() {
    let all = run_with(&[], &["--neighbours", "all-pairs"]);
    let cells = run_with(&[("FLOCKSWEEP_NEIGHBOURS", "cells")], &[]);
    assert_eq!(all.0["clusters"], cells.0["clusters"]);
    assert_eq!(all.0["clusters_g0"], cells.0["clusters_g0"]);
    assert_close(&all.1, &cells.1, 1e-12);
    let bad = exits(
        flocksweep().args(["run", "--neighbours", "grid", "--out", "/nonexistent/x"]),
        2,
    );
    assert!(stderr_of(&bad).contains("unknown neighbour search \"grid\""));
}

#[test]
fn bench_measures_every_supported_kernel_and_the_sweep_engine() {
    let bench = ok(flocksweep().args([
        "bench",
        "--n",
        "20",
        "--seconds",
        "0.02",
        "--sweep-jobs",
        "20",
    ]));
    let text = stdout_of(&bench);
    assert!(text.contains("portable   all-pairs"), "{text}");
    assert!(text.contains("sweep, 1 thread: 20 jobs"), "{text}");
    assert!(text.contains("sweep, 2 threads / 1 thread:"), "{text}");
}

#[test]
fn animate_refuses_a_run_of_two_recorded_states_and_names_record_every() {
    // Without --record-every a run records step 0 and its final step: a GIF of those two
    // would jump from start to end, so `animate` refuses it with exit 2 and writes nothing.
    let dir = tempfile::tempdir().unwrap();
    let bare = dir.path().join("bare");
    ok(flocksweep()
        .args(["run", "--n", "12", "--t-end", "1", "--out"])
        .arg(&bare));
    let stderr = stderr_of(&exits(flocksweep().arg("animate").arg(&bare), 2));
    for needle in ["holds 2 recorded states", "at least 3", "--record-every M"] {
        assert!(stderr.contains(needle), "{needle:?} missing: {stderr}");
    }
    assert!(!bare.join("animation.gif").exists());
    let recorded = dir.path().join("recorded");
    ok(flocksweep()
        .args([
            "run",
            "--n",
            "12",
            "--t-end",
            "1",
            "--record-every",
            "25",
            "--out",
        ])
        .arg(&recorded));
    ok(flocksweep().arg("animate").arg(&recorded));
    assert!(recorded.join("animation.gif").exists());
}

#[test]
fn a_bad_count_reads_the_same_on_the_command_line_and_in_a_spec() {
    for (value, needle) in [
        ("10.5", "n = 10.5 is invalid: must be a whole number >= 2"),
        ("0", "n = 0 is invalid: must be a whole number >= 2"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("x");
        let stderr = stderr_of(&exits(
            flocksweep().args(["run", "--n", value, "--out"]).arg(&out),
            2,
        ));
        assert!(stderr.contains(needle), "--n {value}: {stderr}");
        assert!(!out.exists());
    }
}
