"""Workflow configuration: a scale file (config/scales/<scale>.yaml) with user overrides on top."""
from __future__ import annotations

from pathlib import Path

import yaml

SCALES = ("test", "quick", "paper")


def merge(base: dict, override: dict) -> dict:
    """Recursive dict merge; values in ``override`` win."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def _typed(value):
    """Snakemake's ``--config key={a: 1}`` leaves nested leaves as strings: read them as YAML scalars."""
    if isinstance(value, dict):
        return {k: _typed(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_typed(v) for v in value]
    if isinstance(value, str):
        try:
            parsed = yaml.safe_load(value)
        except yaml.YAMLError:
            return value
        return parsed if isinstance(parsed, (int, float, bool, list)) else value
    return value


def resolve(user_config: dict, scales_dir="config/scales") -> dict:
    """The scale's defaults overlaid with ``user_config``; ValueError naming a bad ``scale``."""
    user_config = _typed(dict(user_config))
    scale = user_config.get("scale", "quick")
    if scale not in SCALES:
        raise ValueError(f"config key 'scale' must be one of {', '.join(SCALES)}; got {scale!r}")
    with open(Path(scales_dir) / f"{scale}.yaml") as fh:
        return merge(yaml.safe_load(fh), user_config)
