"""Behaviour: the phases of a trial detected from the robots' movements alone.

Layer: lower (behaviour).  The phase analysis, the post-evaluation's
snapshots, the robot tests and the sensitivity study import it; it imports no
stage.

Behavioural signals (per trial, step t and robot)
-------------------------------------------------
turning rate
    omega(t) = wrap(heading(t) - heading(t-1)) / dt, degree/s (omega(0) = 0).
bearing
    the direction of the partner's centre in the robot's own frame, degree in
    (-180, 180]; 0 = straight ahead.
distance
    centre-to-centre distance d(t), cm.

Phase rule (``PhaseRule`` holds the thresholds)
-----------------------------------------------
oscillating
    a robot oscillates at step t when its turning rate changes sign at least
    ``min_sign_changes`` times within the centred window of ``window`` steps,
    counting only changes between excursions beyond +-``amplitude`` degree/s
    (the default 10 degree/s lies above the largest turning rate the motor
    noise alone can cause, 8.3 degree/s).
gripping phase
    in a successful trial, the last stretch before the grip in which the
    s-bot-gripper heads straight at the other robot: |bearing| <
    ``straight_bearing`` and |omega| < ``amplitude`` at every step, allowing
    gaps of up to ``gap`` steps.  It starts at step t_gp and ends at the grip.
role-allocation (RA) phase
    from the first step t_ra before t_gp (before the end of a failed trial)
    at which the robots are near each other (d < ``near_distance``) and at
    least one of them oscillates, up to t_gp.  If fewer than
    ``min_ra_steps`` such steps exist the trial *skips* the RA phase.
starting phase
    from step 0 to t_ra (to t_gp when the RA phase is skipped).
grip
    the step at which the grip closes (end_step of a successful trial).

Step labels (``TrialPhases.labels``): 0 starting, 1 RA, 2 gripping, 3 grip,
-1 outside the trial (after its end, or the final step of a failed trial).
Failed trials have no gripping phase.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

PHASES = ("starting", "RA", "gripping")
LABELS = {0: "starting", 1: "RA", 2: "gripping", 3: "grip", -1: "outside"}


class PhaseRule(NamedTuple):
    """Thresholds of the phase-detection rule (see the module docstring)."""

    amplitude: float = 10.0  # degree/s: turning excursions that count for sign changes
    window: int = 25  # steps (5 s) of the centred oscillation window
    min_sign_changes: int = 2
    near_distance: float = 35.0  # cm
    straight_bearing: float = 15.0  # degree
    gap: int = 2  # steps of tolerance in the straight approach
    min_ra_steps: int = 5
    min_spectrum_steps: int = 16  # RA steps needed for a spectrum (3.2 s)


# ---------------------------------------------------------------- behavioural signals


def wrap_degrees(a):
    """Angles wrapped to [-180, 180)."""
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def turning_rate(heading, dt):
    """omega(t) = wrap(heading(t) - heading(t-1)) / dt along the last axis (step); omega(0) = 0."""
    h = np.asarray(heading, dtype=np.float64)
    d = wrap_degrees(np.diff(h, axis=-1)) / float(dt)
    return np.concatenate([np.zeros(h.shape[:-1] + (1,)), d], axis=-1)


def bearing_and_distance(pos, heading):
    """Bearing of the partner in each robot's frame (degree) and the distance (cm).

    pos (..., robot=2, xy=2), heading (..., robot=2) degree -> bearing (..., 2), distance (...).
    """
    pos = np.asarray(pos, dtype=np.float64)
    rel = pos[..., ::-1, :] - pos
    angle = np.degrees(np.arctan2(rel[..., 1], rel[..., 0]))
    bearing = wrap_degrees(angle - np.asarray(heading, dtype=np.float64))
    distance = np.linalg.norm(pos[..., 1, :] - pos[..., 0, :], axis=-1)
    return bearing, distance


def sign_change_events(omega, amplitude):
    """Boolean array: True at steps where omega crosses to the opposite excursion (beyond +-amplitude)."""
    w = np.asarray(omega, dtype=np.float64)
    s = np.where(w > amplitude, 1, np.where(w < -amplitude, -1, 0))
    T = s.shape[-1]
    idx = np.where(s != 0, np.arange(T), 0)
    idx = np.maximum.accumulate(idx, axis=-1)
    filled = np.take_along_axis(s, idx, axis=-1)  # last non-zero sign up to t (0 before the first)
    prev = np.concatenate([np.zeros(s.shape[:-1] + (1,), s.dtype), filled[..., :-1]], axis=-1)
    return (s != 0) & (prev != 0) & (s != prev)


def window_count(events, window):
    """Number of True entries in the centred window of ``window`` steps around each step (last axis)."""
    e = np.asarray(events, dtype=np.int64)
    T = e.shape[-1]
    half = int(window) // 2
    c = np.concatenate([np.zeros(e.shape[:-1] + (1,), np.int64), np.cumsum(e, axis=-1)], axis=-1)
    hi = np.minimum(np.arange(T) + half + 1, T)
    lo = np.maximum(np.arange(T) - half, 0)
    return c[..., hi] - c[..., lo]


def oscillating(omega, rule: PhaseRule = PhaseRule()):
    """True where the turning rate oscillates (see the module docstring)."""
    return window_count(sign_change_events(omega, rule.amplitude), rule.window) >= rule.min_sign_changes


def _straight_run_start(straight, end, gap):
    """First step of the last run of ``straight`` steps ending at ``end`` (gaps <= ``gap`` allowed)."""
    start = end + 1
    missed = 0
    for t in range(end, 0, -1):
        if straight[t]:
            start = t
            missed = 0
        else:
            missed += 1
            if missed > gap:
                break
    return min(start, end)


class TrialPhases(NamedTuple):
    t_ra: int  # first RA step, -1 if skipped
    t_gp: int  # first gripping-phase step, -1 for a failed trial
    end: int  # last step of the trial (grip step if successful)
    ra_skipped: bool
    labels: np.ndarray  # (steps,) int8


def detect_trial(omega, bearing, distance, end_step, gripper, rule: PhaseRule = PhaseRule()) -> TrialPhases:
    """Phases of one trial from its behaviour.

    omega, bearing: (robot=2, steps); distance: (steps,); end_step: last step
    of the trial; gripper: 0/1 for the gripping robot, -1 for a failure.
    """
    omega = np.asarray(omega, dtype=np.float64)
    bearing = np.asarray(bearing, dtype=np.float64)
    distance = np.asarray(distance, dtype=np.float64)
    n_steps = omega.shape[-1]
    end = int(min(int(end_step), n_steps - 1))
    osc = oscillating(omega, rule)  # (2, steps)
    success = int(gripper) >= 0
    if success:
        g = int(gripper)
        straight = (np.abs(bearing[g]) < rule.straight_bearing) & (np.abs(omega[g]) < rule.amplitude)
        t_gp = _straight_run_start(straight, end, rule.gap)
        limit = t_gp
    else:
        t_gp = -1
        limit = end
    candidates = (distance[:limit] < rule.near_distance) & np.any(osc[:, :limit], axis=0)
    ra_skipped = int(candidates.sum()) < rule.min_ra_steps
    t_ra = -1 if ra_skipped else int(np.argmax(candidates))
    labels = np.full(n_steps, -1, np.int8)
    first_after_start = limit if ra_skipped else t_ra
    labels[:first_after_start] = 0
    if not ra_skipped:
        labels[t_ra:limit] = 1
    if success:
        labels[t_gp:end] = 2
        labels[end] = 3
    return TrialPhases(t_ra, t_gp, end, bool(ra_skipped), labels)


def trace_signals(heading, pos, dt):
    """(omega, bearing, distance) of recorded trials: heading (trial, step, robot) degree, pos (trial, step, robot, xy) cm.

    omega and bearing are (trial, step, robot), distance (trial, step).
    """
    heading = np.asarray(heading, dtype=np.float64)
    omega = np.moveaxis(turning_rate(np.moveaxis(heading, 1, -1), dt), -1, 1)
    bearing, distance = bearing_and_distance(np.asarray(pos, dtype=np.float64), heading)
    return omega, bearing, distance


def detected_phases(pos, heading, end_step, gripper, dt: float = 0.2) -> TrialPhases:
    """The behavioural phases of one recorded trial: pos (step, robot=2, xy=2) cm, heading (step, robot=2) degree."""
    heading = np.asarray(heading, dtype=np.float64)
    omega = turning_rate(heading.T, dt)  # robot, step
    bearing, distance = bearing_and_distance(np.asarray(pos, dtype=np.float64), heading)
    return detect_trial(omega, bearing.T, distance, int(end_step), int(gripper))
