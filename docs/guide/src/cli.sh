#!/usr/bin/env bash
# The guide's command lines, run. Each `# --8<-- [start:NAME]` … `[end:NAME]` section is
# included verbatim in a page of docs/guide/ (`<!-- snippet: src/cli.sh:NAME -->`);
# `python3 scripts/docs_snippets.py --check` checks the pages against this file, and
# .ci/docs-check.sh runs it, so a command the guide shows is a command that works.
#
# Run it from a scratch directory with `flocksweep` on PATH (it writes results/ and sweeps/
# there, never into the repository):
#
#   mkdir -p /tmp/docs-try && cd /tmp/docs-try && PATH=$REPO/target/release:$PATH bash $REPO/docs/guide/src/cli.sh
#
# The presets it uses are copied from $REPO/sweeps/ (default: the repository holding this file)
# at reduced size (N = 20, t_end = 2), so the whole file runs in seconds; the guide's text
# gives the presets' real sizes.
set -euo pipefail
REPO=${REPO:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)}
command -v flocksweep >/dev/null || { echo "cli.sh: flocksweep is not on PATH" >&2; exit 2; }
if [ "$(pwd -P)" = "$(cd "$REPO" && pwd -P)" ]; then
    echo "cli.sh: run me from a scratch directory, not the repository (I write results/)" >&2
    exit 2
fi
if [ -e results ] && [ -n "$(ls -A results)" ]; then
    echo "cli.sh: $PWD/results/ is not empty; run me in an empty scratch directory" >&2
    exit 2
fi
step() { echo "== cli.sh: $*" >&2; }

mkdir -p sweeps
for preset in quick fig4_r fig5_k_r; do
    sed -e 's/^n = 100$/n = 20/' -e 's/^t_end = .*$/t_end = 2.0/' \
        "$REPO/sweeps/$preset.toml" > "sweeps/$preset.toml"
    grep -q '^n = 20$' "sweeps/$preset.toml" || { echo "cli.sh: $preset.toml: no n = 100 line" >&2; exit 1; }
done

step "a first sweep (specs.md)"
# --8<-- [start:sweep]
cat > small.toml <<'TOML'
version = 1
name = "small"
seed = 1
realizations = 2

[model]
n = 30
t_end = 5.0

[grid]
k = [0.2, 1.0]
r = { linspace = [1.0, 3.0, 3] }
TOML
flocksweep plan small.toml           # axes, jobs and the estimated cost, nothing run
flocksweep sweep small.toml          # results/small/: runs.parquet, summary.parquet, figures/
# --8<-- [end:sweep]
test -f results/small/runs.parquet && test -f results/small/summary.parquet

step "resume (resume.md)"
# --8<-- [start:resume]
flocksweep sweep small.toml          # again: every job is found done, nothing runs
flocksweep status results/small      # done/total, failed, last checkpoint, throughput
# --8<-- [end:resume]

step "the quick preset, reduced"
flocksweep sweep sweeps/quick.toml --progress none
test -f results/quick/summary.parquet

step "run (commands.md)"
# --8<-- [start:run]
flocksweep run --r 2.6 --k 5 --t-end 100 --record-every 100 --out results/fig3-r2.6
# --8<-- [end:run]
test -f results/fig3-r2.6/observables.json && test -f results/fig3-r2.6/states.parquet

step "replay (commands.md)"
# A job key to replay by: point 3's, read from a replay's record (runs.parquet's job_key).
flocksweep replay results/quick --point 3 --out key-probe > key-probe.json
JOB_KEY=$(sed -n 's/.*"job_key": *"\([0-9a-f]\{32\}\)".*/\1/p' key-probe.json)
test -n "$JOB_KEY"
# --8<-- [start:replay]
flocksweep replay results/quick --point 17 --realization 1 --record-every 100
flocksweep replay results/quick --key $JOB_KEY     # 32 hex digits: runs.parquet's job_key
flocksweep snapshot results/quick-replays/point-17-realization-1
# --8<-- [end:replay]
test -f results/quick-replays/point-17-realization-1/states.parquet

step "plot, snapshot, animate (commands.md)"
flocksweep sweep sweeps/fig4_r.toml --progress none --no-plot
# --8<-- [start:plot]
flocksweep plot results/quick                      # what the axes call for, into results/quick/figures/
flocksweep plot results/fig4_r --z theta_err,clusters --x r --series k
flocksweep snapshot results/fig3-r2.6 --graph      # agents coloured by cluster, proximity graph, λ2
flocksweep animate results/fig3-r2.6 --fps 15      # GIF of a run recorded with --record-every
# --8<-- [end:plot]

step "refinement (refinement.md)"
# --8<-- [start:refine]
cat > refine.toml <<'TOML'
version = 1
name = "refine"
realizations = 2

[model]
n = 20
t_end = 2.0

[grid]
k = { linspace = [0.0, 2.0, 9] }
r = { linspace = [0.5, 5.0, 9] }

[refine]
axes = ["k", "r"]
levels = 2
split = "as-needed"
[[refine.on]]
obs = "sync_fraction"
threshold = 0.5
TOML
flocksweep plan refine.toml          # level 0's jobs, the full mesh's, a boundary's cost
flocksweep sweep refine.toml         # level by level; results/refine/mesh.parquet after each
flocksweep plot results/refine --show computed
# --8<-- [end:refine]
test -f results/refine/mesh.parquet

step "shards and merge on one machine (cluster.md)"
# --8<-- [start:shards]
flocksweep sweep small.toml --shard 1/2 --out results/sharded   # on one machine ...
flocksweep sweep small.toml --shard 2/2 --out results/sharded   # ... and on another
flocksweep status results/sharded    # rows per shard
flocksweep merge results/sharded     # checks every job is there once; the final files
flocksweep plot results/sharded
# --8<-- [end:shards]
test -f results/sharded/summary.parquet

step "slurm scripts, not submitted (cluster.md)"
SCRATCH=$PWD/scratch   # on a cluster: your scratch space, seen by every node
mkdir -p "$SCRATCH"
# --8<-- [start:slurm]
flocksweep plan sweeps/fig5_k_r.toml --threads 4          # jobs and CPU-hours, to pick --time
flocksweep slurm sweeps/fig5_k_r.toml --tasks 50 --cpus-per-task 4 --time 2:00:00 \
    --partition short --out $SCRATCH/fig5
# --8<-- [end:slurm]
test -f "$SCRATCH/fig5/slurm/array.sbatch" && test -f "$SCRATCH/fig5/slurm/merge.sbatch"

step "all of cli.sh ran"
