//! `flocksweep replay`: 20 jobs of small sweeps (flocking with noise and independent seeds,
//! aggregation, a refined sweep, a sharded folder before and after its merge) replayed
//! through the command line, each `observables.json` equal to its job's row value for value
//! (floats by their bits; `wall_s` aside); `--key` gives what `--point` gives; `snapshot` and
//! `animate` read a replay; bad input exits 2 naming the flag and value and writes nothing;
//! a replay leaves the sweep folder as it was.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use arrow::array::{Array, BooleanArray, Float64Array, StringArray, UInt32Array, UInt64Array};
use arrow::datatypes::DataType;
use flocksweep_model::obs_table::Absent;
use flocksweep_model::{ModelKind, OBSERVABLES};
use serde_json::{Map, Value, json};

use crate::common::{exits, files_under, flocksweep, ok, stderr_of, stdout_of, write_spec};

/// 2 × 2 points × 2 realizations of N = 20 over 200 steps, with noise and independent seeds.
const FLOCKING: &str = r#"
version = 1
name = "flocking"
seed = 11
seeding = "independent"
realizations = 2
[model]
n = 20
l = 5.0
t_end = 2.0
noise = 0.2
[grid]
r = [1.0, 2.5]
k = [0.0, 1.0]
"#;

/// The aggregation model: 2 × 2 points × 2 realizations of N = 20 over 100 steps.
const AGGREGATION: &str = r#"
version = 1
name = "aggregation"
seed = 4
realizations = 2
[model]
model = "aggregation"
n = 20
t_end = 1.0
[grid]
a = [1.0, 2.0]
b = [0.5, 1.0]
"#;

/// A refined 9 × 9 plane of N = 20 over 1,000 steps (tests/refine.rs's, smaller), with noise.
const REFINED: &str = r#"
version = 1
name = "refined"
seed = 5
realizations = 2
[model]
n = 20
t_end = 10.0
noise = 0.05
[grid]
r = { linspace = [0.5, 5.0, 9] }
k = { linspace = [0.0, 2.0, 9] }
[refine]
axes = ["k", "r"]
levels = 2
halo = 1
[[refine.on]]
obs = "theta_err"
threshold = 1e-5
"#;

/// 3 × 2 points × 2 realizations, run as two shards into one folder.
const SHARDED: &str = r#"
version = 1
name = "sharded"
seed = 2
realizations = 2
[model]
n = 20
t_end = 2.0
noise = 0.1
[grid]
r = [1.0, 2.0, 3.0]
k = [0.5, 1.5]
"#;

/// A row of `runs.parquet` (or of a part) as JSON values, by column.
type Row = Map<String, Value>;

/// Every row of a Parquet file of `runs.parquet`'s schema, with its column types.
fn rows_of(path: &Path) -> (Vec<Row>, BTreeMap<String, DataType>) {
    let (batches, _) = flocksweep_sweep::folder::store::read_parquet(path).unwrap();
    let mut rows = Vec::new();
    let mut types = BTreeMap::new();
    for batch in &batches {
        let schema = batch.schema();
        let start = rows.len();
        rows.extend((0..batch.num_rows()).map(|_| Row::new()));
        for (field, col) in schema.fields().iter().zip(batch.columns()) {
            types.insert(field.name().clone(), field.data_type().clone());
            for i in 0..col.len() {
                let value = if col.is_null(i) {
                    Value::Null
                } else {
                    let any = col.as_any();
                    match field.data_type() {
                        DataType::Utf8 => {
                            json!(any.downcast_ref::<StringArray>().unwrap().value(i))
                        }
                        DataType::UInt32 => {
                            json!(any.downcast_ref::<UInt32Array>().unwrap().value(i))
                        }
                        DataType::UInt64 => {
                            json!(any.downcast_ref::<UInt64Array>().unwrap().value(i))
                        }
                        DataType::Float64 => {
                            json!(any.downcast_ref::<Float64Array>().unwrap().value(i))
                        }
                        DataType::Boolean => {
                            json!(any.downcast_ref::<BooleanArray>().unwrap().value(i))
                        }
                        other => panic!("column {} of type {other}", field.name()),
                    }
                };
                rows[start + i].insert(field.name().clone(), value);
            }
        }
    }
    (rows, types)
}

/// The folder's records: `runs.parquet` when written, else every checkpoint part's.
fn records(dir: &Path) -> (Vec<Row>, BTreeMap<String, DataType>) {
    let runs = dir.join("runs.parquet");
    if runs.is_file() {
        return rows_of(&runs);
    }
    let mut all = (Vec::new(), BTreeMap::new());
    for part in flocksweep_sweep::folder::checkpoint::part_files(dir).unwrap() {
        let (rows, types) = rows_of(&part);
        all.0.extend(rows);
        all.1.extend(types);
    }
    all
}

/// The row of job (point, realization).
fn row_of(rows: &[Row], point: u64, realization: u64) -> &Row {
    rows.iter()
        .find(|r| r["point"] == json!(point) && r["realization"] == json!(realization))
        .unwrap_or_else(|| panic!("no row of point {point} realization {realization}"))
}

/// Asserts that a replay's record equals the row value for value: every column but
/// `wall_s` (floats by their bits, a null as the observable table says: present as null, or
/// left out for a model that lacks the observable), and no key beyond the columns but
/// `wall_s`, `kernel` and `sweep_dir`.
fn assert_equal(replayed: &Row, row: &Row, types: &BTreeMap<String, DataType>, what: &str) {
    let model = ModelKind::from_name(row["model"].as_str().unwrap()).unwrap();
    let mut compared = 0;
    for (column, value) in row {
        if column == "wall_s" {
            continue;
        }
        let def = OBSERVABLES.iter().find(|d| d.name == column.as_str());
        let Some(got) = replayed.get(column) else {
            let left_out =
                def.is_some_and(|d| !d.models.contains(model) && d.absent != Absent::Null);
            assert!(
                left_out && value.is_null(),
                "{what}: {column} missing, row has {value}"
            );
            continue;
        };
        if types[column] == DataType::Float64 && !value.is_null() {
            let (a, b) = (got.as_f64().unwrap(), value.as_f64().unwrap());
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "{what}: {column}: {a} against the row's {b}"
            );
        } else {
            assert_eq!(got, value, "{what}: {column}");
        }
        compared += 1;
    }
    assert!(compared > 20, "{what}: only {compared} columns compared");
    for key in replayed.keys() {
        let known =
            row.contains_key(key) || ["wall_s", "kernel", "sweep_dir"].contains(&key.as_str());
        assert!(known, "{what}: {key} is no column of runs.parquet");
    }
}

/// Replays (point, realization) of `dir` into `out` (with `extra` flags) and returns the
/// record it wrote, after checking that it printed the same as one line.
fn replay(dir: &Path, point: u64, realization: u64, out: &Path, extra: &[&str]) -> Row {
    let (p, r) = (point.to_string(), realization.to_string());
    let done = ok(flocksweep()
        .arg("replay")
        .arg(dir)
        .args(["--point", &p, "--realization", &r, "--out"])
        .arg(out)
        .args(extra));
    let written = read_record(out);
    let printed: Row = serde_json::from_str(stdout_of(&done).trim()).unwrap();
    assert_eq!(printed, written);
    written
}

fn read_record(run_dir: &Path) -> Row {
    let text = std::fs::read_to_string(run_dir.join("observables.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Replays each job of `jobs` of `dir` and compares it with the folder's row; returns how
/// many were compared.
fn replay_and_compare(dir: &Path, jobs: &[(u64, u64)], replays: &Path) -> usize {
    let (rows, types) = records(dir);
    let name = dir.file_name().unwrap().to_string_lossy().into_owned();
    for &(point, realization) in jobs {
        let out = replays.join(format!("{name}-{point}-{realization}"));
        let replayed = replay(dir, point, realization, &out, &[]);
        let what = format!("{name} point {point} realization {realization}");
        assert_equal(&replayed, row_of(&rows, point, realization), &types, &what);
        // The sweep's kernel too (auto on this machine): AVX-512 gives other bits.
        if let Some(kernel) = kernel_of(dir) {
            assert_eq!(replayed["kernel"], json!(kernel));
        }
        let sweep_dir = std::fs::canonicalize(dir).unwrap();
        assert_eq!(
            replayed["sweep_dir"],
            json!(sweep_dir.display().to_string())
        );
    }
    jobs.len()
}

/// The kernel the sweep of `dir` ran, from the provenance of its final file (parts do not
/// carry it).
fn kernel_of(dir: &Path) -> Option<String> {
    let runs = dir.join("runs.parquet");
    if !runs.is_file() {
        return None;
    }
    let (_, meta) = flocksweep_sweep::folder::store::read_parquet(&runs).unwrap();
    let provenance = &meta
        .iter()
        .find(|(k, _)| k == "flocksweep.provenance")
        .unwrap()
        .1;
    let v: Value = serde_json::from_str(provenance).unwrap();
    Some(v["kernel"].as_str().unwrap().to_string())
}

/// Every file under `dir` with its length and modification time.
fn listing(dir: &Path) -> Vec<(PathBuf, u64, SystemTime)> {
    files_under(dir)
        .into_iter()
        .map(|f| {
            let m = std::fs::metadata(dir.join(&f)).unwrap();
            (f, m.len(), m.modified().unwrap())
        })
        .collect()
}

fn sweep(spec: &Path, out: &Path, extra: &[&str]) {
    ok(flocksweep()
        .arg("sweep")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(["--progress", "none", "--no-plot", "--threads", "2"])
        .args(extra));
}

/// The jobs of a folder's rows, sorted.
fn all_jobs(dir: &Path) -> Vec<(u64, u64)> {
    let (rows, _) = records(dir);
    let mut jobs: Vec<(u64, u64)> = rows
        .iter()
        .map(|r| {
            (
                r["point"].as_u64().unwrap(),
                r["realization"].as_u64().unwrap(),
            )
        })
        .collect();
    jobs.sort();
    jobs.dedup();
    jobs
}

/// The jobs of a folder's rows at `picks` sixteenths of the way through them.
fn jobs_at(dir: &Path, picks: &[usize]) -> Vec<(u64, u64)> {
    let jobs = all_jobs(dir);
    picks.iter().map(|&i| jobs[i * jobs.len() / 16]).collect()
}

#[test]
fn twenty_replayed_jobs_equal_their_rows_value_for_value() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let replays = root.join("replays");
    let mut compared = 0;

    let flocking = root.join("flocking");
    sweep(&write_spec(root, "flocking", FLOCKING), &flocking, &[]);
    let before = listing(&flocking);
    compared += replay_and_compare(
        &flocking,
        &[(0, 0), (1, 1), (2, 0), (3, 1), (3, 0)],
        &replays,
    );
    assert_eq!(
        listing(&flocking),
        before,
        "a replay changed the sweep folder"
    );

    let aggregation = root.join("aggregation");
    sweep(
        &write_spec(root, "aggregation", AGGREGATION),
        &aggregation,
        &[],
    );
    compared += replay_and_compare(&aggregation, &[(0, 1), (1, 0), (2, 1), (3, 0)], &replays);

    let refined = root.join("refined");
    sweep(&write_spec(root, "refined", REFINED), &refined, &[]);
    let computed = jobs_at(&refined, &[0, 4, 8, 12, 15]);
    compared += replay_and_compare(&refined, &computed, &replays);

    // A sharded folder: shard 1's jobs from its parts before the merge, then from runs.parquet.
    let spec = write_spec(root, "sharded", SHARDED);
    let sharded = root.join("sharded");
    sweep(&spec, &sharded, &["--shard", "1/2"]);
    assert!(!sharded.join("runs.parquet").exists());
    let from_parts = jobs_at(&sharded, &[0, 7, 14]);
    let before = listing(&sharded);
    compared += replay_and_compare(&sharded, &from_parts, &replays.join("parts"));
    assert_eq!(
        listing(&sharded),
        before,
        "a replay changed the shard's folder"
    );
    let shard_one = all_jobs(&sharded);
    sweep(&spec, &sharded, &["--shard", "2/2"]);
    ok(flocksweep().arg("merge").arg(&sharded));
    // Two of shard 2's jobs and one more of shard 1's, from the merged runs.parquet.
    let (mut theirs, mine): (Vec<_>, Vec<_>) = all_jobs(&sharded)
        .into_iter()
        .partition(|j| !shard_one.contains(j));
    theirs.truncate(2);
    theirs.extend(mine.into_iter().find(|j| !from_parts.contains(j)));
    assert_eq!(theirs.len(), 3);
    compared += replay_and_compare(&sharded, &theirs, &replays);

    assert_eq!(compared, 20);
}

#[test]
fn a_key_replays_its_job_and_snapshot_and_animate_read_the_replay() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let dir = root.join("flocking");
    sweep(&write_spec(root, "flocking", FLOCKING), &dir, &[]);
    let (rows, _) = records(&dir);
    let key = row_of(&rows, 2, 1)["job_key"].as_str().unwrap().to_string();
    let by_point = replay(
        &dir,
        2,
        1,
        &root.join("by-point"),
        &["--record-every", "20"],
    );
    let done = ok(flocksweep().arg("replay").arg(&dir).args(["--key", &key]));
    // No --out: beside the sweep folder.
    let default_out = root.join("flocking-replays/point-2-realization-1");
    assert!(stderr_of(&done).contains(&format!("into {}", default_out.display())));
    let mut by_key = read_record(&default_out);
    let mut by_point_timeless = by_point.clone();
    by_key.remove("wall_s");
    by_point_timeless.remove("wall_s");
    assert_eq!(by_key, by_point_timeless);
    assert_eq!(by_key["job_key"], json!(key));

    // 11 recorded states (steps 0, 20, …, 200): enough for a GIF.
    let run_dir = root.join("by-point");
    let snap = stdout_of(&ok(flocksweep()
        .arg("snapshot")
        .arg(&run_dir)
        .arg("--graph")));
    assert!(Path::new(snap.trim()).is_file(), "{snap}");
    let gif = stdout_of(&ok(flocksweep().arg("animate").arg(&run_dir)));
    assert!(Path::new(gif.trim()).is_file(), "{gif}");

    // An occupied folder is refused without --force and replaced with it.
    let refused = exits(
        flocksweep()
            .arg("replay")
            .arg(&dir)
            .args(["--key", &key, "--out"])
            .arg(&run_dir),
        2,
    );
    assert!(stderr_of(&refused).contains("pass --force"));
    ok(flocksweep()
        .arg("replay")
        .arg(&dir)
        .args(["--key", &key, "--force", "--out"])
        .arg(&run_dir));
}

#[test]
fn bad_input_exits_2_naming_the_flag_and_value_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let dir = root.join("flocking");
    sweep(&write_spec(root, "flocking", FLOCKING), &dir, &[]);
    let key = records(&dir).0[0]["job_key"].as_str().unwrap().to_string();
    let unknown = "0".repeat(32);
    let inside = dir.join("replay");
    let not_a_sweep = root.join("empty");
    std::fs::create_dir(&not_a_sweep).unwrap();
    let d = dir.to_str().unwrap();
    let cases: Vec<(Vec<&str>, Vec<String>)> = vec![
        (
            vec![d, "--point", "4"],
            vec!["--point 4".into(), "points are 0 to 3".into()],
        ),
        (
            vec![d, "--point", "1", "--realization", "2"],
            vec!["--realization 2".into(), "realizations are 0 to 1".into()],
        ),
        (
            vec![d, "--key", &unknown],
            vec![format!("--key {unknown}"), "no job with key".into()],
        ),
        (
            vec![d, "--key", "xyz"],
            vec!["'xyz' for '--key".into(), "32 hex digits".into()],
        ),
        (
            vec![d, "--key", &key, "--point", "0"],
            vec!["'--key <JOB_KEY>' cannot be used with '--point <P>'".into()],
        ),
        (
            vec![not_a_sweep.to_str().unwrap(), "--point", "0"],
            vec![format!("{}: not a sweep folder", not_a_sweep.display())],
        ),
        (
            vec![d, "--point", "0", "--out", inside.to_str().unwrap()],
            vec!["--out".into(), "inside the sweep folder".into()],
        ),
        (
            vec![d, "--point", "0", "--record-every", "0"],
            vec!["--record-every 0".into()],
        ),
    ];
    let before = listing(root);
    for (args, needles) in cases {
        let stderr = stderr_of(&exits(flocksweep().arg("replay").args(&args), 2));
        for needle in needles {
            assert!(
                stderr.contains(&needle),
                "{args:?}: {needle:?} missing: {stderr}"
            );
        }
        assert_eq!(listing(root), before, "{args:?} wrote something");
    }
}

#[test]
fn a_point_the_refinement_left_out_replays_with_a_note() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let dir = root.join("refined");
    sweep(&write_spec(root, "refined", REFINED), &dir, &[]);
    let (rows, _) = records(&dir);
    let left_out = (0..81u64)
        .find(|&p| !rows.iter().any(|r| r["point"] == json!(p)))
        .expect("the refinement computes part of the plane");
    let out = root.join("left-out");
    let done = ok(flocksweep()
        .arg("replay")
        .arg(&dir)
        .args(["--point", &left_out.to_string(), "--out"])
        .arg(&out));
    let stderr = stderr_of(&done);
    assert!(
        stderr.contains("note:") && stderr.contains("did not compute"),
        "{stderr}"
    );
    assert_eq!(read_record(&out)["point"], json!(left_out));
}
