"""Selection of the controller evolved for N robots: section 6's rule on N-robot trials.

The two-robot selection (``sbotlab.stages.selection``) re-evaluates the best
genotypes of the second half of the runs on many more trials than evolution
saw and keeps the one with the highest mean fitness.  Here the same, for the
runs of ``sbotlab evolve --n-robots N`` (``swarm/n<N>/evolution.nc``):

1. Pool: ``sbotlab.analysis.pool``'s rule (the runs that reached F = 100,
   otherwise those with the highest best fitness; each one's best genotype
   every ``swarm_evolution.stride``-th generation from
   ``swarm_evolution.first_generation``).
2. Trials: the N-robot evolution's trial set (``swarm.evolution_starts``: every
   Theta_n combination of N orientations on the ring, repeated to at least 40
   trials) drawn ``swarm_evolution.repeats`` times with the selection seed,
   under the evolution's limits (250 (N - 1) steps, 20 (N - 1) collisions),
   the fitness ``fitness.swarm_trial_fitness`` and the paper's noise.  Every
   member runs on the same trials.
3. The chosen controller is the member with the highest mean fitness (ties:
   the first in pool order).  Its ``success_rate`` is the share of trials that
   ended with all N robots in one structure.

Besides the pool, each run's best genotype of its last generation is run on
the same trials (``last_*``), pooled or not: one chosen controller is one
draw of evolution, and these say what every run produced.

Layer: stage.  It imports ``sbotlab.analysis`` and the layers below, never another stage.
"""
from __future__ import annotations

import time

import numpy as np
import xarray as xr

from sbotlab.analysis.pool import check_evolution, pool_members
from sbotlab.analysis.statistics import binomial_ci
from sbotlab.data import contracts
from sbotlab.data.io import DatasetError, write_dataset
from sbotlab.settings.arguments import UsageError, writable_output
from sbotlab.tools import machine

SELECTION_STREAM = 1  # key stream (seed, N, SELECTION_STREAM, repeat, trial): apart from evolution's (seed, N, generation, trial)
ROWS_PER_CALL = 65_536  # genotype x trial rows per engine call (bounds memory)
SELECTION_RULE = ("the pool member with the highest mean N-robot fitness on the selection trials (ties: the first in "
                  "(run, generation) order)")


def evolved_robots(evo: xr.Dataset, path="evolution dataset") -> int:
    """The robot count an evolution dataset's runs were evolved for; DatasetError for two-robot runs."""
    n = int(evo.attrs.get("n_robots", 2))
    if n < 3:
        raise DatasetError(f"{path} holds two-robot runs (no n_robots attribute): the N-robot selection takes runs of "
                           "`sbotlab evolve --n-robots N`, N >= 3")
    return n


def evaluate_members(genotypes, n_robots: int, repeats: int, seed: int, theta_n: int, noise_scale: float):
    """Every genotype (G, 263) on the selection trials: ((G,) mean fitness, (G,) one-structure share, trials)."""
    from sbotlab.engine import swarm

    genotypes = np.asarray(genotypes, np.float64)
    per_set = int(np.prod(swarm.evolution_trials(n_robots, theta_n)))
    batch = max(1, ROWS_PER_CALL // per_set)
    F = np.zeros((len(genotypes), repeats * per_set))
    one = np.zeros_like(F, dtype=bool)
    for r in range(repeats):
        cols = slice(r * per_set, (r + 1) * per_set)
        for start in range(0, len(genotypes), batch):
            rows = slice(start, start + batch)
            F[rows, cols], one[rows, cols], _ = swarm.evolution_outcomes(
                genotypes[rows], seed, n_robots, stream=(SELECTION_STREAM, r), theta_n=theta_n,
                noise_scale=noise_scale)
    return F.mean(axis=1), one.mean(axis=1), F.shape[1]


def swarm_selection(evo: xr.Dataset, sw: dict, theta_n: int, noise_scale: float) -> xr.Dataset:
    """The N-robot selection dataset (module docstring) from an N-robot ``evo`` and the ``swarm_evolution`` section."""
    from sbotlab.engine import swarm

    check_evolution(evo)
    n = evolved_robots(evo)
    pool = pool_members(evo, int(sw["first_generation"]), int(sw["stride"]))
    runs = evo["run"].values.astype(np.int64)
    last = np.asarray(evo["best_genotype"].isel(generation=-1).transpose("run", "gene").values, np.float64)
    genotypes = np.concatenate([pool["genotype"].values, last])
    t0 = time.perf_counter()
    mean_F, success, n_trials = evaluate_members(genotypes, n, int(sw["repeats"]), int(sw["seed"]), int(theta_n),
                                                 float(noise_scale))
    seconds = time.perf_counter() - t0
    members = pool.sizes["member"]
    k = int(np.argmax(mean_F[:members]))  # the first of equal maxima
    max_steps, max_collisions = swarm.evolution_limits(n)
    pooled = np.isin(runs, np.asarray(pool.attrs["pooled_runs"]))
    return xr.Dataset(
        {"mean_fitness": ("member", mean_F[:members], {"units": "1", "long_name": "mean N-robot fitness F"}),
         "success_rate": ("member", success[:members], {"units": "1", "long_name": "share of trials ending in one structure"}),
         "chosen_genotype": ("gene", pool["genotype"].values[k]),
         "chosen_member": ((), np.int64(k)),
         "chosen_run": ((), np.int64(pool["run"].values[k])),
         "chosen_generation": ((), np.int64(pool["generation"].values[k])),
         "chosen_mean_fitness": ((), np.float64(mean_F[k])),
         "chosen_success_rate": ((), np.float64(success[k])),
         "fallback_used": ((), bool(pool.attrs["fallback_used"])),
         "reached_F100": ("evolution_run", np.asarray(evo["reached_F100"].values, bool)),
         "max_fitness": ("evolution_run", np.asarray(evo["max_fitness"].values, np.float64)),
         "pooled": ("evolution_run", pooled),
         "last_generation": ((), np.int64(evo["generation"].values[-1])),
         "last_mean_fitness": ("evolution_run", mean_F[members:],
                               {"units": "1", "long_name": "mean N-robot fitness of the run's last best genotype"}),
         "last_success_rate": ("evolution_run", success[members:],
                               {"units": "1", "long_name": "share of trials the run's last best genotype ended in one "
                                                           "structure"})},
        coords={"member": ("member", np.arange(members, dtype=np.int64)),
                "run": ("member", pool["run"].values.astype(np.int64)),
                "generation": ("member", pool["generation"].values.astype(np.int64)),
                "evolution_run": ("evolution_run", runs, {"long_name": "evolutionary run (its seed)"}),
                "gene": ("gene", np.arange(genotypes.shape[1], dtype=np.int64))},
        attrs={"n_robots": n, "first_generation": int(sw["first_generation"]), "stride": int(sw["stride"]),
               "repeats": int(sw["repeats"]), "seed": int(sw["seed"]), "theta_n": int(theta_n),
               "noise_scale": float(noise_scale), "n_trials": int(n_trials), "max_steps": int(max_steps),
               "max_collisions": int(max_collisions), "selection_rule": SELECTION_RULE, "eval_seconds": float(seconds),
               "machine": machine.description()},
    )


# ---------------------------------------------------------------- command line

def _stages():
    from sbotlab.settings import sections

    return sections.SwarmEvolutionConfig, sections.uses(sections.EvolutionConfig, "theta_n", "noise_scale")


def swarm_select_arguments(p):
    from sbotlab.settings import sections

    p.add_argument("--evolution", required=True, help="the N-robot runs' evolution.nc (swarm/n<N>/evolution.nc)")
    p.add_argument("--out", required=True, help="swarm_selection.nc to write")
    sections.add_options(p, *_stages())
    return _run


def _run(args):
    from sbotlab.settings import sections

    (sw, ev), config = sections.from_args(args, *_stages())
    out = writable_output(args.out)
    evo = contracts.load_evolution(args.evolution)
    try:
        ds = swarm_selection(evo, sw.section(), ev.theta_n, ev.noise_scale)
    except ValueError as exc:
        raise UsageError(f"{args.evolution}: {exc}") from exc
    write_dataset(ds, out, config=config, seed=sw.seed, contract=contracts.SWARM_SELECTION)
    print(f"N = {ds.attrs['n_robots']}: {ds.sizes['member']} pool members x {ds.attrs['n_trials']} trials; chosen run "
          f"{int(ds.chosen_run)} generation {int(ds.chosen_generation)}: F {float(ds.chosen_mean_fitness):.1f}, one "
          f"structure {float(ds.chosen_success_rate):.0%}; each run's last best: "
          + ", ".join(f"run {int(r)} {s:.0%}" for r, s in zip(ds.evolution_run.values, ds.last_success_rate.values)))
    print(f"wrote {out}")
    return 0


def run_rows(sel: xr.Dataset) -> list[dict]:
    """Per evolutionary run: its best fitness during evolution, whether it was pooled, and its last best genotype's
    mean fitness and one-structure share on the selection trials, with the share's 95 % interval (``binomial_ci``)."""
    n = int(sel.attrs["n_trials"])
    rows = []
    for i, run in enumerate(sel.evolution_run.values):
        share = float(sel.last_success_rate.values[i])
        lo, hi = binomial_ci(int(round(share * n)), n)
        rows.append({"run": int(run), "max_fitness": float(sel.max_fitness.values[i]),
                     "reached_F100": bool(sel.reached_F100.values[i]), "pooled": bool(sel.pooled.values[i]),
                     "last_mean_fitness": float(sel.last_mean_fitness.values[i]), "last_success": share,
                     "last_success_low": lo, "last_success_high": hi})
    return rows
