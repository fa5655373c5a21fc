//! A `flocksweep run` folder as figures need it: its parameters (`observables.json`) and the
//! recorded states (`states.parquet`), grouped by step.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use arrow::array::{Array, UInt64Array};
use flocksweep_sweep::store::{f64_column, read_parquet};
use serde_json::{Map, Value};

use crate::exit::bad;

/// The agents at one recorded step.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Step index.
    pub step: u64,
    /// Time t = step · dt.
    pub t: f64,
    /// Positions x, by agent index.
    pub x: Vec<f64>,
    /// Positions y.
    pub y: Vec<f64>,
    /// Headings θ (unwrapped).
    pub theta: Vec<f64>,
}

/// A run folder.
#[derive(Debug, Clone)]
pub struct Run {
    /// Its states file.
    pub states_path: PathBuf,
    /// `observables.json` as written by `flocksweep run`.
    pub info: Map<String, Value>,
    /// Model name (`flocking` or `aggregation`).
    pub model: String,
    /// Recorded states, ascending in step.
    pub frames: Vec<Frame>,
}

impl Run {
    /// Reads `dir/observables.json` and `dir/states.parquet`.
    pub fn read(dir: &Path) -> anyhow::Result<Run> {
        let info_path = dir.join("observables.json");
        let states_path = dir.join("states.parquet");
        let text = std::fs::read_to_string(&info_path).map_err(|e| {
            bad(anyhow!(
                "{}: cannot read it ({e}); give a folder written by `flocksweep run`",
                info_path.display()
            ))
        })?;
        let info = match serde_json::from_str::<Value>(&text) {
            Ok(Value::Object(m)) => m,
            Ok(_) => {
                return Err(bad(anyhow!(
                    "{}: is not a JSON object",
                    info_path.display()
                )));
            }
            Err(e) => return Err(bad(anyhow!("{}: {e}", info_path.display()))),
        };
        let model = info
            .get("model")
            .and_then(Value::as_str)
            .unwrap_or("flocking")
            .to_string();
        if !states_path.is_file() {
            return Err(bad(anyhow!(
                "{}: not found; give a folder written by `flocksweep run`",
                states_path.display()
            )));
        }
        let frames = read_frames(&states_path)?;
        if frames.is_empty() {
            return Err(bad(anyhow!("{}: holds no states", states_path.display())));
        }
        let run = Run {
            states_path,
            info,
            model,
            frames,
        };
        if run.model != "aggregation" && run.param("r").is_none() {
            return Err(bad(anyhow!(
                "{}: key r (the sensing radius) is missing or not a number",
                info_path.display()
            )));
        }
        Ok(run)
    }

    /// A numeric parameter or observable of `observables.json`.
    pub fn param(&self, key: &str) -> Option<f64> {
        self.info.get(key).and_then(Value::as_f64)
    }

    /// The frame at `step`, or a bad-input error listing the recorded steps.
    pub fn frame(&self, step: u64) -> anyhow::Result<&Frame> {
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
        Err(bad(anyhow!(
            "{}: --step {step} was not recorded; recorded steps: {shown}",
            self.states_path.display()
        )))
    }
}

fn read_frames(path: &Path) -> anyhow::Result<Vec<Frame>> {
    let (batches, _) = read_parquet(path).map_err(bad)?;
    let mut rows: Vec<(u64, u32, f64, f64, f64, f64)> = Vec::new();
    for b in &batches {
        let missing = |name: &str| {
            bad(anyhow!(
                "{}: column {name} is missing or not numeric",
                path.display()
            ))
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
