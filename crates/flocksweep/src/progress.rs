//! Progress on stderr: an indicatif bar on a terminal, a plain counter otherwise.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use clap::ValueEnum;
use flocksweep_sweep::RunnerEvent;
use flocksweep_sweep::exec::progress::Tracker;
use flocksweep_sweep::exec::session::SessionEvent;
use flocksweep_sweep::inspect::status::{format_rate, format_secs};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum ProgressMode {
    /// A bar when stderr is a terminal and not CI, else a counter.
    Auto,
    /// Always a bar.
    Bar,
    /// A line every few seconds.
    Counter,
    /// Nothing but the final summary.
    None,
}

impl ProgressMode {
    /// Resolves `auto`.
    pub(crate) fn resolve(self) -> ProgressMode {
        match self {
            ProgressMode::Auto
                if std::io::stderr().is_terminal() && std::env::var_os("CI").is_none() =>
            {
                ProgressMode::Bar
            }
            ProgressMode::Auto => ProgressMode::Counter,
            m => m,
        }
    }
}

/// Sweep progress: done/total, failed, jobs/s, elapsed, ETA.
pub(crate) struct SweepProgress {
    mode: ProgressMode,
    bar: ProgressBar,
    state: Mutex<Counts>,
}

struct Counts {
    /// The counts and the time left, as the library keeps them from the events.
    tracker: Tracker,
    last_line: Instant,
    /// The jobs are known ([`SweepProgress::start`]): a session refused before it started
    /// prints no summary.
    started_jobs: bool,
    /// The summary line is printed.
    finished: bool,
}

impl SweepProgress {
    /// A hidden bar until [`SweepProgress::start`].
    pub(crate) fn new(mode: ProgressMode) -> SweepProgress {
        let mode = mode.resolve();
        let bar = ProgressBar::hidden();
        if mode == ProgressMode::Bar {
            bar.set_draw_target(ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} {prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} jobs, {msg}",
                )
                .expect("valid template"),
            );
            bar.enable_steady_tick(Duration::from_millis(200));
        }
        let now = Instant::now();
        SweepProgress {
            mode,
            bar,
            state: Mutex::new(Counts {
                tracker: Tracker::new(1),
                last_line: now,
                started_jobs: false,
                finished: false,
            }),
        }
    }

    /// The jobs of this run are known.
    fn start(&self, s: &mut Counts) {
        s.started_jobs = true;
        self.bar.set_length(s.tracker.total);
        self.bar.set_position(s.tracker.done);
        self.bar.set_message(s.message());
    }

    /// A session's event: drawn on the bar, and its line ([`SessionEvent::describe`])
    /// printed above it (a level's line not with `--progress none`); the end prints the
    /// summary.
    pub(crate) fn event(&self, event: &SessionEvent) {
        match event {
            SessionEvent::Started {
                total,
                done,
                failed,
                ..
            } => {
                let mut s = self.state.lock().expect("progress lock");
                s.tracker.on(&RunnerEvent::Started {
                    total: *total,
                    done: *done,
                    failed: *failed,
                });
                self.start(&mut s);
            }
            SessionEvent::Runner(e @ RunnerEvent::JobFinished { .. }) => self.job(e),
            SessionEvent::Runner(e @ RunnerEvent::Level { level, levels, .. }) => {
                self.state.lock().expect("progress lock").tracker.on(e);
                self.bar.set_prefix(format!("level {level}/{levels}"));
                if self.mode == ProgressMode::None {
                    return;
                }
            }
            SessionEvent::Runner(e) => self.state.lock().expect("progress lock").tracker.on(e),
            SessionEvent::Ended(_) => self.finish(),
            _ => {}
        }
        if let Some(line) = event.describe() {
            self.note(&line);
        }
    }

    /// One job finished.
    fn job(&self, event: &RunnerEvent) {
        let mut s = self.state.lock().expect("progress lock");
        s.tracker.on(event);
        self.bar.set_position(s.tracker.done);
        self.bar.set_message(s.message());
        if self.mode == ProgressMode::Counter
            && (s.last_line.elapsed() >= Duration::from_secs(5)
                || s.tracker.done == s.tracker.total)
        {
            s.last_line = Instant::now();
            eprintln!("{}", s.line());
        }
    }

    /// Prints a message above the bar.
    pub(crate) fn note(&self, message: &str) {
        self.bar.suspend(|| eprintln!("{message}"));
    }

    /// Removes the bar and prints the one-line summary (once).
    pub(crate) fn finish(&self) {
        self.bar.finish_and_clear();
        let mut s = self.state.lock().expect("progress lock");
        if s.started_jobs && !s.finished {
            s.finished = true;
            eprintln!("{}", s.line());
        }
    }
}

impl Counts {
    /// The bar's message: failures, rate and the time left.
    fn message(&self) -> String {
        let t = &self.tracker;
        format!(
            "{} failed, {} jobs/s, {} left",
            t.failed,
            t.rate().map_or("-".into(), format_rate),
            self.time_left()
        )
    }

    /// The time left ([`Tracker::time_left`]: a refining sweep's later levels included).
    fn time_left(&self) -> String {
        self.tracker.time_left().map_or("-".into(), format_secs)
    }

    fn line(&self) -> String {
        let t = &self.tracker;
        let level = t
            .level
            .map_or(String::new(), |(l, n)| format!("level {l}/{n}: "));
        format!(
            "{level}{}/{} jobs done, {} failed, {} jobs/s, elapsed {}, time left {}",
            t.done,
            t.total,
            t.failed,
            t.rate().map_or("-".into(), format_rate),
            format_secs(t.elapsed()),
            self.time_left()
        )
    }
}
