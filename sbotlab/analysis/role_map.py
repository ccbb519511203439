"""What sets the role: a controller's gripper over a grid of start conditions, and what changes it.

Section 6.2 says that in asymmetric starts "the role that each s-bot assumes
can (usually) be predicted knowing the combination of alpha and beta", while
in symmetric starts noise decides.  A trial's start has more than (alpha,
beta): the start distance (U[25, 30] cm) and each robot's initial orientation
noise (U[-5, 5] degrees).  With every noise term off, a controller is a
deterministic map from the start to the gripper; the **role map** is that map
on a grid of every Theta_n duplet x start distances x orientation offsets of
s-bot L and of s-bot R within the paper's +-5 degrees.

Measures (pure functions of gripper arrays, so they can be checked on
hand-made maps; gripper codes as in ``roles``: 0 L, 1 R, -1 no grip):

* **zero-noise role ratio** of a duplet: the share of its successful grid
  starts in which its majority robot grips (1: the duplet alone sets the role).
* **role changes along the distance**: along each distance strip (fixed
  offsets), the number of times the gripper changes between consecutive
  successful starts; likewise along s-bot L's and s-bot R's offset.
* **distance share** and **offset share**: the minority share of a
  distance strip (fixed offsets), and of an offset plane (fixed distance),
  averaged.  A role set by (alpha, beta) alone has both at 0; a role set by
  the distance alone has an offset share of 0.
* **noise share**: at fixed starts, the share of trials with full noise
  during the trial (the start itself fixed: no initial orientation noise)
  whose gripper differs from the gripper of the same start without noise.

Layer: lower (role determinants).  It imports no stage.
"""
from __future__ import annotations

import numpy as np

from sbotlab.analysis import roles

OFFSET_LIMIT_DEG = 5.0  # the paper's initial orientation noise, U[-5, 5] degrees on each robot
DISTANCE_RANGE = (25.0, 30.0)  # cm, the paper's start distances


# ---------------------------------------------------------------- measures on gripper arrays


def _valid(g):
    g = np.asarray(g)
    if g.size and not np.all(np.isin(g, (roles.NO_GRIPPER, roles.GRIPPER_L, roles.GRIPPER_R))):
        raise ValueError("gripper codes must be -1 (none), 0 (s-bot L) or 1 (s-bot R)")
    return g


def majority_share(gripper, axis=None) -> np.ndarray:
    """Share of the successful entries (gripper >= 0) held by the more frequent robot; NaN where none succeeded."""
    g = _valid(gripper)
    return roles.role_ratio_from_counts(np.sum(g == roles.GRIPPER_L, axis=axis), np.sum(g == roles.GRIPPER_R, axis=axis))


def role_changes(gripper, axis: int = -1) -> np.ndarray:
    """Times the gripper changes between consecutive successful entries along ``axis`` (failures skipped)."""
    g = np.moveaxis(_valid(gripper), axis, -1)
    lead = g.shape[:-1]
    flat = g.reshape(-1, g.shape[-1])
    out = np.zeros(len(flat), np.int64)
    for i, row in enumerate(flat):
        ok = row[row >= 0]
        out[i] = int(np.count_nonzero(ok[1:] != ok[:-1])) if len(ok) > 1 else 0
    return out.reshape(lead)


def minority_share(gripper, axes) -> np.ndarray:
    """1 - majority share over ``axes`` (the role's variation within them); NaN where nothing succeeded."""
    return 1.0 - majority_share(gripper, axis=tuple(np.atleast_1d(axes)))


def grid_measures(gripper) -> dict[str, np.ndarray]:
    """The per-duplet measures of a role map ``gripper`` (duplet, distance, offset_l, offset_r).

    Returns arrays over duplets: zero-noise role ratio, grip share, median role
    changes along the distance / along L's offset / along R's offset, and the
    distance and offset shares (means over strips / planes that hold a success).
    """
    g = _valid(gripper)
    if g.ndim != 4:
        raise ValueError(f"a role map is (duplet, distance, offset_l, offset_r); got {g.ndim} dims")
    with np.errstate(invalid="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN slices: a duplet that never grips
            return {
                "zero_noise_role_ratio": majority_share(g, axis=(1, 2, 3)),
                "grip_share": (g >= 0).mean(axis=(1, 2, 3)),
                "changes_along_distance": np.median(role_changes(g, axis=1), axis=(1, 2)).astype(np.float64),
                "changes_along_offset_l": np.median(role_changes(g, axis=2), axis=(1, 2)).astype(np.float64),
                "changes_along_offset_r": np.median(role_changes(g, axis=3), axis=(1, 2)).astype(np.float64),
                "distance_share": np.nanmean(minority_share(g, 1), axis=(1, 2)),
                "offset_share": np.nanmean(minority_share(g, (2, 3)), axis=1),
            }


def offset_follow_share(gripper, offsets_l, offsets_r) -> np.ndarray:
    """Per duplet, the share of successful starts with unequal offsets whose gripper follows the offsets' order.

    For symmetric duplets: does the robot whose orientation is larger (or
    smaller) always grip?  The better of the two rules counts (0.5: the
    offsets' order says nothing, 1: it sets the role).  ``gripper`` is
    (duplet, distance, offset_l, offset_r).
    """
    g = _valid(gripper)
    diff = np.subtract.outer(np.asarray(offsets_l, float), np.asarray(offsets_r, float))  # (offset_l, offset_r)
    larger_is_l = np.broadcast_to(diff > 0, g.shape)
    unequal = np.broadcast_to(diff != 0, g.shape) & (g >= 0)
    agree = unequal & ((g == roles.GRIPPER_L) == larger_is_l)
    n = unequal.sum(axis=(1, 2, 3))
    k = agree.sum(axis=(1, 2, 3))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, np.maximum(k, n - k) / np.maximum(n, 1), np.nan)


def noise_share(deterministic, noisy) -> np.ndarray:
    """Per leading index, the share of noisy trials whose gripper differs from the same start's without noise.

    ``deterministic`` (..., start), ``noisy`` (..., start, repeat); only pairs
    where both gripped count.  NaN where none did.
    """
    d = _valid(deterministic)[..., None]
    z = _valid(noisy)
    both = (d >= 0) & (z >= 0)
    n = both.sum(axis=(-2, -1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, (both & (d != z)).sum(axis=(-2, -1)) / np.maximum(n, 1), np.nan)


# ---------------------------------------------------------------- running a controller


def grid_axes(distance_steps: int, offset_steps: int):
    """(distances cm, offsets degree) of a role map: inclusive grids over the paper's ranges."""
    if int(distance_steps) < 2 or int(offset_steps) < 1:
        raise ValueError("a role map needs at least 2 distances and 1 offset")
    lo, hi = DISTANCE_RANGE
    offsets = (np.linspace(-OFFSET_LIMIT_DEG, OFFSET_LIMIT_DEG, int(offset_steps)) if int(offset_steps) > 1
               else np.zeros(1))
    return np.linspace(lo, hi, int(distance_steps)), offsets


def _grid_trials(duplets_rad, distances, offsets_deg, seed: int):
    """Every (duplet, distance, offset_l, offset_r) as one trial, duplet-major; keys from ``seed``."""
    from sbotlab.engine import evaluate

    m, nd, no = len(duplets_rad), len(distances), len(offsets_deg)
    off = np.radians(np.asarray(offsets_deg, np.float64))
    di, ki, li, ri = (a.ravel() for a in np.meshgrid(np.arange(m), np.arange(nd), np.arange(no), np.arange(no),
                                                     indexing="ij"))
    alpha = duplets_rad[di, 0] + off[li]
    beta = duplets_rad[di, 1] + off[ri]
    base = evaluate.make_trials(seed, np.stack([alpha, beta], axis=1), 1)
    return base._replace(distance=np.asarray(distances, np.float64)[ki], duplet=di), (m, nd, no, no)


def role_map(genotypes, duplets_rad, distances, offsets_deg, seed: int, max_collisions: int) -> np.ndarray:
    """The grippers (genotype, duplet, distance, offset_l, offset_r) of ``genotypes`` with every noise term off."""
    from sbotlab.engine import evaluate

    trials, shape = _grid_trials(duplets_rad, distances, offsets_deg, seed)
    raw = evaluate.run_trials(np.atleast_2d(genotypes), trials, noise_scale=0.0,
                              world_overrides={"max_collisions": int(max_collisions)})
    return np.asarray(raw["gripper"], np.int8).reshape((-1, *shape))


def noise_starts(duplets_rad, starts: int, seed: int):
    """``starts`` fixed starts per duplet: distance and both orientation offsets drawn uniformly, (m, starts) each."""
    rng = np.random.default_rng(seed)
    m = len(duplets_rad)
    lo, hi = DISTANCE_RANGE
    return (rng.uniform(lo, hi, (m, starts)), rng.uniform(-OFFSET_LIMIT_DEG, OFFSET_LIMIT_DEG, (m, starts)),
            rng.uniform(-OFFSET_LIMIT_DEG, OFFSET_LIMIT_DEG, (m, starts)))


def noise_test(genotypes, duplets_rad, starts: int, repeats: int, seed: int, max_collisions: int):
    """Grippers at fixed starts without noise (genotype, duplet, start) and with noise during the trial (..., repeat).

    The noisy trials keep the start fixed (no initial orientation noise) and
    draw the trial's sensor and motor noise from keys under ``seed``.
    """
    from sbotlab.engine import evaluate

    dist, off_l, off_r = noise_starts(duplets_rad, int(starts), seed)
    m = len(duplets_rad)
    alpha = duplets_rad[:, :1] + np.radians(off_l)
    beta = duplets_rad[:, 1:] + np.radians(off_r)
    pairs = np.stack([alpha.ravel(), beta.ravel()], axis=1)  # (m * starts, 2), start-major within a duplet
    world = {"max_collisions": int(max_collisions), "init_noise": 0.0}
    g = np.atleast_2d(genotypes)
    det = evaluate.make_trials(seed, pairs, 1)._replace(distance=dist.ravel())
    d = np.asarray(evaluate.run_trials(g, det, noise_scale=0.0, world_overrides=world)["gripper"], np.int8)
    noisy = evaluate.make_trials(seed, pairs, int(repeats), stream=(1,))
    noisy = noisy._replace(distance=dist.ravel()[noisy.duplet])
    z = np.asarray(evaluate.run_trials(g, noisy, noise_scale=1.0, world_overrides=world)["gripper"], np.int8)
    return d.reshape(len(g), m, starts), z.reshape(len(g), m, starts, int(repeats))
