"""Batch evaluation: G genotypes x N trials through the JAX engine.

Each trial is fully described by its duplet, its starting distance and its
key.  Keys are counter-based: folded from (seed, stream..., duplet index,
repeat), so a trial's noise never depends on which batch or process ran it.
Batches are padded to a multiple of ``PAD_MULTIPLE`` rows
(:mod:`sbotlab.engine.rows`), so every row is bitwise equal to the same row
in any other batch.
"""
from __future__ import annotations

import json
from functools import partial
from typing import NamedTuple, Sequence

import numpy as np
import xarray as xr

from sbotlab.engine import _jaxsetup  # noqa: F401
import jax
import jax.numpy as jnp

from sbotlab.data import io
from sbotlab.data.seeds import is_seed
from sbotlab.engine import ctrnn, fitness, loop, orientations, world
from sbotlab.engine.rows import MAX_CHUNK, PAD_MULTIPLE, call_rows, padded_rows
from sbotlab.settings import config as workflow_config

DISTANCE_RANGE = (25.0, 30.0)


class _TrialFields(NamedTuple):
    alpha: np.ndarray  # (N,) rad, s-bot L
    beta: np.ndarray  # (N,) rad, s-bot R
    distance: np.ndarray  # (N,) cm, centre to centre
    key: np.ndarray  # (N, 2) uint32 raw threefry key of the trial's noise
    duplet: np.ndarray  # (N,) index into the duplet set used to build the trials
    repeat: np.ndarray  # (N,) repeat number within the duplet


class Trials(_TrialFields):
    """Trial conditions, one entry per trial (NumPy arrays); ``len()`` is the number of trials."""

    __slots__ = ()

    def __len__(self) -> int:
        return int(np.shape(self.alpha)[0])

    # namedtuple's own _make / _replace check len() against the field count,
    # which the trial count above would break.
    @classmethod
    def _make(cls, iterable) -> "Trials":
        return cls(*iterable)

    def _replace(self, **fields) -> "Trials":
        unknown = set(fields) - set(self._fields)
        if unknown:
            raise ValueError(f"Trials has no field(s) {', '.join(sorted(unknown))}")
        return Trials(*(fields.get(name, value) for name, value in zip(self._fields, tuple.__iter__(self))))

    def subset(self, index) -> "Trials":
        return Trials(*(np.asarray(a)[index] for a in self))


def _validate_seed(seed) -> int:
    if not is_seed(seed):
        raise ValueError(f"seed must be an integer in [0, 2**32), got {seed!r}")
    return int(seed)


@jax.jit
def _trial_keys(base, duplet_idx, repeat_idx):
    """(run key data, distance draw) of each trial (duplet_idx[i], repeat_idx[i]); each entry on its own."""
    def one(d, r):
        k = jax.random.fold_in(jax.random.fold_in(base, d), r)
        dist_key, sim_key = jax.random.split(k)
        u = jax.random.uniform(dist_key, ())
        return jax.random.key_data(sim_key), u

    return jax.vmap(one)(duplet_idx, repeat_idx)


def make_trials(
    seed: int,
    duplets,
    repeats: int,
    stream: Sequence[int] = (),
    distance_range: tuple[float, float] = DISTANCE_RANGE,
) -> Trials:
    """``repeats`` trials for each duplet, keyed by (seed, *stream, duplet index, repeat).

    ``stream`` separates independent uses of one seed, e.g. (generation,) in
    evolution.  The distance is drawn from U[distance_range] with the trial's key.
    """
    seed = _validate_seed(seed)
    d = orientations.validate_duplets(duplets)
    if len(d) == 0:
        raise ValueError("duplets must hold at least one (alpha, beta) pair, got none")
    if int(repeats) != repeats or repeats < 1:
        raise ValueError(f"repeats must be a positive integer, got {repeats!r}")
    lo, hi = map(float, distance_range)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo <= hi):
        raise ValueError(f"distance_range must satisfy 0 < low <= high, got {distance_range!r}")
    base = jax.random.key(seed)
    for s in stream:
        if not is_seed(s):
            raise ValueError(f"stream entries must be integers in [0, 2**32), got {s!r}")
        base = jax.random.fold_in(base, int(s))
    duplet_idx = np.repeat(np.arange(len(d)), repeats)
    repeat_idx = np.tile(np.arange(repeats), len(d))
    # Integer key arithmetic, padded to call_rows entries: one compilation serves many trial counts.
    size = call_rows(len(duplet_idx))
    keys, u = _trial_keys(base, *(_pad(i.astype(np.int32), size) for i in (duplet_idx, repeat_idx)))
    keys = np.asarray(keys, dtype=np.uint32)[: len(duplet_idx)]
    u = np.asarray(u, dtype=np.float64)[: len(duplet_idx)]
    return Trials(
        alpha=d[duplet_idx, 0],
        beta=d[duplet_idx, 1],
        distance=lo + (hi - lo) * u,
        key=keys,
        duplet=duplet_idx,
        repeat=repeat_idx,
    )


def world_params(noise_scale: float = 1.0, **overrides) -> world.WorldParams:
    """WorldParams with a validated noise scale."""
    ns = float(noise_scale)
    if not np.isfinite(ns) or ns < 0:
        raise ValueError(f"noise_scale must be a finite number >= 0, got {noise_scale!r}")
    unknown = sorted(set(overrides) - set(world.WorldParams._fields))
    if unknown:
        raise ValueError(f"world_overrides names unknown WorldParams field(s): {', '.join(unknown)}")
    return world.WorldParams(noise_scale=ns, **overrides)


# Process-wide WorldParams overrides (``sbotlab --world``): a reconstruction
# variant's world, applied under every call's own overrides.
_WORLD_DEFAULTS: dict = {}


def use_world(overrides) -> dict:
    """Make ``overrides`` (WorldParams fields) the base of every evaluation in this process.

    They are checked by the workflow schema's ``world`` (the one declaration of
    each field's type and range, shared with the variants' ``world``): a
    ConfigError (a ValueError) names the key and the values it allows.  Every
    dataset this process writes then records them (``world`` attribute).
    """
    overrides = dict(overrides or {})
    if "noise_scale" in overrides:
        raise ValueError("noise_scale is set by each stage; it cannot be a world override")
    workflow_config.check_world(overrides)
    defaults = world.WorldParams()
    overrides = {k: type(getattr(defaults, k))(v) for k, v in overrides.items()}  # JSON's 32.0 is an int field's 32
    world_params(**overrides)
    _WORLD_DEFAULTS.clear()
    _WORLD_DEFAULTS.update(overrides)
    io.set_process_provenance(world=json.dumps(overrides, sort_keys=True) if overrides else None)
    return dict(_WORLD_DEFAULTS)


def _world(noise_scale, world_overrides) -> world.WorldParams:
    overrides = {**_WORLD_DEFAULTS, **dict(world_overrides or {})}
    if "noise_scale" in overrides:
        raise ValueError("give noise_scale as its own argument, not in world_overrides")
    return world_params(noise_scale, **overrides)


def _validate_trials(trials: Trials) -> Trials:
    if not isinstance(trials, Trials):
        raise ValueError(f"trials must be a sbotlab.engine.evaluate.Trials, got {type(trials).__name__}")
    if len(trials) == 0:
        raise ValueError("a batch needs at least one trial, got zero trials")
    n = len(trials)
    for name in trials._fields:
        shape = np.shape(getattr(trials, name))
        want = (n, 2) if name == "key" else (n,)
        if shape != want:
            raise ValueError(f"Trials.{name} must have shape {want} for {n} trials, got {shape}")
    orientations.validate_duplets(np.stack([trials.alpha, trials.beta], axis=1))
    if np.any(~np.isfinite(trials.distance)) or np.any(np.asarray(trials.distance) <= 0):
        raise ValueError("trial distances must be finite and positive")
    return trials


def _split_keys(key_data):
    """Per-trial (reset, run) keys from raw key data (N, 2)."""
    keys = jax.random.wrap_key_data(key_data)
    pair = jax.vmap(jax.random.split)(keys)
    return pair[:, 0], pair[:, 1]


# State fields the per-trial results are computed from.
_RESULT_STATE = ("pos", "t", "n_collisions", "n_contacts", "gripper", "gs_steps", "done")


def _step_results(params, s, run_keys):
    """One step; a finished trial keeps only what the results read (network, headings and gripper may run on
    unseen: masking the whole state measured about 30 % slower)."""
    return loop.keep_finished(s.done, s, world.step(params, s, run_keys)[0], _RESULT_STATE)


@jax.jit
def _run_rows(nets, row_genotype, alpha, beta, distance, keys, w):
    """Run a batch of trials to their end; the batch axis is last everywhere."""
    net = jax.tree.map(lambda p: jnp.take(p, row_genotype, axis=-1), ctrnn.target_major(nets))
    params = world.Params(net=net, world=w)
    reset_keys, run_keys = _split_keys(keys)
    state = world.with_firing(params, world.reset(params, reset_keys, alpha, beta, distance))
    final, _ = loop.until_done(lambda s: _step_results(params, s, run_keys), state)
    return (
        world.distance_between(final),
        final.n_collisions,
        final.n_contacts,
        final.gripper,
        final.t,
        final.gs_steps,
    )


def _padded_chunks(n_rows: int):
    """(start, stop, padded_size) chunks covering n_rows."""
    for start in range(0, n_rows, MAX_CHUNK):
        stop = min(start + MAX_CHUNK, n_rows)
        size = stop - start
        yield start, stop, padded_rows(size)


def _pad(a, size):
    a = np.asarray(a)
    if len(a) == size:
        return a
    return np.concatenate([a, np.repeat(a[-1:], size - len(a), axis=0)])


RESULT_FIELDS = ("d_rr", "n_collisions", "n_contacts", "gripper", "end_step", "gs_steps")

# ---------------------------------------------------------- early exit
#
# A batch that runs until its slowest trial ends computes every finished
# trial's steps for nothing.  The early-exit engine keeps a working batch of
# at most MAX_CHUNK rows: it runs SEGMENT_STEPS steps, takes the finished
# trials out and refills the freed rows with trials that have not started.
# The working batch is cut into blocks of BLOCK rows and only the blocks that
# hold unfinished trials run, so the tail of a batch costs what its
# unfinished trials cost, with one compiled program for every batch size.
# Every trial carries its own state, key and step counter, and every block is
# a multiple of PAD_MULTIPLE rows, so each trial's result is bitwise the one a
# full batch gives (tests/test_early_exit.py).

# Steps per segment.  Each segment costs a fixed ~2 ms on the CPU (per block: slicing its rows
# out, gathering its weights, the loop's start; 4,096 rows), which 50 steps spread thinner than
# 25 did: 10-20 % less CPU time per needed trial-step on the evolution's batch (100 x 40, random
# or evolved genotypes) and 0-7 % on a selection batch (10 x 720, with refills), measured in one
# process, alternating (docs/measurements/2026-12-performance-history.md); 100 was slower on the
# selection batch (finished rows wait longer for their refill).
SEGMENT_STEPS = 50
# Rows per block, a multiple of PAD_MULTIPLE.  128 measured about 8 % faster
# than 256 on the engine benchmark (the network alone: 52 against 61 ns per
# trial-step), 512 slower.
BLOCK = 128
N_BLOCKS = MAX_CHUNK // BLOCK


@jax.jit
def _start_rows(alpha, beta, distance, keys, w):
    """Initial states and run keys (raw, (N, 2)) of a batch of trials."""
    reset_keys, run_keys = _split_keys(keys)
    # The network does not enter reset; only the world parameters do.
    params = world.Params(net=None, world=w)
    return world.reset(params, reset_keys, alpha, beta, distance), jax.random.key_data(run_keys)


@jax.jit
def _advance_blocks(nets, row_genotype, state, run_keys, w, n_steps, n_blocks):
    """Run blocks 0..n_blocks-1 of a working batch ``n_steps`` steps on, each until all its rows end.

    The working batch is N_BLOCKS blocks of BLOCK rows: state arrays
    (..., N_BLOCKS, BLOCK), row_genotype (N_BLOCKS, BLOCK), run_keys
    (N_BLOCKS, BLOCK, 2).  One compiled program serves every batch size.
    Returns (state, d_rr, steps run per block).
    """
    nets = ctrnn.target_major(nets)  # once per call, outside the loops

    def one_block(b, carry):
        full, steps = carry
        s0 = jax.tree.map(lambda x: jax.lax.dynamic_index_in_dim(x, b, axis=x.ndim - 2, keepdims=False), full)
        rg = jax.lax.dynamic_index_in_dim(row_genotype, b, keepdims=False)
        keys = jax.lax.dynamic_index_in_dim(run_keys, b, keepdims=False)
        net = jax.tree.map(lambda p: jnp.take(p, rg, axis=-1), nets)
        params = world.Params(net=net, world=w)

        s0 = world.with_firing(params, s0)
        s1, i = loop.until_done(lambda s: _step_results(params, s, keys), s0, max_steps=n_steps)
        s1 = s1._replace(firing=None)
        full = jax.tree.map(lambda x, y: jax.lax.dynamic_update_index_in_dim(x, y, b, axis=x.ndim - 2), full, s1)
        return full, steps.at[b].set(i)

    state, steps = jax.lax.fori_loop(0, n_blocks, one_block, (state, jnp.zeros(N_BLOCKS, jnp.int32)))
    return state, world.distance_between(state), steps


class ExecutedSteps:
    """Counts the trial-steps the kernel computed (padded rows and finished rows included)."""

    def __init__(self):
        self.trial_steps = 0
        self.calls = 0

    def add(self, rows: int, steps: int):
        self.trial_steps += int(rows) * int(steps)
        self.calls += 1


def _blocked(x):
    """(..., MAX_CHUNK) -> (..., N_BLOCKS, BLOCK)."""
    return x.reshape(x.shape[:-1] + (N_BLOCKS, BLOCK))


def _genotype_slots(n_genotypes: int) -> int:
    """Genotype-table size the kernel is compiled for: a power of two, at least 64 (few compilations)."""
    return max(64, 1 << (int(n_genotypes) - 1).bit_length())


def _run_early_exit(nets, row_g, cols, w_tree, segment_steps: int, counter: ExecutedSteps | None) -> dict:
    n = len(row_g)
    # Pad the genotype table (batch axis last) by repeating its last genotype; rows never index the padding.
    G = jax.tree.leaves(nets)[0].shape[-1]
    slots = _genotype_slots(G)
    # (in NumPy: data movement only, and eager JAX compiles each shape it meets)
    nets = jax.tree.map(lambda p: np.concatenate([p, np.repeat(p[..., -1:], slots - G, axis=-1)], axis=-1),
                        jax.tree.map(np.asarray, nets))
    # Initial state of every row, batch axis last (run keys: batch axis first).
    # Every chunk padded to MAX_CHUNK rows: one compiled reset for every batch size.
    parts = []
    for start, stop, _ in _padded_chunks(n):
        st, rk = _start_rows(*(_pad(c[start:stop], MAX_CHUNK) for c in cols), w_tree)
        m = stop - start
        parts.append((jax.tree.map(lambda x: np.asarray(x)[..., :m], st), np.asarray(rk)[:m]))
    pool = jax.tree.map(lambda *xs: np.concatenate(xs, axis=-1), *[p[0] for p in parts])
    pool_keys = np.concatenate([p[1] for p in parts])
    out = {name: np.zeros(n, np.float32 if name == "d_rr" else np.int32) for name in RESULT_FIELDS}

    next_row = 0  # rows next_row.. have not started
    rows = np.zeros(0, np.int64)  # pool indices of the working batch's live rows
    last, keep = None, None  # the last segment's output state, and which of its rows still run
    n_steps = np.int32(segment_steps)
    while True:
        # Refill: the live rows first, then rows that have not started.
        take = np.arange(next_row, min(n, next_row + MAX_CHUNK - len(rows)))
        next_row += len(take)
        live = np.concatenate([rows, take])
        m = len(live)
        if m == 0:
            break

        def working(p, x):
            # One copy into the working batch, padded by repeating the last
            # live row; np.take is about twice as fast as fancy indexing here.
            b = np.empty(p.shape[:-1] + (MAX_CHUNK,), p.dtype)
            if len(rows):
                np.take(x, keep, axis=-1, out=b[..., :len(rows)])
            np.take(p, take, axis=-1, out=b[..., len(rows):m])
            b[..., m:] = b[..., m - 1:m]
            return _blocked(b)

        batch = jax.tree.map(working, pool, pool if last is None else last)
        # Only the blocks holding live rows run.
        index = _pad(live, MAX_CHUNK)
        new, d_rr, steps = _advance_blocks(nets, _blocked(row_g[index]), batch,
                                           pool_keys[index].reshape(N_BLOCKS, BLOCK, 2), w_tree, n_steps,
                                           np.int32(-(-m // BLOCK)))
        last = jax.tree.map(lambda x: np.asarray(x).reshape(x.shape[:-2] + (MAX_CHUNK,))[..., :m], new)
        d_rr = np.asarray(d_rr).reshape(MAX_CHUNK)[:m]
        if counter is not None:
            counter.add(BLOCK, int(np.asarray(steps).sum()))
        done = last.done
        fin = live[done]
        out["d_rr"][fin] = d_rr[done]
        for name, field in (("n_collisions", "n_collisions"), ("n_contacts", "n_contacts"),
                            ("gripper", "gripper"), ("end_step", "t"), ("gs_steps", "gs_steps")):
            out[name][fin] = getattr(last, field)[done]
        keep = np.flatnonzero(~done)
        rows = live[keep]
    return out


def _rows(genotypes, trials: Trials):
    """Engine rows of a G x N product: (genotype index, alpha, beta, distance, key) per row, genotype-major."""
    G, N = len(genotypes), len(trials)
    row_g = np.repeat(np.arange(G, dtype=np.int32), N)
    row_t = np.tile(np.arange(N), G)
    cols = (
        np.asarray(trials.alpha, np.float32)[row_t],
        np.asarray(trials.beta, np.float32)[row_t],
        np.asarray(trials.distance, np.float32)[row_t],
        np.asarray(trials.key, np.uint32)[row_t],
    )
    return row_g, cols


def _checked_set(genotypes, trials):
    g = ctrnn.validate_genotypes(genotypes)
    if g.shape[0] == 0:
        raise ValueError("a batch needs at least one genotype, got zero genotypes")
    return g, _validate_trials(trials)


def run_trial_sets(sets, noise_scale: float = 1.0, world_overrides=None, *, segment_steps: int = SEGMENT_STEPS,
                   executed: ExecutedSteps | None = None) -> list[dict]:
    """Raw results of several (genotypes, trials) sets through one early-exit batch, one dict per set.

    Set k's rows are its own G_k x N_k product; all sets' rows share the
    working batch, so many evolutionary runs (each its own population and
    trials) are evaluated as one program.  Every row's result is bitwise the
    one :func:`run_trials` gives for that set alone (tests/test_batch_runs.py).
    """
    sets = [_checked_set(g, t) for g, t in sets]
    if not sets:
        raise ValueError("run_trial_sets needs at least one (genotypes, trials) set")
    if int(segment_steps) != segment_steps or segment_steps < 1:
        raise ValueError(f"segment_steps must be a positive integer, got {segment_steps!r}")
    w = _world(noise_scale, world_overrides)
    # Each set's genotypes are decoded on their own, as run_trials decodes them,
    # and the tables joined along the batch axis (last).
    nets = [ctrnn.decode(g) for g, _ in sets]
    nets = nets[0] if len(nets) == 1 else jax.tree.map(lambda *p: np.concatenate(p, axis=-1), *nets)
    row_gs, col_sets, offset = [], [], 0
    for g, t in sets:
        row_g, cols = _rows(g, t)
        row_gs.append(row_g + offset)
        col_sets.append(cols)
        offset += g.shape[0]
    row_g = np.concatenate(row_gs)
    cols = tuple(np.concatenate(c) for c in zip(*col_sets))
    w_tree = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), w)
    res = _run_early_exit(nets, row_g, cols, w_tree, int(segment_steps), executed)
    out, start = [], 0
    for g, t in sets:
        G, N = g.shape[0], len(t)
        out.append({name: res[name][start:start + G * N].reshape(G, N) for name in RESULT_FIELDS})
        start += G * N
    return out


def run_trials(genotypes, trials: Trials, noise_scale: float = 1.0, world_overrides=None, *,
               early_exit: bool = True, segment_steps: int = SEGMENT_STEPS,
               executed: ExecutedSteps | None = None) -> dict:
    """Raw per-trial results, arrays of shape (G, N), without fitness.

    ``early_exit`` (the default) runs trials in segments and drops finished
    ones; ``early_exit=False`` runs each chunk of rows until its slowest trial
    ends, as earlier versions did.  Both give bitwise the same results.
    ``executed``, if given, counts the trial-steps the kernel computed.
    """
    if early_exit:
        return run_trial_sets([(genotypes, trials)], noise_scale, world_overrides,
                              segment_steps=segment_steps, executed=executed)[0]
    g, trials = _checked_set(genotypes, trials)
    w = _world(noise_scale, world_overrides)
    nets = ctrnn.decode(g)
    G, N = g.shape[0], len(trials)
    row_g, cols = _rows(g, trials)
    w_tree = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), w)
    out = {name: [] for name in RESULT_FIELDS}
    for start, stop, size in _padded_chunks(G * N):
        args = [_pad(row_g[start:stop], size)] + [_pad(c[start:stop], size) for c in cols]
        res = _run_rows(nets, *args, w_tree)
        if executed is not None:
            executed.add(size, int(np.max(np.asarray(res[4]))))
        for name, value in zip(RESULT_FIELDS, res):
            out[name].append(np.asarray(value)[: stop - start])
    return {name: np.concatenate(v).reshape(G, N) for name, v in out.items()}


def evaluate(genotypes, trials: Trials, noise_scale: float = 1.0, world_overrides=None) -> xr.Dataset:
    """Per-trial records of G genotypes on N trials, as an xarray Dataset (genotype, trial)."""
    raw = run_trials(genotypes, trials, noise_scale, world_overrides)
    gripped = raw["gripper"] >= 0
    T = raw["end_step"]
    A = fitness.aggregation(raw["d_rr"])
    C = fitness.collision(raw["n_collisions"])
    S = fitness.self_assembly(gripped, raw["gs_steps"], T)
    dims = ("genotype", "trial")
    ds = xr.Dataset(
        {
            "F": (dims, A * C * S, {"units": "1", "long_name": "trial fitness F = A C S (eq. 4)"}),
            "A": (dims, A, {"units": "1", "long_name": "aggregation component (eq. 5)"}),
            "C": (dims, C, {"units": "1", "long_name": "collision component (eq. 6)"}),
            "S": (dims, S, {"units": "1", "long_name": "self-assembly component (eq. 7)"}),
            "d_rr": (dims, raw["d_rr"].astype(np.float64), {"units": "cm", "long_name": "final centre distance"}),
            "n_collisions": (dims, raw["n_collisions"].astype(np.int32), {"units": "1", "long_name": "penalised collisions"}),
            "n_contacts": (dims, raw["n_contacts"].astype(np.int32), {"units": "1", "long_name": "accepted grasping contacts"}),
            "gripped": (dims, gripped, {"long_name": "a grip was achieved"}),
            "gripper": (dims, raw["gripper"].astype(np.int8), {"long_name": "gripping robot: 0 L, 1 R, -1 none"}),
            "end_step": (dims, T.astype(np.int32), {"units": "1", "long_name": "steps the trial ran (T)"}),
            "gs_steps": (dims, raw["gs_steps"].astype(np.int32), {"units": "1", "long_name": "steps with GS active (sum K(t))"}),
        },
        coords=_trial_coords(trials),
        attrs={"noise_scale": float(noise_scale)},
    )
    return ds


def _trial_coords(trials: Trials) -> dict:
    return {
        "alpha": ("trial", np.degrees(trials.alpha), {"units": "degree", "long_name": "orientation of s-bot L"}),
        "beta": ("trial", np.degrees(trials.beta), {"units": "degree", "long_name": "orientation of s-bot R"}),
        "distance": ("trial", np.asarray(trials.distance, np.float64), {"units": "cm", "long_name": "initial distance"}),
        "duplet": ("trial", np.asarray(trials.duplet, np.int32), {"long_name": "index of the (alpha, beta) duplet"}),
        "repeat": ("trial", np.asarray(trials.repeat, np.int32), {"long_name": "repeat number within the duplet"}),
    }


def _mean_F(raw) -> np.ndarray:
    F = fitness.trial_fitness(raw["d_rr"], raw["n_collisions"], raw["gripper"] >= 0, raw["gs_steps"], raw["end_step"])
    return F.mean(axis=1)


def mean_fitness(genotypes, trials: Trials, noise_scale: float = 1.0, world_overrides=None) -> np.ndarray:
    """Mean F over the trials for each genotype, shape (G,): the GA's fitness."""
    return _mean_F(run_trials(genotypes, trials, noise_scale, world_overrides))


def mean_fitness_sets(sets, noise_scale: float = 1.0, world_overrides=None) -> list[tuple[np.ndarray, int]]:
    """:func:`mean_fitness` of several (genotypes, trials) sets, evaluated in one batch; bitwise each set's alone.

    One (mean F per genotype, trial-steps simulated) pair per set: the
    trial-steps sum every trial's length, what the work of the set was.
    """
    return [(_mean_F(raw), int(raw["end_step"].astype(np.int64).sum()))
            for raw in run_trial_sets(sets, noise_scale, world_overrides)]


# ---------------------------------------------------------------- recording


@partial(jax.jit, static_argnums=(6,))
def _record_rows(net, alpha, beta, distance, keys, w, max_steps):
    # One genotype for the whole batch: a trailing axis of 1 broadcasts over trials.
    params = world.Params(net=jax.tree.map(lambda p: p[..., None], net), world=w)
    reset_keys, run_keys = _split_keys(keys)
    state = world.reset(params, reset_keys, alpha, beta, distance)

    def advance(s):
        new, info = world.step(params, s, run_keys)
        active = ~s.done
        new = loop.keep_finished(s.done, s, new)
        frame = (new.pos, new.head, new.aperture, new.y, info.inputs, info.outputs,
                 info.collision & active, info.contact & active, active)
        return new, frame

    final, frames = loop.recorded(advance, state, max_steps)
    # scan stacks steps first; put the trial (batch) axis first for the dataset.
    frames = tuple(jnp.moveaxis(f, -1, 0) for f in frames)
    return jnp.moveaxis(state.pos, -1, 0), jnp.moveaxis(state.head, -1, 0), frames, (final.gripper, final.t, final.n_collisions)


def record(genotype, trials: Trials, noise_scale: float = 1.0, world_overrides=None) -> xr.Dataset:
    """Per-step traces of one genotype on the given trials.

    Step 0 is the initial configuration; step t >= 1 is the state after t
    cycles.  Steps after a trial ended repeat its final state, with
    ``active`` False.
    """
    g = ctrnn.validate_genotypes(genotype)
    if g.shape[0] != 1:
        raise ValueError(f"record() takes one genotype, got {g.shape[0]}")
    trials = _validate_trials(trials)
    w = _world(noise_scale, world_overrides)
    net = ctrnn.decode(g[0])
    w_tree = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), w)
    N = len(trials)
    cols = (
        np.asarray(trials.alpha, np.float32),
        np.asarray(trials.beta, np.float32),
        np.asarray(trials.distance, np.float32),
        np.asarray(trials.key, np.uint32),
    )
    parts = []
    for start, stop, size in _padded_chunks(N):
        res = _record_rows(net, *(_pad(c[start:stop], size) for c in cols), w_tree, int(w.max_steps))
        parts.append(jax.tree.map(lambda x: np.asarray(x)[: stop - start], res))
    pos0, head0, frames, final = (jax.tree.map(lambda *xs: np.concatenate(xs), *[p[i] for p in parts]) for i in range(4))
    final_gripper, final_t, final_collisions = final
    pos, head, aperture, y, inputs, outputs, collision, contact, active = frames
    steps = np.arange(int(w.max_steps) + 1)
    pos = np.concatenate([pos0[:, None], pos], axis=1)
    head = np.concatenate([head0[:, None], head], axis=1)
    aperture = np.concatenate([np.ones((N, 1, 2), np.float32), aperture], axis=1)
    y = np.concatenate([np.zeros((N, 1, 2, ctrnn.N_HIDDEN), np.float32), y], axis=1)
    pad_io = lambda a: np.concatenate([a, a[:, -1:]], axis=1)  # inputs/outputs of step t drive t -> t+1
    ds = xr.Dataset(
        {
            "pos": (("trial", "step", "robot", "xy"), pos, {"units": "cm", "long_name": "turret centre position"}),
            "heading": (("trial", "step", "robot"), np.degrees(np.arctan2(head[..., 1], head[..., 0])).astype(np.float32), {"units": "degree", "long_name": "heading, world frame, counter-clockwise from +x"}),
            "aperture": (("trial", "step", "robot"), aperture, {"units": "1", "long_name": "gripper aperture, 1 open"}),
            "y": (("trial", "step", "robot", "neuron"), y, {"long_name": "hidden-neuron state"}),
            "inputs": (("trial", "step", "robot", "input"), pad_io(inputs), {"long_name": "network inputs read at this step"}),
            "outputs": (("trial", "step", "robot", "output"), pad_io(outputs), {"long_name": "network outputs Z(o) at this step"}),
            "collision": (("trial", "step"), np.concatenate([np.zeros((N, 1), bool), collision], axis=1), {"long_name": "penalised collision in the step ending here"}),
            "contact": (("trial", "step"), np.concatenate([np.zeros((N, 1), bool), contact], axis=1), {"long_name": "accepted grasping contact in the step ending here"}),
            "active": (("trial", "step"), np.concatenate([np.ones((N, 1), bool), active], axis=1), {"long_name": "trial still running (False after it ended)"}),
            "gripper": (("trial",), final_gripper.astype(np.int8), {"long_name": "gripping robot: 0 L, 1 R, -1 none"}),
            "end_step": (("trial",), final_t.astype(np.int32), {"units": "1", "long_name": "steps the trial ran (T)"}),
            "n_collisions": (("trial",), final_collisions.astype(np.int32), {"units": "1", "long_name": "penalised collisions"}),
        },
        coords={
            "step": ("step", steps),
            "time": ("step", steps * float(w.dt), {"units": "s", "long_name": "simulated time"}),
            "robot": ("robot", ["L", "R"]),
            "xy": ("xy", ["x", "y"]),
            "neuron": ("neuron", np.arange(1, ctrnn.N_HIDDEN + 1)),
            "input": ("input", ["GA", "GG"] + [f"CAM{i}" for i in range(1, 9)] + ["GS"]),
            "output": ("output", ["left", "right", "gripper"]),
            **_trial_coords(trials),
        },
        attrs={"noise_scale": float(noise_scale)},
    )
    return ds
