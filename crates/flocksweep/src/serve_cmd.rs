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
    /// everyone who can reach it (there is no login), and a warning says so.
    #[arg(long, default_value = "127.0.0.1")]
    pub bind: IpAddr,
    /// Where replays and their images are kept (never in a sweep folder)
    /// [default: the system's temporary folder, flocksweep-serve/].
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
            "warning: --bind {}: serving to every machine that can reach this address; the \
             pages show the sweeps' specs, results and host names and start replays, with no \
             login. Use --bind 127.0.0.1 (the default) and an SSH tunnel to view from elsewhere.",
            args.bind
        );
    }
    let cache = args
        .cache
        .unwrap_or_else(|| std::env::temp_dir().join("flocksweep-serve"));
    let options = ServeOptions {
        roots: roots.clone(),
        bind: args.bind,
        port: args.port,
        cache,
        max_replays: args.max_replays as usize,
    };
    let shown: Vec<String> = roots.iter().map(|r| r.display().to_string()).collect();
    let result = run_server(options, |addr, sweeps| {
        println!(
            "serving {sweeps} sweep folder{} under {} at http://{addr}/ (Ctrl-C stops)",
            if sweeps == 1 { "" } else { "s" },
            shown.join(", ")
        );
    });
    match result {
        Ok(()) => {
            eprintln!("stopped");
            Ok(exit::OK)
        }
        Err(e @ (ServeError::Root { .. } | ServeError::Bind { .. } | ServeError::Cache { .. })) => {
            Err(bad(anyhow!(e)))
        }
        Err(e) => Err(anyhow!(e)),
    }
}
