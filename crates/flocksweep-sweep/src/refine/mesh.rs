//! A refining sweep's levels, decided from finished records, and `mesh.parquet`: every point
//! of the full mesh, computed or filled from the enclosing cell's corners.
//!
//! [`plan`] replays the decisions from level 0: a level is decided only once every job of the
//! levels before it has finished, from their per-point means as `summary.parquet` writes them,
//! so the same records give the same levels on every machine and after any interruption.

use std::sync::Arc;

use arrow::array::{ArrayRef, BooleanArray, Float64Array, UInt8Array, UInt32Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use flocksweep_model::obs_table;

use crate::folder::record::JobRecord;
use crate::folder::store::{f64_column, param_arrays, param_fields};
use crate::folder::summary::{summary_batch, summary_schema};
use crate::refine::{
    Estimate, NOT_COMPUTED, PlaneSchedule, Refine, is_fraction, is_log, student_t_interval,
    wilson_interval,
};
use crate::spec::Sweep;

/// Where a refining sweep stands, given the records found.
#[derive(Debug, Clone)]
pub struct Plan {
    /// One schedule per plane, decided up to [`Plan::level`].
    pub schedules: Vec<PlaneSchedule>,
    /// The level at which each grid point is first computed, or [`NOT_COMPUTED`].
    pub point_level: Vec<u8>,
    /// The level being computed: the first one with jobs not yet finished, or the finest.
    pub level: u8,
    /// The finest level (`[refine] levels`).
    pub levels: u8,
    /// Every job of every level is finished.
    pub complete: bool,
    /// Job indices of [`Plan::level`] not yet finished, in index order.
    pub outstanding: Vec<u64>,
    /// Jobs of [`Plan::level`].
    pub level_jobs: u64,
    /// Jobs of levels 0 to [`Plan::level`].
    pub jobs_so_far: u64,
    /// Jobs of each level decided so far (0 to [`Plan::level`]).
    pub per_level: Vec<u64>,
}

impl Plan {
    /// Whether grid point `point` is computed by some level decided so far.
    pub fn computed(&self, point: u32) -> bool {
        self.point_level[point as usize] != NOT_COMPUTED
    }
}

/// The job count of level 0 of a refining sweep (no results needed).
pub fn level0_jobs(sweep: &Sweep, refine: &Refine) -> u64 {
    let s = refine.schedule();
    s.nodes_at(0).count() as u64 * refine.planes.len() as u64 * sweep.realizations as u64
}

/// Replays the levels of `sweep` on `records` (sorted by point and realization, with the
/// current expansion's point indices, as `finalize::collect_records` returns them).
pub fn plan(sweep: &Sweep, refine: &Refine, records: &[JobRecord]) -> Plan {
    let r = sweep.realizations as u64;
    let mut done: Vec<u64> = records
        .iter()
        .map(|rec| rec.point as u64 * r + rec.realization as u64)
        .collect();
    done.sort_unstable();
    done.dedup();
    let summary = summary_batch(sweep, records);
    let columns: Vec<Vec<Option<Estimate>>> = refine
        .criteria
        .iter()
        .map(|c| estimates(&summary, &c.column, c.confidence))
        .collect();
    let mut schedules: Vec<PlaneSchedule> =
        refine.planes.iter().map(|_| refine.schedule()).collect();
    let mut jobs_so_far = 0;
    let mut per_level = Vec::new();
    loop {
        let level = schedules[0].level();
        let mut outstanding = Vec::new();
        let mut level_jobs = 0;
        for (s, points) in schedules.iter().zip(&refine.planes) {
            for node in s.nodes_at(level) {
                let point = points[node] as u64;
                for job in point * r..(point + 1) * r {
                    level_jobs += 1;
                    if done.binary_search(&job).is_err() {
                        outstanding.push(job);
                    }
                }
            }
        }
        jobs_so_far += level_jobs;
        per_level.push(level_jobs);
        let is_final = schedules[0].is_final();
        if !outstanding.is_empty() || is_final {
            outstanding.sort_unstable();
            let mut point_level = vec![NOT_COMPUTED; sweep.points.len()];
            for (s, points) in schedules.iter().zip(&refine.planes) {
                for (node, &l) in s.node_level.iter().enumerate() {
                    point_level[points[node] as usize] = l;
                }
            }
            return Plan {
                schedules,
                point_level,
                level,
                levels: refine.levels,
                complete: outstanding.is_empty(),
                outstanding,
                level_jobs,
                jobs_so_far,
                per_level,
            };
        }
        for (s, points) in schedules.iter_mut().zip(&refine.planes) {
            let values: Vec<Vec<Option<Estimate>>> = columns
                .iter()
                .map(|col| points.iter().map(|&p| col[p as usize]).collect())
                .collect();
            s.advance(&refine.criteria, &values);
        }
    }
}

/// Each point's estimate of the summary column `column` (`None` where it has no value), with
/// its interval at `confidence`: Wilson's for a fraction (over the successful realizations),
/// Student's t for a mean (over the realizations that define the observable, recovered from
/// `std / sem`); no interval without a confidence.
pub fn estimates(
    summary: &RecordBatch,
    column: &str,
    confidence: Option<f64>,
) -> Vec<Option<Estimate>> {
    let values = f64_column(summary, column).expect("criteria name summary columns");
    let Some(c) = confidence else {
        return values
            .into_iter()
            .map(|v| v.filter(|x| !x.is_nan()).map(Estimate::exact))
            .collect();
    };
    if is_fraction(column) {
        let reals = f64_column(summary, "realizations").expect("summary has realizations");
        let failed = f64_column(summary, "failed").expect("summary has failed");
        return values
            .iter()
            .zip(reals.iter().zip(&failed))
            .map(|(v, (r, f))| {
                let n = (r.unwrap_or(0.0) - f.unwrap_or(0.0)).max(0.0) as u32;
                v.filter(|x| !x.is_nan()).map(|p| wilson_interval(p, n, c))
            })
            .collect();
    }
    let stem = column.strip_suffix("_mean").expect("a mean column");
    let std = f64_column(summary, &format!("{stem}_std")).expect("summary has std");
    let sem = f64_column(summary, &format!("{stem}_sem")).expect("summary has sem");
    values
        .iter()
        .zip(std.iter().zip(&sem))
        .map(|(v, (sd, se))| {
            let mean = v.filter(|x| !x.is_nan())?;
            // sem = std / sqrt(n); both are absent with one realization, and 0 when every
            // realization gave the same value (any n >= 2 then gives a zero-width interval).
            let n = match (sd, se) {
                (Some(sd), Some(se)) if *se > 0.0 => (sd / se).powi(2).round() as u32,
                (Some(_), Some(_)) => 2,
                _ => 1,
            };
            Some(student_t_interval(mean, *se, n, c))
        })
        .collect()
}

/// The jobs a refining sweep's remaining levels will take, extrapolated from the levels
/// decided so far.
#[derive(Debug, Clone, PartialEq)]
pub struct Extrapolation {
    /// The growth per level applied: the last decided level's jobs over the level before's
    /// (2, a boundary line's doubling, while only level 0 is decided).
    pub growth: f64,
    /// The levels after [`Plan::level`] and their extrapolated jobs.
    pub levels: Vec<(u8, u64)>,
    /// The jobs of every level, decided and extrapolated (at most the full mesh's).
    pub total: u64,
}

impl Plan {
    /// Extrapolates the levels not yet decided: each takes `growth` times the jobs of the one
    /// before, and the total is at most `mesh_jobs`.
    pub fn extrapolate(&self, mesh_jobs: u64) -> Extrapolation {
        let n = self.per_level.len();
        let growth = if n >= 2 && self.per_level[n - 2] > 0 {
            self.per_level[n - 1] as f64 / self.per_level[n - 2] as f64
        } else {
            2.0
        };
        let mut last = *self.per_level.last().expect("level 0") as f64;
        let mut total = self.jobs_so_far;
        let mut levels = Vec::new();
        for l in self.level + 1..=self.levels {
            last *= growth;
            let jobs = (last.round() as u64).min(mesh_jobs.saturating_sub(total));
            total += jobs;
            levels.push((l, jobs));
        }
        Extrapolation {
            growth,
            levels,
            total,
        }
    }

    /// Jobs of the levels after [`Plan::level`], extrapolated ([`Plan::extrapolate`]); 0 once
    /// complete.
    pub fn later_jobs(&self, mesh_jobs: u64) -> u64 {
        if self.complete {
            return 0;
        }
        self.extrapolate(mesh_jobs)
            .total
            .saturating_sub(self.jobs_so_far)
    }
}

/// The records of the computed points only.
pub fn computed_records(plan: &Plan, records: &[JobRecord]) -> Vec<JobRecord> {
    records
        .iter()
        .filter(|r| plan.computed(r.point))
        .cloned()
        .collect()
}

/// The schema of a refining sweep's `summary.parquet`: the usual columns, then `level`.
pub fn refined_summary_schema() -> Arc<Schema> {
    let mut fields: Vec<Field> = summary_schema()
        .fields()
        .iter()
        .map(|f| f.as_ref().clone())
        .collect();
    fields.push(Field::new("level", DataType::UInt8, false));
    Arc::new(Schema::new(fields))
}

/// `summary` (one row per grid point) cut to the computed points, with their `level`.
pub fn refined_summary(plan: &Plan, summary: &RecordBatch) -> RecordBatch {
    let keep = BooleanArray::from(
        plan.point_level
            .iter()
            .map(|&l| l != NOT_COMPUTED)
            .collect::<Vec<_>>(),
    );
    let cut = arrow::compute::filter_record_batch(summary, &keep).expect("same length");
    let levels: Vec<u8> = plan
        .point_level
        .iter()
        .copied()
        .filter(|&l| l != NOT_COMPUTED)
        .collect();
    let mut columns = cut.columns().to_vec();
    columns.push(Arc::new(UInt8Array::from(levels)));
    RecordBatch::try_new(refined_summary_schema(), columns).expect("columns match the schema")
}

/// The value columns of `mesh.parquet`: `<obs>_mean` of every numeric observable, then the
/// fractions.
pub fn mesh_value_columns() -> Vec<String> {
    obs_table::with_stats()
        .map(|o| format!("{}_mean", o.name))
        .chain(obs_table::fractions().map(|(_, f)| f.column.to_string()))
        .collect()
}

/// The schema of `mesh.parquet`: each value column is followed by the ends of its interval,
/// `<column>_lo` and `<column>_hi`.
pub fn mesh_schema() -> Arc<Schema> {
    let mut fields = vec![
        Field::new("point", DataType::UInt32, false),
        Field::new("plane", DataType::UInt32, false),
    ];
    fields.extend(param_fields());
    fields.push(Field::new("computed", DataType::Boolean, false));
    fields.push(Field::new("level", DataType::UInt8, true));
    for name in mesh_value_columns() {
        for column in [name.clone(), format!("{name}_lo"), format!("{name}_hi")] {
            fields.push(Field::new(column, DataType::Float64, true));
        }
    }
    Arc::new(Schema::new(fields))
}

/// `mesh.parquet` of a refining sweep as far as level `upto` (the last level whose jobs are
/// all finished; `plan.levels` once the sweep is complete): every grid point, with `computed`,
/// its `level` (null where not computed) and each value column: the point's own where
/// computed, otherwise interpolated from the corners of the deepest cell that holds it
/// (bilinear; in log space for θ_err). The interval of a computed point is its own at
/// [`Refine::mesh_confidence`] (Wilson for a fraction, Student t for a mean); a filled point's
/// is its corners' ends filled the same way (the uncertainty the fill carries from them, not
/// the fill's own error, which the criteria bound). `summary` has one row per grid point.
pub fn mesh_batch(
    sweep: &Sweep,
    refine: &Refine,
    plan: &Plan,
    summary: &RecordBatch,
    upto: u8,
) -> RecordBatch {
    let n = sweep.points.len();
    let mut plane_of = vec![0u32; n];
    for (p, points) in refine.planes.iter().enumerate() {
        for &point in points {
            plane_of[point as usize] = p as u32;
        }
    }
    let schedules: Vec<PlaneSchedule> = plan.schedules.iter().map(|s| s.upto(upto)).collect();
    let level = |l: u8| (l != NOT_COMPUTED && l <= upto).then_some(l);
    let mut columns: Vec<ArrayRef> = vec![
        Arc::new(UInt32Array::from_iter_values(0..n as u32)),
        Arc::new(UInt32Array::from(plane_of)),
    ];
    let params: Vec<_> = sweep.points.iter().map(|p| p.params).collect();
    columns.extend(param_arrays(params.iter()));
    columns.push(Arc::new(BooleanArray::from(
        plan.point_level
            .iter()
            .map(|&l| level(l).is_some())
            .collect::<Vec<_>>(),
    )));
    columns.push(Arc::new(UInt8Array::from(
        plan.point_level
            .iter()
            .map(|&l| level(l))
            .collect::<Vec<_>>(),
    )));
    let confidence = refine.mesh_confidence();
    for name in mesh_value_columns() {
        let log = name.strip_suffix("_mean").is_some_and(is_log);
        let est = estimates(summary, &name, Some(confidence));
        let parts: [fn(&Estimate) -> f64; 3] = [|e| e.value, |e| e.lo, |e| e.hi];
        for part in parts {
            let mut out: Vec<Option<f64>> = vec![None; n];
            for (s, points) in schedules.iter().zip(&refine.planes) {
                let node_values: Vec<Option<f64>> = points
                    .iter()
                    .map(|&p| est[p as usize].as_ref().map(part).filter(|x| x.is_finite()))
                    .collect();
                for (node, v) in s.fill(&node_values, log).into_iter().enumerate() {
                    out[points[node] as usize] = v.filter(|x| x.is_finite());
                }
            }
            columns.push(Arc::new(Float64Array::from(out)));
        }
    }
    RecordBatch::try_new(mesh_schema(), columns).expect("columns match the schema")
}
