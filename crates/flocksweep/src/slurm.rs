//! `flocksweep slurm`: an sbatch array script and a dependent merge job for a spec.
//!
//! Array task `i` of `N` runs shard `i+1/N` of the sweep (`flocksweep sweep` reads
//! `SLURM_ARRAY_TASK_ID` and `SLURM_ARRAY_TASK_COUNT` itself), so each task runs many jobs and
//! writes its checkpoints into the shared output folder; the merge job, submitted with
//! `--dependency=afterok:`, writes `runs.parquet` and `summary.parquet` once all tasks are done.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, anyhow};
use clap::Args;
use flocksweep_sweep::Sweep;
use flocksweep_sweep::resume::{Prepared, prepare_output};

use flocksweep_sweep::finalize::{MergeError, RunInfo, collect_records, merge};
use flocksweep_sweep::mesh::plan as refine_plan;

use crate::exit::{self, bad};
use crate::tool_info;
use flocksweep_sweep::frontend::default_out;

/// Slurm's default `MaxArraySize`: array indices run up to one less than it.
const DEFAULT_MAX_ARRAY_SIZE: u32 = 1001;

/// Flags of `flocksweep slurm`.
#[derive(Debug, Args)]
pub(crate) struct SlurmArgs {
    /// The sweep spec (TOML).
    pub spec: PathBuf,
    /// Array tasks: each runs one shard, about jobs/N jobs of the sweep.
    #[arg(long, value_name = "N", value_parser = exit::at_least_one::<u32>())]
    pub tasks: u32,
    /// Sweep output folder, on a filesystem every node shares [default: results/<name>/].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Folder for the two scripts and their logs/ [default: <out>/slurm/].
    #[arg(long, value_name = "DIR")]
    pub script_dir: Option<PathBuf>,
    /// Slurm partition [default: the cluster's default partition].
    #[arg(long, value_name = "P")]
    pub partition: Option<String>,
    /// Time limit of each array task, in any sbatch format (e.g. 2:00:00) [default: the
    /// partition's].
    #[arg(long, value_name = "T")]
    pub time: Option<String>,
    /// CPUs of each array task; the shard runs this many threads.
    #[arg(long, value_name = "C", default_value_t = 1, value_parser = exit::at_least_one::<u32>())]
    pub cpus_per_task: u32,
    /// Memory of each task, in sbatch's --mem format (e.g. 4G) [default: the partition's].
    #[arg(long, value_name = "MEM")]
    pub mem: Option<String>,
    /// Slurm job name [default: flocksweep-<name>].
    #[arg(long, value_name = "NAME")]
    pub job_name: Option<String>,
    /// The flocksweep binary the scripts run, as the nodes see it [default: this executable].
    #[arg(long, value_name = "PATH")]
    pub flocksweep: Option<PathBuf>,
    /// The cluster's MaxArraySize [default: from `scontrol show config`, else 1001].
    #[arg(long, value_name = "N", value_parser = exit::at_least_one::<u32>())]
    pub max_array_size: Option<u32>,
    /// Move an existing, incompatible output folder aside and start over.
    #[arg(long)]
    pub force: bool,
    /// Submit the array and the merge job with sbatch and print their job ids.
    #[arg(long)]
    pub submit: bool,
}

/// Everything the two scripts say.
#[derive(Debug, Clone, PartialEq)]
struct Plan {
    sweep_name: String,
    job_count: u64,
    tasks: u32,
    cpus_per_task: u32,
    partition: Option<String>,
    time: Option<String>,
    mem: Option<String>,
    job_name: String,
    /// A refining sweep's level being submitted, and the finest level.
    level: Option<(u8, u8)>,
    /// For a refining sweep: the `flocksweep slurm` command the planning job runs.
    replan: Option<String>,
    /// The spec the tasks run: the output folder's copy.
    spec: PathBuf,
    out: PathBuf,
    /// Where the two scripts go.
    script_dir: PathBuf,
    logs: PathBuf,
    flocksweep: PathBuf,
}

/// Runs `flocksweep slurm`: checks the flags, for a refining sweep finds the level to submit
/// (or merges when every level is done), prepares the output folder, writes the two scripts,
/// and prints how to submit them or submits them.
pub(crate) fn slurm(args: SlurmArgs) -> anyhow::Result<u8> {
    let sweep = Sweep::from_file(&args.spec).map_err(bad)?;
    let max_array_size = check_flags(&args)?;
    // A refining sweep submits one level at a time: the array runs the level's outstanding jobs
    // and a planning job (afterok) runs this command again, which merges when every level is
    // done, or decides the next level and submits its array and planner.
    let level = match &sweep.refine {
        None => None,
        Some(refine) => match next_level(&args, &sweep, refine)? {
            Some(level) => Some(level),
            None => return Ok(exit::OK),
        },
    };
    let jobs = level.map_or(sweep.job_count(), |l| l.jobs);
    let (tasks, note) = clamp_tasks(args.tasks, jobs, max_array_size);
    if let Some(note) = note {
        eprintln!("note: {note}");
    }
    let plan = prepare(&args, &sweep, level, jobs, tasks)?;
    let array_path = plan.script_dir.join("array.sbatch");
    let merge_path = plan.script_dir.join(if plan.level.is_some() {
        "plan.sbatch"
    } else {
        "merge.sbatch"
    });
    write_script(&array_path, &array_script(&plan))?;
    write_script(&merge_path, &merge_script(&plan))?;
    if let Some((level, levels)) = plan.level {
        eprintln!("refining sweep: level {level} of {levels}, {jobs} jobs to run");
    }
    let per_task = plan.job_count.div_ceil(u64::from(plan.tasks));
    eprintln!(
        "wrote {} ({} tasks of about {per_task} job{} each, {} jobs in all) and {}",
        array_path.display(),
        plan.tasks,
        if per_task == 1 { "" } else { "s" },
        plan.job_count,
        merge_path.display()
    );
    if !args.submit {
        println!("submit them with:");
        println!(
            "  id=$(sbatch --parsable {}) && sbatch --dependency=afterok:${{id%%;*}} {}",
            shell_quote(&array_path.display().to_string()),
            shell_quote(&merge_path.display().to_string())
        );
        println!("or run `flocksweep slurm ... --submit` to do both");
        return Ok(exit::OK);
    }
    submit(&plan, &array_path, &merge_path)?;
    Ok(exit::OK)
}

/// Checks the flags that go into `#SBATCH` lines as they are, and returns the MaxArraySize to
/// use: the flag, else the cluster's, else Slurm's default.
fn check_flags(args: &SlurmArgs) -> anyhow::Result<u32> {
    for (flag, value) in [
        ("--partition", &args.partition),
        ("--time", &args.time),
        ("--mem", &args.mem),
        ("--job-name", &args.job_name),
    ] {
        if let Some(v) = value {
            check_word(flag, v)?;
        }
    }
    Ok(args
        .max_array_size
        .or_else(cluster_max_array_size)
        .unwrap_or(DEFAULT_MAX_ARRAY_SIZE))
}

/// The level of a refining sweep to submit.
#[derive(Debug, Clone, Copy)]
struct Level {
    level: u8,
    levels: u8,
    /// Its outstanding jobs.
    jobs: u64,
}

/// The level of a refining sweep to submit next, from the folder's finished jobs; None when
/// every level is done, after merging them (under the folder's lock, as `flocksweep merge`).
fn next_level(
    args: &SlurmArgs,
    sweep: &Sweep,
    refine: &flocksweep_sweep::refine::Refine,
) -> anyhow::Result<Option<Level>> {
    let dir = absolute(&args.out.clone().unwrap_or_else(|| default_out(sweep)))?;
    let records = if dir.join("spec.toml").exists() {
        collect_records(sweep, &dir, &|_| {})?.records
    } else {
        Vec::new()
    };
    let plan = refine_plan(sweep, refine, &records);
    if !plan.complete {
        return Ok(Some(Level {
            level: plan.level,
            levels: plan.levels,
            jobs: plan.outstanding.len() as u64,
        }));
    }
    prepare_output(&dir, sweep, args.force).map_err(crate::hints::output)?;
    let run = RunInfo {
        tool: tool_info(),
        threads: 0,
        kernel: flocksweep_model::Kernel::detect(),
        started: std::time::SystemTime::now(),
    };
    drop(records);
    merge(sweep, &dir, &run, &|_| {}).map_err(|e| match e {
        MergeError::Locked(e) => bad(e),
        MergeError::Store(e) => anyhow::Error::from(e),
    })?;
    println!("merged every level into {}", dir.display());
    Ok(None)
}

/// Resolves the folders and the binary, prepares the output folder (so that the shards do not
/// race to create it, and a folder of another spec is refused now rather than by every array
/// task) and its logs/, and returns what the scripts say.
fn prepare(
    args: &SlurmArgs,
    sweep: &Sweep,
    level: Option<Level>,
    jobs: u64,
    tasks: u32,
) -> anyhow::Result<Plan> {
    let out = absolute(&args.out.clone().unwrap_or_else(|| default_out(sweep)))?;
    let script_dir = match &args.script_dir {
        Some(d) => absolute(d)?,
        None => out.join("slurm"),
    };
    let logs = script_dir.join("logs");
    for path in [&out, &logs] {
        check_path(path)?;
    }
    let flocksweep = match &args.flocksweep {
        Some(p) => absolute(p)?,
        None => std::env::current_exe().context("cannot find the running flocksweep binary")?,
    };
    match prepare_output(&out, sweep, args.force).map_err(crate::hints::output)? {
        Prepared::MovedAside(old) => {
            eprintln!("moved the earlier folder aside to {}", old.display())
        }
        Prepared::Resume => eprintln!(
            "{} already holds part of this sweep: the tasks resume it",
            out.display()
        ),
        Prepared::Fresh => {}
    }
    std::fs::create_dir_all(&logs)
        .with_context(|| format!("cannot create {}", logs.display()))
        .map_err(bad)?;
    Ok(Plan {
        sweep_name: sweep.name.clone(),
        job_count: jobs,
        level: level.map(|l| (l.level, l.levels)),
        replan: level.map(|_| replan_command(args, &out, &script_dir, &flocksweep)),
        tasks,
        cpus_per_task: args.cpus_per_task,
        partition: args.partition.clone(),
        time: args.time.clone(),
        mem: args.mem.clone(),
        job_name: args
            .job_name
            .clone()
            .unwrap_or_else(|| format!("flocksweep-{}", job_name_part(&sweep.name))),
        spec: out.join("spec.toml"),
        out,
        script_dir,
        logs,
        flocksweep,
    })
}

/// Submits the array and, depending on it, the merge (or planning) job, and prints their ids
/// and how to follow them.
fn submit(plan: &Plan, array_path: &Path, merge_path: &Path) -> anyhow::Result<()> {
    let array_id = sbatch(&[], array_path)?;
    println!("array {array_id}");
    let dependency = format!("--dependency=afterok:{array_id}");
    let merge_id = match sbatch(&[&dependency], merge_path) {
        Ok(id) => id,
        Err(e) => {
            eprintln!(
                "the array job {array_id} is submitted; submit the merge by hand: sbatch {dependency} {}",
                shell_quote(&merge_path.display().to_string())
            );
            return Err(e);
        }
    };
    println!(
        "{} {merge_id}",
        if plan.level.is_some() {
            "plan"
        } else {
            "merge"
        }
    );
    eprintln!("check them with: squeue -j {array_id},{merge_id}");
    eprintln!(
        "progress:        flocksweep status {}",
        shell_quote(&plan.out.display().to_string())
    );
    eprintln!(
        "logs:            {}",
        shell_quote(&plan.logs.display().to_string())
    );
    Ok(())
}

/// The task count to use: at most one task per job, and array indices `0..N-1` below
/// `max_array_size`. The note says why the request was lowered.
fn clamp_tasks(requested: u32, jobs: u64, max_array_size: u32) -> (u32, Option<String>) {
    let mut tasks = requested;
    let mut notes = Vec::new();
    if u64::from(tasks) > jobs {
        tasks = jobs.max(1) as u32;
        notes.push(format!(
            "--tasks {requested} is more than the {jobs} jobs of the sweep: using {tasks} tasks"
        ));
    }
    if tasks > max_array_size {
        notes.push(format!(
            "--tasks {tasks} needs array indices up to {}, but MaxArraySize is {max_array_size}: \
             using {max_array_size} tasks of more jobs each (pass --max-array-size if the \
             cluster allows more)",
            tasks - 1
        ));
        tasks = max_array_size;
    }
    (tasks, (!notes.is_empty()).then(|| notes.join("; ")))
}

/// The `#SBATCH` lines both scripts share.
fn common_directives(plan: &Plan, lines: &mut Vec<String>) {
    if let Some(p) = &plan.partition {
        lines.push(format!("#SBATCH --partition={p}"));
    }
    if let Some(t) = &plan.time {
        lines.push(format!("#SBATCH --time={t}"));
    }
    if let Some(m) = &plan.mem {
        lines.push(format!("#SBATCH --mem={m}"));
    }
}

/// The array script: task `i` runs shard `i+1` of `N`.
fn array_script(plan: &Plan) -> String {
    let mut lines = vec![
        "#!/bin/bash".to_string(),
        match plan.level {
            None => format!(
                "# Written by `flocksweep slurm` for sweep {:?}: {} jobs in {} array tasks.",
                plan.sweep_name, plan.job_count, plan.tasks
            ),
            Some((level, levels)) => format!(
                "# Written by `flocksweep slurm` for sweep {:?}: level {level} of {levels}, {} jobs in {} array tasks.",
                plan.sweep_name, plan.job_count, plan.tasks
            ),
        },
        format!("#SBATCH --job-name={}", plan.job_name),
        format!("#SBATCH --array=0-{}", plan.tasks - 1),
        format!("#SBATCH --cpus-per-task={}", plan.cpus_per_task),
        format!(
            "#SBATCH --output={}",
            plan.logs.join("%x-%A_%a.out").display()
        ),
    ];
    common_directives(plan, &mut lines);
    let sweep = format!(
        "{} sweep {} --out {} --progress counter --no-plot{}",
        shell_quote(&plan.flocksweep.display().to_string()),
        shell_quote(&plan.spec.display().to_string()),
        shell_quote(&plan.out.display().to_string()),
        if plan.level.is_some() {
            " --one-level"
        } else {
            ""
        }
    );
    let body = format!(
        r#"
# Each task runs one shard of the sweep: flocksweep takes the shard from SLURM_ARRAY_TASK_ID and
# SLURM_ARRAY_TASK_COUNT (or _MIN/_MAX) and its thread count from SLURM_CPUS_PER_TASK. It runs
# the copy of the spec in the output folder, so every task sees the same spec.
#
# Resuming: submitting this script again (sbatch array.sbatch, or `flocksweep slurm ... --submit`)
# skips every job already saved in the output folder's parts/ and runs only the rest.

# scancel and the time limit send SIGTERM to flocksweep, which lets its running jobs finish and
# saves them. This trap keeps the shell waiting for that instead of dying first (Slurm would then
# kill flocksweep before it saved anything).
trap ':' TERM INT

echo "flocksweep: task ${{SLURM_ARRAY_TASK_ID:-?}} of job ${{SLURM_ARRAY_JOB_ID:-?}} on $(hostname)"
{sweep}
rc=$?

# Exit codes: 0 every job of the shard done; 3 done, but some jobs failed; 2 bad input;
# 130 interrupted (finished jobs are saved); anything else an unexpected failure.
# Failed jobs are results too (runs.parquet records them in its status column), so exit 3 is
# reported as success: the merge job (--dependency=afterok) then runs. Every other non-zero
# code fails the task and holds the merge back until the array has been submitted again.
if [ "$rc" -eq 3 ]; then
    echo "flocksweep: some jobs of this shard failed; they are recorded (exit 3 reported as 0)" >&2
    exit 0
fi
exit "$rc"
"#
    );
    lines.join("\n") + "\n" + &body
}

/// The planning job of a refining sweep, submitted with `--dependency=afterok:<array job>`.
fn plan_script(plan: &Plan, replan: &str) -> String {
    let (level, levels) = plan.level.expect("a refining sweep");
    let mut lines = vec![
        "#!/bin/bash".to_string(),
        format!(
            "# Written by `flocksweep slurm` for sweep {:?}: plans the level after level {level} of {levels}.",
            plan.sweep_name
        ),
        format!("#SBATCH --job-name={}-plan", plan.job_name),
        "#SBATCH --cpus-per-task=1".to_string(),
        format!("#SBATCH --output={}", plan.logs.join("%x-%j.out").display()),
    ];
    common_directives(plan, &mut lines);
    let body = format!(
        r#"
# Submitted with --dependency=afterok:<array job id>, so it runs once every array task of the
# level exited 0. `flocksweep slurm` reads every finished job of the folder: when every level is
# done it writes runs.parquet, summary.parquet and mesh.parquet; otherwise it decides the next
# level (or the same one, if jobs of it are missing), rewrites array.sbatch and this script,
# and submits them.
{replan}
"#
    );
    lines.join("\n") + "\n" + &body
}

/// The `flocksweep slurm` command line that the planning job runs: the same options, on the
/// output folder's spec.
fn replan_command(args: &SlurmArgs, out: &Path, script_dir: &Path, exe: &Path) -> String {
    let q = |p: &Path| shell_quote(&p.display().to_string());
    let mut cmd = format!(
        "exec {} slurm {} --out {} --script-dir {} --tasks {} --cpus-per-task {} --flocksweep {}",
        q(exe),
        q(&out.join("spec.toml")),
        q(out),
        q(script_dir),
        args.tasks,
        args.cpus_per_task,
        q(exe)
    );
    for (flag, value) in [
        ("--partition", &args.partition),
        ("--time", &args.time),
        ("--mem", &args.mem),
        ("--job-name", &args.job_name),
    ] {
        if let Some(v) = value {
            cmd.push_str(&format!(" {flag} {}", shell_quote(v)));
        }
    }
    if let Some(m) = args.max_array_size {
        cmd.push_str(&format!(" --max-array-size {m}"));
    }
    cmd + " --submit"
}

/// The merge script, submitted with `--dependency=afterok:<array job>`; for a refining sweep,
/// the planning script.
fn merge_script(plan: &Plan) -> String {
    if let Some(replan) = &plan.replan {
        return plan_script(plan, replan);
    }
    let mut lines = vec![
        "#!/bin/bash".to_string(),
        format!(
            "# Written by `flocksweep slurm` for sweep {:?}: merges the {} array tasks.",
            plan.sweep_name, plan.tasks
        ),
        format!("#SBATCH --job-name={}-merge", plan.job_name),
        "#SBATCH --cpus-per-task=1".to_string(),
        format!("#SBATCH --output={}", plan.logs.join("%x-%j.out").display()),
    ];
    common_directives(plan, &mut lines);
    let merge = format!(
        "exec {} merge {}",
        shell_quote(&plan.flocksweep.display().to_string()),
        shell_quote(&plan.out.display().to_string()),
    );
    let body = format!(
        r#"
# Submitted with --dependency=afterok:<array job id>, so it runs once every array task exited 0.
# flocksweep merge checks that every job of the spec is present exactly once and writes
# runs.parquet and summary.parquet. Exit 3: jobs are missing (listed in the log; nothing is
# written: submit array.sbatch again, then this script) or some jobs failed (the files are
# written and record them).
{merge}
"#
    );
    lines.join("\n") + "\n" + &body
}

/// Submits `script` with sbatch and returns its job id.
fn sbatch(extra: &[&str], script: &Path) -> anyhow::Result<String> {
    let output = Command::new("sbatch")
        .arg("--parsable")
        .args(extra)
        .arg(script)
        .output()
        .with_context(|| {
            format!(
                "cannot run sbatch (is this a Slurm login node?); submit {} by hand",
                script.display()
            )
        })?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    if !output.status.success() {
        return Err(anyhow!(
            "sbatch {} failed ({}): {}",
            script.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        ));
    }
    parse_job_id(&stdout).ok_or_else(|| {
        anyhow!(
            "sbatch {}: cannot read a job id from its output {:?}",
            script.display(),
            stdout.trim()
        )
    })
}

/// The job id in `sbatch --parsable` output: `ID` or `ID;CLUSTER`.
fn parse_job_id(stdout: &str) -> Option<String> {
    let line = stdout.lines().map(str::trim).rfind(|l| !l.is_empty())?;
    let id = line.split(';').next()?.trim();
    (!id.is_empty() && id.bytes().all(|b| b.is_ascii_digit())).then(|| id.to_string())
}

/// MaxArraySize from `scontrol show config`, where scontrol runs.
fn cluster_max_array_size() -> Option<u32> {
    let output = Command::new("scontrol")
        .args(["show", "config"])
        .output()
        .ok()?;
    output
        .status
        .success()
        .then(|| max_array_size_in(&String::from_utf8_lossy(&output.stdout)))?
}

/// Reads `MaxArraySize = N` from `scontrol show config` output.
fn max_array_size_in(config: &str) -> Option<u32> {
    config.lines().find_map(|line| {
        let (key, value) = line.split_once('=')?;
        (key.trim() == "MaxArraySize")
            .then(|| value.trim().parse().ok())?
            .filter(|&n| n > 0)
    })
}

/// Quotes `text` for bash when it needs it (`shlex`; a path or flag value holds no NUL byte,
/// the one thing it refuses to quote).
pub(crate) fn shell_quote(text: &str) -> String {
    shlex::try_quote(text)
        .map(|quoted| quoted.into_owned())
        .unwrap_or_else(|_| panic!("a NUL byte in a shell word: {text:?}"))
}

/// The part of a sweep name that is safe in a Slurm job name.
fn job_name_part(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A flag value that goes into an `#SBATCH` line as is.
fn check_word(flag: &str, value: &str) -> anyhow::Result<()> {
    if value.is_empty() || value.chars().any(|c| c.is_whitespace() || c == '#') {
        return Err(bad(anyhow!(
            "{flag} {value:?}: give one word without spaces or '#'"
        )));
    }
    Ok(())
}

/// A path that goes into an `#SBATCH --output` line, where sbatch neither unquotes nor allows
/// `%` other than its own patterns.
fn check_path(path: &Path) -> anyhow::Result<()> {
    let text = path.display().to_string();
    if text
        .chars()
        .any(|c| c.is_whitespace() || "%\"'\\".contains(c))
    {
        return Err(bad(anyhow!(
            "{text}: the Slurm scripts need a path without spaces, quotes or '%'; pass another --out or --script-dir"
        )));
    }
    Ok(())
}

fn absolute(path: &Path) -> anyhow::Result<PathBuf> {
    std::path::absolute(path)
        .with_context(|| format!("{}: cannot make the path absolute", path.display()))
}

fn write_script(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text)
        .with_context(|| format!("cannot write {}", path.display()))
        .map_err(bad)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
            .with_context(|| format!("cannot make {} executable", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> Plan {
        Plan {
            sweep_name: "quick".into(),
            job_count: 480,
            tasks: 16,
            cpus_per_task: 4,
            partition: Some("short".into()),
            time: Some("2:00:00".into()),
            mem: None,
            job_name: "flocksweep-quick".into(),
            spec: "/scratch/q/spec.toml".into(),
            out: "/scratch/q".into(),
            script_dir: "/scratch/q/slurm".into(),
            logs: "/scratch/q/slurm/logs".into(),
            flocksweep: "/opt/bin/flocksweep".into(),
            level: None,
            replan: None,
        }
    }

    fn directives(script: &str) -> Vec<&str> {
        script
            .lines()
            .filter(|l| l.starts_with("#SBATCH"))
            .collect()
    }

    #[test]
    fn array_script_has_the_directives_and_the_shard_command() {
        let script = array_script(&plan());
        assert!(script.starts_with("#!/bin/bash\n"));
        assert_eq!(
            directives(&script),
            [
                "#SBATCH --job-name=flocksweep-quick",
                "#SBATCH --array=0-15",
                "#SBATCH --cpus-per-task=4",
                "#SBATCH --output=/scratch/q/slurm/logs/%x-%A_%a.out",
                "#SBATCH --partition=short",
                "#SBATCH --time=2:00:00",
            ]
        );
        assert!(script.contains(
            "\n/opt/bin/flocksweep sweep /scratch/q/spec.toml --out /scratch/q --progress counter --no-plot\n"
        ));
        assert!(script.contains("if [ \"$rc\" -eq 3 ]; then"));
        assert!(script.contains("trap ':' TERM INT"));
        // No #SBATCH line may follow a command: sbatch stops reading them there.
        let lines: Vec<&str> = script.lines().collect();
        let first_command = lines
            .iter()
            .position(|l| !l.is_empty() && !l.starts_with('#'))
            .unwrap();
        let last_directive = lines
            .iter()
            .rposition(|l| l.starts_with("#SBATCH"))
            .unwrap();
        assert!(last_directive < first_command);
    }

    #[test]
    fn merge_script_runs_merge_on_the_output_folder() {
        let mut p = plan();
        p.partition = None;
        p.time = None;
        p.mem = Some("4G".into());
        let script = merge_script(&p);
        assert_eq!(
            directives(&script),
            [
                "#SBATCH --job-name=flocksweep-quick-merge",
                "#SBATCH --cpus-per-task=1",
                "#SBATCH --output=/scratch/q/slurm/logs/%x-%j.out",
                "#SBATCH --mem=4G",
            ]
        );
        assert!(script.contains("\nexec /opt/bin/flocksweep merge /scratch/q\n"));
    }

    /// The words bash reads from `text`, as `printf '%s\n'` prints them.
    fn bash_words(text: &str) -> Vec<String> {
        let out = std::process::Command::new("bash")
            .arg("-c")
            .arg(format!("printf '%s\\n' {text}"))
            .output()
            .unwrap();
        String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .map(String::from)
            .collect()
    }

    #[test]
    fn odd_paths_are_quoted_for_bash() {
        let mut p = plan();
        p.flocksweep = "/home/o'neil/bin/flocksweep".into();
        let script = array_script(&p);
        let line = script.lines().find(|l| l.contains("neil")).unwrap();
        let quoted = line.split(" sweep ").next().unwrap().trim();
        assert_eq!(bash_words(quoted), ["/home/o'neil/bin/flocksweep"]);
        assert_eq!(shell_quote("/a/b-c_d.e"), "/a/b-c_d.e");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote(""), "''");
        assert!(check_path(Path::new("/a b/c")).is_err());
        assert!(check_path(Path::new("/a/100%")).is_err());
        assert!(check_path(Path::new("/scratch/q/slurm/logs")).is_ok());
        assert!(check_word("--time", "1:00:00").is_ok());
        assert!(check_word("--time", "1:00 #x").is_err());
        assert_eq!(job_name_part("K–r sweep"), "K_r_sweep");
    }

    #[test]
    fn tasks_are_clamped_to_the_jobs_and_the_array_size() {
        assert_eq!(clamp_tasks(4, 12, 1001), (4, None));
        let (tasks, note) = clamp_tasks(50, 12, 1001);
        assert_eq!(tasks, 12);
        assert!(note.unwrap().contains("12 jobs"));
        assert_eq!(clamp_tasks(1001, 100_000, 1001), (1001, None));
        let (tasks, note) = clamp_tasks(5000, 100_000, 1001);
        assert_eq!(tasks, 1001);
        assert!(note.unwrap().contains("MaxArraySize is 1001"));
        let (tasks, _) = clamp_tasks(5000, 2000, 1001);
        assert_eq!(tasks, 1001);
        assert_eq!(clamp_tasks(3, 0, 1001).0, 1);
    }

    #[test]
    fn job_ids_are_read_from_parsable_output() {
        assert_eq!(parse_job_id("1234\n"), Some("1234".into()));
        assert_eq!(parse_job_id("1234;cluster1\n"), Some("1234".into()));
        assert_eq!(parse_job_id("sbatch: warning: x\n56\n"), Some("56".into()));
        assert_eq!(parse_job_id("Submitted batch job 7\n"), None);
        assert_eq!(parse_job_id(""), None);
    }

    #[test]
    fn max_array_size_is_read_from_scontrol() {
        let config = "MaxArraySize            = 40001\nMaxJobCount             = 10000\n";
        assert_eq!(max_array_size_in(config), Some(40001));
        assert_eq!(max_array_size_in("MaxJobCount = 10\n"), None);
    }
}
