//! `flocksweep plot` end to end on sweeps the binary ran: reference lines and predictions
//! (`--hline`, `--vline`, `--theory ou`) and the refusal of a figure the theory is not of; a
//! text grid axis (`noise_scheme`) fixed and drawn as a series, axes that `[[cases]]` set
//! together, and the refusal of a figure left with nothing to draw.

use std::path::{Path, PathBuf};

use crate::common::{exits, flocksweep, ok, stderr_of, stdout_of, table, write_spec};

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
fn swept(dir: &Path) -> PathBuf {
    swept_spec(dir, "sweep", SPEC)
}

/// Runs the spec `text` into `dir/name` and returns the folder.
fn swept_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let spec = write_spec(dir, name, text);
    let out = dir.join(name);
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

/// Two noise schemes on a grid axis, and two `[[cases]]` blocks that set n and l together (the
/// paper's density).
const CASES: &str = r#"
version = 1
name = "e2e-cases"
description = "Text axes and cases in miniature"
seed = 3
realizations = 2
[model]
r = 2.0
noise = 0.04
t_end = 2.0
[grid]
k = [0.5, 1.0]
noise_scheme = ["drift-d", "drift-sqrt2d"]
[[cases]]
n = 10
l = 3.16
[[cases]]
n = 20
l = 4.47
"#;

/// The grid line of `CASES`'s schemes.
const SCHEMES: &str = "noise_scheme = [\"drift-d\", \"drift-sqrt2d\"]\n";

/// Draws θ_err alone (on a linear scale, where the two schemes' rows are pixels apart) from
/// `folder` into `out` with `args`, and returns the SVG's file name and text.
fn plot_one(folder: &Path, out: &Path, args: &[&str]) -> (String, String) {
    let done = ok(flocksweep()
        .arg("plot")
        .arg(folder)
        .args(["--z", "theta_err", "--right", "none", "--scale", "linear"])
        .args(args)
        .arg("--out")
        .arg(out));
    let stdout = stdout_of(&done);
    let svgs: Vec<&str> = stdout.lines().filter(|l| l.ends_with(".svg")).collect();
    assert_eq!(svgs.len(), 1, "{args:?}: {stdout}");
    let path = Path::new(svgs[0]);
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    (name, std::fs::read_to_string(path).unwrap())
}

/// The markers of a line plot's SVG (its polygons: one per point drawn and one per legend
/// entry), each outline's points relative to the plot box's top-left corner, so that figures
/// whose titles take different heights compare.
fn markers(svg: &str) -> Vec<Vec<(i32, i32)>> {
    let points = |element: &str| -> Vec<(i32, i32)> {
        let start = element.find("points=\"").expect("points") + 8;
        let end = start + element[start..].find('"').unwrap();
        element[start..end]
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    };
    let elements = |tag: &'static str| svg.split(tag).skip(1).map(|e| &e[..e.find('>').unwrap()]);
    // The plot box's frame is the first black polyline.
    let frame = elements("<polyline")
        .find(|e| e.contains("stroke=\"#000000\""))
        .expect("the plot box");
    let corner = points(frame)
        .into_iter()
        .fold((i32::MAX, i32::MAX), |(x, y), p| (x.min(p.0), y.min(p.1)));
    elements("<polygon")
        .map(|e| {
            let outline = points(e).into_iter();
            outline.map(|(x, y)| (x - corner.0, y - corner.1)).collect()
        })
        .collect()
}

#[test]
fn plot_fixes_a_text_axis_and_draws_that_schemes_rows_only() {
    let dir = tempfile::tempdir().unwrap();
    let both = swept_spec(dir.path(), "both", CASES);
    let drift_d = CASES
        .replace(SCHEMES, "")
        .replace("t_end = 2.0\n", "t_end = 2.0\nnoise_scheme = \"drift-d\"\n");
    let alone = swept_spec(dir.path(), "alone", &drift_d);
    // Common seeding: the two sweeps' drift-d rows are the same runs.
    let (b, a) = (
        table(&both.join("summary.parquet")),
        table(&alone.join("summary.parquet")),
    );
    let rows: Vec<&String> = (b["theta_err_mean"].iter().zip(&b["noise_scheme"]))
        .filter(|(_, s)| *s == "drift-d")
        .map(|(v, _)| v)
        .collect();
    assert_eq!(rows, a["theta_err_mean"].iter().collect::<Vec<_>>());
    let lines = ["--x", "k", "--series", "n"];
    let fix = |scheme: &str| {
        let fix = format!("noise_scheme={scheme}");
        let args = [&lines[..], &["--fix", &fix]].concat();
        plot_one(&both, &dir.path().join(scheme), &args)
    };
    let (name, fixed) = fix("drift-d");
    assert_eq!(name, "theta_err_vs_k_by_n_noise_scheme-drift-d.svg");
    let (_, other) = fix("drift-sqrt2d");
    let (_, reference) = plot_one(&alone, &dir.path().join("alone-figs"), &lines);
    // Two lines (N = 10, 20) of two points (K = 0.5, 1), and their legend's two markers.
    assert_eq!(markers(&fixed).len(), 2 * 2 + 2);
    assert_eq!(
        markers(&fixed),
        markers(&reference),
        "the drift-d rows, drawn where a sweep of drift-d alone draws them"
    );
    assert_ne!(markers(&fixed), markers(&other), "the schemes' rows differ");
    for text in ["N = 10", "N = 20", "drift-d"] {
        assert!(fixed.contains(text), "{text} in the figure");
    }
    assert!(!fixed.contains("held at"), "nothing is held");
}

#[test]
fn plot_draws_a_line_per_text_value_and_per_case() {
    let dir = tempfile::tempdir().unwrap();
    let both = swept_spec(dir.path(), "both", CASES);
    let out = |name: &str| dir.path().join(name);
    // One line per scheme, at N = 10 (and so L = 3.16).
    let by_scheme = ["--series", "noise_scheme", "--fix", "n=10"];
    let (name, svg) = plot_one(&both, &out("schemes"), &by_scheme);
    assert_eq!(name, "theta_err_vs_k_by_noise_scheme_n10.svg");
    assert_eq!(markers(&svg).len(), 2 * 2 + 2);
    for text in [
        "drift-d",
        "drift-sqrt2d",
        "one line per noise scheme",
        "N = 10, L = 3.16",
    ] {
        assert!(svg.contains(text), "{text} in the figure");
    }
    // One line per case's N, L with it (no note); the scheme held at its first value, said.
    let (name, svg) = plot_one(&both, &out("sizes"), &["--x", "k", "--series", "n"]);
    assert_eq!(name, "theta_err_vs_k_by_n_noise_scheme-drift-d.svg");
    assert_eq!(markers(&svg).len(), 2 * 2 + 2);
    for text in [
        "N = 10",
        "N = 20",
        "noise scheme held at drift-d (the first of its 2",
    ] {
        assert!(svg.contains(text), "{text} in the figure");
    }
    assert!(!svg.contains("L held"), "L is set by N");
    // --fix n=20 alone: L is 4.47 there, and the schemes are the lines.
    let (name, svg) = plot_one(&both, &out("n20"), &["--fix", "n=20"]);
    assert_eq!(name, "theta_err_vs_k_by_noise_scheme_n20.svg");
    assert_eq!(markers(&svg).len(), 2 * 2 + 2);
    assert!(svg.contains("N = 20, L = 4.47"), "the subtitle names both");
}

#[test]
fn plot_refuses_fixes_that_leave_nothing_to_draw_and_text_along_an_axis() {
    let dir = tempfile::tempdir().unwrap();
    let both = swept_spec(dir.path(), "both", CASES);
    let out = dir.path().join("figures");
    let refused = |args: &[&str]| {
        let done = exits(
            flocksweep()
                .arg("plot")
                .arg(&both)
                .args(args)
                .arg("--out")
                .arg(&out),
            2,
        );
        assert!(!out.exists(), "{args:?}: wrote figures");
        stderr_of(&done)
    };
    let stderr = refused(&["--fix", "n=10", "--fix", "l=4.47"]);
    let summary = both.join("summary.parquet");
    let head = format!(
        "{}: nothing to draw: no row has N = 10 and L = 4.47 (--fix n=10 --fix l=4.47)",
        summary.display()
    );
    assert!(stderr.contains(&head), "{stderr}");
    assert!(stderr.contains("where L = 4.47, N takes 20"), "{stderr}");
    assert!(stderr.contains("where N = 10, L takes 3.16"), "{stderr}");
    let stderr = refused(&["--fix", "noise_scheme=drift"]);
    assert!(
        stderr.contains("--fix noise_scheme=drift: \"drift\" is not a value of noise_scheme"),
        "{stderr}"
    );
    assert!(stderr.contains("drift-d, drift-sqrt2d"), "{stderr}");
    let stderr = refused(&["--x", "noise_scheme"]);
    assert!(
        stderr.contains("--x noise_scheme: noise_scheme's values are text"),
        "{stderr}"
    );
}
