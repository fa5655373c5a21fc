//! Recorded states: `states.parquet` of a run folder (step, t, agent, x, y, theta), streamed
//! through a temporary file and renamed into place.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array, UInt32Array, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use flocksweep_model::State;
use parquet::arrow::ArrowWriter;

use crate::folder::store::{StoreError, fmt_err, io_err, writer_props};

/// Streams recorded states to `states.parquet`: columns step u64, t f64, agent u32, x, y,
/// theta f64, one row group per few states.
pub struct StatesWriter {
    path: PathBuf,
    tmp: PathBuf,
    writer: ArrowWriter<File>,
    dt: f64,
}

impl StatesWriter {
    /// Schema of `states.parquet`.
    pub fn schema() -> Arc<Schema> {
        Arc::new(Schema::new(vec![
            Field::new("step", DataType::UInt64, false),
            Field::new("t", DataType::Float64, false),
            Field::new("agent", DataType::UInt32, false),
            Field::new("x", DataType::Float64, false),
            Field::new("y", DataType::Float64, false),
            Field::new("theta", DataType::Float64, false),
        ]))
    }

    /// Starts writing `path` (through a temporary file, renamed by [`StatesWriter::finish`]).
    pub fn create(
        path: &Path,
        dt: f64,
        metadata: &[(String, String)],
    ) -> Result<StatesWriter, StoreError> {
        let tmp = path.with_extension("parquet.tmp");
        let file = File::create(&tmp).map_err(io_err(&tmp))?;
        let writer =
            ArrowWriter::try_new(file, StatesWriter::schema(), Some(writer_props(metadata)))
                .map_err(|e| fmt_err(path, e))?;
        Ok(StatesWriter {
            path: path.to_path_buf(),
            tmp,
            writer,
            dt,
        })
    }

    /// Appends the state at `step`.
    pub fn write(&mut self, step: u64, state: &State) -> Result<(), StoreError> {
        self.writer
            .write(&states_batch(step, self.dt, state))
            .map_err(|e| fmt_err(&self.path, e))
    }

    /// Closes the file and moves it into place.
    pub fn finish(self) -> Result<(), StoreError> {
        let file = self
            .writer
            .into_inner()
            .map_err(|e| fmt_err(&self.path, e))?;
        file.sync_all().map_err(io_err(&self.tmp))?;
        std::fs::rename(&self.tmp, &self.path).map_err(io_err(&self.path))
    }
}

/// The rows of `states.parquet` for the state at `step` (time `step · dt`), one per agent.
pub fn states_batch(step: u64, dt: f64, state: &State) -> RecordBatch {
    let n = state.len();
    let columns: Vec<ArrayRef> = vec![
        Arc::new(UInt64Array::from(vec![step; n])),
        Arc::new(Float64Array::from(vec![step as f64 * dt; n])),
        Arc::new(UInt32Array::from_iter_values(0..n as u32)),
        Arc::new(Float64Array::from(state.x().to_vec())),
        Arc::new(Float64Array::from(state.y().to_vec())),
        Arc::new(Float64Array::from(state.theta().to_vec())),
    ];
    RecordBatch::try_new(StatesWriter::schema(), columns).expect("columns match the schema")
}
