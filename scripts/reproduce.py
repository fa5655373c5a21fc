#!/usr/bin/env python3
"""Regenerate docs/REPRODUCTION.md, its figures and every number in it, from the current engine.

    python3 scripts/reproduce.py                   # the paper-scale report (about 1 h on 2 cores)
    python3 scripts/reproduce.py --checks          # and the refinement checks (half as long again)
    python3 scripts/reproduce.py --quick           # the same pipeline at reduced sizes (minutes)
    python3 scripts/reproduce.py --render-only     # rewrite the report from its numbers file
    python3 scripts/reproduce.py --only fig2,fig3  # regenerate two sections, carry the rest

It runs every preset and single run the report uses with the `flocksweep` binary (resuming what
is already done: a finished sweep costs nothing), draws every figure with `flocksweep plot` and
`flocksweep snapshot`, writes every number of the report into a generated numbers file
(`reproduction.json`), and renders the report from `scripts/reproduction/REPRODUCTION.md.in`
and that file alone, so no number in the report is typed by hand.

The refinement checks (the adaptive and refined presets against the full meshes they refine)
cost about half as much again as the rest of the report, and they check the method rather than
the paper: they run only with `--checks`; otherwise their numbers are carried over from the numbers file, and the report names the commit that made them.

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
    ap.add_argument("--checks", action="store_true",
                    help="also run the refinement checks (" + ", ".join(sections.CHECKS)
                         + "); without it their numbers are carried over")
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
    checks_only = [s for s in args.only if s in sections.CHECKS]
    if checks_only and not args.checks:
        ap.error(f"--only {','.join(checks_only)}: a refinement check runs only with --checks")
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
        if args.only and not numbers_path.exists():
            print(f"error: --only: {numbers_path}: no numbers file to carry the other "
                  "sections from; run without --only first", file=sys.stderr)
            return 2
        # The sections this run does not regenerate (--only, and the checks without --checks)
        # are carried over from the numbers file as it is.
        earlier = json.loads(numbers_path.read_text()) if numbers_path.exists() else None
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
    """Runs every section not skipped, in the report's order, and gathers their numbers. The
    sections it does not regenerate (the others with `--only`; the refinement checks without
    `--checks`) come from `earlier`, the numbers file as it was, each with the commit of the
    run that made it, and their sweeps' provenance rows with them."""
    started = time.time()
    numbers: dict = {
        "meta": {
            "quick": args.quick,
            "version": engine.version,
            "skipped": args.skip,
        }
    }
    made_by: dict = {}
    carried: list[str] = []
    # What the user left out (a check with nothing to carry is added to args.skip below).
    left_out = list(args.skip)
    here = source_commit(engine)
    old_meta = (earlier or {}).get("meta", {})
    old_made_by = old_meta.get("made_by", {})
    for name in sections.NAMES:
        if name in args.skip:
            print(f"== {name}: skipped (--skip)", flush=True)
            continue
        why = None
        if args.only and name not in args.only:
            why = "not in --only"
        elif name in sections.CHECKS and not args.checks:
            why = "a refinement check, run only with --checks"
        if why:
            if earlier and name in earlier:
                numbers[name] = earlier[name]
                made_by[name] = old_made_by.get(name, old_meta.get("commit", ""))
                carried.append(name)
                print(f"== {name}: carried over from commit {made_by[name]} ({why})",
                      flush=True)
            else:
                args.skip.append(name)
                print(f"== {name}: {why}, and not in the numbers file: skipped", flush=True)
            continue
        t0 = time.time()
        print(f"== {name}", flush=True)
        numbers[name] = sections.SECTIONS[name](engine)
        made_by[name] = here
        print(f"   {name}: {time.time() - t0:.0f} s", flush=True)
    meta = numbers["meta"]
    meta["wall_s"] = round(time.time() - started, 1)
    meta["commit"] = engine.commit
    meta["source_commit"] = here
    meta["cpu"] = engine.cpu
    meta["made_by"] = made_by
    meta["carried"] = sorted(carried)
    meta["check_sections"] = list(sections.CHECKS)
    meta["sweeps"] = sweep_rows(engine, args, old_meta.get("sweeps", {}), carried)
    # The last run that regenerated every section but the checks: its wall time is the
    # regeneration's, and whether it started from an empty results/.
    if args.only or left_out:
        if "regeneration" in old_meta:
            meta["regeneration"] = old_meta["regeneration"]
    else:
        meta["regeneration"] = {
            "wall_s": meta["wall_s"], "source_commit": here, "cpu": engine.cpu,
            "checks": args.checks, "sweeps": len(engine.sweep_log),
            "found_finished": sorted(engine.found_finished),
            "found_started": sorted(engine.found_started),
            "kernels": sorted({s["kernel"] for s in engine.sweep_log.values() if s["kernel"]}),
        }
    # The report's cost before issue 38 (shared trajectories), for the first table.
    meta["baseline"] = json.loads(BASELINE.read_text())
    return numbers


def sweep_rows(engine: Engine, args: argparse.Namespace, old: dict, carried: list[str]) -> dict:
    """The provenance row of every sweep the report's sections used: this run's, and for a
    carried section the earlier run's (with --only, every earlier row not rerun)."""
    if args.only:
        rows = dict(old)
    else:
        rows = {p: old[p] for name in carried for p in sections.CHECKS.get(name, ()) if p in old}
    for name, log in engine.sweep_log.items():
        before = rows.get(name)
        # A resume that ran no job (the same jobs, the same compute) rewrote the final files
        # only: the row keeps the provenance of the run that computed them.
        if not (before and (before["jobs"], before["job_cpu_s"]) == (log["jobs"],
                                                                      log["job_cpu_s"])):
            rows[name] = log
    check_sweeps = {p for presets in sections.CHECKS.values() for p in presets}
    return {name: row | {"check": name in check_sweeps} for name, row in rows.items()}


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
