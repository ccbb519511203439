"""The grip graph of N robots (NumPy, no JAX): who grips whom, and the structures it makes.

``grips[i, j]`` is True when robot i grips robot j.  Each robot has one
gripper, so a row holds at most one True; a robot may be gripped by several.
The *structures* are the connected components of the grips taken undirected:
a robot that neither grips nor is gripped is a structure of its own.  The
N-robot scalability stage names the structures' shapes from this graph, and
the N-robot fitness rewards its largest structure.
"""
from __future__ import annotations

import numpy as np


def check(grips) -> np.ndarray:
    """The grip graph (..., N, N) as a bool array, refused with a message when no robots could make it."""
    g = np.asarray(grips, bool)
    if g.ndim < 2 or g.shape[-1] != g.shape[-2]:
        raise ValueError(f"a grip graph is a square (..., N, N) array of 'robot i grips robot j', got shape {g.shape}")
    if np.any(np.diagonal(g, axis1=-2, axis2=-1)):
        raise ValueError("a robot cannot grip itself: the grip graph's diagonal must be False")
    if np.any(g.sum(axis=-1) > 1):
        raise ValueError("a robot has one gripper: each row of the grip graph holds at most one True")
    return g


def structures(grips) -> np.ndarray:
    """Structure label of each robot of one trial's grip graph (N, N): the lowest robot index in its structure."""
    g = check(grips)
    if g.ndim != 2:
        raise ValueError(f"structures() takes one trial's (N, N) grip graph, got shape {g.shape}")
    label = np.arange(len(g))
    linked = g | g.T
    changed = True
    while changed:  # propagate the smallest label along grips (N is small)
        changed = False
        for i, j in zip(*np.nonzero(linked)):
            low = min(label[i], label[j])
            if label[i] != low or label[j] != low:
                label[i] = label[j] = low
                changed = True
    return label


def largest_structure(grips) -> np.ndarray:
    """Robots in the largest structure of each trial's grip graph (..., N, N): 1 with no grip, N with one structure."""
    g = check(grips)
    flat = g.reshape(-1, *g.shape[-2:])
    n = g.shape[-1]
    sizes = [np.bincount(structures(one), minlength=n).max() for one in flat]
    return np.asarray(sizes, np.int32).reshape(g.shape[:-2])


def one_structure(grips) -> np.ndarray:
    """Whether each trial's grip graph (..., N, N) joins all N robots into one structure (vectorised)."""
    g = check(grips)
    linked = g | np.swapaxes(g, -1, -2)
    reached = np.zeros(g.shape[:-1], bool)
    reached[..., 0] = True  # from robot 0 along grips, either way, N - 1 times
    for _ in range(g.shape[-1] - 1):
        reached = reached | np.any(linked & reached[..., :, None], axis=-2)
    return reached.all(axis=-1)
