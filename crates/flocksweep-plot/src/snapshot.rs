//! `flocksweep snapshot`: the agents of a run at one step, coloured by cluster, with heading
//! arrows (paper Figs. 3, 8b–c); the proximity graph with λ2 (Fig. 2); the aggregation model's
//! disc (Fig. 1).

use std::path::PathBuf;

use flocksweep_model::graph::{Clusters, proximity_clusters, proximity_edges, proximity_lambda2};
use flocksweep_model::observables::{disc_radius, theta_err_sample};
use plotters::coord::Shift;
use plotters::element::{Circle, EmptyElement, PathElement, Polygon};
use plotters::prelude::{Color, DrawingArea, DrawingBackend, RGBColor, WHITE};

use crate::axes::{Axis, Scale, build, draw_mesh, max_ticks, x_label_area, y_label_area};
use crate::error::Result;
use crate::error::draw_err;
use crate::header::{Header, draw_notes, notes_height, pad};
use crate::render::{Figure, Frame, format_of, save};
use crate::states::{Frame as State, Run};
use crate::style::{CLUSTERS, GREY, INK, Sizes, fmt_num};

/// Flags of `flocksweep snapshot`.
#[derive(Debug)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct SnapshotArgs {
    /// A `flocksweep run` output folder (reads its states.parquet and observables.json).
    pub run_dir: PathBuf,
    /// Recorded step to draw [default: the final step].
    #[cfg_attr(feature = "clap", arg(long, value_name = "S"))]
    pub step: Option<u64>,
    /// Draw the proximity graph G(t) (edges |d_ij| < r) and its λ2, as in the paper's Fig. 2.
    #[cfg_attr(feature = "clap", arg(long))]
    pub graph: bool,
    /// Leave out the heading arrows (dots only).
    #[cfg_attr(feature = "clap", arg(long))]
    pub no_arrows: bool,
    /// Output image, PNG or SVG by its extension [default: RUN_DIR/snapshot-<step>.png, or
    /// RUN_DIR/graph-<step>.png with --graph].
    #[cfg_attr(feature = "clap", arg(long, value_name = "FILE"))]
    pub out: Option<PathBuf>,
    /// Width of the image in pixels.
    #[cfg_attr(feature = "clap", arg(long, value_name = "PX", default_value_t = 820, value_parser = clap::value_parser!(u32).range(200..=8000)))]
    pub width: u32,
}

/// What a snapshot shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Style {
    /// Dots and heading arrows coloured by cluster.
    Agents,
    /// Red vertices and blue edges of the proximity graph.
    Graph,
    /// Dots only, with the N → ∞ disc radius √(B/A) as a circle (aggregation model).
    Disc,
}

/// A square data window: centre and half side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct View {
    /// Centre x.
    pub(crate) cx: f64,
    /// Centre y.
    pub(crate) cy: f64,
    /// Half the side.
    pub(crate) half: f64,
}

impl View {
    /// The smallest square around every agent of `frames`, with a margin.
    pub(crate) fn around<'a>(frames: impl IntoIterator<Item = &'a State>) -> View {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for f in frames {
            for (&x, &y) in f.x.iter().zip(&f.y) {
                if x.is_finite() && y.is_finite() {
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
        }
        if x0 > x1 {
            return View {
                cx: 0.0,
                cy: 0.0,
                half: 1.0,
            };
        }
        let half = ((x1 - x0).max(y1 - y0) / 2.0).max(1e-3);
        View {
            cx: (x0 + x1) / 2.0,
            cy: (y0 + y1) / 2.0,
            half: half * 1.08,
        }
    }
}

/// A snapshot figure of one state.
#[derive(Debug, Clone)]
pub(crate) struct Snapshot {
    /// Title line.
    pub(crate) title: String,
    /// Line under the title.
    pub(crate) subtitle: String,
    /// Positions x.
    pub(crate) x: Vec<f64>,
    /// Positions y.
    pub(crate) y: Vec<f64>,
    /// Headings, for arrows (None: dots only).
    pub(crate) theta: Option<Vec<f64>>,
    /// Colour of each agent.
    pub(crate) colours: Vec<RGBColor>,
    /// Graph edges to draw.
    pub(crate) edges: Vec<(u32, u32)>,
    /// A reference circle (centre, radius) in data units.
    pub(crate) circle: Option<((f64, f64), f64)>,
    /// Data window.
    pub(crate) view: View,
    /// Canvas width in pixels.
    pub(crate) width: u32,
    /// Note lines under the figure.
    pub(crate) notes: Vec<String>,
    /// Title lines reserved even if the title needs fewer (animation frames share a size).
    pub(crate) title_lines: usize,
    /// Left margin reserved even if the tick labels need less, for the same reason.
    pub(crate) min_left: f64,
}

struct Layout {
    sizes: Sizes,
    header: Header,
    size: (u32, u32),
    /// Space above the plot box.
    top: f64,
    /// From the canvas's left edge to the plot box.
    left: f64,
    /// Side of the square plot box.
    side: f64,
    x: Scale,
    y: Scale,
}

impl Snapshot {
    /// A snapshot of `state` of `run`, in window `view`.
    pub(crate) fn of(
        run: &Run,
        state: &State,
        style: Style,
        arrows: bool,
        view: View,
        width: u32,
    ) -> Snapshot {
        let n = state.x.len();
        let r = run.param("r").unwrap_or(f64::NAN);
        let p = |k: &str| run.param(k).map_or("?".to_string(), |v| fmt_num(v, 4));
        let t = fmt_num(state.t, 4);
        let mut notes = Vec::new();
        let mut snap = Snapshot {
            title: String::new(),
            subtitle: String::new(),
            x: state.x.clone(),
            y: state.y.clone(),
            theta: None,
            colours: vec![CLUSTERS[0]; n],
            edges: Vec::new(),
            circle: None,
            view,
            width,
            notes: Vec::new(),
            title_lines: 1,
            min_left: 0.0,
        };
        match style {
            Style::Disc => {
                let radius = disc_radius(&state.x, &state.y);
                let (a, b) = (run.param("a").unwrap_or(1.0), run.param("b").unwrap_or(1.0));
                let limit = (b / a).sqrt();
                let (cx, cy) = centroid(&state.x, &state.y);
                snap.circle = Some(((cx, cy), limit));
                // The reference circle stays whole inside the window.
                let off = (cx - view.cx).abs().max((cy - view.cy).abs());
                snap.view.half = view.half.max((off + limit) * 1.04);
                snap.colours = vec![RGBColor(0, 70, 160); n];
                snap.title = format!("t = {t} · N = {n} · radius R = {}", fmt_num(radius, 3));
                snap.subtitle = format!(
                    "aggregation model, A = {}, B = {} · step {}",
                    fmt_num(a, 3),
                    fmt_num(b, 3),
                    state.step
                );
                notes.push(format!(
                    "grey circle: radius √(B/A) = {}, the limit of R as N → ∞",
                    fmt_num(limit, 3)
                ));
            }
            Style::Graph => {
                snap.edges = proximity_edges(&state.x, &state.y, r);
                let l2 = proximity_lambda2(&state.x, &state.y, r);
                let clusters = proximity_clusters(&state.x, &state.y, r);
                snap.colours = vec![RGBColor(220, 30, 30); n];
                let g = if state.step == 0 { "G₀" } else { "G(t)" };
                snap.title = format!(
                    "t = {t} · λ₂({g}) = {} · C = {}",
                    fmt_num(l2, 3),
                    clusters.count()
                );
                snap.subtitle = format!(
                    "proximity graph, edges |d_ij| < r · N = {n}, r = {} · step {}",
                    fmt_num(r, 4),
                    state.step
                );
            }
            Style::Agents => {
                let clusters = proximity_clusters(&state.x, &state.y, r);
                let err = theta_err_sample(&state.theta, &clusters, true);
                snap.colours = cluster_colours(&clusters);
                if arrows {
                    snap.theta = Some(state.theta.clone());
                }
                snap.title = format!(
                    "t = {t} · C = {} · θ_err(t) = {}",
                    clusters.count(),
                    fmt_num(err, 3)
                );
                snap.subtitle = format!(
                    "N = {n}, r = {}, K = {}, v = {}, noise D_θ = {}{} · step {}",
                    fmt_num(r, 4),
                    p("k"),
                    p("v"),
                    p("noise"),
                    scheme_note(run),
                    state.step
                );
                notes.push(
                    "colours: clusters (components of the proximity graph), largest first"
                        .to_string(),
                );
            }
        }
        snap.notes = notes;
        snap
    }

    fn layout(&self) -> Layout {
        let sizes = Sizes::for_width(self.width);
        let pad = pad(&sizes);
        let header = Header::with_lines(
            &self.title,
            &self.subtitle,
            &sizes,
            self.width as f64,
            self.title_lines,
        );
        let top = header.height(&sizes) + sizes.title * 0.7;
        let y = Scale::linear(self.view.cy - self.view.half, self.view.cy + self.view.half);
        let x = Scale::linear(self.view.cx - self.view.half, self.view.cx + self.view.half);
        let y_axis = Axis::new(y, max_ticks(self.width as f64 * 0.8, &sizes));
        let left = (pad + y_label_area(&y_axis, &sizes)).max(self.min_left);
        let side = (self.width as f64 - left - pad - sizes.tick).max(50.0);
        let height =
            top + side + x_label_area(&sizes) + notes_height(self.notes.len(), &sizes) + pad;
        Layout {
            sizes,
            header,
            size: (self.width, height.ceil() as u32),
            top,
            left,
            side,
            x,
            y,
        }
    }
}

impl Snapshot {
    /// The number of lines its title wraps to, and the left margin its tick labels need.
    pub(crate) fn needs(&self) -> (usize, f64) {
        let l = self.layout();
        (l.header.title_lines(), l.left)
    }
}

/// ", noise scheme drift-d" where the run's noise scheme is not the default one, else
/// nothing: a snapshot of another scheme's run says so.
fn scheme_note(run: &Run) -> String {
    let default = flocksweep_model::NoiseScheme::ALL[0].name();
    match run.info.get("noise_scheme").and_then(|v| v.as_str()) {
        Some(scheme) if scheme != default => format!(", noise scheme {scheme}"),
        _ => String::new(),
    }
}

fn centroid(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n)
}

/// A colour per agent: clusters ranked by size (largest first, ties by smallest index) take
/// the palette in order, so the main flock keeps its colour from frame to frame.
pub(crate) fn cluster_colours(clusters: &Clusters) -> Vec<RGBColor> {
    let mut order: Vec<usize> = (0..clusters.count()).collect();
    order.sort_by_key(|&k| (std::cmp::Reverse(clusters.sizes[k]), k));
    let mut rank = vec![0; clusters.count()];
    for (i, &k) in order.iter().enumerate() {
        rank[k] = i;
    }
    clusters
        .labels
        .iter()
        .map(|&l| CLUSTERS[rank[l as usize] % CLUSTERS.len()])
        .collect()
}

impl Figure for Snapshot {
    fn size(&self) -> (u32, u32) {
        self.layout().size
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<Frame> {
        let l = self.layout();
        let s = &l.sizes;
        let w = l.size.0 as f64;
        root.fill(&WHITE).map_err(draw_err)?;
        l.header.draw(root, s, w)?;
        let pad = pad(s);
        let area = root.clone().shrink(
            (pad.round() as i32, 0),
            (
                (l.left - pad + l.side).round() as u32,
                (l.top + l.side + x_label_area(s)).round() as u32,
            ),
        );
        let ticks = max_ticks(l.side, s);
        let mut chart = build(
            &area,
            (l.left - pad, l.top, 0.0, x_label_area(s)),
            Axis::new(l.x, ticks),
            Axis::new(l.y, max_ticks(self.width as f64 * 0.8, s)),
        )?;
        let frame = Frame::of(&chart, l.x, l.y);
        let n = self.x.len();
        let inside = |x: f64, y: f64| x >= l.x.lo && x <= l.x.hi && y >= l.y.lo && y <= l.y.hi;
        let edge = RGBColor(40, 80, 220).mix(0.55).stroke_width(1);
        chart
            .draw_series(self.edges.iter().filter_map(|&(i, j)| {
                let (a, b) = (i as usize, j as usize);
                let (pa, pb) = ((self.x[a], self.y[a]), (self.x[b], self.y[b]));
                (inside(pa.0, pa.1) && inside(pb.0, pb.1))
                    .then(|| PathElement::new(vec![pa, pb], edge))
            }))
            .map_err(draw_err)?;
        if let Some(((cx, cy), radius)) = self.circle {
            // The view is widened to hold the whole circle (see `Snapshot::of`).
            let r_px = radius * l.side / (l.x.hi - l.x.lo);
            let style = GREY.stroke_width(s.line.div_ceil(2));
            chart
                .draw_series([Circle::new((cx, cy), r_px.round() as i32, style)])
                .map_err(draw_err)?;
        }
        // Dots shrink with N so that a 1000-agent disc still shows its lattice.
        let dot = (s.marker * (100.0 / n.max(1) as f64).sqrt().min(1.0) * 0.8).max(1.5);
        let dot = dot.round().max(1.0) as i32;
        let arrow = s.marker * 3.5;
        let px = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
        let agents = (0..n).filter(|&i| inside(self.x[i], self.y[i])).map(|i| {
            let colour = self.colours[i];
            let at = EmptyElement::at((self.x[i], self.y[i]));
            // Arrows are drawn in pixels from the agent: a shaft and a head along θ (screen
            // y points down, so its y component flips), then the dot on top.
            let (shaft, head) = match &self.theta {
                Some(theta) => {
                    let (dx, dy) = (theta[i].cos(), -theta[i].sin());
                    let tip = (arrow * dx, arrow * dy);
                    let h = arrow * 0.45;
                    let back = (tip.0 - h * dx, tip.1 - h * dy);
                    let (nx, ny) = (-dy * h * 0.5, dx * h * 0.5);
                    (
                        vec![(0, 0), px(back.0, back.1)],
                        vec![
                            px(tip.0, tip.1),
                            px(back.0 + nx, back.1 + ny),
                            px(back.0 - nx, back.1 - ny),
                        ],
                    )
                }
                None => (Vec::new(), Vec::new()),
            };
            at + PathElement::new(shaft, colour.stroke_width(s.line.div_ceil(2)))
                + Polygon::new(head, colour.filled())
                + Circle::new((0, 0), dot, colour.filled())
        });
        chart.draw_series(agents).map_err(draw_err)?;
        draw_mesh(&mut chart, s, Some("x"), "y", &INK)?;
        let notes_top = l.top + l.side + x_label_area(s) + s.note * 0.2;
        draw_notes(root, &self.notes, notes_top, s, w)?;
        Ok(frame)
    }
}

/// The style a run's figures use: the disc for a model without headings (aggregation).
pub(crate) fn style_of(run: &Run, graph: bool) -> Style {
    if !run.model.def().headings {
        Style::Disc
    } else if graph {
        Style::Graph
    } else {
        Style::Agents
    }
}

/// Runs `flocksweep snapshot`: draws the state the flags ask for and returns the path written.
pub fn snapshot(args: &SnapshotArgs) -> Result<PathBuf> {
    if let Some(out) = &args.out {
        format_of(out)?;
    }
    let run = Run::read(&args.run_dir)?;
    let state = match args.step {
        Some(step) => run.frame(step)?,
        None => run.frames.last().expect("read checks for states"),
    };
    let style = style_of(&run, args.graph);
    let fig = Snapshot::of(
        &run,
        state,
        style,
        !args.no_arrows,
        View::around([state]),
        args.width,
    );
    // The graph view has a name of its own, so that drawing both keeps both.
    let stem = if args.graph { "graph" } else { "snapshot" };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run_dir.join(format!("{stem}-{}.png", state.step)));
    save(&fig, &out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{bad_message, read_png, write_run};
    use flocksweep_model::ModelKind;

    fn args(dir: &std::path::Path) -> SnapshotArgs {
        SnapshotArgs {
            run_dir: dir.to_path_buf(),
            step: None,
            graph: false,
            no_arrows: false,
            out: None,
            width: 820,
        }
    }

    #[test]
    fn the_final_step_is_drawn_by_default_and_any_recorded_step_on_request() {
        let dir = tempfile::tempdir().unwrap();
        write_run(dir.path(), ModelKind::Flocking, 60, &[0, 500, 1000]);
        let path = dir.path().join("snapshot-1000.png");
        assert_eq!(snapshot(&args(dir.path())).unwrap(), path);
        let img = read_png(&dir.path().join("snapshot-1000.png"));
        img.assert_drawn("final snapshot");
        assert!(img.dark_in_rows(0, 40) > 200, "title text");

        let out = dir.path().join("graph.png");
        let a = SnapshotArgs {
            step: Some(0),
            graph: true,
            out: Some(out.clone()),
            ..args(dir.path())
        };
        assert_eq!(snapshot(&a).unwrap(), out);
        read_png(&out).assert_drawn("graph snapshot");
        // Without --out the graph view keeps a name of its own beside the plain snapshot.
        let graph = SnapshotArgs {
            graph: true,
            ..args(dir.path())
        };
        assert_eq!(snapshot(&graph).unwrap(), dir.path().join("graph-1000.png"));
        assert!(path.exists(), "the plain snapshot is still there");

        let svg = dir.path().join("s.svg");
        let a = SnapshotArgs {
            step: Some(500),
            out: Some(svg.clone()),
            ..args(dir.path())
        };
        snapshot(&a).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(
            text.contains("t = 5") && text.contains("θ_err(t)"),
            "title in the SVG"
        );
        assert!(text.matches("<circle").count() >= 60, "one dot per agent");
    }

    #[test]
    fn a_snapshot_names_a_noise_scheme_other_than_the_default() {
        let dir = tempfile::tempdir().unwrap();
        write_run(dir.path(), ModelKind::Flocking, 30, &[0, 100]);
        let info_path = dir.path().join("observables.json");
        let info: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&info_path).unwrap()).unwrap();
        let svg = dir.path().join("s.svg");
        let drawn = |scheme: &str| {
            let mut with = info.clone();
            with["noise_scheme"] = serde_json::json!(scheme);
            std::fs::write(&info_path, with.to_string()).unwrap();
            snapshot(&SnapshotArgs {
                out: Some(svg.clone()),
                ..args(dir.path())
            })
            .unwrap();
            std::fs::read_to_string(&svg).unwrap()
        };
        assert!(drawn("drift-d").contains("noise scheme drift-d"));
        assert!(drawn("drift-sqrt2d").contains("noise scheme drift-sqrt2d"));
        assert!(
            !drawn("euler-maruyama").contains("noise scheme"),
            "the default is not named"
        );
    }

    #[test]
    fn an_unrecorded_step_lists_the_recorded_ones() {
        let dir = tempfile::tempdir().unwrap();
        let steps: Vec<u64> = (0..=20).map(|i| i * 100).collect();
        write_run(dir.path(), ModelKind::Flocking, 10, &steps);
        let a = SnapshotArgs {
            step: Some(150),
            ..args(dir.path())
        };
        let msg = bad_message(snapshot(&a).unwrap_err());
        assert!(
            msg.contains("states.parquet: --step 150 was not recorded"),
            "{msg}"
        );
        assert!(
            msg.contains("0, 100, 200, 300, 400, 500, …, 2000 (21 in all)"),
            "{msg}"
        );
        let a = SnapshotArgs {
            out: Some(dir.path().join("x.jpg")),
            ..args(dir.path())
        };
        assert!(bad_message(snapshot(&a).unwrap_err()).contains("x.jpg: unknown image format"));
        let empty = tempfile::tempdir().unwrap();
        let msg = bad_message(snapshot(&args(empty.path())).unwrap_err());
        assert!(msg.contains("observables.json: cannot read it"), "{msg}");
    }

    #[test]
    fn the_aggregation_model_draws_its_disc() {
        let dir = tempfile::tempdir().unwrap();
        write_run(dir.path(), ModelKind::Aggregation, 200, &[0, 10]);
        snapshot(&args(dir.path())).unwrap();
        read_png(&dir.path().join("snapshot-10.png")).assert_drawn("aggregation disc");
    }
}
