//! One explicit Euler (Euler–Maruyama) step of either model: the top of the hot loop.
//!
//! Everything the step needs is computed from the old state into [`Scratch`], then applied to
//! every agent at once (docs/MODEL.md §1, "every agent updated from the same old state"). The pair
//! sums come from the layers below: sin and cos of the headings from [`crate::pairs::trig`], the
//! flocking sums, in the canonical agent order of [`crate::pairs::blocks`], from the tiles
//! ([`crate::pairs::tiles`], every tile or only those that can interact) or the cell list
//! ([`crate::pairs::cells`], over the row loop of [`crate::pairs::rows`]), the aggregation sums from the row
//! loop; all of them in the compiled version a [`Kernel`] names ([`crate::pairs::kernel`]).

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::models::ModelKind;
use crate::pairs::blocks::{Partners, RESORT_EVERY, Skipping, hilbert_sort};
use crate::pairs::cells::CellList;
use crate::pairs::kernel::{Build, Isa, Kernel, dispatch};
use crate::pairs::lanes::{Buffers, LANES, PairBuffers, padded};
use crate::pairs::neighbours::Neighbours;
use crate::pairs::tiles::{Sparse, TileSums};
use crate::params::Params;
use crate::state::State;

/// The generator of the noise stream.
pub type NoiseStream = Xoshiro256PlusPlus;

/// Per-agent buffers of a step, allocated once per run. The pair buffers are padded to whole
/// blocks of eight lanes; the padding holds never-counted ghosts (NaN for the all-pairs tiles,
/// far away for the cell list's row loop). The canonical order's re-sort schedule counts the
/// flocking steps taken with a `Scratch`, so a run's bits assume a fresh one at its step 0.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    /// Neighbour search of the flocking step.
    pub neighbours: Neighbours,
    pub(crate) bufs: Buffers,
    pub(crate) chunk: PairBuffers,
    n: usize,
    pub(crate) cells: CellList,
    /// The canonical order ([`crate::pairs::blocks`]): `order[p]` is the agent at position p of the
    /// pair buffers.
    order: Vec<u32>,
    /// Headings in the canonical order.
    theta: Vec<f64>,
    /// Flocking steps taken with these buffers (the re-sort schedule counts them).
    steps: u64,
    skipping: Skipping,
    /// Whether the tiles leave out the rotations with no near pair ([`Neighbours::Auto`]).
    sparse: Sparse,
}

impl Scratch {
    /// Buffers for `n` agents, neighbours found automatically.
    pub fn new(n: usize) -> Scratch {
        Scratch::with_neighbours(n, Neighbours::Auto)
    }

    /// Buffers for `n` agents with a chosen neighbour search.
    pub fn with_neighbours(n: usize, neighbours: Neighbours) -> Scratch {
        let m = padded(n);
        assert!(u32::try_from(n).is_ok(), "at most 2^32 − 1 agents");
        Scratch {
            neighbours,
            // NaN ghosts: the all-pairs tiles need no masks (see [`crate::pairs::tiles`]).
            bufs: Buffers::new(m, f64::NAN),
            chunk: PairBuffers::default(),
            n,
            cells: CellList::default(),
            order: Vec::new(),
            theta: vec![0.0; n],
            steps: 0,
            skipping: Skipping::default(),
            sparse: Sparse::default(),
        }
    }

    /// Whether the last flocking step used the cell list.
    pub fn used_cells(&self) -> bool {
        self.cells.in_use
    }

    /// The tiles (pairs of blocks of eight, I < J) the last flocking step summed, and how many
    /// there are: equal for [`Neighbours::AllPairs`], fewer where [`Neighbours::Auto`] skipped
    /// tiles that cannot hold a neighbour pair (0 of 0 after a cell-list step).
    pub fn tiles(&self) -> (u64, u64) {
        if self.cells.in_use {
            return (0, 0);
        }
        let nb = self.n.div_ceil(LANES) as u64;
        (self.skipping.tiles, nb * nb.saturating_sub(1) / 2)
    }
}

/// Advances `state` by one step of `params.dt` and returns the smallest squared distance
/// between two agents closer than r in the state *before* the step (∞ if none).
///
/// Flocking (docs/MODEL.md §1): with N_i = { j ≠ i : |d_ij| < r },
/// x_i += dt·[v (cos θ_i, sin θ_i) + (1/|N_i|) Σ_{j∈N_i} d_ij (1/|d_ij| − 1/|d_ij|²)],
/// θ_i += dt·(K/|N_i|) Σ_{j∈N_i} sin(θ_j − θ_i) + s·ξ_i, with s = √(2 D dt) under the default
/// noise scheme ([`crate::params::NoiseScheme::increment_sd`] gives the others).
/// **Decision:** when N_i is empty both sums are 0 and the agent moves straight on.
/// sin(θ_j − θ_i) is evaluated as sin θ_j cos θ_i − cos θ_j sin θ_i, with sin and cos once per
/// agent per step (a vectorized Cephes sin/cos, the same bits on every CPU). The noise draws
/// N standard normals per step, in agent order, only when D > 0.
///
/// Aggregation (docs/MODEL.md §2): x_i += dt·(1/N) Σ_{j≠i} [A d_ij − B d_ij/|d_ij|²].
///
/// A state that turns non-finite stays non-finite; the caller checks (the step cannot fail).
pub fn step(
    params: &Params,
    kernel: Kernel,
    state: &mut State,
    scratch: &mut Scratch,
    noise: &mut NoiseStream,
) -> f64 {
    assert!(
        scratch.n == state.len(),
        "scratch made for {} agents, not {}",
        scratch.n,
        state.len()
    );
    match params.model {
        ModelKind::Flocking => flocking_step(params, kernel, state, scratch, noise),
        ModelKind::Aggregation => aggregation_step(params, kernel, state, scratch),
    }
}

/// The flocking [`step`].
///
/// (Long: the model's one step with its buffers borrowed once; splitting it further would
/// pass the same dozen slices through several calls of the hot loop.)
fn flocking_step(
    params: &Params,
    kernel: Kernel,
    state: &mut State,
    s: &mut Scratch,
    noise: &mut NoiseStream,
) -> f64 {
    let r2 = params.radius * params.radius;
    let n = state.len();
    let (x, y, theta) = state.columns_mut();
    // The canonical order (see [`crate::pairs::blocks`]): sorted on a fixed schedule of the step
    // count, then the positions and headings gathered in it.
    let resorted = s.steps.is_multiple_of(RESORT_EVERY);
    if resorted {
        hilbert_sort(x, y, &mut s.order);
    }
    s.steps += 1;
    let order = &s.order[..];
    {
        let [px, py, cos, sin, ..] = s.bufs.parts();
        for (p, &i) in order.iter().enumerate() {
            let i = i as usize;
            px[p] = x[i];
            py[p] = y[i];
            s.theta[p] = theta[i];
        }
        crate::pairs::trig::sin_cos_with(kernel, &s.theta, &mut sin[..n], &mut cos[..n]);
    }
    let [px, py, cos, sin, fx, fy, ft, count] = s.bufs.parts();
    let use_cells = match s.neighbours {
        Neighbours::Cells => s.cells.build(&px[..n], &py[..n], params.radius),
        _ => false,
    };
    s.cells.in_use = use_cells;
    let min_d2 = if use_cells {
        let sums = [&mut *fx, &mut *fy, &mut *ft, &mut *count];
        let cs = [&cos[..], &sin[..]];
        let (px, py) = (&px[..n], &py[..n]);
        s.cells
            .flocking_pairs(kernel, px, py, cs, params.radius, sums, &mut s.chunk)
    } else {
        let auto = s.neighbours == Neighbours::Auto;
        s.sparse.begin(auto);
        let partners = if auto {
            s.skipping.partners(px, py, n, params.radius, resorted)
        } else {
            s.skipping.all(n.div_ceil(LANES))
        };
        let tiles = TileSums {
            pos: [&*px, &*py, &*cos, &*sin],
            r2,
            sums: [&mut *fx, &mut *fy, &mut *ft, &mut *count],
            partners,
            sparse: &mut s.sparse,
        };
        tiles_in(kernel.build(), tiles)
    };
    let dt = params.dt;
    let (v, k) = (params.speed, params.coupling);
    let sigma = params.noise_scheme.increment_sd(params.noise, dt);
    let sums = [&mut fx[..n], &mut fy[..n], &mut ft[..n], &mut count[..n]];
    update(
        kernel,
        (dt, v, k),
        order,
        [x, y, theta],
        [&cos[..n], &sin[..n]],
        sums,
    );
    if params.noise > 0.0 {
        for t in theta.iter_mut() {
            let xi: f64 = StandardNormal.sample(noise);
            *t += sigma * xi;
        }
    }
    min_d2
}

/// The aggregation [`step`].
fn aggregation_step(params: &Params, kernel: Kernel, state: &mut State, s: &mut Scratch) -> f64 {
    let r2 = params.radius * params.radius;
    let n = state.len();
    let (x, y, _) = state.columns_mut();
    let [_, _, _, _, fx, fy, ..] = s.bufs.parts();
    let min_d2 = crate::pairs::rows::aggregation_pairs(
        kernel,
        x,
        y,
        params.attraction,
        params.repulsion,
        r2,
        &mut fx[..n],
        &mut fy[..n],
    );
    let scale = params.dt / n as f64;
    for i in 0..n {
        x[i] += scale * fx[i];
        y[i] += scale * fy[i];
    }
    min_d2
}

/// The all-pairs tiles `a` in `build`: [`all_pairs`] through `dispatch!`, which hands each
/// instruction set's `#[target_feature]` function the slices one by one (in a struct they
/// lose their no-alias facts: docs/PERFORMANCE.md). The step and the tiles' tests both call it.
#[inline(always)]
pub(crate) fn tiles_in(build: Build, a: TileSums<'_>) -> f64 {
    let TileSums {
        pos: [x, y, cos, sin],
        r2,
        sums: [fx, fy, ft, count],
        partners,
        sparse,
    } = a;
    dispatch!(build;
        fn(
            x: &[f64],
            y: &[f64],
            cos: &[f64],
            sin: &[f64],
            r2: f64,
            fx: &mut [f64],
            fy: &mut [f64],
            ft: &mut [f64],
            count: &mut [f64],
            partners: Partners<'_>,
            sparse: &mut Sparse,
        ) -> f64;
        all_pairs,
    )
}

/// The all-pairs tiles ([`crate::pairs::tiles`]) in the build `S`: its
/// [`crate::pairs::tiles::TileIsa::flocking_tiles`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn all_pairs<S: Isa>(
    isa: S,
    x: &[f64],
    y: &[f64],
    cos: &[f64],
    sin: &[f64],
    r2: f64,
    fx: &mut [f64],
    fy: &mut [f64],
    ft: &mut [f64],
    count: &mut [f64],
    partners: Partners<'_>,
    sparse: &mut Sparse,
) -> f64 {
    isa.flocking_tiles(TileSums {
        pos: [x, y, cos, sin],
        r2,
        sums: [fx, fy, ft, count],
        partners,
        sparse,
    })
}

/// The flocking update of every agent from its sums (see [`step`]), compiled per kernel (at
/// N = 100 the baseline build of this loop was 3 % of a step); the same operations in every
/// build. Position p of `cs` and `sums` belongs to agent `order[p]` of `state`; the sums are
/// overwritten.
fn update(
    kernel: Kernel,
    dvk: (f64, f64, f64),
    order: &[u32],
    state: [&mut [f64]; 3],
    cs: [&[f64]; 2],
    sums: [&mut [f64]; 4],
) {
    dispatch!(kernel.build();
        fn(
            dvk: (f64, f64, f64),
            order: &[u32],
            state: [&mut [f64]; 3],
            cs: [&[f64]; 2],
            sums: [&mut [f64]; 4],
        );
        update_lanes,
    )
}

#[inline(always)]
fn update_lanes<S: Isa>(
    _: S,
    (dt, v, k): (f64, f64, f64),
    order: &[u32],
    [x, y, theta]: [&mut [f64]; 3],
    [cos, sin]: [&[f64]; 2],
    [fx, fy, ft, count]: [&mut [f64]; 4],
) {
    let n = x.len();
    let (y, theta, order) = (&mut y[..n], &mut theta[..n], &order[..n]);
    let (cos, sin, fx, fy, ft, count) = (
        &cos[..n],
        &sin[..n],
        &mut fx[..n],
        &mut fy[..n],
        &mut ft[..n],
        &count[..n],
    );
    // The increments in the canonical order (a loop the compiler vectorizes), in place of
    // the sums; then added to the agents they belong to.
    for p in 0..n {
        let inv = if count[p] > 0.0 { 1.0 / count[p] } else { 0.0 };
        fx[p] = dt * (v * cos[p] + fx[p] * inv);
        fy[p] = dt * (v * sin[p] + fy[p] * inv);
        ft[p] = dt * (k * ft[p] * inv);
    }
    for p in 0..n {
        let i = order[p] as usize;
        x[i] += fx[p];
        y[i] += fy[p];
        theta[i] += ft[p];
    }
}
