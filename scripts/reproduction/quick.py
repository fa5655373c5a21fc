"""`--quick`: the same presets and runs at reduced sizes, to check the pipeline end to end.

Every axis keeps its first and last value and at most MAX_VALUES in all (a linspace of 2^m + 1
values, and a refined axis, becomes a linspace of 5); run lengths are cut by
TIME_CUT (to a whole number of steps); realizations are capped at REALIZATIONS; a refining spec
keeps one level. The numbers that come out are not the paper's: only the pipeline is checked.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

MAX_VALUES = 4
TIME_CUT = 50.0
REALIZATIONS = 3


def axis_values(value) -> list:
    """The values of a spec axis (a list, or a range/linspace table)."""
    if isinstance(value, list):
        return value
    if "linspace" in value:
        lo, hi, n = value["linspace"]
        return [lo + (hi - lo) * i / (n - 1) for i in range(n)] if n > 1 else [lo]
    if "logspace" in value:
        lo, hi, n = value["logspace"]
        return [10 ** (lo + (hi - lo) * i / (n - 1)) for i in range(n)] if n > 1 else [10 ** lo]
    if "range" in value:
        lo, hi, step = value["range"]
        n = int(math.floor((hi - lo) / step + 1e-9)) + 1
        return [round(lo + i * step, 12) for i in range(n)]
    raise ValueError(f"unknown axis form {value!r}")


def thin(values: list) -> list:
    """At most MAX_VALUES of `values`, evenly spread, the ends kept."""
    if len(values) <= MAX_VALUES:
        return values
    idx = sorted({round(i * (len(values) - 1) / (MAX_VALUES - 1)) for i in range(MAX_VALUES)})
    return [values[i] for i in idx]


def cut_time(t: float, dt: float = 0.01) -> float:
    """t / TIME_CUT, at least one step, as a whole number of steps."""
    steps = max(1, round(t / TIME_CUT / dt))
    return round(steps * dt, 10)


def _dyadic(n: int) -> bool:
    """Whether n = 2^m + 1 for some m >= 2."""
    return n >= 5 and (n - 1) & (n - 2) == 0


def reduce_spec(spec: dict) -> dict:
    """The reduced spec."""
    out = dict(spec)
    out["realizations"] = min(spec.get("realizations", 1), REALIZATIONS)
    model = dict(spec.get("model", {}))
    dt = model.get("dt", 0.01)
    if "t_end" in model:
        model["t_end"] = cut_time(model["t_end"], dt)
    out["model"] = model
    grid = {}
    refine = spec.get("refine")
    for name, value in spec.get("grid", {}).items():
        if refine and name in refine.get("axes", [name]):
            # A refined axis becomes a linspace over its range, at the smallest size one
            # level takes.
            values = axis_values(value)
            grid[name] = {"linspace": [values[0], values[-1], 5]}
            continue
        if isinstance(value, dict) and "linspace" in value and _dyadic(value["linspace"][2]):
            # A linspace of 2^m + 1 values (a mesh a refinement check compares with its
            # refined sweep) keeps its form, at the size a refined axis takes below.
            lo, hi, _ = value["linspace"]
            grid[name] = {"linspace": [lo, hi, 5]}
            continue
        values = thin(axis_values(value))
        if name == "t_end":
            values = sorted({cut_time(v, dt) for v in values})
        grid[name] = values
    out["grid"] = grid
    if refine:
        out["refine"] = dict(refine, levels=1)
    return out


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(spec: dict) -> str:
    """The spec as TOML: top-level keys, then tables, then arrays of tables (one level deep,
    which is all a sweep spec has)."""
    lines = []
    tables = []
    for k, v in spec.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {toml_value(v)}")
    for k, v in tables:
        if isinstance(v, list):
            for item in v:
                lines += ["", f"[[{k}]]", *(f"{a} = {toml_value(b)}" for a, b in item.items())]
            continue
        lines += ["", f"[{k}]"]
        nested = []
        for a, b in v.items():
            if isinstance(b, list) and b and all(isinstance(x, dict) for x in b):
                nested.append((a, b))
            else:
                lines.append(f"{a} = {toml_value(b)}")
        for a, b in nested:
            for item in b:
                lines += ["", f"[[{k}.{a}]]",
                          *(f"{c} = {toml_value(d)}" for c, d in item.items())]
    return "\n".join(lines) + "\n"


def write_reduced(spec_path: Path, folder: Path) -> Path:
    """Writes the reduced copy of a preset into `folder` and returns its path."""
    spec = tomllib.loads(spec_path.read_text())
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / spec_path.name
    out.write_text(f"# {spec_path.name} reduced by scripts/reproduce.py --quick\n"
                   + to_toml(reduce_spec(spec)))
    return out


def reduce_run_flags(flags: list[str]) -> list[str]:
    """A `flocksweep run` command line with its run length (and recording stride) cut."""
    out = list(flags)
    for i, f in enumerate(out[:-1]):
        if f == "--t-end":
            out[i + 1] = repr(cut_time(float(out[i + 1])))
        if f == "--record-every":
            out[i + 1] = str(max(1, int(out[i + 1]) // int(TIME_CUT)))
    return out
