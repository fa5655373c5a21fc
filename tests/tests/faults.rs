//! Trust under faults, end to end: the folder lock, the memory guard, parts of another sweep,
//! and the kill -9 soak. (The real full disk and read-only folder need a mount: they are in
//! `.ci/faults-check.sh`.)

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use assert_cmd::assert::OutputAssertExt;

use crate::common::{binary, exits, flocksweep, ok, stderr_of, stdout_of, table, write_spec};

/// 300 small jobs (a few ms each): many restarts fit in a few seconds.
const SOAK: &str = r#"
version = 1
name = "soak"
seed = 11
realizations = 6
[model]
n = 40
t_end = 10.0
[grid]
r = { linspace = [0.5, 4.0, 10] }
k = [0.2, 0.6, 1.0, 1.4, 1.8]
"#;

/// 160 jobs of about 15 ms: a sweep that runs a few seconds on one thread.
const SLOW: &str = r#"
version = 1
name = "slow"
seed = 5
realizations = 4
[model]
n = 80
t_end = 20.0
[grid]
r = { linspace = [0.5, 4.0, 8] }
k = [0.2, 0.6, 1.0, 1.4, 1.8]
"#;

fn spawn(args: &[&str], spec: &Path, out: &Path) -> Child {
    Command::new(binary())
        .arg("sweep")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args([
            "--progress",
            "none",
            "--no-plot",
            "--checkpoint-every",
            "0.05",
        ])
        .args(args)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_CPUS_PER_TASK")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Runs a sweep to the end (exit 0) and returns its stderr.
fn run_to_end(spec: &Path, out: &Path) -> String {
    let output = spawn(&["--threads", "2", "--batch-size", "8"], spec, out)
        .wait_with_output()
        .unwrap();
    stderr_of(&output.assert().success())
}

/// Both final files, value for value, without the timing column.
fn results(dir: &Path) -> Vec<std::collections::BTreeMap<String, Vec<String>>> {
    ["runs.parquet", "summary.parquet"]
        .iter()
        .map(|f| {
            let mut t = table(&dir.join(f));
            t.remove("wall_s");
            t
        })
        .collect()
}

/// Waits (up to 60 s) until `path` exists.
fn wait_for(path: &Path) {
    let start = Instant::now();
    while !path.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "{path:?} never appeared"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The soak: SIGKILL at random instants, each restart running a random share of the jobs;
/// after every completed round the final files equal the uninterrupted run's value for value.
/// `FLOCKSWEEP_SOAK_KILLS` kills (default 20; the issue's full soak is 50).
#[test]
fn a_sweep_killed_at_random_instants_ends_identical_to_an_uninterrupted_one() {
    let want: usize = std::env::var("FLOCKSWEEP_SOAK_KILLS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "soak", SOAK);
    let reference = dir.path().join("reference");
    run_to_end(&spec, &reference);
    let expected = results(&reference);

    let mut state = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
        ^ u64::from(std::process::id());
    eprintln!("soak seed {state}");
    let (mut kills, mut rounds) = (0, 0);
    let mut delays = Vec::new();
    while kills < want {
        let out = dir.path().join(format!("round-{rounds}"));
        loop {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let delay = Duration::from_millis(5 + (state >> 33) % 300);
            let threads = 1 + (state >> 20) % 2;
            let mut child = spawn(
                &["--threads", &threads.to_string(), "--batch-size", "4"],
                &spec,
                &out,
            );
            std::thread::sleep(delay);
            if child.try_wait().unwrap().is_some() {
                let output = child.wait_with_output().unwrap();
                output.assert().success();
                break;
            }
            child.kill().unwrap(); // SIGKILL
            child.wait().unwrap();
            kills += 1;
            delays.push(delay.as_millis());
        }
        // Finish the round if the last start did not (it did when the loop broke on exit).
        if !out.join("runs.parquet").exists() {
            run_to_end(&spec, &out);
        }
        assert_eq!(results(&out), expected, "round {rounds} differs");
        assert!(
            !out.join(".lock-all").exists(),
            "the lock is removed at the end"
        );
        rounds += 1;
    }
    eprintln!("soak: {kills} kills over {rounds} rounds, identical results; delays ms {delays:?}");
}

#[test]
fn a_second_sweep_or_merge_on_a_running_folder_is_refused_naming_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "slow", SLOW);
    let out = dir.path().join("out");
    let mut first = spawn(&["--threads", "1", "--batch-size", "4"], &spec, &out);
    wait_for(&out.join(".lock-all"));
    let started = Instant::now();
    let refused = exits(
        flocksweep()
            .arg("sweep")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .args(["--progress", "none", "--no-plot"]),
        2,
    );
    let took = started.elapsed();
    let err = stderr_of(&refused);
    let host = gethostname();
    assert!(err.contains(&format!("pid {}", first.id())), "{err}");
    assert!(err.contains(&format!("host {host}")), "{err}");
    assert!(err.contains("another flocksweep sweep is running"), "{err}");
    eprintln!(
        "a locked folder was refused in {:.1} ms",
        took.as_secs_f64() * 1e3
    );
    let merge = exits(flocksweep().arg("merge").arg(&out), 2);
    assert!(
        stderr_of(&merge).contains(&format!("pid {}", first.id())),
        "{}",
        stderr_of(&merge)
    );
    // --force would move the folder away under the running sweep: refused too.
    let force = exits(
        flocksweep()
            .arg("sweep")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .args(["--progress", "none", "--no-plot", "--force"]),
        2,
    );
    assert!(
        stderr_of(&force).contains("cannot be moved aside"),
        "{}",
        stderr_of(&force)
    );
    assert!(out.exists() && first.try_wait().unwrap().is_none());

    // Killed: its lock stays, and the next sweep takes it over with a note and finishes.
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(out.join(".lock-all").exists());
    let err = run_to_end(&spec, &out);
    assert!(err.contains("took over the lock"), "{err}");
    assert!(!out.join(".lock-all").exists());
}

#[test]
fn shards_of_one_folder_run_at_once_and_a_second_copy_of_a_shard_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "slow", SLOW);
    let out = dir.path().join("out");
    let one = spawn(&["--threads", "1", "--shard", "1/2"], &spec, &out);
    wait_for(&out.join(".lock-s0001of0002"));
    let two = spawn(&["--threads", "1", "--shard", "2/2"], &spec, &out);
    wait_for(&out.join(".lock-s0002of0002"));
    let again = exits(
        flocksweep()
            .arg("sweep")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .args(["--progress", "none", "--no-plot", "--shard", "2/2"]),
        2,
    );
    assert!(
        stderr_of(&again).contains(&format!("pid {}", two.id())),
        "{}",
        stderr_of(&again)
    );
    for child in [one, two] {
        child.wait_with_output().unwrap().assert().success();
    }
    ok(flocksweep().arg("merge").arg(&out));
    let whole = dir.path().join("whole");
    run_to_end(&spec, &whole);
    assert_eq!(results(&out), results(&whole));
}

fn gethostname() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: gethostname(2) writes at most `buf.len()` bytes into the buffer.
    let rc = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    assert_eq!(rc, 0);
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    String::from_utf8_lossy(&buf[..end]).into_owned()
}

/// The issue's mistyped spec: N = 3·10⁶ at the default L = 10.
const HUGE: &str = r#"
version = 1
name = "huge"
realizations = 1
[model]
n = 3000000
[grid]
r = [1.0, 2.0]
"#;

#[test]
fn a_job_over_the_memory_budget_is_refused_up_front_naming_n_l_r_and_the_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "huge", HUGE);
    let out = dir.path().join("out");
    let started = Instant::now();
    let refused = exits(
        flocksweep()
            .arg("sweep")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .args(["--progress", "none", "--max-memory", "24G"]),
        2,
    );
    let took = started.elapsed();
    let err = stderr_of(&refused);
    assert!(err.contains("huge.toml"), "{err}");
    assert!(err.contains("n = 3000000, l = 10, r = 2"), "{err}");
    assert!(err.contains("peak memory about"), "{err}");
    assert!(err.contains("24.000 GB"), "{err}");
    assert!(!out.exists(), "nothing is written");
    eprintln!("refused in {:.1} ms: {err}", took.as_secs_f64() * 1e3);

    // The same for one run, and plan shows the largest job against the budget.
    let run = exits(
        flocksweep()
            .args(["run", "--n", "3000000", "--max-memory", "8G", "--out"])
            .arg(dir.path().join("run")),
        2,
    );
    assert!(
        stderr_of(&run).contains("n = 3000000, l = 10, r = 2"),
        "{}",
        stderr_of(&run)
    );
    assert!(!dir.path().join("run").exists());
    let plan =
        ok(flocksweep()
            .arg("plan")
            .arg(&spec)
            .args(["--no-calibrate", "--max-memory", "24G"]));
    let text = stdout_of(&plan);
    assert!(
        text.contains("largest job: n = 3000000, l = 10, r = 2"),
        "{text}"
    );
    assert!(text.contains("OVER"), "{text}");
    // A bad size names the flag.
    let bad = exits(
        flocksweep()
            .arg("sweep")
            .arg(&spec)
            .args(["--max-memory", "lots"]),
        2,
    );
    assert!(
        stderr_of(&bad).contains("--max-memory"),
        "{}",
        stderr_of(&bad)
    );
}

/// Peak resident memory of a finished child in bytes, from wait4(2).
fn wait_peak_rss(child: &Child) -> (i32, u64) {
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value for wait4 to overwrite.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: wait4 on the pid of our own unreaped child, with valid out-pointers.
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as i32);
    (libc::WEXITSTATUS(status), usage.ru_maxrss as u64 * 1024)
}

#[test]
// The child is reaped by wait4(2) in `wait_peak_rss`, which std's lint cannot see.
#[allow(clippy::zombie_processes)]
fn the_memory_estimate_bounds_a_dense_jobs_real_peak_and_is_not_far_above_it() {
    // 20,000 agents in a 10 × 10 box with r = 0.7: ~310 neighbours each, ~3·10⁶ edges, below
    // the 2²² above which λ2 is matrix-free, so G0's edges are stored as the estimate counts.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let child = Command::new(binary())
        .args([
            "run", "--n", "20000", "--l", "10", "--r", "0.7", "--t-end", "0.02", "--out",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (code, peak) = wait_peak_rss(&child);
    assert_eq!(code, 0);
    let p = flocksweep_model::Params {
        n_agents: 20_000,
        box_side: 10.0,
        radius: 0.7,
        t_end: 0.02,
        ..flocksweep_model::Params::paper_defaults()
    };
    let est = flocksweep_sweep::exec::estimate::JobEstimate::of(&p);
    eprintln!(
        "dense job: real peak {:.1} MB, estimate {:.1} MB",
        peak as f64 / 1e6,
        est.peak_bytes / 1e6
    );
    assert!(
        est.peak_bytes >= peak as f64,
        "{est} below the real {peak} bytes"
    );
    assert!(
        est.peak_bytes <= 4.0 * peak as f64,
        "{est} far above the real {peak} bytes"
    );
}

#[test]
fn parts_of_another_sweep_are_refused_by_resume_and_merge_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "soak", SOAK);
    let other = write_spec(dir.path(), "other", &SOAK.replace("seed = 11", "seed = 12"));
    let (out, foreign) = (dir.path().join("out"), dir.path().join("foreign"));
    run_to_end(&spec, &out);
    run_to_end(&other, &foreign);
    let part: PathBuf = std::fs::read_dir(foreign.join("parts"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "parquet"))
        .unwrap();
    let name = part.file_name().unwrap().to_str().unwrap().to_string();
    // Renamed as if it were a later part of this folder's run.
    let copied = out
        .join("parts")
        .join(name.replacen("part-all-", "part-all-9", 1));
    std::fs::copy(&part, &copied).unwrap();
    let before = results(&out);
    for args in [vec!["merge"], vec!["sweep"]] {
        let mut cmd = flocksweep();
        cmd.args(&args);
        if args[0] == "merge" {
            cmd.arg(&out);
        } else {
            cmd.arg(&spec)
                .arg("--out")
                .arg(&out)
                .args(["--progress", "none"]);
        }
        let refused = exits(&mut cmd, 2);
        let err = stderr_of(&refused);
        assert!(err.contains(copied.to_str().unwrap()), "{args:?}: {err}");
        assert!(err.contains("another sweep"), "{args:?}: {err}");
    }
    assert_eq!(results(&out), before, "nothing was rewritten");
    assert!(copied.exists(), "the part is left for the user to move");
}

/// A tmpfs mounted for one test, unmounted (lazily) when dropped.
struct Mount(PathBuf);

impl Mount {
    /// Mounts a tmpfs of `size` on `at`; None when this process may not mount (not root, or
    /// no CAP_SYS_ADMIN). `FLOCKSWEEP_REAL_FAULTS=1` (set by `.ci/faults-check.sh`) makes that
    /// a failure instead of a skip.
    fn tmpfs(at: &Path, size: &str) -> Option<Mount> {
        std::fs::create_dir_all(at).unwrap();
        let status = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(at)
            .stderr(Stdio::piped())
            .output();
        match status {
            Ok(o) if o.status.success() => Some(Mount(at.to_path_buf())),
            other => {
                let why = format!("mount -t tmpfs is not permitted here: {other:?}");
                assert!(
                    std::env::var("FLOCKSWEEP_REAL_FAULTS").as_deref() != Ok("1"),
                    "{why}"
                );
                eprintln!("SKIPPED (needs root and CAP_SYS_ADMIN): {why}");
                None
            }
        }
    }

    fn remount(&self, opts: &str) {
        let ok = Command::new("mount")
            .args(["-o", &format!("remount,{opts}")])
            .arg(&self.0)
            .status()
            .unwrap()
            .success();
        assert!(ok, "remount {opts}");
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
    }
}

/// Hidden (temporary) files anywhere under `dir`, except lock files.
fn temporaries(dir: &Path) -> Vec<PathBuf> {
    crate::common::files_under(dir)
        .into_iter()
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with('.') && !n.starts_with(".lock-"))
        })
        .collect()
}

#[test]
fn a_real_full_disk_stops_the_sweep_cleanly_and_after_freeing_space_it_resumes_identically() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "soak", SOAK);
    let Some(mount) = Mount::tmpfs(&dir.path().join("small"), "400k") else {
        return;
    };
    let out = mount.0.join("out");
    let failed = Command::new(binary())
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args([
            "--progress",
            "none",
            "--no-plot",
            "--threads",
            "2",
            "--batch-size",
            "2",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&failed.stderr).into_owned();
    assert_eq!(failed.status.code(), Some(1), "{err}");
    assert!(err.contains(out.to_str().unwrap()), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));
    assert!(!out.join("runs.parquet").exists() || !out.join("summary.parquet").exists());
    // Every part that is there is whole (status reads each, checking its hash).
    let status = ok(flocksweep().arg("status").arg(&out));
    assert!(
        !crate::common::files_under(&out)
            .iter()
            .any(|p| p.to_string_lossy().ends_with(".corrupt"))
    );
    eprintln!(
        "full disk: {}",
        stdout_of(&status).lines().next().unwrap_or("")
    );

    mount.remount("size=64m");
    run_to_end(&spec, &out);
    let reference = dir.path().join("reference");
    run_to_end(&spec, &reference);
    assert_eq!(results(&out), results(&reference));
}

#[test]
fn a_read_only_output_folder_is_refused_with_exit_2_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "soak", SOAK);
    let Some(mount) = Mount::tmpfs(&dir.path().join("ro"), "16m") else {
        return;
    };
    // A finished sweep on a folder that then turns read-only, and a fresh folder in it.
    let done = mount.0.join("done");
    run_to_end(&spec, &done);
    let before = crate::common::files_under(&done);
    mount.remount("ro");
    for out in [done.clone(), mount.0.join("fresh")] {
        let refused = exits(
            flocksweep()
                .arg("sweep")
                .arg(&spec)
                .arg("--out")
                .arg(&out)
                .args(["--progress", "none", "--no-plot"]),
            2,
        );
        let err = stderr_of(&refused);
        assert!(err.contains(out.to_str().unwrap()), "{err}");
        assert!(err.contains("Read-only file system"), "{err}");
    }
    assert_eq!(crate::common::files_under(&done), before);
    assert!(!mount.0.join("fresh").exists());
}
