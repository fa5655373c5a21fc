//! One explicit Euler (Euler–Maruyama) step of either model: the hot loop.
//!
//! Everything the step needs is computed from the old state into [`Scratch`], then applied to
//! every agent at once (MODEL.md §1, "every agent updated from the same old state").
//!
//! The pair loop visits each pair i < j once and adds its contribution to both agents. It is
//! written over fixed-size lanes of [`LANES`] values with branch-free selects, so LLVM turns it
//! into SIMD code; the lane count and the order of every sum are fixed by the source, never by
//! the instruction set, so the portable, AVX2 and AVX-512 builds of the same loop give the same
//! bits (IEEE `+ − × ÷ √` are correctly rounded everywhere and Rust never fuses `a·b + c`).

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::params::{ModelKind, Params};
use crate::state::State;

/// Number of independent accumulators of the pair loop (one AVX-512 register of f64).
pub const LANES: usize = 8;

/// The generator of the noise stream.
pub type NoiseStream = Xoshiro256PlusPlus;

/// Which compiled version of the pair loop runs. All give identical results.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// Baseline x86-64 (SSE2) or any other target.
    Portable,
    /// x86-64 with AVX2 and FMA enabled (FMA is never used for contraction).
    Avx2,
    /// x86-64 with AVX-512F enabled.
    Avx512,
}

impl Kernel {
    /// The fastest version this CPU can run.
    pub fn detect() -> Kernel {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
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
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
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

/// Per-agent buffers of a step, allocated once per run.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    cos: Vec<f64>,
    sin: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    ftheta: Vec<f64>,
    count: Vec<f64>,
}

impl Scratch {
    /// Buffers for `n` agents.
    pub fn new(n: usize) -> Scratch {
        Scratch {
            cos: vec![0.0; n],
            sin: vec![0.0; n],
            fx: vec![0.0; n],
            fy: vec![0.0; n],
            ftheta: vec![0.0; n],
            count: vec![0.0; n],
        }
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
/// agent per step. The noise draws N standard normals per step, in agent order, only when D > 0.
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
    match params.model {
        ModelKind::Flocking => {
            for i in 0..n {
                let (sn, cs) = theta[i].sin_cos();
                s.sin[i] = sn;
                s.cos[i] = cs;
            }
            let min_d2 = flocking_pairs(
                kernel,
                x,
                y,
                &s.cos,
                &s.sin,
                r2,
                &mut s.fx,
                &mut s.fy,
                &mut s.ftheta,
                &mut s.count,
            );
            let dt = params.dt;
            let (v, k) = (params.speed, params.coupling);
            let sigma = (2.0 * params.noise * dt).sqrt();
            for i in 0..n {
                let inv = if s.count[i] > 0.0 {
                    1.0 / s.count[i]
                } else {
                    0.0
                };
                x[i] += dt * (v * s.cos[i] + s.fx[i] * inv);
                y[i] += dt * (v * s.sin[i] + s.fy[i] * inv);
                theta[i] += dt * (k * s.ftheta[i] * inv);
            }
            if params.noise > 0.0 {
                for t in theta.iter_mut() {
                    let xi: f64 = StandardNormal.sample(noise);
                    *t += sigma * xi;
                }
            }
            min_d2
        }
        ModelKind::Aggregation => {
            let min_d2 = aggregation_pairs(
                kernel,
                x,
                y,
                params.attraction,
                params.repulsion,
                r2,
                &mut s.fx,
                &mut s.fy,
            );
            let scale = params.dt / n as f64;
            for i in 0..n {
                x[i] += scale * s.fx[i];
                y[i] += scale * s.fy[i];
            }
            min_d2
        }
    }
}

/// The flocking pair sums: for every agent i, Σ_j d_ij (1/|d| − 1/|d|²), Σ_j sin(θ_j − θ_i) and
/// |N_i| over its neighbours, written into `fx`, `fy`, `ft`, `count`. Returns the smallest
/// squared neighbour distance (∞ if no pair is closer than r).
#[allow(clippy::too_many_arguments)]
pub fn flocking_pairs(
    kernel: Kernel,
    x: &[f64],
    y: &[f64],
    cos: &[f64],
    sin: &[f64],
    r2: f64,
    fx: &mut [f64],
    fy: &mut [f64],
    ft: &mut [f64],
    count: &mut [f64],
) -> f64 {
    let n = x.len();
    assert!(y.len() == n && cos.len() == n && sin.len() == n);
    assert!(fx.len() == n && fy.len() == n && ft.len() == n && count.len() == n);
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 if Kernel::Avx512.is_supported() => {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            unsafe { x86::flocking_avx512(x, y, cos, sin, r2, fx, fy, ft, count) }
        }
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 if Kernel::Avx2.is_supported() => {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            unsafe { x86::flocking_avx2(x, y, cos, sin, r2, fx, fy, ft, count) }
        }
        _ => flocking_lanes(x, y, cos, sin, r2, fx, fy, ft, count),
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
        r2: f64,
        fx: &mut [f64],
        fy: &mut [f64],
        ft: &mut [f64],
        count: &mut [f64],
    ) -> f64 {
        super::flocking_lanes(x, y, cos, sin, r2, fx, fy, ft, count)
    }

    #[target_feature(enable = "avx512f")]
    pub(super) fn flocking_avx512(
        x: &[f64],
        y: &[f64],
        cos: &[f64],
        sin: &[f64],
        r2: f64,
        fx: &mut [f64],
        fy: &mut [f64],
        ft: &mut [f64],
        count: &mut [f64],
    ) -> f64 {
        super::flocking_lanes(x, y, cos, sin, r2, fx, fy, ft, count)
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

/// One flocking pair (i, j): (coef·dx, coef·dy, sin(θ_j − θ_i), 1, d²) if |d| < r, else zeros
/// and ∞. Coincident agents within r give NaN, which the runner reports as a failure.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn flocking_pair(
    xi: f64,
    yi: f64,
    ci: f64,
    si: f64,
    xj: f64,
    yj: f64,
    cj: f64,
    sj: f64,
    r2: f64,
) -> [f64; 5] {
    let dx = xj - xi;
    let dy = yj - yi;
    let d2 = dx * dx + dy * dy;
    let near = d2 < r2;
    let inv_d = 1.0 / d2.sqrt();
    let coef = if near { inv_d - inv_d * inv_d } else { 0.0 };
    let sn = sj * ci - cj * si;
    [
        coef * dx,
        coef * dy,
        if near { sn } else { 0.0 },
        if near { 1.0 } else { 0.0 },
        if near { d2 } else { f64::INFINITY },
    ]
}

/// Sums lanes in a fixed tree order: ((0+1)+(2+3))+((4+5)+(6+7)).
#[inline(always)]
fn lane_sum(a: &[f64; LANES]) -> f64 {
    ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
}

#[inline(always)]
fn lane_min(a: &[f64; LANES]) -> f64 {
    a.iter()
        .fold(f64::INFINITY, |m, &v| if v < m { v } else { m })
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn flocking_lanes(
    x: &[f64],
    y: &[f64],
    cos: &[f64],
    sin: &[f64],
    r2: f64,
    fx: &mut [f64],
    fy: &mut [f64],
    ft: &mut [f64],
    count: &mut [f64],
) -> f64 {
    let n = x.len();
    fx.fill(0.0);
    fy.fill(0.0);
    ft.fill(0.0);
    count.fill(0.0);
    let mut min_d2 = f64::INFINITY;
    for i in 0..n {
        let (xi, yi, ci, si) = (x[i], y[i], cos[i], sin[i]);
        let mut acc = [[0.0f64; LANES]; 4];
        let mut mins = [f64::INFINITY; LANES];
        let start = i + 1;
        let full_end = start + (n - start) / LANES * LANES;
        let mut base = start;
        while base < full_end {
            let xj: &[f64; LANES] = x[base..base + LANES].try_into().unwrap();
            let yj: &[f64; LANES] = y[base..base + LANES].try_into().unwrap();
            let cj: &[f64; LANES] = cos[base..base + LANES].try_into().unwrap();
            let sj: &[f64; LANES] = sin[base..base + LANES].try_into().unwrap();
            let fxj: &mut [f64; LANES] = (&mut fx[base..base + LANES]).try_into().unwrap();
            let fyj: &mut [f64; LANES] = (&mut fy[base..base + LANES]).try_into().unwrap();
            let ftj: &mut [f64; LANES] = (&mut ft[base..base + LANES]).try_into().unwrap();
            let nj: &mut [f64; LANES] = (&mut count[base..base + LANES]).try_into().unwrap();
            for l in 0..LANES {
                let [px, py, pt, pn, pd] =
                    flocking_pair(xi, yi, ci, si, xj[l], yj[l], cj[l], sj[l], r2);
                acc[0][l] += px;
                acc[1][l] += py;
                acc[2][l] += pt;
                acc[3][l] += pn;
                mins[l] = if pd < mins[l] { pd } else { mins[l] };
                fxj[l] -= px;
                fyj[l] -= py;
                ftj[l] -= pt;
                nj[l] += pn;
            }
            base += LANES;
        }
        for (l, j) in (full_end..n).enumerate() {
            let [px, py, pt, pn, pd] =
                flocking_pair(xi, yi, ci, si, x[j], y[j], cos[j], sin[j], r2);
            acc[0][l] += px;
            acc[1][l] += py;
            acc[2][l] += pt;
            acc[3][l] += pn;
            mins[l] = if pd < mins[l] { pd } else { mins[l] };
            fx[j] -= px;
            fy[j] -= py;
            ft[j] -= pt;
            count[j] += pn;
        }
        fx[i] += lane_sum(&acc[0]);
        fy[i] += lane_sum(&acc[1]);
        ft[i] += lane_sum(&acc[2]);
        count[i] += lane_sum(&acc[3]);
        let m = lane_min(&mins);
        min_d2 = if m < min_d2 { m } else { min_d2 };
    }
    min_d2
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
