//! The bottom layer of the pair loops: the lane primitives every loop is written in, and the
//! aligned buffers they run over. Which compiled version of a loop runs is [`crate::pairs::kernel`]'s
//! business, one layer up.
//!
//! The pair loops are written over fixed-size lanes of [`LANES`] values with branch-free
//! selects, so LLVM turns them into SIMD code; the lane count and the order of every sum are
//! fixed by the source, never by the instruction set, so the portable, AVX2 and AVX-512 builds
//! of the same loop give the same bits: IEEE `+ − ×` and fused multiply–add are correctly
//! rounded everywhere, Rust never contracts `a·b + c` on its own, and every fused operation is
//! written out ([`fma`]). The pair loops use no `÷` or `√` (see [`rsqrt_seed`]).
//!
//! Nothing here imports another module of the crate, so every loop module can stand on it.

/// Number of independent accumulators of the pair loop (one AVX-512 register of f64).
pub(crate) const LANES: usize = 8;

/// A buffer of f64 whose first element sits on a 64-byte boundary, so that every block of
/// [`LANES`] is one cache line and one aligned AVX-512 load (unaligned, every load and store
/// of a block straddles two lines).
#[derive(Debug, Default)]
pub(crate) struct Aligned {
    data: Vec<f64>,
    offset: usize,
    len: usize,
}

impl Aligned {
    /// `len` copies of `value`.
    pub(crate) fn new(len: usize, value: f64) -> Aligned {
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
pub(crate) struct Buffers {
    data: Aligned,
    stride: usize,
    len: usize,
}

impl Buffers {
    /// Eight arrays of `len`: x and y filled with `ghost`, the others with 0.
    pub(crate) fn new(len: usize, ghost: f64) -> Buffers {
        // A whole number of 4 KiB pages (512 f64) plus 512 bytes.
        let stride = len.div_ceil(512) * 512 + 64;
        let mut data = Aligned::new(8 * stride, 0.0);
        data[..2 * stride].fill(ghost);
        Buffers { data, stride, len }
    }

    /// Length of each array.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// The arrays [x, y, cos, sin, fx, fy, ft, count].
    pub(crate) fn parts(&mut self) -> [&mut [f64]; 8] {
        let len = self.len;
        let mut it = self.data.chunks_exact_mut(self.stride);
        std::array::from_fn(|_| &mut it.next().expect("eight arrays")[..len])
    }
}

/// `n` rounded up to whole blocks of [`LANES`].
pub(crate) fn padded(n: usize) -> usize {
    n.div_ceil(LANES) * LANES
}

/// The pass buffers of a chunk for two rows, each on a cache-line boundary and 512 bytes
/// longer than a chunk, so that they start at different offsets modulo 4 KiB (see
/// [`Buffers`]).
#[repr(C, align(64))]
#[derive(Clone)]
pub(crate) struct ChunkBuffers(pub(crate) [[f64; CHUNK + 64]; 8]);

/// The pass buffers of the row loop (20 KiB), allocated once per run with the step's scratch
/// space rather than cleared on the stack at every step (2 % of a step at N = 100).
#[derive(Clone)]
pub(crate) struct PairBuffers(pub(crate) Box<ChunkBuffers>);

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

/// Agents j per chunk of the row loop: the pass results stay in L1.
pub(crate) const CHUNK: usize = 32 * LANES;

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

/// A slice of exactly [`LANES`] values as one block (panics on another length).
#[inline(always)]
pub(crate) fn lanes(s: &[f64]) -> &[f64; LANES] {
    s.try_into().unwrap()
}

/// [`lanes`], mutable.
#[inline(always)]
pub(crate) fn lanes_mut(s: &mut [f64]) -> &mut [f64; LANES] {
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

/// Sums lanes in a fixed tree order, ((0+4)+(2+6))+((1+5)+(3+7)): halves of the register
/// first, which is three shuffles and three adds in SIMD code.
#[inline(always)]
pub(crate) fn lane_sum(a: &[f64; LANES]) -> f64 {
    ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
}

/// Lane-wise minimum of two lane arrays.
#[inline(always)]
pub(crate) fn lanes_min(a: &mut [f64; LANES], b: &[f64; LANES]) {
    for l in 0..LANES {
        a[l] = if b[l] < a[l] { b[l] } else { a[l] };
    }
}

/// The smallest lane (∞ for none smaller; a NaN lane is never the smallest).
#[inline(always)]
pub(crate) fn lane_min(a: &[f64; LANES]) -> f64 {
    a.iter()
        .fold(f64::INFINITY, |m, &v| if v < m { v } else { m })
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
