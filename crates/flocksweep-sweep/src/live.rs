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

use crate::checkpoint::Damaged;
use crate::finalize::collect_records_as;
use crate::record::JobRecord;
use crate::spec::Sweep;
use crate::store::{Metadata, StoreError, read_parquet, runs_batch, summary_batch};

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
    dir.join("runs.parquet").is_file() && dir.join("summary.parquet").is_file()
}

impl Live {
    /// Reads `dir`, a folder of `sweep` (its spec.toml).
    pub fn read(dir: &Path, sweep: &Sweep) -> Result<Live, StoreError> {
        if is_final(dir) {
            let path = ["mesh.parquet", "summary.parquet"]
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
        let mesh = dir.join("mesh.parquet");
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
                path: dir.join("summary.parquet"),
                batches: vec![summary_batch(sweep, &records)],
                meta: Vec::new(),
            })
        };
        Ok(Live {
            table,
            records: Some(records),
        })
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
        let path = dir.join("runs.parquet");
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
            .map_or_else(crate::store::runs_schema, |b| b.schema());
        arrow::compute::concat_batches(&schema, &out).map_err(|e| StoreError::Format {
            path,
            message: e.to_string(),
        })
    }
}
