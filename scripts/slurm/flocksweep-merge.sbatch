#!/bin/bash
# Template of the flocksweep merge job: once every array task has exited 0, check that every
# job of the sweep is present exactly once and write runs.parquet and summary.parquet.
# Submit it after flocksweep-array.sbatch, depending on it:
#   sbatch --dependency=afterok:ARRAY_JOB_ID flocksweep-merge.sbatch
#SBATCH --job-name=flocksweep-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=0:30:00
#SBATCH --output=slurm-logs/%x-%j.out
##SBATCH --partition=PARTITION
##SBATCH --mem=4G

# The same output folder and binary as in flocksweep-array.sbatch.
OUT=/shared/path/results/NAME
FLOCKSWEEP=/path/to/flocksweep

# Exit 3: jobs are missing (the log lists some; nothing is written: submit the array again,
# then this job) or some jobs failed (the files are written and record them).
exec "$FLOCKSWEEP" merge "$OUT"
