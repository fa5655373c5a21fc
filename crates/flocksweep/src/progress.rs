//! Progress on stderr: an indicatif bar on a terminal, a plain counter otherwise.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use clap::ValueEnum;
use flocksweep_sweep::RunnerEvent;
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
    total: u64,
    done: u64,
    failed: u64,
    ran: u64,
    /// The level being computed, and the finest, of a refining sweep.
    level: Option<(u8, u8)>,
    started: Instant,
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
                    "{spinner} {prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} jobs, {msg} ETA {eta}",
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
                total: 0,
                done: 0,
                failed: 0,
                ran: 0,
                level: None,
                started: now,
                last_line: now,
                started_jobs: false,
                finished: false,
            }),
        }
    }

    /// The jobs of this run are known.
    pub(crate) fn start(&self, total: u64, done: u64, failed: u64) {
        let mut s = self.state.lock().expect("progress lock");
        s.total = total;
        s.done = done;
        s.failed = failed;
        s.started_jobs = true;
        self.bar.set_length(total);
        self.bar.set_position(done);
        self.bar.reset_eta();
        self.bar.set_message(format!("{failed} failed"));
    }

    /// A refining sweep reached `level` (of 0 to `levels`).
    pub(crate) fn level(&self, level: u8, levels: u8) {
        {
            let mut s = self.state.lock().expect("progress lock");
            s.level = Some((level, levels));
        }
        self.bar.set_prefix(format!("level {level}/{levels}"));
    }

    /// A session's event: drawn on the bar, and its line ([`SessionEvent::describe`])
    /// printed above it (a level's line not with `--progress none`); the end prints the
    /// summary.
    pub(crate) fn event(&self, event: &SessionEvent) {
        match *event {
            SessionEvent::Started {
                total,
                done,
                failed,
                ..
            } => self.start(total, done, failed),
            SessionEvent::Runner(RunnerEvent::JobFinished { ok }) => self.job(ok),
            SessionEvent::Runner(RunnerEvent::Level { level, levels, .. }) => {
                self.level(level, levels);
                if self.mode == ProgressMode::None {
                    return;
                }
            }
            SessionEvent::Ended(_) => self.finish(),
            _ => {}
        }
        if let Some(line) = event.describe() {
            self.note(&line);
        }
    }

    /// One job finished.
    pub(crate) fn job(&self, ok: bool) {
        let mut s = self.state.lock().expect("progress lock");
        s.done += 1;
        s.ran += 1;
        s.failed += u64::from(!ok);
        self.bar.set_position(s.done);
        self.bar.set_message(format!(
            "{} failed, {} jobs/s",
            s.failed,
            format_rate(s.rate())
        ));
        if self.mode == ProgressMode::Counter
            && (s.last_line.elapsed() >= Duration::from_secs(5) || s.done == s.total)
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
    /// Jobs per second of this run.
    fn rate(&self) -> f64 {
        self.ran as f64 / self.started.elapsed().as_secs_f64().max(1e-9)
    }

    fn line(&self) -> String {
        let elapsed = self.started.elapsed().as_secs_f64();
        let rate = self.rate();
        let left = self.total - self.done;
        let eta = if rate > 0.0 {
            format_secs(left as f64 / rate)
        } else {
            "-".into()
        };
        let level = self
            .level
            .map_or(String::new(), |(l, n)| format!("level {l}/{n}: "));
        format!(
            "{level}{}/{} jobs done, {} failed, {} jobs/s, elapsed {}, ETA {}",
            self.done,
            self.total,
            self.failed,
            format_rate(rate),
            format_secs(elapsed),
            eta
        )
    }
}
