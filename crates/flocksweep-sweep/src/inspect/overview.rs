//! What a spec will compute, before anything runs: `flocksweep plan`'s first lines and the
//! Python package's `plan()`, computed once here from the axes (never point by point).

use flocksweep_model::params::ParamValue;

use crate::exec::estimate::{self, JobEstimate};
use crate::spec::{Seeding, Sweep};

/// One axis of a spec.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter.
    pub name: &'static str,
    /// Its distinct values, in the order the points first take them.
    pub values: Vec<ParamValue>,
    /// Its value at the first point.
    pub first: ParamValue,
    /// Its value at the last point.
    pub last: ParamValue,
}

/// A spec's overview.
#[derive(Debug, Clone, PartialEq)]
pub struct Overview {
    /// The sweep's name.
    pub name: String,
    /// Its description, trimmed.
    pub description: String,
    /// The axes, in expansion order (the last fastest).
    pub axes: Vec<Axis>,
    /// Grid points.
    pub points: usize,
    /// Cases (`[[cases]]`; 1 without them).
    pub cases: u32,
    /// Realizations per point.
    pub realizations: u32,
    /// How realizations are seeded.
    pub seeding: Seeding,
    /// The sweep's seed.
    pub seed: u64,
    /// Jobs: points × realizations.
    pub jobs: u64,
    /// The spec's hash.
    pub spec_hash: String,
    /// The job with the largest estimated peak memory.
    pub largest: Option<JobEstimate>,
}

impl Overview {
    /// The overview of `sweep`.
    pub fn of(sweep: &Sweep) -> Overview {
        let axes = sweep
            .axes
            .iter()
            .filter_map(|&name| {
                let all = sweep.points.values_of(name);
                let (first, last) = (*all.first()?, *all.last()?);
                let mut values: Vec<ParamValue> = Vec::new();
                for v in all {
                    if !values.contains(&v) {
                        values.push(v);
                    }
                }
                Some(Axis {
                    name,
                    values,
                    first,
                    last,
                })
            })
            .collect();
        Overview {
            name: sweep.name.clone(),
            description: sweep.description.trim().to_string(),
            axes,
            points: sweep.points.len(),
            cases: sweep.points.cases(),
            realizations: sweep.realizations,
            seeding: sweep.seeding,
            seed: sweep.seed,
            jobs: sweep.job_count(),
            spec_hash: sweep.spec_hash.clone(),
            largest: estimate::largest(sweep),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_axes_are_what_the_points_take_in_order() {
        let sweep = Sweep::from_str(
            r#"
            version = 1
            name = "o"
            description = "  two cases  "
            realizations = 3
            [grid]
            r = [2.0, 1.0]
            [[cases]]
            n = 10
            k = [0.5, 0.0]
            [[cases]]
            n = 20
            k = [1.0, 0.0]
            "#,
            "o.toml",
        )
        .unwrap();
        let o = Overview::of(&sweep);
        // Point by point, as `plan` walked them before: the reference.
        for axis in &o.axes {
            let def = flocksweep_model::params::param(axis.name).unwrap();
            let mut seen: Vec<ParamValue> = Vec::new();
            for p in sweep.points.iter() {
                let v = def.get(&p.params);
                if !seen.contains(&v) {
                    seen.push(v);
                }
            }
            assert_eq!(axis.values, seen, "{}", axis.name);
            assert_eq!(axis.first, def.get(&sweep.points.params(0)));
            let last = sweep.points.len() - 1;
            assert_eq!(axis.last, def.get(&sweep.points.params(last)));
        }
        let max_case = sweep.points.iter().map(|p| p.case).max().unwrap();
        assert_eq!(o.cases, max_case + 1);
        assert_eq!(o.cases, 2);
        assert_eq!(o.description, "two cases");
        assert_eq!(o.jobs, 3 * sweep.points.len() as u64);
        assert!(!o.axes.is_empty());
    }
}
