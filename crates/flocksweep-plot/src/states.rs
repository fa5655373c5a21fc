//! A `flocksweep run` folder as figures need it: its parameters (`observables.json`) and the
//! recorded states (`states.parquet`), grouped by step.

use std::path::{Path, PathBuf};

use arrow::array::{Array, UInt64Array};
use flocksweep_model::ModelKind;
use flocksweep_model::params::param;
use flocksweep_sweep::folder::store::{f64_column, read_parquet};
use serde_json::{Map, Value};

use crate::error::{PlotError, Result};

/// The agents at one recorded step.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Frame {
    /// Step index.
    pub(crate) step: u64,
    /// Time t = step · dt.
    pub(crate) t: f64,
    /// Positions x, by agent index.
    pub(crate) x: Vec<f64>,
    /// Positions y.
    pub(crate) y: Vec<f64>,
    /// Headings θ (unwrapped).
    pub(crate) theta: Vec<f64>,
}

/// A run folder.
#[derive(Debug, Clone)]
pub(crate) struct Run {
    /// Its states file.
    pub(crate) states_path: PathBuf,
    /// `observables.json` as written by `flocksweep run`.
    pub(crate) info: Map<String, Value>,
    /// The model (flocking where the record names none).
    pub(crate) model: ModelKind,
    /// Recorded states, ascending in step.
    pub(crate) frames: Vec<Frame>,
}

impl Run {
    /// Reads `dir/observables.json` and `dir/states.parquet`.
    pub(crate) fn read(dir: &Path) -> Result<Run> {
        let info_path = dir.join("observables.json");
        let states_path = dir.join("states.parquet");
        let info_error = |problem: String| PlotError::RunInfo {
            path: info_path.clone(),
            problem,
        };
        let text = std::fs::read_to_string(&info_path).map_err(|e| {
            info_error(format!(
                "cannot read it ({e}); give a folder written by `flocksweep run`"
            ))
        })?;
        let info = match serde_json::from_str::<Value>(&text) {
            Ok(Value::Object(m)) => m,
            Ok(_) => return Err(info_error("is not a JSON object".into())),
            Err(e) => return Err(info_error(e.to_string())),
        };
        let model = match info.get("model").and_then(Value::as_str) {
            None => flocksweep_model::Params::paper_defaults().model,
            Some(name) => ModelKind::from_name(name).ok_or_else(|| {
                info_error(format!(
                    "key model: {name:?} is a model this build does not know"
                ))
            })?,
        };
        if !states_path.is_file() {
            return Err(PlotError::NoStates { path: states_path });
        }
        let frames = read_frames(&states_path)?;
        if frames.is_empty() {
            return Err(PlotError::Empty {
                path: states_path,
                what: "states",
            });
        }
        let run = Run {
            states_path,
            info,
            model,
            frames,
        };
        // The figures of a model that r moves draw its neighbourhoods.
        let needs_r = param("r").is_some_and(|def| def.acts_on.contains(run.model));
        if needs_r && run.param("r").is_none() {
            return Err(info_error(
                "key r (the sensing radius) is missing or not a number".into(),
            ));
        }
        Ok(run)
    }

    /// A numeric parameter or observable of `observables.json`.
    pub(crate) fn param(&self, key: &str) -> Option<f64> {
        self.info.get(key).and_then(Value::as_f64)
    }

    /// The frame at `step`, or a bad-input error listing the recorded steps.
    pub(crate) fn frame(&self, step: u64) -> Result<&Frame> {
        if let Ok(i) = self.frames.binary_search_by_key(&step, |f| f.step) {
            return Ok(&self.frames[i]);
        }
        let steps: Vec<String> = self.frames.iter().map(|f| f.step.to_string()).collect();
        let shown = if steps.len() > 8 {
            format!(
                "{}, …, {} ({} in all)",
                steps[..6].join(", "),
                steps[steps.len() - 1],
                steps.len()
            )
        } else {
            steps.join(", ")
        };
        Err(PlotError::NoSuchStep {
            path: self.states_path.clone(),
            step,
            recorded: shown,
        })
    }
}

fn read_frames(path: &Path) -> Result<Vec<Frame>> {
    let (batches, _) = read_parquet(path).map_err(PlotError::Read)?;
    let mut rows: Vec<(u64, u32, f64, f64, f64, f64)> = Vec::new();
    for b in &batches {
        let missing = |name: &str| PlotError::Column {
            path: path.to_path_buf(),
            column: name.to_string(),
            problem: "is missing or not numeric",
        };
        let steps: Vec<u64> = match b
            .column_by_name("step")
            .and_then(|c| c.as_any().downcast_ref::<UInt64Array>())
        {
            Some(a) => (0..a.len()).map(|i| a.value(i)).collect(),
            None => f64_column(b, "step")
                .ok_or_else(|| missing("step"))?
                .into_iter()
                .map(|v| v.unwrap_or(0.0) as u64)
                .collect(),
        };
        let col = |name: &str| f64_column(b, name).ok_or_else(|| missing(name));
        let (t, agent, x, y, theta) = (
            col("t")?,
            col("agent")?,
            col("x")?,
            col("y")?,
            col("theta")?,
        );
        for i in 0..b.num_rows() {
            let get = |c: &[Option<f64>]| c[i].unwrap_or(f64::NAN);
            rows.push((
                steps[i],
                get(&agent) as u32,
                get(&t),
                get(&x),
                get(&y),
                get(&theta),
            ));
        }
    }
    // Rows are written step by step in agent order; sorting makes any order readable.
    rows.sort_by_key(|r| (r.0, r.1));
    let mut frames: Vec<Frame> = Vec::new();
    for (step, _, t, x, y, theta) in rows {
        match frames.last_mut() {
            Some(f) if f.step == step => {
                f.x.push(x);
                f.y.push(y);
                f.theta.push(theta);
            }
            _ => frames.push(Frame {
                step,
                t,
                x: vec![x],
                y: vec![y],
                theta: vec![theta],
            }),
        }
    }
    Ok(frames)
}
