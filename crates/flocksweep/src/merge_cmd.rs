//! `flocksweep merge`: the final files of a sharded folder, once every shard is done.

use std::path::PathBuf;
use std::time::SystemTime;

use anyhow::anyhow;
use clap::Args;
use flocksweep_model::Kernel;
use flocksweep_sweep::folder::finalize::{MergeError, RunInfo, merge as merge_folder};
use flocksweep_sweep::folder::store::StoreError;

use crate::exit::{self, bad};
use crate::tool_info;

use crate::sweep_cmd::load_spec;

/// Flags of `flocksweep merge`.
#[derive(Debug, Args)]
pub(crate) struct MergeArgs {
    /// A sweep output folder written by one or more shards.
    pub dir: PathBuf,
}

/// Runs `flocksweep merge`.
pub(crate) fn merge(args: MergeArgs) -> anyhow::Result<u8> {
    let spec = args.dir.join(flocksweep_sweep::folder::SPEC_FILE);
    if !spec.exists() {
        return Err(bad(anyhow!(
            "{}: not a sweep folder (no spec.toml)",
            args.dir.display()
        )));
    }
    let sweep = load_spec(&spec)?;
    let run = RunInfo {
        tool: tool_info(),
        threads: 0,
        kernel: Kernel::detect(),
        started: SystemTime::now(),
    };
    let merged = merge_folder(&sweep, &args.dir, &run, &|e| {
        if let Some(line) = e.describe() {
            eprintln!("{line}");
        }
    });
    let merged = match merged {
        Ok(m) => m,
        Err(MergeError::Locked(e)) => return Err(bad(e)),
        Err(MergeError::Store(e @ StoreError::ForeignPart { .. })) => {
            return Err(bad(anyhow!(e).context(format!(
                "{}: merge refused: parts/ holds a part of another sweep or engine",
                args.dir.display()
            ))));
        }
        Err(MergeError::Store(e)) => return Err(e.into()),
    };
    if let Some(p) = &merged.pending {
        eprintln!(
            "error: level {} of {} is not finished: {} of its {} jobs are missing, for example:",
            p.level, p.levels, p.outstanding, p.level_jobs
        );
        for job in &p.outstanding_sample {
            eprintln!(
                "  job {} (point {}, realization {}, key {})",
                job.index, job.point, job.realization, job.key
            );
        }
        eprintln!(
            "run level {} (`flocksweep sweep {}` there, or its shards) and merge again",
            p.level,
            spec.display()
        );
        return Ok(exit::JOBS_FAILED);
    }
    if !merged.written {
        eprintln!(
            "error: {} of {} jobs are missing, for example:",
            merged.total - merged.done,
            merged.total
        );
        for job in &merged.missing_sample {
            eprintln!(
                "  job {} (point {}, realization {}, key {})",
                job.index, job.point, job.realization, job.key
            );
        }
        eprintln!(
            "run the missing shards (or `flocksweep sweep {}` there) and merge again",
            spec.display()
        );
        return Ok(exit::JOBS_FAILED);
    }
    let failed = merged.failed;
    eprintln!(
        "merged {} jobs ({failed} failed) into {}",
        merged.done,
        args.dir.display()
    );
    Ok(if failed > 0 {
        exit::JOBS_FAILED
    } else {
        exit::OK
    })
}
