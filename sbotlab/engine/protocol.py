"""The real-robot test protocol of section 6.1 (Table 1), as a trial rule of the engine.

On the real s-bots the paper changed the trial's end: "no limit on the
maximum duration of a trial, and no limit on the number of collisions".  The
robots interact until connected; a trial fails when they spend more than
1 minute out of each other's camera range.  Each success is counted by the
grip attempt at which it happened, and each failed attempt is classed I1
(maladroit manoeuvres), I2 (both robots act as gripper and collide gripper
to gripper) or I3 (the structure lifts at the connection: 3D, not modelled).

``ProtocolRule`` is that trial rule for the simulator:

* no collision limit (``collision_limit`` 0): the collision manager keeps
  resolving collisions as during evolution;
* a time cap (``time_cap`` steps); a trial that reaches it is *unresolved*;
* failure once the partner has been out of camera range (centre distance
  minus one turret radius beyond ``camera_range``, the camera's own rule,
  without noise) for ``lost_steps`` consecutive steps (300 = 60 s);
* success at a grip.

Grip attempts are read from the simulation's own events.  The robots are
*engaged* from the first step their turrets are within ``attempt_gap`` cm
of each other (the optical barrier's range: no grasp can happen farther
out) until they are more than ``release_gap`` cm apart again.  An
engagement is an *attempt* once it holds a grasping event: a penalised
collision, an accepted socket contact, a gripper that closes while its GS
is on, or a grip.  An attempt ends in success at a grip; it fails when the
robots separate (or the trial ends) without one.  A failed attempt is **I2**
when it held a penalised collision with each robot's gripper facing the
other (the partner's bearing within ``gripper_half_width`` for both robots),
and **I1** otherwise.  Several collisions while the robots stay engaged are
one attempt, as an observer of the real robots would count them.

``run(genotype, trials, rule, world_overrides)`` runs every trial through
the same batched, jitted path as the other stages (per-trial keys, batches
padded to a multiple of ``rows.PAD_MULTIPLE``), so each trial's result
is independent of the batch it ran in.  Besides each trial's outcome it
returns, per attempt, its kind and its first and last step, and per step
each robot's heading and the centre distance, from which
``sbotlab.stages.robot_tests`` finds the RA-phases between attempts.
"""
from __future__ import annotations

from functools import partial
from typing import NamedTuple

import numpy as np

from sbotlab.engine import _jaxsetup  # noqa: F401
import jax
import jax.numpy as jnp

from sbotlab.engine import ctrnn, evaluate, loop, sensors, world
from sbotlab.engine.params import ATTEMPT_KINDS, NO_COLLISION_LIMIT, OUTCOMES, ProtocolRule, check_rule  # noqa: F401
from sbotlab.engine.rows import TRAJECTORY_ROWS_PER_CALL as ROWS_PER_CALL
from sbotlab.engine.rows import call_rows


def reposition(state: world.State, collided, radius, gap) -> world.State:
    """Where ``collided``, both robots moved apart along their centre line, symmetrically, to ``gap`` cm between the turrets."""
    mid = 0.5 * (state.pos[0] + state.pos[1])
    rel = state.pos[1] - state.pos[0]
    u = rel / jnp.maximum(jnp.sqrt(rel[0] * rel[0] + rel[1] * rel[1]), 1e-6)
    half = radius + 0.5 * gap
    apart = jnp.stack([mid - half * u, mid + half * u])
    return state._replace(pos=jnp.where(collided, apart, state.pos))


class Monitor(NamedTuple):
    """What the protocol tracks beside the world's state; arrays have the batch shape (attempt axis first)."""

    lost: jnp.ndarray  # consecutive steps out of camera range
    out_of_range: jnp.ndarray  # steps out of camera range in all
    engaged: jnp.ndarray  # bool: the turrets are engaged (attempt_gap .. release_gap)
    engaged_since: jnp.ndarray  # step the current engagement began
    attempting: jnp.ndarray  # bool: the current engagement is an attempt
    gripper_to_gripper: jnp.ndarray  # bool: the current attempt held a gripper-to-gripper collision
    attempts: jnp.ndarray  # attempts so far
    kind: jnp.ndarray  # (max_attempts, *B) int8, ATTEMPT_KINDS codes
    start: jnp.ndarray  # (max_attempts, *B) first step of each attempt's engagement, -1 if none
    end: jnp.ndarray  # (max_attempts, *B) last step of each attempt, -1 if none
    failed: jnp.ndarray  # bool: out of range for lost_steps steps
    done: jnp.ndarray  # bool: the trial has ended (grip, failure, time cap or collision limit)


def start_monitor(batch, max_attempts: int) -> Monitor:
    zero = jnp.zeros(batch, jnp.int32)
    no = jnp.zeros(batch, bool)
    slots = (int(max_attempts),) + tuple(batch)
    return Monitor(lost=zero, out_of_range=zero, engaged=no, engaged_since=zero, attempting=no,
                   gripper_to_gripper=no, attempts=zero, kind=jnp.zeros(slots, jnp.int8),
                   start=jnp.full(slots, -1, jnp.int32), end=jnp.full(slots, -1, jnp.int32), failed=no, done=no)


def observe(rule: ProtocolRule, w: world.WorldParams, m: Monitor, before: world.State, after: world.State,
            info: world.StepInfo) -> Monitor:
    """The monitor after one world step from ``before`` to ``after`` (pure; the rule's thresholds as given)."""
    t = after.t
    forward, left, distance, bearing = sensors.relative(after.pos, after.head)
    gap = distance[0] - 2.0 * w.radius
    out = distance[0] - w.radius > w.camera_range
    lost = jnp.where(out, m.lost + 1, 0)
    failed = (rule.lost_steps > 0) & (lost >= rule.lost_steps)

    gs_on = info.inputs[:, ctrnn.N_INPUTS - 1] > 0.5
    closed_on_gs = jnp.any(gs_on & (before.aperture > 0.0) & (after.aperture <= 0.0), axis=0)
    grip = after.gripper >= 0
    event = info.collision | info.contact | closed_on_gs | grip
    facing = jnp.all(jnp.abs(bearing) <= w.gripper_half_width, axis=0)

    engaging = ~m.engaged & ((gap <= rule.attempt_gap) | event)
    engaged = m.engaged | engaging
    since = jnp.where(engaging, t, m.engaged_since)
    new_attempt = engaged & event & ~m.attempting
    attempts = m.attempts + new_attempt.astype(jnp.int32)
    attempting = m.attempting | new_attempt
    g2g = (m.gripper_to_gripper & ~new_attempt) | (attempting & info.collision & facing)
    slot = jnp.arange(int(rule.max_attempts)).reshape((-1,) + (1,) * t.ndim) == attempts - 1
    start = jnp.where(slot & new_attempt, since, m.start)

    # The attempt ends at a grip, when the robots separate, or when the trial ends.
    ends_trial = grip | failed | (after.n_collisions >= w.max_collisions) | (t >= w.max_steps)
    separated = engaged & (gap > rule.release_gap) & ~grip
    closing = attempting & (grip | separated | ends_trial)
    failed_kind = jnp.where(g2g, ATTEMPT_KINDS.index("I2"), ATTEMPT_KINDS.index("I1"))
    kind_now = jnp.where(grip, ATTEMPT_KINDS.index("success"), failed_kind).astype(jnp.int8)
    kind = jnp.where(slot & closing, kind_now, m.kind)
    end = jnp.where(slot & closing, t, m.end)
    released = separated | closing
    return Monitor(
        lost=lost,
        out_of_range=m.out_of_range + out.astype(jnp.int32),
        engaged=engaged & ~separated,
        engaged_since=since,
        attempting=attempting & ~released,
        gripper_to_gripper=g2g & ~released,
        attempts=attempts,
        kind=kind,
        start=start,
        end=end,
        failed=failed,
        done=ends_trial,
    )


def protocol_world(rule: ProtocolRule, world_overrides=None, noise_scale: float = 1.0) -> world.WorldParams:
    """The WorldParams a protocol trial runs under: the rule's time cap and collision limit over the overrides."""
    overrides = dict(world_overrides or {})
    clash = sorted({"max_steps", "max_collisions"} & set(overrides))
    if clash:
        raise ValueError(f"the protocol rule sets {', '.join(clash)}; give them as ProtocolRule fields")
    limit = int(rule.collision_limit) or NO_COLLISION_LIMIT
    return evaluate._world(noise_scale, {**overrides, "max_steps": int(rule.time_cap), "max_collisions": limit})


class Result(NamedTuple):
    """Per-trial results of :func:`run` (NumPy; trial axis first)."""

    outcome: np.ndarray  # (N,) int8, OUTCOMES codes
    gripper: np.ndarray  # (N,) int8: 0 L, 1 R, -1 none
    end_step: np.ndarray  # (N,) steps the trial ran
    n_collisions: np.ndarray  # (N,) penalised collisions
    attempts: np.ndarray  # (N,) attempts (may exceed max_attempts; only the first max_attempts are classed)
    out_of_range: np.ndarray  # (N,) steps out of camera range
    kind: np.ndarray  # (N, max_attempts) int8, ATTEMPT_KINDS codes
    start: np.ndarray  # (N, max_attempts) first step of each attempt's engagement, -1 if none
    end: np.ndarray  # (N, max_attempts) last step of each attempt, -1 if none
    heading: np.ndarray  # (N, time_cap + 1, 2) degree, world frame (frozen after the end)
    distance: np.ndarray  # (N, time_cap + 1) cm, centre to centre


def rollout(params: world.Params, state: world.State, key, rule: ProtocolRule):
    """Run ``state`` on under the protocol for ``rule.time_cap`` steps (frozen once a trial ends).

    ``params.world`` must carry the rule's limits (:func:`protocol_world`).
    Returns (final state, monitor, frames): per step from 0 to the time cap,
    ``heading`` (steps + 1, robot, *B) in radians, ``distance`` (centre to
    centre), ``pos``, ``aperture`` and ``collision`` (a penalised collision in
    the step ending there); pure, so it serves a batch and a single
    hand-placed trial alike.
    """
    w = params.world
    m = start_monitor(jnp.shape(state.t), rule.max_attempts)

    def trace(s, collision):
        return {"heading": sensors.atan2(s.head[:, 1], s.head[:, 0]), "distance": world.distance_between(s),
                "pos": s.pos, "aperture": s.aperture, "collision": collision}

    def advance(carry):
        s, m = carry
        new, info = world.step(params, s, key)
        if rule.reposition_gap > 0:
            new = reposition(new, info.collision, w.radius, rule.reposition_gap)
        new_m = observe(rule, w, m, s, new, info)
        # world.step's own end (grip, collision limit, time cap) is in the monitor's too.
        new = new._replace(done=new_m.done)
        collision = info.collision & ~m.done
        s, m = loop.keep_finished(m.done, (s, m), (new, new_m))
        return (s, m), trace(s, collision)

    first = trace(state, jnp.zeros(jnp.shape(state.t), bool))
    (final, m), frames = loop.recorded(advance, (state, m), rule.time_cap, first)
    return final, m, frames


@partial(jax.jit, static_argnums=(6,))
def _run_rows(net, alpha, beta, distance, keys, w, rule: ProtocolRule):
    params = world.Params(net=jax.tree.map(lambda p: p[..., None], net), world=w)
    reset_keys, run_keys = evaluate._split_keys(keys)
    state = world.reset(params, reset_keys, alpha, beta, distance)
    final, m, frames = rollout(params, state, run_keys, rule)
    return final.gripper, final.t, final.n_collisions, m, frames


def run(genotype, trials: evaluate.Trials, rule: ProtocolRule = ProtocolRule(), world_overrides=None,
        noise_scale: float = 1.0) -> Result:
    """Run ``trials`` of one genotype under the robot-test rule (module docstring)."""
    return _run(genotype, trials, rule, world_overrides, noise_scale, frames=False)[0]


def run_frames(genotype, trials: evaluate.Trials, rule: ProtocolRule = ProtocolRule(), world_overrides=None,
               noise_scale: float = 1.0) -> tuple[Result, dict]:
    """:func:`run`, plus every step's ``pos`` (N, steps + 1, robot, xy), ``heading`` (degree), ``aperture``
    and ``collision``: for the few trials a figure animates (the same compiled program, so the same bits)."""
    return _run(genotype, trials, rule, world_overrides, noise_scale, frames=True)


def _run(genotype, trials, rule, world_overrides, noise_scale, frames: bool):
    g = ctrnn.validate_genotypes(genotype)
    if g.shape[0] != 1:
        raise ValueError(f"the robot-test protocol runs one genotype at a time, got {g.shape[0]}")
    trials = evaluate._validate_trials(trials)
    rule = check_rule(ProtocolRule(*rule))
    w = protocol_world(rule, world_overrides, noise_scale)
    net = ctrnn.decode(g[0])
    w_tree = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), w)
    cols = (np.asarray(trials.alpha, np.float32), np.asarray(trials.beta, np.float32),
            np.asarray(trials.distance, np.float32), np.asarray(trials.key, np.uint32))
    parts, frame_parts = [], []
    for start in range(0, len(trials), ROWS_PER_CALL):
        stop = min(start + ROWS_PER_CALL, len(trials))
        # Padded to a power of two rows (bitwise the same rows in any batch); few distinct sizes compile.
        res = _run_rows(net, *(evaluate._pad(c[start:stop], call_rows(stop - start)) for c in cols), w_tree, rule)
        gripper, t, n_col, m, fr = jax.tree.map(np.asarray, res)
        n = stop - start
        # frames are (steps, ..., batch): trial axis first, then steps
        fr = {k: np.moveaxis(v, -1, 0)[:n] for k, v in fr.items()}
        heading = np.degrees(fr["heading"]).astype(np.float32)
        outcome = np.where(gripper >= 0, 0, np.where(m.failed, 1, 2)).astype(np.int8)
        parts.append(Result(
            outcome=outcome[:n], gripper=gripper[:n].astype(np.int8), end_step=t[:n], n_collisions=n_col[:n],
            attempts=m.attempts[:n], out_of_range=m.out_of_range[:n], kind=m.kind.T[:n], start=m.start.T[:n],
            end=m.end.T[:n], heading=heading, distance=fr["distance"]))
        if frames:
            frame_parts.append({"pos": fr["pos"], "heading": heading,
                                "aperture": fr["aperture"], "collision": fr["collision"]})
    result = Result(*(np.concatenate(f) for f in zip(*parts)))
    if not frames:
        return result, None
    return result, {k: np.concatenate([p[k] for p in frame_parts]) for k in frame_parts[0]}
