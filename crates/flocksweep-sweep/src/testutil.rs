//! Tiny sweeps, made-up records and checkpoint parts for the unit tests.

use std::path::Path;

use flocksweep_model::obs_table::{FIRST_RELEASE, ObsField};
use flocksweep_model::{OBSERVABLES, Observables};

use crate::folder::checkpoint::{FaultInjection, PartWriter};
use crate::folder::record::{JobRecord, STATUS_OK};
use crate::spec::Sweep;
use crate::spec::shard::Shard;

/// Two points of three realizations of N = 6 agents: six jobs.
pub(crate) const TINY: &str = r#"
version = 1
name = "tiny"
seed = 7
realizations = 3
[model]
n = 6
t_end = 0.5
[grid]
r = [1.0, 2.0]
"#;

pub(crate) fn tiny_sweep() -> Sweep {
    Sweep::from_str(TINY, "tiny.toml").unwrap()
}

/// The record of job `index`, with observables that differ from job to job and from field to
/// field (so that a column read into the wrong field shows), absent ones on odd jobs; failed
/// jobs have none. `samples` is 0 because `runs.parquet` does not store it. Observables added
/// after the first release get values from their rows, so that a new row is checked too.
pub(crate) fn record(sweep: &Sweep, index: u64, ok: bool) -> JobRecord {
    let job = sweep.job(index);
    let x = index as f64;
    let some = index.is_multiple_of(2);
    // Every field of the first release is written out; the update gives a field added later
    // its blank value (clippy finds it needless while there is none).
    #[allow(clippy::needless_update)]
    let observables = ok.then(|| Observables {
        steps: 50 + index,
        samples: 0,
        lambda2_g0: 0.25 + x,
        clusters_g0: 1 + index as u32,
        clusters: 2 + index as u32,
        theta_err: some.then_some(0.125 * x),
        theta_err_raw: some.then_some(0.375 * x),
        synchronized: some.then_some(index.is_multiple_of(4)),
        clusters_stable: index.is_multiple_of(3),
        spread: 1.5 + x,
        polarization: some.then_some(0.0625 * x),
        largest_cluster: 3 + index as u32,
        min_distance: some.then_some(0.01 + x),
        radius: (!some).then_some(2.5 + x),
        mean_nn_distance: (!some).then_some(0.75 + x),
        ..Observables::blank()
    });
    let observables = observables.map(|mut o| {
        for (c, def) in OBSERVABLES.iter().enumerate().skip(FIRST_RELEASE) {
            match def.field {
                ObsField::F64(_, set) => set(&mut o, some.then_some(x + c as f64 / 16.0)),
                ObsField::Bool(_, set) => {
                    set(&mut o, some.then_some((index + c as u64).is_multiple_of(3)))
                }
                ObsField::U32(..) | ObsField::U64(..) => unreachable!("a later row is an Option"),
            }
        }
        o
    });
    JobRecord {
        key: job.key,
        point: job.point,
        realization: job.realization,
        seed: job.seed,
        status: if ok {
            STATUS_OK.to_string()
        } else {
            format!("failed: job {index}")
        },
        wall_s: 0.001 * (index + 1) as f64,
        observables,
    }
}

/// Writes `records` as one checkpoint part of `shard` into `dir/parts/`.
pub(crate) fn write_part(sweep: &Sweep, dir: &Path, shard: Shard, records: Vec<JobRecord>) {
    let mut writer = PartWriter::new(sweep, dir, &shard, FaultInjection::NONE).unwrap();
    for r in records {
        writer.push(r);
    }
    writer.flush().unwrap();
}
