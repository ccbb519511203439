"""Workflow configuration: a scale file (config/scales/<scale>.yaml) with user overrides on top.

Everything here uses only the standard library, yaml and jsonschema, so the
Snakefile can resolve and check the config without importing JAX.  Checks
happen in two layers, both before any job starts:

* ``workflow/schemas/config.schema.yaml``: each key's type and range;
* :func:`check`: what a per-key schema cannot say (finite numbers, keys that
  must agree with each other).

:func:`check_section` applies the schema of one section to the values a
command-line stage was given, so ``sbotlab evolve`` refuses what the workflow
would refuse, with the schema as the one place that says it.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import field
from pathlib import Path

import yaml

from sbotlab.data.io import read_yaml

SCALES = ("test", "quick", "paper")
# Which controller the stages after selection analyse: the one this build evolves and selects, or the
# committed reference build's (reference/paper/reference.json), with no evolution or selection run.
CHOSEN = ("evolved", "reference")
ROOT = Path(__file__).resolve().parents[2]
SCHEMA_PATH = ROOT / "workflow" / "schemas" / "config.schema.yaml"

# Evolution keys that change neither the random sequence nor any generation's
# result: a checkpoint made under other values of these resumes unchanged
# (``generations`` longer than before extends a finished run; ``batch_runs``
# evolves the same runs in one job instead of one job each).
RESUMABLE_EVOLUTION_KEYS = ("generations", "checkpoint_every", "batch_runs")
# Evolution keys that say how many runs there are and how they are scheduled,
# not how any one run evolves: no run's job depends on them.
BATCH_EVOLUTION_KEYS = ("runs", "batch_runs")


def knob(help: str, **kwargs):
    """A dataclass field that is a config key (sbotlab.settings.sections): ``help`` is its command-line help."""
    return field(metadata={"help": help}, **kwargs)


class ConfigError(ValueError):
    """A configuration that the workflow cannot run; the message names the key."""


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
            parsed = read_yaml(value)
        except yaml.YAMLError:
            return value
        return parsed if isinstance(parsed, (int, float, bool, list)) else value
    return value


def resolve(user_config: dict, scales_dir="config/scales") -> dict:
    """The scale's defaults overlaid with ``user_config``; ValueError naming a bad ``scale``."""
    user_config = _typed(dict(user_config))
    scale = user_config.get("scale", "quick")
    if scale not in SCALES:
        raise ConfigError(f"config key 'scale' must be one of {', '.join(SCALES)}; got {scale!r}")
    with open(Path(scales_dir) / f"{scale}.yaml") as fh:
        return merge(read_yaml(fh), user_config)


def checked(user_config: dict, scales_dir="config/scales") -> dict:
    """The config the workflow runs on: Snakemake's ``config`` resolved over its scale's file, then checked
    against the schema and across fields (before any job starts); ConfigError naming every problem."""
    return check(validate(resolve(user_config, scales_dir=scales_dir)))


def workflow_config(root=ROOT, overrides: dict | None = None) -> dict:
    """The config a plain ``snakemake`` in ``root`` resolves: config/config.yaml (with ``overrides`` on top)
    over its scale's file, checked."""
    root = Path(root)
    with open(root / "config" / "config.yaml") as fh:
        user = read_yaml(fh) or {}
    return check(resolve(merge(user, overrides or {}), scales_dir=root / "config" / "scales"))


def _non_finite(value, path=""):
    """Paths (a.b[2]) of every NaN or infinite number in a nested config."""
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _non_finite(v, f"{path}.{k}" if path else str(k))]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in _non_finite(v, f"{path}[{i}]")]
    if isinstance(value, float) and not math.isfinite(value):
        return [path]
    return []


def check(config: dict) -> dict:
    """Cross-field checks of a resolved, schema-valid config; ConfigError naming every problem found."""
    problems = [f"{p} must be a finite number" for p in _non_finite(config)]
    evo, sel = config.get("evolution", {}), config.get("selection", {})
    if {"population", "n_parents", "copies"} <= evo.keys() and evo["n_parents"] * evo["copies"] != evo["population"]:
        problems.append(
            f"evolution.population must equal evolution.n_parents x evolution.copies: "
            f"{evo['population']} != {evo['n_parents']} x {evo['copies']}"
        )
    if "first_generation" in sel and "generations" in evo and sel["first_generation"] >= evo["generations"]:
        problems.append(
            f"selection.first_generation ({sel['first_generation']}) must be below evolution.generations "
            f"({evo['generations']}): the selection pool would be empty"
        )
    levels = config.get("noise", {}).get("levels", [])
    repeated = sorted({v for v in levels if levels.count(v) > 1})
    if repeated:
        problems.append(f"noise.levels repeats {', '.join(map(str, repeated))}: each level must appear once")
    rt = config.get("robot_tests", {})
    profiles = rt.get("profiles", {})
    named = [(f"robot_tests.conditions.{k}.profile", c.get("profile")) for k, c in rt.get("conditions", {}).items()]
    if "sweep" in rt:
        named.append(("robot_tests.sweep.profile", rt["sweep"].get("profile")))
    for where, name in named:
        if name not in profiles:
            problems.append(f"{where} names an unknown profile {name!r} (robot_tests.profiles: {', '.join(profiles)})")
    spacing = config.get("scalability", {}).get("spacing")
    if isinstance(spacing, list) and len(spacing) == 2 and spacing[0] > spacing[1]:
        problems.append(f"scalability.spacing must be [low, high] with low <= high, got {spacing}")
    sw = config.get("swarm_evolution", {})
    if {"first_generation", "generations"} <= sw.keys() and sw["first_generation"] >= sw["generations"]:
        problems.append(
            f"swarm_evolution.first_generation ({sw['first_generation']}) must be below swarm_evolution.generations "
            f"({sw['generations']}): the N-robot selection pool would be empty"
        )
    if problems:
        raise ConfigError("invalid config: " + "; ".join(problems))
    return config


def chosen(config: dict) -> str:
    """``config``'s ``chosen`` ('evolved' where it names none: the default of config/config.yaml)."""
    return config.get("chosen", CHOSEN[0])


def build_name(config: dict) -> str:
    """The folder name of this build's outputs (data/, figures/, logs/, benchmarks/, the book): the scale,
    with '-reference' when it analyses the reference controller, so the two never overwrite each other."""
    return config["scale"] if chosen(config) == "evolved" else f"{config['scale']}-reference"


def _schema() -> dict:
    with open(SCHEMA_PATH) as fh:
        return read_yaml(fh)


_TYPE_NAMES = {"integer": "an integer", "number": "a number", "boolean": "true or false", "string": "a string",
               "array": "a list", "object": "a mapping", "null": "empty"}
_BOUNDS = (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="), ("exclusiveMaximum", "<"))


def allowed_values(schema: dict) -> str:
    """What a schema allows, in words: 'an integer >= 0', 'one of racing, exhaustive', 'a list of 2 to 2 ...'."""
    if "enum" in schema:
        return "one of " + ", ".join(map(str, schema["enum"]))
    kinds = schema.get("type", [])
    words = " or ".join(_TYPE_NAMES.get(k, k) for k in ([kinds] if isinstance(kinds, str) else kinds)) or "a value"
    bounds = [f"{op} {schema[key]:g}" for key, op in _BOUNDS if key in schema]
    if bounds:
        words += " " + " and ".join(bounds)
    if "minItems" in schema or "maxItems" in schema:
        words += f" of {schema.get('minItems', 0)} to {schema.get('maxItems', 'any number of')} items"
    if isinstance(schema.get("items"), dict):
        words += f", each {allowed_values(schema['items'])}"
    if "description" in schema and schema.get("type") in ("integer", "number"):
        words += f" ({schema['description']})"
    return words


def _brief(value, limit=60) -> str:
    text = json.dumps(value, default=str) if not isinstance(value, float) or math.isfinite(value) else str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _schema_problem(error, where: str) -> str:
    """One line for one schema error: the key, the value and the rule it breaks (never the whole instance)."""
    key = where
    for part in error.path:
        key += f"[{part}]" if isinstance(part, int) else f".{part}" if key else str(part)
    key = key or "the config"
    if error.validator == "additionalProperties" and isinstance(error.instance, dict):
        known = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(known))
        return f"{key}: unknown key(s) {', '.join(map(str, extra))}" + (f" (keys: {', '.join(known)})" if known else "")
    if error.validator == "required":
        return f"{key}: {error.message.split(' is a ')[0]} is missing"
    if error.validator in ("type", "enum", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum",
                           "minItems", "maxItems"):
        return f"{key} = {_brief(error.instance)}: must be {allowed_values(error.schema)}"
    return f"{key} = {_brief(error.instance)}: {error.message if len(error.message) < 120 else error.validator}"


def schema_problems(values, schema: dict, where: str = "") -> list[str]:
    """A line per schema error and per non-finite number of ``values`` (the schema's ``$defs`` are resolved)."""
    import jsonschema

    errors = sorted(jsonschema.Draft202012Validator(schema).iter_errors(values), key=lambda e: list(map(str, e.path)))
    # One line per key and rule: a list's first bad item stands for the others (never a line per item).
    first = {}
    for e in errors:
        first.setdefault((tuple(p for p in e.path if not isinstance(p, int)), e.validator), e)
    problems = [_schema_problem(e, where) for e in first.values()]
    prefix = f"{where}." if where else ""
    non_finite = [f"{prefix}{p}" for p in _non_finite(values)]
    return problems + [f"{key} must be a finite number" for key in non_finite
                       if not any(line.startswith(f"{key} ") for line in problems)]


def _sub_schema(part: dict) -> dict:
    return {**part, "$defs": _schema().get("$defs", {})}


def validate(config: dict) -> dict:
    """Check a resolved config against the workflow schema; ConfigError with a line per problem."""
    problems = schema_problems(config, _schema())
    if problems:
        raise ConfigError("invalid config: " + "; ".join(problems))
    return config


def check_section(section: str, values: dict) -> dict:
    """Validate ``values`` against the schema of config section ``section`` (keys it lacks are not required)."""
    sub = _sub_schema(_schema()["properties"][section])
    sub.pop("required", None)
    problems = schema_problems(values, sub, section)
    if problems:
        raise ConfigError("; ".join(problems))
    return values


def check_world(overrides: dict) -> dict:
    """Validate WorldParams overrides (``--world``, a variant's ``world``) against the schema's ``$defs.world``."""
    problems = schema_problems(overrides, _sub_schema(_schema()["$defs"]["world"]), "world")
    if problems:
        raise ConfigError("; ".join(problems))
    return overrides


def checkpoint_tag(evolution: dict) -> str:
    """A short digest of the evolution settings a checkpoint depends on.

    Runs of other settings get other checkpoint files, so changing, say, the
    mutation rate starts afresh instead of meeting a checkpoint it cannot use,
    while changing only ``generations`` (extending a run) or ``checkpoint_every``
    finds and resumes the same checkpoint.
    """
    keep = {k: v for k, v in evolution.items() if k not in (*RESUMABLE_EVOLUTION_KEYS, *BATCH_EVOLUTION_KEYS)}
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:10]
