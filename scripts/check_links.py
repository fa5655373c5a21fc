#!/usr/bin/env python3
"""Checks every relative link of the docs: README.md, ARCHITECTURE.md, docs/**/*.md,
python/README.md (when present), and the READMEs under scripts/ and examples/.

A link is a markdown inline link or image (`[text](target)`, `![alt](target)`), a reference
definition (`[label]: target`), or an HTML `href=`/`src=`. Each relative target must name an
existing file or directory (relative to the page; a leading `/` is the repository root), and a
`#fragment` must name a heading of the target markdown file (GitHub's anchors: lower case,
punctuation other than `-` and `_` dropped, spaces to hyphens, a repeated slug gets -1, -2, …)
or an explicit `<a id=…>` / `<a name=…>` anchor in it; `#fragment` alone is a heading of the
page itself. Links with a scheme (http:, https:, mailto:, …) and anything inside fenced code
blocks or inline code are skipped.

Usage: python3 scripts/check_links.py [ROOT]   (ROOT defaults to the repository holding this
script). Prints `file:line: target: reason` for each broken link and exits 1 if there is one.
"""

from __future__ import annotations

import re
import sys
import unicodedata
from functools import lru_cache
from pathlib import Path
from urllib.parse import unquote

FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
CODE_SPAN = re.compile(r"(`+)(.+?)(?<!`)\1(?!`)", re.S)
INLINE = re.compile(
    r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]"  # [text], one level of nested brackets
    r"\(\s*(<[^>\n]*>|[^()\s]*(?:\([^()\s]*\)[^()\s]*)*)"  # (target
    r"(?:\s+(?:\"[^\"]*\"|'[^']*'|\([^)]*\)))?\s*\)"  # optional "title")
)
REFDEF = re.compile(r"^ {0,3}\[[^\]]+\]:\s*(<[^>\n]*>|\S+)", re.M)
HTML_ATTR = re.compile(r"<(?:a|img|source)\b[^>]*?\b(?:href|src)\s*=\s*[\"']([^\"']*)[\"']", re.I)
ANCHOR = re.compile(r"<a\b[^>]*?\b(?:id|name)\s*=\s*[\"']([^\"']+)[\"']", re.I)
HEADING = re.compile(r"^ {0,3}(#{1,6})(?:[ \t]+(.*?))?(?:[ \t]+#+)?[ \t]*$")
SETEXT = re.compile(r"^ {0,3}(=+|-+)[ \t]*$")
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def docs(root: Path) -> list[Path]:
    """The markdown files whose links are checked."""
    files = [root / "README.md", root / "ARCHITECTURE.md"]
    files += sorted((root / "docs").rglob("*.md"))
    files += [p for p in [root / "python" / "README.md"] if p.is_file()]
    for folder in ("scripts", "examples"):
        files += sorted((root / folder).rglob("README.md"))
    return [p for p in files if p.is_file()]


def strip_fences(text: str) -> str:
    """The text with fenced code blocks blanked out (same newlines, so offsets still give line
    numbers)."""
    out = []
    fence = None
    for line in text.splitlines(keepends=True):
        m = FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)
            out.append("\n" if line.endswith("\n") else "")
            continue
        if fence is not None:
            if m and m.group(1)[0] == fence[0] and len(m.group(1)) >= len(fence) \
                    and not line.strip()[len(m.group(1)):].strip():
                fence = None
            out.append("\n" if line.endswith("\n") else "")
            continue
        out.append(line)
    return "".join(out)


def strip_code(text: str) -> str:
    """The text with fenced code blocks and inline code spans blanked out."""
    return CODE_SPAN.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), strip_fences(text))


def heading_text(raw: str) -> str:
    """A heading's rendered text: code spans' contents, links' texts, no emphasis or tags."""
    text = re.sub(r"(`+)(.+?)\1", lambda m: m.group(2).strip(), raw)
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = re.sub(r"<[^>]+>", "", text)
    text = re.sub(r"\*+|(?<![^\W_])_+|_+(?![^\W_])", "", text)
    return text.strip()


def slug(text: str) -> str:
    """GitHub's anchor of a heading's text (github-slugger): lower case, every character that
    is not a letter, mark, number, connector (`_`), hyphen or space dropped, spaces as
    hyphens."""
    kept = []
    for c in text.lower():
        cat = unicodedata.category(c)
        if c in " -" or cat[0] in "LMN" or cat == "Pc":
            kept.append(c)
    return "".join(kept).replace(" ", "-")


@lru_cache(maxsize=None)
def anchors(path: Path) -> frozenset[str]:
    """Every anchor of a markdown file: its headings' slugs (repeats numbered) and explicit
    `<a id>`/`<a name>` anchors."""
    text = path.read_text(encoding="utf-8")
    plain = strip_fences(text)
    seen: dict[str, int] = {}
    found: set[str] = set()

    def add(raw: str) -> None:
        base = slug(heading_text(raw))
        n = seen.get(base, 0)
        seen[base] = n + 1
        found.add(base if n == 0 else f"{base}-{n}")

    lines = plain.splitlines()
    for i, line in enumerate(lines):
        m = HEADING.match(line)
        if m:
            add(m.group(2) or "")
        elif (
            i > 0
            and SETEXT.match(line)
            and lines[i - 1].strip()
            and not HEADING.match(lines[i - 1])
            and not lines[i - 1].lstrip().startswith(("|", "-", "*", ">"))
        ):
            add(lines[i - 1].strip())
    found.update(m.group(1) for m in ANCHOR.finditer(strip_code(text)))
    return frozenset(found)


def targets(path: Path) -> list[tuple[int, str]]:
    """(line, target) of every link of a markdown file, outside code."""
    plain = strip_code(path.read_text(encoding="utf-8"))
    found = []
    for pattern in (INLINE, REFDEF, HTML_ATTR):
        for m in pattern.finditer(plain):
            target = m.group(1).strip()
            if target.startswith("<") and target.endswith(">"):
                target = target[1:-1].strip()
            found.append((plain.count("\n", 0, m.start(1)) + 1, target))
    return sorted(found)


def shown(root: Path, path: Path) -> str:
    """`path` relative to the repository, where it is inside it."""
    try:
        return str(path.resolve().relative_to(root))
    except ValueError:
        return str(path)


def check(root: Path, page: Path, target: str) -> str | None:
    """Why `target` (a link of `page`) is broken, or None."""
    if not target or SCHEME.match(target) or target.startswith("//"):
        return None
    path_part, _, fragment = target.partition("#")
    path_part = unquote(path_part.split("?", 1)[0])
    if not path_part:
        dest = page
    elif path_part.startswith("/"):
        dest = root / path_part.lstrip("/")
    else:
        dest = page.parent / path_part
    if not dest.exists():
        return f"no such file or directory ({shown(root, dest)})"
    if fragment and dest.is_file() and dest.suffix.lower() in (".md", ".markdown"):
        if unquote(fragment) not in anchors(dest.resolve()):
            return f"no heading or anchor #{fragment} in {shown(root, dest)}"
    return None


def main(argv: list[str]) -> int:
    root = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parent.parent
    root = root.resolve()
    bad = 0
    checked = 0
    for page in docs(root):
        for line, target in targets(page):
            checked += 1
            reason = check(root, page, target)
            if reason:
                bad += 1
                print(f"{page.relative_to(root)}:{line}: {target}: {reason}")
    pages = len(docs(root))
    if bad:
        print(f"check_links: {bad} broken link(s) of {checked} in {pages} files", file=sys.stderr)
        return 1
    print(f"check_links: {checked} links in {pages} files, all resolve", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
