//! One trajectory, many readings: the jobs of a sweep that differ only in t_end and window
//! (common seeding) share one integration to the longest t_end, and each job's row is the
//! row of the same job run alone, bit for bit: with noise and without, under `--kernel avx2`
//! and the default kernel.

use std::collections::BTreeMap;
use std::path::Path;

use crate::common::{flocksweep, ok, stdout_of, table, write_spec};

/// A sweep of 30 agents at K = 0.5, r = 1.5, with `grid` and the fixed `fixed`.
fn spec(name: &str, fixed: &str, grid: &str) -> String {
    format!(
        "version = 1\nname = \"{name}\"\nseed = 11\nrealizations = 2\n[model]\nn = 30\n\
         l = 4.0\nr = 1.5\nk = 0.5\n{fixed}\n[grid]\nnoise = [0.0, 0.05]\n{grid}\n"
    )
}

/// Every row of `dir`'s runs.parquet but its timing, by job key: column → value.
fn rows_by_key(dir: &Path) -> BTreeMap<String, BTreeMap<String, String>> {
    let t = table(&dir.join("runs.parquet"));
    let keys = t["job_key"].clone();
    keys.iter()
        .enumerate()
        .map(|(i, key)| {
            let row = t
                .iter()
                .filter(|(c, _)| c.as_str() != "wall_s")
                .map(|(c, v)| (c.clone(), v[i].clone()))
                .collect();
            (key.clone(), row)
        })
        .collect()
}

fn sweep(spec: &Path, out: &Path, kernel: Option<&str>) {
    let mut cmd = flocksweep();
    cmd.arg("sweep").arg(spec).arg("--out").arg(out).args([
        "--progress",
        "none",
        "--no-plot",
        "--threads",
        "2",
    ]);
    if let Some(k) = kernel {
        cmd.args(["--kernel", k]);
    }
    ok(&mut cmd);
}

#[test]
fn a_t_end_by_window_sweep_reads_one_trajectory_per_realization_as_its_jobs_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let (t_ends, windows) = ([2.0, 4.0, 6.0], [0.05, 0.5]);
    let grid = "t_end = [2.0, 4.0, 6.0]\nwindow = [0.05, 0.5]";
    let shared_spec = write_spec(tmp.path(), "shared", &spec("shared", "", grid));
    // `plan` counts the shared cost: 2 noise × 2 realizations integrate to t = 6 once each,
    // where apart the 12 readings would take 2 × (2 + 4 + 6) = 24 time units each.
    let plan = stdout_of(&ok(flocksweep().arg("plan").arg(&shared_spec)));
    let line = plan
        .lines()
        .find(|l| l.starts_with("shared trajectories:"))
        .unwrap_or_else(|| panic!("no shared-cost line in:\n{plan}"));
    let percent: f64 = line
        .split(" % of the ")
        .next()
        .and_then(|head| head.rsplit(", ").next())
        .and_then(|p| p.trim().parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(
        percent > 10.0 && percent < 60.0,
        "6 of 24 time units: {line}"
    );
    let mut kernels = vec![None];
    if cfg!(target_arch = "x86_64") {
        kernels.push(Some("avx2"));
    }
    for kernel in kernels {
        let tag = kernel.unwrap_or("default");
        let shared_dir = tmp.path().join(format!("shared-{tag}"));
        sweep(&shared_spec, &shared_dir, kernel);
        let shared = rows_by_key(&shared_dir);
        assert_eq!(shared.len(), 2 * 3 * 2 * 2);
        // Shared, not merely equal: each reading's wall_s is its share of one integration by
        // the steps it adds (t = 0–2, 2–4 and 4–6, each split by two windows), so the six
        // readings of a trajectory carry one value, where runs apart would each time their
        // own.
        let t = table(&shared_dir.join("runs.parquet"));
        let mut walls: BTreeMap<(String, String), Vec<String>> = BTreeMap::new();
        for i in 0..t["job_key"].len() {
            let group = (t["noise"][i].clone(), t["realization"][i].clone());
            walls.entry(group).or_default().push(t["wall_s"][i].clone());
        }
        assert_eq!(walls.len(), 4);
        for (group, w) in &walls {
            assert!(
                w.len() == 6 && w.iter().all(|x| x == &w[0]),
                "{tag}: {group:?} {w:?}"
            );
        }
        // The same jobs alone: one sweep per (t_end, window), in which no two jobs share.
        let mut alone = BTreeMap::new();
        for t_end in t_ends {
            for window in windows {
                let name = format!("alone-{t_end}-{window}");
                let fixed = format!("t_end = {t_end:?}\nwindow = {window:?}");
                let path = write_spec(tmp.path(), &name, &spec(&name, &fixed, ""));
                let dir = tmp.path().join(format!("{name}-{tag}"));
                sweep(&path, &dir, kernel);
                alone.extend(rows_by_key(&dir));
            }
        }
        assert_eq!(alone.len(), shared.len(), "{tag}: the same job keys");
        for (key, row) in &shared {
            let (t_end, window) = (&row["t_end"], &row["window"]);
            let mut want = alone[key].clone();
            // The alone sweeps fix t_end and window: the same values, in the same columns.
            assert_eq!((&want["t_end"], &want["window"]), (t_end, window));
            want.remove("point");
            let mut got = row.clone();
            got.remove("point");
            assert_eq!(
                got, want,
                "{tag}: job {key} (t_end {t_end}, window {window})"
            );
        }
        // The noisy jobs differ from the quiet ones, and a shorter reading from a longer one:
        // the comparison above compares runs that are not all alike.
        let distinct: std::collections::BTreeSet<&String> =
            shared.values().map(|r| &r["theta_err"]).collect();
        assert!(
            distinct.len() > 12,
            "{tag}: {} distinct θ_err",
            distinct.len()
        );
    }
}
