"""The report from its template and the numbers file, and nothing else.

The template is Markdown with three kinds of placeholder:

- `{{path}}` or `{{path|format}}`: one number (or text) of the numbers file, found by its dotted
  path (`fig4.rc`, `fig8a.schemes.drift-d.floor_max`; a list is indexed from 0, or
  from the end with -1), written as `format` says;
- `{{table:name}}`: one of the tables below, built from the numbers file alone;
- `<!-- section NAME -->` … `<!-- end NAME -->`: a section that is replaced by a notice when
  the numbers file has no entry NAME (the section was skipped);
- `<!-- if skipped NAME -->` … `<!-- end skipped NAME -->`: text shown only then.

A placeholder whose path is not in the file stops the rendering, so the report cannot hold a
number that the run did not produce.
"""

from __future__ import annotations

import math
import re

from . import tables


def fmt(x, style: str = "g3") -> str:
    """A number as the report writes it."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, str):
        return x[:1].upper() + x[1:] if style == "cap" else x
    if isinstance(x, int) and style in ("g3", "int"):
        return f"{x:,}"
    if isinstance(x, float) and math.isnan(x):
        return "—"
    if style == "int":
        return f"{round(x):,}"
    if style == "pct":
        return f"{100 * x:.0f} %"
    if style == "pct1":
        return f"{100 * x:.1f} %"
    if style == "atleast":
        # A least share: "all" rather than "100 % or more".
        return "all" if x >= 1 else f"{100 * x:.0f} % or more"
    if style == "rhomax":
        # The largest of several rank correlations: "−1.00 for every D" rather than "−1.00 or
        # below" (nothing is below −1).
        return (f"{x:.2f} for every D (a perfect rank order)" if x <= -0.995
                else f"{x:.2f} or below for each D")
    if style == "hm" and x >= 3600:
        h, m = divmod(round(x / 60), 60)
        return f"{h} h {m:02d} min"
    if style in ("min", "hm"):
        m, s = divmod(round(x), 60)
        return f"{m} min {s:02d} s" if m else f"{s} s"
    if style.startswith("f"):
        return f"{x:.{int(style[1:])}f}"
    if style.startswith("g"):
        return sig(x, int(style[1:]))
    raise ValueError(f"unknown format {style!r}")


def sig(x: float, digits: int) -> str:
    """`digits` significant digits; scientific (1.2e-6) below 10⁻³ and from 10⁵."""
    if x == 0:
        return "0"
    a = abs(x)
    if a < 1e-3 or a >= 1e5:
        m, e = f"{x:.{digits - 1}e}".split("e")
        m = m.rstrip("0").rstrip(".") if "." in m else m
        return f"{m}e{int(e)}"
    decimals = max(0, digits - 1 - math.floor(math.log10(a)))
    s = f"{x:.{decimals}f}"
    return s.rstrip("0").rstrip(".") if "." in s else s


def lookup(numbers: dict, path: str):
    node = numbers
    for part in path.split("."):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.lstrip("-").isdigit() \
                and -len(node) <= int(part) < len(node):
            node = node[int(part)]
        else:
            raise RenderError(f"the template asks for {path!r}, which the numbers file does not "
                           f"have (at {part!r})")
    return node


class RenderError(Exception):
    """The template asks for something the numbers file does not hold."""


def failed_claims(numbers: dict) -> str:
    """A warning naming every claim of the report's text that this run's numbers contradict
    (each section states its claims as booleans), or nothing."""
    failed = [f"{name}: {claim}" for name, sec in numbers.items() if isinstance(sec, dict)
              for claim, ok in sec.get("claims", {}).items() if not ok]
    if not failed:
        return ""
    items = "\n".join(f"- {c}" for c in failed)
    return ("**Warning: this run's numbers contradict the report's text at these claims; the "
            f"text was written for another run.**\n\n{items}\n\n")


SECTION = re.compile(r"<!-- section (\w+) -->\n(.*?)<!-- end \1 -->\n", re.S)
SKIPPED = re.compile(r"<!-- if skipped (\w+) -->\n(.*?)<!-- end skipped \1 -->\n", re.S)
PLACEHOLDER = re.compile(r"\{\{\s*([^}|]+?)\s*(?:\|\s*(\w+)\s*)?\}\}")


def render(template: str, numbers: dict) -> str:
    explained = {name for name, _ in SKIPPED.findall(template)}

    def section(m: re.Match) -> str:
        name = m.group(1)
        if name in numbers:
            return m.group(2)
        if name in explained:
            return ""
        if name in numbers.get("meta", {}).get("check_sections", []):
            return (f"*This check ({name}) has not been run: `python3 scripts/reproduce.py "
                    f"--checks` runs it.*\n\n")
        return (f"*This section was not regenerated in this run (`--skip {name}`); "
                f"`python3 scripts/reproduce.py` without it regenerates it.*\n\n")

    text = SKIPPED.sub(lambda m: "" if m.group(1) in numbers else m.group(2), template)
    text = SECTION.sub(section, text)

    def value(m: re.Match) -> str:
        path, style = m.group(1), m.group(2) or "g3"
        if path == "claims":
            return failed_claims(numbers)
        if path.startswith("table:"):
            try:
                return tables.TABLES[path[6:]](numbers)
            except KeyError as e:
                # A table of a section this run skipped.
                if e.args and e.args[0] in numbers.get("meta", {}).get("skipped", []):
                    return "(not run)"
                raise
        if path.split(".")[0] in numbers.get("meta", {}).get("skipped", []):
            return "(not run)"
        return fmt(lookup(numbers, path), style)

    return PLACEHOLDER.sub(value, text)
