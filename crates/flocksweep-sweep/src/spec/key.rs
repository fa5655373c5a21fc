//! The job key type, apart from the jobs themselves so that the record table (which the spec
//! reads for `[refine]` criteria) does not depend on the spec.

/// A 128-bit job key, written as 32 hex digits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct JobKey(pub u128);

impl std::fmt::Display for JobKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:032x}", self.0)
    }
}

impl std::str::FromStr for JobKey {
    type Err = std::num::ParseIntError;
    fn from_str(s: &str) -> Result<JobKey, Self::Err> {
        u128::from_str_radix(s, 16).map(JobKey)
    }
}
