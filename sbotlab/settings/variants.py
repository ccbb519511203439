"""Reconstruction variants: named sets of overrides of the world, noise and GA settings.

The workflow config's ``variants:`` section maps a name to overrides::

    variants:
      motor_relative:
        description: motor noise Z (1 + U[+-0.1]) instead of Z + U[+-0.1]
        world: {motor_noise_relative: true}
      sigma_one:
        evolution: {mutation_sigma: 1.0}

``world`` holds :class:`sbotlab.engine.params.WorldParams` fields (the engine's
modelling switches among them); the other sections override the scale's
settings of the same name.  Each variant's resolved config is the main
config with its overrides merged in, validated against the workflow schema
like the main one, so a bad name or key stops the workflow before any job.
The baseline is the main results (``data/<scale>/``), never recomputed.

This module is read at DAG-parse time: standard library and yaml only.
"""
from __future__ import annotations

import json
import re

from sbotlab.settings.config import merge

BASELINE = "baseline"
NAME_PATTERN = r"^[a-z][a-z0-9_]*$"
SECTIONS = ("description", "world", "evolution", "selection", "posteval", "noise", "phases", "pool_roles")


def resolve(config: dict, validate=None) -> dict:
    """{name: resolved config} for every variant of ``config``; ValueError naming a bad one.

    ``validate(cfg)`` checks a resolved config (the workflow passes the
    schema check); it is called on every variant's config.
    """
    variants = config.get("variants") or {}
    if not isinstance(variants, dict):
        raise ValueError(f"config key 'variants' must be a mapping of names to overrides, got {type(variants).__name__}")
    base = {k: v for k, v in config.items() if k != "variants"}
    out = {}
    for name, overrides in variants.items():
        if name == BASELINE:
            raise ValueError(f"variant name {BASELINE!r} is reserved: the baseline is the main results")
        if not isinstance(name, str) or not re.match(NAME_PATTERN, name):
            raise ValueError(f"variant name {name!r} must match {NAME_PATTERN} (lower case, digits, underscores)")
        overrides = overrides or {}
        if not isinstance(overrides, dict):
            raise ValueError(f"variant {name!r}: overrides must be a mapping, got {type(overrides).__name__}")
        unknown = sorted(set(overrides) - set(SECTIONS))
        if unknown:
            raise ValueError(f"variant {name!r}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(SECTIONS)}")
        resolved = merge(base, {k: v for k, v in overrides.items() if k != "description"})
        resolved["world"] = dict(overrides.get("world") or {})
        resolved["variant"] = {"name": name, "description": str(overrides.get("description", ""))}
        if validate is not None:
            try:
                validate({k: v for k, v in resolved.items() if k not in ("world", "variant")} | {"variants": {name: overrides}})
            except Exception as exc:  # the schema's own message names the key
                raise ValueError(f"variant {name!r}: {exc}") from None
        out[name] = resolved
    return out


def world_json(variant_config: dict) -> str:
    """The variant's world overrides as the JSON that ``sbotlab --world`` reads."""
    return json.dumps(variant_config.get("world") or {}, sort_keys=True)
