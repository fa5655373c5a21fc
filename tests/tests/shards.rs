//! Shards: the quick sweep run as 4 shards by hand and merged equals a single run, value for
//! value; merge names missing jobs; status reads a sharded folder.

use assert_cmd::assert::Assert;

use crate::common::{exits, flocksweep, ok, stderr_of, table, without_timing, write_spec};

/// sweeps/quick.toml with t_end cut from 200 to 20 so the test stays quick; the grid, the
/// realizations and the seed are the preset's.
fn quick_spec(dir: &std::path::Path) -> std::path::PathBuf {
    let text =
        std::fs::read_to_string(crate::common::repo_root().join("sweeps/quick.toml")).unwrap();
    assert!(text.contains("t_end = 200.0"));
    write_spec(dir, "quick", &text.replace("t_end = 200.0", "t_end = 20.0"))
}

/// Runs a sweep that must succeed.
fn sweep(args: &[&str], spec: &std::path::Path, out: &std::path::Path) -> Assert {
    ok(flocksweep()
        .arg("sweep")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(["--progress", "none", "--no-plot"])
        .args(args))
}

#[test]
fn four_shards_merged_equal_a_single_run() {
    let dir = tempfile::tempdir().unwrap();
    let spec = quick_spec(dir.path());
    let (single, sharded) = (dir.path().join("single"), dir.path().join("sharded"));
    sweep(&["--threads", "2"], &spec, &single);

    // Three of four shards: merge refuses and names what is missing.
    for i in 1..=3 {
        let out = sweep(
            &["--threads", "1", "--shard", &format!("{i}/4")],
            &spec,
            &sharded,
        );
        let stderr = stderr_of(&out);
        assert!(stderr.contains(&format!("shard {i}/4 done")), "{stderr}");
        assert!(
            !sharded.join("runs.parquet").exists(),
            "a shard must not write the final files"
        );
    }
    let merge = exits(flocksweep().arg("merge").arg(&sharded), 3);
    let stderr = stderr_of(&merge);
    assert!(
        stderr.contains("jobs are missing") && stderr.contains("key "),
        "{stderr}"
    );
    let status = flocksweep().arg("status").arg(&sharded).output().unwrap();
    let text = String::from_utf8_lossy(&status.stdout);
    assert!(
        text.contains("s0001of0004") && text.contains("s0003of0004") && !text.contains("480/480"),
        "{text}"
    );

    // The fourth shard, taken from the Slurm array variables, then the merge.
    let out = ok(flocksweep()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&sharded)
        .args(["--progress", "none", "--no-plot"])
        .env("SLURM_ARRAY_TASK_ID", "3")
        .env("SLURM_ARRAY_TASK_COUNT", "4")
        .env("SLURM_ARRAY_TASK_MIN", "0")
        .env("SLURM_CPUS_PER_TASK", "1"));
    let stderr = stderr_of(&out);
    assert!(stderr.contains("shard 4/4 done"), "{stderr}");
    let files: Vec<String> = std::fs::read_dir(sharded.join("parts"))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .collect();
    for i in 1..=4 {
        assert!(
            files
                .iter()
                .any(|f| f.starts_with(&format!("part-s{i:04}of0004-"))),
            "{files:?}"
        );
    }
    ok(flocksweep().arg("merge").arg(&sharded));
    for file in ["runs.parquet", "summary.parquet"] {
        assert_eq!(
            without_timing(table(&single.join(file))),
            without_timing(table(&sharded.join(file))),
            "{file}"
        );
    }
    // Each job ran exactly once: 480 rows in the parts of the four shards together.
    let rows: usize = flocksweep_sweep::folder::checkpoint::part_files(&sharded)
        .unwrap()
        .iter()
        .map(|p| {
            flocksweep_sweep::folder::checkpoint::read_part(p)
                .unwrap()
                .len()
        })
        .sum();
    assert_eq!(rows, 480, "no job may be run by two shards");
}
