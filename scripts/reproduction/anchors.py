"""Checks that every link into docs/REPRODUCTION.md#… from the other docs names a heading of
the report (GitHub's anchors: lower case, punctuation dropped, spaces as hyphens)."""

from __future__ import annotations

import re
import sys
from pathlib import Path


def slug(heading: str) -> str:
    text = heading.strip().lower()
    text = "".join(c for c in text if c.isalnum() or c in " -_")
    return text.replace(" ", "-")


def anchors(report: Path) -> set[str]:
    return {slug(m.group(1)) for m in re.finditer(r"^#+ (.*)$", report.read_text(), re.M)}


def main(root: Path) -> int:
    report = root / "docs" / "REPRODUCTION.md"
    known = anchors(report)
    bad = 0
    for doc in [root / "README.md", root / "ARCHITECTURE.md", *(root / "docs").glob("*.md")]:
        for m in re.finditer(r"REPRODUCTION\.md#([^)\s]+)", doc.read_text()):
            if m.group(1) not in known:
                print(f"{doc}: link to REPRODUCTION.md#{m.group(1)}: no such heading",
                      file=sys.stderr)
                bad += 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")))
