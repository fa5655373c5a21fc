//! Jobs that integrate one trajectory: under common seeding, the jobs of one realization at
//! points that differ only in how a run is read (t_end, window, sample_every: the
//! [`ParamDef::reading`](flocksweep_model::params::ParamDef::reading) rows) take the same
//! steps from the same seeds, so one integration to the longest t_end serves them all
//! ([`flocksweep_model::run_readings`]). Under independent seeding every point has its own
//! seed, and no two jobs share.

use std::collections::HashMap;

use crate::spec::job::{Job, JobKey, trajectory_text};
use crate::spec::{Seeding, Sweep};

/// Which points of a sweep share their trajectories.
#[derive(Debug, Clone)]
pub struct Trajectories {
    /// Per point, the first point (in expansion order) with its trajectory; None when no two
    /// points share one.
    first_point: Option<Vec<u32>>,
}

impl Trajectories {
    /// The trajectories of `sweep`'s points.
    pub fn of(sweep: &Sweep) -> Trajectories {
        if sweep.seeding == Seeding::Independent {
            return Trajectories { first_point: None };
        }
        let mut seen: HashMap<String, u32> = HashMap::new();
        let first: Vec<u32> = (0..sweep.points.len())
            .map(|i| {
                let text = trajectory_text(&sweep.points.params(i));
                *seen.entry(text).or_insert(i as u32)
            })
            .collect();
        let shared = seen.len() < first.len();
        Trajectories {
            first_point: shared.then_some(first),
        }
    }

    /// The first point (in expansion order) whose jobs share their trajectories with those of
    /// point `point`, realization by realization (`point` itself when none does).
    pub fn first_point(&self, point: usize) -> usize {
        self.first_point
            .as_ref()
            .map_or(point, |first| first[point] as usize)
    }

    /// Whether any two jobs share a trajectory.
    pub fn any_shared(&self) -> bool {
        self.first_point.is_some()
    }

    /// The index of the first job of the trajectory of the job at `index` (itself when it
    /// shares none).
    pub fn leader(&self, sweep: &Sweep, index: u64) -> u64 {
        let r = sweep.realizations as u64;
        self.first_point((index / r) as usize) as u64 * r + index % r
    }

    /// The key that decides `job`'s shard: its trajectory's first job's, so that a shard
    /// holds whole trajectories. A job that shares none is sharded by its own key, as before
    /// trajectories were shared.
    pub fn owner_key(&self, sweep: &Sweep, job: &Job) -> JobKey {
        match self.leader(sweep, job.index) {
            i if i == job.index => job.key,
            i => sweep.job(i).key,
        }
    }

    /// `jobs` (indices) in groups that share a trajectory: each group in index order, the
    /// groups in the order of their first jobs.
    pub fn group(&self, sweep: &Sweep, jobs: &[u64]) -> Vec<Vec<u64>> {
        if self.first_point.is_none() {
            return jobs.iter().map(|&i| vec![i]).collect();
        }
        let mut at: HashMap<u64, usize> = HashMap::new();
        let mut out: Vec<Vec<u64>> = Vec::new();
        let mut sorted = jobs.to_vec();
        sorted.sort_unstable();
        for i in sorted {
            let g = *at.entry(self.leader(sweep, i)).or_insert_with(|| {
                out.push(Vec::new());
                out.len() - 1
            });
            out[g].push(i);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(text: &str) -> Sweep {
        Sweep::from_str(text, "t.toml").unwrap()
    }

    #[test]
    fn jobs_differing_in_t_end_and_window_share_and_nothing_else_does() {
        let s = sweep(
            "version = 1\nname = \"t\"\nrealizations = 2\n[grid]\nk = [0.5, 1.0]\nt_end = [2.0, 4.0]\nwindow = [0.05, 0.5]\n",
        );
        let t = Trajectories::of(&s);
        assert!(t.any_shared());
        let all: Vec<u64> = (0..s.job_count()).collect();
        let groups = t.group(&s, &all);
        // 2 K × 2 realizations, each read at 2 t_end × 2 windows.
        assert_eq!(groups.len(), 4);
        for g in &groups {
            assert_eq!(g.len(), 4);
            let jobs: Vec<Job> = g.iter().map(|&i| s.job(i)).collect();
            let p0 = s.points.params(jobs[0].point as usize);
            for j in &jobs {
                let p = s.points.params(j.point as usize);
                assert!(p.same_trajectory(&p0) && j.realization == jobs[0].realization);
                assert_eq!(j.seeds(), jobs[0].seeds());
                assert_eq!(t.owner_key(&s, j), jobs[0].key);
            }
        }
        // Independent seeding gives every point its own seed: nothing is shared.
        let apart = sweep(
            "version = 1\nname = \"t\"\nrealizations = 2\nseeding = \"independent\"\n[grid]\nt_end = [2.0, 4.0]\n",
        );
        let t = Trajectories::of(&apart);
        assert!(!t.any_shared());
        let job = apart.job(3);
        assert_eq!(t.owner_key(&apart, &job), job.key);
        // A sweep with no reading axis: one job per trajectory, sharded by its own key.
        let plain = sweep("version = 1\nname = \"t\"\nrealizations = 1\n[grid]\nk = [0.5, 1.0]\n");
        assert!(!Trajectories::of(&plain).any_shared());
        assert_eq!(Trajectories::of(&plain).group(&plain, &[1, 0]), [[1], [0]]);
    }
}
