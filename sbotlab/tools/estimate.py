"""Projected wall time of the workflow at any scale, from a short measured sample: ``sbotlab estimate --scale paper``.

The estimate multiplies measured unit costs by the work each job does:

- the engine's steady seconds per trial-step (wall and CPU time), measured on
  an evolution-sized batch of random genotypes (their trials last longer
  than evolved controllers' do, so this errs long);
- the fixed cost of a job of each kind, measured by running real sbotlab
  commands of that kind at a tiny size, each in a fresh process as Snakemake
  runs them: an engine job (``sbotlab evolve`` of one generation of 10
  genotypes: start-up, JAX, compilation, datasets written), a data job
  (``sbotlab evolution-combine`` on its output) and a figure job
  (the two figures of that evolution, ``sbotlab figure sbotlab-evolution-curves,sbotlab-run-table``, as
  the workflow's rule ``figures_evolution`` draws them);
- the execution of one book chapter (a Jupyter kernel running a minimal
  notebook through ``python -m sbotlab.cli.book execute``), measured in a subprocess.

``--measure-only --json`` prints these unit costs alone, and ``--unit-costs FILE`` projects from such a
file instead of measuring: a build measures them once (rule ``book_unit_costs``,
``data/<build>/unit_costs.json``), for its Performance chapter.

The jobs come from Snakemake's own dry run of the scale (``--forceall -n``),
so every rule is counted as often as it runs; a reconstruction variant's
rule (``variant_*``) costs what the rule it reuses costs.  A job of an
engine rule costs the engine job's fixed cost plus its trial-steps at the
measured rate; a figure or data job its kind's fixed cost; a chapter the
chapter sample.  Raced selection runs a fraction of the exhaustive
member-trials; that fraction is read from a selection dataset measured at
some scale (``--racing-from``), or else the exhaustive cost is used and the
output says so.  Wall time on ``cores`` cores: for each rule, the larger of
its longest job and its total over ``cores``, summed over rules.  The
projection uses wall times, so it describes the machine as loaded while it
measured; a second projection uses CPU times throughout (the cores to
themselves), and ``job_cpu_seconds`` is the CPU time of all jobs together,
comparable with the ``cpu_time`` of Snakemake's benchmark files.
"""
from __future__ import annotations

import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sbotlab.data import paper
from sbotlab.data.io import read_yaml
from sbotlab.engine.rows import computed_rows
from sbotlab.settings.arguments import UsageError, check_positive

# The job samples: real commands at a tiny size, run one after the other in a fresh folder.
_TINY_EVOLUTION = ["--generations", "1", "--population", "10", "--n-parents", "2", "--copies", "5",
                   "--theta-n", "2", "--trials-per-duplet", "1", "--checkpoint-every", "1", "--no-progress"]
JOB_SAMPLES = (
    ("engine_job", ["evolve", "--seed", "1", "--out", "run1.nc", "--checkpoint", "ckpt1.nc", *_TINY_EVOLUTION]),
    ("data_job", ["evolution-combine", "run1.nc", "--out", "evolution.nc"]),
    # the job of rule figures_evolution: the figures of one dataset in one job (sbotlab.plots.figures.groups)
    ("figure_job", ["figure", "sbotlab-evolution-curves,sbotlab-run-table", "evolution.nc", "--out-dir", "figures"]),
)
JOB_SAMPLE_REPEATS = 2  # runs of each job sample; a job's cost is their median
NOTEBOOK = """---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
kernelspec:
  display_name: Python 3
  language: python
  name: python3
---

# Sample

```{code-cell} ipython3
import numpy as np, pandas as pd, matplotlib.pyplot as plt, xarray as xr
from sbotlab import plots
from sbotlab.book import chapter
fig, ax = plt.subplots()
ax.plot(np.arange(100))
chapter.show_figure(fig, "a sample figure")
```
"""
# Rules whose jobs run the engine, figure rules, and chapters; any other rule is a data job.
# A variant's rule (variant_<rule>) is costed as <rule>.
ENGINE_RULES = ("evolve", "evolve_runs", "select_chunk", "race_sample", "posteval", "noise_sweep", "noise_breakdown", "phases",
                "traces", "snapshots", "pool_roles", "run_findings", "role_map", "robot_tests", "scalability",
                "swarm_evolve", "swarm_select", "book_engine_speed")
# A recorded trial (every step's state kept) costs about this many evaluated ones.
RECORDED_TRIAL_COST = 10
# Rules whose trials all run to the robot-test protocol's time cap (frozen once they end).
TIME_CAP_RULES = ("robot_tests", "scalability")
FIGURE_RULE_PREFIX = "figures_"  # workflow/rules/figures.smk: one job per dataset, for all of its figures
NOTEBOOK_RULES = ("book_notebook", "book")
# Rules that Snakemake runs itself, in its own process: no job to start.
LOCAL_RULES = ("all", "workflow_config")
VARIANT_PREFIX = "variant_"


# The N-robot study's rules that reuse a stage's rule as they are (workflow/rules/swarm.smk).
SWARM_REUSED = {"swarm_evolution_combined": "evolution_combined", "swarm_scalability": "scalability",
                "swarm_figures": "figures_scalability"}


def base_rule(rule: str) -> str:
    """The rule a variant's or the N-robot study's rule reuses (variant_evolve -> evolve,
    variant_evolve_runs_<name> -> evolve_runs, swarm_scalability -> scalability)."""
    if rule.startswith(VARIANT_PREFIX + "evolve_runs_"):
        return "evolve_runs"
    if rule in SWARM_REUSED:
        return SWARM_REUSED[rule]
    return rule[len(VARIANT_PREFIX):] if rule.startswith(VARIANT_PREFIX) else rule


def _pairs(theta_n: int) -> int:
    return theta_n * (theta_n + 1) // 2


def pool_size(config: dict, pooled_runs: int) -> int:
    ev, sel = config["evolution"], config["selection"]
    per_run = max(0, -(-(int(ev["generations"]) - int(sel["first_generation"])) // int(sel["stride"])))
    return int(pooled_runs) * per_run


def default_pooled_runs(config: dict) -> int:
    """Runs assumed to reach the selection pool: the paper pooled the 4 of its 20 runs that reached F = 100."""
    return min(int(config["evolution"]["runs"]), paper.value(paper.EVOLUTION, "runs_reaching_F100"))


def chunk_runtime_minutes(config: dict, pooled_runs: int | None = None) -> int:
    """Snakemake's ``runtime`` of one select-chunk job (minutes), as if every member were evaluated on
    every trial (no racing) and ``pooled_runs`` pooled (default: every run)."""
    return job_runtime_minutes("select_chunk", config, pooled_runs)


def paper_selection_core_hours(seconds_per_trial: float) -> float:
    """Core-hours of the paper's exhaustive selection (its pool on its trial set) at ``seconds_per_trial``."""
    return seconds_per_trial * paper.POOL_SIZE * paper.value(paper.SELECTION, "trials") / 3600.0


# A step of the N-robot engine (sbotlab.engine.swarm) costs about this many two-robot engine steps per robot:
# measured on the evolution trial sets with random genotypes, 0.24, 0.77 and 3.2 CPU-s a generation for
# N = 2, 3 and 4 against 0.11 for the two-robot engine (book/reconstruction.md, "trials for evolving N robots"):
# 2.2, 3.5 and 5.5 two-robot steps per step, about 1.1 N.
SWARM_STEP_COST = 1.1


def robot_cost(n_robots) -> float:
    """Two-robot trials' worth of one N-robot trial of the same length (the N-robot engine's, SWARM_STEP_COST)."""
    return SWARM_STEP_COST * int(n_robots)


def swarm_trials(n_robots: int, evolution: dict) -> float:
    """One genotype's N-robot evolution trial set (sbotlab.engine.params.evolution_trials) in two-robot trials of
    the evolution's length: robot_cost(N) each, and (N - 1) times section 5's step limit."""
    from sbotlab.engine.params import evolution_limits, evolution_trials

    combos, repeats = evolution_trials(n_robots, int(evolution["theta_n"]))
    return combos * repeats * robot_cost(n_robots) * evolution_limits(n_robots)[0] / paper.MAX_STEPS


def job_trials(rule: str, config: dict, pooled_runs: int, racing_fraction: float) -> float:
    """Trials one job of ``rule`` simulates (multiply by the mean trial length for trial-steps)."""
    ev, sel, pe, ns, ph = (config.get(k, {}) for k in ("evolution", "selection", "posteval", "noise", "phases"))
    rule = base_rule(rule)
    if rule == "evolve":
        return int(ev["generations"]) * int(ev["population"]) * _pairs(int(ev["theta_n"])) * int(ev["trials_per_duplet"])
    if rule == "evolve_runs":  # all runs in one job
        return int(ev["runs"]) * job_trials("evolve", config, pooled_runs, racing_fraction)
    if rule == "pool_roles":  # the top pool members, each on the post-evaluation's trials
        return int(config["pool_roles"]["top"]) * job_trials("posteval", config, pooled_runs, racing_fraction)
    if rule == "run_findings":  # per run and generation read: its post-evaluation, short noise sweep and traces
        rf = config["run_findings"]
        per_controller = (_pairs(int(pe["theta_n"])) * int(rf["trials_per_duplet"])
                          + 3 * len(rf["noise_levels"]) * int(rf["noise_trials"])
                          + RECORDED_TRIAL_COST * int(rf["ra_trials"]))
        read = -(-int(ev["generations"]) // int(rf["stride"]))  # every stride-th generation, the last included
        return int(ev["runs"]) * read * per_controller
    if rule == "role_map":  # the chosen and each run's controller: the grid and the noise test
        rm = config["role_map"]
        per_controller = _pairs(int(pe["theta_n"])) * (int(rm["distance_steps"]) * int(rm["offset_steps"]) ** 2
                                                       + int(rm["noise_starts"]) * (1 + int(rm["noise_repeats"])))
        return (int(ev["runs"]) + 1) * per_controller
    if rule == "select_chunk":
        n = _pairs(int(sel["theta_n"])) * int(sel["trials_per_duplet"])
        fraction = racing_fraction if sel.get("method", "exhaustive") == "racing" else 1.0
        return pool_size(config, pooled_runs) / int(sel["chunks"]) * n * fraction
    if rule == "race_sample":  # one chunk of another scale's size, raced at its settings, on this scale's pool
        from sbotlab.settings.config import workflow_config

        target = workflow_config(overrides={"scale": config["race_sample"]["of"]})
        ts = target["selection"]
        per_chunk = -(-pool_size(target, default_pooled_runs(target)) // int(ts["chunks"]))
        here = pooled_runs * max(0, int(ev["generations"]) - int(sel["first_generation"])) // int(ts["stride"])
        return min(here, per_chunk) * _pairs(int(ts["theta_n"])) * int(ts["trials_per_duplet"]) * racing_fraction
    if rule == "posteval":
        return _pairs(int(pe["theta_n"])) * int(pe["trials_per_duplet"])
    if rule == "noise_sweep":
        return len(ns["levels"]) * 3 * int(ns["trials"])  # three trial conditions per level
    if rule == "noise_breakdown":
        return len(ns["levels"]) * 4 * int(ns["trials"])  # four noise sources switched per level
    if rule == "traces":  # every step of every trial recorded
        return RECORDED_TRIAL_COST * int(ph["trials"])
    if rule == "robot_tests":  # each condition and each sweep strength on Theta_8 x trials_per_duplet, padded
        rt = config["robot_tests"]
        rows = computed_rows(_pairs(paper.ROBOT_TEST_THETA_N) * int(rt["trials_per_duplet"]))
        return (len(rt["conditions"]) + len(rt["sweep"]["strengths"])) * rows
    if rule == "scalability":  # N robots cost about robot_cost(N) two-robot trials
        sc = config["scalability"]
        return int(sc["trials"]) * sum(robot_cost(n) for n in sc["n_robots"])
    if rule in ("swarm_evolve", "swarm_select"):  # per job of one robot count, the mean over the study's counts
        sw = config["swarm_evolution"]
        ns = [int(n) for n in sw["n_robots"]]
        if not ns:
            return 0.0
        if rule == "swarm_evolve":  # one run: each generation's population on the N-robot trial set
            per_n = [int(sw["generations"]) * int(ev["population"]) * swarm_trials(n, ev) for n in ns]
        else:  # the pool (every run, as job_runtime_minutes assumes) and each run's last best, repeated trial sets
            members = int(sw["runs"]) * (-(-(int(sw["generations"]) - int(sw["first_generation"])) // int(sw["stride"])) + 1)
            per_n = [members * int(sw["repeats"]) * swarm_trials(n, ev) for n in ns]
        return sum(per_n) / len(per_n)
    return 0.0  # recording a handful of trials: start-up and compilation dominate


# Snakemake's ``runtime`` of a job (minutes), the limit a cluster holds it to: its trials (job_trials, no
# racing) at RUNTIME_SECONDS_PER_TRIAL each on one core, times RUNTIME_SAFETY, rounded up, plus RUNTIME_START_MINUTES
# for start-up and compilation, and never under RUNTIME_FLOOR_MINUTES.  3e-4 s is a trial of all 250 steps
# at 1.2 us a step, several times the engine's cost measured under load; a trial that runs to the
# robot-test protocol's time cap costs that many steps' share of it.
RUNTIME_SECONDS_PER_TRIAL = 3e-4
RUNTIME_SAFETY = 2.0
RUNTIME_START_MINUTES = 5
RUNTIME_FLOOR_MINUTES = 10


def job_runtime_minutes(rule: str, config: dict, pooled_runs: int | None = None) -> int:
    """Snakemake's ``runtime`` (minutes) of one job of ``rule`` (a variant's rule as the rule it reuses) under
    ``config``, with ``pooled_runs`` runs in the selection pool (default: every run)."""
    pooled = int(config["evolution"]["runs"]) if pooled_runs is None else int(pooled_runs)
    trials = job_trials(rule, config, pooled, 1.0)
    if base_rule(rule) in TIME_CAP_RULES:
        trials *= int(config["robot_tests"]["time_cap"]) / paper.MAX_STEPS
    minutes = round(trials * RUNTIME_SECONDS_PER_TRIAL * RUNTIME_SAFETY / 60, 6)  # 399.99999... is 400
    return max(RUNTIME_FLOOR_MINUTES, math.ceil(minutes) + RUNTIME_START_MINUTES)


def _dry_run(root, *args) -> str:
    """What Snakemake's dry run of every job (``--forceall``) in ``root`` prints; RuntimeError if it fails."""
    cmd = [sys.executable, "-m", "snakemake", "-n", "--forceall", "--nolock", *args]
    out = subprocess.run(cmd, cwd=root, capture_output=True, text=True)
    if out.returncode != 0:
        # Snakemake writes some of its errors (a missing input) to stdout
        raise RuntimeError(f"snakemake dry run failed:\n{out.stderr[-2000:]}\n{out.stdout[-2000:]}")
    return out.stdout + out.stderr


def snakemake_jobs(scale: str, root=".", extra=()) -> dict[str, int]:
    """Jobs per rule of the whole workflow at ``scale``, from Snakemake's dry run."""
    jobs, started = {}, False
    for line in _dry_run(root, "--quiet", "rules", "--config", f"scale={scale}", *extra).splitlines():
        if line.startswith("Job stats"):
            started = True
            continue
        m = re.match(r"^(\w+)\s+(\d+)\s*$", line.strip())
        if started and m and m.group(1) != "total":
            jobs[m.group(1)] = int(m.group(2))
    if not jobs:
        raise RuntimeError("snakemake dry run printed no job table")
    return jobs


def measure_engine(repeats: int = 3, seed: int = 0) -> dict:
    """Steady seconds per executed trial-step, compilation seconds and mean trial length on an evolution batch."""
    from sbotlab.tools import bench
    from sbotlab.engine import evaluate

    g, tr = bench.bench_batch(100, 40, seed)
    t0 = time.perf_counter()
    evaluate.run_trials(g, tr)
    first = time.perf_counter() - t0
    times, cpu, executed, needed = [], [], 0, 0
    for _ in range(repeats):
        count = evaluate.ExecutedSteps()
        t0, c0 = time.perf_counter(), time.process_time()
        raw = evaluate.run_trials(g, tr, executed=count)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        executed, needed = count.trial_steps, int(raw["end_step"].sum())
    median = statistics.median(times)
    return {
        "s_per_trial_step": median / needed,
        "cpu_s_per_trial_step": statistics.median(cpu) / needed,
        "ns_per_executed_trial_step": median / executed * 1e9,
        "compile_s": max(first - median, 0.0),
        "mean_trial_steps": needed / raw["end_step"].size,
    }


def _child_cpu() -> float:
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def measure_jobs(repeats: int = JOB_SAMPLE_REPEATS) -> dict:
    """Wall and CPU seconds of one job of each kind (JOB_SAMPLES): median over ``repeats`` fresh folders."""
    times = {name: [] for name, _ in JOB_SAMPLES}
    # A job of a fresh build compiles its kernels: the samples run without the persistent compilation cache
    # (sbotlab.engine._jaxsetup), which a rerun or the test suite may have filled with them.
    env = {k: v for k, v in os.environ.items() if k != "SBOTLAB_JAX_CACHE"}
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            for name, args in JOB_SAMPLES:
                t0, c0 = time.perf_counter(), _child_cpu()
                proc = subprocess.run([sys.executable, "-m", "sbotlab", *args], cwd=tmp, capture_output=True,
                                      text=True, env=env)
                if proc.returncode:  # say why: the sample's own message, not only its exit status
                    raise RuntimeError(f"the {name} sample `sbotlab {' '.join(args)}` failed (exit {proc.returncode}):"
                                       f"\n{proc.stderr[-2000:]}")
                times[name].append((time.perf_counter() - t0, _child_cpu() - c0))
    out = {}
    for name, ts in times.items():
        out[f"{name}_s"] = statistics.median(t[0] for t in ts)
        out[f"{name}_cpu_s"] = statistics.median(t[1] for t in ts)
    return out


def measure_notebook(root=".") -> tuple[float, float]:
    """Wall and CPU seconds of executing the minimal chapter (its kernel included)."""
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "sample.md", Path(tmp) / "sample.ipynb"
        src.write_text(NOTEBOOK)
        t0, c0 = time.perf_counter(), _child_cpu()
        subprocess.run([sys.executable, "-m", "sbotlab.cli.book", "execute", str(src), str(out), "--scale", "test",
                        "--root", str(Path(root).resolve())], check=True, capture_output=True)
        return time.perf_counter() - t0, _child_cpu() - c0


# What measuring the unit costs costs: the rule that measures them once per build (the Performance chapter's).
UNIT_COSTS_RULE = "book_unit_costs"
UNIT_COST_KINDS = ("engine_job", "data_job", "figure_job", "notebook", "unit_costs")


def measure_units(root=".", job_repeats: int = JOB_SAMPLE_REPEATS) -> dict:
    """Every unit cost the projection multiplies, measured now: the engine, a job of each kind (the median of
    ``job_repeats``), a chapter, and what measuring them took (``unit_costs_s``, ``unit_costs_cpu_s``: the cost
    of the rule that does it)."""
    t0, c0 = time.perf_counter(), time.process_time() + _child_cpu()
    notebook_s, notebook_cpu_s = measure_notebook(root)
    unit = {**measure_engine(), **measure_jobs(job_repeats), "notebook_s": notebook_s, "notebook_cpu_s": notebook_cpu_s}
    unit["unit_costs_s"] = time.perf_counter() - t0
    unit["unit_costs_cpu_s"] = time.process_time() + _child_cpu() - c0
    return unit


_UNIT_KEYS = ("s_per_trial_step", "cpu_s_per_trial_step", "ns_per_executed_trial_step", "compile_s",
              "mean_trial_steps", *(f"{k}{cpu}_s" for k in UNIT_COST_KINDS for cpu in ("", "_cpu")))


def load_units(path) -> dict:
    """Unit costs written by ``sbotlab estimate --measure-only --json`` (a build's ``unit_costs.json``)."""
    path = Path(path)
    try:
        unit = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a file of unit costs ({exc}); remake it with `sbotlab estimate "
                         "--measure-only --json`") from exc
    fields = unit if isinstance(unit, dict) else {}
    missing = [k for k in _UNIT_KEYS if not isinstance(fields.get(k), (int, float))]
    if missing:
        raise ValueError(f"{path}: unit costs without {', '.join(missing)}; remake it with `sbotlab estimate "
                         "--measure-only --json`")
    return unit


def racing_fraction_from(path) -> float | None:
    """Member-trials run / member-trials exhaustive, from a raced selection.nc or chunk; None if not raced."""
    import xarray as xr

    with xr.open_dataset(path) as ds:
        return racing_fraction_from_dataset(ds)


def racing_fraction_from_dataset(ds) -> float | None:
    """Member-trials run / member-trials exhaustive of a selection or chunk dataset; None if not raced."""
    if ds.attrs.get("method") != "racing" or "trials_evaluated" not in ds:
        return None
    return float(ds["trials_evaluated"].sum()) / (ds.sizes["member"] * int(ds.attrs["n_trials"]))


# Engine rules whose trials' mean length a finished build measured (``--measured-from``), and where:
# the evolution's own record, the chosen controller's post-evaluation (it and the selection pool's
# members are late generations' best genotypes, on Theta_8), the noise sweep, the recorded phase trials.
MEASURED_LENGTH = {"evolve": "evolution", "evolve_runs": "evolution", "select_chunk": "controller", "race_sample": "controller",
                   "posteval": "controller", "pool_roles": "controller", "run_findings": "controller",
                   "role_map": "controller",  # the chosen and each run's last best controller
                   "noise_sweep": "noise",
                   "noise_breakdown": "noise", "traces": "phases"}


def evolution_length(evo, generations: int) -> float:
    """Mean trial length over ``generations`` generations, from a measured evolution's ``trial_steps``.

    Per generation: the mean over the runs that recorded every generation
    of their trial-steps over their trials (the dataset's own population and
    trial count).  Generations beyond the
    measured ones are taken at the mean of the last tenth measured (the runs'
    plateau): an extrapolation, stated in the output.
    """
    from sbotlab.data import io

    ev = io.dataset_config(evo)["evolution"]
    trials = int(ev["population"]) * _pairs(int(ev["theta_n"])) * int(ev["trials_per_duplet"])
    steps = evo["trial_steps"].values
    complete = (steps >= 0).all(axis=1)  # -1: not recorded (a run resumed from an older checkpoint)
    if not complete.any():
        raise ValueError("no run of the evolution dataset records its trial-steps in every generation")
    per_generation = steps[complete].mean(axis=0) / trials
    measured = len(per_generation)
    if generations <= measured:
        return float(per_generation[:generations].mean())
    plateau = float(per_generation[-max(1, measured // 10):].mean())
    return float((per_generation.sum() + (generations - measured) * plateau) / generations)


def measured_lengths(data_dir, config: dict) -> dict:
    """Mean trial length (steps) per source of MEASURED_LENGTH from a finished build's ``data_dir``; missing: absent."""
    from sbotlab.data import contracts

    data_dir = Path(data_dir)
    lengths = {}
    loaders = {"evolution": ("evolution.nc", contracts.load_evolution), "controller": ("posteval.nc", contracts.load_posteval),
               "noise": ("noise_sweep.nc", contracts.load_noise_sweep), "phases": ("phases.nc", contracts.load_phases)}
    for source, (name, load) in loaders.items():
        if not (data_dir / name).exists():
            continue
        with load(data_dir / name) as ds:
            if source == "evolution":
                lengths[source] = evolution_length(ds, int(config["evolution"]["generations"]))
            else:
                lengths[source] = float(ds["end_step"].mean())
    return lengths


def trial_length(rule: str, config: dict, unit: dict) -> float:
    """Mean steps per trial of ``rule``'s jobs: the time cap, a measured length, or the engine sample's."""
    base = base_rule(rule)
    if base in TIME_CAP_RULES:  # every trial runs to the robot-test protocol's time cap (frozen once it ends)
        return float(config["robot_tests"]["time_cap"])
    measured = unit.get("measured_lengths", {})
    return measured.get(MEASURED_LENGTH.get(base), unit["mean_trial_steps"])


def job_kind(rule: str) -> str:
    rule = base_rule(rule)
    if rule == UNIT_COSTS_RULE:
        return "unit_costs"
    if rule in NOTEBOOK_RULES:
        return "notebook"
    if rule in ENGINE_RULES:
        return "engine_job"
    return "figure_job" if rule.startswith(FIGURE_RULE_PREFIX) else "data_job"


def project(config: dict, jobs: dict, unit: dict, cores: int, pooled_runs: int, racing_fraction: float) -> dict:
    """Per-rule job seconds and the projected wall time on ``cores`` cores."""
    rows = {}
    for rule, n in sorted(jobs.items()):
        if rule in LOCAL_RULES:
            continue
        kind = job_kind(rule)
        per_job = unit[f"{kind}_s"]
        if kind == "engine_job":
            trials = job_trials(rule, config, pooled_runs, racing_fraction)
            per_job += trials * trial_length(rule, config, unit) * unit["s_per_trial_step"]
            if base_rule(rule) == "scalability":  # one more compiled program per N (and one for the examples' frames)
                per_job += len(config["scalability"]["n_robots"]) * unit.get("compile_s", 0.0)
        rows[rule] = {"jobs": n, "kind": kind, "seconds_per_job": per_job, "job_seconds": n * per_job,
                      "wall_s": max(per_job, n * per_job / cores)}
    return {
        "rules": rows,
        "job_seconds": sum(r["job_seconds"] for r in rows.values()),
        "wall_s": sum(r["wall_s"] for r in rows.values()),
    }


def cpu_unit(unit: dict) -> dict:
    """The unit costs in CPU seconds: the engine and every job kind with the cores to themselves."""
    return {**unit, "s_per_trial_step": unit["cpu_s_per_trial_step"],
            **{f"{k}_s": unit[f"{k}_cpu_s"] for k in UNIT_COST_KINDS}}


def benchmark_rules(root=".", extra=()) -> dict[str, str]:
    """{benchmark file: rule} of every job of a build, from Snakemake's dry run (``extra``: its config options)."""
    rules, rule = {}, None
    for line in _dry_run(root, *extra).splitlines():
        m = re.match(r"^(?:local)?rule (\w+):", line)
        if m:
            rule = m.group(1)
        m = re.match(r"^\s+benchmark: (\S+)", line)
        if m and rule:
            rules[m.group(1)] = rule
    return rules


# A rule whose projected CPU time differs from its measured one by more than this share is called off.
PROJECTION_TOLERANCE = 0.3


def versus_build(bench_dir, config: dict, unit: dict, root=".", extra=(), pooled_runs: int | None = None,
                 racing_fraction: float = 1.0, rules: dict | None = None):
    """Per rule of a finished build: its jobs, the CPU seconds the estimator projects for them at ``unit``'s
    CPU rates (:func:`cpu_unit`) and the CPU seconds Snakemake's benchmark files measured; a DataFrame.

    ``extra`` are the dry run's options that give the build's config (``--configfile data/<build>/config.json``);
    ``rules`` ({benchmark file: rule}) skips the dry run.
    """
    import pandas as pd

    from sbotlab.tools.reproducibility import benchmark_table

    root = Path(root)
    bench_dir = Path(bench_dir) if Path(bench_dir).is_absolute() else root / bench_dir
    rules = benchmark_rules(root, extra) if rules is None else rules  # keyed by paths relative to the root
    table = benchmark_table(bench_dir)
    where = Path(os.path.relpath(bench_dir, root))  # without resolving links: the rules' own paths
    table["rule"] = [rules.get((where / f"{job}.tsv").as_posix()) for job in table["job"]]
    measured = table.dropna(subset=["rule"]).groupby("rule").agg(jobs=("job", "count"), cpu_s=("cpu_time", "sum"))
    pooled = default_pooled_runs(config) if pooled_runs is None else pooled_runs
    projected = project(config, measured["jobs"].to_dict(), cpu_unit(unit), 1, pooled, racing_fraction)["rules"]
    rows = [(rule, int(m.jobs), projected[rule]["job_seconds"], float(m.cpu_s))
            for rule, m in measured.iterrows() if rule in projected]
    df = pd.DataFrame(rows, columns=["rule", "jobs", "projected_cpu_s", "measured_cpu_s"])
    df["ratio"] = df["measured_cpu_s"] / df["projected_cpu_s"]
    df["off"] = (df["ratio"] - 1).abs() > PROJECTION_TOLERANCE
    return df.sort_values("measured_cpu_s", ascending=False).reset_index(drop=True)


def _shown(path, root) -> str:
    """``path`` relative to the project's ``root`` where it lies inside it (what a reader of the book can find)."""
    try:
        return str(Path(path).resolve().relative_to(Path(root).resolve()))
    except ValueError:
        return str(path)


def _hours(s: float) -> str:
    return f"{s / 3600:.2f} h" if s >= 3600 else f"{s / 60:.1f} min"


def estimate(scale: str, cores: int = 2, pooled_runs: int | None = None, racing_from=None, root=".",
             overrides: dict | None = None, measured_from=None, configfile=None, unit: dict | None = None) -> dict:
    """The projected cost of a build at ``scale``; ``configfile`` adds a config file on top, as
    ``snakemake --configfile`` does (config/swarm.yaml: the N-robot study).  ``unit``: unit costs measured
    earlier (:func:`load_units`); without it they are measured now (:func:`measure_units`)."""
    from sbotlab.settings import config as cfg
    from sbotlab.tools.machine import cpu_model

    extra = read_yaml(Path(configfile).read_text()) or {} if configfile is not None else {}
    config = cfg.workflow_config(root, cfg.merge(cfg.merge(extra, overrides or {}), {"scale": scale}))
    if pooled_runs is None:
        pooled_runs = default_pooled_runs(config)
    fraction, source = 1.0, "no raced selection dataset given: racing costed as exhaustive (an upper bound)"
    if racing_from is not None:
        f = racing_fraction_from(racing_from)
        if f is not None:
            fraction, source = f, f"racing ran {f:.1%} of the exhaustive member-trials in {_shown(racing_from, root)}"
    unit = {**(measure_units(root) if unit is None else unit)}
    unit["measured_lengths"] = {} if measured_from is None else measured_lengths(measured_from, config)
    lengths_source = (f"trial lengths measured in {_shown(measured_from, root)}: "
                      + ", ".join(f"{k} {v:.0f} steps" for k, v in unit["measured_lengths"].items())
                      if unit["measured_lengths"] else
                      "trial lengths of random genotypes throughout (longer than evolved controllers': errs long)")
    jobs = snakemake_jobs(scale, root, extra=("--configfile", str(Path(configfile).resolve())) if configfile else ())
    result = {
        "scale": scale, "cores": cores, "pooled_runs": pooled_runs, "racing_fraction": fraction,
        "racing_source": source, "lengths_source": lengths_source, "unit": unit, "cpu": cpu_model(),
        "selection_method": config["selection"].get("method", "exhaustive"),
        **project(config, jobs, unit, cores, pooled_runs, fraction),
    }
    exhaustive = project(config, jobs, unit, cores, pooled_runs, 1.0)
    result["wall_s_exhaustive"] = exhaustive["wall_s"]
    # CPU times throughout: what the same jobs would take with the cores to themselves.
    idle = cpu_unit(unit)
    at_cpu = project(config, jobs, idle, cores, pooled_runs, fraction)
    result["wall_s_engine_cpu"] = at_cpu["wall_s"]
    result["job_cpu_seconds"] = at_cpu["job_seconds"]
    result["wall_s_exhaustive_engine_cpu"] = project(config, jobs, idle, cores, pooled_runs, 1.0)["wall_s"]
    return result


def format_units(u: dict) -> str:
    """One line of the measured unit costs (``sbotlab estimate --measure-only`` without ``--json``)."""
    return (f"measured: {u['ns_per_executed_trial_step']:.0f} ns per executed trial-step, mean trial "
            f"{u['mean_trial_steps']:.0f} steps, compilation {u['compile_s']:.1f} s; one job (wall / CPU): "
            f"engine {u['engine_job_s']:.1f} / {u['engine_job_cpu_s']:.1f} s, figure {u['figure_job_s']:.1f} / "
            f"{u['figure_job_cpu_s']:.1f} s, data {u['data_job_s']:.1f} / {u['data_job_cpu_s']:.1f} s, "
            f"book chapter {u['notebook_s']:.1f} / {u['notebook_cpu_s']:.1f} s; measuring them took "
            f"{u['unit_costs_s']:.1f} / {u['unit_costs_cpu_s']:.1f} s")


def format_estimate(r: dict) -> str:
    lines = [
        f"scale {r['scale']} on {r['cores']} cores ({r['cpu']})",
        format_units(r["unit"]),
        f"selection pool from {r['pooled_runs']} run(s); {r['racing_source']}",
        r["lengths_source"],
        "",
        f"{'rule':<24}{'jobs':>6}{'s per job':>14}{'wall':>12}",
    ]
    for rule, row in sorted(r["rules"].items(), key=lambda kv: -kv[1]["wall_s"]):
        lines.append(f"{rule:<24}{row['jobs']:>6}{row['seconds_per_job']:>14.1f}{_hours(row['wall_s']):>12}")
    lines += [
        "",
        f"projected wall time: {_hours(r['wall_s'])} (selection.method: {r['selection_method']}); "
        f"with exhaustive selection: {_hours(r['wall_s_exhaustive'])}; "
        f"job time in all {_hours(r['job_seconds'])}",
        f"at CPU times ({r['unit']['cpu_s_per_trial_step'] * 1e9:.0f} ns per trial-step, i.e. cores not "
        f"shared with other work): {_hours(r['wall_s_engine_cpu'])}; exhaustive {_hours(r['wall_s_exhaustive_engine_cpu'])}; "
        f"CPU time of all jobs {_hours(r['job_cpu_seconds'])}",
    ]
    return "\n".join(lines)


def estimate_arguments(p):
    p.add_argument("--scale", default="paper", choices=("test", "quick", "paper"))
    p.add_argument("--cores", type=int, default=2)
    p.add_argument("--pooled-runs", type=int, default=None,
                   help="runs that reach the selection pool (default: min(runs, 4), the paper's 4 of 20)")
    p.add_argument("--racing-from", default=None,
                   help="a raced selection.nc whose fraction of member-trials run stands for racing's saving")
    p.add_argument("--measured-from", default=None, metavar="DIR",
                   help="a finished build's data folder (data/quick): its evolution's recorded trial-steps, "
                        "post-evaluation, noise sweep and phase trials give the trials' mean lengths")
    p.add_argument("--configfile", default=None, metavar="YAML",
                   help="a config file on top of the scale's, as snakemake --configfile (config/swarm.yaml)")
    p.add_argument("--measure-only", action="store_true",
                   help="measure the unit costs and print them, with no projection (with --json: the file "
                        "--unit-costs reads)")
    p.add_argument("--job-repeats", type=int, default=JOB_SAMPLE_REPEATS,
                   help=f"runs of each job sample; their median is the job's cost (default {JOB_SAMPLE_REPEATS})")
    p.add_argument("--unit-costs", default=None, metavar="JSON",
                   help="unit costs measured earlier (--measure-only --json; a build's data/<build>/unit_costs.json) "
                        "instead of measuring them now")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return run_estimate


def run_estimate(args) -> int:
    check_positive(args, "cores", "job_repeats")
    if args.pooled_runs is not None and args.pooled_runs < 0:
        raise UsageError(f"--pooled-runs must be >= 0, got {args.pooled_runs}")
    if args.racing_from is not None and not Path(args.racing_from).exists():
        raise UsageError(f"--racing-from: no such file: {args.racing_from}")
    if args.measured_from is not None and not Path(args.measured_from).is_dir():
        raise UsageError(f"--measured-from: no such folder: {args.measured_from}")
    if args.configfile is not None and not Path(args.configfile).is_file():
        raise UsageError(f"--configfile: no such file: {args.configfile}")
    if args.measure_only and args.unit_costs is not None:
        raise UsageError("--measure-only measures the unit costs that --unit-costs would read: give one of them")
    if args.unit_costs is None:
        unit = measure_units(job_repeats=args.job_repeats)
    else:
        try:
            unit = load_units(args.unit_costs)
        except ValueError as exc:
            raise UsageError(f"--unit-costs: {exc}") from exc
    if args.measure_only:
        print(json.dumps(unit) if args.json else format_units(unit))
        return 0
    r = estimate(args.scale, args.cores, args.pooled_runs, args.racing_from, measured_from=args.measured_from,
                 configfile=args.configfile, unit=unit)
    print(json.dumps(r) if args.json else format_estimate(r))
    return 0
