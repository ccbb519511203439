"""The paper's generational GA (section 4) as an ask/tell loop, evosax style.

Each generation the ``n_parents`` best genotypes make ``copies`` copies each:
one copy unchanged (elitism), the others mutated.  Mutation adds a Gaussian
offset N(0, sigma) to each gene with probability ``mutation_rate``; genes
are then clipped to [-10, 10], the initialisation range.

Randomness is counter-based: generation g draws from a NumPy generator seeded
with (seed, g), so the state that determines the future is just
(population, generation) -- which is what makes a resumed run bitwise equal
to an uninterrupted one.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sbotlab.settings.sections import GAParams  # noqa: F401  (the GA's settings: a section of the config)

_STREAM_INIT = 0
_STREAM_MUTATE = 1


class GAState(NamedTuple):
    population: np.ndarray  # (P, n_genes) float32, to be evaluated this generation
    generation: int
    seed: int


def _rng(seed: int, generation: int, stream: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), int(generation), stream])


def init(params: GAParams, seed: int) -> GAState:
    """Generation 0: genes uniform in [-10, 10]."""
    rng = _rng(seed, 0, _STREAM_INIT)
    pop = rng.uniform(-params.gene_range, params.gene_range, (params.population, params.n_genes))
    return GAState(population=pop.astype(np.float32), generation=0, seed=int(seed))


def ask(params: GAParams, state: GAState) -> np.ndarray:
    """The genotypes to evaluate in this generation."""
    return state.population


def rank(fitness: np.ndarray) -> np.ndarray:
    """Indices from best to worst; ties keep the lower index first (stable)."""
    return np.argsort(-np.asarray(fitness, dtype=np.float64), kind="stable")


def tell(params: GAParams, state: GAState, fitness) -> GAState:
    """Select the best ``n_parents``, copy each ``copies`` times, mutate all but the first copy."""
    fitness = np.asarray(fitness, dtype=np.float64)
    if fitness.shape != (len(state.population),):
        raise ValueError(f"fitness must have shape ({len(state.population)},), got {fitness.shape}")
    if not np.all(np.isfinite(fitness)):
        raise ValueError("fitness holds NaN or inf")
    parents = state.population[rank(fitness)[: params.n_parents]].astype(np.float64)
    children = np.repeat(parents, params.copies, axis=0)
    rng = _rng(state.seed, state.generation + 1, _STREAM_MUTATE)
    mask = rng.random(children.shape) < params.mutation_rate
    offsets = rng.normal(0.0, params.mutation_sigma, children.shape)
    elite = np.arange(len(children)) % params.copies == 0
    mask[elite] = False
    children = np.where(mask, children + offsets, children)
    children = np.clip(children, -params.gene_range, params.gene_range)
    children[elite] = parents  # exact copies, not even re-rounded
    return GAState(population=children.astype(np.float32), generation=state.generation + 1, seed=state.seed)
