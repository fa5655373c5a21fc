//! Timings of the proximity graph and its λ2 at sizes above the unit tests', through the
//! model crate's public API: `cargo bench -p flocksweep-model` (add `-- proximity_edges` or
//! `-- lambda2` for one group). They were `#[ignore]` tests in `graph.rs` and `spectral.rs`.
//!
//! Few samples and short measurement windows keep the whole run within a few minutes on a
//! small shared machine; the spread criterion reports says how far to trust each number.

use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkGroup, BenchmarkId, Criterion, criterion_group, criterion_main};
use flocksweep_model::graph::{
    lambda2, lambda2_sparse, proximity_edges, proximity_edges_all_pairs,
};

/// N points uniform in [0, side)² from a SplitMix64 stream, so every run times the same
/// graphs.
fn uniform_square(n: usize, side: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut state = seed;
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * side
    };
    let x: Vec<f64> = (0..n).map(|_| next()).collect();
    let y: Vec<f64> = (0..n).map(|_| next()).collect();
    (x, y)
}

/// Short windows: a single all-pairs search at N = 10,000 takes about 0.1 s.
fn configure(group: &mut BenchmarkGroup<'_, criterion::measurement::WallTime>) {
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
}

/// `proximity_edges` (a grid of cells above 512 agents) against the all-pairs loop it must
/// agree with, at N = 10,000 in L = 10 for radii from sparse to dense.
fn bench_proximity_edges(c: &mut Criterion) {
    let (x, y) = uniform_square(10_000, 10.0, 7);
    let mut group = c.benchmark_group("proximity_edges");
    configure(&mut group);
    for r in [0.2, 0.5, 1.0, 2.0] {
        let edges = proximity_edges(&x, &y, r);
        assert!(
            edges == proximity_edges_all_pairs(&x, &y, r),
            "the grid and all pairs disagree at r = {r}"
        );
        let id = format!("N=10000 L=10 r={r} ({} edges)", edges.len());
        group.bench_function(BenchmarkId::new("grid", &id), |b| {
            b.iter(|| proximity_edges(black_box(&x), black_box(&y), black_box(r)))
        });
        group.bench_function(BenchmarkId::new("all_pairs", &id), |b| {
            b.iter(|| proximity_edges_all_pairs(black_box(&x), black_box(&y), black_box(r)))
        });
    }
    group.finish();
}

/// The edges of an a × b grid graph.
fn grid_graph(a: u32, b: u32) -> Vec<(u32, u32)> {
    let mut edges = Vec::new();
    for i in 0..a {
        for j in 0..b {
            let v = i * b + j;
            if i + 1 < a {
                edges.push((v, v + b));
            }
            if j + 1 < b {
                edges.push((v, v + 1));
            }
        }
    }
    edges
}

/// A graph whose λ2 is known in closed form.
struct KnownGraph {
    name: String,
    n: usize,
    edges: Vec<(u32, u32)>,
    lambda2: f64,
}

/// `lambda2` (dense up to 500 vertices, Lanczos above) on random geometric graphs of the sizes
/// a sweep meets, and the sparse path on graphs whose λ2 is known in closed form and which
/// converge slowly (a cycle's two smallest eigenvalues are equal).
///
/// Sparser or longer graphs take seconds a call (measured on 2 shared cores: N = 10,000 at
/// r = 0.2 in L = 10 took 6.6 s, at r = 2.5 in L = 100 2.5 s, a path of 1,000 vertices 3.9 s
/// and of 3,000 43 s, a cycle of 2,000 7.6 s), so at criterion's 10 samples at least they are
/// left out to keep the run within minutes.
fn bench_lambda2(c: &mut Criterion) {
    let mut group = c.benchmark_group("lambda2");
    configure(&mut group);
    for (n, side, r) in [
        (10_000usize, 10.0, 1.0),
        (10_000, 10.0, 0.5),
        (1000, 10.0, 1.0),
        (2000, 10.0, 1.0),
    ] {
        let (x, y) = uniform_square(n, side, 7);
        let edges = proximity_edges(&x, &y, r);
        let id = format!(
            "N={n} L={side} r={r} (mean degree {:.1})",
            2.0 * edges.len() as f64 / n as f64
        );
        group.bench_function(BenchmarkId::new("random_geometric", id), |b| {
            b.iter(|| lambda2(black_box(n), black_box(&edges)))
        });
    }
    let n = 1000u32;
    let mut cycle: Vec<_> = (0..n - 1).map(|i| (i, i + 1)).collect();
    cycle.push((n - 1, 0));
    let mut known = vec![KnownGraph {
        name: format!("cycle {n}"),
        n: n as usize,
        edges: cycle,
        lambda2: 4.0 * (PI / n as f64).sin().powi(2),
    }];
    for (a, b) in [(50u32, 50u32), (100, 30), (300, 10)] {
        known.push(KnownGraph {
            name: format!("grid {a}x{b}"),
            n: (a * b) as usize,
            edges: grid_graph(a, b),
            lambda2: 4.0 * (PI / (2.0 * a.max(b) as f64)).sin().powi(2),
        });
    }
    for graph in &known {
        // A timing of a wrong answer is worth nothing: check it once first.
        let got = lambda2_sparse(graph.n, &graph.edges);
        let rel = (got - graph.lambda2).abs() / graph.lambda2;
        assert!(rel < 1e-8, "{}: λ2 = {got} (rel err {rel:.1e})", graph.name);
        group.bench_function(BenchmarkId::new("sparse_known", &graph.name), |b| {
            b.iter(|| lambda2_sparse(black_box(graph.n), black_box(&graph.edges)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_proximity_edges, bench_lambda2);
criterion_main!(benches);
