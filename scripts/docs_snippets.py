#!/usr/bin/env python3
"""Keeps the docs' examples equal to files that CI executes (as polars' guide includes named
snippets of its tested sources).

A source file (docs/guide/src/cli.sh, docs/guide/src/python.py, …) marks named sections with
lines

    # --8<-- [start:NAME]
    ...
    # --8<-- [end:NAME]

and a markdown page includes one as a line `<!-- snippet: PATH:NAME -->` (PATH relative to the
page's folder, e.g. `src/cli.sh` in docs/guide/) immediately followed by a fenced code block,
whose content must equal the section (the lines between the markers, marker lines of other
sections inside it left out).

    python3 scripts/docs_snippets.py --check   # exit 1, naming page, line and snippet, when a
                                               # block differs or a section is missing
    python3 scripts/docs_snippets.py --write   # rewrite every block from its section

The pages are README.md, ARCHITECTURE.md, docs/**/*.md and python/README.md (when present).
"""

from __future__ import annotations

import argparse
import difflib
import re
import sys
from pathlib import Path

INCLUDE = re.compile(r"^<!-- snippet: (?P<path>[^\s:]+):(?P<name>[A-Za-z0-9_.-]+) -->\s*$")
MARKER = re.compile(r"^\s*(?:#|//|--|;)\s*--8<--\s*\[(?P<kind>start|end):(?P<name>[A-Za-z0-9_.-]+)\]\s*$")
FENCE = re.compile(r"^(?P<indent> {0,3})(?P<fence>`{3,}|~{3,})(?P<info>.*)$")
LANGUAGE = {".sh": "sh", ".bash": "sh", ".py": "python", ".toml": "toml", ".rs": "rust"}


class SnippetError(Exception):
    pass


def pages(root: Path) -> list[Path]:
    files = [root / "README.md", root / "ARCHITECTURE.md"]
    files += sorted((root / "docs").rglob("*.md"))
    files.append(root / "python" / "README.md")
    return [p for p in files if p.is_file()]


def sections(source: Path) -> dict[str, list[str]]:
    """The named sections of a source file: name -> its lines (without newlines)."""
    lines = source.read_text(encoding="utf-8").splitlines()
    found: dict[str, list[str]] = {}
    open_at: dict[str, int] = {}
    for i, line in enumerate(lines, 1):
        m = MARKER.match(line)
        if not m:
            continue
        name = m.group("name")
        if m.group("kind") == "start":
            if name in open_at or name in found:
                raise SnippetError(f"{source}:{i}: section {name!r} started twice")
            open_at[name] = i
        else:
            if name not in open_at:
                raise SnippetError(f"{source}:{i}: section {name!r} ends but never started")
            start = open_at.pop(name)
            found[name] = [l for l in lines[start:i - 1] if not MARKER.match(l)]
    if open_at:
        name, line = next(iter(open_at.items()))
        raise SnippetError(f"{source}:{line}: section {name!r} is never ended")
    return found


class Sources:
    """Source files, parsed once."""

    def __init__(self) -> None:
        self.cache: dict[Path, dict[str, list[str]]] = {}

    def section(self, path: Path, name: str) -> list[str]:
        path = path.resolve()
        if path not in self.cache:
            if not path.is_file():
                raise SnippetError(f"no such source file {path}")
            self.cache[path] = sections(path)
        if name not in self.cache[path]:
            known = ", ".join(sorted(self.cache[path])) or "none"
            raise SnippetError(f"no section {name!r} in {path} (its sections: {known})")
        return self.cache[path][name]


def fence_for(lines: list[str], old: str | None) -> str:
    """A fence longer than any run of backticks in the content (the old one if it is)."""
    longest = max((len(m.group(0)) for l in lines for m in re.finditer(r"`+", l)), default=0)
    if old and old[0] == "`" and len(old) > longest or old and old[0] == "~":
        return old
    return "`" * max(3, longest + 1)


def process(page: Path, root: Path, sources: Sources, write: bool) -> tuple[list[str], str, int]:
    """(problems, new text, snippets included) of one page."""
    text = page.read_text(encoding="utf-8")
    lines = text.splitlines()
    out: list[str] = []
    problems: list[str] = []
    rel = page.relative_to(root)
    i = 0
    included = 0
    outer_fence: str | None = None  # a fenced block of the page that is not a snippet
    while i < len(lines):
        line = lines[i]
        f = FENCE.match(line)
        if outer_fence is not None:
            if f and f.group("fence")[0] == outer_fence[0] and len(f.group("fence")) >= len(outer_fence) \
                    and not f.group("info").strip():
                outer_fence = None
            out.append(line)
            i += 1
            continue
        if f:
            outer_fence = f.group("fence")
            out.append(line)
            i += 1
            continue
        m = INCLUDE.match(line)
        if not m:
            out.append(line)
            i += 1
            continue
        included += 1
        where = f"{rel}:{i + 1}: snippet {m.group('path')}:{m.group('name')}"
        out.append(line)
        try:
            want = sources.section(page.parent / m.group("path"), m.group("name"))
        except SnippetError as e:
            problems.append(f"{where}: {e}")
            i += 1
            continue
        f = FENCE.match(lines[i + 1]) if i + 1 < len(lines) else None
        if not f:
            problems.append(f"{where}: no fenced code block on the next line")
            if write:
                lang = LANGUAGE.get(Path(m.group("path")).suffix, "")
                fence = fence_for(want, None)
                out += [fence + lang, *want, fence]
            i += 1
            continue
        fence = f.group("fence")
        end = i + 2
        while end < len(lines):
            g = FENCE.match(lines[end])
            if g and g.group("fence")[0] == fence[0] and len(g.group("fence")) >= len(fence) \
                    and not g.group("info").strip():
                break
            end += 1
        if end == len(lines):
            problems.append(f"{where}: its code block is never closed")
            out += lines[i + 1:]
            break
        have = lines[i + 2:end]
        if have != want:
            diff = difflib.unified_diff(have, want, "page", "section", lineterm="", n=1)
            problems.append(f"{where}: the code block differs from the section\n    "
                            + "\n    ".join(list(diff)[2:]))
        new_fence = fence_for(want, fence)
        out += [new_fence + f.group("info"), *want, new_fence]
        i = end + 1
    new = "\n".join(out) + ("\n" if text.endswith("\n") else "")
    return problems, new, included


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="report blocks that differ; exit 1")
    mode.add_argument("--write", action="store_true", help="rewrite the blocks from the sections")
    parser.add_argument("--root", type=Path, default=Path(__file__).resolve().parent.parent)
    args = parser.parse_args(argv[1:])
    root = args.root.resolve()
    sources = Sources()
    failed = False
    count = 0
    for page in pages(root):
        try:
            problems, new, included = process(page, root, sources, args.write)
        except SnippetError as e:
            print(f"{page.relative_to(root)}: {e}")
            failed = True
            continue
        count += included
        if args.write:
            unfixable = [p for p in problems if "differs" not in p and "no fenced" not in p]
            for p in unfixable:
                print(p)
            failed |= bool(unfixable)
            if new != page.read_text(encoding="utf-8"):
                page.write_text(new, encoding="utf-8")
                print(f"docs_snippets: rewrote {page.relative_to(root)}", file=sys.stderr)
        else:
            for p in problems:
                print(p)
            failed |= bool(problems)
    if failed:
        print("docs_snippets: failed (python3 scripts/docs_snippets.py --write rewrites "
              "blocks from their sections)", file=sys.stderr)
        return 1
    print(f"docs_snippets: {count} snippet(s) agree with their sections", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
