use super::super::{Rule, wilson_interval};
use super::*;
use flocksweep_model::obs;

/// The fraction column of `synchronized`.
fn sync_fraction() -> &'static str {
    obs::SYNCHRONIZED.def().fraction.expect("a fraction").column
}

fn threshold(t: f64, confidence: Option<f64>) -> Criterion {
    Criterion {
        obs: sync_fraction().into(),
        column: sync_fraction().into(),
        rule: Rule::Threshold(t),
        confidence,
    }
}

fn on_values(rule: Rule, obs: &str) -> Criterion {
    Criterion {
        obs: obs.into(),
        column: format!("{obs}_mean"),
        rule,
        confidence: None,
    }
}

/// Runs every level of a plane, the criteria reading `value(i, j)` at the computed nodes;
/// returns the schedule.
fn run(
    (nx, ny): (usize, usize),
    (levels, halo, split): (u8, u32, Split),
    criteria: &[Criterion],
    value: impl Fn(usize, usize) -> Estimate,
) -> PlaneSchedule {
    let mut s = PlaneSchedule::new(nx, ny, levels, halo, split);
    while !s.is_final() {
        let v: Vec<Option<Estimate>> = (0..nx * ny)
            .map(|n| (s.node_level[n] != NOT_COMPUTED).then(|| value(n / ny, n % ny)))
            .collect();
        s.advance(criteria, &vec![v; criteria.len()]);
    }
    s
}

/// Every level on the classes `class(i, j)`: a cell disagrees when its corners' classes differ.
fn schedule(
    nx: usize,
    ny: usize,
    levels: u8,
    halo: u32,
    class: impl Fn(usize, usize) -> bool,
) -> PlaneSchedule {
    let c = [threshold(0.5, None)];
    run((nx, ny), (levels, halo, Split::Both), &c, |i, j| {
        Estimate::exact(f64::from(u8::from(class(i, j))))
    })
}

fn computed(s: &PlaneSchedule) -> usize {
    s.node_level.iter().filter(|&&l| l != NOT_COMPUTED).count()
}

#[test]
fn level_zero_takes_every_stride_th_value_and_both_ends() {
    assert_eq!(coords(9, 4), [0, 4, 8]);
    assert_eq!(coords(10, 4), [0, 4, 8, 9]);
    assert_eq!(coords(5, 1), [0, 1, 2, 3, 4]);
    let s = PlaneSchedule::new(10, 9, 2, 1, Split::Both);
    let level0: Vec<(usize, usize)> = s.nodes_at(0).map(|n| (n / 9, n % 9)).collect();
    let want: Vec<(usize, usize)> = [0, 4, 8, 9]
        .iter()
        .flat_map(|&x| [0, 4, 8].map(|y| (x, y)))
        .collect();
    assert_eq!(level0, want);
    let line = PlaneSchedule::new(10, 1, 2, 1, Split::Both);
    assert_eq!(line.nodes_at(0).collect::<Vec<_>>(), [0, 4, 8, 9]);
    assert_eq!(line.cells(), 3);
}

/// A circle crosses the plane: every finest cell the curve crosses ends up with all four
/// corners computed, so nothing near the boundary is interpolated.
#[test]
fn every_cell_the_boundary_crosses_is_refined_to_the_finest_level() {
    for (nx, ny, levels) in [(33, 33, 4), (37, 30, 3), (100, 100, 4), (21, 50, 2)] {
        let (cx, cy, rad) = (0.45 * nx as f64, 0.6 * ny as f64, 0.35 * nx.min(ny) as f64);
        let f = |i: usize, j: usize| (i as f64 - cx).hypot(j as f64 - cy) - rad;
        let inside = |i: usize, j: usize| f(i, j) < 0.0;
        for halo in [0, 1] {
            let s = schedule(nx, ny, levels, halo, inside);
            assert!(s.is_final());
            let mut crossed = 0;
            for i in 0..nx - 1 {
                for j in 0..ny - 1 {
                    let k = [
                        inside(i, j),
                        inside(i, j + 1),
                        inside(i + 1, j),
                        inside(i + 1, j + 1),
                    ];
                    if k.iter().all(|&x| x == k[0]) {
                        continue;
                    }
                    crossed += 1;
                    for (x, y) in [(i, j), (i, j + 1), (i + 1, j), (i + 1, j + 1)] {
                        assert_ne!(
                            s.node_level[x * ny + y],
                            NOT_COMPUTED,
                            "{nx}x{ny} levels {levels} halo {halo}: cell ({i}, {j}) is crossed"
                        );
                    }
                }
            }
            assert!(crossed > 0);
            assert!(
                computed(&s) < nx * ny,
                "{nx}x{ny}: refinement computed everything"
            );
            // Interpolating the class as 0/1 gives every node its true class.
            let values: Vec<Option<f64>> = (0..nx * ny)
                .map(|n| Some(f64::from(u8::from(inside(n / ny, n % ny)))))
                .collect();
            let filled = s.fill(&values, false);
            for n in 0..nx * ny {
                assert_eq!(filled[n], values[n], "node {n}");
            }
        }
    }
}

/// Halo 1 adds exactly the neighbouring cells of a disagreeing cell at each level.
#[test]
fn halo_refines_the_neighbouring_cells() {
    let c = [threshold(0.5, None)];
    let one = |at: (usize, usize), n: usize| {
        move |node: usize| {
            Some(Estimate::exact(f64::from(u8::from(
                (node / n, node % n) == at,
            ))))
        }
    };
    // One disagreeing node in the middle of a 17 × 17 plane at level 0 (stride 8): level 0
    // has 2 × 2 cells, all touching (8, 8): all are refined either way.
    let mut s = PlaneSchedule::new(17, 17, 3, 0, Split::Both);
    s.advance(&c, &[(0..289).map(one((8, 8), 17)).collect()]);
    assert_eq!(s.nodes_at(1).count(), 25 - 9);
    // A corner node of a 33 × 33 plane at stride 8: only the corner cell disagrees.
    for (halo, cells) in [(0u32, 1usize), (1, 4), (2, 9)] {
        let mut s = PlaneSchedule::new(33, 33, 3, halo, Split::Both);
        s.advance(&c, &[(0..33 * 33).map(one((0, 0), 33)).collect()]);
        let side = 2 * cells.isqrt() + 1; // nodes per side of the refined square, stride 4
        assert_eq!(
            s.nodes_at(1).count(),
            side * side - (cells.isqrt() + 1).pow(2),
            "halo {halo}"
        );
    }
}

/// An axis whose length is not 2^levels + 1: the last cell is shorter, and is carried to
/// the next level whole when the next stride adds no coordinate inside it.
#[test]
fn short_edge_cells_at_the_end_of_an_axis() {
    // 11 values, 3 levels: level 0 at 0, 8, 10; level 1 at 0, 4, 8, 10; level 2 at 0, 2,
    // …, 10; level 3 every value.
    let class = |_: usize, j: usize| j >= 9;
    let s = schedule(3, 11, 1, 0, class);
    assert!(s.is_final());
    let s = schedule(11, 11, 3, 0, class);
    for i in 0..11 {
        for j in 8..11 {
            assert_ne!(s.node_level[i * 11 + j], NOT_COMPUTED, "({i}, {j})");
        }
    }
    // The boundary lies in the short cell [8, 10] only: nothing left of 8 but level 0 and
    // the nodes of the cells that touch [8, 10] is computed.
    for i in 0..11 {
        for j in 0..8 {
            let l = s.node_level[i * 11 + j];
            assert!(
                l == NOT_COMPUTED || j == 0 || j % 4 == 0 || j >= 8,
                "({i}, {j}) at {l}"
            );
        }
    }
    assert_eq!(s.node_level[10 * 11 + 10], 0);
    assert_eq!(s.node_level[9 * 11 + 9], 3);
}

#[test]
fn fill_is_bilinear_and_log_linear() {
    // No refinement (everything agrees): every node comes from the level-0 corners.
    let s = schedule(5, 5, 2, 0, |_, _| false);
    assert_eq!(s.node_level.iter().filter(|&&l| l == 0).count(), 4);
    let lin = |i: usize, j: usize| 1.0 + 2.0 * i as f64 + 3.0 * j as f64;
    let values: Vec<Option<f64>> = (0..25).map(|n| Some(lin(n / 5, n % 5))).collect();
    let filled = s.fill(&values, false);
    for n in 0..25 {
        assert!((filled[n].unwrap() - values[n].unwrap()).abs() < 1e-12);
    }
    let exp = |i: usize, j: usize| (-(i as f64) - 2.0 * j as f64).exp();
    let values: Vec<Option<f64>> = (0..25).map(|n| Some(exp(n / 5, n % 5))).collect();
    let filled = s.fill(&values, true);
    for n in 0..25 {
        let (a, b) = (filled[n].unwrap(), values[n].unwrap());
        assert!((a / b - 1.0).abs() < 1e-12, "{n}: {a} {b}");
    }
    let mut holes = values.clone();
    holes[0] = None;
    assert_eq!(s.fill(&holes, true)[6], None);
}

/// A 1-D line: refined where its class changes, filled along it.
#[test]
fn a_line_refines_like_one_row_of_a_plane() {
    let class = |i: usize, _: usize| i >= 37;
    let line = schedule(65, 1, 4, 1, class);
    for i in 35..40 {
        assert_ne!(line.node_level[i], NOT_COMPUTED, "{i}");
    }
    assert!(computed(&line) < 20, "{}", computed(&line));
    let values: Vec<Option<f64>> = (0..65)
        .map(|i| Some(f64::from(u8::from(class(i, 0)))))
        .collect();
    assert_eq!(line.fill(&values, false), values);
}

/// A smooth but steep function of x alone (C_a's fall over r): `tolerance` fills it within the
/// tolerance everywhere with fewer nodes than `delta` of the same size takes, and splitting as
/// needed halves only the axis it changes along.
#[test]
fn a_smooth_steep_function_is_filled_within_tolerance_with_few_nodes() {
    let f = |i: usize, _: usize| 4.0 + 96.0 * (-(i as f64) / 12.0).exp();
    let value = |i, j| Estimate::exact(f(i, j));
    let (shape, tol) = ((65, 65), 0.5);
    let delta = run(
        shape,
        (4, 1, Split::Both),
        &[on_values(Rule::Delta(tol), obs::CLUSTERS.name())],
        value,
    );
    let both = run(
        shape,
        (4, 1, Split::Both),
        &[on_values(Rule::Tolerance(tol), obs::CLUSTERS.name())],
        value,
    );
    let needed = run(
        shape,
        (4, 1, Split::AsNeeded),
        &[on_values(Rule::Tolerance(tol), obs::CLUSTERS.name())],
        value,
    );
    let truth: Vec<Option<f64>> = (0..65 * 65).map(|n| Some(f(n / 65, n % 65))).collect();
    for (name, s) in [("delta", &delta), ("both", &both), ("as-needed", &needed)] {
        let filled = s.fill(&truth, false);
        let worst = (0..65 * 65)
            .map(|n| (filled[n].unwrap() - truth[n].unwrap()).abs())
            .fold(0.0, f64::max);
        assert!(worst <= tol, "{name}: the fill misses by {worst}");
    }
    let (d, b, n) = (computed(&delta), computed(&both), computed(&needed));
    assert!(b < d, "tolerance {b} nodes, delta {d}");
    assert!(2 * n < b, "as-needed {n} nodes, both {b}");
    // Along y nothing changes: as needed, the y spacing stays level 0's away from the ends.
    for n in 0..65 * 65 {
        if needed.node_level[n] != NOT_COMPUTED {
            assert_eq!((n % 65) % 16, 0, "node ({}, {}) splits y", n / 65, n % 65);
        }
    }
}

/// A step in x blurred by noise over a known band (the fraction of realizations that
/// synchronize, 10 realizations): with a confidence the step is resolved on both sides of the
/// band, nothing inside the band is computed at the finest level, and fewer nodes are computed
/// than by the bare threshold, which chases the noise.
#[test]
fn a_noisy_step_is_resolved_at_the_step_but_not_inside_the_noise_band() {
    let (lo, hi) = (25.0, 39.0); // the band: 0 < p < 1 for lo < i < hi
    let p = |i: usize| ((i as f64 - lo) / (hi - lo)).clamp(0.0, 1.0);
    // A deterministic draw of 10 Bernoulli(p) per node (splitmix64).
    let draw = |i: usize, j: usize| {
        let mut z = (i * 1000 + j) as u64;
        let mut hits = 0;
        for _ in 0..10 {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^= x >> 31;
            hits += u32::from(((x >> 11) as f64 / (1u64 << 53) as f64) < p(i));
        }
        f64::from(hits) / 10.0
    };
    let shape = (65, 65);
    let sure = [threshold(0.5, Some(0.95))];
    let bare = [threshold(0.5, None)];
    let wilson = |i, j| wilson_interval(draw(i, j), 10, 0.95);
    let with = run(shape, (4, 0, Split::AsNeeded), &sure, wilson);
    let without = run(shape, (4, 0, Split::AsNeeded), &bare, |i, j| {
        Estimate::exact(draw(i, j))
    });
    assert!(
        2 * computed(&with) < computed(&without),
        "with a confidence {} nodes, without {}",
        computed(&with),
        computed(&without)
    );
    let values: Vec<Option<f64>> = (0..65 * 65).map(|n| Some(draw(n / 65, n % 65))).collect();
    let filled = with.fill(&values, false);
    for n in 0..65 * 65 {
        let i = n / 65;
        // Outside the band every node is on its true side.
        if (i as f64) <= lo || (i as f64) >= hi {
            assert_eq!(
                filled[n].unwrap() < 0.5,
                p(i) < 0.5,
                "node ({i}, {})",
                n % 65
            );
        }
        // Inside it, by more than a cell of level 3 (stride 2), nothing is at level 4.
        if (i as f64) > lo + 2.0 && (i as f64) < hi - 2.0 {
            assert_ne!(
                with.node_level[n],
                4,
                "node ({i}, {}) inside the band",
                n % 65
            );
        }
    }
}
