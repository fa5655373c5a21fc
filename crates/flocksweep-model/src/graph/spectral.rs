//! Sparse λ2 for large graphs: the Laplacian in compressed-sparse-row form and a
//! thick-restart Lanczos solver for its smallest eigenvalue on the complement of the
//! all-ones vector (docs/MODEL.md §3, algebraic connectivity).
//!
//! [`crate::graph::lambda2`] uses the dense eigensolver up to
//! [`crate::graph::DENSE_LAMBDA2_MAX`] vertices and this module above it: a dense Laplacian of
//! 10,000 vertices is 800 MB and O(n³) work, while the iteration here needs the CSR matrix, a
//! basis of at most [`MAX_BASIS`] vectors and, on the random geometric graphs of the model
//! (N = 10,000 in a square, mean degree 12–1000), 50–550 sparse products and 0.2–2.5 s.
//! Chain-like graphs are the hard case: λ2 ≪ λmax with a small gap, where Lanczos needs about
//! as many steps as there are vertices (a path of 3000: 3015 products, 5 restarts, 15 s).
//!
//! # Method
//!
//! For a connected graph the null space of L = D − A is spanned by 1 = (1, …, 1), and λ2 is the
//! smallest eigenvalue of L restricted to 1⊥ (L maps 1⊥ into itself). The solver runs Lanczos
//! on L in 1⊥:
//!
//! - **Start vector:** deterministic (SplitMix64 of the index with a fixed seed), mean removed,
//!   so the same graph gives the same bits on every run.
//! - **Step:** w = L v_p, then the mean of w is removed and w is orthogonalized against the
//!   two previous vectors (the three-term recurrence) and then, in full, against the whole
//!   basis, once more when that pass removed much (Daniel–Gragg–Kaufman–Stewart). The basis
//!   stays orthonormal to working precision, so no spurious copies of Ritz values appear. The
//!   coefficients fill H = Vᵀ L V, tridiagonal before the first restart and an arrowhead plus a
//!   tridiagonal after.
//! - **Checkpoints:** every [`CHECK_EVERY`] products the smallest Ritz value θ1 is found by
//!   bisection on Sturm counts of H (O(m) each); when its decrease says it is nearly converged
//!   (and also at every doubling of the basis, at a full basis and at exhaustion), H is
//!   diagonalized with nalgebra's [`SymmetricEigen`] (O(m³)) for the convergence test.
//! - **Convergence:** the residual of the smallest Ritz pair (θ1, y = V s) is
//!   ‖L y − θ1 y‖ = β |s_m| (β the norm of the last Lanczos residual, s_m the last component of
//!   s), plus a rounding floor 4ε‖L‖√m (the estimate itself can fall below what the basis can
//!   deliver). The pair is accepted when either the rigorous bound |θ1 − λ| ≤ res is at most
//!   [`LANCZOS_RTOL`]·θ1, or the quadratic bound res²/gap is (gap = θ2 − θ1, the next Ritz
//!   value) and θ1 has also stopped moving over the last [`CHECK_EVERY`] or more products —
//!   which guards against accepting a Ritz value that still mixes λ2 with a nearby, not yet
//!   resolved λ3. The quadratic bound is what lets graphs with λ2 ≪ λmax (long chains) stop
//!   before the basis fills all of 1⊥.
//! - **Value:** the Rayleigh quotient of the Ritz vector y (mean removed) evaluated as
//!   Σ_edges (y_a − y_b)² / ‖y‖², a sum of non-negative terms. The eigenvalues of H (and of a
//!   dense solver) are only accurate to about ε‖L‖ in absolute terms, which is 1e-9 relative
//!   for a path of 3000 vertices (λ2 ≈ 1.1e-6, ‖L‖ ≈ 4); the Rayleigh quotient keeps its
//!   relative accuracy however small λ2 is (1e-15 on that path). It is ≥ λ2 and off by about
//!   res²/gap.
//! - **Exhaustion:** when the basis spans all of 1⊥ (n − 1 vectors) or the Krylov space becomes
//!   invariant (β at rounding level), the Ritz values are eigenvalues: θ1 is λ2 (the random
//!   start has a component along every eigenvector).
//! - **Restarts:** the basis holds at most [`MAX_BASIS`] vectors and at most [`BASIS_BUDGET`]
//!   f64 entries in all (838 vectors, 64 MiB, at n = 10,000). When it fills up unconverged,
//!   the iteration restarts thick (Wu & Simon, SIAM J. Matrix Anal. Appl. 22, 2000): it keeps
//!   the smallest half of the Ritz vectors and the last residual direction and goes on. It does
//!   not give up and return an unconverged value: after [`MAX_RESTARTS`] restarts (never seen;
//!   a path of 10,000 vertices, the hardest case tried, needs 23 and 160 s) it falls back to the
//!   dense eigensolver, slow (minutes and n² memory at n = 10,000) but exact.

use nalgebra::{DMatrix, SymmetricEigen};

use crate::rng::splitmix64;

/// Relative accuracy asked of λ2 (see the module documentation for the two bounds it is
/// compared with). The target is 1e-10 relative; the bound is set ten times tighter.
pub(crate) const LANCZOS_RTOL: f64 = 1e-11;

/// Upper limit on the number of Lanczos vectors held at once, whatever n: diagonalizing the
/// projected matrix costs O(m³) at each full checkpoint.
pub(crate) const MAX_BASIS: usize = 1000;

/// Upper limit on the size of the Lanczos basis in f64 entries (2²³, 64 MiB), so that a sweep
/// computing λ2 of several large graphs at once stays within memory.
pub(crate) const BASIS_BUDGET: usize = 1 << 23;

/// The basis is never capped below this many vectors (unless 1⊥ is smaller).
pub(crate) const MIN_BASIS: usize = 64;

/// Products between two cheap checkpoints (bisection for θ1), and the span over which θ1 must
/// have stopped moving before the quadratic bound is trusted.
pub(crate) const CHECK_EVERY: usize = 10;

/// Thick restarts after which the solver gives up on Lanczos and diagonalizes the dense
/// Laplacian instead (a safety net; restarts are rare and a few dozen suffice when they occur).
pub(crate) const MAX_RESTARTS: usize = 1000;

/// What the Lanczos solver needs of a graph Laplacian L = D − A: its products and its size. Two
/// forms: [`CsrLaplacian`] (stored neighbour lists, memory O(edges)) and the proximity graph's
/// [`crate::graph::GridLaplacian`] (matrix-free through the neighbour search, memory O(N)).
/// Both sum each row's neighbours in ascending order, so they give the same bits.
pub(crate) trait Laplacian {
    /// Number of vertices n.
    fn n(&self) -> usize;
    /// The largest degree; 2 × it bounds the largest eigenvalue of L.
    fn max_degree(&self) -> usize;
    /// The neighbours of `v`, ascending, into `buf` (cleared first).
    fn row(&self, v: usize, buf: &mut Vec<u32>);
    /// y = L x, each row's neighbours summed in ascending order.
    fn apply(&self, x: &[f64], y: &mut [f64]);

    /// yᵀ L y = Σ over edges (a, b) of (y_a − y_b)², by a ascending, then b ascending: a sum of
    /// non-negative terms, accurate to a few ulps relative even when it is tiny compared with
    /// ‖L‖ ‖y‖².
    fn quadratic_form(&self, y: &[f64]) -> f64 {
        let mut buf = Vec::new();
        let mut sum = 0.0;
        for v in 0..self.n() {
            self.row(v, &mut buf);
            for &c in &buf {
                if c as usize > v {
                    let d = y[v] - y[c as usize];
                    sum += d * d;
                }
            }
        }
        sum
    }

    /// The dense Laplacian (for the fallback and for tests).
    fn to_dense(&self) -> DMatrix<f64> {
        let n = self.n();
        let mut lap = DMatrix::<f64>::zeros(n, n);
        let mut buf = Vec::new();
        for v in 0..n {
            self.row(v, &mut buf);
            lap[(v, v)] = buf.len() as f64;
            for &c in &buf {
                lap[(v, c as usize)] = -1.0;
            }
        }
        lap
    }
}

/// The Laplacian L = D − A of a simple undirected graph in compressed sparse row form: the
/// neighbour lists, from which the degrees (the diagonal) follow.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct CsrLaplacian {
    /// Where each vertex's neighbours start in `cols`; n + 1 entries, the last = `cols.len()`.
    pub row_start: Vec<usize>,
    /// The neighbours of each vertex, ascending, without duplicates or the vertex itself.
    pub cols: Vec<u32>,
}

impl CsrLaplacian {
    /// The Laplacian of the graph on `n` vertices with `edges`; duplicate edges (in either
    /// orientation) and self-loops are ignored, as by the dense [`crate::graph::lambda2`].
    pub(crate) fn from_edges(n: usize, edges: &[(u32, u32)]) -> CsrLaplacian {
        let mut count = vec![0usize; n + 1];
        for &(a, b) in edges {
            if a != b {
                count[a as usize] += 1;
                count[b as usize] += 1;
            }
        }
        let mut start = vec![0usize; n + 1];
        for v in 0..n {
            start[v + 1] = start[v] + count[v];
        }
        let mut fill = start.clone();
        let mut cols = vec![0u32; start[n]];
        for &(a, b) in edges {
            if a != b {
                cols[fill[a as usize]] = b;
                fill[a as usize] += 1;
                cols[fill[b as usize]] = a;
                fill[b as usize] += 1;
            }
        }
        // Sort and deduplicate each row, compacting in place.
        let mut row_start = vec![0usize; n + 1];
        let mut out = 0;
        for v in 0..n {
            let row = &mut cols[start[v]..start[v + 1]];
            row.sort_unstable();
            let mut last = u32::MAX;
            for k in start[v]..start[v + 1] {
                let c = cols[k];
                if c != last {
                    cols[out] = c;
                    out += 1;
                    last = c;
                }
            }
            row_start[v + 1] = out;
        }
        cols.truncate(out);
        CsrLaplacian { row_start, cols }
    }

    /// Degree of vertex `v` (its number of distinct neighbours).
    pub(crate) fn degree(&self, v: usize) -> usize {
        self.row_start[v + 1] - self.row_start[v]
    }
}

impl Laplacian for CsrLaplacian {
    fn n(&self) -> usize {
        self.row_start.len() - 1
    }

    fn max_degree(&self) -> usize {
        (0..self.n()).map(|v| self.degree(v)).max().unwrap_or(0)
    }

    fn apply(&self, x: &[f64], y: &mut [f64]) {
        for v in 0..self.n() {
            let (lo, hi) = (self.row_start[v], self.row_start[v + 1]);
            let mut sum = 0.0;
            for &c in &self.cols[lo..hi] {
                sum += x[c as usize];
            }
            y[v] = (hi - lo) as f64 * x[v] - sum;
        }
    }

    fn row(&self, v: usize, buf: &mut Vec<u32>) {
        buf.clear();
        buf.extend_from_slice(&self.cols[self.row_start[v]..self.row_start[v + 1]]);
    }
}

/// What [`lanczos_lambda2`] found and what it cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Lambda2Estimate {
    /// λ2 for a connected graph: the Rayleigh quotient of the accepted Ritz vector, evaluated
    /// edge by edge (see the module documentation).
    pub value: f64,
    /// The smallest Ritz value θ1 (the eigenvalue of H); equal to `value` up to about ε‖L‖.
    pub ritz_value: f64,
    /// The residual estimate β |s_m| of the Ritz pair at acceptance (without the floor).
    pub residual: f64,
    /// Sparse products L·v, one per Lanczos step.
    pub matvecs: usize,
    /// Times H was diagonalized with [`SymmetricEigen`].
    pub full_checks: usize,
    /// Thick restarts taken.
    pub restarts: usize,
    /// The basis size the solver was allowed.
    pub basis_cap: usize,
    /// How it stopped.
    pub stop: LanczosStop,
}

/// Why [`lanczos_lambda2`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LanczosStop {
    /// A residual bound met [`LANCZOS_RTOL`].
    Converged,
    /// The Krylov space became invariant or filled all of 1⊥: θ1 is an eigenvalue.
    Exhausted,
    /// [`MAX_RESTARTS`] were used up and the dense eigensolver gave the value.
    DenseFallback,
}

/// The smallest eigenvalue of the Laplacian `lap` on the complement of the all-ones vector,
/// by Lanczos with full re-orthogonalization and thick restarts (see the module
/// documentation). For a connected graph this is λ2 > 0; deciding connectivity is the
/// caller's job ([`crate::graph::lambda2`] does it from the components), and on a disconnected
/// graph the value is a rounding-level approximation of 0 (reached slowly).
///
/// # Panics
///
/// If the graph has fewer than 2 vertices (1⊥ is then empty).
pub(crate) fn lanczos_lambda2(lap: &impl Laplacian) -> Lambda2Estimate {
    let n = lap.n();
    assert!(n >= 2, "λ2 needs at least 2 vertices");
    lanczos_with_cap(lap, MAX_BASIS.min((BASIS_BUDGET / n).max(MIN_BASIS)))
}

/// [`lanczos_lambda2`] with at most `cap` basis vectors (≥ 2; tests force restarts with it).
// Long on purpose: a numerical kernel, one loop whose state (the basis, H, the product count,
// the cheap and full convergence checks and their schedule, the thick restart) every stage
// reads and writes; cut into functions it would pass a dozen mutable locals between them and
// the order of the floating-point operations, which fixes λ2's bits, would be harder to see.
fn lanczos_with_cap(lap: &impl Laplacian, cap: usize) -> Lambda2Estimate {
    let n = lap.n();
    let dim = n - 1;
    let basis_cap = dim.min(cap.max(2));
    // ‖L‖ ≤ max over edges of d_a + d_b ≤ 2 max degree; at least 1 to keep scales sane.
    let norm_bound = (2 * lap.max_degree()).max(1) as f64;
    // Rounding level of eigenvalues of H (bisection, QR) and of the Lanczos residual.
    let theta_floor = 16.0 * f64::EPSILON * norm_bound;
    let breakdown = theta_floor;

    let mut basis = vec![0.0; basis_cap * n];
    {
        let v0 = &mut basis[..n];
        for (i, v) in v0.iter_mut().enumerate() {
            let bits = splitmix64(0x6c61_6d62_6461_3200 ^ i as u64);
            *v = (bits >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
        remove_mean(v0);
        remove_mean(v0);
        let norm = dot(v0, v0).sqrt();
        v0.iter_mut().for_each(|v| *v /= norm);
    }
    let mut h = DMatrix::<f64>::zeros(basis_cap, basis_cap);
    let mut w = vec![0.0; n];
    let mut coef = vec![0.0; basis_cap];
    let mut p = 0; // the basis vector to multiply next; the basis holds p + 1 vectors
    let mut arrow = 0; // Ritz vectors kept at the front of the basis by the last restart
    let mut matvecs = 0;
    let mut restarts = 0;
    let mut full_checks = 0;
    // θ1 by bisection at each cheap checkpoint, with the product count there.
    let mut history: Vec<(f64, usize)> = Vec::new();
    let mut last_full_size = 0;
    // Once θ1 looks nearly converged (`near`), full checks are planned from the decay of the
    // residual between the last two of them: (raw residual, product count) of the last one.
    let mut near = false;
    let mut planned: Option<usize> = None;
    let mut last_full: Option<(f64, usize)> = None;

    loop {
        lap.apply(&basis[p * n..(p + 1) * n], &mut w);
        matvecs += 1;
        remove_mean(&mut w);
        coef[..=p].fill(0.0);
        // The three-term recurrence (right after a restart: against the whole basis).
        let local = if p == arrow { 0 } else { p - 1 };
        for i in (local..=p).rev() {
            let v = &basis[i * n..(i + 1) * n];
            let c = dot(v, &w);
            coef[i] += c;
            axpy(-c, v, &mut w);
        }
        // Full re-orthogonalization, repeated while a pass removes more than ~30 % of w.
        let mut norm = dot(&w, &w).sqrt();
        for _pass in 0..3 {
            for (i, v) in basis[..(p + 1) * n].chunks_exact(n).enumerate() {
                let c = dot(v, &w);
                coef[i] += c;
                axpy(-c, v, &mut w);
            }
            let after = dot(&w, &w).sqrt();
            let enough = after > std::f64::consts::FRAC_1_SQRT_2 * norm;
            norm = after;
            if enough {
                break;
            }
        }
        remove_mean(&mut w);
        for i in 0..=p {
            h[(i, p)] = coef[i];
            h[(p, i)] = coef[i];
        }
        let beta = dot(&w, &w).sqrt();
        let size = p + 1;
        let exhausted = size == dim || beta <= breakdown;
        let full = size == basis_cap;

        let mut check = exhausted
            || full
            || size >= 2 * last_full_size.max(CHECK_EVERY / 2)
            || planned.is_some_and(|at| matvecs >= at);
        if matvecs % CHECK_EVERY == 0 {
            let t = smallest_ritz_value(&h, arrow, size, norm_bound);
            let tol = (LANCZOS_RTOL * t).max(theta_floor);
            if let Some(&(prev, _)) = history.last() {
                let delta = prev - t;
                // Geometric extrapolation of the remaining error from the last two decreases.
                let predicted = match history.len() {
                    2.. => {
                        let before = history[history.len() - 2].0 - prev;
                        let q = delta / before;
                        if before > 0.0 && (0.0..0.9).contains(&q) {
                            delta * q / (1.0 - q)
                        } else {
                            f64::INFINITY
                        }
                    }
                    _ => f64::INFINITY,
                };
                if !near && (delta <= tol || predicted <= tol) {
                    near = true;
                    check = true;
                }
            }
            history.push((t, matvecs));
        }

        if check {
            full_checks += 1;
            last_full_size = size;
            let eig = SymmetricEigen::new(h.view((0, 0), (size, size)).into_owned());
            let mut order: Vec<usize> = (0..size).collect();
            order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
            let theta1 = eig.eigenvalues[order[0]];
            let residual = beta * eig.eigenvectors[(size - 1, order[0])].abs();
            // What the basis can deliver: the estimate alone can fall below the true residual.
            let res_floor = 4.0 * f64::EPSILON * norm_bound * (size as f64).sqrt();
            let res = residual + res_floor;
            let target = LANCZOS_RTOL * theta1;
            let quadratic = size >= 2 && {
                let gap = eig.eigenvalues[order[1]] - theta1;
                gap > 0.0 && res * res <= target * gap
            };
            // θ1 has settled if it is within the target (or rounding) of the cheap estimate
            // taken CHECK_EVERY or more products ago.
            let settled = history
                .iter()
                .rev()
                .find(|&&(_, at)| at + CHECK_EVERY <= matvecs)
                .is_some_and(|&(t, _)| (t - theta1).abs() <= target.max(theta_floor));
            let stop = if exhausted {
                Some(LanczosStop::Exhausted)
            } else if res <= target || (settled && (quadratic || residual <= res_floor)) {
                Some(LanczosStop::Converged)
            } else {
                None
            };
            if let Some(stop) = stop {
                let mut y = vec![0.0; n];
                for (l, v) in basis[..size * n].chunks_exact(n).enumerate() {
                    axpy(eig.eigenvectors[(l, order[0])], v, &mut y);
                }
                remove_mean(&mut y);
                return Lambda2Estimate {
                    value: lap.quadratic_form(&y) / dot(&y, &y),
                    ritz_value: theta1,
                    residual,
                    matvecs,
                    full_checks,
                    restarts,
                    basis_cap,
                    stop,
                };
            }
            if near {
                // Products until the residual meets the bound, extrapolating its geometric
                // decay since the last full check if that was recent; else look again soon.
                let gap = if size >= 2 {
                    eig.eigenvalues[order[1]] - theta1
                } else {
                    0.0
                };
                let needed = target.max((target * gap.max(0.0)).sqrt()).max(res_floor);
                let step = match last_full {
                    Some((prev, at))
                        if matvecs <= at + 3 * CHECK_EVERY && residual < prev && needed > 0.0 =>
                    {
                        let rate = (prev / residual).ln() / (matvecs - at) as f64;
                        let todo = (residual / needed).ln() / rate;
                        if todo.is_finite() {
                            todo.ceil().max(0.0) as usize
                        } else {
                            CHECK_EVERY
                        }
                    }
                    Some((prev, _)) if residual >= prev => CHECK_EVERY.max(size / 10),
                    _ => CHECK_EVERY,
                };
                planned = Some(matvecs + step.clamp(CHECK_EVERY, CHECK_EVERY.max(size / 4)));
            }
            last_full = Some((residual, matvecs));

            if full {
                restarts += 1;
                if restarts > MAX_RESTARTS {
                    return dense_fallback(lap, matvecs, full_checks, restarts - 1, basis_cap);
                }
                // Thick restart: keep the smallest half of the Ritz vectors, then the residual.
                let keep = (basis_cap / 2).clamp(1, basis_cap - 1);
                let mut ritz = vec![0.0; keep * n];
                for (k, y) in ritz.chunks_exact_mut(n).enumerate() {
                    for (l, v) in basis[..size * n].chunks_exact(n).enumerate() {
                        axpy(eig.eigenvectors[(l, order[k])], v, y);
                    }
                }
                basis[..keep * n].copy_from_slice(&ritz);
                h.fill(0.0);
                for k in 0..keep {
                    h[(k, k)] = eig.eigenvalues[order[k]];
                }
                arrow = keep;
                p = keep;
                let next = &mut basis[p * n..(p + 1) * n];
                for (v, &r) in next.iter_mut().zip(&w) {
                    *v = r / beta;
                }
                continue;
            }
        }

        let next = &mut basis[(p + 1) * n..(p + 2) * n];
        for (v, &r) in next.iter_mut().zip(&w) {
            *v = r / beta;
        }
        p += 1;
    }
}

/// The smallest eigenvalue of the leading `size` × `size` block of H, by bisection on Sturm
/// counts, reading H as an arrowhead (diagonal on the first `arrow` rows, coupled to row
/// `arrow` only) followed by a tridiagonal: the structure of a thick-restarted Lanczos matrix,
/// whose other entries are rounding noise. Accurate to about ε·`norm_bound`; a cheap
/// progress indicator, not the accepted value.
fn smallest_ritz_value(h: &DMatrix<f64>, arrow: usize, size: usize, norm_bound: f64) -> f64 {
    let pivmin = f64::MIN_POSITIVE.sqrt() * norm_bound.max(1.0);
    // Number of eigenvalues below σ: negative pivots of the LDLᵀ of H − σI, eliminating the
    // arrowhead rows first.
    let count_below = |sigma: f64| {
        let mut negative = 0;
        let mut schur = 0.0;
        for i in 0..arrow.min(size) {
            let mut d = h[(i, i)] - sigma;
            if d.abs() < pivmin {
                d = -pivmin;
            }
            negative += usize::from(d < 0.0);
            schur += h[(i, arrow)] * h[(i, arrow)] / d;
        }
        let mut prev = 1.0;
        for j in arrow..size {
            let off = if j == arrow {
                schur
            } else {
                h[(j, j - 1)] * h[(j, j - 1)] / prev
            };
            let mut d = h[(j, j)] - sigma - off;
            if d.abs() < pivmin {
                d = -pivmin;
            }
            negative += usize::from(d < 0.0);
            prev = d;
        }
        negative
    };
    let (mut lo, mut hi) = (-norm_bound * 1e-12, norm_bound * (1.0 + 1e-12));
    for _ in 0..200 {
        if hi - lo <= f64::EPSILON * norm_bound {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if count_below(mid) >= 1 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The safety net after [`MAX_RESTARTS`]: the dense eigensolver on the whole Laplacian.
fn dense_fallback(
    lap: &impl Laplacian,
    matvecs: usize,
    full_checks: usize,
    restarts: usize,
    basis_cap: usize,
) -> Lambda2Estimate {
    let mut eigen = SymmetricEigen::new(lap.to_dense())
        .eigenvalues
        .as_slice()
        .to_vec();
    eigen.sort_by(f64::total_cmp);
    Lambda2Estimate {
        value: eigen[1],
        ritz_value: eigen[1],
        residual: 0.0,
        matvecs,
        full_checks,
        restarts,
        basis_cap,
        stop: LanczosStop::DenseFallback,
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    // Four partial sums: lets the compiler vectorize and is deterministic.
    let mut s = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            s[k] += x[k] * y[k];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (y, &x) in y.iter_mut().zip(x) {
        *y += alpha * x;
    }
}

fn remove_mean(v: &mut [f64]) {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    v.iter_mut().for_each(|x| *x -= mean);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::{components, proximity_edges};
    use std::f64::consts::PI;

    /// N agents uniform in [0, side)² from a SplitMix64 stream.
    fn uniform_square(n: usize, side: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut state = seed;
        let mut next = || {
            state = splitmix64(state);
            (state >> 11) as f64 / (1u64 << 53) as f64 * side
        };
        let x: Vec<f64> = (0..n).map(|_| next()).collect();
        let y: Vec<f64> = (0..n).map(|_| next()).collect();
        (x, y)
    }

    #[test]
    fn csr_laplacian_matches_the_dense_one_and_ignores_duplicates_and_loops() {
        let edges = [(0, 1), (1, 0), (1, 2), (2, 2), (0, 1), (3, 1)];
        let lap = CsrLaplacian::from_edges(5, &edges);
        assert_eq!(lap.row_start, vec![0, 1, 4, 5, 6, 6]);
        assert_eq!(lap.cols, vec![1, 0, 2, 3, 1, 1]);
        assert_eq!(lap.max_degree(), 3);
        let x = [1.0, -2.0, 0.5, 3.0, 7.0];
        let mut y = [0.0; 5];
        lap.apply(&x, &mut y);
        let want = lap.to_dense() * nalgebra::DVector::from_column_slice(&x);
        assert_eq!(y.as_slice(), want.as_slice());
        assert_eq!(y, [3.0, -10.5, 2.5, 5.0, 0.0]);
    }

    #[test]
    fn lanczos_is_exact_on_tiny_and_complete_graphs() {
        let est = lanczos_lambda2(&CsrLaplacian::from_edges(2, &[(0, 1)]));
        assert!((est.value - 2.0).abs() < 1e-14, "{est:?}");
        // K_n: every eigenvalue in 1⊥ is n, the Krylov space is invariant after one step.
        let n = 40u32;
        let complete: Vec<_> = (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .collect();
        let est = lanczos_lambda2(&CsrLaplacian::from_edges(n as usize, &complete));
        assert!((est.value - n as f64).abs() < 1e-12, "{est:?}");
        assert_eq!(est.stop, LanczosStop::Exhausted);
        assert_eq!(est.matvecs, 1);
    }

    #[test]
    fn thick_restarts_converge_to_the_same_value() {
        // A random geometric graph (needs ~90 products) and a cycle (~500), with bases far too
        // small to converge without restarting.
        let (x, y) = uniform_square(1000, 10.0, 3);
        let edges = proximity_edges(&x, &y, 1.0);
        assert_eq!(components(1000, &edges).count(), 1);
        let lap = CsrLaplacian::from_edges(1000, &edges);
        let free = lanczos_lambda2(&lap);
        assert_eq!(free.restarts, 0);
        for cap in [24, 60] {
            let est = lanczos_with_cap(&lap, cap);
            assert!(est.restarts > 0, "{est:?}");
            let rel = (est.value - free.value).abs() / free.value;
            assert!(rel < 1e-10, "cap {cap}: {est:?} vs {free:?}");
        }
        let n = 400u32;
        let mut cycle: Vec<_> = (0..n - 1).map(|i| (i, i + 1)).collect();
        cycle.push((n - 1, 0));
        let est = lanczos_with_cap(&CsrLaplacian::from_edges(n as usize, &cycle), 80);
        let want = 4.0 * (PI / n as f64).sin().powi(2);
        assert!(est.restarts > 0, "{est:?}");
        assert!((est.value - want).abs() < 1e-9 * want, "{est:?} vs {want}");
    }
}
