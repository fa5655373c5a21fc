//! What one job will need before it runs: peak memory and cost, from n, l and r, and the
//! guard that refuses a sweep (or a `flocksweep run`) whose largest job is over the budget.
//!
//! The estimate follows today's code (docs/PERFORMANCE.md has the layout): the state and its
//! per-agent buffers, the cell list and the grid's sorted copies are linear in n; the proximity
//! graph of G0 (and of the final state) is an edge list of `(u32, u32)` pairs, grown by
//! doubling, turned into a CSR Laplacian for λ2 above 500 agents, with a Lanczos basis of at
//! most 2²³ values (or 64 vectors); at most 500 agents λ2 is a dense eigenproblem. The number
//! of edges is n·k/2, where k, the neighbours per agent, is taken at the start density (the
//! initial square: side l for flocking, 2 for aggregation), ignoring edge effects, so it is an
//! upper bound for the start. A flock that contracts later has more neighbours than this says.

use std::fmt;

use flocksweep_model::Params;
use thiserror::Error;

use crate::spec::Sweep;

/// Bytes per agent of everything linear in n: positions, headings and their next values, the
/// step's aligned buffers, the cell list and its sorted copies, the graph's grid sort, the
/// union–find arrays, the CSR row starts and the Lanczos vectors' fixed part.
const BYTES_PER_AGENT: f64 = 1024.0;

/// Bytes per edge at the peak of λ2(G0): the edge list (8 bytes, up to twice that while it
/// doubles) and the CSR neighbour lists (2 × 4 bytes) alive together.
const BYTES_PER_EDGE: f64 = 24.0;

/// The process's own fixed part (binary, thread stacks, allocator, Parquet writer).
const BASE_BYTES: f64 = 64.0 * 1024.0 * 1024.0;

/// What one job will need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JobEstimate {
    /// Agents.
    pub n: usize,
    /// Box side.
    pub l: f64,
    /// Sensing radius.
    pub r: f64,
    /// Neighbours per agent at the start density, at most n − 1.
    pub neighbours: f64,
    /// Edges of the proximity graph at the start, n·k/2.
    pub edges: f64,
    /// Peak resident bytes of the job.
    pub peak_bytes: f64,
    /// Pair tests per step (cell list: about 9/π · k per agent; all pairs below that).
    pub pairs_per_step: f64,
    /// Steps of the run.
    pub steps: u64,
}

impl JobEstimate {
    /// The estimate for one parameter set.
    pub fn of(p: &Params) -> JobEstimate {
        let n = p.n_agents as f64;
        let side = p.start_side();
        let others = (n - 1.0).max(0.0);
        let area = std::f64::consts::PI * p.radius * p.radius;
        let neighbours = (others * area / (side * side)).min(others);
        let edges = n * neighbours / 2.0;
        let dense = if p.n_agents <= flocksweep_model::graph::DENSE_LAMBDA2_MAX {
            // The Laplacian, the eigensolver's copy and its workspace.
            4.0 * 8.0 * n * n
        } else {
            0.0
        };
        let lanczos = 8.0 * (1000.0 * n).min((1u64 << 23) as f64).max(64.0 * n);
        let peak_bytes =
            BASE_BYTES + BYTES_PER_AGENT * n + BYTES_PER_EDGE * edges + dense + lanczos;
        // The cell list tests the 3 × 3 cells of side r around each agent: 9/π times the
        // neighbours; never more than all pairs.
        let pairs_per_step = (n * neighbours * 9.0 / std::f64::consts::PI / 2.0)
            .max(n)
            .min(n * others / 2.0);
        JobEstimate {
            n: p.n_agents,
            l: p.box_side,
            r: p.radius,
            neighbours,
            edges,
            peak_bytes,
            pairs_per_step,
            steps: p.steps(),
        }
    }

    /// Pair tests of the whole run.
    pub fn pair_tests(&self) -> f64 {
        self.pairs_per_step * self.steps as f64
    }
}

impl fmt::Display for JobEstimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "n = {}, l = {}, r = {}: {:.3e} neighbours per agent at the start density, {:.3e} graph edges, peak memory about {}, {:.3e} pair tests ({} steps)",
            self.n,
            self.l,
            self.r,
            self.neighbours,
            self.edges,
            format_bytes(self.peak_bytes),
            self.pair_tests(),
            self.steps
        )
    }
}

/// Bytes as MB, GB or TB with three significant digits.
pub fn format_bytes(bytes: f64) -> String {
    let units = [("TB", 1e12), ("GB", 1e9), ("MB", 1e6)];
    for (unit, size) in units {
        if bytes >= size {
            return format!("{:.3} {unit}", bytes / size);
        }
    }
    format!("{:.3} MB", bytes / 1e6)
}

/// Parses a memory size: bytes, or a number with K, M, G or T (powers of 1000; KiB, MiB, GiB,
/// TiB for powers of 1024; P and E too), e.g. `12G`, `500MB`, `1.5GiB` (the `bytesize` crate).
pub fn parse_bytes(text: &str) -> Result<u64, String> {
    let t = text.trim();
    // bytesize reads a bare fraction only with a unit; a bare number is bytes, as it was here.
    let sized = if t.bytes().all(|b| b.is_ascii_digit() || b == b'.') {
        format!("{t}B")
    } else {
        t.to_string()
    };
    let bytes = sized.parse::<bytesize::ByteSize>().map_err(|_| {
        format!(
            "{text:?}: expected a size such as 12G or 500MB (units K, M, G, T or KiB, MiB, GiB, TiB)"
        )
    })?;
    if bytes.as_u64() == 0 {
        return Err(format!("{text:?}: give a positive size"));
    }
    Ok(bytes.as_u64())
}

/// The default budget: half the machine's memory (its total RAM as `sysinfo` reads it:
/// `MemTotal` of `/proc/meminfo` on Linux, `hw.memsize` on macOS), or 4 GB where that cannot
/// be read.
pub fn default_budget() -> u64 {
    use sysinfo::{MemoryRefreshKind, RefreshKind, System};
    let system = System::new_with_specifics(
        RefreshKind::nothing().with_memory(MemoryRefreshKind::nothing().with_ram()),
    );
    match system.total_memory() {
        0 => 4_000_000_000,
        total => total / 2,
    }
}

/// A job over the memory budget.
#[derive(Debug, Error)]
#[error(
    "{what}: the largest job ({estimate}) needs more than the memory budget of {budget}; lower n or r, or raise l",
    budget = format_bytes(*budget as f64)
)]
pub struct OverBudget {
    /// Where: the spec file, or `flocksweep run`.
    pub what: String,
    /// The largest job's estimate.
    pub estimate: JobEstimate,
    /// The budget in bytes.
    pub budget: u64,
}

/// The job of `sweep` with the largest peak memory (the first of equals).
pub fn largest(sweep: &Sweep) -> Option<JobEstimate> {
    let mut best: Option<JobEstimate> = None;
    for point in sweep.points.iter() {
        let e = JobEstimate::of(&point.params);
        if best.is_none_or(|b| e.peak_bytes > b.peak_bytes) {
            best = Some(e);
        }
    }
    best
}

/// Refuses a sweep whose largest job is over `budget` bytes: each worker thread runs one job
/// at a time, so the guard is per job (the threads share the rest of the budget).
pub fn check_sweep(sweep: &Sweep, what: &str, budget: u64) -> Result<(), OverBudget> {
    match largest(sweep) {
        Some(e) => check(e, what, budget),
        None => Ok(()),
    }
}

/// Refuses one job over `budget` bytes.
pub fn check(estimate: JobEstimate, what: &str, budget: u64) -> Result<(), OverBudget> {
    if estimate.peak_bytes > budget as f64 {
        return Err(OverBudget {
            what: what.to_string(),
            estimate,
            budget,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(n: usize, l: f64, r: f64) -> Params {
        Params {
            n_agents: n,
            box_side: l,
            radius: r,
            ..Params::paper_defaults()
        }
    }

    #[test]
    fn neighbours_follow_the_start_density_and_saturate_at_all_others() {
        let e = JobEstimate::of(&params(1001, 100.0, 1.0));
        assert!((e.neighbours - 1000.0 * std::f64::consts::PI / 1e4).abs() < 1e-12);
        // A radius beyond the box: everybody is everybody's neighbour.
        let full = JobEstimate::of(&params(300, 10.0, 50.0));
        assert_eq!(full.neighbours, 299.0);
        assert_eq!(full.edges, 300.0 * 299.0 / 2.0);
        assert_eq!(full.pairs_per_step, 300.0 * 299.0 / 2.0);
    }

    #[test]
    fn the_mistyped_spec_of_the_issue_is_far_over_any_machine() {
        // N = 3·10⁶ at the default L = 10: ~10⁵ neighbours each, ~10¹¹ edges.
        let e = JobEstimate::of(&params(3_000_000, 10.0, 2.0));
        assert!(e.edges > 1e11, "{e}");
        assert!(e.peak_bytes > 1e12, "{e}");
        let err = check(e, "big.toml", 12_000_000_000)
            .unwrap_err()
            .to_string();
        assert!(err.contains("n = 3000000, l = 10, r = 2"), "{err}");
        assert!(err.contains("12.000 GB"), "{err}");
        // The paper's N = 100 is tiny.
        assert!(JobEstimate::of(&params(100, 10.0, 2.0)).peak_bytes < 1e8);
    }

    #[test]
    fn sizes_parse_with_units_and_bad_ones_name_the_value() {
        assert_eq!(parse_bytes("12G"), Ok(12_000_000_000));
        assert_eq!(parse_bytes("500MB"), Ok(500_000_000));
        assert_eq!(parse_bytes("1GiB"), Ok(1 << 30));
        assert_eq!(parse_bytes("4096"), Ok(4096));
        for bad in ["", "G", "12Q", "-1G", "0"] {
            let e = parse_bytes(bad).unwrap_err();
            // The value, not a flag: the front end names its flag (clap: `--max-memory`, the
            // e2e `faults` test) or keyword.
            assert!(e.starts_with(&format!("{bad:?}: ")), "{bad}: {e}");
        }
    }

    #[test]
    fn sizes_read_as_before_bytesize() {
        // What the hand-written parser gave, worked out by hand.
        for (text, bytes) in [
            ("12 G", 12_000_000_000),
            (" 8g ", 8_000_000_000),
            ("1.5GiB", 1_610_612_736),
            ("2KiB", 2048),
            ("3T", 3_000_000_000_000),
            ("0.5MB", 500_000),
            ("7B", 7),
            ("1.5", 1),
        ] {
            assert_eq!(parse_bytes(text), Ok(bytes), "{text}");
        }
        for bad in ["0.1", "inf", "1e3", "12 Q", "1.2.3G"] {
            let e = parse_bytes(bad).unwrap_err();
            assert!(e.contains(&format!("{bad:?}")), "{bad}: {e}");
        }
    }

    /// Half of `MemTotal` in `/proc/meminfo`, read by hand as the budget was before `sysinfo`.
    #[cfg(target_os = "linux")]
    fn proc_budget() -> u64 {
        let kib: u64 = std::fs::read_to_string("/proc/meminfo")
            .unwrap()
            .lines()
            .find_map(|l| l.strip_prefix("MemTotal:"))
            .unwrap()
            .trim()
            .trim_end_matches("kB")
            .trim()
            .parse()
            .unwrap();
        kib * 1024 / 2
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn on_linux_the_budget_is_half_of_memtotal_as_before() {
        // MemTotal does not change between two reads (only memory hotplug would change it).
        assert_eq!(default_budget(), proc_budget());
    }
}
