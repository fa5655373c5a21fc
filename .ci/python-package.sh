#!/usr/bin/env bash
# The Python package (issues 15 and 37):
#  1. after `cargo build --release`, `pip install ./python` compiles at most the extension
#     crate (maturin reuses the workspace's build: .cargo/config.toml, crates/flocksweep-py);
#  2. `maturin build --release` makes a wheel, which installs into a fresh venv whose PATH has
#     no cargo or rustc, and the package's tests (python/tests, xarray installed so that the
#     to_xarray tests run), the guide's Python snippets and the example notebook pass there.
# Uses target/release/flocksweep for the CLI comparisons.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
pipq() { "$@" --disable-pip-version-check --quiet; }

cargo build --release -q

# 1. pip install ./python over the release build: cargo's own lines say what it compiled.
python3 -m venv "$work/dev"
pipq "$work/dev/bin/pip" install numpy pyarrow
start=$(date +%s)
"$work/dev/bin/pip" install --disable-pip-version-check -v ./python > "$work/pip.log" 2>&1 \
  || { tail -40 "$work/pip.log"; exit 1; }
took=$(( $(date +%s) - start ))
compiled=$( (grep -oE 'Compiling [a-z0-9_-]+ v' "$work/pip.log" || true) | awk '{print $2}' | sort -u | tr '\n' ' ')
echo "python-package: pip install ./python took $took s; cargo compiled: ${compiled:-nothing}"
for crate in $compiled; do
  if [ "$crate" != "flocksweep-py" ]; then
    echo "python-package: pip rebuilt $crate: the extension's features or pyo3's settings differ from the workspace build's" >&2
    exit 1
  fi
done

# 2. The wheel, as the guide builds it, installed where there is no Rust toolchain.
pipq "$work/dev/bin/pip" install "maturin>=1.9,<2"
(cd python && "$work/dev/bin/maturin" build --release --quiet -o "$work/dist")
wheel=$(ls "$work"/dist/flocksweep-*.whl)
echo "python-package: built $(basename "$wheel")"
no_rust=$(python3 -c '
import os
print(os.pathsep.join(p for p in os.environ["PATH"].split(os.pathsep)
                      if not any(os.path.exists(os.path.join(p, t)) for t in ("cargo", "rustc"))))')
python3 -m venv "$work/wheel"
export PATH="$no_rust"
if command -v cargo >/dev/null || command -v rustc >/dev/null; then
  echo "python-package: cargo is still on PATH" >&2
  exit 1
fi
pipq "$work/wheel/bin/pip" install "$wheel" pytest pandas polars matplotlib tqdm xarray nbclient nbformat ipykernel
export FLOCKSWEEP_BIN="$root/${CARGO_TARGET_DIR:-target}/release/flocksweep"
# Run from outside the checkout so that `import flocksweep` is the installed wheel.
cd "$work"
"$work/wheel/bin/python" -c 'import flocksweep, sys; print("python-package: import flocksweep from", flocksweep.__file__)'
"$work/wheel/bin/python" -m pytest -q -p no:cacheprovider "$root/python/tests"
# The guide's Python snippets (docs/guide/src/python.py), run as the guide shows them.
MPLBACKEND=Agg "$work/wheel/bin/python" "$root/docs/guide/src/python.py"
MPLBACKEND=Agg "$work/wheel/bin/python" - "$root/examples/phase_diagram.ipynb" <<'PY'
import sys
import nbformat
from nbclient import NotebookClient

nb = nbformat.read(sys.argv[1], as_version=4)
NotebookClient(nb, timeout=300, kernel_name="python3").execute()
print(f"python-package: {sys.argv[1]} executed ({len(nb.cells)} cells)")
PY
echo "python-package: OK"
