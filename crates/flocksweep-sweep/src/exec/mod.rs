//! Running a sweep: a session (`session`: memory guard, folder, lock, execution, final files,
//! as every front end runs it), the runner on its rayon pool (`runner`) and what it reports
//! (`events`), a run's counts and the one estimate of time left (`progress`), whether a folder may be used for a spec (`resume`), what a job will need
//! before it runs (`estimate`) and what a sweep will cost (`cost`), the defaults every front end shares (`frontend`), and the Slurm scripts
//! that run a sweep's shards on a cluster (`slurm`).

pub mod cost;
pub mod estimate;
pub(crate) mod events;
pub mod frontend;
pub mod progress;
pub mod resume;
pub(crate) mod runner;
pub mod session;
pub mod slurm;
