//! The row loop: the flocking pair sums over rows of later agents (the cell list's ranges,
//! or all of them), and the aggregation pair sums.
//!
//! Row i pairs agent i with the agents j of one or two ranges of later positions, in blocks
//! of [`LANES`] aligned to multiples of [`LANES`], in two passes per chunk of j's: d, d²/2
//! and the first half of 1/|d| ([`prepare_row`]), then the rest of 1/|d| and the sums on both
//! sides of each pair ([`interaction_block`]). Consecutive rows over the same j's go two at a
//! time, sharing the j side's loads and stores. The all-pairs flocking step at small and
//! moderate N uses the tiles of [`crate::pairs::tiles`] instead, which share the lane primitives of
//! [`crate::pairs::lanes`] but not this loop.

use crate::pairs::kernel::{Isa, Kernel, dispatch};
use crate::pairs::lanes::{
    CHUNK, ChunkBuffers, LANES, PairBuffers, check_and_clear, fma, lane_min, lane_sum, lanes,
    lanes_min, lanes_mut, newton, rsqrt_seed, smallest_neighbour_d2,
};

/// The flocking pair sums over `rows` (see `flocking_lanes`) with the chosen compiled
/// version: for every agent i, Σ_j d_ij (1/|d| − 1/|d|²), Σ_j sin(θ_j − θ_i) and |N_i| over
/// its neighbours, written into `fx`, `fy`, `ft`, `count`. Returns the smallest squared
/// neighbour distance (∞ if no pair is closer than r). All buffers are padded
/// ([`crate::pairs::lanes::padded`]) beyond the largest index the rows name. `chunk` is the loop's
/// scratch space.
#[allow(clippy::too_many_arguments)]
pub(crate) fn flocking_pairs(
    kernel: Kernel,
    x: &[f64],
    y: &[f64],
    cos: &[f64],
    sin: &[f64],
    rows: &[[u32; 4]],
    r2: f64,
    [fx, fy, ft, count]: [&mut [f64]; 4],
    chunk: &mut PairBuffers,
) -> f64 {
    let chunk = &mut *chunk.0;
    // The lengths are checked by the loop itself (`check_and_clear`).
    assert!(rows.len() <= x.len());
    // A row naming j ≥ m panics in the kernel's (checked) slicing; no need for an O(N) pass
    // over the rows at every step.
    dispatch!(kernel.build();
        fn(
            x: &[f64],
            y: &[f64],
            cos: &[f64],
            sin: &[f64],
            rows: &[[u32; 4]],
            r2: f64,
            fx: &mut [f64],
            fy: &mut [f64],
            ft: &mut [f64],
            count: &mut [f64],
            chunk: &mut ChunkBuffers,
        ) -> f64;
        flocking_lanes,
    )
}

/// The aggregation pair sums Σ_{j≠i} [A d_ij − B d_ij/|d_ij|²] into `fx`, `fy`. Returns the
/// smallest squared distance of a pair closer than r (∞ if none).
#[allow(clippy::too_many_arguments)]
pub(crate) fn aggregation_pairs(
    kernel: Kernel,
    x: &[f64],
    y: &[f64],
    a: f64,
    b: f64,
    r2: f64,
    fx: &mut [f64],
    fy: &mut [f64],
) -> f64 {
    let n = x.len();
    assert!(y.len() == n && fx.len() == n && fy.len() == n);
    dispatch!(kernel.build();
        fn(
            x: &[f64],
            y: &[f64],
            a: f64,
            b: f64,
            r2: f64,
            fx: &mut [f64],
            fy: &mut [f64],
        ) -> f64;
        aggregation_lanes,
    )
}

/// The sums of a block of pairs (i, j): finishes 1/|d| with its last two Newton steps; with
/// near = d²/2 < r²/2 (the same test as d² < r², halving is exact) and
/// coef = 1/|d| − 1/|d|², adds (coef·dx, coef·dy, sin θ_j cos θ_i − cos θ_j sin θ_i, 1) if near
/// (else zeros) to agent i's lanes and subtracts it from the j agents' sums; keeps the smallest
/// d²/2. Coincident agents within r give NaN, which the runner reports as a failure. Lanes
/// outside the row's range carry d²/2 = ∞.
#[inline(always)]
fn interaction_block(
    half_r2: f64,
    j: [&[f64; LANES]; 6],
    out: [&mut [f64; LANES]; 4],
    a: &mut RowAcc,
) {
    let (ci, si) = (a.ci, a.si);
    let [fx, fy, ft, count] = out;
    let (acc, mins) = (&mut a.acc, &mut a.mins);
    let [dx, dy, h, inv, cj, sj] = j;
    for l in 0..LANES {
        mins[l] = if h[l] < mins[l] { h[l] } else { mins[l] };
        let near = h[l] < half_r2;
        let y = newton(newton(inv[l], h[l]), h[l]);
        let coef = fma(-y, y, y);
        let coef = if near { coef } else { 0.0 };
        let sn = fma(sj[l], ci, -(cj[l] * si));
        let px = coef * dx[l];
        let py = coef * dy[l];
        let pt = if near { sn } else { 0.0 };
        let pn = if near { 1.0 } else { 0.0 };
        acc[0][l] += px;
        acc[1][l] += py;
        acc[2][l] += pt;
        acc[3][l] += pn;
        fx[l] -= px;
        fy[l] -= py;
        ft[l] -= pt;
        count[l] += pn;
    }
}

/// Pass 1 of one row over the chunk [c0, c1) (aligned to blocks): d = x_j − x_i, h = d²/2
/// and 1/|d| after two of its four Newton steps into `out` = [dx, dy, h, inv]; h = ∞ for j
/// outside [lo, hi).
///
/// The four Newton steps are split two and two between this pass and the sums
/// ([`interaction_block`]): one chain of ~25 dependent operations per pair fills the
/// out-of-order window with waiting work; two shorter chains, with two rows' independent
/// sums beside the second, keep it busy (measured: 1.59 → 1.42 ns per pair at N = 100 against
/// a separate Newton pass, and better than 4 + 0, 1 + 3 or 3 + 1). The loop is a plain element
/// loop: LLVM vectorizes it with contiguous loads (written over blocks of lanes, the AVX-512
/// build vectorized across blocks with gathers, six times slower).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn prepare_row(
    xi: f64,
    yi: f64,
    (lo, hi): (usize, usize),
    (c0, c1): (usize, usize),
    x: &[f64],
    y: &[f64],
    out: [&mut [f64]; 4],
) {
    let len = c1 - c0;
    let [bdx, bdy, bh, binv] = out;
    let (bdx, bdy, bh, binv) = (
        &mut bdx[..len],
        &mut bdy[..len],
        &mut bh[..len],
        &mut binv[..len],
    );
    let pass1 = x[c0..c1]
        .iter()
        .zip(&y[c0..c1])
        .zip(bdx.iter_mut())
        .zip(bdy.iter_mut())
        .zip(bh.iter_mut())
        .zip(binv.iter_mut());
    for (((((xj, yj), dx), dy), h), inv) in pass1 {
        pass1_pair(xi, yi, *xj, *yj, dx, dy, h, inv);
    }
    mask_ends(bh, (lo, hi), (c0, c1));
}

/// [`prepare_row`] for rows i and i + 1 over the same chunk, in shared loops.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn prepare_two(
    (xa, ya, xb, yb): (f64, f64, f64, f64),
    (lo_a, lo_b, hi): (usize, usize, usize),
    (c0, c1): (usize, usize),
    x: &[f64],
    y: &[f64],
    out: [&mut [f64]; 8],
) {
    let len = c1 - c0;
    let [adx, ady, ah, ainv, bdx, bdy, bh, binv] = out;
    let (adx, ady, ah, ainv) = (
        &mut adx[..len],
        &mut ady[..len],
        &mut ah[..len],
        &mut ainv[..len],
    );
    let (bdx, bdy, bh, binv) = (
        &mut bdx[..len],
        &mut bdy[..len],
        &mut bh[..len],
        &mut binv[..len],
    );
    let pass1 = x[c0..c1]
        .iter()
        .zip(&y[c0..c1])
        .zip(adx.iter_mut())
        .zip(ady.iter_mut())
        .zip(ah.iter_mut())
        .zip(ainv.iter_mut())
        .zip(bdx.iter_mut())
        .zip(bdy.iter_mut())
        .zip(bh.iter_mut())
        .zip(binv.iter_mut());
    for (((((((((xj, yj), adx), ady), ah), ainv), bdx), bdy), bh), binv) in pass1 {
        pass1_pair(xa, ya, *xj, *yj, adx, ady, ah, ainv);
        pass1_pair(xb, yb, *xj, *yj, bdx, bdy, bh, binv);
    }
    mask_ends(ah, (lo_a, hi), (c0, c1));
    mask_ends(bh, (lo_b, hi), (c0, c1));
}

/// Pass 1 of one pair: d = x_j − x_i, h = d²/2, and 1/|d| after two Newton steps.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pass1_pair(
    xi: f64,
    yi: f64,
    xj: f64,
    yj: f64,
    dx: &mut f64,
    dy: &mut f64,
    h: &mut f64,
    inv: &mut f64,
) {
    *dx = xj - xi;
    *dy = yj - yi;
    let d2 = fma(*dx, *dx, *dy * *dy);
    *h = 0.5 * d2;
    *inv = newton(newton(rsqrt_seed(d2), *h), *h);
}

/// Sets h = ∞ in the lanes before lo (first block) and from hi on (last block) of a chunk's
/// buffer: they are not pairs of this row, and h = ∞ takes them out of every sum and of the
/// minimum. Straight-line selects over one block each, no loops of varying length.
#[inline(always)]
fn mask_ends(bh: &mut [f64], (lo, hi): (usize, usize), (c0, c1): (usize, usize)) {
    let len = c1 - c0;
    if lo >= c0 {
        let k = lo - c0;
        let first = lanes_mut(&mut bh[..LANES]);
        for (l, h) in first.iter_mut().enumerate() {
            *h = if l < k { f64::INFINITY } else { *h };
        }
    }
    if hi <= c1 {
        let k = hi + LANES - c1;
        let last = lanes_mut(&mut bh[len - LANES..len]);
        for (l, h) in last.iter_mut().enumerate() {
            *h = if l >= k { f64::INFINITY } else { *h };
        }
    }
}

/// Per-row state of the pair loop: agent i's lanes of the four sums and of the smallest h.
struct RowAcc {
    ci: f64,
    si: f64,
    acc: [[f64; LANES]; 4],
    mins: [f64; LANES],
}

impl RowAcc {
    fn new(ci: f64, si: f64) -> RowAcc {
        RowAcc {
            ci,
            si,
            acc: [[0.0; LANES]; 4],
            mins: [f64::INFINITY; LANES],
        }
    }
}

/// Pass 2 of one row over a chunk: the sums, on both sides of each pair.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sums_one(
    half_r2: f64,
    row: [&[f64]; 4],
    (c0, c1): (usize, usize),
    cos: &[f64],
    sin: &[f64],
    js: [&mut [f64]; 4],
    a: &mut RowAcc,
) {
    let len = c1 - c0;
    let [dx, dy, h, inv] = row;
    let [fx, fy, ft, count] = js;
    let pass3 = dx[..len]
        .chunks_exact(LANES)
        .zip(dy[..len].chunks_exact(LANES))
        .zip(h[..len].chunks_exact(LANES))
        .zip(inv[..len].chunks_exact(LANES))
        .zip(cos[c0..c1].chunks_exact(LANES))
        .zip(sin[c0..c1].chunks_exact(LANES))
        .zip(fx[c0..c1].chunks_exact_mut(LANES))
        .zip(fy[c0..c1].chunks_exact_mut(LANES))
        .zip(ft[c0..c1].chunks_exact_mut(LANES))
        .zip(count[c0..c1].chunks_exact_mut(LANES));
    for (((((((((dx, dy), h), inv), cj), sj), fxj), fyj), ftj), nj) in pass3 {
        let j = [
            lanes(dx),
            lanes(dy),
            lanes(h),
            lanes(inv),
            lanes(cj),
            lanes(sj),
        ];
        let out = [
            lanes_mut(fxj),
            lanes_mut(fyj),
            lanes_mut(ftj),
            lanes_mut(nj),
        ];
        interaction_block(half_r2, j, out, a);
    }
}

/// Pass 2 of two consecutive rows over the same chunk: as two [`sums_one`] calls, block by
/// block (row a's contribution to each j before row b's, exactly the order of two separate
/// calls), sharing the loads and stores of the j side.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sums_two(
    half_r2: f64,
    rows: [&[f64]; 8],
    (c0, c1): (usize, usize),
    cos: &[f64],
    sin: &[f64],
    js: [&mut [f64]; 4],
    a: &mut RowAcc,
    b: &mut RowAcc,
) {
    let len = c1 - c0;
    let [adx, ady, ah, ainv, bdx, bdy, bh, binv] = rows;
    let [fx, fy, ft, count] = js;
    let rows_a = adx[..len]
        .chunks_exact(LANES)
        .zip(ady[..len].chunks_exact(LANES))
        .zip(ah[..len].chunks_exact(LANES))
        .zip(ainv[..len].chunks_exact(LANES));
    let rows_b = bdx[..len]
        .chunks_exact(LANES)
        .zip(bdy[..len].chunks_exact(LANES))
        .zip(bh[..len].chunks_exact(LANES))
        .zip(binv[..len].chunks_exact(LANES));
    let pass3 = rows_a
        .zip(rows_b)
        .zip(cos[c0..c1].chunks_exact(LANES))
        .zip(sin[c0..c1].chunks_exact(LANES))
        .zip(fx[c0..c1].chunks_exact_mut(LANES))
        .zip(fy[c0..c1].chunks_exact_mut(LANES))
        .zip(ft[c0..c1].chunks_exact_mut(LANES))
        .zip(count[c0..c1].chunks_exact_mut(LANES));
    for (((((((ra, rb), cj), sj), fxj), fyj), ftj), nj) in pass3 {
        let (cj, sj) = (lanes(cj), lanes(sj));
        let (((adx, ady), ah), ainv) = ra;
        let (((bdx, bdy), bh), binv) = rb;
        let (fxj, fyj, ftj, nj) = (
            lanes_mut(fxj),
            lanes_mut(fyj),
            lanes_mut(ftj),
            lanes_mut(nj),
        );
        let ja = [lanes(adx), lanes(ady), lanes(ah), lanes(ainv), cj, sj];
        interaction_block(half_r2, ja, [&mut *fxj, &mut *fyj, &mut *ftj, &mut *nj], a);
        let jb = [lanes(bdx), lanes(bdy), lanes(bh), lanes(binv), cj, sj];
        interaction_block(half_r2, jb, [fxj, fyj, ftj, nj], b);
    }
}

/// The flocking pair loop over padded buffers (length a multiple of [`LANES`], at least the
/// largest range end rounded up). Row i pairs agent i with every j of `rows[i]`'s two
/// half-open ranges [lo₁, hi₁) and [lo₂, hi₂), all of them > i, so each pair is visited once:
/// the all-pairs rows are (i+1, n, n, n); the cell list's are the rest of i's cell and the
/// neighbouring cells after it (see [`crate::pairs::cells`]).
///
/// Blocks are aligned to multiples of [`LANES`], so pair (i, j) always falls in lane j mod 8
/// and every sum has an order fixed by the source alone: agent j receives the pairs of rows
/// i < j in row order, then its own row's lanes in the [`lane_sum`] tree order.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn flocking_lanes<S: Isa>(
    _: S,
    x: &[f64],
    y: &[f64],
    cos: &[f64],
    sin: &[f64],
    rows: &[[u32; 4]],
    r2: f64,
    fx: &mut [f64],
    fy: &mut [f64],
    ft: &mut [f64],
    count: &mut [f64],
    chunk: &mut ChunkBuffers,
) -> f64 {
    check_and_clear(
        [x, y, cos, sin],
        [&mut *fx, &mut *fy, &mut *ft, &mut *count],
    );
    let mut mins = [f64::INFINITY; LANES];
    let half_r2 = 0.5 * r2;
    let mut i = 0;
    while i < rows.len() {
        let row = rows[i];
        // Rows i and i + 1 go together when they cover the same j's (all-pairs rows always,
        // the cell list's within a cell).
        let two = rows.get(i + 1).is_some_and(|next| {
            next[0] == row[0] + 1 && next[0] <= row[1] && next[1..] == row[1..]
        });
        let mut a = RowAcc::new(cos[i], sin[i]);
        let mut b = RowAcc::new(
            cos.get(i + 1).copied().unwrap_or(0.0),
            sin.get(i + 1).copied().unwrap_or(0.0),
        );
        for (k, (lo, hi)) in [(row[0], row[1]), (row[2], row[3])].into_iter().enumerate() {
            let (lo, hi) = (lo as usize, hi as usize);
            if lo >= hi {
                continue;
            }
            let end = (hi - 1) / LANES * LANES + LANES;
            let mut c0 = lo / LANES * LANES;
            while c0 < end {
                let c1 = end.min(c0 + CHUNK);
                let [a0, a1, a2, a3, b0, b1, b2, b3] = &mut chunk.0;
                let js = [&mut *fx, &mut *fy, &mut *ft, &mut *count];
                if two {
                    let lo_b = if k == 0 { lo + 1 } else { lo };
                    let agents = (x[i], y[i], x[i + 1], y[i + 1]);
                    let out = [&mut a0[..], a1, a2, a3, b0, b1, b2, b3];
                    prepare_two(agents, (lo, lo_b, hi), (c0, c1), x, y, out);
                    let bufs = [&a0[..], a1, a2, a3, b0, b1, b2, b3];
                    sums_two(half_r2, bufs, (c0, c1), cos, sin, js, &mut a, &mut b);
                } else {
                    prepare_row(x[i], y[i], (lo, hi), (c0, c1), x, y, [a0, a1, a2, a3]);
                    sums_one(
                        half_r2,
                        [&a0[..], a1, a2, a3],
                        (c0, c1),
                        cos,
                        sin,
                        js,
                        &mut a,
                    );
                }
                c0 = c1;
            }
        }
        for (agent, acc) in [(i, &a), (i + 1, &b)].into_iter().take(1 + two as usize) {
            fx[agent] += lane_sum(&acc.acc[0]);
            fy[agent] += lane_sum(&acc.acc[1]);
            ft[agent] += lane_sum(&acc.acc[2]);
            count[agent] += lane_sum(&acc.acc[3]);
            // The minimum is exact in any order: kept lane-wise, reduced once at the end.
            lanes_min(&mut mins, &acc.mins);
        }
        i += 1 + two as usize;
    }
    smallest_neighbour_d2(&mins, r2)
}

#[inline(always)]
fn aggregation_pair(xi: f64, yi: f64, xj: f64, yj: f64, a: f64, b: f64, r2: f64) -> [f64; 3] {
    let dx = xj - xi;
    let dy = yj - yi;
    let d2 = dx * dx + dy * dy;
    let coef = a - b / d2;
    [
        coef * dx,
        coef * dy,
        if d2 < r2 { d2 } else { f64::INFINITY },
    ]
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn aggregation_lanes<S: Isa>(
    _: S,
    x: &[f64],
    y: &[f64],
    a: f64,
    b: f64,
    r2: f64,
    fx: &mut [f64],
    fy: &mut [f64],
) -> f64 {
    let n = x.len();
    fx.fill(0.0);
    fy.fill(0.0);
    let mut min_d2 = f64::INFINITY;
    for i in 0..n {
        let (xi, yi) = (x[i], y[i]);
        let mut acc = [[0.0f64; LANES]; 2];
        let mut mins = [f64::INFINITY; LANES];
        let start = i + 1;
        let full_end = start + (n - start) / LANES * LANES;
        let mut base = start;
        while base < full_end {
            let xj: &[f64; LANES] = x[base..base + LANES].try_into().unwrap();
            let yj: &[f64; LANES] = y[base..base + LANES].try_into().unwrap();
            let fxj: &mut [f64; LANES] = (&mut fx[base..base + LANES]).try_into().unwrap();
            let fyj: &mut [f64; LANES] = (&mut fy[base..base + LANES]).try_into().unwrap();
            for l in 0..LANES {
                let [px, py, pd] = aggregation_pair(xi, yi, xj[l], yj[l], a, b, r2);
                acc[0][l] += px;
                acc[1][l] += py;
                mins[l] = if pd < mins[l] { pd } else { mins[l] };
                fxj[l] -= px;
                fyj[l] -= py;
            }
            base += LANES;
        }
        for (l, j) in (full_end..n).enumerate() {
            let [px, py, pd] = aggregation_pair(xi, yi, x[j], y[j], a, b, r2);
            acc[0][l] += px;
            acc[1][l] += py;
            mins[l] = if pd < mins[l] { pd } else { mins[l] };
            fx[j] -= px;
            fy[j] -= py;
        }
        fx[i] += lane_sum(&acc[0]);
        fy[i] += lane_sum(&acc[1]);
        let m = lane_min(&mins);
        min_d2 = if m < min_d2 { m } else { min_d2 };
    }
    min_d2
}
