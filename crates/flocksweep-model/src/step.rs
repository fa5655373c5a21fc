//! One explicit Euler (Euler–Maruyama) step of either model: the hot loop.
//!
//! Everything the step needs is computed from the old state into [`Scratch`], then applied to
//! every agent at once (MODEL.md §1, "every agent updated from the same old state").
//!
//! The pair loop visits each pair i < j once and adds its contribution to both agents. It is
//! written over fixed-size lanes of [`LANES`] values with branch-free selects, so LLVM turns it
//! into SIMD code; the lane count and the order of every sum are fixed by the source, never by
//! the instruction set, so the portable, AVX2 and AVX-512 builds of the same loop give the same
//! bits: IEEE `+ − ×` and fused multiply–add are correctly rounded everywhere, Rust never
//! contracts `a·b + c` on its own, and every fused operation is written out (`fma`). The pair
//! loop uses no `÷` or `√` (see `rsqrt_seed`).

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::params::{ModelKind, Params};
use crate::state::State;

/// Number of independent accumulators of the pair loop (one AVX-512 register of f64).
pub const LANES: usize = 8;

/// The generator of the noise stream.
pub type NoiseStream = Xoshiro256PlusPlus;

/// Which compiled version of the pair loop runs. The portable and AVX2 builds give identical
/// results; the AVX-512 build's all-pairs loop seeds 1/|d| with `vrsqrt14pd` and agrees with
/// them to rounding (identical bits among AVX-512 CPUs; see [`crate::tiles`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// Baseline x86-64 (SSE2) or any other target.
    Portable,
    /// x86-64 with AVX2 and FMA enabled (FMA only where the source writes `fma`).
    Avx2,
    /// x86-64 with AVX-512F enabled.
    Avx512,
}

impl Kernel {
    /// The fastest version this CPU can run.
    pub fn detect() -> Kernel {
        #[cfg(target_arch = "x86_64")]
        {
            if Kernel::Avx512.is_supported() {
                return Kernel::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Kernel::Avx2;
            }
        }
        Kernel::Portable
    }

    /// Whether this CPU can run `self`.
    pub fn is_supported(self) -> bool {
        match self {
            Kernel::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            // AVX-512F, and the estimate `vrsqrt14pd` exactly as Intel specifies it (checked
            // once against [`crate::rsqrt14::rsqrt14`]): the AVX-512 results depend on it.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => crate::rsqrt14::hardware_matches(),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Lower-case name (`portable`, `avx2`, `avx512`).
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Portable => "portable",
            Kernel::Avx2 => "avx2",
            Kernel::Avx512 => "avx512",
        }
    }

    /// Parses [`Kernel::name`].
    pub fn from_name(name: &str) -> Option<Kernel> {
        match name {
            "portable" => Some(Kernel::Portable),
            "avx2" => Some(Kernel::Avx2),
            "avx512" => Some(Kernel::Avx512),
            _ => None,
        }
    }
}

impl std::str::FromStr for Kernel {
    type Err = String;

    /// [`Kernel::from_name`], with an error that names the value and the choices.
    fn from_str(s: &str) -> Result<Kernel, String> {
        Kernel::from_name(s).ok_or_else(|| format!("unknown kernel {s:?} (portable, avx2, avx512)"))
    }
}

/// How the flocking step finds each agent's neighbours. Both give the same sums up to the
/// order of summation (agreement to about 1e-15 per step); each is deterministic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Neighbours {
    /// The cell list where it visits clearly fewer pairs than all-pairs, else all-pairs: decided
    /// each step from the state, so the same run makes the same choices everywhere.
    #[default]
    Auto,
    /// Every pair i < j.
    AllPairs,
    /// A uniform grid of cells of side r ([`crate::cells`]).
    Cells,
}

impl Neighbours {
    /// Lower-case name (`auto`, `all-pairs`, `cells`).
    pub fn name(self) -> &'static str {
        match self {
            Neighbours::Auto => "auto",
            Neighbours::AllPairs => "all-pairs",
            Neighbours::Cells => "cells",
        }
    }

    /// Parses [`Neighbours::name`].
    pub fn from_name(name: &str) -> Option<Neighbours> {
        match name {
            "auto" => Some(Neighbours::Auto),
            "all-pairs" => Some(Neighbours::AllPairs),
            "cells" => Some(Neighbours::Cells),
            _ => None,
        }
    }
}

impl std::str::FromStr for Neighbours {
    type Err = String;

    /// [`Neighbours::from_name`], with an error that names the value and the choices.
    fn from_str(s: &str) -> Result<Neighbours, String> {
        Neighbours::from_name(s)
            .ok_or_else(|| format!("unknown neighbour search {s:?} (auto, all-pairs, cells)"))
    }
}

/// A buffer of f64 whose first element sits on a 64-byte boundary, so that every block of
/// [`LANES`] is one cache line and one aligned AVX-512 load (unaligned, every load and store
/// of a block straddles two lines).
#[derive(Debug, Default)]
pub struct Aligned {
    data: Vec<f64>,
    offset: usize,
    len: usize,
}

impl Aligned {
    /// `len` copies of `value`.
    pub fn new(len: usize, value: f64) -> Aligned {
        let data = vec![value; len + LANES];
        let offset = data.as_ptr().align_offset(64);
        assert!(offset < LANES, "f64 buffers are 8-byte aligned");
        Aligned { data, offset, len }
    }
}

impl Clone for Aligned {
    fn clone(&self) -> Aligned {
        let mut new = Aligned::new(self.len, 0.0);
        new.copy_from_slice(self);
        new
    }
}

impl std::ops::Deref for Aligned {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.data[self.offset..self.offset + self.len]
    }
}

impl std::ops::DerefMut for Aligned {
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.data[self.offset..self.offset + self.len]
    }
}

/// The eight per-agent arrays of the pair loop (x, y, cos θ, sin θ, and the four sums), in
/// one cache-line-aligned allocation, `len` each. Consecutive arrays start 512 bytes apart
/// modulo 4 KiB: arrays whose addresses agree in their low 12 bits make the CPU mistake a load
/// of one for a load of a just-stored other ("4K aliasing") and stall the pair loop.
#[derive(Debug, Clone, Default)]
pub struct Buffers {
    data: Aligned,
    stride: usize,
    len: usize,
}

impl Buffers {
    /// Eight arrays of `len`: x and y filled with `ghost`, the others with 0.
    pub fn new(len: usize, ghost: f64) -> Buffers {
        // A whole number of 4 KiB pages (512 f64) plus 512 bytes.
        let stride = len.div_ceil(512) * 512 + 64;
        let mut data = Aligned::new(8 * stride, 0.0);
        data[..2 * stride].fill(ghost);
        Buffers { data, stride, len }
    }

    /// Length of each array.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the arrays are empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The arrays [x, y, cos, sin, fx, fy, ft, count].
    pub fn parts(&mut self) -> [&mut [f64]; 8] {
        let len = self.len;
        let mut it = self.data.chunks_exact_mut(self.stride);
        std::array::from_fn(|_| &mut it.next().expect("eight arrays")[..len])
    }
}

/// `n` rounded up to whole blocks of [`LANES`].
pub fn padded(n: usize) -> usize {
    n.div_ceil(LANES) * LANES
}

/// Per-agent buffers of a step, allocated once per run. The pair buffers are padded to whole
/// blocks of [`LANES`]; the padding holds never-counted ghosts (NaN for the all-pairs tiles,
/// far away for the cell list's row loop).
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    /// Neighbour search of the flocking step.
    pub neighbours: Neighbours,
    pub(crate) bufs: Buffers,
    pub(crate) chunk: PairBuffers,
    n: usize,
    pub(crate) cells: crate::cells::CellList,
}

/// Where the cell list's padding ghosts sit: far from everyone (so d² is large and normal,
/// never subnormal), and masked out of every sum anyway.
pub(crate) const GHOST: f64 = 1e10;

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
            // NaN ghosts: the all-pairs tiles need no masks (see [`crate::tiles`]).
            bufs: Buffers::new(m, f64::NAN),
            chunk: PairBuffers::default(),
            n,
            cells: crate::cells::CellList::default(),
        }
    }

    /// Whether the last flocking step used the cell list.
    pub fn used_cells(&self) -> bool {
        self.cells.in_use
    }
}

/// Advances `state` by one step of `params.dt` and returns the smallest squared distance
/// between two agents closer than r in the state *before* the step (∞ if none).
///
/// Flocking (MODEL.md §1): with N_i = { j ≠ i : |d_ij| < r },
/// x_i += dt·[v (cos θ_i, sin θ_i) + (1/|N_i|) Σ_{j∈N_i} d_ij (1/|d_ij| − 1/|d_ij|²)],
/// θ_i += dt·(K/|N_i|) Σ_{j∈N_i} sin(θ_j − θ_i) + √(2 D dt)·ξ_i.
/// **Decision:** when N_i is empty both sums are 0 and the agent moves straight on.
/// sin(θ_j − θ_i) is evaluated as sin θ_j cos θ_i − cos θ_j sin θ_i, with sin and cos once per
/// agent per step ([`crate::trig::sin_cos`]). The noise draws N standard normals per step, in
/// agent order, only when D > 0.
///
/// Aggregation (MODEL.md §2): x_i += dt·(1/N) Σ_{j≠i} [A d_ij − B d_ij/|d_ij|²].
///
/// A state that turns non-finite stays non-finite; the caller checks (the step cannot fail).
pub fn step(
    params: &Params,
    kernel: Kernel,
    state: &mut State,
    scratch: &mut Scratch,
    noise: &mut NoiseStream,
) -> f64 {
    let r2 = params.radius * params.radius;
    let n = state.len();
    let (x, y, theta) = state.columns_mut();
    let s = scratch;
    assert!(s.n == n, "scratch made for {} agents, not {n}", s.n);
    match params.model {
        ModelKind::Flocking => {
            {
                let [_, _, cos, sin, ..] = s.bufs.parts();
                crate::trig::sin_cos_with(kernel, theta, &mut sin[..n], &mut cos[..n]);
            }
            let use_cells = match s.neighbours {
                Neighbours::AllPairs => false,
                Neighbours::Cells => s.cells.build(x, y, params.radius),
                Neighbours::Auto => crate::cells::worthwhile(&mut s.cells, x, y, params.radius),
            };
            let min_d2 = if use_cells {
                crate::cells::flocking_pairs(kernel, x, y, params.radius, s)
            } else {
                s.cells.in_use = false;
                let [px, py, cos, sin, fx, fy, ft, count] = s.bufs.parts();
                px[..n].copy_from_slice(x);
                py[..n].copy_from_slice(y);
                crate::tiles::flocking_all_pairs(kernel, px, py, cos, sin, r2, fx, fy, ft, count)
            };
            let dt = params.dt;
            let (v, k) = (params.speed, params.coupling);
            let sigma = (2.0 * params.noise * dt).sqrt();
            let [_, _, cos, sin, fx, fy, ft, count] = s.bufs.parts();
            let sums = [&fx[..n], &fy[..n], &ft[..n], &count[..n]];
            update(
                kernel,
                (dt, v, k),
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
        ModelKind::Aggregation => {
            let [_, _, _, _, fx, fy, ..] = s.bufs.parts();
            let min_d2 = aggregation_pairs(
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
    }
}

/// The flocking update of every agent from its sums (see [`step`]), compiled per kernel (at
/// N = 100 the baseline build of this loop was 3 % of a step); the same operations in every
/// build.
fn update(
    kernel: Kernel,
    dvk: (f64, f64, f64),
    state: [&mut [f64]; 3],
    cs: [&[f64]; 2],
    sums: [&[f64]; 4],
) {
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 if std::arch::is_x86_feature_detected!("avx512f") => {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            unsafe { x86::update_avx512(dvk, state, cs, sums) }
        }
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 if Kernel::Avx2.is_supported() => {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            unsafe { x86::update_avx2(dvk, state, cs, sums) }
        }
        _ => update_lanes(dvk, state, cs, sums),
    }
}

#[inline(always)]
fn update_lanes(
    (dt, v, k): (f64, f64, f64),
    [x, y, theta]: [&mut [f64]; 3],
    [cos, sin]: [&[f64]; 2],
    [fx, fy, ft, count]: [&[f64]; 4],
) {
    let n = x.len();
    let (y, theta) = (&mut y[..n], &mut theta[..n]);
    let (cos, sin, fx, fy, ft, count) = (
        &cos[..n],
        &sin[..n],
        &fx[..n],
        &fy[..n],
        &ft[..n],
        &count[..n],
    );
    for i in 0..n {
        let inv = if count[i] > 0.0 { 1.0 / count[i] } else { 0.0 };
        x[i] += dt * (v * cos[i] + fx[i] * inv);
        y[i] += dt * (v * sin[i] + fy[i] * inv);
        theta[i] += dt * (k * ft[i] * inv);
    }
}

/// The flocking pair sums over `rows` (see `flocking_lanes`) with the chosen compiled
/// version: for every agent i, Σ_j d_ij (1/|d| − 1/|d|²), Σ_j sin(θ_j − θ_i) and |N_i| over
/// its neighbours, written into `fx`, `fy`, `ft`, `count`. Returns the smallest squared
/// neighbour distance (∞ if no pair is closer than r). All buffers are padded
/// ([`padded`]) beyond the largest index the rows name. `chunk` is the loop's scratch space.
#[allow(clippy::too_many_arguments)]
pub fn flocking_pairs(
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
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 if Kernel::Avx512.is_supported() => {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            unsafe { x86::flocking_avx512(x, y, cos, sin, rows, r2, fx, fy, ft, count, chunk) }
        }
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 if Kernel::Avx2.is_supported() => {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            unsafe { x86::flocking_avx2(x, y, cos, sin, rows, r2, fx, fy, ft, count, chunk) }
        }
        _ => flocking_lanes(x, y, cos, sin, rows, r2, fx, fy, ft, count, chunk),
    }
}

/// The aggregation pair sums Σ_{j≠i} [A d_ij − B d_ij/|d_ij|²] into `fx`, `fy`. Returns the
/// smallest squared distance of a pair closer than r (∞ if none).
#[allow(clippy::too_many_arguments)]
pub fn aggregation_pairs(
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
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 if Kernel::Avx512.is_supported() => {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            unsafe { x86::aggregation_avx512(x, y, a, b, r2, fx, fy) }
        }
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 if Kernel::Avx2.is_supported() => {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            unsafe { x86::aggregation_avx2(x, y, a, b, r2, fx, fy) }
        }
        _ => aggregation_lanes(x, y, a, b, r2, fx, fy),
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! The same loops compiled with wider instruction sets enabled.
    #![allow(clippy::too_many_arguments)]

    #[target_feature(enable = "avx2,fma")]
    pub(super) fn flocking_avx2(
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
        chunk: &mut super::ChunkBuffers,
    ) -> f64 {
        super::flocking_lanes(x, y, cos, sin, rows, r2, fx, fy, ft, count, chunk)
    }

    #[target_feature(enable = "avx512f")]
    pub(super) fn flocking_avx512(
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
        chunk: &mut super::ChunkBuffers,
    ) -> f64 {
        super::flocking_lanes(x, y, cos, sin, rows, r2, fx, fy, ft, count, chunk)
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) fn update_avx2(
        dvk: (f64, f64, f64),
        state: [&mut [f64]; 3],
        cs: [&[f64]; 2],
        sums: [&[f64]; 4],
    ) {
        super::update_lanes(dvk, state, cs, sums)
    }

    #[target_feature(enable = "avx512f")]
    pub(super) fn update_avx512(
        dvk: (f64, f64, f64),
        state: [&mut [f64]; 3],
        cs: [&[f64]; 2],
        sums: [&[f64]; 4],
    ) {
        super::update_lanes(dvk, state, cs, sums)
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) fn aggregation_avx2(
        x: &[f64],
        y: &[f64],
        a: f64,
        b: f64,
        r2: f64,
        fx: &mut [f64],
        fy: &mut [f64],
    ) -> f64 {
        super::aggregation_lanes(x, y, a, b, r2, fx, fy)
    }

    #[target_feature(enable = "avx512f")]
    pub(super) fn aggregation_avx512(
        x: &[f64],
        y: &[f64],
        a: f64,
        b: f64,
        r2: f64,
        fx: &mut [f64],
        fy: &mut [f64],
    ) -> f64 {
        super::aggregation_lanes(x, y, a, b, r2, fx, fy)
    }
}

/// The magic constant of the reciprocal-square-root estimate (Lomont's f64 constant): the
/// bits of `d²` shifted right by one, subtracted from it, give 1/√d² to within 3.5 %.
pub(crate) const RSQRT_MAGIC: u64 = 0x5fe6_eb50_c7b5_37a9;

/// a·b + c with a single rounding (IEEE fused multiply–add). One instruction in the AVX2 and
/// AVX-512 builds; a call to the correctly rounded libm `fma` in the portable build on x86-64
/// CPUs without FMA (slow, but the same bits), one instruction on AArch64.
#[inline(always)]
pub(crate) fn fma(a: f64, b: f64, c: f64) -> f64 {
    a.mul_add(b, c)
}

#[inline(always)]
fn lanes(s: &[f64]) -> &[f64; LANES] {
    s.try_into().unwrap()
}

#[inline(always)]
fn lanes_mut(s: &mut [f64]) -> &mut [f64; LANES] {
    s.try_into().unwrap()
}

/// The first guess of 1/√d² (bit-level, 3.5 % error), refined by four [`newton`] steps (two in
/// pass 1, two in the sums), each of which squares the relative error (3.5e-2 → 1.8e-3 →
/// 4.6e-6 → 3.2e-11 → rounding). Only fused and plain `+ − ×` and integer bit operations, so the
/// result is the same on every CPU and instruction set (unlike the hardware estimates
/// `rsqrt14` or `rsqrtps`, whose bits differ between vendors); within a few ulp of
/// `1/d2.sqrt()` for normal positive `d2` (tested below). Values for d² ≥ r² are discarded.
#[inline(always)]
pub(crate) fn rsqrt_seed(d2: f64) -> f64 {
    f64::from_bits(RSQRT_MAGIC.wrapping_sub(d2.to_bits() >> 1))
}

/// One Newton step for y ≈ 1/√d², given h = d²/2: y + y·(1/2 − h·y·y), fused; squares the
/// relative error.
#[inline(always)]
pub(crate) fn newton(y: f64, h: f64) -> f64 {
    fma(y, fma(-(h * y), y, 0.5), y)
}

/// The sums of a block of pairs (i, j): finishes 1/|d| with its last two Newton steps; with
/// near = d²/2 < r²/2 (the same test as d² < r², halving is exact) and
/// coef = 1/|d| − 1/|d|², adds (coef·dx, coef·dy, sin θ_j cos θ_i − cos θ_j sin θ_i, 1) if near
/// (else zeros) to agent i's lanes and subtracts it from the j agents' sums; keeps the smallest d²/2. Coincident agents within r give NaN,
/// which the runner reports as a failure. Lanes outside the row's range carry d²/2 = ∞.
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

/// The pass buffers of a chunk for two rows, each on a cache-line boundary and 512 bytes
/// longer than a chunk, so that they start at different offsets modulo 4 KiB (see
/// [`Buffers`]).
#[repr(C, align(64))]
#[derive(Clone)]
struct ChunkBuffers([[f64; CHUNK + 64]; 8]);

/// The pass buffers of the pair loop (20 KiB), allocated once per run with the [`Scratch`]
/// rather than cleared on the stack at every step (2 % of a step at N = 100).
#[derive(Clone)]
pub struct PairBuffers(Box<ChunkBuffers>);

impl Default for PairBuffers {
    fn default() -> PairBuffers {
        PairBuffers(Box::new(ChunkBuffers([[0.0; CHUNK + 64]; 8])))
    }
}

impl std::fmt::Debug for PairBuffers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PairBuffers")
    }
}

/// Agents j per chunk: the pass results stay in L1.
const CHUNK: usize = 32 * LANES;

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

/// Sums lanes in a fixed tree order, ((0+4)+(2+6))+((1+5)+(3+7)): halves of the register
/// first, which is three shuffles and three adds in SIMD code.
#[inline(always)]
fn lane_sum(a: &[f64; LANES]) -> f64 {
    ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
}

/// Lane-wise minimum of two lane arrays.
#[inline(always)]
fn lanes_min(a: &mut [f64; LANES], b: &[f64; LANES]) {
    for l in 0..LANES {
        a[l] = if b[l] < a[l] { b[l] } else { a[l] };
    }
}

#[inline(always)]
fn lane_min(a: &[f64; LANES]) -> f64 {
    a.iter()
        .fold(f64::INFINITY, |m, &v| if v < m { v } else { m })
}

/// The flocking pair loop over padded buffers (length a multiple of [`LANES`], at least the
/// largest range end rounded up). Row i pairs agent i with every j of `rows[i]`'s two
/// half-open ranges [lo₁, hi₁) and [lo₂, hi₂), all of them > i, so each pair is visited once:
/// the all-pairs rows are (i+1, n, n, n); the cell list's are the rest of i's cell and the
/// neighbouring cells after it (see [`crate::cells`]).
///
/// Blocks are aligned to multiples of [`LANES`], so pair (i, j) always falls in lane j mod 8
/// and every sum has an order fixed by the source alone: agent j receives the pairs of rows
/// i < j in row order, then its own row's lanes in the [`lane_sum`] tree order.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn flocking_lanes(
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

/// The pair loops' result from their lane-wise smallest h = d²/2: the smallest squared
/// distance of a pair closer than r (∞ if none).
#[inline(always)]
pub(crate) fn smallest_neighbour_d2(mins: &[f64; LANES], r2: f64) -> f64 {
    let min_d2 = 2.0 * lane_min(mins);
    if min_d2 < r2 { min_d2 } else { f64::INFINITY }
}

/// Checks that the pair loops' buffers are padded alike (lengths equal, whole blocks of
/// [`LANES`]), zeroes the four sums and returns the number of blocks.
pub(crate) fn check_and_clear(pos: [&[f64]; 4], sums: [&mut [f64]; 4]) -> usize {
    let m = pos[0].len();
    assert!(m.is_multiple_of(LANES));
    assert!(pos.iter().all(|p| p.len() == m) && sums.iter().all(|s| s.len() == m));
    for s in sums {
        s.fill(0.0);
    }
    m / LANES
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
fn aggregation_lanes(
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// What the pair loop computes for 1/|d|, in one place.
    fn inv_sqrt(d2: f64) -> f64 {
        let (mut y, h) = (rsqrt_seed(d2), 0.5 * d2);
        for _ in 0..4 {
            y = newton(y, h);
        }
        y
    }

    #[test]
    fn four_newton_steps_from_the_bit_level_guess_give_1_over_sqrt_to_a_few_ulp() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut worst: f64 = 0.0;
        for _ in 0..200_000 {
            // d² over 24 decades, every mantissa and both exponent parities.
            let d2 = 10f64.powf(24.0 * rng.random::<f64>() - 12.0);
            let exact = 1.0 / d2.sqrt();
            worst = worst.max((inv_sqrt(d2) - exact).abs() / exact);
        }
        assert!(worst < 4.0 * f64::EPSILON, "worst relative error {worst:e}");
        assert_eq!(inv_sqrt(1.0), 1.0);
        assert_eq!(inv_sqrt(4.0), 0.5);
    }
}
