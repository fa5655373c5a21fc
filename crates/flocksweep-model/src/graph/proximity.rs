//! The proximity graph G(t), its clusters and its algebraic connectivity (docs/MODEL.md §3).

use nalgebra::{DMatrix, SymmetricEigen};

use crate::graph::spectral::{CsrLaplacian, Laplacian, lanczos_lambda2};

/// Above this many agents [`proximity_edges`] buckets the agents into a grid of cells instead
/// of testing all N(N − 1)/2 pairs; below it the pair loop is as fast.
pub const GRID_MIN_AGENTS: usize = 512;

/// The grid is used only while every finite coordinate is within this many radii of the
/// origin, so that the cell keys ⌊x/side⌋ are exact integers and the rounding margin of
/// [`grid_cell_side`] stays below a cell; beyond it the pair loop runs.
pub const GRID_MAX_CELL_COORD: f64 = (1u64 << 50) as f64;

/// The edges (i, j), i < j, of the proximity graph: |x_j − x_i| < r (strict), sorted by
/// (i, j).
///
/// The test is exactly `dx * dx + dy * dy < r * r` with `dx = x[j] - x[i]` (an agent with a
/// non-finite coordinate has no edges). Above [`GRID_MIN_AGENTS`] agents the candidate pairs
/// come from a uniform grid (see [`proximity_edges_grid`]), which returns the same edges in the
/// same order, so callers cannot tell the two apart except by speed.
pub fn proximity_edges(x: &[f64], y: &[f64], radius: f64) -> Vec<(u32, u32)> {
    let grid = if x.len() > GRID_MIN_AGENTS {
        proximity_edges_grid(x, y, radius)
    } else {
        None
    };
    grid.unwrap_or_else(|| proximity_edges_all_pairs(x, y, radius))
}

/// [`proximity_edges`] by testing every pair: O(N²), the reference.
pub fn proximity_edges_all_pairs(x: &[f64], y: &[f64], radius: f64) -> Vec<(u32, u32)> {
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

/// Side of the grid cells for radius |r| when no finite coordinate exceeds `max_coord` in
/// absolute value: r·(1 + η) with η a rounding margin.
///
/// Why a margin: an agent's cell is ⌊fl(x/side)⌋, and fl(x/side) is off by up to
/// u·|x|/side (u = 2⁻⁵³). Two agents two or more cells apart in x are then more than
/// side·(1 − 2u·max_coord/side) apart, and with η = 1e-12 + 8u·(max_coord/r + 2) that is
/// enough for fl(dx)² ≥ fl(r²) even after the roundings of the test itself, so such a pair can
/// never be an edge and only the 3 × 3 cells around an agent need to be searched.
pub fn grid_cell_side(radius: f64, max_coord: f64) -> f64 {
    let r = radius.abs();
    let eta = 1e-12 + 8.0 * (f64::EPSILON / 2.0) * (max_coord / r + 2.0);
    r * (1.0 + eta)
}

/// [`proximity_edges`] through a uniform grid of cells of side ≈ r ([`PairGrid`]): `None` when
/// the grid does not apply (r² infinite, or agents farther than [`GRID_MAX_CELL_COORD`] radii
/// from the origin), and then the caller tests all pairs.
///
/// Agent i's edges are sorted by j before the next agent, so the output equals
/// [`proximity_edges_all_pairs`] exactly, order included.
pub fn proximity_edges_grid(x: &[f64], y: &[f64], radius: f64) -> Option<Vec<(u32, u32)>> {
    let grid = PairGrid::new(x, y, radius)?;
    let mut edges = Vec::new();
    let mut neighbours: Vec<u32> = Vec::new();
    for i in 0..x.len() {
        neighbours.clear();
        grid.close_after(i, |j, _| neighbours.push(j));
        neighbours.sort_unstable();
        edges.extend(neighbours.iter().map(|&j| (i as u32, j)));
    }
    Some(edges)
}

/// The agents bucketed into a uniform grid of cells of side ≈ r, to find every pair closer than
/// r in O(N log N + candidate pairs) time and O(N) memory, with no edge list.
///
/// The plane is unbounded and agents may be spread very far apart, so there is no array over
/// the bounding box: the agents are sorted by cell key (column, row, index), which makes each
/// occupied cell a contiguous run and each column's three cells (row − 1, row, row + 1) one
/// contiguous stretch, found by binary search. Agent i then tests only the agents of the 3 × 3
/// cells around it, with the very same arithmetic as the pair loop (`dx * dx + dy * dy < r * r`,
/// `dx = x[j] - x[i]`), so every consumer sees exactly the pairs, and the squared distances,
/// that testing all pairs gives. Agents with a non-finite coordinate are in no cell and have no
/// close pair, as in the pair loop.
#[derive(Debug)]
pub struct PairGrid<'a> {
    r2: f64,
    /// Agents sorted by (column, row, index).
    sorted: Vec<u32>,
    /// Their coordinates in that order.
    sx: Vec<f64>,
    sy: Vec<f64>,
    /// Occupied cell of each agent (`u32::MAX`: not finite, or no pair is possible).
    cell_of: Vec<u32>,
    /// For each occupied cell, the three stretches of `sorted` covering its 3 × 3 cells.
    shells: Vec<[(u32, u32); 3]>,
    /// The agents' coordinates, in agent order.
    x: &'a [f64],
    y: &'a [f64],
}

impl<'a> PairGrid<'a> {
    /// The grid of the agents at (x, y) for radius r; `None` when it does not apply (see
    /// [`proximity_edges_grid`]). A radius with r² ≤ 0 or NaN gives a grid with no pairs.
    pub fn new(x: &'a [f64], y: &'a [f64], radius: f64) -> Option<PairGrid<'a>> {
        let n = x.len();
        let r2 = radius * radius;
        let mut grid = PairGrid {
            r2,
            sorted: Vec::new(),
            sx: Vec::new(),
            sy: Vec::new(),
            cell_of: vec![u32::MAX; n],
            shells: Vec::new(),
            x,
            y,
        };
        // No pair can satisfy d² < r² ≤ 0 (NaN compares false as well).
        if r2.is_nan() || r2 <= 0.0 {
            return Some(grid);
        }
        if r2.is_infinite() {
            return None;
        }
        // An agent with a non-finite coordinate gives a non-finite d² with anyone: no pairs.
        let finite = |i: usize| x[i].is_finite() && y[i].is_finite();
        let max_coord = (0..n)
            .filter(|&i| finite(i))
            .fold(0.0f64, |m, i| m.max(x[i].abs()).max(y[i].abs()));
        if max_coord / radius.abs() > GRID_MAX_CELL_COORD {
            return None;
        }
        let side = grid_cell_side(radius, max_coord);
        let key = |v: f64| (v / side).floor() as i64;
        let mut keyed: Vec<(i64, i64, u32)> = (0..n)
            .filter(|&i| finite(i))
            .map(|i| (key(x[i]), key(y[i]), i as u32))
            .collect();
        keyed.sort_unstable();
        grid.sx = keyed.iter().map(|s| x[s.2 as usize]).collect();
        grid.sy = keyed.iter().map(|s| y[s.2 as usize]).collect();
        // Occupied cells: key and first position in `keyed`.
        let mut cell_key: Vec<(i64, i64)> = Vec::new();
        let mut cell_start: Vec<u32> = Vec::new();
        for (pos, &(cx, cy, i)) in keyed.iter().enumerate() {
            if cell_key.last() != Some(&(cx, cy)) {
                cell_key.push((cx, cy));
                cell_start.push(pos as u32);
            }
            grid.cell_of[i as usize] = (cell_key.len() - 1) as u32;
        }
        cell_start.push(keyed.len() as u32);
        let stretch = |cx: i64, cy: i64| {
            let lo = cell_key.partition_point(|&k| k < (cx, cy - 1));
            let hi = cell_key.partition_point(|&k| k <= (cx, cy + 1));
            (cell_start[lo], cell_start[hi])
        };
        grid.shells = cell_key
            .iter()
            .map(|&(cx, cy)| [stretch(cx - 1, cy), stretch(cx, cy), stretch(cx + 1, cy)])
            .collect();
        grid.sorted = keyed.into_iter().map(|s| s.2).collect();
        Some(grid)
    }

    /// Number of agents.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are no agents.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Calls `each(j, d²)` for every agent j > i closer to agent i than r, in no fixed order.
    pub fn close_after(&self, i: usize, each: impl FnMut(u32, f64)) {
        self.scan(i, |j| j as usize > i, each);
    }

    /// Calls `each(j, d²)` for every agent j ≠ i closer to agent i than r, in no fixed order.
    pub fn close_to(&self, i: usize, each: impl FnMut(u32, f64)) {
        self.scan(i, |j| j as usize != i, each);
    }

    fn scan(&self, i: usize, keep: impl Fn(u32) -> bool, mut each: impl FnMut(u32, f64)) {
        let cell = self.cell_of[i];
        if cell == u32::MAX {
            return;
        }
        let (xi, yi) = (self.x[i], self.y[i]);
        for &(lo, hi) in &self.shells[cell as usize] {
            for pos in lo as usize..hi as usize {
                let j = self.sorted[pos];
                let (dx, dy) = (self.sx[pos] - xi, self.sy[pos] - yi);
                let d2 = dx * dx + dy * dy;
                if keep(j) && d2 < self.r2 {
                    each(j, d2);
                }
            }
        }
    }
}

/// Calls `each(i, j, d²)` for every pair i < j of agents closer than r (`d² < r²`, exactly the
/// pair loop's test): through a [`PairGrid`] above [`GRID_MIN_AGENTS`] agents (pairs in no
/// fixed order), testing all pairs otherwise or where the grid does not apply. Memory O(N).
pub fn for_each_close_pair(x: &[f64], y: &[f64], radius: f64, mut each: impl FnMut(u32, u32, f64)) {
    let grid = if x.len() > GRID_MIN_AGENTS {
        PairGrid::new(x, y, radius)
    } else {
        None
    };
    match grid {
        Some(grid) => {
            for i in 0..x.len() {
                grid.close_after(i, |j, d2| each(i as u32, j, d2));
            }
        }
        None => {
            let r2 = radius * radius;
            for i in 0..x.len() {
                for j in i + 1..x.len() {
                    let (dx, dy) = (x[j] - x[i], y[j] - y[i]);
                    let d2 = dx * dx + dy * dy;
                    if d2 < r2 {
                        each(i as u32, j as u32, d2);
                    }
                }
            }
        }
    }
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
    components_of(n, |union| edges.iter().for_each(|&(a, b)| union(a, b)))
}

/// [`components`] of the graph whose edges `edges` hands, one by one, to the function it is
/// given: no edge list is stored. The partition and its labels do not depend on the order.
pub fn components_of(n: usize, edges: impl FnOnce(&mut dyn FnMut(u32, u32))) -> Clusters {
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
    edges(&mut |a, b| {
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
    });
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
/// Union–find over the close pairs as [`for_each_close_pair`] finds them: memory O(N), not
/// O(edges); the same partition and labels as [`components`] of [`proximity_edges`].
pub fn proximity_clusters(x: &[f64], y: &[f64], radius: f64) -> Clusters {
    components_of(x.len(), |union| {
        for_each_close_pair(x, y, radius, |i, j, _| union(i, j))
    })
}

/// Up to this many vertices [`lambda2`] uses nalgebra's dense symmetric eigensolver; above it,
/// the sparse Lanczos solver of [`crate::graph::spectral`], whose memory and time grow with the number
/// of edges instead of n² and n³.
///
/// The dense solver is the reference the sparse one was checked against, kept where it is
/// affordable. Measured (release, one core): a random geometric graph of N = 1000 takes 1.0 s
/// dense and 8 ms sparse, N = 2000 takes 10.5 s dense (a 32 MB matrix) and 21 ms sparse, both
/// agreeing to ~1e-14; so this threshold is conservative.
pub const DENSE_LAMBDA2_MAX: usize = 500;

/// λ2, the second-smallest eigenvalue of the Laplacian L = D − A of the graph on `n` vertices
/// with `edges` (simple, undirected; duplicates and self-loops are ignored).
///
/// **Decision (docs/MODEL.md §3):** exactly 0 when the graph is disconnected, decided from its
/// connected components, never from a rounded eigenvalue. Otherwise nalgebra's dense symmetric
/// eigensolver up to [`DENSE_LAMBDA2_MAX`] vertices, and [`lambda2_sparse`] above (relative
/// accuracy about 1e-10).
pub fn lambda2(n: usize, edges: &[(u32, u32)]) -> f64 {
    if n < 2 || components(n, edges).count() > 1 {
        return 0.0;
    }
    if n > DENSE_LAMBDA2_MAX {
        return lanczos_lambda2(&CsrLaplacian::from_edges(n, edges)).value;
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

/// [`lambda2`] forced onto the sparse path whatever n: Lanczos on the CSR Laplacian in the
/// complement of the all-ones vector ([`crate::graph::spectral::lanczos_lambda2`]). Same Decision:
/// exactly 0 for a disconnected graph (or fewer than 2 vertices). For tests and comparisons;
/// [`lambda2`] picks the path itself.
pub fn lambda2_sparse(n: usize, edges: &[(u32, u32)]) -> f64 {
    if n < 2 || components(n, edges).count() > 1 {
        return 0.0;
    }
    lanczos_lambda2(&CsrLaplacian::from_edges(n, edges)).value
}

/// Above this many edges [`proximity_lambda2`] does not store the proximity graph: the Lanczos
/// solver takes its products from the neighbour search ([`GridLaplacian`]), in memory that grows
/// with N, not with the edges. Below it the stored neighbour lists are faster (a product is a
/// pass over them instead of a neighbour search), and both give the same bits.
pub const STORED_EDGES_MAX: usize = 1 << 22;

/// λ2 of the proximity graph of the agents at (x, y) with radius r: exactly 0 when it is
/// disconnected (decided by union–find over the neighbour search, with no edge list), else as
/// [`lambda2`] of [`proximity_edges`], matrix-free above [`STORED_EDGES_MAX`] edges (same bits).
pub fn proximity_lambda2(x: &[f64], y: &[f64], radius: f64) -> f64 {
    if x.len() < 2 || proximity_clusters(x, y, radius).count() > 1 {
        return 0.0;
    }
    connected_proximity_lambda2(x, y, radius)
}

/// [`proximity_lambda2`] of a graph the caller knows to be connected (at least 2 agents): no
/// second component search.
pub(crate) fn connected_proximity_lambda2(x: &[f64], y: &[f64], radius: f64) -> f64 {
    let n = x.len();
    if n > DENSE_LAMBDA2_MAX
        && let Some(lap) = GridLaplacian::new(x, y, radius)
        && lap.edges() > STORED_EDGES_MAX
    {
        return lanczos_lambda2(&lap).value;
    }
    lambda2(n, &proximity_edges(x, y, radius))
}

/// λ2 of a connected proximity graph by Lanczos on the [`GridLaplacian`], whatever its size
/// (`None` where the grid does not apply, or fewer than 2 agents): the matrix-free path of
/// [`proximity_lambda2`], for tests and comparisons. On a disconnected graph the value is only
/// a rounding-level approximation of 0, as for [`lambda2_sparse`]'s solver.
pub fn proximity_lambda2_matrix_free(x: &[f64], y: &[f64], radius: f64) -> Option<f64> {
    let lap = GridLaplacian::new(x, y, radius)?;
    (lap.n() >= 2).then(|| lanczos_lambda2(&lap).value)
}

/// The Laplacian of the proximity graph, matrix-free: each product runs the neighbour search
/// of a [`PairGrid`] and sums every row's neighbours in ascending order, exactly as
/// [`CsrLaplacian`] does from the stored edges, so the two give the same bits. Memory: the
/// grid and one degree per agent.
pub struct GridLaplacian<'a> {
    grid: PairGrid<'a>,
    degree: Vec<u32>,
}

impl<'a> GridLaplacian<'a> {
    /// The Laplacian of the proximity graph of the agents at (x, y) with radius r; `None` where
    /// the grid does not apply (see [`proximity_edges_grid`]).
    pub fn new(x: &'a [f64], y: &'a [f64], radius: f64) -> Option<GridLaplacian<'a>> {
        let grid = PairGrid::new(x, y, radius)?;
        let degree = (0..grid.len())
            .map(|v| {
                let mut d = 0u32;
                grid.close_to(v, |_, _| d += 1);
                d
            })
            .collect();
        Some(GridLaplacian { grid, degree })
    }

    /// Number of edges.
    pub fn edges(&self) -> usize {
        self.degree.iter().map(|&d| d as usize).sum::<usize>() / 2
    }

    /// The neighbours of `v`, ascending, into `buf`.
    fn neighbours(&self, v: usize, buf: &mut Vec<u32>) {
        buf.clear();
        self.grid.close_to(v, |j, _| buf.push(j));
        buf.sort_unstable();
    }
}

impl Laplacian for GridLaplacian<'_> {
    fn n(&self) -> usize {
        self.grid.len()
    }

    fn max_degree(&self) -> usize {
        self.degree.iter().copied().max().unwrap_or(0) as usize
    }

    fn apply(&self, x: &[f64], y: &mut [f64]) {
        let mut buf = Vec::new();
        for v in 0..self.n() {
            self.neighbours(v, &mut buf);
            let mut sum = 0.0;
            for &c in &buf {
                sum += x[c as usize];
            }
            y[v] = self.degree[v] as f64 * x[v] - sum;
        }
    }

    fn row(&self, v: usize, buf: &mut Vec<u32>) {
        self.neighbours(v, buf);
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::rng::splitmix64;
    use std::f64::consts::PI;

    fn path(n: u32) -> Vec<(u32, u32)> {
        (0..n - 1).map(|i| (i, i + 1)).collect()
    }

    fn cycle(n: u32) -> Vec<(u32, u32)> {
        let mut edges = path(n);
        edges.push((n - 1, 0));
        edges
    }

    /// The a × b grid graph (vertex i·b + j); λ2 = 4 sin²(π / (2 max(a, b))).
    pub(crate) fn grid_graph(a: u32, b: u32) -> Vec<(u32, u32)> {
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

    /// A uniform f64 in [0, 1) from a SplitMix64 state.
    fn unit(state: &mut u64) -> f64 {
        *state = splitmix64(*state);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// N agents uniform in [0, side)².
    fn uniform_square(n: usize, side: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut state = seed;
        let x = (0..n).map(|_| side * unit(&mut state)).collect();
        let y = (0..n).map(|_| side * unit(&mut state)).collect();
        (x, y)
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn grid_edge_search_equals_all_pairs_exactly() {
        let mut state = 99u64;
        let mut configs: Vec<(String, Vec<f64>, Vec<f64>)> = Vec::new();
        for (k, &n) in [600usize, 1000, 3000].iter().enumerate() {
            let (x, y) = uniform_square(n, 10.0, 1000 + k as u64);
            configs.push((format!("square {n}"), x, y));
        }
        // Clusters of ~1-wide blobs scattered over a 1e6-wide area, plus loners.
        {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            let centres: Vec<(f64, f64)> = (0..12)
                .map(|_| (1e6 * unit(&mut state) - 5e5, 1e6 * unit(&mut state)))
                .collect();
            for i in 0..2000 {
                let (cx, cy) = centres[i % centres.len()];
                let spread = if i % 7 == 0 { 3e5 } else { 1.5 };
                x.push(cx + spread * (unit(&mut state) - 0.5));
                y.push(cy + spread * (unit(&mut state) - 0.5));
            }
            configs.push(("clusters over 1e6".into(), x, y));
        }
        // A lattice of spacing 0.25 far from the origin: many distances exactly at r = 0.25,
        // 0.5, and many agents exactly on cell boundaries.
        {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            for i in 0..40 {
                for j in 0..30 {
                    x.push(1e7 + 0.25 * i as f64);
                    y.push(-3e6 + 0.25 * j as f64);
                }
            }
            configs.push(("lattice".into(), x, y));
        }
        // Coincident agents and non-finite coordinates (which have no edges).
        {
            let (mut x, mut y) = uniform_square(900, 3.0, 5);
            for i in 0..50 {
                x[i + 100] = x[i];
                y[i + 100] = y[i];
            }
            x[7] = f64::NAN;
            y[8] = f64::INFINITY;
            x[9] = f64::NEG_INFINITY;
            configs.push(("coincident and non-finite".into(), x, y));
        }
        for (name, x, y) in &configs {
            assert!(x.len() > GRID_MIN_AGENTS);
            for radius in [
                1e-9,
                0.05,
                0.25,
                0.5,
                1.0,
                1.5,
                3.7,
                1e9,
                -0.5,
                0.0,
                f64::NAN,
            ] {
                let want = proximity_edges_all_pairs(x, y, radius);
                match proximity_edges_grid(x, y, radius) {
                    Some(got) => assert!(
                        got == want,
                        "{name}, r = {radius}: {} vs {} edges",
                        got.len(),
                        want.len()
                    ),
                    // Only where the coordinates are too many radii from the origin.
                    None => {
                        let far = x.iter().chain(y).filter(|v| v.is_finite());
                        let max = far.fold(0.0f64, |m, v| m.max(v.abs()));
                        assert!(
                            max / radius.abs() > GRID_MAX_CELL_COORD,
                            "{name}, r = {radius}"
                        );
                    }
                }
                assert!(
                    proximity_edges(x, y, radius) == want,
                    "{name}, r = {radius}"
                );
                // What is built on the neighbour search without an edge list: the same
                // partition, and the same smallest squared distance, as from all pairs.
                assert_eq!(
                    proximity_clusters(x, y, radius),
                    components(x.len(), &want),
                    "{name}, r = {radius}"
                );
                let plain = want
                    .iter()
                    .map(|&(i, j)| {
                        let (i, j) = (i as usize, j as usize);
                        (x[j] - x[i]).powi(2) + (y[j] - y[i]).powi(2)
                    })
                    .fold(f64::INFINITY, f64::min);
                let got = crate::observables::min_neighbour_distance_sq(x, y, radius);
                assert_eq!(got.to_bits(), plain.to_bits(), "{name}, r = {radius}");
            }
        }
        // A huge radius connects every finite pair; a tiny one none.
        let (_, x, y) = &configs[0];
        assert_eq!(proximity_edges(x, y, 1e9).len(), 600 * 599 / 2);
        assert!(proximity_edges(x, y, 1e-9).is_empty());
        // Beyond the grid's exact range (and for an infinite r²) it declines, and the public
        // function falls back to all pairs.
        let (mut x, mut y) = uniform_square(700, 2.0, 8);
        x[0] = 1e300;
        y[1] = -1e300;
        assert_eq!(proximity_edges_grid(&x, &y, 0.5), None);
        assert_eq!(proximity_edges_grid(&x, &y, 1e200), None);
        assert_eq!(
            proximity_edges(&x, &y, 0.5),
            proximity_edges_all_pairs(&x, &y, 0.5)
        );
    }

    #[test]
    fn sparse_lambda2_matches_dense_on_random_geometric_graphs() {
        for &(n, r, seed) in &[(1000usize, 1.0, 11u64), (700, 1.5, 12)] {
            let (x, y) = uniform_square(n, 10.0, seed);
            let edges = proximity_edges(&x, &y, r);
            assert_eq!(components(n, &edges).count(), 1, "N={n} r={r}");
            let dense = lambda2(n, &edges);
            let sparse = lambda2_sparse(n, &edges);
            assert!(
                rel(sparse, dense) < 1e-9,
                "N={n} r={r}: {sparse} vs {dense}"
            );
        }
    }

    /// The matrix-free Laplacian against the stored one: the same products, the same λ2 bits,
    /// on connected random geometric graphs (and on one with isolated agents, where only the
    /// products are compared).
    #[test]
    fn matrix_free_lambda2_equals_the_stored_edge_lanczos() {
        for &(n, side, r, seed) in &[(1000usize, 10.0, 1.0, 11u64), (3000, 20.0, 1.2, 13)] {
            let (x, y) = uniform_square(n, side, seed);
            let edges = proximity_edges(&x, &y, r);
            let csr = CsrLaplacian::from_edges(n, &edges);
            let free = GridLaplacian::new(&x, &y, r).unwrap();
            assert_eq!(free.edges(), edges.len());
            assert_eq!(free.max_degree(), csr.max_degree());
            let v: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
            csr.apply(&v, &mut a);
            free.apply(&v, &mut b);
            assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()));
            assert_eq!(
                csr.quadratic_form(&v).to_bits(),
                free.quadratic_form(&v).to_bits()
            );
            if components(n, &edges).count() == 1 {
                let stored = lambda2_sparse(n, &edges);
                let matrix_free = proximity_lambda2_matrix_free(&x, &y, r).unwrap();
                assert_eq!(stored.to_bits(), matrix_free.to_bits(), "N={n}");
                assert_eq!(proximity_lambda2(&x, &y, r).to_bits(), stored.to_bits());
            }
        }
    }

    /// The size: a connected state of N = 10⁵ agents (L = 200, r = 3, mean degree
    /// about 70): matrix-free λ2 equal to the stored-edge Lanczos to 1e-9 (in fact bit for bit).
    /// About two minutes in release on one core: `cargo test --release -p flocksweep-model --lib
    /// -- --ignored matrix_free`.
    #[test]
    #[ignore = "slow: N = 10^5 Lanczos twice"]
    fn matrix_free_lambda2_at_n_100000() {
        let n = 100_000;
        let (x, y) = uniform_square(n, 200.0, 2023);
        let t = std::time::Instant::now();
        let matrix_free = proximity_lambda2_matrix_free(&x, &y, 3.0).unwrap();
        let t_free = t.elapsed();
        let t = std::time::Instant::now();
        let edges = proximity_edges(&x, &y, 3.0);
        assert_eq!(components(n, &edges).count(), 1);
        let stored = lambda2_sparse(n, &edges);
        eprintln!(
            "N = 1e5: λ2 = {stored:e} stored ({:?}, {} edges), {matrix_free:e} matrix-free ({t_free:?})",
            t.elapsed(),
            edges.len()
        );
        assert!(
            rel(matrix_free, stored) <= 1e-9,
            "{matrix_free} vs {stored}"
        );
        assert_eq!(matrix_free.to_bits(), stored.to_bits());
    }

    #[test]
    fn sparse_lambda2_matches_analytic_values() {
        // Path (the Krylov space fills all of 1⊥) and cycle (λ2 = λ3 exactly), forced sparse.
        let want = |m: f64| 4.0 * (PI / (2.0 * m)).sin().powi(2);
        let l2 = lambda2_sparse(600, &path(600));
        assert!(rel(l2, want(600.0)) < 1e-9, "path: {l2}");
        let l2 = lambda2_sparse(1000, &cycle(1000));
        assert!(rel(l2, want(500.0)) < 1e-9, "cycle: {l2}");
        // Grids above DENSE_LAMBDA2_MAX, through lambda2 itself: 50 × 50 has λ2 = λ3.
        for (a, b) in [(50u32, 50u32), (100, 30), (300, 10)] {
            let n = (a * b) as usize;
            assert!(n > DENSE_LAMBDA2_MAX);
            let l2 = lambda2(n, &grid_graph(a, b));
            assert!(rel(l2, want(a.max(b) as f64)) < 1e-9, "grid {a}x{b}: {l2}");
        }
        // Small dense-size graphs forced sparse: K_n, a path of 2, a star.
        let complete: Vec<_> = (0..30u32)
            .flat_map(|i| (i + 1..30).map(move |j| (i, j)))
            .collect();
        assert!(rel(lambda2_sparse(30, &complete), 30.0) < 1e-12);
        assert!(rel(lambda2_sparse(2, &[(0, 1)]), 2.0) < 1e-12);
        let star: Vec<_> = (1..50u32).map(|i| (0, i)).collect();
        assert!(rel(lambda2_sparse(50, &star), 1.0) < 1e-12);
    }

    #[test]
    fn sparse_lambda2_is_exactly_zero_when_disconnected() {
        let mut edges = grid_graph(60, 40);
        edges.extend(path(10).into_iter().map(|(a, b)| (a + 2400, b + 2400)));
        assert_eq!(lambda2(2410, &edges), 0.0);
        assert_eq!(lambda2_sparse(2410, &edges), 0.0);
        assert_eq!(lambda2_sparse(1, &[]), 0.0);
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
