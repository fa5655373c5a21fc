//! A finished job as stored, and the table of observable columns shared by every writer.

use flocksweep_model::Observables;

use crate::job::JobKey;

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
