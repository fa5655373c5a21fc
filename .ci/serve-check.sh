#!/usr/bin/env bash
# The browser test of `flocksweep serve` (issue 27): headless Chromium from Debian's
# `chromium` package, driven by Selenium through Debian's `chromedriver`, against a server on
# loopback (scripts/serve_browser.py says what it checks). Installs what it needs: the two
# Debian packages (apt-get, as root) and Selenium in a fresh venv. Screenshots are kept as CI
# artefacts in ci-artifacts/serve/ (or $SERVE_ARTIFACTS).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
fi
venv="$(mktemp -d)/venv"
trap 'rm -rf "$(dirname "$venv")"' EXIT
python3 -m venv "$venv"
"$venv/bin/pip" --disable-pip-version-check install --quiet selenium pyarrow
cargo build --release -q -p flocksweep
artifacts="${SERVE_ARTIFACTS:-ci-artifacts/serve}"
rm -rf "$artifacts"
"$venv/bin/python" scripts/serve_browser.py "${CARGO_TARGET_DIR:-target}/release/flocksweep" "$artifacts"
echo "serve-check: screenshots in $artifacts: $(ls "$artifacts" | tr '\n' ' ')"
