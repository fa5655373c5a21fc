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

/// Draws the animation, with a progress bar on a terminal.
fn animate_with_bar(
    args: &flocksweep_plot::AnimateArgs,
) -> Result<std::path::PathBuf, flocksweep_plot::PlotError> {
    use std::io::IsTerminal;
    let bar = indicatif::ProgressBar::hidden();
    if std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "rendering {bar:30} {pos}/{len} frames, ETA {eta}",
            )
            .expect("valid template"),
        );
    }
    let path = flocksweep_plot::animate(args, |total| {
        bar.set_length(total as u64);
        bar.inc(1);
    });
    bar.finish_and_clear();
    path
}
