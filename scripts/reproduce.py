#!/usr/bin/env python3
"""Regenerate docs/REPRODUCTION.md, its figures and every number in it, from the current engine.

    python3 scripts/reproduce.py                   # the paper-scale report (hours on 2 cores)
    python3 scripts/reproduce.py --quick           # the same pipeline at reduced sizes (minutes)
    python3 scripts/reproduce.py --render-only     # rewrite the report from its numbers file
    python3 scripts/reproduce.py --only fig2,fig3  # regenerate two sections, carry the rest

It runs every preset and single run the report uses with the `flocksweep` binary (resuming what
is already done: a finished sweep costs nothing), draws every figure with `flocksweep plot` and
`flocksweep snapshot`, writes every number of the report into a generated numbers file
(`reproduction.json`), and renders the report from `scripts/reproduction/REPRODUCTION.md.in`
and that file alone, so no number in the report is typed by hand.

Needs the `flocksweep` binary (`--bin`; else it builds it with cargo, else it takes the one on
PATH, and says which) and pyarrow. It does not need the Python package.

Paper scale writes sweeps to `results/<preset>/` and the report to `docs/`; `--out DIR` puts
both under DIR instead. `--quick` shrinks every preset (fewer grid values, realizations and
steps), writes to a scratch folder (`--out`, default `results/reproduce-quick/`) and never over
`docs/`: it checks the pipeline end to end, not the paper's numbers.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from reproduction import render, sections  # noqa: E402
from reproduction.engine import Engine, find_binary  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TEMPLATE = ROOT / "scripts" / "reproduction" / "REPRODUCTION.md.in"
BASELINE = ROOT / "scripts" / "reproduction" / "baseline.json"


def parse_args(argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog="reproduce.py",
        description="Regenerate docs/REPRODUCTION.md from the current engine.",
    )
    ap.add_argument("--quick", action="store_true",
                    help="reduced sizes, into a scratch folder (checks the pipeline)")
    ap.add_argument("--out", type=Path,
                    help="folder for results/ and docs/ [default: the repository; "
                         "with --quick: results/reproduce-quick]")
    ap.add_argument("--bin", type=Path, help="the flocksweep binary [default: build it with "
                                             "cargo, else flocksweep on PATH]")
    ap.add_argument("--threads", type=int, help="worker threads of each sweep [default: all]")
    ap.add_argument("--skip", default="", help="sections to leave out, comma-separated "
                                               f"({', '.join(sections.NAMES)})")
    ap.add_argument("--only", default="",
                    help="regenerate only these sections, comma-separated, and carry the "
                         "others' numbers over from the existing numbers file (the report "
                         "names each carried section and the commit that made it)")
    ap.add_argument("--render-only", action="store_true",
                    help="render the report from the existing numbers file; run nothing")
    args = ap.parse_args(argv)
    for flag in ("skip", "only"):
        names = [s for s in getattr(args, flag).split(",") if s]
        unknown = [s for s in names if s not in sections.NAMES]
        if unknown:
            ap.error(f"--{flag} {','.join(unknown)}: no such section (known: "
                     f"{', '.join(sections.NAMES)})")
        setattr(args, flag, names)
    if args.only and (args.skip or args.render_only):
        ap.error("--only: give it alone (not with --skip or --render-only)")
    if args.threads is not None and args.threads < 1:
        ap.error(f"--threads {args.threads}: give a whole number >= 1")
    if args.quick:
        out = (args.out or ROOT / "results" / "reproduce-quick").resolve()
        if out == ROOT.resolve() or (ROOT / "docs").resolve() in [out, *out.parents]:
            ap.error(f"--out {args.out}: --quick writes reduced-size results and never over "
                     "the repository's docs/; give a scratch folder")
        args.out = out
    else:
        args.out = (args.out or ROOT).resolve()
    return args


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    docs = args.out / "docs"
    numbers_path = docs / "reproduction.json"
    if args.render_only:
        if not numbers_path.exists():
            print(f"error: {numbers_path}: no numbers file to render from; run without "
                  "--render-only first", file=sys.stderr)
            return 2
        numbers = json.loads(numbers_path.read_text())
    else:
        binary, how = find_binary(args.bin, ROOT)
        engine = Engine(binary, args.out / "results", docs / "figures", args.quick,
                        args.threads)
        print(f"flocksweep: {binary} ({how}); {engine.version}", flush=True)
        earlier = None
        if args.only:
            if not numbers_path.exists():
                print(f"error: --only: {numbers_path}: no numbers file to carry the other "
                      "sections from; run without --only first", file=sys.stderr)
                return 2
            earlier = json.loads(numbers_path.read_text())
        numbers = run_sections(engine, args, earlier)
        docs.mkdir(parents=True, exist_ok=True)
        write_atomically(numbers_path, json.dumps(numbers, indent=1, sort_keys=True) + "\n")
        print(f"numbers: {numbers_path}")
        # Rendered from the file as written (its keys sorted), so that --render-only and the
        # CI check render the same report.
        numbers = json.loads(numbers_path.read_text())
    try:
        report = render.render(TEMPLATE.read_text(), numbers)
    except render.RenderError as e:
        print(f"error: {TEMPLATE}: {e}", file=sys.stderr)
        return 1
    if render.failed_claims(numbers):
        print("warning: " + render.failed_claims(numbers).replace("**", ""), file=sys.stderr)
    write_atomically(docs / "REPRODUCTION.md", report)
    print(f"report: {docs / 'REPRODUCTION.md'}")
    return 0


def run_sections(engine: Engine, args: argparse.Namespace, earlier: dict | None) -> dict:
    """Runs every section not skipped, in the report's order, and gathers their numbers; with
    `--only`, the other sections' numbers (and their sweeps' provenance) come from `earlier`,
    the numbers file as it was, each with the commit of the run that made it."""
    started = time.time()
    numbers: dict = {
        "meta": {
            "quick": args.quick,
            "version": engine.version,
            "skipped": args.skip,
        }
    }
    made_by: dict = {}
    here = source_commit(engine)
    old_made_by = (earlier or {}).get("meta", {}).get("made_by", {})
    old_commit = (earlier or {}).get("meta", {}).get("commit", "")
    for name in sections.NAMES:
        if name in args.skip:
            print(f"== {name}: skipped (--skip)", flush=True)
            continue
        if args.only and name not in args.only:
            if name in earlier:
                numbers[name] = earlier[name]
                made_by[name] = old_made_by.get(name, old_commit)
                print(f"== {name}: carried over from commit {made_by[name]}", flush=True)
            else:
                args.skip.append(name)
                print(f"== {name}: not in the numbers file, and not in --only: skipped",
                      flush=True)
            continue
        t0 = time.time()
        print(f"== {name}", flush=True)
        numbers[name] = sections.SECTIONS[name](engine)
        made_by[name] = here
        print(f"   {name}: {time.time() - t0:.0f} s", flush=True)
    numbers["meta"]["wall_s"] = round(time.time() - started, 1)
    numbers["meta"]["commit"] = engine.commit
    numbers["meta"]["source_commit"] = here
    numbers["meta"]["cpu"] = engine.cpu
    numbers["meta"]["made_by"] = made_by
    numbers["meta"]["carried"] = sorted(n for n, c in made_by.items()
                                        if args.only and n not in args.only)
    sweeps = dict((earlier or {}).get("meta", {}).get("sweeps", {})) if args.only else {}
    for name, log in engine.sweep_log.items():
        old = sweeps.get(name)
        # A resume that ran no job (the same jobs, the same compute) rewrote the final files
        # only: the row keeps the provenance of the run that computed them.
        if not (old and (old["jobs"], old["job_cpu_s"]) == (log["jobs"], log["job_cpu_s"])):
            sweeps[name] = log
    numbers["meta"]["sweeps"] = sweeps
    # The report's cost before issue 38 (shared trajectories), for the first table.
    numbers["meta"]["baseline"] = json.loads(BASELINE.read_text())
    return numbers


def source_commit(engine: Engine) -> str:
    """The commit of the sources that make a section's numbers (this script, its sections, the
    presets and the engine): the repository's HEAD, with "+" where they differ from it; the
    binary's own commit outside a repository."""
    try:
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short=12", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "diff", "--quiet", "HEAD", "--",
                                "scripts", "sweeps", "crates"]).returncode != 0
    except (OSError, subprocess.CalledProcessError):
        return engine.commit
    return head + ("+" if dirty else "")


def write_atomically(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except subprocess.CalledProcessError as e:
        cmd = " ".join(str(c) for c in e.cmd)
        print(f"error: `{cmd}` exited with {e.returncode}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        print("interrupted: finished jobs are saved; run the same command to resume",
              file=sys.stderr)
        sys.exit(130)
