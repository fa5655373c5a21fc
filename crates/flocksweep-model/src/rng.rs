//! Seeding (docs/MODEL.md §4): one Xoshiro256++ stream per purpose, derived from
//! (seed, realization, stream id).

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Stream id of the initial condition.
pub const STREAM_INITIAL: u64 = 1;
/// Stream id of the rotational noise.
pub const STREAM_NOISE: u64 = 2;

/// What a run's random numbers depend on.
///
/// **Decision (docs/MODEL.md §4):** both streams depend only on (seed, realization), so under a
/// sweep's common seeding realization k starts from the same initial condition at every grid
/// point. Independent seeding is built on top by the sweep, which derives `seed` from the sweep
/// seed and the job's parameters; the model sees only the resulting (seed, realization).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Seeds {
    /// The seed (`flocksweep run --seed`, or the seed a sweep gives the job).
    pub seed: u64,
    /// The realization index.
    pub realization: u64,
}

impl Seeds {
    /// The streams of (seed, realization).
    pub fn common(seed: u64, realization: u64) -> Seeds {
        Seeds { seed, realization }
    }

    /// The generator of one stream.
    pub fn stream(&self, stream_id: u64) -> Xoshiro256PlusPlus {
        let mut h = splitmix64(self.seed ^ 0x666c_6f63_6b73_7765); // "flocksweep"
        h = splitmix64(h ^ stream_id);
        h = splitmix64(h ^ self.realization);
        let mut bytes = [0u8; 32];
        let mut state = h;
        for chunk in bytes.chunks_exact_mut(8) {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            chunk.copy_from_slice(&splitmix64(state).to_le_bytes());
        }
        Xoshiro256PlusPlus::from_seed(bytes)
    }
}

/// SplitMix64's output function (Steele, Lea & Flood 2014): a bijective 64-bit mixer.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_differ_by_purpose_realization_and_key() {
        let draw = |s: Seeds, id| s.stream(id).next_u64();
        let a = Seeds::common(7, 0);
        assert_eq!(
            draw(a, STREAM_INITIAL),
            draw(Seeds::common(7, 0), STREAM_INITIAL)
        );
        assert_ne!(draw(a, STREAM_INITIAL), draw(a, STREAM_NOISE));
        assert_ne!(
            draw(a, STREAM_INITIAL),
            draw(Seeds::common(7, 1), STREAM_INITIAL)
        );
        assert_ne!(
            draw(a, STREAM_INITIAL),
            draw(Seeds::common(8, 0), STREAM_INITIAL)
        );
    }
}
