"""Orientation duplets (alpha, beta) of eqs. 2-3."""
from __future__ import annotations

from itertools import combinations_with_replacement
from math import comb

import numpy as np


def theta(n: int) -> np.ndarray:
    """Theta_n = {2 pi i / n | i = 0..n-1} in radians (eq. 2)."""
    if int(n) != n or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    return 2.0 * np.pi * np.arange(int(n)) / int(n)


def n_duplets(n: int, k: int = 2) -> int:
    """(n + k - 1)! / (k! (n - 1)!)  (eq. 3)."""
    return comb(n + k - 1, k)


def duplets(n: int) -> np.ndarray:
    """All combinations with repetition of Theta_n, shape (m, 2), radians.

    (alpha, beta) == (beta, alpha), so only alpha <= beta is listed.
    """
    return combinations(n, 2)


def combinations(n: int, k: int) -> np.ndarray:
    """All combinations with repetition of Theta_n for k robots, shape (n_duplets(n, k), k), radians, each
    in non-decreasing order: eq. 3's set for k robots (k = 2: the duplets)."""
    if int(k) != k or k < 1:
        raise ValueError(f"k must be a positive integer, got {k!r}")
    angles = theta(n)
    return np.array([angles[list(c)] for c in combinations_with_replacement(range(int(n)), int(k))], dtype=np.float64)


def is_symmetric(duplet_array) -> np.ndarray:
    """True where alpha == beta (both robots share the same initial perception)."""
    d = validate_duplets(duplet_array)
    return np.isclose(d[:, 0], d[:, 1], rtol=0.0, atol=1e-12)


def validate_duplets(duplet_array) -> np.ndarray:
    """Return an (m, 2) float array of finite angles; ValueError naming the problem otherwise."""
    d = np.asarray(duplet_array, dtype=np.float64)
    if d.ndim == 1 and d.shape == (2,):
        d = d[None, :]
    if d.ndim != 2 or d.shape[1] != 2:
        raise ValueError(f"duplets must have shape (m, 2) as (alpha, beta) pairs, got shape {d.shape}")
    if not np.all(np.isfinite(d)):
        raise ValueError("duplets hold a non-finite angle (NaN or inf)")
    return d
