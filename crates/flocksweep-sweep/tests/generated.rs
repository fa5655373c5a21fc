//! Generated inputs (proptest): the spec parser and grid expansion, the `--init` reader (CSV
//! and Parquet) and the checkpoint-part reader take arbitrary and mutated inputs and either
//! accept them as valid or refuse them with an error: never a panic, a hang or a huge
//! allocation. Each target runs `FLOCKSWEEP_PROPTEST_CASES` cases (default 10,000) and prints
//! how many it ran.

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use flocksweep_sweep::folder::checkpoint::{part_name, read_part};
use flocksweep_sweep::folder::store::{parquet_bytes, runs_batch, runs_schema};
use flocksweep_sweep::spec::init::read_initial_state;
use flocksweep_sweep::spec::{MAX_JOBS, MAX_POINTS, PARAM_NAMES};
use flocksweep_sweep::{JobRecord, Sweep};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

fn cases() -> u32 {
    std::env::var("FLOCKSWEEP_PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000)
}

/// Runs `check` on `cases()` inputs of `strategy` and reports the count.
fn run<S: Strategy>(target: &str, strategy: S, check: impl Fn(S::Value))
where
    S::Value: std::fmt::Debug,
{
    let mut runner = TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        max_shrink_iters: 2000,
        ..Config::default()
    });
    let count = AtomicU64::new(0);
    runner
        .run(&strategy, |input| {
            count.fetch_add(1, Ordering::Relaxed);
            check(input);
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{target}: {e}"));
    let ran = count.load(Ordering::Relaxed);
    eprintln!("{target}: {ran} generated cases");
    assert!(ran >= u64::from(cases()));
}

/// Mutations of a text: a byte range deleted, random bytes inserted, a line duplicated.
fn mutate(text: String, edits: Vec<(u8, usize, Vec<u8>)>) -> Vec<u8> {
    let mut bytes = text.into_bytes();
    for (kind, at, junk) in edits {
        let at = if bytes.is_empty() {
            0
        } else {
            at % bytes.len()
        };
        match kind % 4 {
            0 => {
                let end = (at + junk.len()).min(bytes.len());
                bytes.drain(at..end);
            }
            1 => {
                bytes.splice(at..at, junk);
            }
            2 => {
                if let Some(b) = bytes.get_mut(at) {
                    *b ^= junk.first().copied().unwrap_or(1).max(1);
                }
            }
            _ => {
                let start = bytes[..at]
                    .iter()
                    .rposition(|&b| b == b'\n')
                    .map_or(0, |p| p + 1);
                let end = bytes[at..]
                    .iter()
                    .position(|&b| b == b'\n')
                    .map_or(bytes.len(), |p| at + p + 1);
                let line = bytes[start..end].to_vec();
                bytes.splice(start..start, line);
            }
        }
    }
    bytes
}

fn edits() -> impl Strategy<Value = Vec<(u8, usize, Vec<u8>)>> {
    prop::collection::vec(
        (
            any::<u8>(),
            any::<usize>(),
            prop::collection::vec(any::<u8>(), 0..6),
        ),
        0..4,
    )
}

/// A TOML value as a spec might hold it: numbers of every size, strings, lists, and axis
/// tables with counts from 0 to far beyond any limit.
fn value() -> impl Strategy<Value = String> {
    let count = prop_oneof![0u64..40, 0u64..2000, Just(10_000_001), any::<u64>()];
    let float = prop_oneof![
        -20.0f64..20.0,
        any::<f64>().prop_filter("TOML has no NaN literal from {:?}", |v| v.is_finite()),
        Just(0.0),
        Just(1e300),
    ];
    prop_oneof![
        float.clone().prop_map(|v| format!("{v:?}")),
        (-5i64..300).prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        "[a-z]{0,10}".prop_map(|s| format!("{s:?}")),
        Just("true".to_string()),
        prop::collection::vec(float.clone(), 0..6).prop_map(|v| {
            let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
            format!("[{}]", items.join(", "))
        }),
        (
            prop::sample::select(vec!["linspace", "logspace", "range", "list"]),
            float.clone(),
            float,
            count
        )
            .prop_map(|(kind, a, b, n)| format!("{{ {kind} = [{a:?}, {b:?}, {n}] }}")),
    ]
}

fn key() -> impl Strategy<Value = String> {
    let mut names: Vec<&'static str> = PARAM_NAMES.to_vec();
    names.extend(["bogus", "N", "radius", ""]);
    prop::sample::select(names).prop_map(str::to_string)
}

fn table() -> impl Strategy<Value = String> {
    prop::collection::vec((key(), value()), 0..5).prop_map(|kv| {
        kv.iter()
            .map(|(k, v)| format!("{k} = {v}\n"))
            .collect::<String>()
    })
}

/// A spec: header fields, `[model]`, `[grid]` and `[[cases]]` of generated keys and values.
fn spec_text() -> impl Strategy<Value = String> {
    (
        prop_oneof![Just(1u64), any::<u64>()],
        prop_oneof![1u64..6, Just(0), any::<u64>()],
        prop::sample::select(vec!["common", "independent", "other"]),
        any::<u64>(),
        table(),
        table(),
        prop::collection::vec(table(), 0..3),
    )
        .prop_map(|(version, reals, seeding, seed, model, grid, cases)| {
            let mut s = format!(
                "version = {version}\nname = \"gen\"\nseed = {seed}\nrealizations = {reals}\nseeding = \"{seeding}\"\n[model]\nt_end = 0.1\n{model}[grid]\n{grid}"
            );
            for c in cases {
                s.push_str("[[cases]]\n");
                s.push_str(&c);
            }
            s
        })
}

#[test]
fn generated_specs_are_expanded_or_refused_never_a_panic_or_a_huge_expansion() {
    let inputs = prop_oneof![
        3 => (spec_text(), edits()).prop_map(|(t, e)| mutate(t, e)),
        1 => prop::collection::vec(any::<u8>(), 0..200),
    ];
    run("spec parser and grid expansion", inputs, |bytes| {
        let text = String::from_utf8_lossy(&bytes);
        match Sweep::from_str(&text, "gen.toml") {
            Ok(sweep) => {
                let points = sweep.points.len() as u64;
                assert!((1..=MAX_POINTS).contains(&points));
                assert_eq!(sweep.job_count(), points * u64::from(sweep.realizations));
                assert!(sweep.job_count() <= MAX_JOBS);
                for p in sweep.points.iter() {
                    p.params.validate().unwrap();
                }
            }
            Err(e) => assert!(e.to_string().contains("gen.toml"), "{e}"),
        }
    });
}

/// A CSV initial condition: a header of x, y, theta (some missing, repeated or renamed) and
/// rows of numbers, then mutated.
fn csv_text() -> impl Strategy<Value = String> {
    let col = prop::sample::select(vec!["x", "y", "theta", "z", "X", ""]);
    let cell = prop_oneof![
        (-20.0f64..20.0).prop_map(|v| v.to_string()),
        Just("nan".to_string()),
        Just("".to_string()),
        "[a-z0-9.e+-]{0,6}",
    ];
    (
        prop::collection::vec(col, 0..5),
        prop::collection::vec(prop::collection::vec(cell, 0..5), 0..12),
    )
        .prop_map(|(header, rows)| {
            let mut s = header.join(",");
            s.push('\n');
            for r in rows {
                s.push_str(&r.join(","));
                s.push('\n');
            }
            s
        })
}

#[test]
fn generated_csv_initial_conditions_are_read_or_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("init.csv");
    let inputs = prop_oneof![
        4 => (csv_text(), edits()).prop_map(|(t, e)| mutate(t, e)),
        1 => prop::collection::vec(any::<u8>(), 0..200),
    ];
    run(
        "--init CSV reader",
        (inputs, any::<bool>()),
        |(bytes, theta)| {
            std::fs::write(&path, &bytes).unwrap();
            check_init(&path, theta);
        },
    );
}

fn check_init(path: &Path, theta: bool) {
    match read_initial_state(path, theta) {
        Ok(state) => {
            assert!(!state.is_empty());
            assert!(state.x().iter().chain(state.y()).all(|v| v.is_finite()));
        }
        Err(e) => assert!(e.to_string().contains(&path.display().to_string()), "{e}"),
    }
}

/// Parquet bytes of x, y, theta columns (some left out), then mutated: bytes flipped, cut,
/// or spliced anywhere, footer included.
fn parquet_init() -> impl Strategy<Value = Vec<u8>> {
    use arrow::array::{ArrayRef, Float64Array};
    use arrow::datatypes::{DataType, Field, Schema};
    use arrow::record_batch::RecordBatch;
    (
        prop::collection::vec(-20.0f64..20.0, 1..20),
        0u8..8,
        edits(),
        any::<bool>(),
    )
        .prop_map(|(values, keep, edits, cut)| {
            let mut fields = Vec::new();
            let mut cols: Vec<ArrayRef> = Vec::new();
            for (i, name) in ["x", "y", "theta"].iter().enumerate() {
                if keep >> i & 1 == 0 {
                    fields.push(Field::new(*name, DataType::Float64, false));
                    let shifted: Vec<f64> = values.iter().map(|v| v + i as f64 * 0.5).collect();
                    cols.push(std::sync::Arc::new(Float64Array::from(shifted)));
                }
            }
            if fields.is_empty() {
                fields.push(Field::new("z", DataType::Float64, false));
                cols.push(std::sync::Arc::new(Float64Array::from(values.clone())));
            }
            let schema = std::sync::Arc::new(Schema::new(fields));
            let batch = RecordBatch::try_new(schema.clone(), cols).unwrap();
            let bytes = parquet_bytes(Path::new("gen.parquet"), schema, &[batch], &[]).unwrap();
            let mut bytes = mutate_bytes(bytes, edits);
            if cut {
                let len = bytes.len();
                bytes.truncate(len.saturating_sub(values.len()));
            }
            bytes
        })
}

/// [`mutate`] for binary data.
fn mutate_bytes(bytes: Vec<u8>, edits: Vec<(u8, usize, Vec<u8>)>) -> Vec<u8> {
    let mut out = bytes;
    for (kind, at, junk) in edits {
        let at = if out.is_empty() { 0 } else { at % out.len() };
        match kind % 3 {
            0 => {
                let end = (at + junk.len()).min(out.len());
                out.drain(at..end);
            }
            1 => {
                out.splice(at..at, junk);
            }
            _ => {
                if let Some(b) = out.get_mut(at) {
                    *b ^= junk.first().copied().unwrap_or(1).max(1);
                }
            }
        }
    }
    out
}

#[test]
fn generated_parquet_initial_conditions_are_read_or_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("init.parquet");
    run(
        "--init Parquet reader",
        (parquet_init(), any::<bool>()),
        |(bytes, theta)| {
            std::fs::write(&path, &bytes).unwrap();
            check_init(&path, theta);
        },
    );
}

const PART_SPEC: &str = r#"
version = 1
name = "gen"
seed = 7
realizations = 3
[model]
n = 6
t_end = 0.5
[grid]
r = [1.0, 2.0, 3.0]
"#;

/// A valid part's bytes (every job of [`PART_SPEC`], some failed), mutated.
fn part_bytes(sweep: &Sweep) -> impl Strategy<Value = Vec<u8>> + use<> {
    let records: Vec<JobRecord> = sweep
        .jobs()
        .map(|job| JobRecord {
            key: job.key,
            point: job.point,
            realization: job.realization,
            seed: job.seed,
            status: if job.index % 4 == 1 {
                "failed: test".into()
            } else {
                "ok".into()
            },
            wall_s: 0.5,
            observables: None,
        })
        .collect();
    let batch = runs_batch(sweep, &records);
    let meta = vec![("flocksweep.spec_hash".to_string(), sweep.spec_hash.clone())];
    let good = parquet_bytes(Path::new("part.parquet"), runs_schema(), &[batch], &meta).unwrap();
    (edits(), any::<bool>()).prop_map(move |(e, cut)| {
        let mut b = mutate_bytes(good.clone(), e);
        if cut {
            let len = b.len();
            b.truncate(len / 2);
        }
        b
    })
}

#[test]
fn generated_checkpoint_parts_are_read_or_refused() {
    let sweep = Sweep::from_str(PART_SPEC, "gen.toml").unwrap();
    let dir = tempfile::tempdir().unwrap();
    run("checkpoint-part reader", part_bytes(&sweep), |bytes| {
        // Named by the hash of the (mutated) bytes, so that the decoder, not the hash check,
        // meets the damage.
        let path = dir.path().join(part_name("all", 0, &bytes));
        std::fs::write(&path, &bytes).unwrap();
        match read_part(&path) {
            Ok(records) => assert!(records.len() <= 64),
            Err(e) => assert!(e.to_string().contains(&path.display().to_string()), "{e}"),
        }
        std::fs::remove_file(&path).unwrap();
    });
}
