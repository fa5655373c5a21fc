#!/usr/bin/env bash
# A real one-node Slurm cluster on localhost runs a small sweep through
# `flocksweep slurm --submit` (a 4-task array and its dependent merge job); the merged
# runs.parquet and summary.parquet must equal a single-process run value for value.
#
# Needs root and Debian (apt-get installs slurmctld, slurmd, slurm-client and munge when they
# are missing). Starts munged (unless one already answers), slurmctld and slurmd as background
# daemons, and stops the ones it started by PID on exit. Slurm's ports 6817/6818 are fixed: one
# such cluster per machine. Facts behind the configuration: shared/slurm/README.md.
#
# Environment: FLOCKSWEEP (a built binary; default: cargo build --release -p flocksweep, in
# $CARGO_TARGET_DIR or target/), SLURM_CHECK_TIMEOUT (seconds to wait for the jobs, default
# 300), FLOCKSWEEP_VENV (a Python virtual environment with pyarrow; default
# ${TMPDIR:-/tmp}/flocksweep-ci-venv, shared with .ci/python-check.sh; created when missing).
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
timeout_s=${SLURM_CHECK_TIMEOUT:-300}
venv=${FLOCKSWEEP_VENV:-${TMPDIR:-/tmp}/flocksweep-ci-venv}
state=/var/spool/slurm-ci   # controller state and slurmd spool: reset on every run
logs=/var/log/slurm-ci      # daemon logs: reset on every run
pids=/run/slurm-ci          # PID files of the daemons this script started
conf=/etc/slurm/slurm.conf
marker="# written by flocksweep .ci/slurm-check.sh"
started=$(date +%s)
work=""
passed=0
array_id=""
merge_id=""

say() { echo "slurm-check: $*"; }
die() {
    say "$*" >&2
    exit 1
}

# Stops the daemon whose PID file is $1 if it still runs the program $2 (PID files outlive
# the daemons they name, and a PID can be reused).
stop_daemon() {
    local file=$1 name=$2 pid comm
    [ -f "$file" ] || return 0
    pid=$(tr -dc 0-9 <"$file")
    rm -f "$file"
    [ -n "$pid" ] && [ -r "/proc/$pid/comm" ] || return 0
    comm=$(cat "/proc/$pid/comm" 2>/dev/null || true)
    [ "$comm" = "$name" ] || return 0
    kill -TERM "$pid" 2>/dev/null || return 0
    for _ in $(seq 1 50); do
        # Gone, or a zombie waiting for its parent: either way it has stopped.
        if [ ! -r "/proc/$pid/stat" ] || [ "$(awk '{print $3}' "/proc/$pid/stat" 2>/dev/null)" = Z ]; then
            return 0
        fi
        sleep 0.1
    done
    say "$name ($pid) ignored SIGTERM; killing it"
    kill -KILL "$pid" 2>/dev/null || true
}

stop_all() {
    stop_daemon "$pids/slurmd.pid" slurmd
    stop_daemon "$pids/slurmctld.pid" slurmctld
    stop_daemon "$pids/munged.pid" munged
}

cleanup() {
    local rc=$?
    trap - EXIT
    set +e
    if [ "$passed" != 1 ]; then
        if [ -n "$array_id$merge_id" ] && command -v scancel >/dev/null; then
            timeout 10 scancel $array_id $merge_id 2>/dev/null
            sleep 1
        fi
        for f in "$logs"/slurmctld.log "$logs"/slurmd.log "$work"/sharded/slurm/logs/*.out; do
            [ -f "$f" ] || continue
            echo "----- $f (last 40 lines)"
            tail -n 40 "$f"
        done
    fi
    stop_all
    if [ -f "$conf.before-slurm-ci" ]; then
        mv -f "$conf.before-slurm-ci" "$conf"
    fi
    if [ "$passed" = 1 ]; then
        [ -n "$work" ] && rm -rf "$work"
        say "PASS ($(($(date +%s) - started)) s)"
    else
        [ -n "$work" ] && say "kept the files in $work"
        say "FAIL ($(($(date +%s) - started)) s)"
        [ "$rc" = 0 ] && rc=1
    fi
    exit "$rc"
}
trap cleanup EXIT

[ "$(id -u)" = 0 ] || die "needs root (it installs packages and starts the Slurm daemons)"

# 1. Packages.
if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v sbatch >/dev/null &&
    command -v munged >/dev/null; then
    say "slurm and munge are installed"
else
    say "installing slurm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    # The packages try to start their services through systemd, which is absent: harmless.
    apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null ||
        command -v slurmctld >/dev/null || die "apt-get install of slurm failed"
fi
if [ ! -s /etc/munge/munge.key ]; then
    say "creating the munge key"
    if command -v mungekey >/dev/null; then
        mungekey --create --force
    else
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown munge: /etc/munge/munge.key
    chmod 0400 /etc/munge/munge.key
fi

# 2. Daemons left by an earlier run that died, then fresh state.
stop_all
rm -rf "$state" "$logs"
mkdir -p "$state/ctld" "$state/d" "$logs" "$pids" /etc/slurm

host=$(hostname -s)
if [ -f "$conf" ] && ! grep -qF "$marker" "$conf"; then
    mv "$conf" "$conf.before-slurm-ci"
fi
cat >"$conf" <<EOF
$marker
ClusterName=flocksweep-ci
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SchedulerParameters=batch_sched_delay=0,sched_min_interval=100000
MinJobAge=3600
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/d
SlurmctldPidFile=$pids/slurmctld.pid
SlurmdPidFile=$pids/slurmd.pid
SlurmctldLogFile=$logs/slurmctld.log
SlurmdLogFile=$logs/slurmd.log
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=4000 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF

# 3. Start munged (unless one already answers), slurmctld, slurmd.
if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    say "using the munged that is already running"
else
    mkdir -p /run/munge
    chown munge: /run/munge
    rm -f /run/munge/munged.pid
    runuser -u munge -- munged
    for _ in $(seq 1 50); do
        [ -s /run/munge/munged.pid ] && break
        sleep 0.1
    done
    cp /run/munge/munged.pid "$pids/munged.pid"
    munge -n | unmunge >/dev/null || die "munged does not answer"
fi
slurmctld
for _ in $(seq 1 50); do
    [ -s "$pids/slurmctld.pid" ] && break
    sleep 0.1
done
slurmd
node_state=""
for _ in $(seq 1 120); do
    node_state=$(sinfo -h -o %T 2>/dev/null | head -n 1 || true)
    case $node_state in
    idle) break ;;
    drain* | down* | fail*) scontrol update nodename="$host" state=resume 2>/dev/null || true ;;
    esac
    sleep 0.25
done
[ "$node_state" = idle ] || die "the node is not idle after 30 s (sinfo says ${node_state:-nothing})"
say "slurm is up on $host ($(nproc) CPUs)"

# 4. The binary and a small spec: 3 r × 2 K × 2 realizations = 12 jobs.
if [ -n "${FLOCKSWEEP:-}" ]; then
    bin=$FLOCKSWEEP
else
    (cd "$root" && cargo build --release -q -p flocksweep)
    bin=${CARGO_TARGET_DIR:-$root/target}/release/flocksweep
    case $bin in /*) ;; *) bin=$root/$bin ;; esac
fi
[ -x "$bin" ] || die "no flocksweep binary at $bin"
work=$(mktemp -d /tmp/flocksweep-slurm-ci.XXXXXX)
cat >"$work/spec.toml" <<'EOF'
version = 1
name = "slurm-ci"
description = "a small sweep for the Slurm check"
seed = 7
realizations = 2

[model]
n = 30
t_end = 5.0

[grid]
r = [1.0, 2.0, 3.0]
k = [0.5, 1.0]
EOF
# Nothing of an enclosing Slurm job may leak into the runs below.
unset SLURM_ARRAY_TASK_ID SLURM_ARRAY_TASK_COUNT SLURM_ARRAY_TASK_MIN SLURM_ARRAY_TASK_MAX \
    SLURM_CPUS_PER_TASK SLURM_JOB_ID

# 5. Submit the array and the merge through flocksweep.
"$bin" slurm "$work/spec.toml" --tasks 4 --out "$work/sharded" --time 10:00 --submit \
    >"$work/submit.out"
cat "$work/submit.out"
array_id=$(awk '$1 == "array" {print $2}' "$work/submit.out")
merge_id=$(awk '$1 == "merge" {print $2}' "$work/submit.out")
[ -n "$array_id" ] && [ -n "$merge_id" ] || die "flocksweep slurm printed no job ids"

# 6. Poll (not sbatch --wait, which can hang) until the merge job ends.
field() { sed -n "s/.* $1=\([^ ]*\).*/\1/p"; }
deadline=$(($(date +%s) + timeout_s))
merge_state=""
while :; do
    line=$(scontrol -o show job "$merge_id" 2>/dev/null || true)
    merge_state=$(echo "$line" | field JobState)
    reason=$(echo "$line" | field Reason)
    case $merge_state in
    COMPLETED) break ;;
    FAILED | CANCELLED* | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | BOOT_FAIL | DEADLINE | PREEMPTED)
        die "merge job $merge_id ended $merge_state" ;;
    esac
    [ "$reason" = DependencyNeverSatisfied ] && die "an array task failed: the merge can never run"
    [ "$(date +%s)" -lt "$deadline" ] || die "timed out after ${timeout_s} s (merge job ${merge_state:-unknown})"
    sleep 0.5
done
say "merge job $merge_id COMPLETED after $(($(date +%s) - started)) s"

# Every array task must have completed with exit 0, and written its shard.
tasks=$(scontrol -o show job "$array_id" | grep -c "ArrayJobId=$array_id " || true)
bad=$(scontrol -o show job "$array_id" | grep -v "JobState=COMPLETED .*ExitCode=0:0" | grep -c . || true)
[ "$tasks" = 4 ] || die "expected 4 array tasks, scontrol shows $tasks"
[ "$bad" = 0 ] || die "$bad array tasks did not complete with exit 0"
for i in 1 2 3 4; do
    grep -q "shard $i/4 done" "$work"/sharded/slurm/logs/*.out || die "no array task finished shard $i/4"
done
for f in runs.parquet summary.parquet; do
    [ -s "$work/sharded/$f" ] || die "the merge wrote no $f"
done

# 7. The same spec in one process.
"$bin" sweep "$work/spec.toml" --out "$work/single" --threads 2 --progress none --no-plot

# 8. Value for value, ignoring wall_s (a timing) and the Parquet metadata.
if ! "$venv/bin/python" -c 'import pyarrow' 2>/dev/null; then
    say "creating $venv with pyarrow"
    [ -x "$venv/bin/python" ] || python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check pyarrow
fi
"$venv/bin/python" - "$work/sharded" "$work/single" <<'EOF'
import math
import sys

import pyarrow.parquet as pq

sharded, single = sys.argv[1], sys.argv[2]


def same(a, b):
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


for name, key, ignore in [("runs", "job_key", {"wall_s"}), ("summary", "point", set())]:
    a = pq.read_table(f"{sharded}/{name}.parquet")
    b = pq.read_table(f"{single}/{name}.parquet")
    if a.schema.remove_metadata() != b.schema.remove_metadata():
        sys.exit(f"{name}: the schemas differ:\n{a.schema}\n---\n{b.schema}")
    if a.num_rows != b.num_rows:
        sys.exit(f"{name}: {a.num_rows} rows sharded, {b.num_rows} in one process")
    a, b = a.sort_by(key), b.sort_by(key)
    compared = 0
    for col in a.column_names:
        if col in ignore:
            continue
        for row, (x, y) in enumerate(zip(a[col].to_pylist(), b[col].to_pylist())):
            if not same(x, y):
                sys.exit(f"{name}.{col}, row {row}: {x!r} sharded, {y!r} in one process")
            compared += 1
    print(f"slurm-check: {name}.parquet: {a.num_rows} rows, {compared} values identical")
EOF

# 9. A refining spec: level 0's array, then a planning job (afterok) that decides the next level
# and submits its array and planner, until every level is done and it writes the final files.
cat >"$work/refine.toml" <<'EOF2'
version = 1
name = "slurm-ci-refine"
description = "a small refining sweep for the Slurm check"
seed = 7
realizations = 2

[model]
n = 30
t_end = 5.0

[grid]
r = { linspace = [0.5, 5.0, 9] }
k = { linspace = [0.0, 2.0, 9] }

[refine]
levels = 2
[[refine.on]]
obs = "theta_err"
threshold = 1e-5
[[refine.on]]
obs = "clusters"
delta = 0.5
EOF2
"$bin" slurm "$work/refine.toml" --tasks 3 --out "$work/refined" --time 10:00 --submit \
    >"$work/refine-submit.out"
cat "$work/refine-submit.out"
array_id=$(awk '$1 == "array" {print $2}' "$work/refine-submit.out")
merge_id=$(awk '$1 == "plan" {print $2}' "$work/refine-submit.out")
[ -n "$array_id" ] && [ -n "$merge_id" ] || die "flocksweep slurm printed no array and plan job ids"
deadline=$(($(date +%s) + timeout_s))
# mesh.parquet alone is no end signal: a one-task level writes the diagram so far after it.
until grep -qs "merged every level" "$work"/refined/slurm/logs/*plan*.out; do
    if grep -l "error" "$work"/refined/slurm/logs/*plan*.out 2>/dev/null | grep -q .; then
        die "a planning job failed: $(cat "$work"/refined/slurm/logs/*plan*.out)"
    fi
    [ "$(date +%s)" -lt "$deadline" ] || die "timed out after ${timeout_s} s waiting for the refining sweep"
    sleep 0.5
done
plans=$(ls "$work"/refined/slurm/logs/*plan*.out | wc -l)
say "refining sweep done after $plans planning jobs ($(($(date +%s) - started)) s)"
[ "$plans" -ge 2 ] || die "expected a planning job after each level, found $plans"
"$bin" sweep "$work/refine.toml" --out "$work/refined-single" --threads 2 --progress none --no-plot
"$venv/bin/python" - "$work/refined" "$work/refined-single" <<'EOF2'
import math
import sys

import pyarrow.parquet as pq

sharded, single = sys.argv[1], sys.argv[2]
for name, key, ignore in [("runs", "job_key", {"wall_s"}), ("summary", "point", set()), ("mesh", "point", set())]:
    a = pq.read_table(f"{sharded}/{name}.parquet").sort_by(key)
    b = pq.read_table(f"{single}/{name}.parquet").sort_by(key)
    if a.num_rows != b.num_rows or a.column_names != b.column_names:
        sys.exit(f"refine {name}: {a.num_rows} rows on Slurm, {b.num_rows} in one process")
    for col in a.column_names:
        if col in ignore:
            continue
        for row, (x, y) in enumerate(zip(a[col].to_pylist(), b[col].to_pylist())):
            if not (x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))):
                sys.exit(f"refine {name}.{col}, row {row}: {x!r} on Slurm, {y!r} in one process")
    print(f"slurm-check: refine {name}.parquet: {a.num_rows} rows identical")
EOF2

passed=1
