#!/bin/bash
# Template of a flocksweep Slurm array job: every array task runs one shard of a sweep.
# `flocksweep slurm SPEC --tasks N` writes this script (and the merge job) filled in; edit this
# one instead if you prefer. See scripts/slurm/README.md.
#
# Before submitting:
#   1. Set SPEC, OUT and FLOCKSWEEP below, and the #SBATCH lines (the --output folder must exist:
#      Slurm never starts a task whose log folder is missing).
#   2. Prepare the output folder once, so that the tasks do not race to create it:
#        mkdir -p "$OUT" && cp "$SPEC" "$OUT/spec.toml"
#   3. Submit this array and the merge job, which waits for it:
#        id=$(sbatch --parsable flocksweep-array.sbatch)
#        sbatch --dependency=afterok:${id%%;*} flocksweep-merge.sbatch
#
# N tasks are --array=0-(N-1); N may not exceed the cluster's MaxArraySize (see
# `scontrol show config | grep MaxArraySize`; 1001 by default), so each task runs many jobs.
#SBATCH --job-name=flocksweep
#SBATCH --array=0-99
#SBATCH --cpus-per-task=4
#SBATCH --time=2:00:00
#SBATCH --output=slurm-logs/%x-%A_%a.out
##SBATCH --partition=PARTITION
##SBATCH --mem=4G

# The sweep spec, the output folder (on a filesystem every node shares) and the binary.
SPEC=/path/to/sweep.toml
OUT=/shared/path/results/NAME
FLOCKSWEEP=/path/to/flocksweep

if [ ! -s "$OUT/spec.toml" ]; then
    echo "error: $OUT/spec.toml is missing: prepare the folder before submitting:" >&2
    echo "  mkdir -p '$OUT' && cp '$SPEC' '$OUT/spec.toml'" >&2
    exit 2
fi

# flocksweep takes the shard from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (or _MIN/_MAX)
# and its thread count from SLURM_CPUS_PER_TASK. Submitting the array again resumes: every task
# skips the jobs already saved in $OUT/parts/.

# scancel and the time limit send SIGTERM to flocksweep, which lets its running jobs finish and
# saves them; this trap keeps the shell waiting for that instead of dying first.
trap ':' TERM INT

"$FLOCKSWEEP" sweep "$SPEC" --out "$OUT" --progress counter --no-plot
rc=$?

# Exit codes: 0 done; 3 done, but some jobs failed; 2 bad input; 130 interrupted (saved).
# Failed jobs are recorded results (status column of runs.parquet), so 3 counts as success and
# the merge job (--dependency=afterok) runs. Any other non-zero code holds the merge back.
if [ "$rc" -eq 3 ]; then
    echo "flocksweep: some jobs of this shard failed; they are recorded (exit 3 reported as 0)" >&2
    exit 0
fi
exit "$rc"
