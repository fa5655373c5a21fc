//! `flocksweep plot`, `snapshot` and `animate`: the plot crate's figures, with their paths on
//! stdout and their errors as exit codes.

use crate::exit::{self, bad};

/// Runs `flocksweep plot`.
pub(crate) fn plot(args: &flocksweep_plot::PlotArgs) -> anyhow::Result<u8> {
    flocksweep_plot::plot(args)
        .map(print_paths)
        .map_err(plot_error)
}

/// Runs `flocksweep snapshot`.
pub(crate) fn snapshot(args: &flocksweep_plot::SnapshotArgs) -> anyhow::Result<u8> {
    flocksweep_plot::snapshot(args)
        .map(|p| print_paths(vec![p]))
        .map_err(plot_error)
}

/// Runs `flocksweep animate`.
pub(crate) fn animate(args: &flocksweep_plot::AnimateArgs) -> anyhow::Result<u8> {
    animate_with_bar(args)
        .map(|p| print_paths(vec![p]))
        .map_err(plot_error)
}

/// A figure error as the command line reports it: bad input (exit code 2) or a failure.
fn plot_error(e: flocksweep_plot::PlotError) -> anyhow::Error {
    if e.is_bad_input() { bad(e) } else { e.into() }
}

/// Prints the files a figure command wrote, one a line.
fn print_paths(paths: Vec<std::path::PathBuf>) -> u8 {
    paths.iter().for_each(|p| println!("{}", p.display()));
    exit::OK
}

/// Draws the animation, with a progress bar on a terminal, else a line every few seconds as
/// the sweep's counter prints; either way a closing line with the frames and the time.
fn animate_with_bar(
    args: &flocksweep_plot::AnimateArgs,
) -> Result<std::path::PathBuf, flocksweep_plot::PlotError> {
    use std::io::IsTerminal;
    use std::sync::Mutex;
    use std::time::{Duration, Instant};
    let terminal = std::io::stderr().is_terminal();
    let bar = indicatif::ProgressBar::hidden();
    if terminal {
        bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "rendering {bar:30} {pos}/{len} frames, ETA {eta}",
            )
            .expect("valid template"),
        );
    }
    let started = Instant::now();
    let last_line = Mutex::new(started);
    let path = flocksweep_plot::animate(args, |total| {
        bar.set_length(total as u64);
        bar.inc(1);
        let mut last = last_line.lock().expect("progress lock");
        if !terminal && last.elapsed() >= Duration::from_secs(5) {
            *last = Instant::now();
            eprintln!("rendering: {}/{total} frames", bar.position());
        }
    });
    bar.finish_and_clear();
    if path.is_ok() {
        eprintln!(
            "rendered {} frames in {}",
            bar.position(),
            flocksweep_sweep::inspect::status::format_secs(started.elapsed().as_secs_f64())
        );
    }
    path
}
