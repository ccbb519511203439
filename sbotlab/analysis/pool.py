"""The selection pool of section 6: which runs and generations the chosen controller is picked from.

1. Runs: those whose best genotype reached F = 100 during evolution.  If none
   did, fall back to the runs with the highest best fitness (every run whose
   ``max_fitness`` equals the maximum over runs); ``fallback_used`` says so.
2. Pool: the best genotype of every ``stride``-th generation from
   ``first_generation`` to the last generation of each of those runs, in
   (run, generation) order.

The two-robot selection (``sbotlab.stages.selection``) and the N-robot one
(``sbotlab.stages.swarm_selection``) share this rule.

Layer: analysis.  NumPy and xarray only.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from sbotlab.data.io import DatasetError

EVOLUTION_VARS = ("best_genotype", "best_fitness", "reached_F100", "max_fitness")


def check_evolution(evo: xr.Dataset, path="evolution dataset") -> xr.Dataset:
    """Raise DatasetError unless ``evo`` has the evolution.nc layout."""
    missing = [v for v in EVOLUTION_VARS if v not in evo.variables]
    if missing:
        raise DatasetError(f"dataset {path} lacks required variables: {', '.join(missing)}")
    dims = evo["best_genotype"].dims
    if dims != ("run", "generation", "gene"):
        raise DatasetError(f"dataset {path}: best_genotype has dims {dims}, expected ('run', 'generation', 'gene')")
    if evo.sizes["run"] == 0 or evo.sizes["generation"] == 0:
        raise DatasetError(f"dataset {path} holds no runs or no generations")
    return evo


def pooled_runs(evo: xr.Dataset, atol: float = 1e-9):
    """(run seeds to take the pool from, fallback_used).

    The runs that reached F = 100; if none did, every run whose best fitness
    ``max_fitness`` is within ``atol`` of the highest over all runs.
    """
    runs = evo["run"].values
    reached = np.asarray(evo["reached_F100"].values, dtype=bool)
    if reached.any():
        return runs[reached], False
    best = np.asarray(evo["max_fitness"].values, dtype=np.float64)
    if not np.any(np.isfinite(best)):
        raise DatasetError("evolution dataset: no run has a finite max_fitness")
    top = best >= np.nanmax(best) - atol
    return runs[top], True


def pool_generations(generations, first_generation: int, stride: int) -> np.ndarray:
    """Generations first_generation, first_generation + stride, ... present in ``generations``."""
    if int(stride) != stride or stride < 1:
        raise ValueError(f"stride must be a positive integer, got {stride!r}")
    if int(first_generation) != first_generation or first_generation < 0:
        raise ValueError(f"first_generation must be a non-negative integer, got {first_generation!r}")
    g = np.asarray(generations, dtype=np.int64)
    keep = (g >= first_generation) & ((g - first_generation) % int(stride) == 0)
    if not keep.any():
        raise DatasetError(
            f"no generation >= first_generation {first_generation} in the evolution dataset "
            f"(its generations run {g.min()}..{g.max()})"
        )
    return g[keep]


def pool_members(evo: xr.Dataset, first_generation: int, stride: int) -> xr.Dataset:
    """The selection pool: one entry per (run, generation), in run-then-generation order.

    Returns a Dataset with dim ``member`` (coords member, run, generation) and
    ``genotype`` (member, gene), plus attrs fallback_used (0/1) and pooled_runs.
    """
    check_evolution(evo)
    runs, fallback = pooled_runs(evo)
    gens = pool_generations(evo["generation"].values, first_generation, stride)
    run_col = np.repeat(runs, len(gens))
    gen_col = np.tile(gens, len(runs))
    # Outer (orthogonal) selection reads only the pooled rows from a lazily opened file.
    block = evo["best_genotype"].sel(run=runs, generation=gens).transpose("run", "generation", "gene")
    genotypes = np.asarray(block.values, np.float64).reshape(len(run_col), -1)
    out = xr.Dataset(
        {"genotype": (("member", "gene"), genotypes)},
        coords={
            "member": ("member", np.arange(len(run_col))),
            "run": ("member", run_col.astype(np.int64)),
            "generation": ("member", gen_col.astype(np.int64)),
        },
        attrs={"fallback_used": int(fallback), "pooled_runs": np.asarray(runs, dtype=np.int64)},
    )
    return out
