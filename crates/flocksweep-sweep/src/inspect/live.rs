//! What a sweep folder holds so far, read without changing anything in it: the table its
//! diagrams are drawn from and the rows of one grid point, for `flocksweep serve`.
//!
//! A finished folder is read from its final files. A running (or stopped) one is read from
//! its checkpoints: the summary of the jobs done so far, or, for a refining sweep whose
//! session has written the mesh of a finished level, that `mesh.parquet`. A damaged part is
//! skipped ([`Damaged::Skip`]), never set aside; no lock is taken.

use std::path::{Path, PathBuf};

use arrow::array::{Array, RecordBatch, UInt32Array};
use arrow::compute::filter_record_batch;

use crate::folder::checkpoint::Damaged;
use crate::folder::finalize::collect_records_as;
use crate::folder::record::JobRecord;
use crate::folder::store::{
    Metadata, StoreError, parquet_bytes, read_parquet, runs_batch, runs_schema,
};
use crate::folder::summary::{summary_batch, summary_schema};
use crate::folder::{MESH_FILE, RUNS_FILE, SPEC_FILE, SUMMARY_FILE, SweepDir};
use crate::spec::Sweep;

/// The metadata key of a summary of a sweep that is not finished: `done/total` jobs.
pub const JOBS_SO_FAR: &str = "flocksweep.jobs_so_far";

/// A summary (or mesh) table with the file it stands for.
#[derive(Debug, Clone)]
pub struct Table {
    /// The file: read from it, or, for a running sweep, the one it will become.
    pub path: PathBuf,
    /// Its rows.
    pub batches: Vec<RecordBatch>,
    /// Its key-value metadata.
    pub meta: Metadata,
}

/// A sweep folder read once.
#[derive(Debug, Clone)]
pub struct Live {
    /// The table its diagrams are drawn from; None while no job has finished.
    pub table: Option<Table>,
    /// The finished jobs, while the final files are not written (they are read from
    /// `runs.parquet` once they are).
    records: Option<Vec<JobRecord>>,
}

/// Whether the final files are there: `runs.parquet` and `summary.parquet`.
pub fn is_final(dir: &Path) -> bool {
    SweepDir::of(dir).is_finalized()
}

impl Live {
    /// Reads `dir`, a folder of `sweep` (its spec.toml).
    pub fn read(dir: &Path, sweep: &Sweep) -> Result<Live, StoreError> {
        if is_final(dir) {
            let path = [MESH_FILE, SUMMARY_FILE]
                .iter()
                .map(|f| dir.join(f))
                .find(|p| p.is_file())
                .expect("summary.parquet is there");
            let (batches, meta) = read_parquet(&path)?;
            return Ok(Live {
                table: Some(Table {
                    path,
                    batches,
                    meta,
                }),
                records: None,
            });
        }
        let records = collect_records_as(sweep, dir, Damaged::Skip, &|_| {})?.records;
        let mesh = SweepDir::of(dir).mesh();
        let table = if sweep.refine.is_some() && mesh.is_file() {
            // The session's mesh of the last finished level.
            let (batches, meta) = read_parquet(&mesh)?;
            Some(Table {
                path: mesh,
                batches,
                meta,
            })
        } else if records.is_empty() {
            None
        } else {
            Some(Table {
                path: SweepDir::of(dir).summary(),
                batches: vec![summary_batch(sweep, &records)],
                meta: vec![(
                    JOBS_SO_FAR.to_string(),
                    format!("{}/{}", records.len(), sweep.job_count()),
                )],
            })
        };
        Ok(Live {
            table,
            records: Some(records),
        })
    }

    /// The bytes of the folder's file `file` (`spec.toml`, `runs.parquet`, `summary.parquet`
    /// or `mesh.parquet`), as a page offers it for download: the file itself once written;
    /// while the sweep runs, `runs.parquet` and `summary.parquet` of the jobs finished so far
    /// (the summary with [`JOBS_SO_FAR`] in its metadata), encoded now. None where there is
    /// nothing yet (no job finished, no mesh) or `file` is none of these.
    pub fn download(
        &self,
        dir: &Path,
        sweep: &Sweep,
        file: &str,
    ) -> Result<Option<Vec<u8>>, StoreError> {
        let path = dir.join(file);
        let on_disk = || match std::fs::read(&path) {
            Ok(bytes) => Ok(Some(bytes)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(StoreError::Io {
                path: path.clone(),
                error: e,
            }),
        };
        let records = match (&self.records, file) {
            (_, SPEC_FILE | MESH_FILE) | (None, RUNS_FILE | SUMMARY_FILE) => return on_disk(),
            (Some(records), RUNS_FILE | SUMMARY_FILE) => records,
            _ => return Ok(None),
        };
        if records.is_empty() {
            return Ok(None);
        }
        let so_far = vec![(
            JOBS_SO_FAR.to_string(),
            format!("{}/{}", records.len(), sweep.job_count()),
        )];
        let bytes = if file == RUNS_FILE {
            let mut sorted = records.clone();
            sorted.sort_by_key(|r| (r.point, r.realization));
            parquet_bytes(&path, runs_schema(), &[runs_batch(sweep, &sorted)], &so_far)?
        } else {
            let batch = summary_batch(sweep, records);
            parquet_bytes(&path, summary_schema(), &[batch], &so_far)?
        };
        Ok(Some(bytes))
    }

    /// The finished jobs read from the checkpoints (None once the final files are written).
    pub fn records(&self) -> Option<&[JobRecord]> {
        self.records.as_deref()
    }

    /// The `runs.parquet` rows of grid point `point` of `sweep` in `dir` (none where no
    /// realization has finished), by realization.
    pub fn point_rows(
        &self,
        dir: &Path,
        sweep: &Sweep,
        point: u32,
    ) -> Result<RecordBatch, StoreError> {
        if let Some(records) = &self.records {
            let mut of_point: Vec<JobRecord> = records
                .iter()
                .filter(|r| r.point == point)
                .cloned()
                .collect();
            of_point.sort_by_key(|r| r.realization);
            return Ok(runs_batch(sweep, &of_point));
        }
        let path = SweepDir::of(dir).runs();
        let (batches, _) = read_parquet(&path)?;
        let mut out = Vec::new();
        for batch in &batches {
            let points = batch
                .column_by_name("point")
                .and_then(|c| c.as_any().downcast_ref::<UInt32Array>())
                .ok_or_else(|| StoreError::Format {
                    path: path.clone(),
                    message: "no point column of type u32".into(),
                })?;
            let keep: arrow::array::BooleanArray =
                points.iter().map(|p| Some(p == Some(point))).collect();
            let rows = filter_record_batch(batch, &keep).map_err(|e| StoreError::Format {
                path: path.clone(),
                message: e.to_string(),
            })?;
            if rows.num_rows() > 0 {
                out.push(rows);
            }
        }
        let schema = batches
            .first()
            .map_or_else(crate::folder::store::runs_schema, |b| b.schema());
        arrow::compute::concat_batches(&schema, &out).map_err(|e| StoreError::Format {
            path,
            message: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Shard;
    use crate::folder::finalize::write_final;
    use crate::testutil::{record, tiny_sweep, write_part};

    fn listing(dir: &Path) -> Vec<(PathBuf, u64)> {
        let mut out: Vec<(PathBuf, u64)> = std::fs::read_dir(dir.join("parts"))
            .unwrap()
            .map(|e| {
                let p = e.unwrap().path();
                let len = std::fs::metadata(&p).unwrap().len();
                (p, len)
            })
            .collect();
        out.sort();
        out
    }

    #[test]
    fn a_running_folder_is_read_from_its_checkpoints_and_a_finished_one_from_its_files() {
        let sweep = tiny_sweep();
        let dir = tempfile::tempdir().unwrap();
        assert!(
            Live::read(dir.path(), &sweep).unwrap().table.is_none(),
            "nothing yet"
        );
        // Jobs 0, 1 and 3 of 6 are done: two realizations of point 0, one of point 1 (failed).
        let done: Vec<JobRecord> = [0, 1, 3]
            .iter()
            .map(|&i| record(&sweep, i, i != 3))
            .collect();
        write_part(&sweep, dir.path(), Shard::WHOLE, done.clone());
        std::fs::write(
            dir.path()
                .join("parts/part-all-000009-0123456789abcdef.parquet"),
            b"damaged",
        )
        .unwrap();
        let before = listing(dir.path());
        let live = Live::read(dir.path(), &sweep).unwrap();
        assert_eq!(
            listing(dir.path()),
            before,
            "the damaged part is left where it is"
        );
        let table = live.table.as_ref().unwrap();
        assert_eq!(table.batches, vec![summary_batch(&sweep, &done)]);
        assert_eq!(
            table.meta,
            vec![(JOBS_SO_FAR.to_string(), "3/6".to_string())]
        );
        let point = done[2].point;
        let rows = live.point_rows(dir.path(), &sweep, point).unwrap();
        let want: Vec<JobRecord> = done.iter().filter(|r| r.point == point).cloned().collect();
        assert_eq!(rows, runs_batch(&sweep, &want));
        // Its downloads: the tables of the jobs so far, encoded now.
        let decoded = |bytes: Vec<u8>| -> Vec<RecordBatch> {
            let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(
                bytes::Bytes::from(bytes),
            )
            .unwrap()
            .build()
            .unwrap();
            reader.map(Result::unwrap).collect()
        };
        let summary = live.download(dir.path(), &sweep, SUMMARY_FILE).unwrap();
        assert_eq!(decoded(summary.unwrap()), table.batches);
        let runs = live.download(dir.path(), &sweep, RUNS_FILE).unwrap();
        assert_eq!(decoded(runs.unwrap()), vec![runs_batch(&sweep, &done)]);
        assert_eq!(live.download(dir.path(), &sweep, MESH_FILE).unwrap(), None);
        assert_eq!(live.download(dir.path(), &sweep, "../x").unwrap(), None);

        // Finished: the final files are what is read, and a point's rows come from runs.parquet.
        std::fs::remove_file(
            dir.path()
                .join("parts/part-all-000009-0123456789abcdef.parquet"),
        )
        .unwrap();
        let all: Vec<JobRecord> = (0..sweep.job_count())
            .map(|i| record(&sweep, i, true))
            .collect();
        write_final(&sweep, dir.path(), &all, "{}").unwrap();
        let live = Live::read(dir.path(), &sweep).unwrap();
        assert!(live.records().is_none());
        for file in [RUNS_FILE, SUMMARY_FILE] {
            assert_eq!(
                live.download(dir.path(), &sweep, file).unwrap(),
                Some(std::fs::read(dir.path().join(file)).unwrap()),
                "{file} as written"
            );
        }
        let table = live.table.as_ref().unwrap();
        assert_eq!(table.path, dir.path().join("summary.parquet"));
        assert_eq!(table.batches, read_parquet(&table.path).unwrap().0);
        for point in 0..sweep.points.len() as u32 {
            let want: Vec<JobRecord> = all.iter().filter(|r| r.point == point).cloned().collect();
            let rows = live.point_rows(dir.path(), &sweep, point).unwrap();
            assert_eq!(
                crate::folder::store::records_from_batch(&rows, Path::new("t")).unwrap(),
                want
            );
        }
    }
}
