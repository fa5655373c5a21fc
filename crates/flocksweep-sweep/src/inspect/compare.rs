//! A replay's record beside the folder's row of the same job: every column the two share
//! (the seed, the status and each observable of the model), value for value, so that a user
//! sees at once whether the replay is the job the sweep ran.
//!
//! Both sides go through the same writer ([`observables_json`]), so a value that reads back
//! equal is the same bits: the comparison is exact, `wall_s` and the kernel's name aside.

use std::path::{Path, PathBuf};

use serde_json::{Map, Value, json};

use crate::exec::frontend::observables_json;
use crate::folder::RUNS_FILE;
use crate::folder::checkpoint::read_part;
use crate::folder::finalize::PROVENANCE_KEY;
use crate::folder::record::JobRecord;
use crate::folder::store::{StoreError, records_from_batch};
use crate::inspect::replay::{Recorded, Replay, ReplayError, row_in_runs};

/// One column whose value differs.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// The column, as `runs.parquet` names it.
    pub column: String,
    /// The replay's value.
    pub replayed: Value,
    /// The folder's value.
    pub recorded: Value,
}

/// The replay's record against the folder's row.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The file the row was read from: `runs.parquet` or a checkpoint part.
    pub file: PathBuf,
    /// Columns compared.
    pub columns: usize,
    /// Those that differ, in the row's order.
    pub differences: Vec<Difference>,
    /// The kernel that `runs.parquet`'s provenance names, where it differs from the replay's
    /// (a kernel family gives its own bits: docs/MODEL.md §8).
    pub other_kernel: Option<String>,
}

impl Comparison {
    /// Whether every compared column is equal.
    pub fn matches(&self) -> bool {
        self.differences.is_empty()
    }

    /// One line for a front end: "matches runs.parquet (22 columns)", or what differs.
    pub fn describe(&self) -> String {
        let file = self
            .file
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        if self.matches() {
            return format!(
                "the replay matches {file}: {} columns equal, bit for bit",
                self.columns
            );
        }
        let each: Vec<String> = self
            .differences
            .iter()
            .map(|d| format!("{} = {} (in {file}: {})", d.column, d.replayed, d.recorded))
            .collect();
        let kernel = self.other_kernel.as_ref().map_or_else(String::new, |k| {
            format!("; the sweep ran kernel {k}: replay with --kernel {k} for its bits")
        });
        format!(
            "the replay differs from {file} in {} of {} columns: {}{kernel}",
            self.differences.len(),
            self.columns,
            each.join(", ")
        )
    }
}

/// Compares `record` (what [`replay_into`](crate::inspect::replay::replay_into) or
/// [`replay_with`](crate::inspect::replay::replay_with) returned) with the folder's row of
/// the job; `None` where the folder holds none (see [`Replay::note`]).
pub fn compare(
    replay: &Replay,
    record: &Map<String, Value>,
) -> Result<Option<Comparison>, ReplayError> {
    let Recorded::Row { file, .. } = &replay.recorded else {
        return Ok(None);
    };
    let Some((row, kernel)) = read_row(file, replay)? else {
        return Ok(None);
    };
    let mut expected = Map::new();
    expected.insert("seed".into(), json!(row.seed));
    if let Some(o) = &row.observables {
        observables_json(o, replay.params.model, &mut expected);
    }
    expected.insert("status".into(), json!(row.status));
    let differences = expected
        .iter()
        .filter(|(column, value)| record.get(column.as_str()) != Some(value))
        .map(|(column, value)| Difference {
            column: column.clone(),
            replayed: record.get(column.as_str()).cloned().unwrap_or(Value::Null),
            recorded: value.clone(),
        })
        .collect();
    let replayed_kernel = record.get("kernel").and_then(Value::as_str);
    Ok(Some(Comparison {
        file: file.clone(),
        columns: expected.len(),
        differences,
        other_kernel: kernel.filter(|k| Some(k.as_str()) != replayed_kernel),
    }))
}

/// The job's row in `file` (`runs.parquet` or a checkpoint part) and the kernel its
/// provenance names.
fn read_row(
    file: &Path,
    replay: &Replay,
) -> Result<Option<(JobRecord, Option<String>)>, StoreError> {
    let key = replay.job.key;
    if file.file_name().is_none_or(|n| n != RUNS_FILE) {
        let row = read_part(file)?.into_iter().find(|r| r.key == key);
        return Ok(row.map(|r| (r, None)));
    }
    let Some((batch, meta)) = row_in_runs(file, &key, None)? else {
        return Ok(None);
    };
    let kernel = meta
        .into_iter()
        .find(|(k, _)| k == PROVENANCE_KEY)
        .and_then(|(_, v)| serde_json::from_str::<Value>(&v).ok())
        .and_then(|p| p.get("kernel").and_then(Value::as_str).map(str::to_string));
    let row = records_from_batch(&batch, file)?.into_iter().next();
    Ok(row.map(|r| (r, kernel)))
}
