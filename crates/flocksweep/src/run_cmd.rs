//! `flocksweep run`: one simulation from the command line.

use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use clap::{Args, ValueEnum};
use flocksweep_model::{
    Event, ModelKind, Neighbours, Observables, Params, RunOptions, Seeds, run as run_model,
};
use flocksweep_sweep::init::read_initial_state;
use flocksweep_sweep::record::{OBSERVABLE_COLUMNS, ObsColumn};
use flocksweep_sweep::store::{StatesWriter, atomic_write};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::{Value, json};

use crate::exit::{self, bad};
use crate::{KernelChoice, tool_info};

/// The model to integrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// Flocking–swarming, paper eqs. 12–13.
    Flocking,
    /// All-to-all aggregation, paper eq. 2.
    Aggregation,
}

/// Flags of `flocksweep run`. Unset parameters take the paper's defaults (MODEL.md §1).
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Model.
    #[arg(long, value_enum, default_value = "flocking", help_heading = "Model")]
    pub model: ModelArg,
    /// Number of agents N [default: 100, or the rows of --init].
    #[arg(long, help_heading = "Model")]
    pub n: Option<usize>,
    /// Side L of the initial square [default: 10].
    #[arg(long, help_heading = "Model")]
    pub l: Option<f64>,
    /// Speed v [default: 0.1].
    #[arg(long, help_heading = "Model")]
    pub v: Option<f64>,
    /// Sensing radius r (neighbours: |d| < r) [default: 2].
    #[arg(long, help_heading = "Model")]
    pub r: Option<f64>,
    /// Directional coupling K [default: 1].
    #[arg(long, help_heading = "Model")]
    pub k: Option<f64>,
    /// Rotational noise strength D [default: 0].
    #[arg(long, help_heading = "Model")]
    pub noise: Option<f64>,
    /// Euler step dt [default: 0.01].
    #[arg(long, help_heading = "Model")]
    pub dt: Option<f64>,
    /// Final time; t_end/dt must be a whole number [default: 500].
    #[arg(long, help_heading = "Model")]
    pub t_end: Option<f64>,
    /// Aggregation attraction A [default: 1].
    #[arg(long, help_heading = "Model")]
    pub a: Option<f64>,
    /// Aggregation repulsion B [default: 1].
    #[arg(long, help_heading = "Model")]
    pub b: Option<f64>,
    /// Seed of the random streams.
    #[arg(long, default_value_t = 0, help_heading = "Randomness")]
    pub seed: u64,
    /// Realization index (selects the initial condition and noise with the seed).
    #[arg(long, default_value_t = 0, help_heading = "Randomness")]
    pub realization: u64,
    /// Sampling stride (steps) of the averages over the last 5 % of the run.
    #[arg(long, default_value_t = 10, help_heading = "Output")]
    pub sample_every: u64,
    /// Also record the state every M steps (step 0 and the final step are always recorded).
    #[arg(long, value_name = "M", help_heading = "Output")]
    pub record_every: Option<u64>,
    /// Initial condition: CSV or Parquet with columns x, y, theta (theta optional for
    /// aggregation); sets N.
    #[arg(long, value_name = "FILE", help_heading = "Model")]
    pub init: Option<PathBuf>,
    /// Output folder (created; refused if it holds results, unless --force).
    #[arg(long, value_name = "DIR", help_heading = "Output")]
    pub out: PathBuf,
    /// Overwrite results already in --out.
    #[arg(long, help_heading = "Output")]
    pub force: bool,
    /// Compiled pair loop.
    #[arg(
        long,
        value_enum,
        default_value = "auto",
        env = "FLOCKSWEEP_KERNEL",
        help_heading = "Performance"
    )]
    pub kernel: KernelChoice,
    /// Neighbour search of the flocking step: `auto` (the cell list where it is cheaper,
    /// decided from the state), `all-pairs` or `cells`. All give the same results up to the
    /// order of summation.
    #[arg(
        long,
        default_value = "auto",
        env = "FLOCKSWEEP_NEIGHBOURS",
        help_heading = "Performance"
    )]
    pub neighbours: Neighbours,
}

impl RunArgs {
    /// The run's parameters; N comes from `init_rows` when an initial condition is given.
    pub fn params(&self, init_rows: Option<usize>) -> anyhow::Result<Params> {
        let d = Params::paper_defaults();
        let n = match (self.n, init_rows) {
            (Some(n), Some(rows)) if n != rows => {
                return Err(anyhow!(
                    "--n {n} disagrees with --init, which has {rows} agents: drop --n"
                ));
            }
            (_, Some(rows)) => rows,
            (Some(n), None) => n,
            (None, None) => d.n_agents,
        };
        let p = Params {
            model: match self.model {
                ModelArg::Flocking => ModelKind::Flocking,
                ModelArg::Aggregation => ModelKind::Aggregation,
            },
            n_agents: n,
            box_side: self.l.unwrap_or(d.box_side),
            speed: self.v.unwrap_or(d.speed),
            radius: self.r.unwrap_or(d.radius),
            coupling: self.k.unwrap_or(d.coupling),
            noise: self.noise.unwrap_or(d.noise),
            dt: self.dt.unwrap_or(d.dt),
            t_end: self.t_end.unwrap_or(d.t_end),
            sample_every: self.sample_every,
            attraction: self.a.unwrap_or(d.attraction),
            repulsion: self.b.unwrap_or(d.repulsion),
        };
        p.validate().map_err(|e| {
            anyhow!(
                "--{}",
                e.to_string().replacen("t_end", "t-end", 1).replacen(
                    "sample_every",
                    "sample-every",
                    1
                )
            )
        })?;
        Ok(p)
    }
}

/// Every parameter, named as in specs and Parquet columns.
pub fn params_json(p: &Params) -> serde_json::Map<String, Value> {
    let mut m = serde_json::Map::new();
    m.insert("model".into(), json!(p.model.name()));
    m.insert("n".into(), json!(p.n_agents));
    m.insert("l".into(), json!(p.box_side));
    m.insert("v".into(), json!(p.speed));
    m.insert("r".into(), json!(p.radius));
    m.insert("k".into(), json!(p.coupling));
    m.insert("noise".into(), json!(p.noise));
    m.insert("dt".into(), json!(p.dt));
    m.insert("t_end".into(), json!(p.t_end));
    m.insert("sample_every".into(), json!(p.sample_every));
    m.insert("a".into(), json!(p.attraction));
    m.insert("b".into(), json!(p.repulsion));
    m
}

/// The observables under the names used by `observables.json` and `runs.parquet`.
pub fn observables_json(o: &Observables, m: &mut serde_json::Map<String, Value>) {
    // The same table names the Parquet columns, so the two outputs cannot drift apart.
    for (name, col) in OBSERVABLE_COLUMNS {
        let value = match *col {
            ObsColumn::F64(get, _) => json!(get(o)),
            ObsColumn::U32(get, _) => json!(get(o)),
            ObsColumn::U64(get, _) => json!(get(o)),
            ObsColumn::Bool(get, _) => json!(get(o)),
        };
        // The disc observables exist for the aggregation model only.
        let aggregation_only = matches!(*name, "radius" | "mean_nn_distance");
        if !(aggregation_only && o.radius.is_none()) {
            m.insert((*name).into(), value);
        }
    }
}

/// Runs `flocksweep run`.
pub fn run(args: RunArgs) -> anyhow::Result<u8> {
    // Everything is checked before anything is written.
    let kernel = args.kernel.resolve()?;
    let initial = match &args.init {
        Some(path) => {
            Some(read_initial_state(path, args.model == ModelArg::Flocking).map_err(bad)?)
        }
        None => None,
    };
    let params = args
        .params(initial.as_ref().map(|s| s.len()))
        .map_err(bad)?;
    if args.record_every == Some(0) {
        return Err(bad(anyhow!(
            "--record-every 0: give a number of steps >= 1"
        )));
    }
    let out = &args.out;
    let obs_path = out.join("observables.json");
    let states_path = out.join("states.parquet");
    if !args.force && (obs_path.exists() || states_path.exists()) {
        return Err(bad(anyhow!(
            "{}: holds results of an earlier run; pass --force to overwrite them",
            out.display()
        )));
    }
    if out.exists() && !out.is_dir() {
        return Err(bad(anyhow!(
            "{}: exists and is not a folder",
            out.display()
        )));
    }
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))
        .map_err(bad)?;

    let seeds = Seeds::common(args.seed, args.realization);
    let meta = vec![("flocksweep.tool".to_string(), tool_info().0)];
    let mut states = StatesWriter::create(&states_path, params.dt, &meta).map_err(bad)?;
    let bar = ProgressBar::with_draw_target(Some(params.steps()), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("[{elapsed_precise}] {wide_bar} {pos}/{len} steps ETA {eta}")
            .expect("valid template"),
    );
    let started = Instant::now();
    let mut shown = false;
    let mut write_error = None;
    let options = RunOptions {
        record_every: args.record_every,
        initial_state: initial,
        neighbours: args.neighbours,
        ..RunOptions::new(kernel)
    };
    let result = run_model(&params, &seeds, options, &mut |event| match event {
        Event::State { step, state } => {
            if write_error.is_none()
                && let Err(e) = states.write(step, state)
            {
                write_error = Some(e);
            }
        }
        Event::Progress { step, .. } => {
            if !shown && started.elapsed() > Duration::from_secs(1) {
                bar.set_draw_target(ProgressDrawTarget::stderr());
                shown = true;
            }
            bar.set_position(step);
        }
    });
    bar.finish_and_clear();
    if let Some(e) = write_error {
        return Err(e.into());
    }
    states.finish()?;
    let wall_s = started.elapsed().as_secs_f64();

    let mut m = params_json(&params);
    m.insert("seed".into(), json!(args.seed));
    m.insert("realization".into(), json!(args.realization));
    m.insert("wall_s".into(), json!(wall_s));
    m.insert("kernel".into(), json!(kernel.name()));
    let code = match &result {
        Ok(obs) => {
            observables_json(obs, &mut m);
            m.insert("status".into(), json!("ok"));
            exit::OK
        }
        Err(e) => {
            m.insert("steps".into(), json!(params.steps()));
            m.insert("status".into(), json!(format!("failed: {e}")));
            eprintln!("error: the run failed: {e}");
            exit::JOBS_FAILED
        }
    };
    let line = serde_json::to_string(&Value::Object(m.clone()))?;
    atomic_write(&obs_path, |f| {
        let text = serde_json::to_string_pretty(&Value::Object(m)).expect("JSON");
        f.write_all(format!("{text}\n").as_bytes())
            .map_err(|source| flocksweep_sweep::store::StoreError::Io {
                path: obs_path.clone(),
                source,
            })
    })?;
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{line}")?;
    Ok(code)
}
