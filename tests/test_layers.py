"""The layering of sbotlab.analyses: stage modules import only lower layers, lower layers import no stage.

Every module declares its layer in its docstring (``Layer: stage.`` or
``Layer: lower (...)``); the imports are read from the source (ast), including
those inside functions.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import sbotlab.analyses

PACKAGE = "sbotlab.analyses"
FOLDER = Path(sbotlab.analyses.__file__).parent
LAYER = re.compile(r"^Layer: (stage|lower \([^)]+\))\.", re.MULTILINE)


def module_names() -> list[str]:
    return sorted(p.stem for p in FOLDER.glob("*.py") if p.stem != "__init__")


def layer_of(name: str) -> str:
    """'stage' or 'lower', from the module's docstring."""
    doc = ast.get_docstring(ast.parse((FOLDER / f"{name}.py").read_text())) or ""
    found = LAYER.search(doc)
    if not found:
        raise AssertionError(f"{PACKAGE}.{name} does not declare 'Layer: stage.' or 'Layer: lower (...).' in its docstring")
    return "stage" if found.group(1) == "stage" else "lower"


def imported_analyses(source: str) -> set[str]:
    """Names of the sbotlab.analyses modules that ``source`` (a module of sbotlab.analyses) imports."""
    names = set(module_names())
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith(PACKAGE + "."):
                    found.add(alias.name.split(".")[2])
        elif isinstance(node, ast.ImportFrom):
            if node.level == 1 or (node.level == 0 and node.module == PACKAGE):  # from . import x / from .x import y
                if node.module and node.level == 1:
                    found.add(node.module.split(".")[0])
                else:
                    found.update(a.name for a in node.names if a.name in names)
            elif node.level == 2 and node.module and node.module.split(".")[0] == "analyses":  # from ..analyses ...
                parts = node.module.split(".")
                found.update([parts[1]] if len(parts) > 1 else [a.name for a in node.names if a.name in names])
            elif node.level == 0 and node.module and node.module.startswith(PACKAGE + "."):
                found.add(node.module.split(".")[2])
    return found


@pytest.mark.parametrize("name", module_names())
def test_module_imports_no_stage(name):
    stages = {m for m in module_names() if layer_of(m) == "stage"}
    bad = sorted((imported_analyses((FOLDER / f"{name}.py").read_text()) & stages) - {name})
    kind = "stage" if name in stages else "lower-layer"
    assert not bad, f"{kind} module {PACKAGE}.{name} imports the stage module(s) {', '.join(bad)}"


def test_layers_split_the_package():
    layers = {name: layer_of(name) for name in module_names()}
    assert {"trials", "behaviour", "statistics"} <= {n for n, k in layers.items() if k == "lower"}
    assert {"noise", "phases", "posteval", "robot_tests", "scalability", "selection"} <= {n for n, k in layers.items() if k == "stage"}


@pytest.mark.parametrize("source, expected", [
    ("from .phases import detect_trial", {"phases"}),
    ("from . import roles, phases", {"roles", "phases"}),
    ("def f():\n    from .noise import sweep", {"noise"}),
    ("from ..analyses import posteval", {"posteval"}),
    ("from ..analyses.robot_tests import table", {"robot_tests"}),
    ("import sbotlab.analyses.selection", {"selection"}),
    ("from sbotlab.analyses import variants", {"variants"}),
    ("from sbotlab.analyses.phases import PHASES", {"phases"}),
    ("from .. import contracts\nfrom ..cli import UsageError", set()),
])
def test_imports_are_found(source, expected):
    assert imported_analyses(source) == expected
