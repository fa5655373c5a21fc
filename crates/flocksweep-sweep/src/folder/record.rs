//! A finished job as stored. Its observable columns are the rows of
//! [`flocksweep_model::OBSERVABLES`].

use flocksweep_model::Observables;

use crate::spec::key::JobKey;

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

#[cfg(test)]
mod tests {
    use std::path::Path;

    use arrow::array::Array;
    use flocksweep_model::{Kernel, Neighbours, obs};

    use super::*;
    use crate::exec::runner::run_job;
    use crate::folder::store::{records_from_batch, runs_batch, runs_schema};
    use crate::testutil::{record, tiny_sweep};

    fn round_trip(records: &[JobRecord]) -> Vec<JobRecord> {
        let batch = runs_batch(&tiny_sweep(), records);
        assert_eq!(batch.schema(), runs_schema());
        records_from_batch(&batch, Path::new("test")).unwrap()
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
        for def in flocksweep_model::OBSERVABLES {
            assert!(column(def.name).is_null(3), "{}", def.name);
        }
        // Absent values of the jobs that succeeded are null too; present ones are not.
        let (theta_err, radius) = (obs::THETA_ERR.name(), obs::RADIUS.name());
        assert!(column(theta_err).is_null(1) && column(theta_err).is_valid(0));
        assert!(column(radius).is_null(0) && column(radius).is_valid(1));
        let synchronized = obs::SYNCHRONIZED.name();
        assert!(column(synchronized).is_null(5) && column(synchronized).is_valid(4));
        assert_eq!(column(obs::STEPS.name()).null_count(), 1);
        assert_eq!(
            column(theta_err).null_count(),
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

    /// The guide's column table of `runs.parquet` (docs/guide/output.md, between its
    /// `generated: observable-columns` markers) is written by hand: it must name every column
    /// of the schema, observables from the table included, with its type, and nothing else;
    /// the summary paragraph after it names every fraction.
    #[test]
    fn the_guide_column_table_agrees_with_the_schema() {
        use arrow::datatypes::DataType;
        use flocksweep_model::obs_table::fractions;
        let page = include_str!("../../../../docs/guide/output.md");
        let start = page
            .find("<!-- generated: observable-columns -->")
            .expect("the column table's marker");
        let table = &page[start..];
        let table = &table[..table.find("<!-- end generated -->").expect("its end")];
        let mut types = std::collections::BTreeMap::new();
        for row in table.lines().filter(|l| l.starts_with("| `")) {
            let cells: Vec<&str> = row.split('|').map(str::trim).collect();
            for name in cells[1].split(", ") {
                let old = types.insert(name.trim_matches('`').to_string(), cells[2].to_string());
                assert!(old.is_none(), "{name} twice in the guide's table");
            }
        }
        let schema = runs_schema();
        let want: std::collections::BTreeMap<String, String> = schema
            .fields()
            .iter()
            .map(|f| {
                let ty = match f.data_type() {
                    DataType::Utf8 => "utf8",
                    DataType::UInt32 => "u32",
                    DataType::UInt64 => "u64",
                    DataType::Float64 => "f64",
                    DataType::Boolean => "bool",
                    other => panic!("{}: no name for {other:?}", f.name()),
                };
                (f.name().clone(), ty.to_string())
            })
            .collect();
        assert_eq!(types, want, "docs/guide/output.md's column table");
        for def in flocksweep_model::OBSERVABLES {
            assert!(want.contains_key(def.name), "{} has a column", def.name);
        }
        let summary = &page[page
            .find("`summary.parquet`, one row per grid point")
            .expect("the summary paragraph")..];
        let summary = &summary[..summary.find("\n\n").unwrap()];
        for (_, f) in fractions() {
            assert!(
                summary.contains(&format!("`{}`", f.column)),
                "the guide's summary paragraph names {}",
                f.column
            );
        }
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
