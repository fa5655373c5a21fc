//! `flocksweep plot`'s reference lines and predictions end to end: `--hline`, `--vline` and
//! `--theory ou` on a sweep the binary ran, and the refusal of a figure the theory is not of.

use std::path::Path;

use crate::common::{exits, flocksweep, ok, stderr_of, stdout_of, write_spec};

const SPEC: &str = r#"
version = 1
name = "e2e-theory"
description = "Fig. 8a in miniature: θ_err vs K for two D"
seed = 3
realizations = 2
[model]
n = 16
l = 4.0
r = 5.0
t_end = 2.0
[grid]
noise = [0.01, 0.04]
k = [0.0, 0.5, 1.0, 2.0]
"#;

/// Runs the spec into `dir/sweep` and returns the folder.
fn swept(dir: &Path) -> std::path::PathBuf {
    let spec = write_spec(dir, "theory", SPEC);
    let out = dir.join("sweep");
    ok(flocksweep()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--progress", "none", "--no-plot"]));
    out
}

#[test]
fn plot_draws_hlines_vlines_and_the_ou_estimate_into_one_figure() {
    let dir = tempfile::tempdir().unwrap();
    let folder = swept(dir.path());
    let figures = dir.path().join("figures");
    let done = ok(flocksweep()
        .arg("plot")
        .arg(&folder)
        .args(["--theory", "ou"])
        .args(["--hline", "1e-3=paper's floor 10⁻³"])
        .args(["--vline", "0.08=K_c = 2D"])
        .arg("--out")
        .arg(&figures));
    let stdout = stdout_of(&done);
    let pngs: Vec<&str> = stdout.lines().filter(|l| l.ends_with(".png")).collect();
    assert_eq!(pngs.len(), 1, "{stdout}");
    assert!(pngs[0].ends_with("theta_err_vs_k_by_noise.png"), "{stdout}");
    let png = std::fs::read(pngs[0]).unwrap();
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 10_000,
        "{} bytes",
        png.len()
    );
    let svg = std::fs::read_to_string(figures.join("theta_err_vs_k_by_noise.svg")).unwrap();
    for text in ["floor 10⁻³", "K_c = 2D", "OU estimate (dashed)"] {
        assert!(svg.contains(text), "{text} in the figure");
    }
}

#[test]
fn theory_ou_on_another_figure_exits_2_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let folder = swept(dir.path());
    let out = dir.path().join("figures");
    for extra in [
        &["--z", "clusters"][..],
        &["--kind", "heatmap"],
        &["--x", "noise"],
    ] {
        let refused = exits(
            flocksweep()
                .arg("plot")
                .arg(&folder)
                .args(["--theory", "ou"])
                .args(extra)
                .arg("--out")
                .arg(&out),
            2,
        );
        let stderr = stderr_of(&refused);
        assert!(stderr.contains("--theory ou:"), "{extra:?}: {stderr}");
        assert!(!out.exists(), "{extra:?}: wrote figures");
    }
}
