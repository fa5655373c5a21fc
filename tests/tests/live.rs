//! A sweep watched while it runs: the progress file counts jobs between checkpoints, `status`
//! reads it only while the run's lock is live, and every front end prints one time left.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{binary, flocksweep, ok, rows_in_parts, stdout_of, write_spec};
use crate::serve::Server;

/// 2 × 3 points × 20 realizations of N = 200 to t = 100: about 10 s on 2 cores.
const SLOW: &str = r#"
version = 1
name = "live"
seed = 11
realizations = 20
[model]
n = 200
t_end = 100.0
[grid]
k = [0.5, 1.5]
r = [1.0, 2.0, 4.0]
"#;

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) on the PID of a child this test spawned and has not yet reaped.
    assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
}

/// The running shard's progress record, if its file is there and whole.
fn progress(out: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(out.join("progress-all.json")).ok()?;
    serde_json::from_str(&text).ok()
}

fn status(out: &Path) -> String {
    stdout_of(&ok(flocksweep().arg("status").arg(out)))
}

/// The number before `what` in `text` ("12/120 jobs done" → 12 for "/").
fn number_before(text: &str, what: &str) -> u64 {
    let at = text
        .find(what)
        .unwrap_or_else(|| panic!("no {what:?} in {text}"));
    let digits: String = text[..at]
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_digit())
        .collect();
    digits.chars().rev().collect::<String>().parse().unwrap()
}

#[test]
fn status_counts_the_jobs_a_running_sweep_has_not_yet_checkpointed() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_spec(dir.path(), "live", SLOW);
    let out = dir.path().join("out");
    // A regular checkpoint every 600 s, after the early first one.
    let mut child = Command::new(binary())
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--progress", "none", "--no-plot", "--threads", "2"])
        .args(["--checkpoint-every", "600", "--batch-size", "100000"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the early checkpoint, then for jobs finished after it: with the next
    // checkpoint 600 s away, they stay unsaved while the run is paused.
    let start = Instant::now();
    let unsaved = loop {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before the test saw unsaved jobs"
        );
        assert!(start.elapsed() < Duration::from_secs(300), "no progress");
        if rows_in_parts(&out) > 0
            && let Some(p) = progress(&out)
            && p["unsaved"].as_u64() > Some(0)
            && p["saved"].as_u64() > Some(0)
        {
            signal(&child, libc::SIGSTOP);
            // The record the paused run wrote last.
            break progress(&out).unwrap();
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let saved = rows_in_parts(&out) as u64;
    let text = status(&out);
    let done = number_before(&text, "/120 jobs done");
    let pending = unsaved["unsaved"].as_u64().unwrap();
    assert_eq!(done, saved + pending, "{text}\n{unsaved}");
    assert!(
        text.contains(&format!(
            "of them {pending} finished since the running shard's last checkpoint"
        )),
        "{text}"
    );
    assert!(text.contains("the running shard's own rate"), "{text}");
    // Killed, the run's progress file stays behind, and counts for nothing.
    signal(&child, libc::SIGKILL);
    child.wait().unwrap();
    assert!(out.join("progress-all.json").is_file());
    let text = status(&out);
    assert_eq!(number_before(&text, "/120 jobs done"), saved, "{text}");
    assert!(
        !text.contains("since the running shard's last checkpoint"),
        "{text}"
    );
    // A resume ignores it, finishes, and removes it.
    ok(flocksweep()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--progress", "none", "--no-plot", "--threads", "2"]));
    assert!(!out.join("progress-all.json").exists());
    assert!(status(&out).contains("120/120 jobs done"));
}

/// A reduced Fig. 5: 17 × 17, N = 20, t = 10.
const PLANE: &str = r#"
version = 1
name = "levels"
seed = 5
realizations = 2
[model]
n = 20
t_end = 10.0
[grid]
r = { linspace = [0.5, 5.0, 17] }
k = { linspace = [0.0, 2.0, 17] }
"#;

/// [`PLANE`] refined in levels 0 to 2.
const REFINE: &str = r#"
[refine]
axes = ["k", "r"]
levels = 2
[[refine.on]]
obs = "clusters"
delta = 1.0
"#;

/// `status`'s and `plan DIR`'s time-left line of `out`, and the time left `serve` shows for
/// sweep `id` of its folder (`eta`, `0 (every job is done)` where its `eta_s` is 0).
fn time_left_lines(out: &Path, server: &Server, id: &str) -> (String, String, String) {
    let line = |text: String| {
        text.lines()
            .find_map(|l| {
                l.split_once("estimated time left: ")
                    .map(|(_, t)| t.to_string())
            })
            .unwrap_or_else(|| panic!("no time left in {text}"))
    };
    let plan = stdout_of(&ok(flocksweep().args(["plan", "--no-calibrate"]).arg(out)));
    // Its id is the folder's path under the root served; a new folder is listed at the
    // index's next scan (every 2 s).
    let start = Instant::now();
    let row = loop {
        let rows = server.json("/api/sweeps");
        let found = rows["sweeps"].as_array().unwrap().iter().find(|r| {
            r["id"]
                .as_str()
                .is_some_and(|i| i.rsplit('/').next() == Some(id))
        });
        match found {
            Some(row) => break row.clone(),
            None if start.elapsed() < Duration::from_secs(10) => {
                std::thread::sleep(Duration::from_millis(200))
            }
            None => panic!("no sweep {id} in {rows}"),
        }
    };
    let served = match row["eta_s"].as_f64() {
        Some(0.0) => "0 (every job is done)".to_string(),
        _ => row["eta"].as_str().unwrap_or("-").to_string(),
    };
    (line(status(out)), line(plan), served)
}

/// The time itself, without what `status` says of it in parentheses.
fn time_of(line: &str) -> &str {
    if line.starts_with("0 (") {
        line
    } else {
        line.split(' ').next().unwrap()
    }
}

#[test]
fn status_plan_dir_and_serve_say_one_time_left_on_a_part_done_a_level_done_and_a_finished_folder() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = |spec: &Path, out: &Path, extra: &[&str]| {
        ok(flocksweep()
            .arg("sweep")
            .arg(spec)
            .arg("--out")
            .arg(out)
            .args(["--progress", "none", "--no-plot", "--threads", "2"])
            .args(extra));
    };
    // `serve` over the folders made below, with a token of its own.
    // (Its cache may not lie inside the folder it serves.)
    let cache = tempfile::tempdir().unwrap();
    let server = Server::start(
        &[dir.path()],
        &cache.path().join("cache"),
        &["--token", "t0ken"],
    );
    // A plain folder, half done: one shard of two.
    let plain = write_spec(dir.path(), "plain", PLANE);
    let half = dir.path().join("half");
    sweep(&plain, &half, &["--shard", "1/2"]);
    let (status_says, plan_says, serve_says) = time_left_lines(&half, &server, "half");
    assert_eq!(status_says, plan_says);
    assert_eq!(time_of(&status_says), serve_says);
    assert!(
        !status_says.starts_with("0 ") && !status_says.starts_with('-'),
        "{status_says}"
    );

    // A refining folder stopped after level 0: its level 1 and, extrapolated, level 2 left.
    let refining = write_spec(dir.path(), "levels", &format!("{PLANE}{REFINE}"));
    let levels = dir.path().join("levels");
    sweep(&refining, &levels, &["--one-level"]);
    let (status_says, plan_says, serve_says) = time_left_lines(&levels, &server, "levels");
    assert_eq!(status_says, plan_says);
    assert_eq!(time_of(&status_says), serve_says);
    assert!(
        status_says.contains("of the levels after it, extrapolated"),
        "{status_says}"
    );

    // Finished: 0 in both.
    sweep(&refining, &levels, &[]);
    let (status_says, plan_says, serve_says) = time_left_lines(&levels, &server, "levels");
    assert_eq!(status_says, "0 (every job is done)");
    assert_eq!(plan_says, status_says);
    assert_eq!(serve_says, status_says);
}
