//! `flocksweep run`: one simulation from the command line.

use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::anyhow;
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Arg, ArgMatches, Args, Command, FromArgMatches};
use flocksweep_model::ParamKind;
use flocksweep_model::params::{PARAMS, ParamDef, ParamValue, param};
use flocksweep_model::{ModelKind, Neighbours, Params, RunOptions, Seeds};
use flocksweep_sweep::exec::frontend::run_record;
use flocksweep_sweep::inspect::run_folder::RunFolder;
use flocksweep_sweep::spec::init::read_initial_state;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::exit::{self, bad};
use crate::{KernelChoice, tool_info};

/// The parameter that `--init` sets from its number of rows.
const SET_BY_INIT: &str = "n";

/// The flag of a parameter: its name with `-` for `_`, as clap spells long options.
fn flag(name: &str) -> String {
    name.replace('_', "-")
}

/// The model parameters of `flocksweep run`: one flag per row of the parameter table, named,
/// typed, described and defaulted from it. Unset flags take the paper's defaults.
#[derive(Debug, Clone, Default)]
pub(crate) struct ParamFlags {
    /// The values given on the command line, in table order.
    given: Vec<(&'static ParamDef, ParamValue)>,
}

impl ParamFlags {
    /// The value given for the parameter `name`, if its flag was used.
    pub(crate) fn given(&self, name: &str) -> Option<ParamValue> {
        self.given
            .iter()
            .find(|(def, _)| def.name == name)
            .map(|&(_, v)| v)
    }

    /// The paper's defaults with every value given on the command line set; not validated.
    pub(crate) fn to_params(&self) -> Params {
        let mut p = Params::paper_defaults();
        for &(def, value) in &self.given {
            def.set(&mut p, value);
        }
        p
    }

    /// The flag of one parameter. Defaults are shown in the help line rather than given to
    /// clap, so that an unset flag stays unset (N then comes from `--init`).
    fn arg(def: &'static ParamDef) -> Arg {
        let default = if def.name == SET_BY_INIT {
            format!("{}, or the rows of --init", def.default_value())
        } else {
            def.default_value().to_string()
        };
        let arg = Arg::new(def.name)
            .long(flag(def.name))
            .value_name(def.name.to_uppercase())
            .help(format!("{} [default: {default}]", def.help))
            .help_heading("Model");
        // Every kind is parsed by the model's table (`value_of_name`, `parse_text`); the names
        // go through clap's list too, so that --help shows them.
        match def.kind() {
            ParamKind::Model => arg.value_parser(
                PossibleValuesParser::new(
                    ModelKind::ALL.map(|m| PossibleValue::new(m.name()).help(m.summary())),
                )
                .map(|name: String| def.value_of_name(&name).expect("clap checked the name")),
            ),
            ParamKind::Choice(names) => arg.value_parser(
                PossibleValuesParser::new(names)
                    .map(|name: String| def.value_of_name(&name).expect("clap checked the name")),
            ),
            ParamKind::Count | ParamKind::Real => {
                arg.value_parser(move |text: &str| def.parse_text(text))
            }
        }
    }
}

impl Args for ParamFlags {
    fn augment_args(cmd: Command) -> Command {
        PARAMS
            .iter()
            .fold(cmd, |cmd, def| cmd.arg(ParamFlags::arg(def)))
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        ParamFlags::augment_args(cmd)
    }
}

impl FromArgMatches for ParamFlags {
    fn from_arg_matches(matches: &ArgMatches) -> Result<Self, clap::Error> {
        let mut flags = ParamFlags::default();
        flags.update_from_arg_matches(matches)?;
        Ok(flags)
    }

    fn update_from_arg_matches(&mut self, matches: &ArgMatches) -> Result<(), clap::Error> {
        for def in &PARAMS {
            let value = matches.get_one::<ParamValue>(def.name).copied();
            if let Some(value) = value {
                self.given.retain(|(d, _)| d.name != def.name);
                self.given.push((def, value));
            }
        }
        self.given
            .sort_by_key(|(def, _)| PARAMS.iter().position(|d| d.name == def.name));
        Ok(())
    }
}

/// Flags of `flocksweep run`. Unset parameters take the paper's defaults (docs/MODEL.md §1).
#[derive(Debug, Args)]
pub(crate) struct RunArgs {
    /// The model parameters, one flag per row of the parameter table.
    #[command(flatten)]
    pub params: ParamFlags,
    /// Seed of the random streams.
    #[arg(long, default_value_t = 0, help_heading = "Randomness")]
    pub seed: u64,
    /// Realization index (selects the initial condition and noise with the seed).
    #[arg(long, default_value_t = 0, help_heading = "Randomness")]
    pub realization: u64,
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
    /// Neighbour search of the flocking step: `auto` (skip the tiles of agents that cannot
    /// interact) and `all-pairs` (every pair, every step: the reference) give the same bits;
    /// `cells` (the cell list) sums in another order, equal to rounding.
    #[arg(
        long,
        default_value = "auto",
        env = "FLOCKSWEEP_NEIGHBOURS",
        help_heading = "Performance"
    )]
    pub neighbours: Neighbours,
    /// Refuse the run up front if its estimated peak memory is over SIZE (e.g. 8G, 500MB,
    /// 2GiB) [default: half the machine's memory].
    #[arg(long, value_name = "SIZE", value_parser = crate::sweep_cmd::parse_size, help_heading = "Performance")]
    pub max_memory: Option<u64>,
}

impl RunArgs {
    /// The run's parameters; N comes from `init_rows` when an initial condition is given.
    pub(crate) fn params(&self, init_rows: Option<usize>) -> anyhow::Result<Params> {
        let mut p = self.params.to_params();
        if let Some(rows) = init_rows {
            if let Some(n) = self.params.given(SET_BY_INIT)
                && n != ParamValue::Count(rows as u64)
            {
                return Err(anyhow!(
                    "--{} {n} disagrees with --init, which has {rows} agents: drop --{}",
                    flag(SET_BY_INIT),
                    flag(SET_BY_INIT)
                ));
            }
            param(SET_BY_INIT)
                .expect("a parameter of the table")
                .set(&mut p, ParamValue::Count(rows as u64));
        }
        p.validate().map_err(|e| {
            // The message starts with the parameter's name; spell it as its flag.
            let field = e.field();
            let message = e.to_string();
            anyhow!("--{}{}", flag(field), &message[field.len()..])
        })?;
        Ok(p)
    }
}

/// Runs `flocksweep run`: everything is checked before anything is written, then the run
/// records its states and writes `observables.json`, whose record is also printed.
pub(crate) fn run(args: RunArgs) -> anyhow::Result<u8> {
    let kernel = args.kernel.resolve()?;
    let headings = args.params.to_params().model.def().headings; // --init needs theta then
    let initial = match &args.init {
        Some(path) => Some(read_initial_state(path, headings).map_err(bad)?),
        None => None,
    };
    let params = args
        .params(initial.as_ref().map(|s| s.len()))
        .map_err(bad)?;
    flocksweep_sweep::exec::estimate::check(
        flocksweep_sweep::exec::estimate::JobEstimate::of(&params),
        "flocksweep run",
        crate::sweep_cmd::budget(args.max_memory),
    )
    .map_err(crate::hints::over_budget)?;
    if args.record_every == Some(0) {
        return Err(bad(anyhow!(
            "--record-every 0: give a number of steps >= 1"
        )));
    }
    let meta = vec![("flocksweep.tool".to_string(), tool_info().0)];
    let folder = RunFolder::create(&args.out, args.force, params.dt, &meta)
        .map_err(crate::hints::run_folder)?;
    let options = RunOptions {
        record_every: args.record_every,
        initial_state: initial,
        neighbours: args.neighbours,
        ..RunOptions::new(kernel)
    };
    let seeds = Seeds::common(args.seed, args.realization);
    let started = Instant::now();
    let mut bar = StepBar::new(params.steps());
    let (written, result) = folder.run(&params, &seeds, options, &mut |step, _| bar.set(step))?;
    drop(bar);
    let wall_s = started.elapsed().as_secs_f64();
    let m = run_record(
        &params,
        args.seed,
        args.realization,
        wall_s,
        kernel,
        &result,
    );
    if let Err(e) = &result {
        eprintln!("error: the run failed: {e}");
    }
    print_line(&written.write_record(m)?)?;
    Ok(if result.is_ok() {
        exit::OK
    } else {
        exit::JOBS_FAILED
    })
}

/// A run's progress bar on stderr, drawn once the run has taken a second.
pub(crate) struct StepBar {
    bar: ProgressBar,
    started: Instant,
    shown: bool,
}

impl StepBar {
    /// A hidden bar of `steps` steps.
    pub(crate) fn new(steps: u64) -> StepBar {
        let bar = ProgressBar::with_draw_target(Some(steps), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template(
                "[{elapsed_precise}] {wide_bar} {pos}/{len} steps ETA {eta}",
            )
            .expect("valid template"),
        );
        StepBar {
            bar,
            started: Instant::now(),
            shown: false,
        }
    }

    /// Moves the bar to `step`, showing it once a second has passed.
    pub(crate) fn set(&mut self, step: u64) {
        if !self.shown && self.started.elapsed() > Duration::from_secs(1) {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        self.bar.set_position(step);
    }
}

impl Drop for StepBar {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}

/// Prints a run's record as its one line on stdout.
pub(crate) fn print_line(line: &str) -> anyhow::Result<()> {
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{line}")?;
    Ok(())
}
