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
//! Safety, for a shared login node as Jupyter's: the server binds 127.0.0.1 unless told
//! otherwise, and every request (pages, `/api/*`, assets) must carry its token (drawn at
//! start and printed in the URL, then kept as an HttpOnly, SameSite=Strict cookie; or an
//! `Authorization: token` header) and a Host header naming a loopback address, the address
//! bound or a name allowed (`auth`), so neither another user of the node nor a page of
//! another site (DNS rebinding) is answered. The replay cache is the user's own, mode 0700,
//! refused if it is a symlink, another user's, open to others or inside a folder served
//! (`cache`). No answer names the path of a folder served or of the cache: the folders are
//! named as given or by their last name, and such paths in messages are replaced (`redact`). It never writes
//! into a sweep folder (checkpoints are read with damaged parts skipped, no lock is taken); a
//! request names a sweep by its id in the catalog, never by a path, so nothing outside the
//! folders given (or reached from them through a symlink) is ever read; unknown sweeps,
//! figures and points get a 404, malformed requests a 400, and files that cannot be read a
//! 500, each with a message; replays run a bounded number at a time.
//!
//! Layers, bottom to top: `catalog` (which folders are sweeps, their ids), `views` (a
//! folder read once per fingerprint: status, diagrams), `cache` (the replay cache's folder,
//! checked), `replays` (the replays in it), `pages` (the HTML), `auth` (the token and Host
//! checks) and `redact` (no path in an answer), the two middleware layers of `api` (the
//! routes).

mod api;
mod auth;
mod cache;
mod catalog;
mod error;
mod pages;
mod redact;
mod replays;
mod views;

#[cfg(test)]
mod router_tests;

use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

pub use auth::new_token;
pub use cache::default_cache;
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
    /// Where replays and their images are kept ([`default_cache`] by default): made mode
    /// 0700 if missing, and refused if it is a symlink, not the user's, open to other users,
    /// or inside a folder served.
    pub cache: PathBuf,
    /// Replays that may run at once; more are refused with 503 until one ends.
    pub max_replays: usize,
    /// The token every request must carry ([`new_token`] draws one); None lets in every
    /// request whose Host header passes.
    pub token: Option<String>,
    /// Names a request's Host header may give besides loopback names and `bind`.
    pub allow_hosts: Vec<String>,
}

/// A server that listens: what `on_ready` is told.
#[derive(Debug, Clone)]
pub struct Ready {
    /// The address it listens on.
    pub addr: SocketAddr,
    /// Sweep folders found under the roots.
    pub sweeps: usize,
    /// The token, if it asks for one.
    pub token: Option<String>,
}

impl Ready {
    /// The URL to open: the index, with the token (a browser keeps it as a cookie).
    pub fn url(&self) -> String {
        match &self.token {
            Some(t) => format!("http://{}/?token={t}", self.addr),
            None => format!("http://{}/", self.addr),
        }
    }
}

/// How long a stopping server waits for requests in flight (a replay may take longer: it is
/// left, and its unfinished folder is cleared at the next start).
const STOP_GRACE: Duration = Duration::from_secs(3);

/// Serves until Ctrl-C (or SIGTERM). `on_ready` is told the address once it listens.
pub fn serve(options: ServeOptions, on_ready: impl FnOnce(&Ready)) -> Result<(), ServeError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("flocksweep-serve")
        .build()
        .map_err(ServeError::Runtime)?;
    let result = runtime.block_on(run(options, on_ready));
    runtime.shutdown_timeout(Duration::from_secs(1));
    result
}

async fn run(options: ServeOptions, on_ready: impl FnOnce(&Ready)) -> Result<(), ServeError> {
    let (app, sweeps) = app(&options).await?;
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
    on_ready(&Ready {
        addr: local,
        sweeps,
        token: options.token.clone(),
    });
    let stop = Arc::new(tokio::sync::Notify::new());
    let signalled = stop.clone();
    let server = axum::serve(listener, app).with_graceful_shutdown(async move {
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

/// The router of `options`, its checks done (token, allowed hosts, roots, cache), and the
/// sweep folders it found.
async fn app(options: &ServeOptions) -> Result<(axum::Router, usize), ServeError> {
    if let Some(t) = &options.token {
        auth::check_token(t)?;
    }
    let allowed = options
        .allow_hosts
        .iter()
        .map(|n| auth::allowed_name(n))
        .collect::<Result<Vec<_>, _>>()?;
    let catalog = catalog::Catalog::new(&options.roots)?;
    let canonical_roots: Vec<PathBuf> = catalog.roots().iter().map(|r| r.1.clone()).collect();
    let cache = cache::prepare(&options.cache, &canonical_roots)?;
    // Each root's path as given, absolute and canonical (the redactor adds the last two).
    let mut hidden: Vec<(PathBuf, String)> = options
        .roots
        .iter()
        .cloned()
        .zip(catalog.shown_roots().iter().cloned())
        .collect();
    hidden.push((options.cache.clone(), redact::CACHE_NAME.to_string()));
    hidden.push((cache.clone(), redact::CACHE_NAME.to_string()));
    let redactor = Arc::new(redact::Redactor::new(&hidden));
    let guard = Arc::new(auth::Guard::new(
        options.token.clone(),
        options.bind,
        allowed,
    ));
    let replays = replays::Replays::new(cache, options.max_replays);
    let state = Arc::new(api::AppState::new(catalog, replays));
    let sweeps = state.catalog.snapshot().await.entries.len();
    Ok((api::router(state, guard, redactor), sweeps))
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
