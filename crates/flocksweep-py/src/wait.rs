//! Waiting for the engine on a thread of its own, without the GIL, while Python's signals and
//! progress bar are served on the calling thread.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;

/// How often the waiting thread looks at signals and progress.
const POLL: Duration = Duration::from_millis(50);

/// After the first Ctrl-C, how long running jobs may take to finish and be saved before
/// they are abandoned (the binary's second signal), so that `KeyboardInterrupt` comes within
/// two seconds.
const GRACE: Duration = Duration::from_millis(1200);

/// Waits for `work`, run on a thread of its own without the GIL, while polling signals.
/// `on_tick` runs on the calling thread with the GIL at every poll; on the first Ctrl-C
/// `on_interrupt(false)` runs, and `on_interrupt(true)` once [`GRACE`] has passed. After an
/// interrupt the work is still awaited (it must stop by itself once told), and
/// `KeyboardInterrupt` is raised.
///
/// `on_tick` calls Python code (the progress bar), and Python runs a pending signal's handler
/// there: a `KeyboardInterrupt` it raises is Ctrl-C, exactly as if `check_signals` had raised
/// it. Any other error from it (a broken bar) must not lose the results: the first one is
/// raised once the work is done.
pub(crate) fn wait_for<T: Send>(
    py: Python<'_>,
    work: impl FnOnce() -> T + Send,
    mut on_tick: impl FnMut(Python<'_>) -> PyResult<()>,
    on_interrupt: impl Fn(bool),
) -> PyResult<T> {
    std::thread::scope(|scope| {
        let (done_tx, done_rx) = mpsc::channel::<()>();
        let handle = scope.spawn(move || {
            let out = work();
            let _ = done_tx.send(());
            out
        });
        let mut interrupted: Option<(PyErr, Instant)> = None;
        let mut tick_error: Option<PyErr> = None;
        let mut abandoned = false;
        let mut rx = done_rx;
        loop {
            let (back, finished) = py.detach(move || {
                let r = rx.recv_timeout(POLL);
                (rx, !matches!(r, Err(mpsc::RecvTimeoutError::Timeout)))
            });
            rx = back;
            let mut signalled = None;
            if let Err(e) = on_tick(py) {
                if e.is_instance_of::<PyKeyboardInterrupt>(py) {
                    signalled = Some(e);
                } else if tick_error.is_none() {
                    tick_error = Some(e);
                }
            }
            let signalled = signalled.or_else(|| py.check_signals().err());
            if finished {
                let out = handle.join().map_err(|_| {
                    PyRuntimeError::new_err("the flocksweep engine thread panicked")
                })?;
                if let Some(e) = interrupted.map(|(e, _)| e).or(signalled) {
                    return Err(e);
                }
                return match tick_error {
                    Some(e) => Err(e),
                    None => Ok(out),
                };
            }
            match (&interrupted, signalled) {
                (None, Some(e)) => {
                    on_interrupt(false);
                    interrupted = Some((e, Instant::now()));
                }
                (None, None) => {}
                (Some((_, at)), again) => {
                    // A second Ctrl-C or the grace period: stop waiting for running jobs.
                    if !abandoned && (again.is_some() || at.elapsed() >= GRACE) {
                        on_interrupt(true);
                        abandoned = true;
                    }
                }
            }
        }
    })
}
