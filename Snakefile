# sbotlab: reproduce "Evolving Self-Assembly in Autonomous Homogeneous Robots".
#   snakemake --cores 2                     # quick scale (default)
#   snakemake --cores 2 --config scale=paper
# Stages live in workflow/rules/*.smk, one file per stage; each appends its
# final targets to ALL_TARGETS.
import json
import sys
from pathlib import Path

import yaml
from snakemake.utils import validate

configfile: "config/config.yaml"

SCALES = ("test", "quick", "paper")
_scale = config.get("scale", "quick")
if _scale not in SCALES:
    raise ValueError(f"config key 'scale' must be one of {', '.join(SCALES)}; got {_scale!r}")


def _merge(base, override):
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


with open(f"config/scales/{_scale}.yaml") as _fh:
    _resolved = _merge(yaml.safe_load(_fh), config)
config.clear()
config.update(_resolved)
validate(config, "workflow/schemas/config.schema.yaml")

SCALE = config["scale"]
DATA = f"data/{SCALE}"
FIGURES = f"figures/{SCALE}"
LOGS = f"logs/{SCALE}"
BENCH = f"benchmarks/{SCALE}"
PY = sys.executable  # the interpreter running snakemake, so rules use the same environment
SBOTLAB = f"{PY} -m sbotlab"

# The resolved config, embedded by every job into its datasets' provenance.
CONFIG_JSON = f"{DATA}/config.json"
Path(DATA).mkdir(parents=True, exist_ok=True)
_config_text = json.dumps(config, indent=2, sort_keys=True)
if not Path(CONFIG_JSON).exists() or Path(CONFIG_JSON).read_text() != _config_text:
    Path(CONFIG_JSON).write_text(_config_text)

ALL_TARGETS = []

include: "workflow/rules/evolution.smk"
include: "workflow/rules/selection.smk"
include: "workflow/rules/posteval.smk"
include: "workflow/rules/noise.smk"
include: "workflow/rules/phases.smk"
include: "workflow/rules/book.smk"


rule all:
    default_target: True
    input:
        ALL_TARGETS,
