"""The flocksweep binary as the report uses it: sweeps, single runs, figures, and the tables they
write, read with pyarrow alone."""

from __future__ import annotations

import datetime
import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

from . import quick as quick_specs


def parquet():
    """pyarrow.parquet, imported when a table is first read, so that the report's machinery
    (and its tests) import without it."""
    import pyarrow.parquet as pq
    return pq


def find_binary(given: Path | None, root: Path) -> tuple[Path, str]:
    """The binary to use and how it was found: `--bin`, else built with cargo, else PATH."""
    if given is not None:
        if not given.is_file():
            sys.exit(f"error: --bin {given}: no such file")
        return given.resolve(), "given with --bin"
    if shutil.which("cargo"):
        print("building flocksweep (cargo build --release -p flocksweep) ...", flush=True)
        subprocess.run(["cargo", "build", "--release", "-p", "flocksweep"], cwd=root,
                       check=True)
        return root / "target" / "release" / "flocksweep", "built with cargo"
    found = shutil.which("flocksweep")
    if found:
        return Path(found), "found on PATH"
    sys.exit("error: no flocksweep binary: give --bin, install cargo to build it, or put "
             "flocksweep on PATH")


class Engine:
    """Runs the binary into `results` and copies figures into `figures`."""

    def __init__(self, binary: Path, results: Path, figures: Path, quick: bool,
                 threads: int | None):
        self.binary = binary
        self.results = results
        self.figures = figures
        self.quick = quick
        self.threads = threads
        self.sweep_log: dict = {}
        # The sweeps found finished, or begun, when this run first asked for them.
        self.found_finished: set[str] = set()
        self.found_started: set[str] = set()
        out = subprocess.run([str(binary), "--version"], capture_output=True, text=True,
                             check=True).stdout.strip()
        self.version = out
        # `flocksweep --version` says "flocksweep 0.1.0 (commit abc123def456)".
        self.commit = out.split("commit ")[-1].rstrip(")") if "commit " in out else ""
        self.cpu = ""
        figures.mkdir(parents=True, exist_ok=True)
        results.mkdir(parents=True, exist_ok=True)

    # -- sweeps ---------------------------------------------------------------------------

    def sweep(self, preset: str, spec: Path | None = None) -> Path:
        """Runs (or resumes) `sweeps/<preset>.toml` into results/<preset>/ and returns it; with
        `spec`, that spec file as it is (one this script wrote) under the name `preset`."""
        folder = self.results / preset
        if spec is None:
            spec = Path(__file__).resolve().parent.parent.parent / "sweeps" / f"{preset}.toml"
            if self.quick:
                spec = quick_specs.write_reduced(spec, self.results / "specs")
        if self.finished(folder, spec):
            # Rerunning would rewrite the final files (and their provenance) for nothing.
            print(f"   {preset}: finished, spec unchanged", flush=True)
            if preset not in self.sweep_log:
                self.found_finished.add(preset)
            self.sweep_log[preset] = self.provenance(folder)
            return folder
        if folder.exists():
            self.found_started.add(preset)
        cmd = [str(self.binary), "sweep", str(spec), "--out", str(folder), "--progress",
               "none", "--no-plot"]
        if self.threads:
            cmd += ["--threads", str(self.threads)]
        print(f"   {' '.join(cmd[1:])}", flush=True)
        done = subprocess.run(cmd)
        if done.returncode not in (0, 3):
            raise subprocess.CalledProcessError(done.returncode, cmd)
        self.sweep_log[preset] = self.provenance(folder)
        return folder

    @staticmethod
    def finished(folder: Path, spec: Path) -> bool:
        """Whether `folder` holds final files made from exactly this spec's text."""
        runs = folder / "runs.parquet"
        if not (runs.exists() and (folder / "summary.parquet").exists()):
            return False
        meta = parquet().ParquetFile(runs).metadata.metadata or {}
        return meta.get(b"flocksweep.spec", b"").decode() == spec.read_text()

    def provenance(self, folder: Path) -> dict:
        """Who made the folder's runs.parquet, when, and the jobs' own compute time."""
        meta = parquet().ParquetFile(folder / "runs.parquet").metadata.metadata or {}
        prov = json.loads(meta.get(b"flocksweep.provenance", b"{}"))
        runs = parquet().read_table(folder / "runs.parquet", columns=["wall_s", "status"])
        walls = runs.column("wall_s").to_pylist()
        failed = sum(s != "ok" for s in runs.column("status").to_pylist())
        started, finished = prov.get("started"), prov.get("finished")
        elapsed = None
        if started and finished:
            parse = datetime.datetime.fromisoformat
            elapsed = (parse(finished.replace("Z", "+00:00"))
                       - parse(started.replace("Z", "+00:00"))).total_seconds()
        if prov.get("git_commit"):
            self.commit = self.commit or prov["git_commit"]
        self.cpu = self.cpu or prov.get("cpu", "")
        return {
            "jobs": len(walls),
            "failed": failed,
            "job_cpu_s": round(sum(walls), 1),
            "elapsed_s": elapsed,
            "threads": prov.get("threads"),
            "commit": prov.get("git_commit"),
            "kernel": prov.get("kernel"),
            "engine": prov.get("engine"),
        }

    # -- single runs ----------------------------------------------------------------------

    def run(self, name: str, flags: list[str]) -> Path:
        """`flocksweep run FLAGS --out results/runs/<name>`, unless that folder already holds
        a finished run of the same flags (scaled down under --quick)."""
        if self.quick:
            flags = quick_specs.reduce_run_flags(flags)
        folder = self.results / "runs" / name
        stamp = folder / "reproduce-flags.json"
        if (folder / "observables.json").exists() and stamp.exists() \
                and json.loads(stamp.read_text()) == flags:
            return folder
        cmd = [str(self.binary), "run", *flags, "--out", str(folder), "--force"]
        print(f"   {' '.join(cmd[1:])}", flush=True)
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        stamp.write_text(json.dumps(flags))
        return folder

    # -- figures --------------------------------------------------------------------------

    def plot(self, folder: Path, name: str, flags: list[str]) -> str:
        """Draws one figure of a sweep with `flocksweep plot` and copies it to figures/NAME;
        returns the file name for the report."""
        scratch = folder.parent / ".reproduce-figures" / name
        shutil.rmtree(scratch, ignore_errors=True)
        cmd = [str(self.binary), "plot", str(folder), *flags, "--out", str(scratch)]
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        written = [Path(line) for line in out.splitlines() if line.endswith(".png")]
        if len(written) != 1:
            raise RuntimeError(f"{' '.join(cmd)} wrote {len(written)} PNG files, not 1")
        shutil.copyfile(written[0], self.figures / name)
        shutil.rmtree(scratch, ignore_errors=True)
        return name

    def snapshot(self, run_dir: Path, name: str, flags: list[str] | None = None) -> str:
        """Draws a run's agents with `flocksweep snapshot` into figures/NAME."""
        cmd = [str(self.binary), "snapshot", str(run_dir), *(flags or []), "--out",
               str(self.figures / name)]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        return name


# -- tables ---------------------------------------------------------------------------------

def rows(path: Path, columns: list[str] | None = None) -> list[dict]:
    """The rows of a Parquet file as dicts."""
    table = parquet().read_table(path, columns=columns)
    cols = table.to_pydict()
    n = table.num_rows
    return [{k: v[i] for k, v in cols.items()} for i in range(n)]


def observables(run_dir: Path) -> dict:
    """A single run's observables.json."""
    return json.loads((run_dir / "observables.json").read_text())


def final_headings(run_dir: Path) -> list[float]:
    """The headings of a run's last recorded state."""
    t = parquet().read_table(run_dir / "states.parquet", columns=["step", "theta"]).to_pydict()
    last = max(t["step"])
    return [th for s, th in zip(t["step"], t["theta"]) if s == last]


def final_positions(run_dir: Path) -> list[tuple[float, float]]:
    """The positions of a run's last recorded state."""
    t = parquet().read_table(run_dir / "states.parquet", columns=["step", "x", "y"]).to_pydict()
    last = max(t["step"])
    return [(x, y) for s, x, y in zip(t["step"], t["x"], t["y"]) if s == last]


def spec_of(folder: Path) -> dict:
    """The spec a sweep folder was run with."""
    return tomllib.loads((folder / "spec.toml").read_text())


def cpu_count() -> int:
    return os.cpu_count() or 1
