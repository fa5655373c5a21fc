//! `flocksweep animate`: a recorded run as an animated GIF (the paper's supplementary movies).
//!
//! The view box is fixed over the whole run by default (the square around every agent of every
//! frame), so drift and separating clusters show as motion; `--view follow` keeps a box of that
//! run's largest spread centred on each frame's centroid instead, for long runs where the flock
//! travels far.

use std::path::PathBuf;

use rayon::prelude::*;

use crate::error::{PlotError, Result};
use crate::render::{Figure, render_rgb, write_file};
use crate::snapshot::{Snapshot, View, style_of};
use crate::states::{Frame, Run};

/// How the view box moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum ViewMode {
    /// One box around every agent of every frame.
    Fixed,
    /// A box of constant size centred on each frame's centroid.
    Follow,
}

/// Flags of `flocksweep animate`.
#[derive(Debug)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct AnimateArgs {
    /// A `flocksweep run` output folder recorded with --record-every.
    pub run_dir: PathBuf,
    /// Output GIF [default: RUN_DIR/animation.gif].
    #[cfg_attr(feature = "clap", arg(long, value_name = "FILE"))]
    pub out: Option<PathBuf>,
    /// Frames per second.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=50)))]
    pub fps: u32,
    /// Use every M-th recorded state (the final one is always shown).
    #[cfg_attr(feature = "clap", arg(long, value_name = "M", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..)))]
    pub every: u64,
    /// View box: fixed over the run, or following the centroid.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "fixed"))]
    pub view: ViewMode,
    /// Draw the proximity graph instead of heading arrows.
    #[cfg_attr(feature = "clap", arg(long))]
    pub graph: bool,
    /// Width of the frames in pixels.
    #[cfg_attr(feature = "clap", arg(long, value_name = "PX", default_value_t = 600, value_parser = clap::value_parser!(u32).range(200..=2000)))]
    pub width: u32,
}

/// Frames rendered and quantized at once: enough to keep every core busy, few enough that
/// memory stays small for long runs.
const CHUNK: usize = 16;

/// The GIF to write: `--out`, else `RUN_DIR/animation.gif`; another extension is refused.
fn output_path(args: &AnimateArgs) -> Result<PathBuf> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run_dir.join("animation.gif"));
    if !out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gif"))
    {
        return Err(PlotError::OutputFormat {
            path: out,
            expected: "name the animation .gif",
        });
    }
    Ok(out)
}

/// The fewest recorded states an animation is made of (step 0 and the final one are always
/// selected, so the chosen frames are at least two).
const MIN_STATES: usize = 3;

/// Runs `flocksweep animate`: renders the GIF and returns the path written. `on_frame` is
/// called once per rendered frame, from the rendering threads, with the number of frames.
pub fn animate(args: &AnimateArgs, on_frame: impl Fn(usize) + Sync) -> Result<PathBuf> {
    let out = output_path(args)?;
    let run = Run::read(&args.run_dir)?;
    // A run recorded without --record-every holds step 0 and the final step only: two frames
    // that jump from the start to the end are no animation.
    if run.frames.len() < MIN_STATES {
        return Err(PlotError::TooFewStates {
            path: run.states_path.clone(),
            count: run.frames.len(),
        });
    }
    let last = run.frames.len() - 1;
    let frames: Vec<&Frame> = run
        .frames
        .iter()
        .enumerate()
        .filter(|(i, _)| (*i as u64).is_multiple_of(args.every) || *i == last)
        .map(|(_, f)| f)
        .collect();
    let views = Views::of(&frames, args.view);
    let style = style_of(&run, args.graph);
    let figure =
        |f: &Frame| Snapshot::of(&run, f, style, !args.graph, views.of_frame(f), args.width);
    // Every frame has the same size and frame: the same width and notes, and the title lines
    // and left margin that the most demanding frame needs.
    let (title_lines, min_left) = frames
        .par_iter()
        .map(|f| figure(f).needs())
        .reduce(|| (1, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    let figure = |f: &Frame| Snapshot {
        title_lines,
        min_left,
        ..figure(f)
    };
    let (w, h) = figure(frames[0]).size();
    if w > u16::MAX as u32 || h > u16::MAX as u32 {
        return Err(PlotError::TooWide { width: args.width });
    }
    let delay = (100.0 / args.fps as f64).round() as u16;
    let bytes = encode(&frames, &figure, (w as u16, h as u16), delay, &on_frame)?;
    write_file(&out, &bytes)?;
    Ok(out)
}

/// The box each frame is drawn in: one around every frame (fixed), or one centred on each
/// frame's centroid whose half side is the largest distance of any agent from its frame's
/// centroid (following).
struct Views {
    mode: ViewMode,
    fixed: View,
    follow_half: f64,
}

impl Views {
    fn of(frames: &[&Frame], mode: ViewMode) -> Views {
        let follow_half = frames
            .iter()
            .map(|f| {
                let (cx, cy) = centroid(f);
                f.x.iter()
                    .zip(&f.y)
                    .map(|(x, y)| (x - cx).abs().max((y - cy).abs()))
                    .filter(|d| d.is_finite())
                    .fold(1e-3, f64::max)
            })
            .fold(0.0, f64::max)
            * 1.08;
        Views {
            mode,
            fixed: View::around(frames.iter().copied()),
            follow_half,
        }
    }

    fn of_frame(&self, f: &Frame) -> View {
        match self.mode {
            ViewMode::Fixed => self.fixed,
            ViewMode::Follow => {
                let (cx, cy) = centroid(f);
                View {
                    cx,
                    cy,
                    half: self.follow_half,
                }
            }
        }
    }
}

/// The mean position of a frame's agents.
fn centroid(f: &Frame) -> (f64, f64) {
    let n = f.x.len().max(1) as f64;
    (f.x.iter().sum::<f64>() / n, f.y.iter().sum::<f64>() / n)
}

/// The GIF of `frames`, each drawn by `figure` at `size` and shown for `delay` hundredths of a
/// second: frames are rendered in parallel, [`CHUNK`] at a time, and written in order.
fn encode(
    frames: &[&Frame],
    figure: &(dyn Fn(&Frame) -> Snapshot + Sync),
    (w, h): (u16, u16),
    delay: u16,
    on_frame: &(dyn Fn(usize) + Sync),
) -> Result<Vec<u8>> {
    let gif_err = |what: &str, e: gif::EncodingError| PlotError::render(what, e);
    let mut bytes: Vec<u8> = Vec::new();
    let mut encoder =
        gif::Encoder::new(&mut bytes, w, h, &[]).map_err(|e| gif_err("cannot start the GIF", e))?;
    encoder
        .set_repeat(gif::Repeat::Infinite)
        .map_err(|e| gif_err("cannot start the GIF", e))?;
    for chunk in frames.chunks(CHUNK) {
        let encoded: Vec<Result<gif::Frame<'static>>> = chunk
            .par_iter()
            .map(|f| {
                let fig = figure(f);
                let rgb = render_rgb(&fig)?;
                if fig.size() != (w as u32, h as u32) {
                    return Err(PlotError::render(
                        "cannot encode a GIF frame",
                        format!("frame at step {} has another size", f.step),
                    ));
                }
                let mut frame = gif::Frame::from_rgb_speed(w, h, &rgb, 10);
                frame.delay = delay;
                on_frame(frames.len());
                Ok(frame)
            })
            .collect();
        for frame in encoded {
            encoder
                .write_frame(&frame?)
                .map_err(|e| gif_err("cannot encode a GIF frame", e))?;
        }
    }
    drop(encoder);
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{bad_message, read_gif, write_run, write_run_sinking};
    use flocksweep_model::ModelKind;

    fn args(dir: &std::path::Path) -> AnimateArgs {
        AnimateArgs {
            run_dir: dir.to_path_buf(),
            out: None,
            fps: 10,
            every: 1,
            view: ViewMode::Fixed,
            graph: false,
            width: 420,
        }
    }

    #[test]
    fn every_recorded_state_becomes_a_frame() {
        let dir = tempfile::tempdir().unwrap();
        let steps: Vec<u64> = (0..=5).map(|i| i * 2000).collect();
        write_run(dir.path(), ModelKind::Flocking, 40, &steps);
        let gif = dir.path().join("animation.gif");
        assert_eq!(animate(&args(dir.path()), |_| {}).unwrap(), gif);
        let frames = read_gif(&dir.path().join("animation.gif"));
        assert_eq!(frames.len(), 6);
        for (i, f) in frames.iter().enumerate() {
            f.assert_drawn(&format!("frame {i}"));
        }
        assert_ne!(frames[0].rgb, frames[5].rgb, "the agents move");

        let out = dir.path().join("follow.gif");
        let a = AnimateArgs {
            out: Some(out.clone()),
            view: ViewMode::Follow,
            every: 2,
            ..args(dir.path())
        };
        animate(&a, |_| {}).unwrap();
        assert_eq!(read_gif(&out).len(), 4, "states 0, 2, 4 and the final one");
    }

    /// Following a flock that travels far changes the tick labels (0 → −100) and the titles;
    /// the frames must still share one size.
    #[test]
    fn frames_keep_one_size_when_labels_change_width() {
        let dir = tempfile::tempdir().unwrap();
        let steps: Vec<u64> = (0..=6).map(|i| i * 2_000).collect();
        write_run_sinking(dir.path(), ModelKind::Flocking, 30, &steps, 10.0);
        let a = AnimateArgs {
            view: ViewMode::Follow,
            ..args(dir.path())
        };
        animate(&a, |_| {}).unwrap();
        let frames = read_gif(&dir.path().join("animation.gif"));
        assert_eq!(frames.len(), 7);
    }

    #[test]
    fn one_recorded_state_is_not_an_animation() {
        let dir = tempfile::tempdir().unwrap();
        write_run(dir.path(), ModelKind::Flocking, 10, &[0]);
        let msg = bad_message(animate(&args(dir.path()), |_| {}).unwrap_err());
        assert!(msg.contains("--record-every"), "{msg}");
        let a = AnimateArgs {
            out: Some(dir.path().join("a.png")),
            ..args(dir.path())
        };
        assert!(
            bad_message(animate(&a, |_| {}).unwrap_err())
                .contains("a.png: name the animation .gif")
        );
    }
}
