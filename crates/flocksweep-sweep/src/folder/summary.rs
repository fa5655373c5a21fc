//! The rows of `summary.parquet`: per grid point, the statistics of every observable with
//! statistics (`_mean`, `_std`, `_sem`, `_min`, `_max`) and the fraction of every flag with
//! one, over the successful realizations, as a function of the record stream alone.

use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Builder, UInt32Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use flocksweep_model::obs_table::{self, ObsDef, ObsField};
use flocksweep_model::{Observables, Params};

use crate::folder::record::JobRecord;
use crate::folder::store::{param_arrays, param_fields};
use crate::spec::Sweep;

/// Per-point statistics of one numeric observable over the successful realizations.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    /// Values counted.
    pub count: usize,
    /// Mean (None without values).
    pub mean: Option<f64>,
    /// Sample standard deviation, ddof = 1 (None below two values).
    pub std: Option<f64>,
    /// Standard error of the mean, std/√count.
    pub sem: Option<f64>,
    /// Smallest value.
    pub min: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
}

/// Statistics of `values`, summed in the given order (so the result is reproducible).
pub fn stats(values: &[f64]) -> Stats {
    let n = values.len();
    if n == 0 {
        return Stats::default();
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let std = (n >= 2)
        .then(|| (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
    Stats {
        count: n,
        mean: Some(mean),
        std,
        sem: std.map(|s| s / (n as f64).sqrt()),
        min: values.iter().copied().reduce(f64::min),
        max: values.iter().copied().reduce(f64::max),
    }
}

/// The schema of `summary.parquet`.
pub fn summary_schema() -> Arc<Schema> {
    let mut fields = vec![Field::new("point", DataType::UInt32, false)];
    fields.extend(param_fields());
    fields.push(Field::new("realizations", DataType::UInt32, false));
    fields.push(Field::new("failed", DataType::UInt32, false));
    for def in obs_table::with_stats() {
        for stat in ["mean", "std", "sem", "min", "max"] {
            fields.push(Field::new(
                format!("{}_{stat}", def.name),
                DataType::Float64,
                true,
            ));
        }
    }
    for (_, fraction) in obs_table::fractions() {
        fields.push(Field::new(fraction.column, DataType::Float64, true));
    }
    Arc::new(Schema::new(fields))
}

/// One `summary.parquet` batch from every record of the sweep, sorted by (point, realization).
/// The whole file in memory: [`SummaryBuilder`] streams it.
pub fn summary_batch(sweep: &Sweep, records: &[JobRecord]) -> RecordBatch {
    let mut b = SummaryBuilder::new(sweep, usize::MAX);
    for r in records {
        assert!(b.push(r).is_none(), "one batch holds every point");
    }
    b.finish().pop().expect("one batch")
}

/// Builds `summary.parquet` from a stream of records sorted by (point, realization), one row
/// per point of the sweep, a batch of at most `rows` points at a time.
///
/// `realizations` counts the point's jobs, `failed` those that failed; statistics use the
/// successful ones. The fraction of a flag ([`obs_table::Fraction`]: `sync_fraction`, the
/// share with θ_err < 1e-5; `stable_fraction`, the share whose cluster partition stayed the
/// same over the averaging window) is its share of true among the successful realizations
/// that define it. Memory: the current point's observables and the rows of one batch.
pub struct SummaryBuilder<'a> {
    sweep: &'a Sweep,
    rows: usize,
    numeric: Vec<&'static ObsDef>,
    /// The first point of the batch being built.
    batch_start: u32,
    /// The point whose records are being gathered.
    point: u32,
    group_len: u32,
    ok: Vec<Observables>,
    reals: Vec<u32>,
    failed: Vec<u32>,
    stat_cols: Vec<[Float64Builder; 5]>,
    /// Each flag with a fraction, and its column.
    fractions: Vec<(&'static ObsDef, Float64Builder)>,
}

impl<'a> SummaryBuilder<'a> {
    /// A builder for `sweep`'s summary in batches of `rows` points.
    pub fn new(sweep: &'a Sweep, rows: usize) -> SummaryBuilder<'a> {
        let numeric: Vec<&ObsDef> = obs_table::with_stats().collect();
        let stat_cols = numeric.iter().map(|_| Default::default()).collect();
        SummaryBuilder {
            sweep,
            rows: rows.max(1),
            numeric,
            batch_start: 0,
            point: 0,
            group_len: 0,
            ok: Vec::new(),
            reals: Vec::new(),
            failed: Vec::new(),
            stat_cols,
            fractions: obs_table::fractions()
                .map(|(def, _)| (def, Float64Builder::new()))
                .collect(),
        }
    }

    /// Adds the next record (points in ascending order); returns a full batch when one is.
    pub fn push(&mut self, record: &JobRecord) -> Option<RecordBatch> {
        let mut out = None;
        while self.point < record.point {
            if let Some(b) = self.close_point() {
                debug_assert!(out.is_none(), "one full batch per record at most");
                out = Some(b);
            }
        }
        self.group_len += 1;
        if let Some(o) = &record.observables {
            self.ok.push(o.clone());
        }
        out
    }

    /// Ends the current point: its row, and the batch if it is full.
    fn close_point(&mut self) -> Option<RecordBatch> {
        let ok = std::mem::take(&mut self.ok);
        self.reals.push(self.group_len);
        self.failed.push(self.group_len - ok.len() as u32);
        for (def, builders) in self.numeric.iter().zip(self.stat_cols.iter_mut()) {
            let values: Vec<f64> = ok.iter().filter_map(|o| def.field.real(o)).collect();
            let s = stats(&values);
            for (b, v) in builders
                .iter_mut()
                .zip([s.mean, s.std, s.sem, s.min, s.max])
            {
                b.append_option(v);
            }
        }
        for (def, builder) in &mut self.fractions {
            let ObsField::Bool(get, _) = def.field else {
                unreachable!("a fraction is a flag's")
            };
            let flags: Vec<bool> = ok.iter().filter_map(get).collect();
            builder.append_option(
                (!flags.is_empty())
                    .then(|| flags.iter().filter(|&&f| f).count() as f64 / flags.len() as f64),
            );
        }
        self.ok = ok;
        self.ok.clear();
        self.group_len = 0;
        self.point += 1;
        (self.reals.len() >= self.rows).then(|| self.take_batch())
    }

    /// The rows built so far as a batch.
    fn take_batch(&mut self) -> RecordBatch {
        let start = self.batch_start;
        let end = start + self.reals.len() as u32;
        self.batch_start = end;
        let mut columns: Vec<ArrayRef> = vec![Arc::new(UInt32Array::from_iter_values(start..end))];
        let params: Vec<Params> = self
            .sweep
            .points
            .range(start as usize..end as usize)
            .map(|p| p.params)
            .collect();
        columns.extend(param_arrays(params.iter()));
        columns.push(Arc::new(UInt32Array::from(std::mem::take(&mut self.reals))));
        columns.push(Arc::new(UInt32Array::from(std::mem::take(
            &mut self.failed,
        ))));
        for builders in self.stat_cols.iter_mut() {
            for b in builders.iter_mut() {
                columns.push(Arc::new(b.finish()));
            }
        }
        for (_, builder) in &mut self.fractions {
            columns.push(Arc::new(builder.finish()));
        }
        RecordBatch::try_new(summary_schema(), columns).expect("columns match the schema")
    }

    /// Closes every remaining point (those without records get zero realizations) and returns
    /// the batches still to write (at least one, possibly empty).
    pub fn finish(mut self) -> Vec<RecordBatch> {
        let n_points = self.sweep.points.len() as u32;
        let mut out = Vec::new();
        while self.point < n_points {
            out.extend(self.close_point());
        }
        if !self.reals.is_empty() || out.is_empty() {
            out.push(self.take_batch());
        }
        out
    }
}
