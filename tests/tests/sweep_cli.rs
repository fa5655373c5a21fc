//! `flocksweep sweep` end to end: rows equal single runs, thread counts agree, seeding modes.

use std::collections::BTreeMap;

use crate::common::{exits, flocksweep, ok, stderr_of, table, without_timing, write_spec};

const SPEC: &str = r#"
version = 1
name = "e2e"
description = "small K–r sweep"
seed = 17
realizations = 3
[model]
n = 24
t_end = 3.0
l = 6.0
[grid]
r = [0.8, 1.6, 3.0]
k = [0.0, 1.5]
"#;

fn sweep(spec: &std::path::Path, out: &std::path::Path, extra: &[&str]) {
    ok(flocksweep()
        .arg("sweep")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(["--progress", "none", "--no-plot"])
        .args(extra));
}

fn row(t: &BTreeMap<String, Vec<String>>, i: usize) -> BTreeMap<String, String> {
    t.iter().map(|(k, v)| (k.clone(), v[i].clone())).collect()
}

#[test]
fn sweep_rows_equal_single_runs_and_thread_counts_agree() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "e2e", SPEC);
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    sweep(&spec, &one, &["--threads", "1"]);
    sweep(&spec, &two, &["--threads", "2"]);
    for file in ["runs.parquet", "summary.parquet"] {
        assert_eq!(
            without_timing(table(&one.join(file))),
            without_timing(table(&two.join(file))),
            "{file}"
        );
    }
    let runs = table(&one.join("runs.parquet"));
    assert_eq!(runs["job_key"].len(), 18);
    // Rows are in expansion order: point-major, realization fastest.
    assert_eq!(runs["point"][..4], ["0", "0", "0", "1"]);
    assert_eq!(runs["realization"][..4], ["0", "1", "2", "0"]);
    // Every row is reproduced exactly by `flocksweep run` with its parameters and seed.
    for i in [0, 5, 10, 17] {
        let r = row(&runs, i);
        let out = dir.path().join(format!("run{i}"));
        let run = ok(flocksweep()
            .arg("run")
            .args([
                "--n", &r["n"], "--l", &r["l"], "--v", &r["v"], "--r", &r["r"], "--k", &r["k"],
            ])
            .args([
                "--noise",
                &r["noise"],
                "--dt",
                &r["dt"],
                "--t-end",
                &r["t_end"],
            ])
            .args([
                "--sample-every",
                &r["sample_every"],
                "--seed",
                &r["seed"],
                "--realization",
                &r["realization"],
            ])
            .arg("--out")
            .arg(&out));
        let obs: serde_json::Value = serde_json::from_slice(&run.get_output().stdout).unwrap();
        for name in [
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
            "steps",
        ] {
            let from_run = match &obs[name] {
                serde_json::Value::Null => "null".to_string(),
                v => v.to_string(),
            };
            let from_sweep = &r[name];
            let same = match (from_run.parse::<f64>(), from_sweep.parse::<f64>()) {
                (Ok(a), Ok(b)) => a.to_bits() == b.to_bits(),
                _ => &from_run == from_sweep,
            };
            assert!(
                same,
                "row {i}, {name}: run {from_run} vs sweep {from_sweep}"
            );
        }
    }
    // The summary has one row per point, and C_a is the mean of C.
    let summary = table(&one.join("summary.parquet"));
    assert_eq!(summary["point"].len(), 6);
    let c: Vec<f64> = runs["clusters"][..3]
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    let ca: f64 = summary["clusters_mean"][0].parse().unwrap();
    assert!((ca - c.iter().sum::<f64>() / 3.0).abs() < 1e-12);
    assert!(one.join("spec.toml").exists());
}

#[test]
fn the_default_gives_the_bits_of_all_pairs_on_a_whole_sweep() {
    // N = 150 (19 blocks of eight) from r = 0.5, where most tiles are skipped, to r = 4, where
    // none is; with noise, 1,500 steps (past many re-sorts).
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(
        dir.path(),
        "skip",
        r#"
version = 1
name = "skip"
seed = 5
realizations = 2
[model]
n = 150
l = 12.0
noise = 0.01
t_end = 15.0
[grid]
r = [0.5, 1.2, 2.0, 4.0]
k = [0.0, 1.0]
"#,
    );
    let auto = dir.path().join("auto");
    let all = dir.path().join("all");
    sweep(&spec, &auto, &["--threads", "2"]);
    ok(flocksweep()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&all)
        .args(["--progress", "none", "--no-plot", "--threads", "1"])
        .env("FLOCKSWEEP_NEIGHBOURS", "all-pairs"));
    let t = |d: &std::path::Path| without_timing(table(&d.join("runs.parquet")));
    assert_eq!(t(&auto), t(&all), "auto and all-pairs differ");
}

#[test]
fn common_seeding_shares_initial_conditions_across_k_and_independent_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let common = write_spec(dir.path(), "common", SPEC);
    let independent = write_spec(
        dir.path(),
        "independent",
        &SPEC.replace(
            "realizations = 3",
            "realizations = 3\nseeding = \"independent\"",
        ),
    );
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    sweep(&common, &a, &[]);
    sweep(&independent, &b, &[]);
    for (out, shared) in [(&a, true), (&b, false)] {
        let runs = table(&out.join("runs.parquet"));
        // Points 4 and 5 have r = 3 (a connected G0, so λ2 > 0) and different K; compare
        // realization by realization.
        for real in 0..3 {
            let (i, j) = (12 + real, 15 + real);
            assert_eq!(runs["r"][i], runs["r"][j]);
            assert_ne!(runs["k"][i], runs["k"][j]);
            let same_seed = runs["seed"][i] == runs["seed"][j];
            let same_l2 = runs["lambda2_g0"][i] == runs["lambda2_g0"][j]
                && runs["clusters_g0"][i] == runs["clusters_g0"][j];
            assert_eq!(same_seed, shared, "seed, realization {real}");
            if shared {
                assert!(same_l2, "λ2(G0) must not depend on K under common seeding");
            }
        }
        if !shared {
            let differ = (0..3)
                .filter(|&r| runs["lambda2_g0"][12 + r] != runs["lambda2_g0"][15 + r])
                .count();
            assert!(
                differ >= 2,
                "independent seeding should give other initial graphs"
            );
        }
        // Initial conditions themselves: rerun step 0 of two jobs and compare positions.
        let ic = |i: usize| {
            let out = out.join(format!("ic{i}"));
            ok(flocksweep()
                .args([
                    "run",
                    "--n",
                    "24",
                    "--l",
                    "6",
                    "--t-end",
                    "0.01",
                    "--r",
                    &runs["r"][i],
                    "--k",
                    &runs["k"][i],
                ])
                .args([
                    "--seed",
                    &runs["seed"][i],
                    "--realization",
                    &runs["realization"][i],
                    "--out",
                ])
                .arg(&out));
            table(&out.join("states.parquet"))["x"][..24].to_vec()
        };
        assert_eq!(ic(12) == ic(15), shared);
    }
}

#[test]
fn bad_specs_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "malformed",
            SPEC.replace("[grid]", "[grid"),
            "malformed.toml",
        ),
        (
            "unknown",
            SPEC.replace("seed = 17", "sede = 17"),
            "unknown field `sede`",
        ),
        (
            "axis",
            SPEC.replace("k = [0.0, 1.5]", "kk = [0.0]"),
            "grid.kk",
        ),
        (
            "empty",
            SPEC.replace("k = [0.0, 1.5]", "k = []"),
            "grid.k = []: the axis is empty",
        ),
        ("small", SPEC.replace("n = 24", "n = 1"), "model.n = 1"),
        (
            "radius",
            SPEC.replace("[0.8, 1.6, 3.0]", "[0.8, 0.0]"),
            "grid.r = 0",
        ),
        (
            "steps",
            SPEC.replace("t_end = 3.0", "t_end = 3.005"),
            "model.t_end = 3.005",
        ),
        (
            "reals",
            SPEC.replace("realizations = 3", "realizations = 0"),
            "realizations = 0",
        ),
        ("type", SPEC.replace("seed = 17", "seed = \"x\""), "seed"),
    ];
    for (name, text, needle) in cases {
        let spec = write_spec(dir.path(), name, &text);
        let out = dir.path().join(format!("out-{name}"));
        let refused = exits(
            flocksweep().arg("sweep").arg(&spec).arg("--out").arg(&out),
            2,
        );
        let stderr = stderr_of(&refused);
        assert!(
            stderr.contains(&format!("{name}.toml")) && stderr.contains(needle),
            "{name}: {stderr}"
        );
        assert!(!out.exists(), "{name}: wrote {}", out.display());
    }
}

#[test]
fn plot_and_status_say_what_an_unfinished_or_empty_folder_is_and_how_to_go_on() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "e2e", SPEC);
    // Half a sweep: spec.toml and parts, no summary.parquet yet.
    let half = dir.path().join("half");
    sweep(&spec, &half, &["--shard", "1/2"]);
    let stderr = stderr_of(&exits(flocksweep().arg("plot").arg(&half), 2));
    let resume = format!(
        "is not finished; resume it with `flocksweep sweep {} --out {}`",
        half.join("spec.toml").display(),
        half.display()
    );
    assert!(stderr.contains(&resume), "{stderr}");
    // The resume command it gives works: the folder finishes and plots.
    ok(flocksweep()
        .arg("sweep")
        .arg(half.join("spec.toml"))
        .arg("--out")
        .arg(&half)
        .args(["--progress", "none", "--no-plot"]));
    ok(flocksweep().arg("plot").arg(&half));
    // An empty folder is no sweep folder, and both commands say so.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let stderr = stderr_of(&exits(flocksweep().arg("plot").arg(&empty), 2));
    assert!(
        stderr.contains("is not a sweep folder (no spec.toml): give the folder that"),
        "{stderr}"
    );
    let stderr = stderr_of(&exits(flocksweep().arg("status").arg(&empty), 2));
    assert!(
        stderr.contains("not a sweep folder (no spec.toml; a sweep writes one when it starts)"),
        "{stderr}"
    );
}
