//! `flocksweep serve`: a live local web page of every sweep folder under the folders given.
//!
//! - The index lists each sweep: name, description, done/total, failed, the refine level,
//!   throughput and time left (as `flocksweep status` computes them) and whether it is
//!   running (its folder lock).
//! - A sweep's page shows its phase diagrams, drawn by the plot crate from what is finished
//!   so far ([`flocksweep_plot::Diagrams`]), its spec and its provenance, and refreshes them
//!   by itself: its script polls a small state record and swaps the figures when the folder's
//!   fingerprint changes (a new checkpoint, a level's mesh, the final files).
//! - A click on a diagram picks a grid point and shows its realizations' rows; a button
//!   replays one (`flocksweep_sweep::inspect::replay`) and shows its snapshot or animation, cached in
//!   a folder of the server's own, never in the sweep folder.
//!
//! Safety: the server binds 127.0.0.1 unless told otherwise; it never writes into a sweep
//! folder (checkpoints are read with damaged parts skipped, no lock is taken); a request
//! names a sweep by its id in the catalog, never by a path, so nothing outside the folders
//! given (or reached from them through a symlink) is ever read; unknown sweeps, points and
//! malformed requests get a 4xx with a message; replays run a bounded number at a time.
//!
//! Layers, bottom to top: `catalog` (which folders are sweeps, their ids), `views` (a
//! folder read once per fingerprint: status, diagrams), `replays` (the replay cache),
//! `pages` (the HTML), `api` (the routes).

mod api;
mod catalog;
mod error;
mod pages;
mod replays;
mod views;

use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

pub use error::ServeError;

/// How to serve.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// The folders whose sweep folders are served (each a sweep folder or a folder holding
    /// some, at any depth up to [`catalog::MAX_DEPTH`]).
    pub roots: Vec<PathBuf>,
    /// Address to bind.
    pub bind: IpAddr,
    /// Port (0: any free one).
    pub port: u16,
    /// Where replays and their images are kept.
    pub cache: PathBuf,
    /// Replays that may run at once; more are refused with 503 until one ends.
    pub max_replays: usize,
}

/// How long a stopping server waits for requests in flight (a replay may take longer: it is
/// left, and its unfinished folder is cleared at the next start).
const STOP_GRACE: Duration = Duration::from_secs(3);

/// Serves until Ctrl-C (or SIGTERM). `on_ready` is told the address once it listens.
pub fn serve(
    options: ServeOptions,
    on_ready: impl FnOnce(SocketAddr, usize),
) -> Result<(), ServeError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("flocksweep-serve")
        .build()
        .map_err(ServeError::Runtime)?;
    let result = runtime.block_on(run(options, on_ready));
    runtime.shutdown_timeout(Duration::from_secs(1));
    result
}

async fn run(
    options: ServeOptions,
    on_ready: impl FnOnce(SocketAddr, usize),
) -> Result<(), ServeError> {
    let catalog = catalog::Catalog::new(&options.roots)?;
    let replays = replays::Replays::new(options.cache.clone(), options.max_replays)?;
    let state = Arc::new(api::AppState::new(catalog, replays));
    let sweeps = state.catalog.snapshot().await.entries.len();
    let addr = SocketAddr::new(options.bind, options.port);
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|source| ServeError::Bind {
            addr,
            error: source,
        })?;
    let local = listener.local_addr().map_err(|source| ServeError::Bind {
        addr,
        error: source,
    })?;
    let signal = shutdown_signal();
    on_ready(local, sweeps);
    let stop = Arc::new(tokio::sync::Notify::new());
    let signalled = stop.clone();
    let server = axum::serve(listener, api::router(state)).with_graceful_shutdown(async move {
        signal.await;
        eprintln!(
            "stopping: waiting up to {} s for requests in flight",
            STOP_GRACE.as_secs()
        );
        signalled.notify_waiters();
    });
    let deadline = async {
        stop.notified().await;
        tokio::time::sleep(STOP_GRACE).await;
    };
    tokio::select! {
        r = server => r.map_err(ServeError::Serve),
        () = deadline => Ok(()),
    }
}

/// Ctrl-C, or SIGTERM on Unix, listened for from the moment this is called (so that a
/// signal sent as soon as the address is printed is not lost).
fn shutdown_signal() -> impl std::future::Future<Output = ()> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        let int = signal(SignalKind::interrupt());
        let term = signal(SignalKind::terminate());
        async move {
            match (int, term) {
                (Ok(mut int), Ok(mut term)) => {
                    tokio::select! {
                        _ = int.recv() => {},
                        _ = term.recv() => {},
                    }
                }
                _ => {
                    let _ = tokio::signal::ctrl_c().await;
                }
            }
        }
    }
    #[cfg(not(unix))]
    async {
        let _ = tokio::signal::ctrl_c().await;
    }
}
