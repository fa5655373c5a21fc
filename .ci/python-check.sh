#!/usr/bin/env bash
# Loads a small sweep's runs.parquet and summary.parquet with pandas and polars (in a venv this
# script creates) and checks schema, row counts and summary statistics (scripts/check_parquet.py),
# then runs the dataframe example of scripts/, and scripts/bench_neighbours.py on a small sweep
# (the default neighbour search and all-pairs, shard by shard, must give the same values).
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${FLOCKSWEEP_VENV:-${TMPDIR:-/tmp}/flocksweep-ci-venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check pyarrow pandas polars matplotlib
bin="${CARGO_TARGET_DIR:-target}/release/flocksweep"
cargo build --release -q -p flocksweep
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
set +e
"$bin" sweep tests/data/python-check.toml --out "$work/sweep" --progress none --no-plot
code=$?
set -e
# The spec holds a case whose jobs fail on purpose: exit 3 (some jobs failed) is expected.
if [ "$code" -ne 3 ]; then
  echo "python-check: expected exit 3 from the sweep, got $code" >&2
  exit 1
fi
"$venv/bin/python" scripts/check_parquet.py "$work/sweep"
if [ -f scripts/dataframes.py ]; then
  MPLBACKEND=Agg "$venv/bin/python" scripts/dataframes.py "$work/sweep" --out "$work/heatmap.png"
  test -s "$work/heatmap.png"
fi
"$venv/bin/python" scripts/bench_neighbours.py tests/data/neighbours-check.toml --bin "$bin" \
  --shards 3 --work "$work/neighbours"
test -s "$work/neighbours/ratio.json"
echo "python-check: OK"
