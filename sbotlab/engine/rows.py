"""Row counts of the engine's batched calls, without JAX: the workflow and the estimator count a job's
work with them while parsing, and the engine pads its batches with them.

Batches are padded to a multiple of ``PAD_MULTIPLE`` rows: XLA's CPU code takes other paths for small
or ragged batches, and padding makes every row bitwise equal to the same row in any other batch.
Where a compiled call's size follows the number of trials (a trajectory call, the trials' keys), it
is padded further, to a power of two (``call_rows``): each distinct size is a compilation of
seconds, and a job computes padding in its last call only.
"""
from __future__ import annotations

PAD_MULTIPLE = 64
MAX_CHUNK = 4096  # rows per compiled batch of evaluation; a multiple of PAD_MULTIPLE
TRAJECTORY_ROWS_PER_CALL = 512  # trials per compiled call of the robot-test protocol and the N-robot world


def padded_rows(n: int) -> int:
    """``n`` rounded up to a multiple of PAD_MULTIPLE: the rows a call of ``n`` trials computes."""
    return -(-int(n) // PAD_MULTIPLE) * PAD_MULTIPLE


def call_rows(n: int) -> int:
    """The rows a call of ``n`` rows is compiled for where its size follows the trials asked for: the
    next power of two, at least PAD_MULTIPLE (so also a multiple of it)."""
    return max(PAD_MULTIPLE, 1 << (int(n) - 1).bit_length())


def computed_rows(n: int, rows_per_call: int = TRAJECTORY_ROWS_PER_CALL) -> int:
    """Rows computed for ``n`` trials run in calls of ``rows_per_call``, the last one padded (``call_rows``)."""
    full, rest = divmod(int(n), int(rows_per_call))
    return full * int(rows_per_call) + (call_rows(rest) if rest else 0)
