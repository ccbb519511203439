"""The engine's step-loop driver (sbotlab/engine/loop.py) on a toy state: early exit, the step cap,
finished rows kept, frames recorded."""
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from sbotlab.engine import loop


class Toy(NamedTuple):
    x: jnp.ndarray  # counts steps while running
    y: jnp.ndarray  # runs on after the end unless kept
    done: jnp.ndarray


ENDS = jnp.array([2, 5, 3])  # the step at which each row's trial ends


def advance(s, fields=("x", "done")):
    new = Toy(x=s.x + 1, y=s.y + 1, done=s.x + 1 >= ENDS)
    return loop.keep_finished(s.done, s, new, fields)


START = Toy(x=jnp.zeros(3, jnp.int32), y=jnp.zeros(3, jnp.int32), done=jnp.zeros(3, bool))


def test_until_done_stops_with_the_last_trial_and_keeps_finished_rows():
    final, steps = loop.until_done(advance, START)
    assert int(steps) == 5
    assert final.x.tolist() == [2, 5, 3]  # kept once ended
    assert final.y.tolist() == [5, 5, 5]  # not in the kept fields: ran on
    assert final.done.all()


def test_until_done_at_most_max_steps():
    final, steps = loop.until_done(advance, START, max_steps=3)
    assert int(steps) == 3
    assert final.x.tolist() == [2, 3, 3]
    assert final.done.tolist() == [True, False, True]


def test_keep_finished_without_fields_keeps_every_leaf():
    final, _ = loop.until_done(lambda s: advance(s, fields=None), START)
    assert final.y.tolist() == [2, 5, 3]


def test_recorded_runs_the_fixed_length_and_stacks_frames_after_the_first():
    def step(s):
        s = advance(s)
        return s, s.x

    final, frames = loop.recorded(step, START, 6, first=START.x)
    assert frames.shape == (7, 3)
    np.testing.assert_array_equal(np.asarray(frames[:, 1]), [0, 1, 2, 3, 4, 5, 5])
    assert final.x.tolist() == [2, 5, 3]
