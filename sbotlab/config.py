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


def resolve(user_config: dict, scales_dir="config/scales") -> dict:
    """The scale's defaults overlaid with ``user_config``; ValueError naming a bad ``scale``."""
    scale = user_config.get("scale", "quick")
    if scale not in SCALES:
        raise ValueError(f"config key 'scale' must be one of {', '.join(SCALES)}; got {scale!r}")
    with open(Path(scales_dir) / f"{scale}.yaml") as fh:
        return merge(yaml.safe_load(fh), user_config)
