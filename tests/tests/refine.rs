//! Refining sweeps (`[refine]`) end to end, at a small scale: the adaptive run's points equal
//! the full sweep's value for value, mesh.parquet classifies like the full mesh, interruptions
//! resume to the same files, dropping `[refine]` runs exactly the missing jobs, bad tables are
//! refused.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use assert_cmd::assert::OutputAssertExt;

use crate::common::{
    binary, exits, files_under, flocksweep, ok, rows_in_parts, stderr_of, stdout_of, table,
    wait_for_saved_jobs, without_timing, write_spec,
};

/// A reduced Fig. 5: 33 × 33 over the paper's ranges, N = 20, t = 10, 2 realizations
/// (2,178 jobs of about a millisecond).
const FULL: &str = r#"
version = 1
name = "refine"
seed = 5
realizations = 2
[model]
n = 20
t_end = 10.0
[grid]
r = { linspace = [0.5, 5.0, 33] }
k = { linspace = [0.0, 2.0, 33] }
"#;

const REFINE: &str = r#"
[refine]
axes = ["k", "r"]
levels = 3
halo = 1
[[refine.on]]
obs = "theta_err"
threshold = 1e-5
[[refine.on]]
obs = "clusters"
delta = 3.0
"#;

fn adaptive_text() -> String {
    format!("{FULL}{REFINE}")
}

pub(crate) fn sweep(spec: &Path, out: &Path) -> assert_cmd::assert::Assert {
    ok(flocksweep()
        .arg("sweep")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(["--progress", "counter", "--no-plot", "--threads", "2"]))
}

/// The full and the adaptive run of the reduced Fig. 5, made once for every test here.
fn runs() -> &'static (PathBuf, PathBuf, PathBuf) {
    static RUNS: std::sync::OnceLock<(PathBuf, PathBuf, PathBuf)> = std::sync::OnceLock::new();
    RUNS.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let full = write_spec(&dir, "full", FULL);
        let adaptive = write_spec(&dir, "adaptive", &adaptive_text());
        sweep(&full, &dir.join("full"));
        let stderr = stderr_of(&sweep(&adaptive, &dir.join("adaptive")));
        assert!(stderr.contains("level 0/3:"), "{stderr}");
        assert!(stderr.contains("level 3/3:"), "{stderr}");
        (dir.clone(), dir.join("full"), dir.join("adaptive"))
    })
}

/// Column `name` of `t` as numbers (null as NaN).
pub(crate) fn numbers(t: &BTreeMap<String, Vec<String>>, name: &str) -> Vec<f64> {
    t[name]
        .iter()
        .map(|v| v.parse().unwrap_or(f64::NAN))
        .collect()
}

/// What [`compare`] found between a full sweep and an adaptive one of the same mesh.
#[derive(Debug)]
struct Comparison {
    /// Jobs of the adaptive run and of the full one.
    jobs: (usize, usize),
    /// Points, and of them those classified (mean θ_err < θ_T) as the full mesh does.
    points: usize,
    same_class: usize,
    /// Misclassified points with no full-mesh neighbour of the other class.
    far: usize,
    /// Points whose C_a is within `delta` of the full mesh's.
    ca_within: usize,
}

/// Compares the adaptive folder with the full one: every computed job and summary row equal
/// value for value (asserted), then the classification and C_a of mesh.parquet against the
/// full summary. `side` is the number of values of the mesh's second axis.
fn compare(full: &Path, adaptive: &Path, side: usize, delta: f64) -> Comparison {
    let (full_runs, ad_runs) = (
        table(&full.join("runs.parquet")),
        table(&adaptive.join("runs.parquet")),
    );
    let index: BTreeMap<&String, usize> = full_runs["job_key"]
        .iter()
        .enumerate()
        .map(|(i, k)| (k, i))
        .collect();
    for (col, values) in &ad_runs {
        if col == "wall_s" {
            continue;
        }
        for (row, v) in values.iter().enumerate() {
            let i = index[&ad_runs["job_key"][row]];
            assert_eq!(
                v, &full_runs[col][i],
                "runs.{col}, job {}",
                ad_runs["job_key"][row]
            );
        }
    }
    let (fs, asum) = (
        table(&full.join("summary.parquet")),
        table(&adaptive.join("summary.parquet")),
    );
    for (col, values) in &asum {
        if col == "level" {
            continue;
        }
        for (row, v) in values.iter().enumerate() {
            let point: usize = asum["point"][row].parse().unwrap();
            assert_eq!(v, &fs[col][point], "summary.{col}, point {point}");
        }
    }
    let mesh = table(&adaptive.join("mesh.parquet"));
    let n = fs["point"].len();
    assert_eq!(mesh["point"].len(), n);
    let computed: Vec<bool> = mesh["computed"].iter().map(|c| c == "true").collect();
    assert_eq!(computed.iter().filter(|&&c| c).count(), asum["point"].len());
    for i in (0..n).filter(|&i| computed[i]) {
        for col in ["theta_err_mean", "clusters_mean", "sync_fraction"] {
            assert_eq!(mesh[col][i], fs[col][i], "mesh.{col}, point {i}");
        }
    }
    let (theta_full, theta_mesh) = (
        numbers(&fs, "theta_err_mean"),
        numbers(&mesh, "theta_err_mean"),
    );
    let (ca_full, ca_mesh) = (
        numbers(&fs, "clusters_mean"),
        numbers(&mesh, "clusters_mean"),
    );
    let sync = |v: f64| v < 1e-5;
    let at = |i: usize| (i / side, i % side);
    let (mut same_class, mut far) = (0, 0);
    for i in 0..n {
        if sync(theta_full[i]) == sync(theta_mesh[i]) {
            same_class += 1;
            continue;
        }
        let (a, b) = at(i);
        let touches = (0..n).any(|j| {
            let (c, d) = at(j);
            a.abs_diff(c) + b.abs_diff(d) == 1 && sync(theta_full[j]) != sync(theta_full[i])
        });
        if !touches {
            far += 1;
        }
    }
    let ca_within = (0..n)
        .filter(|&i| (ca_full[i] - ca_mesh[i]).abs() <= delta)
        .count();
    Comparison {
        jobs: (ad_runs["job_key"].len(), full_runs["job_key"].len()),
        points: n,
        same_class,
        far,
        ca_within,
    }
}

#[test]
fn the_adaptive_run_computes_points_of_the_full_sweep_and_fills_the_rest_consistently() {
    let (_, full, adaptive) = runs();
    // At this scale: 32 % of the jobs, 99.4 % classified as the full mesh, C_a within 3 at
    // every point (measured on an AVX2 machine).
    let c = compare(full, adaptive, 33, 3.0);
    eprintln!("{c:?}");
    let levels = &table(&adaptive.join("summary.parquet"))["level"];
    assert!(levels.iter().any(|l| l == "0") && levels.iter().any(|l| l == "3"));
    assert!(c.jobs.0 as f64 <= 0.4 * c.jobs.1 as f64, "{c:?}");
    assert!(c.same_class as f64 >= 0.99 * c.points as f64, "{c:?}");
    assert_eq!(
        c.far, 0,
        "every misclassified point touches a boundary of the full mesh"
    );
    assert!(c.ca_within as f64 >= 0.98 * c.points as f64, "{c:?}");
}

/// The comparison of two folders given by the environment (FULL, ADAPTIVE, SIDE, DELTA), for
/// the reduced Fig. 5 of the closing note: `FULL=… ADAPTIVE=… SIDE=33 cargo test --release
/// -p flocksweep-e2e compare_two_folders -- --ignored --nocapture`.
#[test]
#[ignore = "compares two folders named by the environment"]
fn compare_two_folders() {
    let var = |n: &str| std::env::var(n).unwrap_or_else(|_| panic!("set {n}"));
    let c = compare(
        Path::new(&var("FULL")),
        Path::new(&var("ADAPTIVE")),
        var("SIDE").parse().unwrap(),
        std::env::var("DELTA").map_or(0.5, |d| d.parse().unwrap()),
    );
    println!(
        "jobs: {} of {} ({:.1} %); classified as the full mesh: {} of {} ({:.2} %), {} misclassified away from a boundary; C_a within delta: {} of {} ({:.2} %)",
        c.jobs.0,
        c.jobs.1,
        100.0 * c.jobs.0 as f64 / c.jobs.1 as f64,
        c.same_class,
        c.points,
        100.0 * c.same_class as f64 / c.points as f64,
        c.far,
        c.ca_within,
        c.points,
        100.0 * c.ca_within as f64 / c.points as f64
    );
    if let Ok(dump) = std::env::var("DUMP") {
        let t = table(&Path::new(&var("FULL")).join("summary.parquet"));
        for col in dump.split(',') {
            println!("{col}: {:?}", t[col]);
        }
    }
}

pub(crate) fn spawn(spec: &Path, out: &Path) -> std::process::Child {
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
            "1",
            "--checkpoint-every",
            "0.1",
            "--batch-size",
            "4",
        ])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

pub(crate) fn same_files(a: &Path, b: &Path) {
    for file in ["runs.parquet", "summary.parquet", "mesh.parquet"] {
        assert_eq!(
            without_timing(table(&a.join(file))),
            without_timing(table(&b.join(file))),
            "{file} differs"
        );
    }
}

#[test]
fn kill_9_and_sigint_during_a_level_resume_to_the_same_files() {
    let (dir, _, adaptive) = runs();
    interrupt_and_resume(&dir.join("adaptive.toml"), adaptive);
}

/// Runs `spec` with a SIGKILL or SIGINT every few hundred milliseconds, resumes it, and
/// checks that the final files equal those of the uninterrupted run `reference`.
pub(crate) fn interrupt_and_resume(spec: &Path, adaptive: &Path) {
    let out = tempfile::tempdir().unwrap();
    let killed = out.path().join("killed");
    let mut interruptions = 0;
    // Each interruption comes after the run's own first checkpoint, a few milliseconds on,
    // never at a fixed time: the whole adaptive run takes well under a second of compute, and
    // however fast the machine, each run has saved jobs and has jobs left.
    for (i, delay) in [0u64, 20, 5, 40, 10, 30].into_iter().enumerate() {
        let before = rows_in_parts(&killed);
        let mut child = spawn(spec, &killed);
        if !wait_for_saved_jobs(&mut child, &killed, before) {
            break;
        }
        std::thread::sleep(Duration::from_millis(delay));
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if i % 2 == 0 {
            child.kill().unwrap(); // SIGKILL
            child.wait().unwrap();
        } else {
            // SAFETY: kill(2) on the PID of a child this test spawned and has not yet reaped.
            assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
            let output = child.wait_with_output().unwrap();
            if output.status.code() == Some(0) {
                // The signal came as the last jobs were finishing: nothing was left to stop,
                // and the run ended as a finished one (its files are checked below).
                break;
            }
            output.assert().code(130);
        }
        interruptions += 1;
    }
    assert!(
        interruptions >= 2,
        "the sweep finished before two interruptions"
    );
    let status = stdout_of(&ok(flocksweep().arg("status").arg(&killed)));
    assert!(status.contains("refine: level "), "{status}");
    let output = spawn(spec, &killed).wait_with_output().unwrap();
    output.assert().success();
    same_files(adaptive, &killed);
}

#[test]
fn dropping_refine_runs_exactly_the_missing_jobs_and_equals_the_full_sweep() {
    let (dir, full, adaptive) = runs();
    let out = tempfile::tempdir().unwrap();
    let folder = out.path().join("extended");
    copy_tree(adaptive, &folder);
    let done = table(&adaptive.join("runs.parquet"))["job_key"].len();
    let stderr = stderr_of(&sweep(&dir.join("full.toml"), &folder));
    assert!(
        stderr.contains(&format!("resuming: {done} of 2178 jobs already done")),
        "{stderr}"
    );
    for file in ["runs.parquet", "summary.parquet"] {
        assert_eq!(
            without_timing(table(&full.join(file))),
            without_timing(table(&folder.join(file))),
            "{file} differs"
        );
    }
}

pub(crate) fn copy_tree(from: &Path, to: &Path) {
    for rel in files_under(from) {
        let target = to.join(&rel);
        std::fs::create_dir_all(target.parent().unwrap()).unwrap();
        std::fs::copy(from.join(&rel), target).unwrap();
    }
}

#[test]
fn plan_status_merge_and_plot_know_the_levels() {
    let (dir, _, adaptive) = runs();
    let plan = stdout_of(&ok(flocksweep()
        .arg("plan")
        .arg(dir.join("adaptive.toml"))
        .arg("--no-calibrate")));
    assert!(plan.contains("jobs: 2178"), "{plan}");
    assert!(plan.contains("level 0 jobs: 50 "), "{plan}");
    let status = stdout_of(&ok(flocksweep().arg("status").arg(adaptive)));
    assert!(
        status.contains("refine: level 3 of 3") && status.contains("every level done"),
        "{status}"
    );
    // merge rewrites the same files.
    let out = tempfile::tempdir().unwrap();
    let copy = out.path().join("copy");
    copy_tree(adaptive, &copy);
    for f in ["runs.parquet", "summary.parquet", "mesh.parquet"] {
        std::fs::remove_file(copy.join(f)).unwrap();
    }
    ok(flocksweep().arg("merge").arg(&copy));
    same_files(adaptive, &copy);
    // A level's jobs missing: merge says which level and writes nothing.
    let parts = copy.join("parts");
    for p in std::fs::read_dir(&parts).unwrap() {
        std::fs::remove_file(p.unwrap().path()).unwrap();
    }
    for f in ["runs.parquet", "summary.parquet", "mesh.parquet"] {
        std::fs::remove_file(copy.join(f)).unwrap();
    }
    let e = stderr_of(&exits(flocksweep().arg("merge").arg(&copy), 3));
    assert!(
        e.contains("level 0 of 3 is not finished: 50 of its 50 jobs"),
        "{e}"
    );
    assert!(!copy.join("runs.parquet").exists());
    // The plot reads mesh.parquet and overlays the computed points.
    let figs = out.path().join("figs");
    let printed = stdout_of(&ok(flocksweep()
        .arg("plot")
        .arg(adaptive)
        .args(["--show", "computed", "--out"])
        .arg(&figs)));
    assert!(printed.contains("theta_err_k-r.png"), "{printed}");
    assert!(figs.join("clusters_k-r.svg").is_file());
    let svg = std::fs::read_to_string(figs.join("theta_err_k-r.svg")).unwrap();
    assert!(
        svg.contains("points computed"),
        "the overlay's note is drawn"
    );
}

#[test]
fn bad_refine_tables_exit_2_naming_the_key_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let good = adaptive_text();
    let three = FULL.replace("[grid]", "[grid]\nv = [0.1, 0.2]");
    let cases = [
        (
            good.replace("obs = \"clusters\"", "obs = \"nope\""),
            "refine.on[1].obs",
        ),
        (
            good.replace("axes = [\"k\", \"r\"]", "axes = [\"k\", \"r\", \"n\"]"),
            "refine.axes",
        ),
        (
            good.replace("axes = [\"k\", \"r\"]", "axes = [\"k\", \"v\"]"),
            "refine.axes",
        ),
        (
            good.replace("k = { linspace = [0.0, 2.0, 33] }", "k = [0.0, 2.0]"),
            "refine.axes",
        ),
        (good.replace("levels = 3", "levels = 0"), "refine.levels"),
        (good.replace("levels = 3", "levels = 6"), "refine.levels"),
        (
            good.replace("obs = \"theta_err\"", "obs = \"synchronized\""),
            "refine.on[0].threshold",
        ),
        (
            good.replace("delta = 3.0", "delta = -3.0"),
            "refine.on[1].delta",
        ),
        (format!("{FULL}\n[refine]\nlevels = 3\n"), "refine.on"),
        (
            format!(
                "{three}\n[refine]\nlevels = 3\n[[refine.on]]\nobs = \"clusters\"\ndelta = 1\n"
            ),
            "refine.axes",
        ),
    ];
    for (i, (text, key)) in cases.iter().enumerate() {
        let spec = write_spec(dir.path(), &format!("bad{i}"), text);
        let out = dir.path().join(format!("out{i}"));
        for cmd in ["sweep", "plan"] {
            let mut c = flocksweep();
            c.arg(cmd).arg(&spec);
            if cmd == "sweep" {
                c.arg("--out").arg(&out);
            } else {
                c.arg("--no-calibrate");
            }
            let e = stderr_of(&exits(&mut c, 2));
            assert!(
                e.contains(&format!("bad{i}.toml")) && e.contains(key),
                "{key}: {e}"
            );
        }
        assert!(!out.exists(), "{key}: nothing is written");
    }
}

/// The jobs that a partly run full sweep (FULL, its checkpoints) and a finished adaptive one
/// (ADAPTIVE) have in common, compared value for value: `FULL=… ADAPTIVE=… cargo test
/// --release -p flocksweep-e2e overlap_of_two_folders -- --ignored --nocapture`.
#[test]
#[ignore = "compares two folders named by the environment"]
fn overlap_of_two_folders() {
    let var = |n: &str| PathBuf::from(std::env::var(n).unwrap_or_else(|_| panic!("set {n}")));
    let (full, adaptive) = (var("FULL"), var("ADAPTIVE"));
    let sweep = flocksweep_sweep::Sweep::from_file(&full.join("spec.toml")).unwrap();
    let found =
        flocksweep_sweep::folder::finalize::collect_records(&sweep, &full, &|_| {}).unwrap();
    let (batches, _) =
        flocksweep_sweep::folder::store::read_parquet(&adaptive.join("runs.parquet")).unwrap();
    let mut ours = BTreeMap::new();
    for b in &batches {
        for r in flocksweep_sweep::folder::store::records_from_batch(b, Path::new("runs.parquet"))
            .unwrap()
        {
            ours.insert(r.key, r);
        }
    }
    let mut same = 0;
    for r in &found.records {
        if let Some(o) = ours.get(&r.key) {
            // Debug text: exact f64 digits, and NaN equal to NaN.
            assert_eq!(
                format!("{:?}", (o.seed, &o.status, &o.observables)),
                format!("{:?}", (r.seed, &r.status, &r.observables)),
                "job {}",
                r.key
            );
            same += 1;
        }
    }
    println!(
        "{same} jobs in both folders, identical value for value ({} in the full folder, {} adaptive)",
        found.records.len(),
        ours.len()
    );
    assert!(same > 0);
}
