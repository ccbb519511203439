"""The command-line checks every command shares: ``UsageError`` and the argument checks that raise it.

They live below the engine so that each stage's command-line tail (its ``*_arguments`` function) can use
them without importing the command table (``sbotlab.cli``), which imports every stage.
"""
from __future__ import annotations

import importlib
import json
import os
from pathlib import Path

from sbotlab.data.seeds import is_seed


class UsageError(Exception):
    """A bad command-line argument: ``main`` prints the command's usage and this message, exit status 2."""


def load_workflow_config(path) -> dict:
    """The resolved workflow config a command was run under (JSON or YAML file), for provenance.

    A missing or unparsable file stops the command with a message and exit status 1.
    """
    if path is None:
        return {}
    p = Path(path)
    if not p.exists():
        raise SystemExit(f"error: workflow config not found: {p}")
    import yaml

    from sbotlab.data.io import read_yaml

    try:
        text = p.read_text()
        loaded = json.loads(text) if p.suffix == ".json" else (read_yaml(text) or {})
    except (OSError, ValueError, yaml.YAMLError) as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise SystemExit(f"error: cannot read workflow config {p}: {exc}") from exc
    if not isinstance(loaded, dict):
        raise SystemExit(f"error: workflow config {p} must hold a mapping, not {type(loaded).__name__}")
    return loaded


def writable_output(path) -> Path:
    """``path``, once its folder exists (made if need be) and is writable; UsageError (exit 2) otherwise."""
    p = Path(path)
    folder = p.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create output folder {folder}: {exc.strerror}") from exc
    if not os.access(folder, os.W_OK):
        raise UsageError(f"output folder is not writable: {folder}")
    if p.exists() and p.is_dir():
        raise UsageError(f"output path is a folder: {p}")
    return p


def check_positive(args, *names, what="must be >= 1") -> None:
    """UsageError naming the first of the integer options ``names`` that is below 1."""
    for name in names:
        if getattr(args, name) < 1:
            raise UsageError(f"--{name.replace('_', '-')} {what}, got {getattr(args, name)}")


def check_seed(value, option="--seed") -> None:
    """UsageError unless ``value`` is a seed (an integer in [0, 2**32))."""
    if not is_seed(value):
        raise UsageError(f"{option} must be in [0, 2**32), got {value}")


def resolve(target: str):
    """The function named by ``"module:function"`` (imports the module)."""
    module, _, function = target.partition(":")
    return getattr(importlib.import_module(module), function)
