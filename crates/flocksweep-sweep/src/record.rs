//! A finished job as stored, and the table of observable columns shared by every writer.

use flocksweep_model::Observables;

use crate::key::JobKey;

/// Status of a job that ran to the end.
pub const STATUS_OK: &str = "ok";

/// One finished job: what `runs.parquet` holds besides the point's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRecord {
    /// Stable job key.
    pub key: JobKey,
    /// Grid point index (in the current expansion).
    pub point: u32,
    /// Realization index.
    pub realization: u32,
    /// Model seed.
    pub seed: u64,
    /// `"ok"` or the reason of the failure.
    pub status: String,
    /// Wall-clock seconds of the job.
    pub wall_s: f64,
    /// The observables, for jobs that succeeded.
    pub observables: Option<Observables>,
}

impl JobRecord {
    /// Whether the job ran to the end.
    pub fn is_ok(&self) -> bool {
        self.status == STATUS_OK
    }
}

/// How an observable column is read from and written to [`Observables`].
#[derive(Clone, Copy)]
pub enum ObsColumn {
    /// A float column.
    F64(
        fn(&Observables) -> Option<f64>,
        fn(&mut Observables, Option<f64>),
    ),
    /// An unsigned 32-bit count.
    U32(fn(&Observables) -> u32, fn(&mut Observables, u32)),
    /// An unsigned 64-bit count.
    U64(fn(&Observables) -> u64, fn(&mut Observables, u64)),
    /// A flag.
    Bool(
        fn(&Observables) -> Option<bool>,
        fn(&mut Observables, Option<bool>),
    ),
}

/// Every observable column of `runs.parquet`, in order, named as in `observables.json`.
pub const OBSERVABLE_COLUMNS: &[(&str, ObsColumn)] = &[
    ("steps", ObsColumn::U64(|o| o.steps, |o, v| o.steps = v)),
    (
        "lambda2_g0",
        ObsColumn::F64(
            |o| Some(o.lambda2_g0),
            |o, v| o.lambda2_g0 = v.unwrap_or(f64::NAN),
        ),
    ),
    (
        "clusters_g0",
        ObsColumn::U32(|o| o.clusters_g0, |o, v| o.clusters_g0 = v),
    ),
    (
        "clusters",
        ObsColumn::U32(|o| o.clusters, |o, v| o.clusters = v),
    ),
    (
        "theta_err",
        ObsColumn::F64(|o| o.theta_err, |o, v| o.theta_err = v),
    ),
    (
        "theta_err_raw",
        ObsColumn::F64(|o| o.theta_err_raw, |o, v| o.theta_err_raw = v),
    ),
    (
        "synchronized",
        ObsColumn::Bool(|o| o.synchronized, |o, v| o.synchronized = v),
    ),
    (
        "clusters_stable",
        ObsColumn::Bool(
            |o| Some(o.clusters_stable),
            |o, v| o.clusters_stable = v.unwrap_or(false),
        ),
    ),
    (
        "spread",
        ObsColumn::F64(|o| Some(o.spread), |o, v| o.spread = v.unwrap_or(f64::NAN)),
    ),
    (
        "polarization",
        ObsColumn::F64(|o| o.polarization, |o, v| o.polarization = v),
    ),
    (
        "largest_cluster",
        ObsColumn::U32(|o| o.largest_cluster, |o, v| o.largest_cluster = v),
    ),
    (
        "min_distance",
        ObsColumn::F64(|o| o.min_distance, |o, v| o.min_distance = v),
    ),
    ("radius", ObsColumn::F64(|o| o.radius, |o, v| o.radius = v)),
    (
        "mean_nn_distance",
        ObsColumn::F64(|o| o.mean_nn_distance, |o, v| o.mean_nn_distance = v),
    ),
];

/// Observables with every field zero or absent, to be filled from columns.
pub fn blank_observables() -> Observables {
    Observables {
        steps: 0,
        samples: 0,
        lambda2_g0: 0.0,
        clusters_g0: 0,
        clusters: 0,
        theta_err: None,
        theta_err_raw: None,
        synchronized: None,
        clusters_stable: false,
        spread: 0.0,
        polarization: None,
        largest_cluster: 0,
        min_distance: None,
        radius: None,
        mean_nn_distance: None,
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use arrow::array::Array;
    use flocksweep_model::{Kernel, Neighbours};

    use super::*;
    use crate::runner::run_job;
    use crate::store::{records_from_batch, runs_batch, runs_schema};
    use crate::testutil::{record, tiny_sweep};

    fn round_trip(records: &[JobRecord]) -> Vec<JobRecord> {
        let batch = runs_batch(&tiny_sweep(), records);
        assert_eq!(batch.schema(), runs_schema());
        records_from_batch(&batch, Path::new("test")).unwrap()
    }

    #[test]
    fn every_observable_column_reads_back_what_it_wrote() {
        let mut seen = std::collections::HashSet::new();
        for (name, col) in OBSERVABLE_COLUMNS {
            assert!(seen.insert(*name), "{name} twice");
            let mut o = blank_observables();
            match *col {
                ObsColumn::F64(get, set) => {
                    set(&mut o, Some(1.25));
                    assert_eq!(get(&o), Some(1.25), "{name}");
                }
                ObsColumn::U32(get, set) => {
                    set(&mut o, 7);
                    assert_eq!(get(&o), 7, "{name}");
                }
                ObsColumn::U64(get, set) => {
                    set(&mut o, 1 << 40);
                    assert_eq!(get(&o), 1 << 40, "{name}");
                }
                ObsColumn::Bool(get, set) => {
                    set(&mut o, Some(true));
                    assert_eq!(get(&o), Some(true), "{name}");
                }
            }
            assert_ne!(o, blank_observables(), "{name} sets nothing");
        }
        // Every field but `samples` (a count of the window, not a result) has a column.
        assert_eq!(OBSERVABLE_COLUMNS.len(), 14);
    }

    #[test]
    fn records_survive_the_arrow_round_trip_with_their_nulls() {
        let sweep = tiny_sweep();
        let records: Vec<JobRecord> = (0..6).map(|i| record(&sweep, i, i != 3)).collect();
        assert!(records[1].observables.as_ref().unwrap().theta_err.is_none());
        assert!(records[0].observables.as_ref().unwrap().radius.is_none());
        assert_eq!(round_trip(&records), records);

        let batch = runs_batch(&sweep, &records);
        let column = |name: &str| batch.column_by_name(name).unwrap().clone();
        // Job 3 failed: each of its observables is null, whatever its type.
        for (name, _) in OBSERVABLE_COLUMNS {
            assert!(column(name).is_null(3), "{name}");
        }
        // Absent values of the jobs that succeeded are null too; present ones are not.
        assert!(column("theta_err").is_null(1) && column("theta_err").is_valid(0));
        assert!(column("radius").is_null(0) && column("radius").is_valid(1));
        assert!(column("synchronized").is_null(5) && column("synchronized").is_valid(4));
        assert_eq!(column("steps").null_count(), 1);
        assert_eq!(
            column("theta_err").null_count(),
            3,
            "jobs 1 and 5 (absent), 3 (failed)"
        );
    }

    #[test]
    fn a_real_job_survives_the_round_trip() {
        let sweep = tiny_sweep();
        let job = sweep.job(4);
        let mut rec = run_job(&sweep, &job, (Kernel::Portable, Neighbours::Auto), None);
        assert!(rec.is_ok(), "{}", rec.status);
        let obs = rec.observables.as_mut().unwrap();
        assert_eq!(obs.steps, 50, "t_end = 0.5 at dt = 0.01");
        assert!(obs.samples > 0);
        // Not stored: the count of averaging samples follows from the parameters.
        obs.samples = 0;
        assert_eq!(round_trip(std::slice::from_ref(&rec)), vec![rec]);
    }

    #[test]
    fn the_status_says_whether_a_job_succeeded() {
        let sweep = tiny_sweep();
        assert!(record(&sweep, 0, true).is_ok());
        let failed = record(&sweep, 0, false);
        assert!(!failed.is_ok());
        let back = round_trip(std::slice::from_ref(&failed));
        assert_eq!(back[0].observables, None);
        assert_eq!(back[0].status, failed.status);
    }
}
