#!/usr/bin/env bash
# Trust under faults (issue 16), the parts that need more than `cargo test`:
#  1. real faults, as root: a small tmpfs that fills up during a sweep (exit 1 naming the
#     folder and the lack of space, no partial file, identical results after space is freed)
#     and a read-only folder (a read-only remount of a tmpfs: root ignores permission bits, so
#     chmod cannot make a folder read-only for it). These e2e tests skip themselves where
#     `mount -t tmpfs` is not permitted; FLOCKSWEEP_REAL_FAULTS=1 makes that a failure here.
#     Needs root with CAP_SYS_ADMIN (a privileged container, as CI's is).
#  2. memory flat in the job count: peak RSS of `flocksweep merge` (the streaming finalize) of
#     a finished sweep of JOBS tiny jobs (default 200,000; the issue's 10^6 with
#     FAULTS_CHECK_JOBS=1000000) must stay under 200 MB, and within 25 MB of the peak for
#     half the jobs.
# The soak (20 kills; FLOCKSWEEP_SOAK_KILLS=50 for the full one) and the generated-input tests
# (10,000 cases per target) run in `cargo test` itself.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
if [ "$(id -u)" != 0 ]; then
  echo "faults-check: must run as root (mount -t tmpfs)" >&2
  exit 1
fi
FLOCKSWEEP_REAL_FAULTS=1 cargo test --workspace --release --test e2e -- \
  faults::a_real_full_disk faults::a_read_only_output_folder

if [ ! -x /usr/bin/time ]; then
  apt-get update -qq && apt-get install -y -qq time >/dev/null
fi
# Peak RSS of `flocksweep merge` of a finished sweep of $1 tiny jobs, in KB.
merge_peak_kb() {
  local jobs=$1 side
  side=$(python3 -c "import math; print(math.isqrt($jobs))")
  cat > "$work/many-$jobs.toml" <<SPEC
version = 1
name = "many"
realizations = 1
[model]
n = 2
t_end = 0.01
[grid]
r = { linspace = [0.5, 4.0, $side] }
k = { linspace = [0.0, 1.8, $side] }
SPEC
  "$bin" sweep "$work/many-$jobs.toml" --out "$work/many-$jobs" --progress none --no-plot \
    --threads 2 >&2
  /usr/bin/time -f "%M" -o "$work/rss-$jobs" "$bin" merge "$work/many-$jobs" >&2
  echo "merge of $((side * side)) jobs: peak RSS $(($(cat "$work/rss-$jobs") / 1024)) MiB" >&2
  cat "$work/rss-$jobs"
}
jobs=${FAULTS_CHECK_JOBS:-200000}
bin=${CARGO_TARGET_DIR:-target}/release/flocksweep
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
small_kb=$(merge_peak_kb $((jobs / 2)))
peak_kb=$(merge_peak_kb "$jobs")
if [ "$peak_kb" -gt $((200 * 1000)) ]; then
  echo "faults-check: peak RSS over 200 MB" >&2
  exit 1
fi
# Flat in the job count: twice the jobs (both above the 65,536 records of a chunk) may not
# cost more than 25 MB more (what does
# grow is two bits a job and a few bytes a part).
if [ "$peak_kb" -gt $((small_kb + 25 * 1000)) ]; then
  echo "faults-check: peak RSS grows with the job count ($small_kb KB -> $peak_kb KB)" >&2
  exit 1
fi
echo "faults-check: passed"
