//! Reading a user-supplied initial condition (`flocksweep run --init FILE`).

use std::path::Path;

use flocksweep_model::{State, StateError};
use thiserror::Error;

use crate::folder::store::{f64_column, read_parquet};

/// An initial-condition file that cannot be used.
#[derive(Debug, Error)]
#[error("{file}: {message}")]
pub struct InitError {
    /// The file.
    pub file: String,
    /// What is wrong with it.
    pub message: String,
}

/// Reads columns x, y and theta from a CSV file (with a header row) or, if the name ends in
/// `.parquet` or `.pq`, a Parquet file. `theta` may be absent when `require_theta` is false
/// (the aggregation model); it is then 0.
pub fn read_initial_state(path: &Path, require_theta: bool) -> Result<State, InitError> {
    let file = path.display().to_string();
    let err = |message: String| InitError {
        file: file.clone(),
        message,
    };
    let is_parquet = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("parquet") || e.eq_ignore_ascii_case("pq"));
    let mut cols: [Option<Vec<f64>>; 3] = [None, None, None];
    const NAMES: [&str; 3] = ["x", "y", "theta"];
    // The file line of each CSV row (its header is line 1), so that messages name the line a
    // user's editor shows; Parquet rows are named by their index, counted from 0.
    let mut lines: Vec<u64> = Vec::new();
    if is_parquet {
        let (batches, _) =
            read_parquet(path).map_err(|e| err(format!("cannot read Parquet: {e}")))?;
        let schema = batches.first().map(|b| b.schema());
        for (slot, name) in cols.iter_mut().zip(NAMES) {
            if schema
                .as_ref()
                .is_some_and(|s| s.field_with_name(name).is_ok())
            {
                let mut values = Vec::new();
                for b in &batches {
                    let col = f64_column(b, name)
                        .ok_or_else(|| err(format!("column {name} is not numeric")))?;
                    for (row, v) in col.into_iter().enumerate() {
                        values.push(v.ok_or_else(|| {
                            err(format!("column {name}, row {} is null", values.len() + row))
                        })?);
                    }
                }
                *slot = Some(values);
            }
        }
        if schema.is_none() {
            return Err(err("the file holds no rows".into()));
        }
    } else {
        (cols, lines) = read_csv(path, &err)?;
    }
    let [x, y, theta] = cols;
    let x = x.ok_or_else(|| err("missing column x (need columns x, y, theta)".into()))?;
    let y = y.ok_or_else(|| err("missing column y (need columns x, y, theta)".into()))?;
    let theta = match theta {
        Some(t) => t,
        None if !require_theta => vec![0.0; x.len()],
        None => return Err(err("missing column theta (need columns x, y, theta)".into())),
    };
    let place = |row: usize| match lines.get(row) {
        Some(line) => format!("line {line}"),
        None => format!("row {row} (counted from 0)"),
    };
    State::from_columns(x, y, theta).map_err(|e| {
        err(match e {
            StateError::NonFinite { column, row, value } => format!(
                "column {column}, {} (agent {row}) is {value}: every value must be finite",
                place(row)
            ),
            StateError::Coincident {
                first,
                second,
                x,
                y,
            } => format!(
                "agents {first} and {second} ({} and {}) are at the same point ({x}, {y}): \
                 d/|d| is undefined; move one of them",
                place(first),
                place(second)
            ),
            other => other.to_string(),
        })
    })
}

/// The x, y and theta columns of a file, each `None` where the file has no such column.
type Columns = [Option<Vec<f64>>; 3];

/// The x, y and theta columns of a CSV file (each `None` when absent) and the file line of
/// each row.
fn read_csv(
    path: &Path,
    err: &dyn Fn(String) -> InitError,
) -> Result<(Columns, Vec<u64>), InitError> {
    const NAMES: [&str; 3] = ["x", "y", "theta"];
    let mut cols: Columns = [None, None, None];
    let mut lines: Vec<u64> = Vec::new();
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| err(format!("cannot read CSV: {e}")))?;
    let headers = reader
        .headers()
        .map_err(|e| err(format!("cannot read the CSV header: {e}")))?
        .clone();
    let index: Vec<Option<usize>> = NAMES
        .iter()
        .map(|n| headers.iter().position(|h| h == *n))
        .collect();
    for (slot, i) in cols.iter_mut().zip(&index) {
        if i.is_some() {
            *slot = Some(Vec::new());
        }
    }
    // The reader's own line count skips blank lines; the line an editor shows is one plus
    // the newlines before the record's first byte.
    let text = std::fs::read(path).unwrap_or_default();
    let line_of = |byte: u64| {
        // A record's position is where the reader began it, before any blank lines.
        let mut end = (byte as usize).min(text.len());
        while end < text.len() && (text[end] == b'\n' || text[end] == b'\r') {
            end += 1;
        }
        1 + text[..end].iter().filter(|&&b| b == b'\n').count() as u64
    };
    for record in reader.records() {
        let record = record.map_err(|e| err(format!("{e}")))?;
        let line = record
            .position()
            .map_or(lines.len() as u64 + 2, |p| line_of(p.byte()));
        lines.push(line);
        for ((slot, i), name) in cols.iter_mut().zip(&index).zip(NAMES) {
            if let (Some(values), Some(i)) = (slot.as_mut(), i) {
                let text = record.get(*i).unwrap_or("");
                let v: f64 = text.parse().map_err(|_| {
                    err(format!(
                        "column {name}, line {line}: {text:?} is not a number"
                    ))
                })?;
                values.push(v);
            }
        }
    }
    Ok((cols, lines))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str, theta: bool) -> Result<State, InitError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("init.csv");
        std::fs::write(&path, text).unwrap();
        read_initial_state(&path, theta)
    }

    #[test]
    fn reads_csv_and_refuses_bad_rows() {
        let s = read("x,y,theta\n0,0,1\n1, 2 ,3\n", true).unwrap();
        assert_eq!(s.y(), &[0.0, 2.0]);
        assert_eq!(read("x,y\n0,0\n1,2\n", false).unwrap().theta(), &[0.0, 0.0]);
        for (text, needle) in [
            ("x,y\n0,0\n1,2\n", "missing column theta"),
            ("x,y,theta\n0,0,1\n", "at least 2"),
            ("x,y,theta\n0,0,1\n0,0,2\n", "same point"),
            (
                "x,y,theta\n0,NaN,1\n1,1,1\n",
                "column y, line 2 (agent 0) is NaN",
            ),
            // A blank line is skipped by the reader but still counted in the file's lines.
            (
                "x,y,theta\n0,0,1\n\n1,inf,1\n",
                "column y, line 4 (agent 1) is inf",
            ),
            (
                "x,y,theta\n0,0,1\n0,0,2\n",
                "agents 0 and 1 (line 2 and line 3)",
            ),
            ("x,y,theta\n0,abc,1\n1,1,1\n", "not a number"),
        ] {
            let e = read(text, true).unwrap_err().to_string();
            assert!(
                e.contains("init.csv") && e.contains(needle),
                "{text:?}: {e}"
            );
        }
    }
}
