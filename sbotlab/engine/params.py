"""The engine's parameters as plain Python, importable without JAX.

``WorldParams`` (the world's constants and noise levels) and ``ProtocolRule`` (the robot-test trial
rule, with the codes of its outcomes) are what configs, figures and chapters read; the simulator
(``world``, ``protocol``) imports them from here, so reading a parameter never loads JAX (about 1.5 s
of CPU per process).
"""
from __future__ import annotations

from math import comb
from typing import NamedTuple

import numpy as np

from sbotlab.data import paper

DEG = np.pi / 180.0


class WorldParams(NamedTuple):
    """Physical constants and noise levels.  Paper values where the paper gives one."""

    radius: float = 5.8  # turret radius, cm (diameter 11.6 cm)
    wheel_base: float = 8.8  # distance between the treels, cm (not in the paper)
    max_speed: float = 3.2  # cm/s
    dt: float = 0.2  # s
    camera_range: float = 50.0  # cm
    gs_range: float = 2.0  # cm between the two turrets' surfaces
    gs_half_angle: float = 15.0 * DEG
    socket_gap: float = 1.0  # cm; larger than one step's travel (0.64 cm)
    impact_max: float = 10.0 * DEG  # accepted impact angle, section 3
    gripper_half_width: float = 15.0 * DEG
    claw_length: float = 2.0  # cm the claws reach out when fully closed
    claw_base_angle: float = 15.0 * DEG
    gripper_rate: float = 0.2  # aperture change per step: 1 s from open to closed
    dist_noise: float = 1.25  # cm, uniform +-
    angle_noise: float = 1.5 * DEG  # uniform +-
    motor_noise: float = 0.1  # uniform +- on Z(o1), Z(o2)
    init_noise: float = 5.0 * DEG  # uniform +- on each initial orientation
    noise_scale: float = 1.0  # multiplies all four noise terms
    max_steps: int = paper.MAX_STEPS
    max_collisions: int = paper.MAX_COLLISIONS
    # Modelling switches the paper leaves open (book/reconstruction.md); the
    # defaults are the reconstruction's baseline.
    motor_noise_relative: bool = False  # False: Z + U[+-m]; True: Z * (1 + U[+-m])
    motor_levels: int = 0  # 0: continuous Z(o1), Z(o2); n > 0: rounded to n equal steps of [0, 1]
    camera_levels: int = 0  # 0: continuous camera readings; n > 0: rounded to n equal steps of [0, 1]
    # Perception profiles of the robot-test protocol (sbotlab/engine/protocol.py); the
    # defaults are the nominal sensors and leave every result bit unchanged.
    camera_distance_gain: float = 1.0  # the blob distance d - R is read as gain (d - R) + bias
    camera_distance_bias: float = 0.0  # cm
    gs_miss_rate: float = 0.0  # chance per step and robot that GS misses a turret between the claws



OUTCOMES = ("success", "failure", "unresolved")  # outcome codes 0, 1, 2
ATTEMPT_KINDS = ("none", "I1", "I2", "success")  # attempt_kind codes 0..3
NO_COLLISION_LIMIT = 2**30  # a collision count no trial reaches


class ProtocolRule(NamedTuple):
    """The robot-test trial rule (module docstring); ``max_attempts`` attempts are classed per trial."""

    time_cap: int = 3000  # steps: 10 min
    collision_limit: int = 0  # 0: no limit
    lost_steps: int = 300  # consecutive steps out of camera range that fail the trial (60 s); 0: never
    attempt_gap: float = 2.0  # cm between the turrets that engages the robots
    release_gap: float = 5.0  # cm between the turrets that ends an engagement
    max_attempts: int = 8
    # 0: a penalised collision only reverts the step (section 3, as in evolution).  > 0: the robots are
    # then also moved apart along their centre line to this gap, cm ("re-positioned at a given
    # distance to each other", section 6.1's account of the simulator).
    reposition_gap: float = 0.0


def check_rule(rule: ProtocolRule) -> ProtocolRule:
    """``rule`` itself, or a ValueError naming the bad field."""
    for name in ("time_cap", "max_attempts"):
        v = getattr(rule, name)
        if int(v) != v or v < 1:
            raise ValueError(f"ProtocolRule.{name} must be a positive integer, got {v!r}")
    for name in ("collision_limit", "lost_steps"):
        v = getattr(rule, name)
        if int(v) != v or v < 0:
            raise ValueError(f"ProtocolRule.{name} must be an integer >= 0 (0: no limit), got {v!r}")
    if not (np.isfinite(rule.attempt_gap) and np.isfinite(rule.release_gap) and 0 <= rule.attempt_gap < rule.release_gap):
        raise ValueError(f"ProtocolRule needs 0 <= attempt_gap < release_gap, got {rule.attempt_gap!r}, {rule.release_gap!r}")
    if not (np.isfinite(rule.reposition_gap) and rule.reposition_gap >= 0):
        raise ValueError(f"ProtocolRule.reposition_gap must be a number of cm >= 0, got {rule.reposition_gap!r}")
    return rule


# ---------------------------------------------------------------- the N-robot evolution's trials (sbotlab.engine.swarm)
# Here, without JAX, so that the estimator and the workflow count an N-robot run's work from the same formulas.

EVOLUTION_TRIALS = 40  # section 5's trials per genotype: the least an N-robot evolution's trial set holds


def count(name: str, value, least: int) -> int:
    """``value`` as an int, refused (ValueError naming ``name``) unless it is an integer >= ``least``."""
    if isinstance(value, bool) or int(value) != value or value < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def evolution_trials(n_robots: int, theta_n: int = 4) -> tuple[int, int]:
    """(orientation combinations, repeats) of an N-robot evolution's trial set: every combination with repetition
    of Theta_n for N robots (eq. 3), each repeated until the set holds at least EVOLUTION_TRIALS trials
    (two robots, Theta_4: the paper's 10 duplets x 4)."""
    n = count("n_robots", n_robots, 2)
    combos = comb(int(theta_n) + n - 1, n)  # eq. 3 for N robots
    return combos, -(-EVOLUTION_TRIALS // combos)


def evolution_limits(n_robots: int) -> tuple[int, int]:
    """(max_steps, max_collisions) of an N-robot evolution trial: section 5's 250 steps and 20 collisions per
    spanning pair, times N - 1 (the grips one structure of N robots needs)."""
    pairs = count("n_robots", n_robots, 2) - 1
    return paper.MAX_STEPS * pairs, paper.MAX_COLLISIONS * pairs
