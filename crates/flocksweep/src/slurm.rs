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
use flocksweep_sweep::exec::resume::{Prepared, prepare_output};

use flocksweep_sweep::folder::finalize::{MergeError, RunInfo, collect_records, merge};
use flocksweep_sweep::refine::mesh::plan as refine_plan;

use crate::exit::{self, bad};
use crate::tool_info;
use flocksweep_sweep::exec::frontend::default_out;
use flocksweep_sweep::exec::slurm::{
    SlurmPlan, array_script, clamp_tasks, job_name_part, max_array_size_in, merge_script,
    parse_job_id, shell_quote,
};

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
    let records = if dir.join(flocksweep_sweep::folder::SPEC_FILE).exists() {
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
) -> anyhow::Result<SlurmPlan> {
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
    Ok(SlurmPlan {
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
        spec: out.join(flocksweep_sweep::folder::SPEC_FILE),
        out,
        script_dir,
        logs,
        flocksweep,
    })
}

/// Submits the array and, depending on it, the merge (or planning) job, and prints their ids
/// and how to follow them.
fn submit(plan: &SlurmPlan, array_path: &Path, merge_path: &Path) -> anyhow::Result<()> {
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

/// The `flocksweep slurm` command line that the planning job runs: the same options, on the
/// output folder's spec.
fn replan_command(args: &SlurmArgs, out: &Path, script_dir: &Path, exe: &Path) -> String {
    let q = |p: &Path| shell_quote(&p.display().to_string());
    let mut cmd = format!(
        "exec {} slurm {} --out {} --script-dir {} --tasks {} --cpus-per-task {} --flocksweep {}",
        q(exe),
        q(&out.join(flocksweep_sweep::folder::SPEC_FILE)),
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

    #[test]
    fn flag_values_that_sbatch_would_misread_are_refused() {
        assert!(check_path(Path::new("/a b/c")).is_err());
        assert!(check_path(Path::new("/a/100%")).is_err());
        assert!(check_path(Path::new("/scratch/q/slurm/logs")).is_ok());
        assert!(check_word("--time", "1:00:00").is_ok());
        assert!(check_word("--time", "1:00 #x").is_err());
    }
}
