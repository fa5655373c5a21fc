//! Observables of a state (docs/MODEL.md §3), as plain functions over slices.

use std::f64::consts::{PI, TAU};

use crate::graph::{Clusters, GRID_MIN_AGENTS, PairGrid, for_each_close_pair};

/// wrap(Δ) ∈ [0, π]: the circular distance between two unwrapped angles.
pub fn circular_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    if d > PI { TAU - d } else { d }
}

/// One sample of the synchronization error (paper eq. 14):
/// (1/C) Σ_k (1/m_k) Σ_{j∈M_k} |θ_j − θ_{i_k}|, with i_k the smallest index of cluster k.
///
/// **Decision (docs/MODEL.md §3):** with `circular = true` the distance is wrap(θ_j − θ_{i_k}) ∈
/// [0, π], because θ is integrated unwrapped; `circular = false` gives the literal variant.
pub fn theta_err_sample(theta: &[f64], clusters: &Clusters, circular: bool) -> f64 {
    let reps = clusters.representatives();
    let mut sums = vec![0.0f64; clusters.count()];
    for (j, &label) in clusters.labels.iter().enumerate() {
        let reference = theta[reps[label as usize]];
        sums[label as usize] += if circular {
            circular_distance(theta[j], reference)
        } else {
            (theta[j] - reference).abs()
        };
    }
    let total: f64 = sums
        .iter()
        .zip(&clusters.sizes)
        .map(|(s, &m)| s / m as f64)
        .sum();
    total / clusters.count() as f64
}

/// Polarization |(1/N) Σ_j e^{iθ_j}| ∈ [0, 1].
pub fn polarization(theta: &[f64]) -> f64 {
    let (mut c, mut s) = (0.0, 0.0);
    for &t in theta {
        let (sn, cs) = t.sin_cos();
        c += cs;
        s += sn;
    }
    c.hypot(s) / theta.len() as f64
}

/// The circular variance of the clusters' mean headings: 1 − |(1/C) Σ_c e^{iφ_c}|, where
/// φ_c is the direction of Σ_{i∈c} e^{iθ_i} (a cluster whose headings cancel exactly counts
/// as heading along φ = 0). 0 for one cluster, or for clusters that all head the same way;
/// 1 for clusters whose headings cancel (two heading opposite ways).
pub fn cluster_heading_spread(theta: &[f64], clusters: &Clusters) -> f64 {
    let mut sums = vec![(0.0f64, 0.0f64); clusters.count()];
    for (&t, &label) in theta.iter().zip(&clusters.labels) {
        let (s, c) = t.sin_cos();
        sums[label as usize].0 += c;
        sums[label as usize].1 += s;
    }
    if sums.len() <= 1 {
        return 0.0;
    }
    let (mut c, mut s) = (0.0f64, 0.0f64);
    for (cx, sy) in &sums {
        let phi = sy.atan2(*cx);
        c += phi.cos();
        s += phi.sin();
    }
    (1.0 - c.hypot(s) / sums.len() as f64).max(0.0)
}

/// Centroid of each cluster.
pub fn cluster_centroids(x: &[f64], y: &[f64], clusters: &Clusters) -> Vec<(f64, f64)> {
    let mut sums = vec![(0.0f64, 0.0f64); clusters.count()];
    for (i, &l) in clusters.labels.iter().enumerate() {
        sums[l as usize].0 += x[i];
        sums[l as usize].1 += y[i];
    }
    sums.iter()
        .zip(&clusters.sizes)
        .map(|(&(sx, sy), &m)| (sx / m as f64, sy / m as f64))
        .collect()
}

/// Spread 𝒟: the largest distance between the centroids of two clusters (0 when C = 1).
pub fn spread(x: &[f64], y: &[f64], clusters: &Clusters) -> f64 {
    let c = cluster_centroids(x, y, clusters);
    let mut best = 0.0f64;
    for a in 0..c.len() {
        for b in a + 1..c.len() {
            best = best.max((c[a].0 - c[b].0).hypot(c[a].1 - c[b].1));
        }
    }
    best
}

/// Smallest squared distance between two agents closer than r (∞ if none), over the close
/// pairs that [`for_each_close_pair`] finds: O(N · neighbours) above a few hundred agents.
pub fn min_neighbour_distance_sq(x: &[f64], y: &[f64], radius: f64) -> f64 {
    let mut best = f64::INFINITY;
    for_each_close_pair(x, y, radius, |_, _, d2| best = best.min(d2));
    best
}

/// Disc radius of the aggregation model: the largest distance of an agent from the centroid.
pub fn disc_radius(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (cx, cy) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    x.iter()
        .zip(y)
        .map(|(&a, &b)| (a - cx).hypot(b - cy))
        .fold(0.0, f64::max)
}

/// Mean over agents of the distance to the nearest other agent.
///
/// Above [`GRID_MIN_AGENTS`] agents (all finite) the nearest neighbours come from a
/// [`PairGrid`] of a radius about twice the mean spacing, doubled for the agents that found no
/// one, so the cost is O(N · neighbours), not O(N²). Each candidate's d² is computed by the
/// formula of the double loop, and a minimum does not depend on the order, so the value has the
/// bits of [`mean_nearest_neighbour_distance_all_pairs`].
pub fn mean_nearest_neighbour_distance(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len();
    if n <= GRID_MIN_AGENTS || !x.iter().chain(y).all(|v| v.is_finite()) {
        return mean_nearest_neighbour_distance_all_pairs(x, y);
    }
    let d2 = |i: usize, j: usize| (x[j] - x[i]).powi(2) + (y[j] - y[i]).powi(2);
    let lo_hi = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &c| {
                (a.min(c), b.max(c))
            })
    };
    let ((x0, x1), (y0, y1)) = (lo_hi(x), lo_hi(y));
    let spacing = ((x1 - x0) * (y1 - y0) / n as f64).sqrt();
    let mut radius = if spacing > 0.0 && spacing.is_finite() {
        2.0 * spacing
    } else {
        (x1 - x0).max(y1 - y0).max(1.0)
    };
    let mut nearest = vec![f64::INFINITY; n];
    let mut todo: Vec<usize> = (0..n).collect();
    while !todo.is_empty() {
        let Some(grid) = PairGrid::new(x, y, radius) else {
            for &i in &todo {
                nearest[i] = (0..n)
                    .filter(|&j| j != i)
                    .map(|j| d2(i, j))
                    .fold(f64::INFINITY, f64::min);
            }
            break;
        };
        // A nearest neighbour found well inside the radius is the nearest of all (the grid's
        // own d² may differ from this formula's in the last bits, hence the margin).
        let inside = radius * radius * (1.0 - 1e-12);
        todo.retain(|&i| {
            let mut m = f64::INFINITY;
            grid.close_to(i, |j, _| m = m.min(d2(i, j as usize)));
            if m < inside {
                nearest[i] = m;
            }
            m >= inside
        });
        radius *= 2.0;
    }
    nearest.iter().map(|d2| d2.sqrt()).sum::<f64>() / n as f64
}

/// [`mean_nearest_neighbour_distance`] by the plain double loop over i < j.
pub fn mean_nearest_neighbour_distance_all_pairs(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len();
    let mut nearest = vec![f64::INFINITY; n];
    for i in 0..n {
        for j in i + 1..n {
            let d2 = (x[j] - x[i]).powi(2) + (y[j] - y[i]).powi(2);
            nearest[i] = nearest[i].min(d2);
            nearest[j] = nearest[j].min(d2);
        }
    }
    nearest.iter().map(|d2| d2.sqrt()).sum::<f64>() / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::components;

    #[test]
    fn circular_distance_wraps_into_zero_to_pi() {
        assert!((circular_distance(0.1, TAU - 0.1) - 0.2).abs() < 1e-12);
        assert!((circular_distance(3.0 + 4.0 * TAU, 3.0) - 0.0).abs() < 1e-9);
        assert!((circular_distance(0.0, PI) - PI).abs() < 1e-15);
        assert!((circular_distance(-0.5, 0.5) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn theta_err_of_two_hand_made_clusters() {
        // Cluster 0 = {0, 1, 2}: headings straddle 0/2π. Cluster 1 = {3, 4}: one lap apart.
        let clusters = components(5, &[(0, 1), (1, 2), (3, 4)]);
        let theta = [TAU - 0.05, 0.05, TAU - 0.05 + 0.02, 1.0, 1.0 + TAU];
        // Circular: cluster 0 → (0 + 0.1 + 0.02)/3 = 0.04, cluster 1 → 0; mean 0.02.
        let circ = theta_err_sample(&theta, &clusters, true);
        assert!((circ - 0.02).abs() < 1e-12, "{circ}");
        // Literal: cluster 0 → (0 + (2π − 0.1) + 0.02)/3, cluster 1 → 2π/2.
        let lit = theta_err_sample(&theta, &clusters, false);
        let want = ((TAU - 0.1 + 0.02) / 3.0 + TAU / 2.0) / 2.0;
        assert!((lit - want).abs() < 1e-12, "{lit} vs {want}");
    }

    #[test]
    fn the_heading_spread_of_hand_made_clusters() {
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        // One cluster, however its agents head: 0.
        let one = components(3, &[(0, 1), (1, 2)]);
        assert_eq!(cluster_heading_spread(&[0.3, 2.0, -1.0], &one), 0.0);
        // Two clusters: {0, 1} heading about 0.1 (their mean direction), {2, 3} about 0.1 + π.
        let two = components(4, &[(0, 1), (2, 3)]);
        let s = cluster_heading_spread(&[0.0, 0.2, 0.1 + PI - 0.3, 0.1 + PI + 0.3], &two);
        assert!(close(s, 1.0), "opposite clusters: {s}");
        // The same way, a lap apart: 0.
        let s = cluster_heading_spread(&[0.0, 0.2, 0.1 + TAU, 0.1 - TAU], &two);
        assert!(close(s, 0.0), "parallel clusters: {s}");
        // At right angles: 1 − |1 + i|/2.
        let s = cluster_heading_spread(&[0.5, 0.5, 0.5 + PI / 2.0, 0.5 + PI / 2.0], &two);
        assert!(close(s, 1.0 - 2f64.sqrt() / 2.0), "right angles: {s}");
        // Three singletons at thirds of a turn: they cancel. Each cluster counts once, not by
        // its size: a big cluster and a single agent opposite it also give 1.
        let three = components(3, &[]);
        let s = cluster_heading_spread(&[0.0, TAU / 3.0, 2.0 * TAU / 3.0], &three);
        assert!(close(s, 1.0), "thirds: {s}");
        let uneven = components(4, &[(0, 1), (1, 2)]);
        let s = cluster_heading_spread(&[1.0, 1.0, 1.0, 1.0 + PI], &uneven);
        assert!(close(s, 1.0), "by cluster, not by agent: {s}");
    }

    #[test]
    fn the_grid_nearest_neighbour_mean_has_the_bits_of_the_double_loop() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        for (n, clustered) in [(600, false), (3000, false), (2000, true), (1500, true)] {
            let (mut x, mut y) = (vec![], vec![]);
            for i in 0..n {
                // Clustered: tight clumps far apart, and a few stragglers very far out.
                let (cx, cy) = if clustered {
                    if i % 97 == 0 {
                        (1e4 * i as f64, -3e3)
                    } else {
                        ((i % 7) as f64 * 50.0, (i % 3) as f64 * 80.0)
                    }
                } else {
                    (0.0, 0.0)
                };
                let s = if clustered { 0.5 } else { 40.0 };
                x.push(cx + s * rng.random::<f64>());
                y.push(cy + s * rng.random::<f64>());
            }
            // Two agents on the same spot.
            x[5] = x[4];
            y[5] = y[4];
            let grid = mean_nearest_neighbour_distance(&x, &y);
            let plain = mean_nearest_neighbour_distance_all_pairs(&x, &y);
            assert_eq!(
                grid.to_bits(),
                plain.to_bits(),
                "n = {n}: {grid} vs {plain}"
            );
        }
    }

    #[test]
    fn spread_polarization_and_disc_radius_on_simple_states() {
        let clusters = components(4, &[(0, 1), (2, 3)]);
        let (x, y) = ([0.0, 2.0, 10.0, 10.0], [0.0, 0.0, 3.0, 5.0]);
        // Centroids (1, 0) and (10, 4).
        assert!((spread(&x, &y, &clusters) - (81.0f64 + 16.0).sqrt()).abs() < 1e-12);
        assert_eq!(
            spread(&x, &y, &components(4, &[(0, 1), (1, 2), (2, 3)])),
            0.0
        );
        assert!((polarization(&[0.3; 7]) - 1.0).abs() < 1e-12);
        assert!(polarization(&[0.0, PI]) < 1e-12);
        assert!((disc_radius(&[-1.0, 1.0, 0.0], &[0.0, 0.0, 0.0]) - 1.0).abs() < 1e-15);
        assert!(
            (mean_nearest_neighbour_distance(&[0.0, 1.0, 3.0], &[0.0; 3]) - 4.0 / 3.0).abs()
                < 1e-15
        );
    }
}
