"""Fitness function of section 5 (eqs. 4-7), vectorised over NumPy arrays."""
from __future__ import annotations

import numpy as np

from sbotlab.data.paper import MAX_COLLISIONS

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
