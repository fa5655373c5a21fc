#!/usr/bin/env bash
# The docs (issue 34, "docs in layers"): every relative link resolves, every included snippet
# equals its section of docs/guide/src/, and docs/guide/src/cli.sh runs against the release
# binary in a scratch folder. (docs/guide/src/python.py runs in .ci/python-package.sh, which
# has the package installed.)
set -euo pipefail
cd "$(dirname "$0")/.."

echo "docs-check: links"
python3 scripts/check_links.py

echo "docs-check: snippets"
python3 scripts/docs_snippets.py --check

echo "docs-check: docs/guide/src/cli.sh"
cargo build --release -q -p flocksweep
bin="$(cd "${CARGO_TARGET_DIR:-target}/release" && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
start=$(date +%s)
(cd "$work" && PATH="$bin:$PATH" REPO="$OLDPWD" bash "$OLDPWD/docs/guide/src/cli.sh")
echo "docs-check: cli.sh took $(( $(date +%s) - start )) s"
echo "docs-check: OK"
