"""Helpers that steer XLA's CPU code generation without changing any result."""
from __future__ import annotations

import jax
import jax.numpy as jnp


def materialise(values):
    """``values`` (a pytree with at least one floating-point leaf), unchanged, computed once into memory.

    XLA's CPU fusion duplicates a producer into every consumer that
    broadcasts it: fused into the camera's (robot, sector) one-hot, each
    robot's bearing-to-sector chain (sin included) would run once per sector;
    fused into the network, each input once per hidden neuron.
    ``optimization_barrier`` does not prevent that here; the operands of a
    conditional are always materialised.  The predicate holds for every value
    (x == x fails only for NaN, x != x holds only for NaN), so the identity
    branch always runs, but XLA cannot fold it away.  On other platforms
    (a GPU) the values pass unchanged: a conditional there reads its
    predicate back to the host.
    """
    return jax.lax.platform_dependent(values, cpu=_through_conditional, default=lambda v: v)


def _through_conditional(values):
    leaf = next(x for x in jax.tree.leaves(values) if jnp.issubdtype(jnp.asarray(x).dtype, jnp.floating))
    first = jnp.ravel(leaf)[0]
    always = (first == first) | (first != first)
    return jax.lax.cond(always, lambda v: v, lambda v: jax.tree.map(jnp.zeros_like, v), values)
