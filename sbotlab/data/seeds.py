"""The one definition of a valid seed: an integer in [0, 2**32), what ``jax.random.PRNGKey`` and the trial
streams take."""
from __future__ import annotations

SEED_BOUND = 2**32


def is_seed(value) -> bool:
    """True for an integer (not a bool) in [0, SEED_BOUND)."""
    try:
        return not isinstance(value, bool) and int(value) == value and 0 <= int(value) < SEED_BOUND
    except (TypeError, ValueError, OverflowError):  # a string, NaN, inf
        return False
