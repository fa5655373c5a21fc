//! `flocksweep bench`: kernel and sweep throughput on this machine.

use std::time::Instant;

use clap::Args;
use flocksweep_model::rng::STREAM_NOISE;
use flocksweep_model::{Kernel, Neighbours, Params, RunOptions, Scratch, Seeds, State, step};

use crate::exit;

/// Flags of `flocksweep bench`.
#[derive(Debug, Args)]
pub(crate) struct BenchArgs {
    /// Agent counts to measure.
    #[arg(long, value_delimiter = ',', default_values_t = vec![100usize, 1000])]
    pub n: Vec<usize>,
    /// Kernels to measure (default: every one this CPU supports).
    #[arg(long, value_delimiter = ',')]
    pub kernels: Vec<Kernel>,
    /// Neighbour searches to measure.
    #[arg(long, value_delimiter = ',', default_values = ["all-pairs", "cells", "auto"])]
    pub pairs: Vec<Neighbours>,
    /// Sensing radius r of the measured runs.
    #[arg(long, default_value_t = 2.0)]
    pub radius: f64,
    /// Side L of the square the agents start in.
    #[arg(long, default_value_t = 10.0)]
    pub side: f64,
    /// Seconds to spend per measurement (at least).
    #[arg(long, default_value_t = 1.0)]
    pub seconds: f64,
    /// Jobs of the sweep-throughput measurement at the end (N = 100, t = 5, through the whole
    /// sweep engine on 1 and on 2 worker threads); 0 skips it.
    #[arg(long, default_value_t = 400)]
    pub sweep_jobs: u64,
    /// Instead: run every job of SPEC on this thread, one after the other, with no engine (no
    /// keys, no channel, no Parquet), and print the seconds they took: the bare compute that
    /// `scripts/bench_sweep.py` compares a real sweep against.
    #[arg(long, value_name = "SPEC")]
    pub bare: Option<std::path::PathBuf>,
}

/// CPU seconds used by this thread: unlike wall time, it does not count time the thread spent
/// waiting for a core, so measurements stay comparable on a busy machine.
pub(crate) fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "CLOCK_THREAD_CPUTIME_ID is available on Linux");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Nanoseconds per pair, steps per second (per CPU second) and the share of the 8 × 8 tiles
/// summed (1 for all-pairs, less where the default skips; NaN for the cell list) of one kernel
/// at N agents.
pub(crate) fn measure(
    kernel: Kernel,
    neighbours: Neighbours,
    p: &Params,
    seconds: f64,
) -> (f64, f64, f64) {
    let n = p.n_agents;
    let mut state = State::random(p, &Seeds::common(0, 0));
    let mut scratch = Scratch::with_neighbours(n, neighbours);
    let mut noise = Seeds::common(0, 0).stream(STREAM_NOISE);
    for _ in 0..10 {
        step(p, kernel, &mut state, &mut scratch, &mut noise);
    }
    let mut steps = 0u64;
    let (mut summed, mut tiles) = (0u64, 0u64);
    let start = Instant::now();
    let cpu_start = thread_cpu_seconds();
    while start.elapsed().as_secs_f64() < seconds {
        for _ in 0..16 {
            step(p, kernel, &mut state, &mut scratch, &mut noise);
            let (a, b) = scratch.tiles();
            summed += a;
            tiles += b;
        }
        steps += 16;
    }
    let per_step = (thread_cpu_seconds() - cpu_start) / steps as f64;
    let pairs = (n * (n - 1) / 2) as f64;
    let share = if neighbours == Neighbours::Cells {
        f64::NAN
    } else if tiles > 0 {
        summed as f64 / tiles as f64
    } else {
        1.0
    };
    (per_step / pairs * 1e9, 1.0 / per_step, share)
}

/// Throughput of the sweep engine (keys, channel, checkpoints, Parquet): `jobs` jobs of
/// N = 100, t = 5 into a temporary folder, on 1 and on 2 worker threads (wall time).
fn sweep_throughput(jobs: u64) -> anyhow::Result<()> {
    use flocksweep_sweep::{RunnerConfig, execute};
    use std::sync::{Arc, atomic::AtomicBool};
    let points = jobs.div_ceil(10).max(1);
    let spec = format!(
        "version = 1\nname = \"bench\"\nseed = 1\nrealizations = 10\n[model]\nn = 100\n\
         t_end = 5.0\n[grid]\nr = {{ linspace = [0.5, 4.0, {points}] }}\n"
    );
    let sweep = flocksweep_sweep::Sweep::from_str(&spec, "flocksweep bench")?;
    let mut rates = Vec::new();
    for threads in [1, 2] {
        let dir = tempfile::tempdir()?;
        let config = RunnerConfig {
            threads,
            kernel: Kernel::detect(),
            neighbours: Neighbours::Auto,
            checkpoint_interval: std::time::Duration::from_secs(60),
            batch_size: 1000,
            stop: Arc::new(AtomicBool::new(false)),
            abandon: Arc::new(AtomicBool::new(false)),
            shard: flocksweep_sweep::Shard::WHOLE,
            tool: crate::tool_info(),
            one_level: false,
        };
        let start = Instant::now();
        let outcome = execute(&sweep, dir.path(), &config, &|_| {})?;
        let wall = start.elapsed().as_secs_f64();
        anyhow::ensure!(outcome.finalized, "the benchmark sweep did not finish");
        let rate = outcome.ran as f64 / wall;
        println!(
            "sweep, {threads} thread{}: {} jobs (N = 100, t = 5) in {wall:.2} s, {rate:.0} jobs/s",
            if threads == 1 { "" } else { "s" },
            outcome.ran
        );
        rates.push(rate);
    }
    println!("sweep, 2 threads / 1 thread: {:.2}×", rates[1] / rates[0]);
    Ok(())
}

/// Runs every job of a spec sequentially through the model alone and reports the time.
fn bare(path: &std::path::Path) -> anyhow::Result<u8> {
    let sweep = flocksweep_sweep::Sweep::from_file(path).map_err(crate::exit::bad)?;
    let kernel = Kernel::detect();
    let start = Instant::now();
    let mut checksum = 0.0;
    for i in 0..sweep.job_count() {
        let point = (i / sweep.realizations as u64) as usize;
        let realization = i % sweep.realizations as u64;
        let params = &sweep.points.params(point);
        let seed = flocksweep_sweep::spec::job::point_seed(sweep.seed, sweep.seeding, params);
        let obs = flocksweep_model::run(
            params,
            &Seeds::common(seed, realization),
            RunOptions::new(kernel),
            &mut |_| {},
        );
        checksum += obs.map_or(0.0, |o| o.spread);
    }
    let wall = start.elapsed().as_secs_f64();
    println!(
        "{{\"jobs\": {}, \"bare_s\": {wall}, \"checksum\": {checksum}}}",
        sweep.job_count()
    );
    Ok(exit::OK)
}

/// Runs `flocksweep bench`.
pub(crate) fn bench(args: BenchArgs) -> anyhow::Result<u8> {
    if let Some(spec) = &args.bare {
        return bare(spec);
    }
    println!("detected kernel: {}", Kernel::detect().name());
    for &kernel in Kernel::ALL.iter().filter(|k| !k.is_supported()) {
        println!(
            "{}: not on this CPU (needs {})",
            kernel.name(),
            kernel.needs()
        );
    }
    println!(
        "{:<10} {:<10} {:>7} {:>12} {:>14} {:>8}",
        "kernel", "pairs", "N", "ns/pair", "steps/s", "tiles"
    );
    for &n in &args.n {
        for &kernel in Kernel::ALL {
            if !kernel.is_supported()
                || !(args.kernels.is_empty() || args.kernels.contains(&kernel))
            {
                continue;
            }
            for &nb in &args.pairs {
                let p = Params {
                    n_agents: n,
                    radius: args.radius,
                    box_side: args.side,
                    ..Params::paper_defaults()
                };
                let (ns, sps, share) = measure(kernel, nb, &p, args.seconds);
                let share = if share.is_nan() {
                    "-".to_string()
                } else {
                    format!("{:.1} %", 100.0 * share)
                };
                println!(
                    "{:<10} {:<10} {:>7} {:>12.3} {:>14.1} {:>8}",
                    kernel.name(),
                    nb.name(),
                    n,
                    ns,
                    sps,
                    share
                );
            }
        }
    }
    if args.sweep_jobs > 0 {
        sweep_throughput(args.sweep_jobs)?;
    }
    Ok(exit::OK)
}
