//! The scripts of `flocksweep slurm`: an sbatch array whose task `i` of `N` runs shard
//! `i+1/N` of the sweep (`flocksweep sweep` reads `SLURM_ARRAY_TASK_ID` and
//! `SLURM_ARRAY_TASK_COUNT` itself), the dependent merge job, and for a refining sweep the
//! planning job of the next level; and what the front end reads back from Slurm (a job id, the
//! cluster's MaxArraySize). Text only: the front end checks the flags, prepares the folder and
//! runs sbatch.

use std::path::PathBuf;

/// Everything the two scripts say.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmPlan {
    /// The sweep's name.
    pub sweep_name: String,
    /// The jobs the array runs.
    pub job_count: u64,
    /// Array tasks.
    pub tasks: u32,
    /// CPUs per task (the threads of each shard).
    pub cpus_per_task: u32,
    /// `#SBATCH --partition`, if given.
    pub partition: Option<String>,
    /// `#SBATCH --time`, if given.
    pub time: Option<String>,
    /// `#SBATCH --mem`, if given.
    pub mem: Option<String>,
    /// The Slurm job name.
    pub job_name: String,
    /// A refining sweep's level being submitted, and the finest level.
    pub level: Option<(u8, u8)>,
    /// For a refining sweep: the `flocksweep slurm` command the planning job runs.
    pub replan: Option<String>,
    /// The spec the tasks run: the output folder's copy.
    pub spec: PathBuf,
    /// The output folder.
    pub out: PathBuf,
    /// Where the two scripts go.
    pub script_dir: PathBuf,
    /// Where Slurm writes the tasks' logs.
    pub logs: PathBuf,
    /// The flocksweep binary the scripts run.
    pub flocksweep: PathBuf,
}

/// The task count to use: at most one task per job, and array indices `0..N-1` below
/// `max_array_size`. The note says why the request was lowered.
pub fn clamp_tasks(requested: u32, jobs: u64, max_array_size: u32) -> (u32, Option<String>) {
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
pub fn common_directives(plan: &SlurmPlan, lines: &mut Vec<String>) {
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
pub fn array_script(plan: &SlurmPlan) -> String {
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
pub fn plan_script(plan: &SlurmPlan, replan: &str) -> String {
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

/// The merge script, submitted with `--dependency=afterok:<array job>`; for a refining sweep,
/// the planning script.
pub fn merge_script(plan: &SlurmPlan) -> String {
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

/// The job id in `sbatch --parsable` output: `ID` or `ID;CLUSTER`.
pub fn parse_job_id(stdout: &str) -> Option<String> {
    let line = stdout.lines().map(str::trim).rfind(|l| !l.is_empty())?;
    let id = line.split(';').next()?.trim();
    (!id.is_empty() && id.bytes().all(|b| b.is_ascii_digit())).then(|| id.to_string())
}

/// Reads `MaxArraySize = N` from `scontrol show config` output.
pub fn max_array_size_in(config: &str) -> Option<u32> {
    config.lines().find_map(|line| {
        let (key, value) = line.split_once('=')?;
        (key.trim() == "MaxArraySize")
            .then(|| value.trim().parse().ok())?
            .filter(|&n| n > 0)
    })
}

/// Quotes `text` for bash when it needs it (`shlex`; a path or flag value holds no NUL byte,
/// the one thing it refuses to quote).
pub fn shell_quote(text: &str) -> String {
    shlex::try_quote(text)
        .map(|quoted| quoted.into_owned())
        .unwrap_or_else(|_| panic!("a NUL byte in a shell word: {text:?}"))
}

/// The part of a sweep name that is safe in a Slurm job name.
pub fn job_name_part(name: &str) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> SlurmPlan {
        SlurmPlan {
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
        assert_eq!(job_name_part("K–r sweep"), "K_r_sweep");
    }
}
