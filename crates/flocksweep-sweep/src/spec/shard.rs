//! Shards: a deterministic share of a sweep's jobs, decided by the job key alone.

use crate::spec::job::JobKey;

/// Shard `index` (counted from 1) of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based index.
    pub index: u32,
    /// Number of shards.
    pub count: u32,
}

impl Shard {
    /// The whole sweep.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `I/N` with 1 ≤ I ≤ N.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let err = || format!("{text:?}: expected I/N with 1 <= I <= N, e.g. 2/8");
        let (i, n) = text.split_once('/').ok_or_else(err)?;
        let (index, count) = (
            i.trim().parse::<u32>().map_err(|_| err())?,
            n.trim().parse::<u32>().map_err(|_| err())?,
        );
        if index == 0 || count == 0 || index > count {
            return Err(err());
        }
        Ok(Shard { index, count })
    }

    /// Whether this is the whole sweep.
    pub fn is_whole(&self) -> bool {
        self.count == 1
    }

    /// Whether the job with `key` belongs to this shard: the key (a hash) modulo the count,
    /// which spreads every region of the grid, and so its cost, evenly over the shards.
    pub fn owns(&self, key: &JobKey) -> bool {
        self.count == 1 || (key.0 % self.count as u128) as u32 == self.index - 1
    }

    /// The tag in this shard's checkpoint file names.
    pub fn tag(&self) -> String {
        if self.is_whole() {
            "all".to_string()
        } else {
            format!("s{:04}of{:04}", self.index, self.count)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_keys() {
        let shards: Vec<Shard> = (1..=4).map(|i| Shard { index: i, count: 4 }).collect();
        let mut counts = [0; 4];
        for k in 0..4000u128 {
            let key = JobKey(k.wrapping_mul(0x9e37_79b9_7f4a_7c15_f39c_c060_5ced_c835));
            let owners: Vec<usize> = (0..4).filter(|&s| shards[s].owns(&key)).collect();
            assert_eq!(owners.len(), 1);
            counts[owners[0]] += 1;
        }
        assert!(counts.iter().all(|&c| c > 900), "{counts:?}");
        assert_eq!(Shard::parse("2/8"), Ok(Shard { index: 2, count: 8 }));
        for bad in ["0/3", "4/3", "x", "1/0", "1/"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }
}
