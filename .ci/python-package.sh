#!/usr/bin/env bash
# The Python package (issue 15): a fresh venv, `pip install ./python` (maturin builds the
# extension crate crates/flocksweep-py), pytest python/tests/ (xarray installed, so that the
# to_xarray tests run), then the example notebook executed with nbclient. Uses
# target/release/flocksweep for the CLI comparisons.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="$(mktemp -d)/venv"
work="$(mktemp -d)"
trap 'rm -rf "$work" "$(dirname "$venv")"' EXIT
python3 -m venv "$venv"
pip() { "$venv/bin/pip" --disable-pip-version-check "$@"; }
pip install --quiet pytest numpy pandas polars pyarrow matplotlib tqdm xarray nbclient nbformat ipykernel
cargo build --release -q -p flocksweep
start=$(date +%s)
pip install --quiet ./python
echo "python-package: pip install ./python took $(( $(date +%s) - start )) s"
export FLOCKSWEEP_BIN="$PWD/${CARGO_TARGET_DIR:-target}/release/flocksweep"
# Run from outside the checkout so that `import flocksweep` is the installed package.
(cd "$work" && "$venv/bin/python" -m pytest -q -p no:cacheprovider "$OLDPWD/python/tests")
# The guide's Python snippets (docs/guide/src/python.py), run as the guide shows them.
(cd "$work" && MPLBACKEND=Agg "$venv/bin/python" "$OLDPWD/docs/guide/src/python.py")
(cd "$work" && MPLBACKEND=Agg "$venv/bin/python" - "$OLDPWD/examples/phase_diagram.ipynb" <<'PY'
import sys
import nbformat
from nbclient import NotebookClient

nb = nbformat.read(sys.argv[1], as_version=4)
NotebookClient(nb, timeout=300, kernel_name="python3").execute()
print(f"python-package: {sys.argv[1]} executed ({len(nb.cells)} cells)")
PY
)
echo "python-package: OK"
