"""Selection of the controller for the real robots (section 6, second paragraph).

1. Runs: those whose best genotype reached F = 100 during evolution.  If none
   did (likely at small scales) fall back to the runs with the highest best
   fitness (every run whose ``max_fitness`` equals the maximum over runs).
   The datasets record which rule was used (``fallback_used``).
2. Pool: the best genotype of every ``stride``-th generation from
   ``first_generation`` to the last generation of each of those runs, in
   (run, generation) order.  The paper's pool is generations 5,000-10,000
   (stride 1).
3. Each pool member is evaluated on the same trial set: every Theta_n duplet
   ``trials_per_duplet`` times, keyed by the selection seed, initial distance
   from U[25, 30] cm, full noise, under the trial rules of section 5 (a trial
   ends at a grip, at 20 penalised collisions or after 250 steps).
4. The chosen controller is the member with the highest mean fitness F (ties:
   the first in pool order).

``method: exhaustive`` evaluates every member on every trial, as the paper
did.  ``method: racing`` (the default) gives the same choice for less work:
each chunk evaluates its members on a first slice of the trial set (every
duplet ``race_first`` times), and after each slice drops every member whose
upper confidence bound (mean + ``race_z`` standard errors) falls below the
best member's lower bound; the slices double until the survivors have the
whole trial set.  The chosen controller is the best survivor on the whole
set; a survivor's numbers are bitwise those of an exhaustive evaluation.  A
chunk races only against its own members, which drops no more than racing
the whole pool would.  The datasets record, per member, how many trials it
ran (``trials_evaluated``) and the round it was dropped in (``dropped_round``).

The pool is split into ``chunks`` jobs (``sbotlab select-chunk``), one file
each, merged by ``sbotlab select-merge`` into ``selection.nc``.  Every chunk
measures its evaluation time, from which the merge reports seconds per pool
member and per trial and a paper-scale estimate.

Layer: stage.  It imports ``sbotlab.analysis`` and the layers below, never another stage.
"""
from __future__ import annotations

import time

import numpy as np
import xarray as xr

from sbotlab.analysis.pool import EVOLUTION_VARS, check_evolution, pool_generations, pool_members, pooled_runs  # noqa: F401
from sbotlab.analysis.trials import theta_trials
from sbotlab.data import contracts, paper
from sbotlab.data.io import DatasetError, write_dataset
from sbotlab.settings.arguments import UsageError, check_positive, load_workflow_config, writable_output
from sbotlab.tools import machine
from sbotlab.tools.estimate import paper_selection_core_hours

CHUNK_VARS = ("mean_fitness", "success_rate", "duplet_mean_fitness", "duplet_success_rate")
# Trial-set settings that every chunk of one selection must share.
SETTINGS = ("first_generation", "stride", "theta_n", "trials_per_duplet", "seed", "noise_scale", "max_collisions", "chunks",
            "method", "race_first", "race_z")
METHODS = ("racing", "exhaustive")
ROWS_PER_CALL = 16_384  # genotype x trial rows per evaluate() call (bounds memory)


# ------------------------------------------------------------------ pool
# The pool's rule (runs that reached F = 100, else the fallback; every stride-th generation) is
# sbotlab.analysis.pool's, shared with the N-robot selection.


def chunk_index(n_members: int, chunks: int, k: int) -> np.ndarray:
    """Pool indices of chunk ``k`` of ``chunks``: contiguous, sizes differing by at most one (may be empty)."""
    if int(chunks) != chunks or chunks < 1:
        raise ValueError(f"chunks must be a positive integer, got {chunks!r}")
    if int(k) != k or not 0 <= k < chunks:
        raise ValueError(f"chunk index must be in 0..{chunks - 1}, got {k!r}")
    return np.array_split(np.arange(n_members), int(chunks))[int(k)]


# ------------------------------------------------------------ evaluation


def _empty_summaries(G: int, n_duplets: int) -> dict:
    """Per-member summary arrays, NaN until filled."""
    return {
        "mean_fitness": np.full(G, np.nan),
        "success_rate": np.full(G, np.nan),
        "mean_collisions": np.full(G, np.nan),
        "duplet_mean_fitness": np.full((G, n_duplets), np.nan),
        "duplet_success_rate": np.full((G, n_duplets), np.nan),
    }


def evaluate_members(genotypes, trials, n_duplets: int, noise_scale: float = 1.0,
                     max_collisions: int = paper.MAX_COLLISIONS, rows_per_call: int = ROWS_PER_CALL,
                     warmup: bool = True):
    """Per-member summaries of ``genotypes`` (G, 263) on ``trials``.

    Returns a dict: mean_fitness (G,), success_rate (G,), mean_collisions (G,),
    duplet_mean_fitness (G, n_duplets), duplet_success_rate (G, n_duplets),
    and timing: batch_seconds, batch_sizes (lists).  With ``warmup`` the first
    batch runs once untimed first, so that the timed batches of that size
    exclude compilation.
    """
    from sbotlab.engine import evaluate

    g = np.asarray(genotypes, dtype=np.float64).reshape(-1, np.shape(genotypes)[-1])
    G, N = g.shape[0], len(trials)
    duplet = np.asarray(trials.duplet)
    counts = np.bincount(duplet, minlength=n_duplets)
    out = {**_empty_summaries(G, n_duplets), "batch_seconds": [], "batch_sizes": []}
    per_call = max(1, int(rows_per_call) // max(N, 1))
    overrides = {"max_collisions": int(max_collisions)}
    if warmup and G:
        # Compile for this batch shape before timing, so the timings are the steady cost.
        evaluate.run_trials(g[:per_call], trials, noise_scale=noise_scale, world_overrides=overrides)
    for start in range(0, G, per_call):
        stop = min(G, start + per_call)
        t0 = time.perf_counter()
        res = evaluate.evaluate(g[start:stop], trials, noise_scale=noise_scale, world_overrides=overrides)
        F = res["F"].values
        ok = res["gripped"].values
        nc = res["n_collisions"].values
        out["batch_seconds"].append(time.perf_counter() - t0)
        out["batch_sizes"].append(stop - start)
        out["mean_fitness"][start:stop] = F.mean(axis=1)
        out["success_rate"][start:stop] = ok.mean(axis=1)
        out["mean_collisions"][start:stop] = nc.mean(axis=1)
        for j in range(stop - start):
            out["duplet_mean_fitness"][start + j] = np.bincount(duplet, weights=F[j], minlength=n_duplets) / counts
            out["duplet_success_rate"][start + j] = np.bincount(duplet, weights=ok[j], minlength=n_duplets) / counts
    return out


def race_rounds(trials_per_duplet: int, first: int) -> list[int]:
    """Cumulative repeats per duplet at the end of each racing round: first, 2 first, 4 first, ..., all."""
    if int(first) != first or first < 1:
        raise ValueError(f"race_first must be a positive integer, got {first!r}")
    ends, r = [], int(first)
    while r < int(trials_per_duplet):
        ends.append(r)
        r *= 2
    return ends + [int(trials_per_duplet)]


def race_drops(sums, sq_sums, n: int, alive, z: float):
    """Members to drop after ``n`` trials each: upper bound (mean + z SE) below the best lower bound.

    ``sums`` and ``sq_sums`` are per-member sums of F and F**2 over the same
    ``n`` trials; only ``alive`` members take part.
    """
    mean = sums / n
    var = np.maximum(sq_sums / n - mean * mean, 0.0) * (n / max(n - 1, 1))
    half = float(z) * np.sqrt(var / n)
    best_lower = np.max(np.where(alive, mean - half, -np.inf))
    return alive & (mean + half < best_lower)


def race_members(genotypes, trials, n_duplets: int, noise_scale: float = 1.0,
                 max_collisions: int = paper.MAX_COLLISIONS, first: int = 1, z: float = 3.0,
                 rows_per_call: int = ROWS_PER_CALL):
    """Race ``genotypes`` (G, 263) over ``trials``; the summaries of evaluate_members plus the race's record.

    Returns also trials_evaluated (G,) and dropped_round (G,; -1 for a
    survivor) and round_trials (trials per member at the end of each round).
    A dropped member's summaries are over the trials it ran.
    """
    from sbotlab.engine import evaluate

    if not (np.isfinite(z) and z >= 0):
        raise ValueError(f"race_z must be a finite number >= 0, got {z!r}")
    g = np.asarray(genotypes, dtype=np.float64).reshape(-1, np.shape(genotypes)[-1])
    G, N = g.shape[0], len(trials)
    duplet = np.asarray(trials.duplet)
    repeat = np.asarray(trials.repeat)
    counts = np.bincount(duplet, minlength=n_duplets)
    ends = race_rounds(int(repeat.max()) + 1, first)
    out = {
        **_empty_summaries(G, n_duplets),
        "trials_evaluated": np.zeros(G, np.int64),
        "dropped_round": np.full(G, -1, np.int64),
        "round_trials": [],
    }
    # Results are kept for the members still racing only, one block of columns per round
    # (memory follows the survivors, not members x trials); ``order`` puts the columns run
    # so far into trial order, in which every sum and mean below is taken.
    alive = np.arange(G)
    blocks, ran_cols = [], np.zeros(0, np.int64)
    overrides = {"max_collisions": int(max_collisions)}
    lo = 0
    for rnd, hi in enumerate(ends):
        cols = np.flatnonzero((repeat >= lo) & (repeat < hi))
        part = trials.subset(cols)
        block = {"F": np.empty((len(alive), len(cols))), "ok": np.empty((len(alive), len(cols)), bool),
                 "nc": np.empty((len(alive), len(cols)), np.int32)}
        per_call = max(1, int(rows_per_call) // max(len(cols), 1))
        for start in range(0, len(alive), per_call):
            res = evaluate.evaluate(g[alive[start:start + per_call]], part, noise_scale=noise_scale, world_overrides=overrides)
            stop = start + res.sizes["genotype"]
            block["F"][start:stop] = res["F"].values
            block["ok"][start:stop] = res["gripped"].values
            block["nc"][start:stop] = res["n_collisions"].values
        blocks.append(block)
        ran_cols = np.concatenate([ran_cols, cols])
        order = np.argsort(ran_cols, kind="stable")
        out["trials_evaluated"][alive] += len(cols)
        out["round_trials"].append(len(ran_cols))
        lo = hi
        if hi == ends[-1]:
            break
        F = np.concatenate([b["F"] for b in blocks], axis=1)[:, order]
        drop = race_drops(F.sum(axis=1), (F * F).sum(axis=1), len(ran_cols), np.ones(len(alive), bool), z)
        if drop.any():
            # A dropped member's summaries are over the trials it ran, taken now: its results are complete.
            _summarise_dropped(out, alive[drop], F[drop], np.concatenate([b["ok"][drop] for b in blocks], axis=1)[:, order],
                               np.concatenate([b["nc"][drop] for b in blocks], axis=1)[:, order],
                               duplet[np.sort(ran_cols)], n_duplets)
            out["dropped_round"][alive[drop]] = rnd
            blocks = [{k: v[~drop] for k, v in b.items()} for b in blocks]
            alive = alive[~drop]
    # Survivors ran every trial: their results in trial order.
    order = np.argsort(ran_cols, kind="stable")
    full = {k: np.concatenate([b[k] for b in blocks], axis=1)[:, order] for k in ("F", "ok", "nc")}
    # NumPy's row means depend on the block's shape in the last bit, so they are taken
    # over blocks shaped as evaluate_members' batches, which makes them bitwise its numbers.
    per_call = max(1, int(rows_per_call) // max(N, 1))
    for start in range(0, G, per_call):
        stop = min(G, start + per_call)
        inside = (alive >= start) & (alive < stop)
        rows = alive[inside]
        if len(rows) == 0:
            continue
        for name, key in (("mean_fitness", "F"), ("success_rate", "ok"), ("mean_collisions", "nc")):
            values = np.zeros((stop - start, N), full[key].dtype)
            values[rows - start] = full[key][inside]
            out[name][rows] = values.mean(axis=1)[rows - start]
    for i, j in enumerate(alive):
        out["duplet_mean_fitness"][j] = np.bincount(duplet, weights=full["F"][i], minlength=n_duplets) / counts
        out["duplet_success_rate"][j] = np.bincount(duplet, weights=full["ok"][i], minlength=n_duplets) / counts
    return out


def _summarise_dropped(out: dict, members, F, ok, nc, duplet, n_duplets: int):
    """Fill ``out``'s summaries of dropped ``members`` from their results (rows) on the trials they ran (``duplet``)."""
    c = np.bincount(duplet, minlength=n_duplets)
    for i, j in enumerate(members):
        out["mean_fitness"][j] = F[i].mean()
        out["success_rate"][j] = ok[i].mean()
        out["mean_collisions"][j] = nc[i].mean()
        out["duplet_mean_fitness"][j] = np.bincount(duplet, weights=F[i], minlength=n_duplets) / c
        out["duplet_success_rate"][j] = np.bincount(duplet, weights=ok[i], minlength=n_duplets) / c


def steady_seconds_per_member(batch_seconds, batch_sizes) -> float:
    """Seconds per member over the batches of the first batch's size (compiled by the warm-up).

    A last, smaller batch has another shape and may include a compilation, so it is left out
    unless it is the only batch.
    """
    t = np.asarray(batch_seconds, dtype=np.float64)
    n = np.asarray(batch_sizes, dtype=np.float64)
    if len(t) == 0:
        return float("nan")
    full = n == n[0]
    return float(t[full].sum() / n[full].sum())


def duplet_coords(d):
    """The duplet coordinates of a selection dataset (alpha, beta in degrees, symmetric) of duplets ``d``."""
    from sbotlab.engine import orientations

    return {
        "duplet": ("duplet", np.arange(len(d))),
        "alpha": ("duplet", np.degrees(d[:, 0]), {"units": "degree", "long_name": "orientation of s-bot L"}),
        "beta": ("duplet", np.degrees(d[:, 1]), {"units": "degree", "long_name": "orientation of s-bot R"}),
        "symmetric": ("duplet", orientations.is_symmetric(d)),
    }


def chunk_dataset(evo: xr.Dataset, k: int, chunks: int, first_generation: int, stride: int, theta_n: int,
                  trials_per_duplet: int, seed: int, noise_scale: float = 1.0,
                  max_collisions: int = paper.MAX_COLLISIONS, method: str = "exhaustive",
                  race_first: int = 1, race_z: float = 3.0) -> xr.Dataset:
    """Evaluate chunk ``k`` of the pool; a Dataset with dims member (this chunk's) and duplet."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    pool = pool_members(evo, first_generation, stride)
    idx = chunk_index(pool.sizes["member"], chunks, k)
    members = pool.isel(member=idx)
    trials, d = theta_trials(theta_n, trials_per_duplet, seed)
    t0 = time.perf_counter()
    racing = method == "racing"
    if len(idx) and racing:
        res = race_members(members["genotype"].values, trials, len(d), noise_scale, max_collisions,
                           race_first, race_z)
    elif len(idx):
        res = evaluate_members(members["genotype"].values, trials, len(d), noise_scale, max_collisions)
        res["trials_evaluated"] = np.full(len(idx), len(trials), np.int64)
        res["dropped_round"] = np.full(len(idx), -1, np.int64)
    else:
        empty = np.zeros((0,))
        res = {"mean_fitness": empty, "success_rate": empty, "mean_collisions": empty,
               "duplet_mean_fitness": np.zeros((0, len(d))), "duplet_success_rate": np.zeros((0, len(d))),
               "batch_seconds": [], "batch_sizes": [], "trials_evaluated": np.zeros(0, np.int64),
               "dropped_round": np.zeros(0, np.int64)}
    wall = time.perf_counter() - t0
    # Racing: the whole chunk's wall time per member (what a member costs on average);
    # exhaustive: the steady cost per member, compilation excluded.
    spm = wall / len(idx) if racing and len(idx) else steady_seconds_per_member(res.get("batch_seconds", []),
                                                                               res.get("batch_sizes", []))
    ds = xr.Dataset(
        {
            "mean_fitness": ("member", res["mean_fitness"], {"long_name": "mean trial fitness F over the trial set"}),
            "success_rate": ("member", res["success_rate"], {"long_name": "fraction of trials ending in a grip"}),
            "mean_collisions": ("member", res["mean_collisions"], {"long_name": "mean penalised collisions per trial"}),
            "duplet_mean_fitness": (("member", "duplet"), res["duplet_mean_fitness"],
                                    {"long_name": "mean trial fitness F per duplet"}),
            "duplet_success_rate": (("member", "duplet"), res["duplet_success_rate"],
                                    {"long_name": "fraction of the duplet's trials ending in a grip"}),
            "trials_evaluated": ("member", np.asarray(res["trials_evaluated"], np.int64),
                                 {"units": "1", "long_name": "selection trials the member ran (fewer: dropped by racing)"}),
            "dropped_round": ("member", np.asarray(res["dropped_round"], np.int64),
                              {"long_name": "racing round after which the member was dropped (0-based; -1 survived)"}),
        },
        coords={
            "member": ("member", members["member"].values, {"long_name": "index in the whole pool"}),
            "run": ("member", members["run"].values, {"long_name": "evolutionary run (seed)"}),
            "generation": ("member", members["generation"].values,
                           {"long_name": "generation (0-based) whose best genotype this is"}),
            **duplet_coords(d),
        },
        attrs={
            "chunk": int(k),
            "pool_size": int(pool.sizes["member"]),
            "fallback_used": int(pool.attrs["fallback_used"]),
            "pooled_runs": pool.attrs["pooled_runs"],
            "first_generation": int(first_generation),
            "stride": int(stride),
            "theta_n": int(theta_n),
            "trials_per_duplet": int(trials_per_duplet),
            "seed": int(seed),
            "noise_scale": float(noise_scale),
            "max_collisions": int(max_collisions),
            "chunks": int(chunks),
            "method": str(method),
            "race_first": int(race_first),
            "race_z": float(race_z),
            "race_round_trials": np.asarray(res.get("round_trials", [len(trials)]), np.int64),
            "n_trials": int(len(trials)),
            "eval_seconds": float(wall),
            "seconds_per_member": spm,
            "machine": machine.description(),
        },
    )
    return ds


# ------------------------------------------------------------------ merge


def merge_chunks(evo: xr.Dataset, chunk_list, names=None) -> xr.Dataset:
    """Check that the chunks cover the pool exactly once with one trial set, and pick the controller."""
    if not chunk_list:
        raise ValueError("select-merge needs at least one chunk dataset")
    names = list(names) if names is not None else [f"chunk #{i}" for i in range(len(chunk_list))]
    first = chunk_list[0]
    for ds, name in zip(chunk_list, names):
        missing = [v for v in CHUNK_VARS if v not in ds.variables]
        if missing:
            raise DatasetError(f"dataset {name} lacks required variables: {', '.join(missing)}")
        for key in SETTINGS:
            if ds.attrs.get(key) != first.attrs.get(key):
                raise DatasetError(
                    f"dataset {name}: {key} = {ds.attrs.get(key)!r} differs from {names[0]}'s {first.attrs.get(key)!r}"
                )
    a = first.attrs
    if len(chunk_list) != int(a["chunks"]):
        raise DatasetError(f"got {len(chunk_list)} chunk datasets, but they were made as {a['chunks']} chunks")
    pool = pool_members(evo, int(a["first_generation"]), int(a["stride"]))
    nonempty = [ds for ds in chunk_list if ds.sizes["member"] > 0]
    if not nonempty:
        raise DatasetError("the chunk datasets hold no pool member")
    merged = xr.concat(nonempty, dim="member", data_vars="minimal", coords="minimal", compat="override",
                       join="outer", combine_attrs="drop_conflicts")
    merged = merged.sortby("member")
    expected = pool["member"].values
    got = merged["member"].values
    if len(got) != len(expected) or np.any(got != expected):
        raise DatasetError(
            f"the chunks cover pool members {got.tolist()[:10]}... but the pool from the evolution dataset has "
            f"{len(expected)} members: re-run select-chunk on the current evolution dataset"
        )
    if np.any(merged["run"].values != pool["run"].values) or np.any(merged["generation"].values != pool["generation"].values):
        raise DatasetError("the chunks' (run, generation) pairs do not match the current evolution dataset's pool")

    mf = merged["mean_fitness"].values
    if not np.all(np.isfinite(mf)):
        raise DatasetError("a pool member has a non-finite mean fitness")
    # Only members that ran the whole trial set compete (racing drops the others early).
    full = merged["trials_evaluated"].values == int(a["n_trials"]) if "trials_evaluated" in merged else np.ones(len(mf), bool)
    if not full.any():
        raise DatasetError("no pool member ran the whole selection trial set")
    best = int(np.argmax(np.where(full, mf, -np.inf)))  # first maximum: ties go to the earliest (run, generation)
    chosen = pool.isel(member=best)
    runs_all = evo["run"].values
    pooled = np.isin(runs_all, pool.attrs["pooled_runs"])
    fallback = bool(pool.attrs["fallback_used"])
    seconds = np.array([ds.attrs.get("seconds_per_member", np.nan) for ds in chunk_list], dtype=np.float64)
    sizes = np.array([ds.sizes["member"] for ds in chunk_list], dtype=np.float64)
    ok = np.isfinite(seconds) & (sizes > 0)
    spm = float(np.sum(seconds[ok] * sizes[ok]) / np.sum(sizes[ok])) if ok.any() else float("nan")
    spt = spm / int(a["n_trials"])
    paper_trials = paper.value(paper.SELECTION, "trials")
    rule = (
        "fallback: no run reached F = 100; pool taken from the run(s) with the highest best fitness"
        if fallback else "pool taken from the runs whose best genotype reached F = 100"
    )
    out = merged.assign(
        chosen_genotype=("gene", np.asarray(chosen["genotype"].values, np.float64),
                         {"long_name": "genotype of the chosen controller"}),
        chosen_member=((), np.int64(best), {"long_name": "pool index of the chosen controller"}),
        chosen_run=((), np.int64(chosen["run"].item()), {"long_name": "its evolutionary run (seed)"}),
        chosen_generation=((), np.int64(chosen["generation"].item()), {"long_name": "its generation"}),
        chosen_mean_fitness=((), float(mf[best]), {"long_name": "its mean fitness on the selection trials"}),
        chosen_success_rate=((), float(merged["success_rate"].values[best]),
                             {"long_name": "its fraction of selection trials ending in a grip"}),
        fallback_used=((), fallback, {"long_name": "True: no run reached F = 100, fallback rule used"}),
        reached_F100=("evolution_run", np.asarray(evo["reached_F100"].values, bool),
                      {"long_name": "the run's best genotype reached F = 100 during evolution"}),
        max_fitness=("evolution_run", np.asarray(evo["max_fitness"].values, np.float64),
                     {"long_name": "the run's highest best fitness during evolution"}),
        pooled=("evolution_run", pooled, {"long_name": "the run contributed to the pool"}),
    )
    out = out.assign_coords(evolution_run=("evolution_run", runs_all), gene=("gene", np.arange(pool.sizes["gene"])))
    out.attrs = {
        "fallback_used": int(fallback),
        "selection_rule": rule,
        "pooled_runs": np.asarray(pool.attrs["pooled_runs"], np.int64),
        **{key: a[key] for key in SETTINGS if key in a},
        "n_trials": int(a["n_trials"]),
        "pool_size": int(pool.sizes["member"]),
        "method": str(a.get("method", "exhaustive")),
        "members_dropped": int((~full).sum()),
        "member_trials_evaluated": int(merged["trials_evaluated"].sum()) if "trials_evaluated" in merged
        else int(a["n_trials"]) * len(mf),
        "seconds_per_member": spm,
        "seconds_per_trial": spt,
        "paper_scale_estimate_core_hours": paper_selection_core_hours(spt),
        "paper_scale_estimate_note": (
            f"{paper.POOL_SIZE} pool members x {paper_trials} trials at the measured seconds per trial, on one core "
            "of the machine named in 'machine', exhaustive (racing runs fewer); a trial ends at a grip, so the "
            "cost per trial follows this pool's trial lengths, and the paper's pool may cost otherwise "
            "(sbotlab estimate projects it from measured lengths)"
        ),
        "machine": str(a.get("machine", "")),
    }
    return out


# -------------------------------------------------------------------- CLI


def chunk_arguments(p):
    p.add_argument("--evolution", required=True, help="evolution.nc (combined runs)")
    p.add_argument("--out", required=True, help="chunk dataset to write")
    p.add_argument("--chunk", type=int, required=True, help="chunk index, 0-based, below the selection's chunks")
    p.add_argument("--noise-scale", type=float, default=1.0)
    p.add_argument("--max-collisions", type=int, default=paper.MAX_COLLISIONS,
                   help="a trial ends at this many penalised collisions (section 5: 20)")
    from sbotlab.settings import sections  # here, not at the top: the workflow imports this module while parsing, without JAX

    sections.add_options(p, sections.SelectionConfig)
    return run_chunk


def race_sample_arguments(p):
    p.add_argument("--evolution", required=True, help="evolution.nc (combined runs) whose pool the sample races")
    p.add_argument("--out", required=True, help="the sample's dataset (a selection chunk) to write")
    from sbotlab.settings import sections

    sections.add_options(p, sections.uses(sections.SelectionConfig, "first_generation"), sections.RaceSampleConfig)
    return run_race_sample


def race_sample(evo: xr.Dataset, first_generation: int, target: dict, pooled_runs: int) -> xr.Dataset:
    """Racing at another scale's selection settings on this pool: chunk 0, of that scale's members per chunk.

    ``target`` is that scale's resolved config.  The pool is this
    evolution's best genotypes from ``first_generation`` on, at the target's
    stride, split into as many chunks as make chunks of the target's size
    (its pool of ``pooled_runs`` runs over its chunks); the trial set,
    seed and racing settings are the target's.  What racing runs of the
    exhaustive member-trials here stands for what it would run there.
    """
    from sbotlab.tools.estimate import pool_size
    from sbotlab.settings.sections import SelectionConfig

    sel = SelectionConfig.from_config(target)
    per_chunk = max(1, -(-pool_size(target, pooled_runs) // sel.chunks))
    members = pool_members(evo, first_generation, sel.stride).sizes["member"]
    chunks = max(1, -(-members // per_chunk))
    ds = chunk_dataset(evo, 0, chunks, first_generation, sel.stride, sel.theta_n, sel.trials_per_duplet, sel.seed,
                       method="racing", race_first=sel.race_first, race_z=sel.race_z)
    return ds.assign_attrs(sample_of=str(target["scale"]), sample_members_per_chunk=int(per_chunk))


def run_race_sample(args) -> int:
    from sbotlab.settings import sections
    from sbotlab.settings.config import workflow_config
    from sbotlab.tools.estimate import default_pooled_runs

    (this, sample), config = sections.from_args(args, sections.uses(sections.SelectionConfig, "first_generation"),
                                              sections.RaceSampleConfig)
    target = workflow_config(overrides={"scale": sample.of})
    out = writable_output(args.out)
    evo = check_evolution(contracts.load_evolution(args.evolution, load=False), args.evolution)
    ds = race_sample(evo, this.first_generation, target, default_pooled_runs(target))
    write_dataset(ds, out, config=config, seed=int(ds.attrs["seed"]), contract=contracts.RACE_SAMPLE)
    n, trials = ds.sizes["member"], int(ds.attrs["n_trials"])
    print(f"race sample at the {sample.of} scale's selection settings: {n} of {ds.attrs['pool_size']} pool members "
          f"(the {sample.of} scale's chunk: {ds.attrs['sample_members_per_chunk']}) x {trials} trials; "
          f"{int((ds['dropped_round'] < 0).sum())} survived; member-trials run "
          f"{int(ds['trials_evaluated'].sum()) / max(n * trials, 1):.1%} of exhaustive, in {ds.attrs['eval_seconds']:.1f} s")
    return 0


def merge_arguments(m):
    m.add_argument("--evolution", required=True, help="evolution.nc the chunks were made from")
    m.add_argument("--out", required=True, help="selection.nc to write")
    m.add_argument("--workflow-config", default=None)
    m.add_argument("chunk_files", nargs="+", metavar="CHUNK", help="the chunk datasets")
    return run_merge


def run_chunk(args) -> int:
    from sbotlab.settings import sections

    (sel,), config = sections.from_args(args, sections.SelectionConfig)
    if not 0 <= args.chunk < sel.chunks:
        raise UsageError(f"--chunk must be in 0..{sel.chunks - 1}, got {args.chunk}")
    check_positive(args, "max_collisions")
    if not (np.isfinite(args.noise_scale) and args.noise_scale >= 0):
        raise UsageError(f"--noise-scale must be a finite number >= 0, got {args.noise_scale}")
    out = writable_output(args.out)
    evo = check_evolution(contracts.load_evolution(args.evolution, load=False), args.evolution)
    ds = chunk_dataset(evo, args.chunk, sel.chunks, sel.first_generation, sel.stride, sel.theta_n,
                       sel.trials_per_duplet, sel.seed, args.noise_scale, args.max_collisions,
                       sel.method, sel.race_first, sel.race_z)
    write_dataset(ds, out, config=config, seed=sel.seed, contract=contracts.SELECTION_CHUNK)
    n = ds.sizes["member"]
    print(f"chunk {args.chunk}/{sel.chunks}: {n} of {ds.attrs['pool_size']} pool members x {ds.attrs['n_trials']} "
          f"trials in {ds.attrs['eval_seconds']:.1f} s ({ds.attrs['seconds_per_member']:.3f} s per member; "
          f"{ds.attrs['machine']}); fallback_used={ds.attrs['fallback_used']}; {sel.method}: "
          f"{int((ds['dropped_round'] >= 0).sum())} dropped, {int(ds['trials_evaluated'].sum())} member-trials run")
    return 0


def run_merge(args) -> int:
    out = writable_output(args.out)
    config = load_workflow_config(args.workflow_config)
    evo = check_evolution(contracts.load_evolution(args.evolution, load=False), args.evolution)
    chunks = [contracts.load_selection_chunk(p) for p in args.chunk_files]
    ds = merge_chunks(evo, chunks, names=args.chunk_files)
    write_dataset(ds, out, config=config, seed=int(ds.attrs["seed"]), contract=contracts.SELECTION)
    print(
        f"selection: {ds.attrs['selection_rule']}; pool of {ds.attrs['pool_size']} members from runs "
        f"{np.atleast_1d(ds.attrs['pooled_runs']).tolist()}; chosen run {int(ds.chosen_run)} generation {int(ds.chosen_generation)} "
        f"(mean F {float(ds.chosen_mean_fitness):.3f}, success rate {float(ds.chosen_success_rate):.3f}); "
        f"{ds.attrs['method']}: {ds.attrs['members_dropped']} members dropped; "
        f"{ds.attrs['seconds_per_member']:.3f} s per member, paper-scale estimate "
        f"{ds.attrs['paper_scale_estimate_core_hours']:.0f} core-hours ({ds.attrs['machine']})"
    )
    return 0
