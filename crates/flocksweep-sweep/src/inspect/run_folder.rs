//! A run folder: what `flocksweep run --out DIR` and a replay of a sweep's job
//! ([`crate::inspect::replay`]) write, `observables.json` (the record of the run) and `states.parquet`
//! (its recorded states). Both front ends write it through [`RunFolder`], so the files are the
//! same whichever made them.

use std::io::Write;
use std::path::{Path, PathBuf};

use flocksweep_model::{Event, Observables, Params, RunError, RunOptions, Seeds, run};
use serde_json::{Map, Value};
use thiserror::Error;

use crate::folder::states::StatesWriter;
use crate::folder::store::{StoreError, atomic_write};

/// The record of the run in a run folder.
pub const OBSERVABLES_FILE: &str = "observables.json";

/// The recorded states in a run folder.
pub const STATES_FILE: &str = "states.parquet";

/// The tool that wrote a file, as `flocksweep.tool` names it in `states.parquet`: the
/// binary's words (`flocksweep <version>`), the version being the workspace's.
pub fn tool_name() -> String {
    format!("flocksweep {}", env!("CARGO_PKG_VERSION"))
}

/// A run folder that cannot be used. The messages name the folder and no flag: the front
/// ends add theirs (`--force`, `force=True`) to [`RunFolderError::Occupied`].
#[derive(Debug, Error)]
pub enum RunFolderError {
    /// The folder holds an earlier run's `observables.json` or `states.parquet`.
    #[error("{}: holds results of an earlier run", dir.display())]
    Occupied {
        /// The folder.
        dir: PathBuf,
    },
    /// The path exists and is a file.
    #[error("{}: exists and is not a folder", dir.display())]
    NotAFolder {
        /// The path.
        dir: PathBuf,
    },
    /// The folder cannot be made.
    #[error("{}: cannot create the output folder", dir.display())]
    Create {
        /// The folder.
        dir: PathBuf,
        /// Why not.
        source: std::io::Error,
    },
    /// `states.parquet` cannot be started.
    #[error(transparent)]
    States(StoreError),
}

/// A run folder made ready for one run: created, checked, its `states.parquet` begun (under
/// a temporary name, moved into place when the run has ended).
pub struct RunFolder {
    dir: PathBuf,
    states: StatesWriter,
}

impl RunFolder {
    /// Makes `dir` ready for a run with time step `dt`, refused where an earlier run's
    /// results are there unless `force` (they are then replaced once the new ones are
    /// written). `metadata` goes into `states.parquet`'s footer. Nothing is written when this
    /// fails, beyond the folder itself.
    pub fn create(
        dir: &Path,
        force: bool,
        dt: f64,
        metadata: &[(String, String)],
    ) -> Result<RunFolder, RunFolderError> {
        let exists = |name| dir.join(name).exists();
        if !force && (exists(OBSERVABLES_FILE) || exists(STATES_FILE)) {
            return Err(RunFolderError::Occupied {
                dir: dir.to_path_buf(),
            });
        }
        if dir.exists() && !dir.is_dir() {
            return Err(RunFolderError::NotAFolder {
                dir: dir.to_path_buf(),
            });
        }
        std::fs::create_dir_all(dir).map_err(|source| RunFolderError::Create {
            dir: dir.to_path_buf(),
            source,
        })?;
        let states = StatesWriter::create(&dir.join(STATES_FILE), dt, metadata)
            .map_err(RunFolderError::States)?;
        Ok(RunFolder {
            dir: dir.to_path_buf(),
            states,
        })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Runs the model, streaming each recorded state to `states.parquet`, which is then moved
    /// into place; `on_progress(step, steps)` every 1024 steps and at the end. The outer error
    /// is a file that could not be written; the inner result is the run's.
    pub fn run(
        mut self,
        params: &Params,
        seeds: &Seeds,
        options: RunOptions,
        on_progress: &mut dyn FnMut(u64, u64),
    ) -> Result<(RunWritten, Result<Observables, RunError>), StoreError> {
        let mut write_error = None;
        let result = run(params, seeds, options, &mut |event| match event {
            Event::State { step, state } => {
                if write_error.is_none()
                    && let Err(e) = self.states.write(step, state)
                {
                    write_error = Some(e);
                }
            }
            Event::Progress { step, steps } => on_progress(step, steps),
        });
        if let Some(e) = write_error {
            return Err(e);
        }
        self.states.finish()?;
        Ok((RunWritten { dir: self.dir }, result))
    }
}

/// A run folder whose run has ended and whose `states.parquet` is in place: what is left is
/// its record.
pub struct RunWritten {
    dir: PathBuf,
}

impl RunWritten {
    /// Writes `record` to `observables.json` (pretty-printed, atomically) and returns it as
    /// the one line of JSON that the command line prints.
    pub fn write_record(self, record: Map<String, Value>) -> Result<String, StoreError> {
        let path = self.dir.join(OBSERVABLES_FILE);
        let line = serde_json::to_string(&Value::Object(record.clone())).expect("JSON");
        atomic_write(&path, |f| {
            let text = serde_json::to_string_pretty(&Value::Object(record)).expect("JSON");
            f.write_all(format!("{text}\n").as_bytes())
                .map_err(|source| StoreError::Io {
                    path: path.clone(),
                    error: source,
                })
        })?;
        Ok(line)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flocksweep_model::Kernel;

    #[test]
    fn a_folder_with_results_is_refused_unless_forced_and_a_file_always() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        let p = Params {
            n_agents: 8,
            t_end: 0.5,
            ..Params::paper_defaults()
        };
        let folder = RunFolder::create(&dir, false, p.dt, &[]).unwrap();
        let seeds = Seeds::common(1, 0);
        let options = RunOptions::new(Kernel::Portable);
        let (written, result) = folder.run(&p, &seeds, options, &mut |_, _| {}).unwrap();
        assert!(result.is_ok());
        let line = written.write_record(Map::new()).unwrap();
        assert_eq!(line, "{}");
        assert!(dir.join(STATES_FILE).is_file() && dir.join(OBSERVABLES_FILE).is_file());
        let refused = RunFolder::create(&dir, false, p.dt, &[]).err().unwrap();
        assert!(
            matches!(refused, RunFolderError::Occupied { .. }),
            "{refused}"
        );
        assert!(RunFolder::create(&dir, true, p.dt, &[]).is_ok());
        let file = dir.join(OBSERVABLES_FILE);
        let not_dir = RunFolder::create(&file, true, p.dt, &[]).err().unwrap();
        assert_eq!(
            not_dir.to_string(),
            format!("{}: exists and is not a folder", file.display())
        );
    }
}
