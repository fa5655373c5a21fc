//! What every front end does the same way: the `flocksweep` binary and the Python package
//! (`crates/flocksweep-py`) both call these, so that a folder or record made by one is the
//! one the other would make.

use std::path::PathBuf;

use flocksweep_model::obs_table::{Absent, ObsField};
use flocksweep_model::params::{PARAMS, ParamValue};
use flocksweep_model::{Kernel, ModelKind, OBSERVABLES, Observables, Params, RunError, obs};
use serde_json::{Map, Value, json};

use crate::spec::Sweep;

/// Seconds between checkpoints while jobs finish (`flocksweep sweep --checkpoint-every`).
pub const CHECKPOINT_EVERY_S: f64 = 30.0;

/// Seconds to the first checkpoint of a run's jobs (of each level), when sooner than the
/// regular interval: a live page or `status` shows a diagram within seconds of the start.
pub const FIRST_CHECKPOINT_S: f64 = 3.0;

/// Finished jobs that force a checkpoint (`flocksweep sweep --batch-size`).
pub const BATCH_SIZE: usize = 4096;

/// The default output folder of a sweep: `results/<name>/`, relative to the working folder.
pub fn default_out(sweep: &Sweep) -> PathBuf {
    PathBuf::from("results").join(&sweep.name)
}

/// The worker threads when none are asked for: `$SLURM_CPUS_PER_TASK` when it holds a
/// positive count, otherwise every core.
pub fn default_threads() -> usize {
    if let Ok(v) = std::env::var("SLURM_CPUS_PER_TASK")
        && let Ok(t) = v.trim().parse::<usize>()
        && t > 0
    {
        return t;
    }
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Every parameter, named as in specs and Parquet columns.
pub fn params_json(p: &Params) -> Map<String, Value> {
    PARAMS
        .iter()
        .map(|def| {
            let value = match def.get(p) {
                ParamValue::Model(m) => json!(m.name()),
                ParamValue::Choice(name) => json!(name),
                ParamValue::Count(n) => json!(n),
                ParamValue::Real(x) => json!(x),
            };
            (def.name.to_string(), value)
        })
        .collect()
}

/// Adds the observables of a run of `model` under the names used by `observables.json` and
/// `runs.parquet`; one the model does not have is null or left out, as its row says.
pub fn observables_json(o: &Observables, model: ModelKind, m: &mut Map<String, Value>) {
    // The same table names the Parquet columns, so the two outputs cannot drift apart.
    for def in OBSERVABLES {
        let value = match def.field {
            ObsField::F64(get, _) => json!(get(o)),
            ObsField::U32(get, _) => json!(get(o)),
            ObsField::U64(get, _) => json!(get(o)),
            ObsField::Bool(get, _) => json!(get(o)),
        };
        if def.models.contains(model) || def.absent == Absent::Null {
            m.insert(def.name.into(), value);
        }
    }
}

/// The record of one run (`flocksweep run`'s `observables.json`, the package's
/// `Run.observables`): every parameter, the seed and realization, wall time and kernel, then
/// the observables and `status = "ok"`, or the step count and `status = "failed: …"`.
pub fn run_record(
    params: &Params,
    seed: u64,
    realization: u64,
    wall_s: f64,
    kernel: Kernel,
    result: &Result<Observables, RunError>,
) -> Map<String, Value> {
    let mut m = params_json(params);
    m.insert("seed".into(), json!(seed));
    m.insert("realization".into(), json!(realization));
    m.insert("wall_s".into(), json!(wall_s));
    m.insert("kernel".into(), json!(kernel.name()));
    match result {
        Ok(obs) => {
            observables_json(obs, params.model, &mut m);
            m.insert("status".into(), json!("ok"));
        }
        Err(e) => {
            m.insert(obs::STEPS.name().into(), json!(params.steps()));
            m.insert("status".into(), json!(format!("failed: {e}")));
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use flocksweep_model::{RunOptions, Seeds, run};

    #[test]
    fn a_run_record_names_every_parameter_and_observable_column() {
        let p = Params {
            n_agents: 10,
            t_end: 1.0,
            ..Params::paper_defaults()
        };
        let result = run(
            &p,
            &Seeds::common(1, 0),
            RunOptions::new(Kernel::Portable),
            &mut |_| {},
        );
        let m = run_record(&p, 1, 0, 0.5, Kernel::Portable, &result);
        for def in &PARAMS {
            assert!(m.contains_key(def.name), "{}", def.name);
        }
        for name in OBSERVABLES.iter().map(|d| d.name) {
            // The disc observables are absent for the flocking model.
            let expected = ![obs::RADIUS.name(), obs::MEAN_NN_DISTANCE.name()].contains(&name);
            assert_eq!(m.contains_key(name), expected, "{name}");
        }
        assert_eq!(m["status"], json!("ok"));
        assert_eq!(m["n"], json!(10));
        assert_eq!(
            m[obs::POLARIZATION.name()],
            json!(result.unwrap().polarization)
        );
    }
}
