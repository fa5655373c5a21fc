//! The proximity graph G(t), its clusters and its algebraic connectivity (MODEL.md §3).

use nalgebra::{DMatrix, SymmetricEigen};

/// The edges (i, j), i < j, of the proximity graph: |x_j − x_i| < r (strict).
pub fn proximity_edges(x: &[f64], y: &[f64], radius: f64) -> Vec<(u32, u32)> {
    let r2 = radius * radius;
    let mut edges = Vec::new();
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let (dx, dy) = (x[j] - x[i], y[j] - y[i]);
            if dx * dx + dy * dy < r2 {
                edges.push((i as u32, j as u32));
            }
        }
    }
    edges
}

/// Connected components of a graph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Clusters {
    /// Component of each vertex. Components are numbered 0, 1, … in the order of their
    /// smallest vertex, so equal partitions give equal labels.
    pub labels: Vec<u32>,
    /// Size m_k of each component.
    pub sizes: Vec<u32>,
}

impl Clusters {
    /// Number of components C.
    pub fn count(&self) -> usize {
        self.sizes.len()
    }

    /// Size of the largest component.
    pub fn largest(&self) -> u32 {
        self.sizes.iter().copied().max().unwrap_or(0)
    }

    /// Smallest vertex i_k of each component.
    pub fn representatives(&self) -> Vec<usize> {
        let mut reps = vec![usize::MAX; self.count()];
        for (i, &l) in self.labels.iter().enumerate() {
            let rep = &mut reps[l as usize];
            if *rep == usize::MAX {
                *rep = i;
            }
        }
        reps
    }
}

/// Connected components of the graph on `n` vertices with `edges`, by union–find with path
/// halving and union by size.
pub fn components(n: usize, edges: &[(u32, u32)]) -> Clusters {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut size = vec![1u32; n];
    fn find(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            let grand = parent[parent[v as usize] as usize];
            parent[v as usize] = grand;
            v = grand;
        }
        v
    }
    for &(a, b) in edges {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            let (big, small) = if size[ra as usize] >= size[rb as usize] {
                (ra, rb)
            } else {
                (rb, ra)
            };
            parent[small as usize] = big;
            size[big as usize] += size[small as usize];
        }
    }
    let mut label_of_root = vec![u32::MAX; n];
    let mut labels = vec![0u32; n];
    let mut sizes = Vec::new();
    for v in 0..n {
        let root = find(&mut parent, v as u32) as usize;
        if label_of_root[root] == u32::MAX {
            label_of_root[root] = sizes.len() as u32;
            sizes.push(0);
        }
        labels[v] = label_of_root[root];
        sizes[labels[v] as usize] += 1;
    }
    Clusters { labels, sizes }
}

/// Clusters of the proximity graph of the agents at (x, y) with radius r.
pub fn proximity_clusters(x: &[f64], y: &[f64], radius: f64) -> Clusters {
    components(x.len(), &proximity_edges(x, y, radius))
}

/// λ2, the second-smallest eigenvalue of the Laplacian L = D − A of the graph on `n` vertices
/// with `edges` (simple, undirected; duplicates are ignored).
///
/// **Decision (MODEL.md §3):** exactly 0 when the graph is disconnected, decided from its
/// connected components, never from a rounded eigenvalue. Otherwise nalgebra's dense symmetric
/// eigensolver (fine for N in the hundreds to a few thousand).
pub fn lambda2(n: usize, edges: &[(u32, u32)]) -> f64 {
    if n < 2 || components(n, edges).count() > 1 {
        return 0.0;
    }
    let mut lap = DMatrix::<f64>::zeros(n, n);
    for &(a, b) in edges {
        let (a, b) = (a as usize, b as usize);
        if a == b || lap[(a, b)] != 0.0 {
            continue;
        }
        lap[(a, b)] = -1.0;
        lap[(b, a)] = -1.0;
        lap[(a, a)] += 1.0;
        lap[(b, b)] += 1.0;
    }
    let mut eigen = SymmetricEigen::new(lap).eigenvalues.as_slice().to_vec();
    eigen.sort_by(f64::total_cmp);
    eigen[1]
}

/// λ2 of the proximity graph of the agents at (x, y) with radius r.
pub fn proximity_lambda2(x: &[f64], y: &[f64], radius: f64) -> f64 {
    lambda2(x.len(), &proximity_edges(x, y, radius))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn path(n: u32) -> Vec<(u32, u32)> {
        (0..n - 1).map(|i| (i, i + 1)).collect()
    }

    #[test]
    fn lambda2_of_path_cycle_and_complete_graph_match_analytic_values() {
        for n in [2u32, 5, 17, 40] {
            let want = 2.0 * (1.0 - (PI / n as f64).cos());
            assert!(
                (lambda2(n as usize, &path(n)) - want).abs() < 1e-10,
                "path {n}"
            );
        }
        for n in [3u32, 6, 25] {
            let mut cycle = path(n);
            cycle.push((n - 1, 0));
            let want = 2.0 * (1.0 - (2.0 * PI / n as f64).cos());
            assert!(
                (lambda2(n as usize, &cycle) - want).abs() < 1e-10,
                "cycle {n}"
            );
        }
        for n in [2u32, 7, 30] {
            let complete: Vec<_> = (0..n)
                .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
                .collect();
            assert!(
                (lambda2(n as usize, &complete) - n as f64).abs() < 1e-10,
                "K_{n}"
            );
        }
    }

    #[test]
    fn lambda2_is_exactly_zero_when_disconnected() {
        // Two long paths joined by nothing: λ2 would be tiny but positive if computed wrongly.
        let mut edges = path(30);
        edges.extend(path(30).into_iter().map(|(a, b)| (a + 30, b + 30)));
        assert_eq!(lambda2(60, &edges), 0.0);
        assert_eq!(lambda2(3, &[]), 0.0);
    }

    /// Brute-force breadth-first search over an adjacency matrix.
    fn bfs_components(n: usize, edges: &[(u32, u32)]) -> Vec<Vec<usize>> {
        let mut adj = vec![vec![false; n]; n];
        for &(a, b) in edges {
            adj[a as usize][b as usize] = true;
            adj[b as usize][a as usize] = true;
        }
        let mut seen = vec![false; n];
        let mut comps = Vec::new();
        for s in 0..n {
            if seen[s] {
                continue;
            }
            let mut comp = vec![s];
            seen[s] = true;
            let mut head = 0;
            while head < comp.len() {
                let v = comp[head];
                head += 1;
                for w in 0..n {
                    if adj[v][w] && !seen[w] {
                        seen[w] = true;
                        comp.push(w);
                    }
                }
            }
            comp.sort();
            comps.push(comp);
        }
        comps
    }

    #[test]
    fn components_match_brute_force_bfs_on_random_graphs() {
        let mut state = 12345u64;
        let mut next = || {
            state = crate::rng::splitmix64(state);
            state
        };
        for trial in 0..200 {
            let n = 1 + (next() % 60) as usize;
            let m = (next() % (2 * n as u64 + 1)) as usize;
            let edges: Vec<(u32, u32)> = (0..m)
                .map(|_| ((next() % n as u64) as u32, (next() % n as u64) as u32))
                .collect();
            let got = components(n, &edges);
            let want = bfs_components(n, &edges);
            assert_eq!(got.count(), want.len(), "trial {trial}");
            for (k, comp) in want.iter().enumerate() {
                // BFS visits components in order of their smallest vertex, as the labels do.
                assert!(
                    comp.iter().all(|&v| got.labels[v] == k as u32),
                    "trial {trial}"
                );
                assert_eq!(got.sizes[k] as usize, comp.len());
            }
            assert_eq!(
                got.representatives(),
                want.iter().map(|c| c[0]).collect::<Vec<_>>()
            );
        }
    }
}
