# Shared by every stage: the resolved and checked config, paths, the job
# environment, the helpers of the Snakefile's own rules, the settings a job
# reads (kept in its params), the reconstruction variants' input and
# parameter functions (workflow/rules/variants.smk) and the figures' input
# function (workflow/rules/figures.smk).  Functions only, no rules.
# A job's command reads its settings from the config file (sbotlab/settings/sections.py);
# a rule passes that file and paths only.
import json
import os
import shlex
import sys
from pathlib import Path
from types import SimpleNamespace

from snakemake.exceptions import WorkflowError

from sbotlab.settings.config import BATCH_EVOLUTION_KEYS
from sbotlab.settings.config import build_name
from sbotlab.settings.config import chosen as chosen_controller
from sbotlab.settings.config import checked as checked_config
from sbotlab.settings.config import checkpoint_tag
from sbotlab.settings.config import validate as validate_config
from sbotlab.tools.datacheck import workflow_stop
from sbotlab.tools.estimate import job_runtime_minutes
from sbotlab.tools.locks import clear_stale_lock, record_owner
from sbotlab.plots import figures as _figures
from sbotlab.book import reference as _reference
from sbotlab.settings import variants as _variants

# The schema (workflow/schemas/config.schema.yaml: a line per bad key, its value and the rule) and the
# cross-field checks, before any job starts.
_resolved = checked_config(config)
config.clear()
config.update(_resolved)

# A snakemake killed on this machine leaves its lock behind; a plain rerun
# removes it once the process that held it is gone (sbotlab/tools/locks.py).
clear_stale_lock()

SCALE = config["scale"]
# 'evolved': this build evolves and selects its controller; 'reference': the stages after selection
# analyse the committed reference build's controller, and evolution and selection do not run.
CHOSEN = chosen_controller(config)
BUILD = build_name(config)  # the outputs' folder name: the scale, or '<scale>-reference'
DATA = f"data/{BUILD}"
REFERENCE_RECORD = str(_reference.RECORD)  # the committed reference build's record (sbotlab/book/reference.py)
if CHOSEN == "reference":
    try:  # a missing or damaged record stops the workflow before any job starts
        _reference.load(REFERENCE_RECORD)
    except _reference.ReferenceError as _exc:
        raise WorkflowError(f"chosen: reference needs the reference build's record: {_exc}")

# No job may read a damaged dataset (truncated, or breaking its contract), and Snakemake must not
# delete the outputs of the jobs it would rerun around it: stop before planning any, naming each
# file and its rebuild command (sbotlab/tools/datacheck.py).  Jobs of a run re-parse this file: not there.
if not (workflow.remote_exec or workflow.subprocess_exec):
    _damaged = workflow_stop(DATA)
    if _damaged:
        raise WorkflowError(_damaged)
FIGURES = f"figures/{BUILD}"
# The robot counts the N-robot study evolves for (workflow/rules/swarm.smk); none when the build analyses the
# reference controller.
SWARM_N = [int(n) for n in config["swarm_evolution"]["n_robots"]] if CHOSEN == "evolved" else []
LOGS = f"logs/{BUILD}"
BENCH = f"benchmarks/{BUILD}"
# Jobs find `python` on PATH: the environment running snakemake, or the rule's
# conda environment under --sdm conda.  No absolute path goes into a rule's
# params, so the same checkout reached through another path (a symlink, a
# moved folder) schedules no reruns.
_job_path = [str(Path(sys.executable).parent), os.environ.get("PATH", os.defpath)]
os.environ["PATH"] = os.pathsep.join(_job_path)
PYTHON = "python"
SBOTLAB = f"{PYTHON} -m sbotlab"

# The resolved config, embedded by every job into its datasets' provenance.
# Never written while parsing: a dry run, or a second snakemake beside a
# running one, must not change what the running jobs record.  `onstart`
# writes it once this run holds the working directory's lock and before any
# job starts; the rule `workflow_config` declares it to the DAG, so the book's
# pages that show the config re-execute when it changes.
CONFIG_JSON = f"{DATA}/config.json"
CONFIG_TEXT = json.dumps(config, indent=2, sort_keys=True)
PROVENANCE_FILES = {CONFIG_JSON: CONFIG_TEXT}  # path -> text; the variants stage adds its own

# Rules take the command and the config file through params (not as file
# inputs: a changed noise setting must not re-run evolution).
COMMON = {"sbotlab": SBOTLAB, "config_json": CONFIG_JSON}

conda_env = "../envs/sbotlab.yaml"  # relative to workflow/rules/


def write_workflow_config():
    """Write each resolved config of PROVENANCE_FILES that is missing or changed (atomically)."""
    from sbotlab.data.io import write_bytes_atomic

    for path, text in PROVENANCE_FILES.items():
        if not Path(path).exists() or Path(path).read_text() != text:
            write_bytes_atomic(text.encode(), path)


def every_named_file():
    """Every file named without a wildcard in the inputs or outputs of the workflow's steps.

    All of them are targets, so a deleted intermediate dataset (a run, the
    combined evolution, a selection chunk) is rebuilt, not silently missing
    while the files made from it look up to date.  The figure jobs' files are
    not: a build targets the figures of the datasets it makes (FIGURES_MADE,
    figures.smk), and a reference build makes no evolution to draw.
    """
    files = []
    for r in workflow.rules:
        if r.name == "all" or r.name.startswith(_figures.RULE_PREFIX):
            continue
        for f in [*r.input, *r.output]:
            if isinstance(f, str) and "{" not in f and f not in files:
                files.append(f)
    return files


def settings(**sections):
    """A job's settings as one params value: each job reads them from the config file, and Snakemake
    re-runs the job when this text changes, so it holds exactly what the job uses (the sections, or
    parts of them, passed here)."""
    return json.dumps(sections, sort_keys=True)


def run_settings(evo):
    """The evolution settings one run depends on: not how many runs there are, nor how they are scheduled."""
    return settings(evolution={k: v for k, v in evo.items() if k not in BATCH_EVOLUTION_KEYS})


# One job evolving all runs of an evolution section (evolution.batch_runs: true).
EVOLVE_RUNS_SHELL = (
    "{params.sbotlab} evolve --seed {params.seeds} --out {output} --checkpoint {params.checkpoints} "
    "--no-progress --workflow-config {params.config_json} > {log} 2>&1"
)


def evolve_runs_resources(cfg):
    """Runtime (minutes) and memory of the one job that evolves all runs of the config ``cfg``.

    Memory as one run's job: 20 runs of 100 genotypes in one batch peaked at 541 MB (docs/measurements/2026-12-performance-history.md).
    """
    return {"runtime": job_runtime_minutes("evolve_runs", cfg), "mem_mb": 2000}


def swarm_config(cfg, n):
    """The resolved config of the N-robot study's robot count ``n``: section evolution with swarm_evolution's runs
    and generations, and swarm_evolution naming this ``n`` alone."""
    sw = cfg["swarm_evolution"]
    return {**cfg, "evolution": {**cfg["evolution"], "runs": sw["runs"], "generations": sw["generations"]},
            "swarm_evolution": {**sw, "n_robots": [int(n)]}}


def swarm_cfg(wc):
    """The resolved config of the N-robot study's robot count ``wc.n`` (SWARM_CONFIGS: workflow/rules/swarm.smk)."""
    return SWARM_CONFIGS[int(wc.n)]


def swarm_config_json(wc):
    return f"{DATA}/swarm/n{wc.n}/config.json"


def swarm_checkpoint_tag(cfg, n):
    """An N-robot run's checkpoint tag: its evolution settings and its robot count."""
    return checkpoint_tag({**cfg["evolution"], "n_robots": int(n)})


def validate_variant(cfg):
    """Check a variant's resolved config against the workflow schema."""
    validate_config(cfg)


def variant_cfg(wc):
    return VARIANTS[wc.variant]


def variant_params(**extra):
    """Params of a reused stage (as a dict): the variant's command (with --world) and config file, plus ``extra``."""
    return dict(
        sbotlab=lambda wc: f"{SBOTLAB} --world {shlex.quote(_variants.world_json(variant_cfg(wc)))}",
        config_json=lambda wc: f"{DATA}/variants/{wc.variant}/config.json",
        **extra,
    )


def variant_checkpoint(wc):
    """A variant run's checkpoint; its tag covers the variant's world as well as its evolution settings."""
    cfg = variant_cfg(wc)
    tag = checkpoint_tag({**cfg["evolution"], "world": _variants.world_json(cfg)})
    return f"{DATA}/variants/{wc.variant}/checkpoints/run{wc.seed}-{tag}.nc"


def variant_runs(wc):
    return [f"{DATA}/variants/{wc.variant}/runs/run{s}.nc" for s in range(1, variant_cfg(wc)["evolution"]["runs"] + 1)]


def variant_chunks(wc):
    return [f"{DATA}/variants/{wc.variant}/selection/chunk{k}.nc" for k in range(variant_cfg(wc)["selection"]["chunks"])]


def noise_params():
    return variant_params(settings=lambda wc: settings(noise=variant_cfg(wc)["noise"]))


