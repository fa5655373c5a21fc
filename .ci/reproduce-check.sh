#!/usr/bin/env bash
# The report's pipeline end to end: `scripts/reproduce.py --quick --checks` (every preset and run of
# docs/REPRODUCTION.md at reduced sizes, every figure, the numbers file, the report) into a
# scratch folder, then checks that the report it wrote has every figure it names and no
# unfilled placeholder, that docs/ was not touched, and that the committed docs/REPRODUCTION.md
# is exactly what the template renders from the committed docs/reproduction.json, whose
# figures are all committed, and whose headings the other docs' links name.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${FLOCKSWEEP_VENV:-${TMPDIR:-/tmp}/flocksweep-ci-venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check pyarrow
bin="${CARGO_TARGET_DIR:-target}/release/flocksweep"
cargo build --release -q -p flocksweep
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# The machinery's own tests (standard library only).
(cd scripts && python3 -m unittest reproduction.test_reproduction)
before="$(git status --porcelain docs)"
time "$venv/bin/python" scripts/reproduce.py --quick --checks --out "$work/quick" --bin "$bin"
report="$work/quick/docs/REPRODUCTION.md"
test -s "$report"
test -s "$work/quick/docs/reproduction.json"
if grep -n '{{' "$report"; then
  echo "reproduce-check: unfilled placeholders in $report" >&2
  exit 1
fi
missing=0
for fig in $(grep -o '(figures/[^)]*)' "$report" | tr -d '()' | sort -u); do
  if [ ! -s "$work/quick/docs/$fig" ]; then
    echo "reproduce-check: $report names $fig, which was not drawn" >&2
    missing=1
  fi
done
[ "$missing" -eq 0 ]
if [ "$(git status --porcelain docs)" != "$before" ]; then
  echo "reproduce-check: --quick changed docs/" >&2
  exit 1
fi
# The committed report is the template rendered from the committed numbers, nothing typed.
mkdir -p "$work/render/docs"
cp docs/reproduction.json "$work/render/docs/"
"$venv/bin/python" scripts/reproduce.py --render-only --out "$work/render"
if ! diff -u docs/REPRODUCTION.md "$work/render/docs/REPRODUCTION.md"; then
  echo "reproduce-check: docs/REPRODUCTION.md is not the template rendered from docs/reproduction.json" >&2
  echo "  (rerun: python3 scripts/reproduce.py --render-only)" >&2
  exit 1
fi
for fig in $(grep -o '(figures/[^)]*)' docs/REPRODUCTION.md | tr -d '()' | sort -u); do
  test -s "docs/$fig" || { echo "reproduce-check: docs/REPRODUCTION.md names missing docs/$fig" >&2; exit 1; }
done
# Every link into the report from the other docs names one of its headings.
python3 scripts/reproduction/anchors.py .
echo "reproduce-check: ok"
