//! The end of a sweep: every job's record gathered from the checkpoints, in expansion order,
//! and written as `runs.parquet` and `summary.parquet` with the provenance record.

use std::collections::HashMap;
use std::path::Path;
use std::time::SystemTime;

use flocksweep_model::Kernel;

use crate::checkpoint::for_each_part;
use crate::events::RunnerEvent;
use crate::job::{Job, JobKey};
use crate::mesh;
use crate::record::JobRecord;
use crate::refine::Refine;
use crate::spec::Sweep;
use crate::store::{
    SCHEMA_VERSION, StoreError, runs_batch, runs_schema, summary_batch, summary_schema,
    write_parquet,
};

/// The sweep's finished jobs, with point and realization of the current expansion.
#[derive(Debug, Clone, Default)]
pub struct Collected {
    /// Records in expansion order (point, then realization).
    pub records: Vec<JobRecord>,
    /// Jobs of the spec with no record.
    pub missing: u64,
    /// The first few missing jobs.
    pub missing_sample: Vec<Job>,
}

/// Gathers the record of every job of `sweep` from the checkpoints of `dir`, in expansion
/// order, with point and realization of the current expansion. Memory: one record per job
/// plus a key index, never a second copy.
pub fn collect_records(
    sweep: &Sweep,
    dir: &Path,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<Collected, StoreError> {
    let index: HashMap<JobKey, u64> = sweep.jobs().map(|j| (j.key, j.index)).collect();
    let mut found: Vec<(u64, JobRecord)> = Vec::with_capacity(index.len());
    for_each_part(dir, on_event, |records| {
        found.extend(
            records
                .into_iter()
                .filter_map(|r| index.get(&r.key).map(|&i| (i, r))),
        );
    })?;
    drop(index);
    found.sort_unstable_by_key(|(i, _)| *i);
    found.dedup_by_key(|(i, _)| *i);
    let mut out = Collected {
        missing: sweep.job_count() - found.len() as u64,
        ..Collected::default()
    };
    if out.missing > 0 {
        let mut present = found.iter().map(|(i, _)| *i).peekable();
        for i in 0..sweep.job_count() {
            if present.peek() == Some(&i) {
                present.next();
            } else if out.missing_sample.len() < 10 {
                out.missing_sample.push(sweep.job(i));
            }
        }
    }
    let r = sweep.realizations as u64;
    out.records = found
        .into_iter()
        .map(|(i, rec)| JobRecord {
            point: (i / r) as u32,
            realization: (i % r) as u32,
            ..rec
        })
        .collect();
    Ok(out)
}

/// Who made a sweep's results and how: what the provenance record says besides the spec.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// Tool name and version, git commit.
    pub tool: (String, Option<String>),
    /// Worker threads.
    pub threads: usize,
    /// The compiled pair loop.
    pub kernel: Kernel,
    /// When the run began.
    pub started: SystemTime,
}

/// The provenance record written into every final Parquet file; `finished` is now.
pub fn provenance(sweep: &Sweep, run: &RunInfo) -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    serde_json::json!({
        "tool": run.tool.0,
        "git_commit": run.tool.1,
        "spec_hash": sweep.spec_hash,
        "started": humantime::format_rfc3339_seconds(run.started).to_string(),
        "finished": humantime::format_rfc3339_seconds(SystemTime::now()).to_string(),
        "threads": run.threads,
        "host": gethostname::gethostname().to_string_lossy(),
        "cpu": cpu,
        "kernel": run.kernel.name(),
    })
    .to_string()
}

/// Writes `runs.parquet` and `summary.parquet` from every checkpoint of `dir`.
pub fn finalize(sweep: &Sweep, dir: &Path, run: &RunInfo) -> Result<(), StoreError> {
    let collected = collect_records(sweep, dir, &|_| {})?;
    debug_assert_eq!(collected.missing, 0, "finalize runs once every job is done");
    write_final(sweep, dir, &collected.records, &provenance(sweep, run))
}

/// Writes the two final files from sorted records, each atomically (a temporary file renamed
/// into place), so that a reader never sees half of one.
pub fn write_final(
    sweep: &Sweep,
    dir: &Path,
    records: &[JobRecord],
    provenance: &str,
) -> Result<(), StoreError> {
    let meta = vec![
        (
            "flocksweep.schema_version".to_string(),
            SCHEMA_VERSION.to_string(),
        ),
        ("flocksweep.spec".to_string(), sweep.spec_text.clone()),
        ("flocksweep.spec_hash".to_string(), sweep.spec_hash.clone()),
        ("flocksweep.provenance".to_string(), provenance.to_string()),
    ];
    if let Some(refine) = &sweep.refine {
        return write_refined(sweep, refine, dir, records, &meta);
    }
    // Batches are built one at a time as the writer asks for them.
    let batches = records.chunks(65_536).map(|c| runs_batch(sweep, c));
    write_parquet(&dir.join("runs.parquet"), runs_schema(), batches, &meta)?;
    write_parquet(
        &dir.join("summary.parquet"),
        summary_schema(),
        [summary_batch(sweep, records)],
        &meta,
    )?;
    Ok(())
}

/// The final files of a refining sweep: `runs.parquet` and `summary.parquet` (with `level`)
/// for the points its levels computed, and `mesh.parquet` for every point of the mesh.
fn write_refined(
    sweep: &Sweep,
    refine: &Refine,
    dir: &Path,
    records: &[JobRecord],
    meta: &[(String, String)],
) -> Result<(), StoreError> {
    let plan = mesh::plan(sweep, refine, records);
    debug_assert!(
        plan.complete,
        "the final files are written once every level is done"
    );
    let records = mesh::computed_records(&plan, records);
    let batches = records.chunks(65_536).map(|c| runs_batch(sweep, c));
    write_parquet(&dir.join("runs.parquet"), runs_schema(), batches, meta)?;
    let summary = summary_batch(sweep, &records);
    write_parquet(
        &dir.join("summary.parquet"),
        mesh::refined_summary_schema(),
        [mesh::refined_summary(&plan, &summary)],
        meta,
    )?;
    write_parquet(
        &dir.join("mesh.parquet"),
        mesh::mesh_schema(),
        [mesh::mesh_batch(sweep, refine, &plan, &summary)],
        meta,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Shard;
    use crate::store::{read_parquet, records_from_batch};
    use crate::testutil::{TINY, record, tiny_sweep, write_part};

    fn run_info() -> RunInfo {
        RunInfo {
            tool: ("flocksweep-test 0.0.1".into(), Some("abc1234".into())),
            threads: 3,
            kernel: Kernel::Portable,
            started: SystemTime::UNIX_EPOCH,
        }
    }

    /// The files of `dir` whose names start with a dot: temporary files of atomic writes.
    fn hidden_files(dir: &Path) -> Vec<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.unwrap().file_name().into_string().ok())
            .filter(|n| n.starts_with('.'))
            .collect()
    }

    #[test]
    fn records_from_several_parts_come_back_once_each_in_expansion_order() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![record(&sweep, 5, true), record(&sweep, 2, false)],
        );
        let half = Shard { index: 1, count: 2 };
        write_part(
            &sweep,
            dir.path(),
            half,
            vec![record(&sweep, 0, true), record(&sweep, 3, true)],
        );
        // Job 3 again, as a rerun after a lost checkpoint would save it: kept once.
        let mut again = record(&sweep, 3, true);
        again.wall_s = 9.0;
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            vec![
                again.clone(),
                record(&sweep, 1, true),
                record(&sweep, 4, true),
            ],
        );
        let collected = collect_records(&sweep, dir.path(), &|e| panic!("{e:?}")).unwrap();
        assert_eq!(collected.missing, 0);
        assert!(collected.missing_sample.is_empty());
        let order: Vec<(u32, u32)> = collected
            .records
            .iter()
            .map(|r| (r.point, r.realization))
            .collect();
        assert_eq!(order, [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)]);
        for (i, got) in collected.records.iter().enumerate() {
            let want = record(&sweep, i as u64, i != 2);
            if i == 3 {
                assert!(got == &want || got == &again, "{got:?}");
            } else {
                assert_eq!(got, &want);
            }
        }
    }

    #[test]
    fn missing_jobs_are_counted_and_the_first_ones_named() {
        let text = TINY.replace("r = [1.0, 2.0]", "r = [1.0, 2.0, 3.0, 4.0, 5.0]");
        let sweep = Sweep::from_str(&text, "five.toml").unwrap();
        assert_eq!(sweep.job_count(), 15);
        let dir = tempfile::tempdir().unwrap();
        let have = [0, 2, 3, 14];
        write_part(
            &sweep,
            dir.path(),
            Shard::WHOLE,
            have.iter().map(|&i| record(&sweep, i, true)).collect(),
        );
        let collected = collect_records(&sweep, dir.path(), &|_| {}).unwrap();
        assert_eq!(collected.missing, 11);
        let sample: Vec<u64> = collected.missing_sample.iter().map(|j| j.index).collect();
        assert_eq!(sample, [1, 4, 5, 6, 7, 8, 9, 10, 11, 12], "the first ten");
        let keys: Vec<JobKey> = collected.records.iter().map(|r| r.key).collect();
        let want: Vec<JobKey> = have.iter().map(|&i| sweep.job(i).key).collect();
        assert_eq!(keys, want);
    }

    #[test]
    fn an_extended_spec_renumbers_the_saved_records_and_ignores_foreign_ones() {
        let old = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        write_part(
            &old,
            dir.path(),
            Shard::WHOLE,
            (0..old.job_count())
                .map(|i| record(&old, i, true))
                .collect(),
        );
        // A new value in front: the old points move from 0 and 1 to 1 and 2.
        let text = TINY.replace("r = [1.0, 2.0]", "r = [0.5, 1.0, 2.0]");
        let new = Sweep::from_str(&text, "wider.toml").unwrap();
        let collected = collect_records(&new, dir.path(), &|_| {}).unwrap();
        assert_eq!(collected.missing, 3);
        let sample: Vec<u64> = collected.missing_sample.iter().map(|j| j.index).collect();
        assert_eq!(sample, [0, 1, 2]);
        assert_eq!(collected.records.len(), 6);
        for (i, got) in collected.records.iter().enumerate() {
            let was = record(&old, i as u64, true);
            assert_eq!(got.key, new.job(i as u64 + 3).key);
            assert_eq!(
                (got.point, got.realization),
                (was.point + 1, was.realization)
            );
            assert_eq!(got.observables, was.observables);
        }
        // A spec that shares no job with the folder finds nothing of it.
        let other = Sweep::from_str(&TINY.replace("seed = 7", "seed = 8"), "o.toml").unwrap();
        let none = collect_records(&other, dir.path(), &|_| {}).unwrap();
        assert_eq!((none.records.len(), none.missing), (0, 6));
    }

    #[test]
    fn finalize_writes_both_files_with_the_records_and_provenance() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        let all: Vec<JobRecord> = (0..6).map(|i| record(&sweep, i, i != 4)).collect();
        write_part(&sweep, dir.path(), Shard::WHOLE, all[3..].to_vec());
        write_part(&sweep, dir.path(), Shard::WHOLE, all[..3].to_vec());
        finalize(&sweep, dir.path(), &run_info()).unwrap();

        let (batches, meta) = read_parquet(&dir.path().join("runs.parquet")).unwrap();
        let mut back = Vec::new();
        for b in &batches {
            back.extend(records_from_batch(b, Path::new("runs.parquet")).unwrap());
        }
        assert_eq!(back, all);
        let get = |key: &str| {
            meta.iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.clone())
                .unwrap_or_else(|| panic!("no {key} in {meta:?}"))
        };
        assert_eq!(get("flocksweep.schema_version"), SCHEMA_VERSION);
        assert_eq!(get("flocksweep.spec"), sweep.spec_text);
        assert_eq!(get("flocksweep.spec_hash"), sweep.spec_hash);
        let prov: serde_json::Value = serde_json::from_str(&get("flocksweep.provenance")).unwrap();
        assert_eq!(prov["tool"], "flocksweep-test 0.0.1");
        assert_eq!(prov["git_commit"], "abc1234");
        assert_eq!(prov["threads"], 3);
        assert_eq!(prov["kernel"], "portable");
        assert_eq!(prov["spec_hash"], sweep.spec_hash.as_str());
        assert_eq!(prov["started"], "1970-01-01T00:00:00Z");

        let (summary, summary_meta) = read_parquet(&dir.path().join("summary.parquet")).unwrap();
        let rows: usize = summary.iter().map(|b| b.num_rows()).sum();
        assert_eq!(rows, 2, "one row per point");
        assert!(
            summary_meta
                .iter()
                .any(|(k, v)| k == "flocksweep.spec_hash" && *v == sweep.spec_hash)
        );
        assert!(hidden_files(dir.path()).is_empty());
    }

    #[test]
    fn final_files_are_replaced_whole_or_not_at_all() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        let all: Vec<JobRecord> = (0..6).map(|i| record(&sweep, i, true)).collect();
        // An older runs.parquet is replaced.
        std::fs::write(dir.path().join("runs.parquet"), b"an older file").unwrap();
        write_final(&sweep, dir.path(), &all, "{}").unwrap();
        let (batches, _) = read_parquet(&dir.path().join("runs.parquet")).unwrap();
        assert_eq!(batches.iter().map(|b| b.num_rows()).sum::<usize>(), 6);

        // A write that cannot be renamed into place fails and leaves no temporary file; the
        // file already there is untouched.
        std::fs::remove_file(dir.path().join("summary.parquet")).unwrap();
        std::fs::create_dir(dir.path().join("summary.parquet")).unwrap();
        std::fs::write(dir.path().join("summary.parquet").join("keep"), b"x").unwrap();
        let before = std::fs::read(dir.path().join("runs.parquet")).unwrap();
        let e = write_final(&sweep, dir.path(), &all[..3], "{}").unwrap_err();
        assert!(matches!(e, StoreError::Io { .. }), "{e}");
        assert!(
            hidden_files(dir.path()).is_empty(),
            "{:?}",
            hidden_files(dir.path())
        );
        assert!(dir.path().join("summary.parquet").join("keep").exists());
        let after = std::fs::read(dir.path().join("runs.parquet")).unwrap();
        assert_ne!(before, after, "runs.parquet was written before the failure");
        let (batches, _) = read_parquet(&dir.path().join("runs.parquet")).unwrap();
        assert_eq!(batches.iter().map(|b| b.num_rows()).sum::<usize>(), 3);
    }
}
