//! The end of a sweep: every job's record gathered from the checkpoints, in expansion order,
//! and written as `runs.parquet` and `summary.parquet` with the provenance record.

use std::collections::HashMap;
use std::path::Path;
use std::time::SystemTime;

use flocksweep_model::Kernel;

use crate::checkpoint::for_each_part;
use crate::events::RunnerEvent;
use crate::job::{Job, JobKey};
use crate::record::JobRecord;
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
