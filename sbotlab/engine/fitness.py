"""Fitness function of section 5 (eqs. 4-7), vectorised over NumPy arrays, and its generalisation to N robots."""
from __future__ import annotations

import numpy as np

from sbotlab.data.paper import MAX_COLLISIONS
from sbotlab.engine import grip_graph

D_AGGREGATE_CM = 16.0
S_GRIP = 100.0
S_GS_WEIGHT = 29.0


def _check(name, values, lower=0.0):
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{name} holds NaN or inf")
    if np.any(values < lower):
        raise ValueError(f"{name} must be >= {lower:g}, got {np.min(values):g}")


def aggregation(d_rr):
    """A (eq. 5): 1 / (1 + atan((d_rr - 16) / 16)) if d_rr > 16 cm, else 1."""
    d = np.asarray(d_rr, dtype=np.float64)
    _check("d_rr", d)
    return np.where(d > D_AGGREGATE_CM, 1.0 / (1.0 + np.arctan((d - D_AGGREGATE_CM) / D_AGGREGATE_CM)), 1.0)


def collision(n_collisions):
    """C (eq. 6): 1 if n_c = 0, 0 if n_c > 20, 1 / (0.5 + sqrt(n_c)) otherwise."""
    n = np.asarray(n_collisions, dtype=np.float64)
    _check("n_collisions", n)
    middle = 1.0 / (0.5 + np.sqrt(np.maximum(n, 0.0)))
    return np.where(n == 0, 1.0, np.where(n > MAX_COLLISIONS, 0.0, middle))


def self_assembly(gripped, gs_steps, T):
    """S (eq. 7): 100 if any robot grips at the end, else 1 + 29 sum K(t) / T."""
    gripped = np.asarray(gripped, dtype=bool)
    T = np.asarray(T, dtype=np.float64)
    gs = np.asarray(gs_steps, dtype=np.float64)
    if not np.all(np.isfinite(T)) or np.any(T <= 0):
        raise ValueError("T (steps the trial ran) must be positive")
    _check("gs_steps", gs)
    if np.any(gs > T):
        raise ValueError("gs_steps (sum of K(t)) cannot exceed T, the steps the trial ran")
    return np.where(gripped, S_GRIP, 1.0 + S_GS_WEIGHT * gs / T)


def trial_fitness(d_rr, n_collisions, gripped, gs_steps, T):
    """F = A * C * S (eq. 4) for each trial."""
    return aggregation(d_rr) * collision(n_collisions) * self_assembly(gripped, gs_steps, T)


# ---------------------------------------------------------------- N robots
#
# Section 5 defines F for two robots.  For N robots each factor is generalised
# so that N = 2 gives eqs. 4-7 exactly (tests/test_fitness.py) and one single
# structure of all N robots is the only way to S = 100:
#   A: d_rr becomes the mean edge length of the minimum spanning tree over the
#      robots' centres (one edge, d_rr, for two robots): the robots must
#      gather into one group, not into separate pairs;
#   C: n_c becomes the collisions per spanning pair, n_c / (N - 1), with
#      eq. 6's limit of 20 on that share;
#   S: 100 when the largest structure holds all N robots; otherwise eq. 7's
#      1 + 29 sum K(t) / T, K(t) = 1 when any robot's GS is on, plus
#      70 (largest - 1) / (N - 1) for a partial structure, which stays below
#      100 (a pair of two robots is already the whole structure for N = 2).
S_PARTIAL_WEIGHT = S_GRIP - 1.0 - S_GS_WEIGHT  # 70: the most a partial structure can add to eq. 7's GS term


def spanning_distance(pos):
    """Mean edge length (cm) of the minimum spanning tree over the robots' centres (..., N, 2), N >= 2.

    For two robots it is their distance d_rr.
    """
    p = np.asarray(pos, dtype=np.float64)
    if p.ndim < 2 or p.shape[-1] != 2 or p.shape[-2] < 2:
        raise ValueError(f"robot centres are an (..., N, 2) array with N >= 2, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("pos holds NaN or inf")
    flat = p.reshape(-1, *p.shape[-2:])
    out = np.empty(len(flat))
    for t, xy in enumerate(flat):  # Prim's algorithm; N is small
        d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
        inside = np.zeros(len(xy), bool)
        inside[0] = True
        reach = d[0].copy()
        total = 0.0
        for _ in range(len(xy) - 1):
            j = int(np.argmin(np.where(inside, np.inf, reach)))
            total += reach[j]
            inside[j] = True
            reach = np.minimum(reach, d[j])
        out[t] = total / (len(xy) - 1)
    return out.reshape(p.shape[:-2])


def swarm_collision(n_collisions, n_robots: int):
    """C for N robots: eq. 6 of the collisions per spanning pair, n_c / (N - 1)."""
    n_robots = _robots(n_robots)
    n = np.asarray(n_collisions, dtype=np.float64)
    _check("n_collisions", n)
    return collision(n / (n_robots - 1))


def swarm_self_assembly(largest, n_robots: int, gs_steps, T):
    """S for N robots: 100 with one structure of all N, else 1 + 29 sum K(t) / T + 70 (largest - 1) / (N - 1)."""
    n_robots = _robots(n_robots)
    largest = np.asarray(largest, dtype=np.float64)
    if np.any(largest < 1) or np.any(largest > n_robots) or np.any(largest != np.round(largest)):
        raise ValueError(f"the largest structure holds a whole number of robots from 1 to {n_robots}")
    partial = S_PARTIAL_WEIGHT * (largest - 1.0) / (n_robots - 1)
    return np.where(largest == n_robots, S_GRIP, self_assembly(False, gs_steps, T) + partial)


def swarm_trial_fitness(pos, n_collisions, grips, gs_steps, T):
    """F = A * C * S for N robots, from the final centres (..., N, 2) and grip graph (..., N, N) of each trial."""
    g = grip_graph.check(grips)
    n_robots = g.shape[-1]
    if np.shape(pos)[-2] != n_robots:
        raise ValueError(f"{np.shape(pos)[-2]} robot centres for a grip graph of {n_robots} robots")
    return (aggregation(spanning_distance(pos)) * swarm_collision(n_collisions, n_robots)
            * swarm_self_assembly(grip_graph.largest_structure(g), n_robots, gs_steps, T))


def _robots(n_robots) -> int:
    if int(n_robots) != n_robots or n_robots < 2:
        raise ValueError(f"the N-robot fitness needs N >= 2 robots, got {n_robots}")
    return int(n_robots)
