//! `flocksweep serve`: the flags, the warnings, and the server of the `flocksweep-serve`
//! crate.

use std::net::IpAddr;
use std::path::PathBuf;

use anyhow::anyhow;
use clap::Args;
use flocksweep_serve::{ServeError, ServeOptions, serve as run_server};

use crate::exit::{self, bad};

/// Flags of `flocksweep serve`.
#[derive(Debug, Args)]
pub(crate) struct ServeArgs {
    /// Folders whose sweep folders (any folder with a spec.toml, up to 4 levels down) are
    /// served; a sweep folder itself may be given [default: results].
    #[arg(value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Port to listen on (0: any free port; the address is printed).
    #[arg(long, default_value_t = 8050)]
    pub port: u16,
    /// Address to bind. The default serves this machine only; any other address serves
    /// everyone who can reach it (with the token, over plain HTTP), and a warning says so.
    #[arg(long, default_value = "127.0.0.1")]
    pub bind: IpAddr,
    /// The token every request must carry (in the printed URL, then a cookie)
    /// [default: a new random one at each start].
    #[arg(
        long,
        value_name = "TOKEN",
        env = "FLOCKSWEEP_SERVE_TOKEN",
        hide_env_values = true
    )]
    pub token: Option<String>,
    /// Serve without a token: anyone with an account on this machine can then read every
    /// sweep served and start replays (a warning says so). Not with --token or
    /// FLOCKSWEEP_SERVE_TOKEN.
    #[arg(long, conflicts_with = "token")]
    pub no_token: bool,
    /// A host name the browser may reach the server by besides localhost, a loopback address
    /// and --bind (say, a node's name with --bind); may be repeated.
    #[arg(long, value_name = "NAME")]
    pub allow_host: Vec<String>,
    /// Where replays and their images are kept (never in a sweep folder; made mode 0700,
    /// refused if it is a symlink, another user's, open to others or inside a folder served)
    /// [default: $XDG_CACHE_HOME/flocksweep/serve, else ~/.cache/flocksweep/serve].
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Replays that may run at once; a click beyond that is asked to wait.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u16).range(1..=64))]
    pub max_replays: u16,
}

/// Runs `flocksweep serve` until Ctrl-C.
pub(crate) fn serve(args: ServeArgs) -> anyhow::Result<u8> {
    let roots = if args.dirs.is_empty() {
        vec![PathBuf::from("results")]
    } else {
        args.dirs
    };
    if !args.bind.is_loopback() {
        eprintln!(
            "warning: --bind {}: serving to every machine that can reach this address, over \
             plain HTTP, so the token can be read on the way; the pages show the sweeps' specs, \
             results and host names and start replays. Use --bind 127.0.0.1 (the default) and \
             an SSH tunnel to view from elsewhere. A browser's Host must be this address, or a \
             name given with --allow-host NAME.",
            args.bind
        );
    }
    if args.no_token {
        eprintln!(
            "warning: --no-token: anyone with an account on this machine{} can open these \
             pages, read every sweep served (specs, results, host names) and start replays; \
             leave --no-token out to have a token asked for.",
            if args.bind.is_loopback() {
                ""
            } else {
                " or who can reach this address"
            }
        );
    }
    let token = match (args.no_token, args.token) {
        (true, _) => None,
        (false, Some(t)) => Some(t),
        (false, None) => Some(flocksweep_serve::new_token().map_err(|e| anyhow!(e))?),
    };
    let cache = match args.cache {
        Some(c) => c,
        None => flocksweep_serve::default_cache().map_err(|e| bad(anyhow!(e)))?,
    };
    let options = ServeOptions {
        roots: roots.clone(),
        bind: args.bind,
        port: args.port,
        cache,
        max_replays: args.max_replays as usize,
        token,
        allow_hosts: args.allow_host,
    };
    let shown: Vec<String> = roots.iter().map(|r| r.display().to_string()).collect();
    let result = run_server(options, |ready| {
        println!(
            "serving {} sweep folder{} under {} at {} (Ctrl-C stops)",
            ready.sweeps,
            if ready.sweeps == 1 { "" } else { "s" },
            shown.join(", "),
            ready.url()
        );
    });
    match result {
        Ok(()) => {
            eprintln!("stopped");
            Ok(exit::OK)
        }
        Err(
            e @ (ServeError::Root { .. }
            | ServeError::Bind { .. }
            | ServeError::Cache { .. }
            | ServeError::UnsafeCache { .. }
            | ServeError::Token(_)
            | ServeError::AllowHost { .. }),
        ) => Err(bad(anyhow!(e))),
        Err(e) => Err(anyhow!(e)),
    }
}
