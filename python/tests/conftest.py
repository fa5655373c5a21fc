"""Shared fixtures: the command-line binary to compare against, and small specs."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# 2 × 2 grid × 2 realizations = 8 jobs of N = 20 over 200 steps: well under a second.
SMALL_SPEC = """\
version = 1
name = "small"
description = "pytest: a tiny K–r grid"
seed = 7
realizations = 2

[model]
n = 20
l = 5.0
t_end = 2.0

[grid]
r = [1.0, 2.5]
k = [0.0, 1.0]
"""


def cli_binary() -> Path:
    """The `flocksweep` binary: $FLOCKSWEEP_BIN, else target/release/flocksweep (built by
    `cargo build --release` or `cargo test --workspace --release`)."""
    env = os.environ.get("FLOCKSWEEP_BIN")
    path = Path(env) if env else ROOT / "target" / "release" / "flocksweep"
    if not path.is_file():
        found = shutil.which("flocksweep")
        if found:
            return Path(found)
        pytest.fail(
            f"{path}: no flocksweep binary; run `cargo build --release` or set FLOCKSWEEP_BIN"
        )
    return path


@pytest.fixture(scope="session")
def cli():
    binary = cli_binary()

    def run(*args, check=True, env=None):
        full_env = dict(os.environ, **(env or {}))
        p = subprocess.run(
            [str(binary), *map(str, args)], capture_output=True, text=True, env=full_env
        )
        if check and p.returncode != 0:
            raise AssertionError(f"flocksweep {args} exited {p.returncode}: {p.stderr}")
        return p

    return run


@pytest.fixture
def small_spec(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL_SPEC)
    return path
