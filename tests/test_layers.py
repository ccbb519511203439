"""The package's layers: every module is in one subpackage, and no import goes up.

From the bottom: ``data`` (contracts, io, paper constants, the genotype's layout), ``settings`` (the
config, its typed sections, the variants, the command-line checks), ``engine`` (the simulator),
``evolution`` (the GA), ``analysis`` (trial records, roles, behaviour, statistics), ``tools`` (the
benchmark, the estimator, machine facts, locks, dataset checks), ``stages`` (each workflow stage's
computation), ``plots``, ``book``, and ``cli`` (the command tables) at the top.  A module may import its
own layer and those below it, nothing above, and a stage imports no other stage.  Imports are read from
the source (ast), those inside functions included.
"""
from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import sbotlab

PACKAGE = Path(sbotlab.__file__).parent
ROOT = PACKAGE.parent
LAYERS = ("data", "settings", "engine", "evolution", "analysis", "tools", "stages", "plots", "book", "cli")
RANK = {name: i for i, name in enumerate(LAYERS)}
TOP_LEVEL_FILES = {"__init__.py", "__main__.py"}


def modules() -> dict[str, Path]:
    """{dotted name: path} of every module of the package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def imported(source: str, module: str, known: set[str]) -> set[str]:
    """The sbotlab modules that ``source`` (the text of ``module``) imports, as dotted names."""
    package = module if module in known and (PACKAGE / "/".join(module.split(".")[1:]) / "__init__.py").exists() \
        else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "sbotlab")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "sbotlab":
                continue
            for alias in node.names:  # `from sbotlab.x import y`: the module y where there is one, else sbotlab.x
                found.add(f"{target}.{alias.name}" if f"{target}.{alias.name}" in known else target)
    return found


def layer_of(module: str) -> str | None:
    """The layer of a dotted module name; None for the package itself (``sbotlab``: its version)."""
    parts = module.split(".")
    if len(parts) == 1:
        return None
    if parts[1] == "__main__":
        return "cli"
    return parts[1] if parts[1] in RANK else f"<not a layer: {parts[1]}>"


def upward_imports(module: str, source: str, known: set[str]) -> list[str]:
    """The imports of ``module`` that go to a higher layer, or to another stage; empty when it keeps the rules."""
    own = layer_of(module)
    bad = []
    for target in sorted(imported(source, module, known)):
        layer = layer_of(target)
        if layer is None or target == module:
            continue
        if layer not in RANK:
            bad.append(f"{target} ({layer})")
        elif RANK[layer] > RANK[own]:
            bad.append(f"{target} (layer {layer} is above {own})")
        elif own == layer == "stages" and target != "sbotlab.stages":
            bad.append(f"{target} (a stage imports no other stage)")
    return bad


KNOWN = set(modules())


def test_the_top_level_holds_only_subpackages():
    loose = sorted(p.name for p in PACKAGE.iterdir() if p.is_file() and p.suffix == ".py" and p.name not in TOP_LEVEL_FILES)
    folders = sorted(p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__")
    assert not loose, f"modules at the top of sbotlab/: {loose}; each belongs in a layer's subpackage"
    assert sorted(folders) == sorted(LAYERS), f"subpackages {folders}, layers {list(LAYERS)}"


@pytest.mark.parametrize("module", sorted(m for m in KNOWN if m != "sbotlab"))
def test_no_import_goes_up(module):
    own = layer_of(module)
    assert own in RANK, f"{module} is in no layer ({own})"
    bad = upward_imports(module, modules()[module].read_text(), KNOWN)
    assert not bad, f"{module} (layer {own}) imports " + "; ".join(bad)


@pytest.mark.parametrize("module, source, expected", [
    ("sbotlab.engine.world", "from sbotlab.data import paper", []),
    ("sbotlab.engine.world", "def f():\n    from sbotlab.stages import posteval", ["sbotlab.stages.posteval (layer stages is above engine)"]),
    ("sbotlab.data.contracts", "from sbotlab.engine.ctrnn import GENOTYPE_LENGTH", ["sbotlab.engine.ctrnn (layer engine is above data)"]),
    ("sbotlab.stages.noise", "from sbotlab.stages.posteval import x", ["sbotlab.stages.posteval (a stage imports no other stage)"]),
    ("sbotlab.stages.noise", "from sbotlab.analysis import trials", []),
    ("sbotlab.settings.sections", "from sbotlab import cli", ["sbotlab.cli (layer cli is above settings)"]),
    ("sbotlab.settings.sections", "import sbotlab.evolution.ga", ["sbotlab.evolution.ga (layer evolution is above settings)"]),
    ("sbotlab.book.chapter", "from ..stages import posteval", []),
    ("sbotlab.analysis.roles", "from .. import stages", ["sbotlab.stages (layer stages is above analysis)"]),
    ("sbotlab.cli", "from sbotlab.stages import posteval\nfrom sbotlab import __version__", []),
])
def test_an_upward_import_is_found(module, source, expected):
    assert upward_imports(module, source, KNOWN) == expected


def _workflow_imports() -> set[str]:
    """The sbotlab modules the Snakefile and the rule files import."""
    found = set()
    for path in [ROOT / "Snakefile", *sorted((ROOT / "workflow" / "rules").glob("*.smk"))]:
        for line in path.read_text().splitlines():
            m = re.match(r"\s*from (sbotlab[\w.]*) import ([\w, ]+)|\s*import (sbotlab[\w.]*)", line)
            if m and m.group(3):
                found.add(m.group(3))
            elif m:
                for name in (n.split(" as ")[0].strip() for n in m.group(2).split(",")):
                    found.add(f"{m.group(1)}.{name}" if f"{m.group(1)}.{name}" in KNOWN else m.group(1))
    return found


# What no rule file may pull in: every Snakemake process (each build, each dry run, each cluster job's own
# Snakemake) parses the DAG, and these cost it about 1.5 s (JAX), 0.9 s (matplotlib) and 0.5 s (xarray).
HEAVY_FOR_THE_DAG = ("jax", "matplotlib", "xarray")


def test_the_workflow_imports_no_jax_no_plotting_library_and_no_xarray():
    wanted = sorted(_workflow_imports())
    assert {"sbotlab.settings.config", "sbotlab.plots.figures", "sbotlab.book.reference"} <= set(wanted), wanted
    probe = ("import json, sys\nfor m in json.loads(sys.argv[1]):\n    __import__(m)\n"
             "print(json.dumps(sorted({k.split('.')[0] for k in sys.modules} & set(json.loads(sys.argv[2])))))")
    out = subprocess.run([sys.executable, "-c", probe, json.dumps(wanted), json.dumps(HEAVY_FOR_THE_DAG)],
                         capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == [], f"importing {wanted} imports {json.loads(out.stdout)}"
