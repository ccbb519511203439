"""The engine's one step-loop driver: a batch of trials advanced step by step.

Every simulator in the engine (the two-robot world in ``evaluate``, the robot-test protocol, the
N-robot world in ``swarm``) runs its trials through these three functions with a step function of
its own, ``advance``.  The batch axis trails every array and a state's ``done`` has the batch shape.

- :func:`until_done` steps until every trial has ended (early exit), optionally for at most a
  number of steps: what evaluation and evolution use, where no step after the end is read;
- :func:`recorded` steps a fixed number of times and stacks a frame per step: traces and animations;
- :func:`keep_finished` is how a step leaves an ended trial's results as they were.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp


def keep_finished(done, old, new, fields=None):
    """``new``, except that rows whose trial has ended (``done``) keep ``old``: in every leaf, or only in the
    named ``fields`` of a state (the rest of a finished trial may run on unseen, which is cheaper)."""
    if fields is None:
        return jax.tree.map(lambda o, n: jnp.where(done, o, n), old, new)
    return new._replace(**{k: jnp.where(done, getattr(old, k), getattr(new, k)) for k in fields})


def until_done(advance, state, max_steps=None):
    """Apply ``advance(state) -> state`` until every trial of the batch is done, or ``max_steps`` times.

    Returns (state, steps applied).  The batch stops together: a trial that ends early must be kept
    as it was by ``advance`` itself (:func:`keep_finished`).
    """
    def going(carry):
        s, i = carry
        running = ~jnp.all(s.done)
        return running if max_steps is None else (i < max_steps) & running

    return jax.lax.while_loop(going, lambda carry: (advance(carry[0]), carry[1] + 1), (state, jnp.int32(0)))


def recorded(advance, carry, length: int, first=None):
    """Apply ``advance(carry) -> (carry, frame)`` ``length`` times, no early exit.

    Returns (final carry, frames): each frame's leaves stacked steps first, with ``first`` (the
    frame of the start) before them where it is given.
    """
    final, frames = jax.lax.scan(lambda c, _: advance(c), carry, None, length=int(length))
    if first is not None:
        frames = jax.tree.map(lambda a, b: jnp.concatenate([a[None], b]), first, frames)
    return final, frames
