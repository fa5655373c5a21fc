//! The refinement's criteria of issue 25 end to end, at a small scale: a reduced Fig. 5
//! refined with `confidence` and `tolerance` against the full mesh and the full mesh with
//! another seed; a sweep stopped after a level plots that level; interruptions resume to the
//! same files; a refined 1-D line equals the full line; bad tables are refused.

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::common::{exits, flocksweep, ok, stderr_of, stdout_of, table, write_spec};
use crate::refine::{interrupt_and_resume, numbers, same_files, sweep};

/// A reduced Fig. 5: 33 × 33 over the paper's ranges, N = 20, t = 20, 6 realizations.
const FULL: &str = r#"
version = 1
name = "criteria"
seed = 5
realizations = 6
[model]
n = 20
t_end = 20.0
[grid]
r = { linspace = [0.5, 5.0, 33] }
k = { linspace = [0.0, 2.0, 33] }
"#;

/// The criteria of `sweeps/fig5_k_r_adaptive.toml`, with C_a's tolerance compared without an
/// interval (at N = 20 and 6 realizations the t intervals of C_a are as wide as the
/// tolerance, and the fill would stop too early).
const CRITERIA: &str = r#"
[refine]
axes = ["k", "r"]
levels = 3
halo = 1
split = "as-needed"
[[refine.on]]
obs = "sync_fraction"
threshold = 0.5
confidence = 0.95
[[refine.on]]
obs = "clusters"
tolerance = 0.5
"#;

/// The folder, and the full, reseeded and refined sweeps in it, made once.
fn sweeps() -> &'static (PathBuf, PathBuf, PathBuf, PathBuf) {
    static SWEEPS: std::sync::OnceLock<(PathBuf, PathBuf, PathBuf, PathBuf)> =
        std::sync::OnceLock::new();
    SWEEPS.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        for (name, text) in [
            ("full", FULL.to_string()),
            ("reseeded", FULL.replace("seed = 5", "seed = 6")),
            ("adaptive", format!("{FULL}{CRITERIA}")),
        ] {
            let spec = write_spec(&dir, name, &text);
            sweep(&spec, &dir.join(name));
        }
        (
            dir.clone(),
            dir.join("full"),
            dir.join("reseeded"),
            dir.join("adaptive"),
        )
    })
}

/// Per point: (sync fraction, mean C_a), in point order.
fn per_point(t: &BTreeMap<String, Vec<String>>) -> Vec<(f64, f64)> {
    numbers(t, "sync_fraction")
        .into_iter()
        .zip(numbers(t, "clusters_mean"))
        .collect()
}

fn mean_abs(a: &[(f64, f64)], b: &[(f64, f64)], pick: fn(&(f64, f64)) -> f64) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (pick(x) - pick(y)).abs())
        .sum::<f64>()
        / a.len() as f64
}

#[test]
fn confidence_and_tolerance_refine_within_the_noise_of_the_full_mesh() {
    let (_, full, reseeded, adaptive) = sweeps();
    // Every computed job equals the full sweep's job of the same key, value for value.
    let (f_runs, a_runs) = (
        table(&full.join("runs.parquet")),
        table(&adaptive.join("runs.parquet")),
    );
    let row: BTreeMap<&String, usize> = f_runs["job_key"]
        .iter()
        .enumerate()
        .map(|(i, k)| (k, i))
        .collect();
    for (col, values) in a_runs.iter().filter(|(c, _)| *c != "wall_s") {
        for (i, v) in values.iter().enumerate() {
            assert_eq!(
                v, &f_runs[col][row[&a_runs["job_key"][i]]],
                "runs.{col}, row {i}"
            );
        }
    }
    let f = per_point(&table(&full.join("summary.parquet")));
    let g = per_point(&table(&reseeded.join("summary.parquet")));
    let mesh = table(&adaptive.join("mesh.parquet"));
    let m = per_point(&mesh);
    assert_eq!((f.len(), m.len()), (1089, 1089));
    // Where the full mesh's realizations all agree, the mesh classifies the same.
    let certain: Vec<usize> = (0..f.len())
        .filter(|&i| f[i].0 == 0.0 || f[i].0 == 1.0)
        .collect();
    let same = certain
        .iter()
        .filter(|&&i| (m[i].0 >= 0.5) == (f[i].0 == 1.0))
        .count();
    let (sync, sync_floor) = (mean_abs(&m, &f, |p| p.0), mean_abs(&g, &f, |p| p.0));
    let (ca, ca_floor) = (mean_abs(&m, &f, |p| p.1), mean_abs(&g, &f, |p| p.1));
    let within = (0..f.len())
        .filter(|&i| (m[i].1 - f[i].1).abs() <= 0.5f64.max(0.05 * f[i].1.abs()))
        .count();
    let jobs = a_runs["job_key"].len();
    eprintln!(
        "jobs {jobs} of {}; certain {same}/{}; sync {sync:.4} vs {sync_floor:.4}; C_a {ca:.4} vs \
         {ca_floor:.4}, within {within}/{}",
        f_runs["job_key"].len(),
        certain.len(),
        f.len()
    );
    // Measured here: 11 % of the jobs, 499 of 499, 0.064 vs 0.13, 0.10 vs 0.32, 99.4 %.
    assert!(
        jobs * 5 <= f_runs["job_key"].len(),
        "at most a fifth of the jobs: {jobs}"
    );
    assert!(
        same as f64 >= 0.995 * certain.len() as f64,
        "{same} of {}",
        certain.len()
    );
    assert!(sync <= sync_floor, "sync fraction: {sync} > {sync_floor}");
    assert!(ca <= ca_floor, "C_a: {ca} > {ca_floor}");
    assert!(
        within as f64 >= 0.98 * f.len() as f64,
        "C_a within: {within}"
    );
    // mesh.parquet gives every value's interval, and a computed point's contains its value.
    let (lo, hi) = (
        numbers(&mesh, "sync_fraction_lo"),
        numbers(&mesh, "sync_fraction_hi"),
    );
    let computed: Vec<bool> = mesh["computed"].iter().map(|c| c == "true").collect();
    for i in (0..m.len()).filter(|&i| computed[i]) {
        assert!(
            lo[i] <= m[i].0 && m[i].0 <= hi[i] && hi[i] - lo[i] > 0.1,
            "point {i}"
        );
    }
}

#[test]
fn a_sweep_stopped_after_level_2_plots_that_level_and_plan_extrapolates_the_rest() {
    let (dir, _, _, adaptive) = sweeps();
    let out = tempfile::tempdir().unwrap();
    let folder = out.path().join("stopped");
    let spec = dir.join("adaptive.toml");
    let level = |n: usize| {
        let e = stderr_of(&ok(flocksweep()
            .arg("sweep")
            .arg(&spec)
            .arg("--out")
            .arg(&folder)
            .args(["--one-level", "--progress", "counter", "--threads", "2"])));
        assert!(e.contains(&format!("level {n} of 3 finished")), "{e}");
    };
    level(0);
    level(1);
    // After level 1: plan DIR extrapolates the remaining levels from the folder.
    let plan = stdout_of(&ok(flocksweep()
        .arg("plan")
        .arg(&folder)
        .arg("--no-calibrate")));
    let total: u64 = plan
        .split("estimated total: about ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{plan}"));
    let real = table(&adaptive.join("runs.parquet"))["job_key"].len() as u64;
    eprintln!("{plan}\nestimated {total} jobs, the run took {real}");
    assert!(total * 2 >= real && total <= real * 2, "{total} vs {real}");
    level(2);
    assert!(!folder.join("runs.parquet").exists());
    let figs = out.path().join("figs");
    ok(flocksweep()
        .arg("plot")
        .arg(&folder)
        .arg("--out")
        .arg(&figs));
    let svg = std::fs::read_to_string(figs.join("clusters_k-r.svg")).unwrap();
    assert!(
        svg.contains("levels 0–2 of 0–3 so far"),
        "the figure says how far it is"
    );
    let mesh = table(&folder.join("mesh.parquet"));
    let levels: Vec<&String> = mesh["level"].iter().filter(|l| *l != "null").collect();
    assert!(levels.iter().any(|l| *l == "2") && !levels.iter().any(|l| *l == "3"));
    // The figures of the sweep itself were drawn after each level too.
    assert!(folder.join("figures/clusters_k-r.png").is_file());
    // Going on from there gives the uninterrupted run's files.
    sweep(&spec, &folder);
    same_files(adaptive, &folder);
}

#[test]
fn kill_9_during_a_level_of_the_new_criteria_resumes_to_the_same_files() {
    let (dir, _, _, adaptive) = sweeps();
    interrupt_and_resume(&dir.join("adaptive.toml"), adaptive);
}

#[test]
fn a_refined_line_equals_the_full_line_at_every_computed_point() {
    let dir = tempfile::tempdir().unwrap();
    let line = r#"
version = 1
name = "line"
seed = 3
realizations = 4
[model]
n = 20
t_end = 20.0
[grid]
k = [0.05, 0.5]
r = { linspace = [0.5, 5.0, 65] }
"#;
    let refine = "[refine]\naxes = [\"r\"]\nlevels = 4\n[[refine.on]]\nobs = \"sync_fraction\"\n\
                  threshold = 0.5\nconfidence = 0.95\n[[refine.on]]\nobs = \"clusters\"\n\
                  tolerance = 0.5\n";
    let full = write_spec(dir.path(), "full", line);
    let refined = write_spec(dir.path(), "refined", &format!("{line}{refine}"));
    sweep(&full, &dir.path().join("full"));
    let e = stderr_of(&ok(flocksweep()
        .arg("sweep")
        .arg(&refined)
        .arg("--out")
        .arg(dir.path().join("refined"))
        .args(["--progress", "counter", "--threads", "2"])));
    assert!(e.contains("level 4/4"), "{e}");
    let (f, r) = (
        table(&dir.path().join("full/summary.parquet")),
        table(&dir.path().join("refined/summary.parquet")),
    );
    let points = r["point"].len();
    assert!(points < 100, "{points} of 130 points computed");
    for i in 0..points {
        let p: usize = r["point"][i].parse().unwrap();
        for col in ["r", "k", "theta_err_mean", "clusters_mean", "sync_fraction"] {
            assert_eq!(r[col][i], f[col][p], "{col} at point {p}");
        }
    }
    let mesh = table(&dir.path().join("refined/mesh.parquet"));
    assert_eq!(mesh["point"].len(), 130);
    assert_eq!(
        mesh["plane"]
            .iter()
            .collect::<std::collections::BTreeSet<_>>()
            .len(),
        2,
        "one line per value of k"
    );
    assert!(
        dir.path()
            .join("refined/figures/clusters_vs_r_by_k.png")
            .is_file()
    );
    // Markers (polygons) at the computed points only, for each K's line and for λ2(G0) on
    // the right (one per r that either line computed); the full line marks every point.
    let polygons = |folder: &str| {
        let figs = dir.path().join(format!("{folder}-figs"));
        ok(flocksweep()
            .arg("plot")
            .arg(dir.path().join(folder))
            .arg("--out")
            .arg(&figs));
        std::fs::read_to_string(figs.join("clusters_vs_r_by_k.svg"))
            .unwrap()
            .matches("<polygon")
            .count()
    };
    let computed_r: std::collections::BTreeSet<&String> = r["r"].iter().collect();
    assert_eq!(
        polygons("full") - polygons("refined"),
        (130 - points) + (65 - computed_r.len()),
        "one marker per computed point"
    );
    // The computed points carry error bars, from mesh.parquet's intervals (it has no sem).
    let svg =
        std::fs::read_to_string(dir.path().join("refined-figs/clusters_vs_r_by_k.svg")).unwrap();
    assert!(
        svg.contains("error bars: each computed point") && svg.contains("interval of the mean"),
        "the bars' note"
    );
    let plan = stdout_of(&ok(flocksweep()
        .arg("plan")
        .arg(&refined)
        .arg("--no-calibrate")));
    assert!(plan.contains("refine: r (65 values), 2 lines"), "{plan}");
}

#[test]
fn bad_criteria_exit_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let good = format!("{FULL}{CRITERIA}");
    let cases = [
        (
            good.replace("confidence = 0.95", "confidence = 1.5"),
            "refine.on[0].confidence",
        ),
        (
            good.replace("confidence = 0.95", "confidence = 0"),
            "refine.on[0].confidence",
        ),
        (
            good.replace("tolerance = 0.5", "tolerance = -0.5"),
            "refine.on[1].tolerance",
        ),
        (
            good.replace("tolerance = 0.5", "tolerance = 0.5\nthreshold = 3"),
            "refine.on[1]",
        ),
        (
            good.replace("split = \"as-needed\"", "split = \"x\""),
            "refine.split",
        ),
        (
            good.replace("axes = [\"k\", \"r\"]", "axes = [\"k\"]")
                .replace("k = { linspace = [0.0, 2.0, 33] }", "k = [0.0, 2.0]"),
            "refine.axes",
        ),
    ];
    for (i, (text, key)) in cases.iter().enumerate() {
        let spec = write_spec(dir.path(), &format!("bad{i}"), text);
        let out = dir.path().join(format!("out{i}"));
        let e = stderr_of(&exits(
            flocksweep().arg("sweep").arg(&spec).arg("--out").arg(&out),
            2,
        ));
        assert!(
            e.contains(&format!("bad{i}.toml")) && e.contains(key),
            "{key}: {e}"
        );
        assert!(!out.exists(), "{key}: nothing is written");
    }
}
