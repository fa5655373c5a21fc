//! The end of a sweep: every job's record gathered from the checkpoints, in expansion order,
//! and written as `runs.parquet` and `summary.parquet` with the provenance record.
//!
//! Memory is bounded by the work, not by the job count: [`PartIndex::build`] reads the parts
//! once and keeps, per job, two bits (found, succeeded), and per part the range of job indices
//! it holds. A record names its point and realization, so its job index is checked against its
//! key in O(1); only a folder whose parts were written under another expansion of the spec (an
//! edited grid or realization count) builds a key index, 24 bytes a job; [`PartIndex::for_each_chunk`] then reads the records back in
//! expansion order, [`CHUNK_JOBS`] jobs at a time (each pass reads only the parts whose range
//! meets the chunk), and [`FinalWriter`] writes each chunk out as it comes: row groups of
//! `runs.parquet`, rows of `summary.parquet` (through [`SummaryBuilder`], a function of the
//! record stream alone).

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use flocksweep_model::Kernel;

use crate::exec::events::RunnerEvent;
use crate::folder::SweepDir;
use crate::folder::checkpoint::{Damaged, for_each_part_as, not_of_this_sweep, read_part};
use crate::folder::lock::{FolderLock, LockError};
use crate::folder::record::JobRecord;
use crate::folder::store::{
    ParquetSink, SCHEMA_VERSION, StoreError, runs_batch, runs_schema, write_parquet,
};
use crate::folder::summary::{SummaryBuilder, summary_batch, summary_schema};
use crate::refine::Refine;
use crate::refine::mesh;
use crate::spec::Sweep;
use crate::spec::job::{Job, JobKey};

/// Jobs read back and written per pass: bounds the records held at once.
pub const CHUNK_JOBS: u64 = 65_536;

/// Job index by key: the keys sorted, 24 bytes a job (a hash map takes about 70 at 10⁶). Built
/// only for records whose point and realization do not name their job (see [`job_index`]).
#[derive(Debug)]
struct KeyIndex(Vec<(u64, u64, u32)>);

impl KeyIndex {
    fn new(sweep: &Sweep) -> KeyIndex {
        let split = |k: &JobKey| ((k.0 >> 64) as u64, k.0 as u64);
        let mut v: Vec<(u64, u64, u32)> = Vec::with_capacity(sweep.job_count() as usize);
        v.extend(sweep.jobs().map(|j| {
            let (hi, lo) = split(&j.key);
            (hi, lo, j.index as u32)
        }));
        v.sort_unstable();
        KeyIndex(v)
    }

    fn get(&self, key: &JobKey) -> Option<u64> {
        let (hi, lo) = ((key.0 >> 64) as u64, key.0 as u64);
        self.0
            .binary_search_by(|e| (e.0, e.1).cmp(&(hi, lo)))
            .ok()
            .map(|i| u64::from(self.0[i].2))
    }
}

/// The job index of `r` when the point and realization it names are the job with its key: true
/// of every record written under the current expansion of the spec.
fn job_index(sweep: &Sweep, r: &JobRecord) -> Option<u64> {
    let i = u64::from(r.point) * u64::from(sweep.realizations) + u64::from(r.realization);
    (r.realization < sweep.realizations && i < sweep.job_count() && sweep.job(i).key == r.key)
        .then_some(i)
}

/// A readable part: its path, the smallest and largest job index it holds, and whether every
/// record in it names its own job (so that [`job_index`] needs no key check on the second read).
#[derive(Debug)]
struct PartRange {
    path: PathBuf,
    first: u64,
    last: u64,
    named: bool,
}

/// Where every job's record is: one pass over the parts of a folder.
#[derive(Debug)]
pub struct PartIndex {
    job_count: u64,
    /// The job index of each key of the spec, built on the first record that [`job_index`]
    /// does not place.
    index: Option<KeyIndex>,
    /// Bit i: job i has a record.
    found: Vec<u64>,
    /// Bit i: job i's first record succeeded.
    ok: Vec<u64>,
    /// Each readable part that holds jobs of the spec.
    parts: Vec<PartRange>,
    /// Jobs with a record.
    pub done: u64,
    /// Of those, failed.
    pub failed: u64,
}

fn bit(bits: &[u64], i: u64) -> bool {
    bits[(i / 64) as usize] >> (i % 64) & 1 == 1
}

impl PartIndex {
    /// Reads every part of `dir` once. The first record of a job (in part name order) counts;
    /// later ones are reruns after a lost checkpoint and are skipped. A part none of whose
    /// records is a job of `sweep` is refused, naming the file: it was made by another spec
    /// (a spec narrowed so that a whole part falls outside it is refused the same way; move
    /// the part out of `parts/`).
    pub fn build(
        sweep: &Sweep,
        dir: &Path,
        on_event: &(dyn Fn(RunnerEvent) + Sync),
    ) -> Result<PartIndex, StoreError> {
        PartIndex::build_as(sweep, dir, Damaged::SetAside, on_event)
    }

    /// [`PartIndex::build`], with `damaged` saying what becomes of a damaged part
    /// ([`Damaged::Skip`]: nothing in `dir` changes).
    pub fn build_as(
        sweep: &Sweep,
        dir: &Path,
        damaged: Damaged,
        on_event: &(dyn Fn(RunnerEvent) + Sync),
    ) -> Result<PartIndex, StoreError> {
        let job_count = sweep.job_count();
        let words = job_count.div_ceil(64) as usize;
        let mut out = PartIndex {
            job_count,
            index: None,
            found: vec![0; words],
            ok: vec![0; words],
            parts: Vec::new(),
            done: 0,
            failed: 0,
        };
        for_each_part_as(dir, damaged, on_event, |path, records| {
            let (mut first, mut last) = (u64::MAX, 0);
            let mut named = true;
            for r in &records {
                let found = job_index(sweep, r).or_else(|| {
                    named = false;
                    out.index
                        .get_or_insert_with(|| KeyIndex::new(sweep))
                        .get(&r.key)
                });
                let Some(i) = found else {
                    continue;
                };
                first = first.min(i);
                last = last.max(i);
                let (w, b) = ((i / 64) as usize, i % 64);
                if out.found[w] >> b & 1 == 0 {
                    out.found[w] |= 1 << b;
                    out.done += 1;
                    if r.is_ok() {
                        out.ok[w] |= 1 << b;
                    } else {
                        out.failed += 1;
                    }
                }
            }
            if first == u64::MAX && !records.is_empty() {
                return Err(not_of_this_sweep(path, records.len(), &sweep.spec_hash));
            }
            if first != u64::MAX {
                out.parts.push(PartRange {
                    path: path.to_path_buf(),
                    first,
                    last,
                    named,
                });
            }
            Ok(())
        })?;
        Ok(out)
    }

    /// Whether job `index` has a record.
    pub fn is_done(&self, index: u64) -> bool {
        bit(&self.found, index)
    }

    /// Whether job `index` has a record that succeeded.
    pub fn is_ok(&self, index: u64) -> bool {
        bit(&self.ok, index)
    }

    /// Jobs of the spec with no record.
    pub fn missing(&self) -> u64 {
        self.job_count - self.done
    }

    /// The first `k` jobs with no record.
    pub fn missing_sample(&self, sweep: &Sweep, k: usize) -> Vec<Job> {
        (0..self.job_count)
            .filter(|&i| !self.is_done(i))
            .take(k)
            .map(|i| sweep.job(i))
            .collect()
    }

    /// Calls `each` with the records of every job that has one, in expansion order, at most
    /// `chunk` jobs at a time, with point and realization of the current expansion.
    pub fn for_each_chunk(
        &self,
        sweep: &Sweep,
        chunk: u64,
        mut each: impl FnMut(Vec<JobRecord>) -> Result<(), StoreError>,
    ) -> Result<(), StoreError> {
        let chunk = chunk.max(1);
        let r = sweep.realizations as u64;
        let mut start = 0;
        while start < self.job_count {
            let end = (start + chunk).min(self.job_count);
            let mut slots: Vec<Option<JobRecord>> = vec![None; (end - start) as usize];
            for part in &self.parts {
                if part.last < start || part.first >= end {
                    continue;
                }
                for rec in read_part(&part.path)? {
                    let found = if part.named {
                        Some(u64::from(rec.point) * r + u64::from(rec.realization))
                    } else {
                        self.index.as_ref().and_then(|index| index.get(&rec.key))
                    };
                    if let Some(i) = found
                        && (start..end).contains(&i)
                    {
                        let slot = &mut slots[(i - start) as usize];
                        if slot.is_none() {
                            *slot = Some(JobRecord {
                                point: (i / r) as u32,
                                realization: (i % r) as u32,
                                ..rec
                            });
                        }
                    }
                }
            }
            let records: Vec<JobRecord> = slots.into_iter().flatten().collect();
            if !records.is_empty() {
                each(records)?;
            }
            start = end;
        }
        Ok(())
    }
}

/// The sweep's finished jobs, with point and realization of the current expansion, all in
/// memory: for small sweeps and tests; [`PartIndex`] streams them.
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
/// order, with point and realization of the current expansion. Memory: every record; use
/// [`PartIndex`] and [`FinalWriter`] to stream.
pub fn collect_records(
    sweep: &Sweep,
    dir: &Path,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<Collected, StoreError> {
    collect_records_as(sweep, dir, Damaged::SetAside, on_event)
}

/// [`collect_records`], with `damaged` saying what becomes of a damaged part
/// ([`Damaged::Skip`]: nothing in `dir` changes).
pub fn collect_records_as(
    sweep: &Sweep,
    dir: &Path,
    damaged: Damaged,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<Collected, StoreError> {
    let index = PartIndex::build_as(sweep, dir, damaged, on_event)?;
    let mut records = Vec::new();
    index.for_each_chunk(sweep, CHUNK_JOBS, |chunk| {
        records.extend(chunk);
        Ok(())
    })?;
    Ok(Collected {
        records,
        missing: index.missing(),
        missing_sample: index.missing_sample(sweep, 10),
    })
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

/// The metadata key of the provenance record ([`provenance`]) in the final files.
pub const PROVENANCE_KEY: &str = "flocksweep.provenance";

/// The provenance record written into every final Parquet file; `finished` is now.
pub fn provenance(sweep: &Sweep, run: &RunInfo) -> String {
    let cpu = cpu_name();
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
        "engine": flocksweep_model::ENGINE_VERSION,
    })
    .to_string()
}

/// The CPU's name as `sysinfo` reads it (`model name` of `/proc/cpuinfo` on x86 Linux,
/// `machdep.cpu.brand_string` on macOS), else the architecture.
fn cpu_name() -> String {
    use sysinfo::{CpuRefreshKind, RefreshKind, System};
    let system =
        System::new_with_specifics(RefreshKind::nothing().with_cpu(CpuRefreshKind::nothing()));
    system
        .cpus()
        .first()
        .map(|c| c.brand().trim().to_string())
        .filter(|b| !b.is_empty())
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

/// Writes `runs.parquet` and `summary.parquet` from every checkpoint of `dir`, streaming.
pub fn finalize(sweep: &Sweep, dir: &Path, run: &RunInfo) -> Result<(), StoreError> {
    if sweep.refine.is_some() {
        // A refining sweep computes part of its mesh; its records are what its levels ran,
        // gathered in memory to decide, once more, which points each level computed.
        let collected = collect_records(sweep, dir, &|_| {})?;
        return write_final(sweep, dir, &collected.records, &provenance(sweep, run));
    }
    let index = PartIndex::build(sweep, dir, &|_| {})?;
    debug_assert_eq!(index.missing(), 0, "finalize runs once every job is done");
    write_index(sweep, dir, &index, &provenance(sweep, run))
}

/// Writes the final files from the records `index` finds, chunk by chunk.
pub fn write_index(
    sweep: &Sweep,
    dir: &Path,
    index: &PartIndex,
    provenance: &str,
) -> Result<(), StoreError> {
    let mut out = FinalWriter::create(sweep, dir, provenance)?;
    index.for_each_chunk(sweep, CHUNK_JOBS, |records| out.push(&records))?;
    out.finish()
}

/// What `flocksweep merge` did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Merged {
    /// Jobs of the spec.
    pub total: u64,
    /// Jobs written (all of them when the files were written).
    pub done: u64,
    /// Of those, failed.
    pub failed: u64,
    /// The first few missing jobs, when some are missing: nothing was written.
    pub missing_sample: Vec<Job>,
    /// Whether the final files were written.
    pub written: bool,
    /// A refining sweep whose current level is not finished: nothing was written.
    pub pending: Option<PendingLevel>,
}

/// The level a refining sweep still has to run before `merge` can write its files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PendingLevel {
    /// The level (0 = the coarse mesh).
    pub level: u8,
    /// The last level.
    pub levels: u8,
    /// The level's jobs.
    pub level_jobs: u64,
    /// Of those, not yet done.
    pub outstanding: u64,
    /// The first few of them.
    pub outstanding_sample: Vec<Job>,
}

/// A merge that could not run.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// Another process holds the folder.
    #[error(transparent)]
    Locked(#[from] LockError),
    /// Reading the parts or writing the files failed.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// `flocksweep merge`: under the folder's lock (the one a whole sweep takes), gathers every
/// shard's parts and writes the final files when no job is missing.
pub fn merge(
    sweep: &Sweep,
    dir: &Path,
    run: &RunInfo,
    on_event: &(dyn Fn(RunnerEvent) + Sync),
) -> Result<Merged, MergeError> {
    let lock = FolderLock::acquire(dir, &crate::Shard::WHOLE.tag(), "merge", "")?;
    lock.report_takeover(on_event);
    if let Some(refine) = &sweep.refine {
        let collected = collect_records(sweep, dir, on_event)?;
        let plan = mesh::plan(sweep, refine, &collected.records);
        if !plan.complete {
            return Ok(Merged {
                total: sweep.job_count(),
                done: collected.records.len() as u64,
                failed: 0,
                missing_sample: Vec::new(),
                written: false,
                pending: Some(PendingLevel {
                    level: plan.level,
                    levels: plan.levels,
                    level_jobs: plan.level_jobs,
                    outstanding: plan.outstanding.len() as u64,
                    outstanding_sample: plan
                        .outstanding
                        .iter()
                        .take(10)
                        .map(|&i| sweep.job(i))
                        .collect(),
                }),
            });
        }
        write_final(sweep, dir, &collected.records, &provenance(sweep, run))?;
        let computed: Vec<_> = collected
            .records
            .iter()
            .filter(|r| plan.computed(r.point))
            .collect();
        return Ok(Merged {
            total: sweep.job_count(),
            done: computed.len() as u64,
            failed: computed.iter().filter(|r| !r.is_ok()).count() as u64,
            missing_sample: Vec::new(),
            written: true,
            pending: None,
        });
    }
    let index = PartIndex::build(sweep, dir, on_event)?;
    let mut merged = Merged {
        total: sweep.job_count(),
        done: index.done,
        failed: index.failed,
        missing_sample: index.missing_sample(sweep, 10),
        written: false,
        pending: None,
    };
    if index.missing() == 0 {
        write_index(sweep, dir, &index, &provenance(sweep, run))?;
        merged.written = true;
    }
    Ok(merged)
}

/// The final files' key-value metadata.
fn final_metadata(sweep: &Sweep, provenance: &str) -> Vec<(String, String)> {
    vec![
        (
            "flocksweep.schema_version".to_string(),
            SCHEMA_VERSION.to_string(),
        ),
        ("flocksweep.spec".to_string(), sweep.spec_text.clone()),
        ("flocksweep.spec_hash".to_string(), sweep.spec_hash.clone()),
        (
            crate::folder::checkpoint::ENGINE_KEY.to_string(),
            flocksweep_model::ENGINE_VERSION.to_string(),
        ),
        (PROVENANCE_KEY.to_string(), provenance.to_string()),
    ]
}

/// Writes `runs.parquet` and `summary.parquet` from records pushed in expansion order, each
/// through a temporary file renamed into place by [`FinalWriter::finish`] (dropped before,
/// it removes them), so that a reader never sees half of one.
pub struct FinalWriter<'a> {
    sweep: &'a Sweep,
    runs: ParquetSink,
    summary: ParquetSink,
    builder: SummaryBuilder<'a>,
}

impl<'a> FinalWriter<'a> {
    /// Starts both files in `dir`.
    pub fn create(
        sweep: &'a Sweep,
        dir: &Path,
        provenance: &str,
    ) -> Result<FinalWriter<'a>, StoreError> {
        let meta = final_metadata(sweep, provenance);
        let runs = ParquetSink::create(&SweepDir::of(dir).runs(), runs_schema(), &meta)?;
        let summary = ParquetSink::create(&SweepDir::of(dir).summary(), summary_schema(), &meta)?;
        Ok(FinalWriter {
            sweep,
            runs,
            summary,
            builder: SummaryBuilder::new(sweep, CHUNK_JOBS as usize),
        })
    }

    /// Appends the next records (sorted by point and realization, after those pushed before).
    pub fn push(&mut self, records: &[JobRecord]) -> Result<(), StoreError> {
        for chunk in records.chunks(CHUNK_JOBS as usize) {
            self.runs.write(&runs_batch(self.sweep, chunk))?;
        }
        for r in records {
            if let Some(b) = self.builder.push(r) {
                self.summary.write(&b)?;
            }
        }
        Ok(())
    }

    /// Closes both files and moves them into place, `runs.parquet` first.
    pub fn finish(self) -> Result<(), StoreError> {
        let FinalWriter {
            runs,
            mut summary,
            builder,
            ..
        } = self;
        for b in builder.finish() {
            summary.write(&b)?;
        }
        runs.finish()?;
        summary.finish()
    }
}

/// Writes the two final files from sorted records held in memory.
pub fn write_final(
    sweep: &Sweep,
    dir: &Path,
    records: &[JobRecord],
    provenance: &str,
) -> Result<(), StoreError> {
    if let Some(refine) = &sweep.refine {
        let meta = final_metadata(sweep, provenance);
        return write_refined(sweep, refine, dir, records, &meta);
    }
    let mut out = FinalWriter::create(sweep, dir, provenance)?;
    out.push(records)?;
    out.finish()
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
    let mut meta = meta.to_vec();
    meta.push(("flocksweep.mesh_level".into(), plan.levels.to_string()));
    meta.push(("flocksweep.mesh_levels".into(), plan.levels.to_string()));
    meta.push(("flocksweep.mesh_complete".into(), "true".into()));
    let meta = &meta;
    let records = mesh::computed_records(&plan, records);
    let batches = records.chunks(65_536).map(|c| runs_batch(sweep, c));
    write_parquet(&SweepDir::of(dir).runs(), runs_schema(), batches, meta)?;
    let summary = summary_batch(sweep, &records);
    write_parquet(
        &SweepDir::of(dir).summary(),
        mesh::refined_summary_schema(),
        [mesh::refined_summary(&plan, &summary)],
        meta,
    )?;
    write_parquet(
        &SweepDir::of(dir).mesh(),
        mesh::mesh_schema(),
        [mesh::mesh_batch(
            sweep,
            refine,
            &plan,
            &summary,
            plan.levels,
        )],
        meta,
    )
}

/// `mesh.parquet` of a refining sweep whose levels up to `level` are finished while the next
/// is not: the diagram as far as it has got (metadata `flocksweep.mesh_level` = `level`,
/// `flocksweep.mesh_complete` = `false`; `runs.parquet` and `summary.parquet` wait for the
/// last level). Returns the file written.
pub fn write_level_mesh(
    sweep: &Sweep,
    dir: &Path,
    records: &[JobRecord],
    plan: &mesh::Plan,
    level: u8,
    run: &RunInfo,
) -> Result<std::path::PathBuf, StoreError> {
    let refine = sweep.refine.as_ref().expect("a refining sweep");
    let mut meta = final_metadata(sweep, &provenance(sweep, run));
    meta.push(("flocksweep.mesh_level".into(), level.to_string()));
    meta.push(("flocksweep.mesh_levels".into(), plan.levels.to_string()));
    meta.push(("flocksweep.mesh_complete".into(), "false".into()));
    let summary = summary_batch(sweep, records);
    let path = SweepDir::of(dir).mesh();
    write_parquet(
        &path,
        mesh::mesh_schema(),
        [mesh::mesh_batch(sweep, refine, plan, &summary, level)],
        &meta,
    )?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Shard;
    use crate::folder::store::{read_parquet, records_from_batch};
    use crate::testutil::{TINY, record, tiny_sweep, write_part};

    /// On x86 Linux: the CPU name is `/proc/cpuinfo`'s first `model name`, as it was read here
    /// before `sysinfo` (on ARM, sysinfo names the core from `CPU part` instead).
    #[cfg(all(target_os = "linux", any(target_arch = "x86_64", target_arch = "x86")))]
    #[test]
    fn on_linux_the_cpu_name_is_the_model_name_of_proc_cpuinfo() {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap();
        let model = cpuinfo
            .lines()
            .find(|l| l.starts_with("model name"))
            .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
            .unwrap();
        assert_eq!(cpu_name(), model);
        let record: serde_json::Value =
            serde_json::from_str(&provenance(&tiny_sweep(), &run_info())).unwrap();
        assert_eq!(record["cpu"], model.as_str());
    }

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
        // The old part needs the key index; a part of the new expansion beside it does not.
        let index = PartIndex::build(&new, dir.path(), &|e| panic!("{e:?}")).unwrap();
        assert!(index.index.is_some());
        assert!(!index.parts[0].named);
        write_part(
            &new,
            dir.path(),
            Shard::WHOLE,
            (0..3).map(|i| record(&new, i, true)).collect(),
        );
        let index = PartIndex::build(&new, dir.path(), &|e| panic!("{e:?}")).unwrap();
        assert_eq!(
            index.parts.iter().map(|p| p.named).collect::<Vec<_>>(),
            [false, true]
        );
        let collected = collect_records(&new, dir.path(), &|_| {}).unwrap();
        assert_eq!(collected.missing, 0);
        let keys: Vec<JobKey> = collected.records.iter().map(|r| r.key).collect();
        let want: Vec<JobKey> = new.jobs().map(|j| j.key).collect();
        assert_eq!(keys, want);
        // A spec that shares no job with the folder's part refuses it, naming the file.
        let other = Sweep::from_str(&TINY.replace("seed = 7", "seed = 8"), "o.toml").unwrap();
        let e = collect_records(&other, dir.path(), &|_| {}).unwrap_err();
        let part = crate::folder::checkpoint::part_files(dir.path())
            .unwrap()
            .remove(0);
        assert!(
            matches!(&e, StoreError::ForeignPart { path, .. } if *path == part),
            "{e}"
        );
        assert!(e.to_string().contains("another sweep"), "{e}");
    }

    #[test]
    fn streamed_final_files_equal_the_ones_written_from_memory_byte_for_byte() {
        // Several chunks, parts out of order and overlapping chunk boundaries.
        let text = TINY.replace("r = [1.0, 2.0]", "r = { linspace = [0.5, 4.0, 50] }");
        let sweep = Sweep::from_str(&text, "many.toml").unwrap();
        let n = sweep.job_count();
        assert_eq!(n, 150);
        let all: Vec<JobRecord> = (0..n).map(|i| record(&sweep, i, i % 7 != 3)).collect();
        let dir = tempfile::tempdir().unwrap();
        for part in all.chunks(23).rev() {
            write_part(&sweep, dir.path(), Shard::WHOLE, part.to_vec());
        }
        let index = PartIndex::build(&sweep, dir.path(), &|e| panic!("{e:?}")).unwrap();
        assert!(
            index.index.is_none(),
            "records of this expansion name their jobs: no key index"
        );
        assert_eq!((index.done, index.missing()), (n, 0));
        assert_eq!(
            index.failed,
            all.iter().filter(|r| !r.is_ok()).count() as u64
        );
        let mut chunks = Vec::new();
        index
            .for_each_chunk(&sweep, 16, |c| {
                chunks.push(c);
                Ok(())
            })
            .unwrap();
        assert_eq!(chunks.len(), 10);
        assert_eq!(chunks.concat(), all);
        // Streamed in chunks of 16 jobs and summary batches of 3 points ...
        let streamed = tempfile::tempdir().unwrap();
        let mut w = FinalWriter::create(&sweep, streamed.path(), "{}").unwrap();
        w.builder = SummaryBuilder::new(&sweep, 3);
        for c in &chunks {
            w.push(c).unwrap();
        }
        w.finish().unwrap();
        // ... and from one summary batch of every record in memory, as before streaming.
        let whole = tempfile::tempdir().unwrap();
        let meta = final_metadata(&sweep, "{}");
        crate::folder::store::write_parquet(
            &whole.path().join("summary.parquet"),
            summary_schema(),
            [crate::folder::summary::summary_batch(&sweep, &all)],
            &meta,
        )
        .unwrap();
        crate::folder::store::write_parquet(
            &whole.path().join("runs.parquet"),
            runs_schema(),
            [runs_batch(&sweep, &all)],
            &meta,
        )
        .unwrap();
        for name in ["runs.parquet", "summary.parquet"] {
            let a = std::fs::read(streamed.path().join(name)).unwrap();
            let b = std::fs::read(whole.path().join(name)).unwrap();
            assert!(a == b, "{name} differs");
        }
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
