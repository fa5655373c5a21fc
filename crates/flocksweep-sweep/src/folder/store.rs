//! Parquet files: per-job rows (`runs.parquet` and its checkpoint parts) and per-point
//! summaries' files, written atomically; reading them back. The rows of `summary.parquet`
//! are `summary.rs`'s, recorded states (`states.parquet`) `states.rs`'s.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{
    Array, ArrayRef, BooleanArray, BooleanBuilder, Float64Array, Float64Builder, StringArray,
    UInt32Array, UInt32Builder, UInt64Array, UInt64Builder,
};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use flocksweep_model::obs_table::{self, ObsField};
use flocksweep_model::params::{PARAMS, ParamField};
use flocksweep_model::{OBSERVABLES, Observables, Params};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use thiserror::Error;

use crate::folder::record::JobRecord;
use crate::spec::Sweep;

/// Version of the Parquet layout written here.
pub const SCHEMA_VERSION: &str = "1";

/// A file that cannot be written or read.
#[derive(Debug, Error)]
pub enum StoreError {
    /// An I/O error on a path.
    #[error("{path}: {error}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The error.
        error: std::io::Error,
    },
    /// A checkpoint part that belongs to another sweep: refused, not skipped.
    #[error("{path}: {message}")]
    ForeignPart {
        /// The part.
        path: PathBuf,
        /// Why it is foreign.
        message: String,
    },
    /// A Parquet or Arrow error on a path.
    #[error("{path}: {message}")]
    Format {
        /// The path.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io {
        path: path.to_path_buf(),
        error: source,
    }
}

pub(crate) fn fmt_err(path: &Path, e: impl std::fmt::Display) -> StoreError {
    StoreError::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes `path` through a temporary file in the same folder (`tempfile`'s `NamedTempFile`,
/// named `.<name>.tmp-…`, with the mode `File::create` gives): write, fsync, rename
/// (`persist`), fsync the folder. A crash leaves either the old file or the new one, never half
/// of one; an error removes the temporary file.
pub fn atomic_write(
    path: &Path,
    write: impl FnOnce(&mut File) -> Result<(), StoreError>,
) -> Result<(), StoreError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let prefix = format!(".{name}.tmp-");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix);
    // Read and write for everyone the umask allows, as `File::create`; tempfile's own is 0600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(io_err(dir))?;
    let tmp_path = tmp.path().to_path_buf();
    let file = tmp.as_file_mut();
    write(file)?;
    file.flush().map_err(io_err(&tmp_path))?;
    file.sync_all().map_err(io_err(&tmp_path))?;
    // On failure the returned temporary file is dropped, which removes it.
    tmp.persist(path).map_err(|e| io_err(path)(e.error))?;
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

pub(crate) fn writer_props(metadata: &[(String, String)]) -> WriterProperties {
    WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(3).expect("valid level"),
        ))
        .set_key_value_metadata(Some(
            metadata
                .iter()
                .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
                .collect(),
        ))
        .build()
}

/// Writes batches (all with `schema`) to a Parquet file atomically, with key-value metadata.
pub fn write_parquet(
    path: &Path,
    schema: Arc<Schema>,
    batches: impl IntoIterator<Item = RecordBatch>,
    metadata: &[(String, String)],
) -> Result<(), StoreError> {
    atomic_write(path, |file| {
        let mut writer = ArrowWriter::try_new(
            file.try_clone().map_err(io_err(path))?,
            schema,
            Some(writer_props(metadata)),
        )
        .map_err(|e| fmt_err(path, e))?;
        for b in batches {
            writer.write(&b).map_err(|e| fmt_err(path, e))?;
        }
        writer.close().map_err(|e| fmt_err(path, e))?;
        Ok(())
    })
}

/// Rows per row group of the files [`ParquetSink`] writes: the writer holds one row group's
/// encoded pages in memory, so this bounds it (parquet's default is 1,048,576 rows; files of
/// at most this many rows, `quick.toml`'s among them, are laid out as before, bit for bit).
pub const SINK_ROW_GROUP_ROWS: usize = 65_536;

/// A Parquet file being written batch by batch to a temporary file in its folder; moved into
/// place (fsync, rename, fsync of the folder) by [`ParquetSink::finish`], removed if dropped
/// before. The writer holds one row group's encoded pages at a time.
pub struct ParquetSink {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<ArrowWriter<File>>,
}

impl ParquetSink {
    /// Starts `path`.
    pub fn create(
        path: &Path,
        schema: Arc<Schema>,
        metadata: &[(String, String)],
    ) -> Result<ParquetSink, StoreError> {
        let dir = path.parent().unwrap_or(Path::new("."));
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
        let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
        let file = File::create(&tmp).map_err(io_err(&tmp))?;
        let mut sink = ParquetSink {
            path: path.to_path_buf(),
            tmp,
            writer: None,
        };
        sink.writer = Some(
            ArrowWriter::try_new(
                file,
                schema,
                Some(
                    writer_props(metadata)
                        .into_builder()
                        .set_max_row_group_row_count(Some(SINK_ROW_GROUP_ROWS))
                        .build(),
                ),
            )
            .map_err(|e| fmt_err(path, e))?,
        );
        Ok(sink)
    }

    /// Appends a batch.
    pub fn write(&mut self, batch: &RecordBatch) -> Result<(), StoreError> {
        let w = self.writer.as_mut().expect("open until finish");
        w.write(batch).map_err(|e| self.error(e))
    }

    /// An error of the writer, as the I/O error it wraps where it is one (a full disk).
    fn error(&self, e: parquet::errors::ParquetError) -> StoreError {
        match e {
            parquet::errors::ParquetError::External(inner) => {
                match inner.downcast::<std::io::Error>() {
                    Ok(io) => StoreError::Io {
                        path: self.tmp.clone(),
                        error: *io,
                    },
                    Err(other) => fmt_err(&self.path, other),
                }
            }
            other => fmt_err(&self.path, other),
        }
    }

    /// Closes the file and moves it into place.
    pub fn finish(mut self) -> Result<(), StoreError> {
        let writer = self.writer.take().expect("open until finish");
        let file = writer.into_inner().map_err(|e| self.error(e))?;
        file.sync_all().map_err(io_err(&self.tmp))?;
        drop(file);
        std::fs::rename(&self.tmp, &self.path).map_err(io_err(&self.path))?;
        if let Ok(d) = File::open(self.path.parent().unwrap_or(Path::new("."))) {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

impl Drop for ParquetSink {
    fn drop(&mut self) {
        // Unfinished or failed: nothing of it stays in the folder.
        if self.tmp.exists() {
            self.writer.take();
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Encodes batches as the bytes of a Parquet file, in memory.
pub fn parquet_bytes(
    path: &Path,
    schema: Arc<Schema>,
    batches: &[RecordBatch],
    metadata: &[(String, String)],
) -> Result<Vec<u8>, StoreError> {
    let mut writer = ArrowWriter::try_new(Vec::new(), schema, Some(writer_props(metadata)))
        .map_err(|e| fmt_err(path, e))?;
    for b in batches {
        writer.write(b).map_err(|e| fmt_err(path, e))?;
    }
    writer.into_inner().map_err(|e| fmt_err(path, e))
}

/// Reads Parquet file bytes already in memory; `path` names them in errors.
///
/// The Parquet reader asserts on some malformed files (parquet 60.2 panics with "column
/// start and length should not be negative" on a damaged footer, found by the generated
/// tests): such a panic is caught here and becomes an error naming the file.
pub fn read_parquet_bytes(
    bytes: Vec<u8>,
    path: &Path,
) -> Result<(Vec<RecordBatch>, Metadata), StoreError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_parquet_bytes_unguarded(bytes, path)
    }))
    .unwrap_or_else(|panic| {
        let why = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".into());
        Err(fmt_err(path, format!("malformed Parquet file ({why})")))
    })
}

fn read_parquet_bytes_unguarded(
    bytes: Vec<u8>,
    path: &Path,
) -> Result<(Vec<RecordBatch>, Metadata), StoreError> {
    let builder = ParquetRecordBatchReaderBuilder::try_new(bytes::Bytes::from(bytes))
        .map_err(|e| fmt_err(path, e))?;
    let kv = key_values(builder.metadata());
    let reader = builder
        .with_batch_size(8192)
        .build()
        .map_err(|e| fmt_err(path, e))?;
    let batches = reader
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| fmt_err(path, e))?;
    Ok((batches, kv))
}

/// Key-value metadata of a Parquet file.
pub type Metadata = Vec<(String, String)>;

/// The key-value metadata of a Parquet file's footer (a key without a value reads as "").
pub(crate) fn key_values(meta: &parquet::file::metadata::ParquetMetaData) -> Metadata {
    meta.file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default()
}

/// Reads a whole Parquet file: its batches and its key-value metadata.
pub fn read_parquet(path: &Path) -> Result<(Vec<RecordBatch>, Metadata), StoreError> {
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    read_parquet_bytes(bytes, path)
}

/// The Arrow type of a parameter's column.
fn param_type(field: ParamField) -> DataType {
    match field {
        ParamField::Model(..) | ParamField::Choice(..) => DataType::Utf8,
        ParamField::U32(..) => DataType::UInt32,
        ParamField::U64(..) => DataType::UInt64,
        ParamField::F64(..) => DataType::Float64,
    }
}

/// The parameter columns, one per row of the model's parameter table, in its order.
pub fn param_fields() -> Vec<Field> {
    PARAMS
        .iter()
        .map(|def| Field::new(def.name, param_type(def.field), false))
        .collect()
}

/// The parameter columns for a sequence of parameter sets, typed as [`param_fields`] says.
pub fn param_arrays<'a>(params: impl Iterator<Item = &'a Params> + Clone) -> Vec<ArrayRef> {
    PARAMS
        .iter()
        .map(|def| -> ArrayRef {
            let values = params.clone();
            match def.field {
                ParamField::Model(get, _) => {
                    Arc::new(StringArray::from_iter_values(values.map(|p| get(p).name())))
                }
                // Validated parameters fit in 32 bits, so the cast cuts nothing.
                ParamField::U32(get, _) => {
                    Arc::new(UInt32Array::from_iter_values(values.map(|p| get(p) as u32)))
                }
                ParamField::U64(get, _) => Arc::new(UInt64Array::from_iter_values(values.map(get))),
                ParamField::F64(get, _) => {
                    Arc::new(Float64Array::from_iter_values(values.map(get)))
                }
                ParamField::Choice(names, get, _) => {
                    Arc::new(StringArray::from_iter_values(values.map(|p| names[get(p)])))
                }
            }
        })
        .collect()
}

/// The schema of `runs.parquet` and of its checkpoint parts.
pub fn runs_schema() -> Arc<Schema> {
    let mut fields = vec![
        Field::new("job_key", DataType::Utf8, false),
        Field::new("point", DataType::UInt32, false),
        Field::new("realization", DataType::UInt32, false),
        Field::new("seed", DataType::UInt64, false),
    ];
    fields.extend(param_fields());
    for def in OBSERVABLES {
        let dt = match def.field {
            ObsField::F64(..) => DataType::Float64,
            ObsField::U32(..) => DataType::UInt32,
            ObsField::U64(..) => DataType::UInt64,
            ObsField::Bool(..) => DataType::Boolean,
        };
        fields.push(Field::new(def.name, dt, true));
    }
    fields.push(Field::new("status", DataType::Utf8, false));
    fields.push(Field::new("wall_s", DataType::Float64, false));
    Arc::new(Schema::new(fields))
}

/// One batch of `runs.parquet` rows for `records`, with the parameters of their points.
pub fn runs_batch(sweep: &Sweep, records: &[JobRecord]) -> RecordBatch {
    let mut columns: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from_iter_values(
            records.iter().map(|r| r.key.to_string()),
        )),
        Arc::new(UInt32Array::from_iter_values(
            records.iter().map(|r| r.point),
        )),
        Arc::new(UInt32Array::from_iter_values(
            records.iter().map(|r| r.realization),
        )),
        Arc::new(UInt64Array::from_iter_values(
            records.iter().map(|r| r.seed),
        )),
    ];
    let params: Vec<Params> = records
        .iter()
        .map(|r| sweep.points.params(r.point as usize))
        .collect();
    columns.extend(param_arrays(params.iter()));
    for def in OBSERVABLES {
        let obs = records.iter().map(|r| r.observables.as_ref());
        let array: ArrayRef = match def.field {
            ObsField::F64(get, _) => {
                let mut b = Float64Builder::with_capacity(records.len());
                obs.for_each(|o| b.append_option(o.and_then(get)));
                Arc::new(b.finish())
            }
            ObsField::U32(get, _) => {
                let mut b = UInt32Builder::with_capacity(records.len());
                obs.for_each(|o| b.append_option(o.map(get)));
                Arc::new(b.finish())
            }
            ObsField::U64(get, _) => {
                let mut b = UInt64Builder::with_capacity(records.len());
                obs.for_each(|o| b.append_option(o.map(get)));
                Arc::new(b.finish())
            }
            ObsField::Bool(get, _) => {
                let mut b = BooleanBuilder::with_capacity(records.len());
                obs.for_each(|o| b.append_option(o.and_then(get)));
                Arc::new(b.finish())
            }
        };
        columns.push(array);
    }
    columns.push(Arc::new(StringArray::from_iter_values(
        records.iter().map(|r| r.status.as_str()),
    )));
    columns.push(Arc::new(Float64Array::from_iter_values(
        records.iter().map(|r| r.wall_s),
    )));
    RecordBatch::try_new(runs_schema(), columns).expect("columns match the schema")
}

fn column<'a, T: 'static>(
    batch: &'a RecordBatch,
    name: &str,
    path: &Path,
) -> Result<&'a T, StoreError> {
    batch
        .column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .ok_or_else(|| {
            fmt_err(
                path,
                format!("column {name} is missing or has the wrong type"),
            )
        })
}

/// Job records from a batch of `runs.parquet` rows. Point and realization are as stored.
pub fn records_from_batch(batch: &RecordBatch, path: &Path) -> Result<Vec<JobRecord>, StoreError> {
    let keys = column::<StringArray>(batch, "job_key", path)?;
    let points = column::<UInt32Array>(batch, "point", path)?;
    let reals = column::<UInt32Array>(batch, "realization", path)?;
    let seeds = column::<UInt64Array>(batch, "seed", path)?;
    let status = column::<StringArray>(batch, "status", path)?;
    let wall = column::<Float64Array>(batch, "wall_s", path)?;
    let mut out = Vec::with_capacity(batch.num_rows());
    for row in 0..batch.num_rows() {
        let key = keys
            .value(row)
            .parse()
            .map_err(|_| fmt_err(path, format!("bad job_key {:?}", keys.value(row))))?;
        let ok = status.value(row) == crate::folder::record::STATUS_OK;
        out.push(JobRecord {
            key,
            point: points.value(row),
            realization: reals.value(row),
            seed: seeds.value(row),
            status: status.value(row).to_string(),
            wall_s: wall.value(row),
            observables: ok.then(Observables::blank),
        });
    }
    for (i, def) in OBSERVABLES.iter().enumerate() {
        let name = def.name;
        if i >= obs_table::FIRST_RELEASE && batch.column_by_name(name).is_none() {
            // A part written before the observable existed: it stays absent, as blank.
            continue;
        }
        let fill = |out: &mut Vec<JobRecord>, f: &dyn Fn(&mut Observables, usize)| {
            for (row, rec) in out.iter_mut().enumerate() {
                if let Some(o) = rec.observables.as_mut() {
                    f(o, row);
                }
            }
        };
        match def.field {
            ObsField::F64(_, set) => {
                let a = column::<Float64Array>(batch, name, path)?;
                fill(&mut out, &|o, row| {
                    set(o, a.is_valid(row).then(|| a.value(row)))
                });
            }
            ObsField::U32(_, set) => {
                let a = column::<UInt32Array>(batch, name, path)?;
                fill(&mut out, &|o, row| set(o, a.value(row)));
            }
            ObsField::U64(_, set) => {
                let a = column::<UInt64Array>(batch, name, path)?;
                fill(&mut out, &|o, row| set(o, a.value(row)));
            }
            ObsField::Bool(_, set) => {
                let a = column::<BooleanArray>(batch, name, path)?;
                fill(&mut out, &|o, row| {
                    set(o, a.is_valid(row).then(|| a.value(row)))
                });
            }
        }
    }
    Ok(out)
}

/// A float column of any numeric type, cast to f64.
pub fn f64_column(batch: &RecordBatch, name: &str) -> Option<Vec<Option<f64>>> {
    let col = batch.column_by_name(name)?;
    let cast = arrow::compute::cast(col, &DataType::Float64).ok()?;
    let a = cast.as_any().downcast_ref::<Float64Array>()?;
    Some(
        (0..a.len())
            .map(|i| a.is_valid(i).then(|| a.value(i)))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::folder::summary::*;

    fn names_in(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn atomic_write_leaves_the_whole_file_with_file_creates_mode_or_the_old_one() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        atomic_write(&path, |f| {
            // The temporary file is in the destination's folder, hidden, while it is written.
            let names = names_in(dir.path());
            assert_eq!(names.len(), 1, "{names:?}");
            assert!(names[0].starts_with(".a.txt.tmp-"), "{names:?}");
            f.write_all(b"first").map_err(io_err(&path))
        })
        .unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"first");
        assert_eq!(names_in(dir.path()), ["a.txt"]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let plain = dir.path().join("plain");
            File::create(&plain).unwrap();
            let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode();
            assert_eq!(mode(&path), mode(&plain));
            std::fs::remove_file(&plain).unwrap();
        }
        // A failed write keeps the old file and removes the temporary one.
        let failed = atomic_write(&path, |f| {
            f.write_all(b"half").map_err(io_err(&path))?;
            Err(fmt_err(&path, "stopped"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"first");
        assert_eq!(names_in(dir.path()), ["a.txt"]);
        // Replacing it.
        atomic_write(&path, |f| f.write_all(b"second").map_err(io_err(&path))).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
    }

    #[test]
    fn stats_match_a_hand_computation() {
        let s = stats(&[1.0, 2.0, 3.0, 6.0]);
        assert_eq!(s.mean, Some(3.0));
        let std = (14.0f64 / 3.0).sqrt();
        assert!((s.std.unwrap() - std).abs() < 1e-15);
        assert!((s.sem.unwrap() - std / 2.0).abs() < 1e-15);
        assert_eq!((s.min, s.max), (Some(1.0), Some(6.0)));
        assert_eq!(stats(&[4.0]).std, None);
        assert_eq!(stats(&[]).mean, None);
    }

    #[test]
    fn parameter_columns_keep_the_names_types_and_values_written_before_the_table() {
        let mut before = vec![
            Field::new("model", DataType::Utf8, false),
            Field::new("n", DataType::UInt32, false),
        ];
        for name in ["l", "v", "r", "k", "noise", "dt", "t_end"] {
            before.push(Field::new(name, DataType::Float64, false));
        }
        before.push(Field::new("sample_every", DataType::UInt64, false));
        before.push(Field::new("a", DataType::Float64, false));
        before.push(Field::new("b", DataType::Float64, false));
        // The first release's columns lead, as they were; a parameter added later appends one.
        assert_eq!(param_fields()[..before.len()], before[..]);

        let p = Params {
            model: flocksweep_model::ModelKind::Aggregation,
            n_agents: 37,
            noise: -0.0,
            sample_every: 3,
            ..Params::paper_defaults()
        };
        let mut arrays = param_arrays([&p].into_iter());
        arrays.truncate(before.len());
        let batch = RecordBatch::try_new(Arc::new(Schema::new(before)), arrays).unwrap();
        let text = |name: &str| {
            arrow::util::display::array_value_to_string(batch.column_by_name(name).unwrap(), 0)
                .unwrap()
        };
        assert_eq!(text("model"), "aggregation");
        assert_eq!(text("n"), "37");
        assert_eq!(text("sample_every"), "3");
        assert_eq!(text("a"), "1.0");
        let noise = column::<Float64Array>(&batch, "noise", Path::new("t")).unwrap();
        assert_eq!(noise.value(0).to_bits(), (-0.0f64).to_bits());
        let r = column::<Float64Array>(&batch, "r", Path::new("t")).unwrap();
        assert_eq!(r.value(0), 2.0);
    }
}
