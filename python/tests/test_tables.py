"""The package's hand-written names against the engine's tables: the stubs' literals, the
docstrings and `kernels()` say what the command line says."""

import ast
import re
from pathlib import Path

import flocksweep

STUB = Path(__file__).resolve().parents[1] / "flocksweep" / "__init__.pyi"


def possible_values(help_text: str, flag: str) -> list:
    """The values `flocksweep run --help` lists for `flag` (clap's long help)."""
    block = help_text.split(f"--{flag} <", 1)[1].split("\n      --", 1)[0]
    listed = re.search(r"\[possible values: ([^\]]+)\]", block)
    if listed:
        return [v.strip() for v in listed.group(1).split(",")]
    return re.findall(r"^\s+- ([\w-]+):", block, flags=re.M)


def stub_literal(function: str, keyword: str) -> list:
    """The values of `keyword`'s Literal in the stub of `function`."""
    tree = ast.parse(STUB.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and node.name == function:
            for arg in node.args.kwonlyargs:
                if arg.arg == keyword:
                    text = ast.unparse(arg.annotation)
                    return re.findall(r"'([^']+)'", text)
    raise AssertionError(f"{function}({keyword}=...) is not in {STUB}")


def test_the_stubs_literals_are_the_engines_names(cli):
    help_text = cli("run", "--help").stdout
    assert len(possible_values(help_text, "model")) >= 2
    assert stub_literal("run", "model") == possible_values(help_text, "model")
    assert stub_literal("run", "noise_scheme") == possible_values(help_text, "noise-scheme")


def test_kernels_are_the_command_lines_families(cli):
    help_text = cli("run", "--help").stdout
    families = [v for v in possible_values(help_text, "kernel") if v != "auto"]
    kernels = flocksweep.kernels()
    assert list(kernels) == families
    assert kernels["portable"] is True
    # The one the engine detects runs here; `bench` names the ones that do not.
    p = cli("bench", "--n", "10", "--seconds", "0.01", "--sweep-jobs", "0", "--pairs", "all-pairs")
    bench = p.stdout + p.stderr
    for name, runs_here in kernels.items():
        assert (f"{name}: not on this CPU" in bench) == (not runs_here), (name, bench)


def test_run_documents_every_parameter_of_the_table():
    doc = flocksweep.run.__doc__
    for name in flocksweep.run.__signature__.parameters:
        if name in ("seed", "realization", "record_every", "init", "kernel"):
            continue
        assert f"``{name}``" in doc, name
