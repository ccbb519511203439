"""The N-robot world: today's two-robot simulator (sbotlab.engine.world) generalised to N >= 2 robots.

Section 7 of the paper leaves open whether the two-robot controller still
assembles with more robots, and whether one single structure (swarm-bot)
forms.  This module is the engine for that question; it reuses the
two-robot world's functions (noise, sensors, network, motors, gripper,
collision rule) rather than copying them.

Model
-----
* N >= 2 identical robots, each running its own copy of the same CTRNN,
  with today's sensors, motors, noise terms and collision manager.
* Every pair of robots is seen as today's two robots see each other: the
  pairwise geometry (each robot's view of each other robot, in its own
  frame) is ``sensors.relative`` of the pair, so every pair runs exactly
  the two-robot arithmetic.  A robot's view of itself (the diagonal of the
  (N, N) views) is masked: nobody there.
* Camera: each of a robot's 8 sectors reads the *nearest* other robot
  (nearest by centre distance) whose blob lights that sector (today's blob
  rule: the sector of its bearing, and the neighbour sector when the blob
  spills across the boundary); a farther robot in the same sector is not
  seen there, and nothing is occluded otherwise.  With N = 2 there is one
  partner, so the reading is today's.
* Sensor and motor noise: each robot draws today's four numbers per step
  (camera distance, camera angle, two motors).  The camera's distance and
  angle error of a step is one per robot, the same for every blob it sees
  that step (so ordering by noisy and by true distance agree).  Initial
  orientations get today's +-5 deg, one draw per robot.  For N = 2 the
  streams are today's, number for number.
* GS (optical barrier) is on when any other robot is within the barrier;
  GG is on while the robot grips another; GA is its aperture.
* Collisions: every pair is judged by today's rule (``world.collisions``:
  the accepted +-10 deg socket contact, claws, bodies) on the proposed
  configuration, and both robots of a pair in body contact or claw contact
  revert their step (the apertures too where claws hit).  A robot that
  reverts can conflict with a neighbour that moved into the place it kept;
  such pairs (one robot reverted, one not) are judged again in the mixed
  configuration, until no pair changes, so turrets never overlap.  Each
  penalised pair counts one collision per step.  There is no collision
  limit.
* Grips: robot i grips robot j under today's rule: j in i's gripper socket
  while i's gripper was open, then the claws closed around it.  Each robot
  has one gripper, so it grips at most one robot (were two in its socket at
  once, the lower index); any robot may be gripped by several, and a robot
  that grips or is gripped can still be gripped, so chains, stars and loops
  form.  The grip graph is part of the state: ``grips[i, j]`` (i grips j)
  and ``grip_step[i, j]``, the step count at which it formed (-1 never).
* A gripped structure stops: a robot that grips or is gripped has its
  wheels off from the next step on and stays where it is (it remains
  visible to the others, and its network keeps running).  A gripping
  robot's claws stay closed on the robot it holds (grips are never
  released).  A gripped robot's own gripper keeps working: if another robot
  enters its open socket and it closes, it grips that robot too.
* A trial ends when all N robots form one connected structure (the
  undirected graph of grips), or at ``max_steps``; a finished trial keeps
  its final state.
* Start: ``reset(params, key, pos, alpha)`` puts robot k at ``pos[k]``
  facing ``alpha[k]`` (plus noise) counter-clockwise from the direction
  towards the robots' centroid (the ring's centre; for N = 2 the partner,
  as in Fig. 2b).

N = 2 is today's world: with the same key, start and genotype, until the
first grip, positions, headings, apertures and the grip step are bitwise
those of ``world.step`` (tests/test_swarm.py).

For evolving N robots (section 5 generalised; ``book/reconstruction.md``):
``evolution_starts`` is the trial set (every combination with repetition of
Theta_4 for N robots, on the ring), ``evolution_limits`` the trial's length and
collision limit (section 5's, times the N - 1 spanning pairs),
``run_population`` runs a population on common trials, and ``mean_fitness``
scores it with ``fitness.swarm_trial_fitness``.  With two robots, 250 steps
and 20 collisions, ``run_population`` gives every trial's steps, collisions,
sum of K(t) and grip of the two-robot evaluation, and its fitness is eq. 4-7's.

Arrays are (robot, component..., *batch) as in sbotlab.engine.world, any batch
axes last.  ``run`` runs every trial through one batched, jitted path, each
trial with its own key, in batches padded to ``rows.PAD_MULTIPLE``
rows, so a trial's result never depends on its batch.
"""
from __future__ import annotations

from functools import lru_cache, partial
from typing import NamedTuple

import numpy as np

import jax
import jax.numpy as jnp

from sbotlab.data.seeds import is_seed
from sbotlab.engine import ctrnn, evaluate, fitness, grip_graph, loop, sensors, world
from sbotlab.engine._xla import materialise
from sbotlab.engine.orientations import combinations, theta
from sbotlab.engine.params import EVOLUTION_TRIALS, NO_COLLISION_LIMIT, evolution_limits, evolution_trials  # noqa: F401
from sbotlab.engine.params import count as _count
from sbotlab.engine.rows import TRAJECTORY_ROWS_PER_CALL as ROWS_PER_CALL
from sbotlab.engine.rows import call_rows

SPACING_RANGE = (25.0, 30.0)  # cm between ring neighbours: the two-robot start distances
FAR = 1e6  # cm: where a robot's view of itself is put (beyond every sensor's range)


class SwarmState(NamedTuple):
    pos: jnp.ndarray  # (N, 2, *B) cm
    head: jnp.ndarray  # (N, 2, *B) unit heading vectors
    aperture: jnp.ndarray  # (N, *B) 1 open .. 0 closed
    ready: jnp.ndarray  # (N, N, *B) bool: j entered i's socket while i's gripper was open
    y: jnp.ndarray  # (N, 10, *B) CTRNN hidden states
    t: jnp.ndarray  # (*B) steps run
    n_collisions: jnp.ndarray  # (*B) penalised collisions (pairs per step)
    gs_steps: jnp.ndarray  # (*B) steps in which any robot's GS was on (sum K(t) of eq. 7)
    grips: jnp.ndarray  # (N, N, *B) bool: i grips j
    grip_step: jnp.ndarray  # (N, N, *B) int32: step count at which i gripped j, -1 never
    done: jnp.ndarray  # (*B) bool: one structure, max_steps, or max_collisions (run: none)
    firing: jnp.ndarray | None = None  # as world.State.firing


class StepInfo(NamedTuple):
    """What happened in one step."""

    inputs: jnp.ndarray  # (N, 11, *B)
    outputs: jnp.ndarray  # (N, 3, *B)
    collisions: jnp.ndarray  # (*B) int32 penalised pairs this step
    contacts: jnp.ndarray  # (*B) int32 accepted grasping contacts this step
    new_grips: jnp.ndarray  # (N, N, *B) bool


# ------------------------------------------------------------- pairwise views


@lru_cache(maxsize=None)
def _pairs(n: int):
    """The N (N - 1) / 2 pairs (first, second), first < second, and where each robot's view of each other lies.

    A pair array is (2, ..., P, *B): side 0 is the first robot's view of the
    second, side 1 the second's view of the first (today's two robots).
    ``view[i, j]`` indexes the pair array flattened to (2 P): i's view of j;
    the diagonal points one past the end, to a fill value.
    """
    first, second = np.triu_indices(n, 1)
    p = len(first)
    view = np.full((n, n), 2 * p, np.int32)
    view[first, second] = np.arange(p)
    view[second, first] = p + np.arange(p)
    return first, second, view


def _pair(x, n_batch: int):
    """Robot array (N, comp..., *B) -> pair array (2, comp..., P, *B): each pair's two robots."""
    first, second, _ = _pairs(x.shape[0])
    where = x.ndim - n_batch - 1  # the pair axis goes just before the batch axes
    return jnp.stack([jnp.moveaxis(x[idx], 0, where) for idx in (first, second)])


def _views(x, fill, n_batch: int):
    """Pair array (*L, 2, P, *B) -> views (*L, N, N, *B): ``[..., i, j, ...]`` is i's view of j, ``fill`` on the diagonal."""
    lead = x.ndim - n_batch - 2
    p = x.shape[lead + 1]
    n = int(round((1 + np.sqrt(1 + 8 * p)) / 2))
    flat = x.reshape(x.shape[:lead] + (2 * p,) + x.shape[lead + 2:])
    pad = jnp.full(flat.shape[:lead] + (1,) + flat.shape[lead + 1:], fill, flat.dtype)
    return jnp.take(jnp.concatenate([flat, pad], axis=lead), _pairs(n)[2], axis=lead, mode="clip")


def _per_robot(pair_flag, n_batch: int):
    """(P, *B) bool per pair -> (N, *B): the robot is in a flagged pair."""
    return jnp.any(_views(jnp.stack([pair_flag, pair_flag]), False, n_batch), axis=1)


def nearest_in_sector(camera, distance):
    """Each robot's 8 sector readings from its views of all others: the nearest robot lighting each sector.

    camera (N, 8, N, *B): robot i's reading of robot j in each sector (0
    where unlit); distance (N, N, *B) centre to centre.  Returns (N, 8, *B).
    """
    lit = camera > 0.0
    d = distance[:, None]
    nearest = jnp.min(jnp.where(lit, d, jnp.inf), axis=2, keepdims=True)
    return jnp.max(jnp.where(lit & (d == nearest), camera, 0.0), axis=2)


def connected(grips):
    """(*B) bool: the undirected grip graph (N, N, *B) joins all robots into one structure."""
    n = grips.shape[0]
    linked = grips | jnp.swapaxes(grips, 0, 1)
    reached = jnp.arange(n).reshape((n,) + (1,) * (grips.ndim - 2)) == 0  # robot 0
    reached = jnp.broadcast_to(reached, grips.shape[1:])
    # A loop, not unrolled: unrolled, XLA fuses the rounds and recomputes each round inside the next.
    reached = jax.lax.fori_loop(0, n - 1, lambda _, r: r | jnp.any(linked & r[:, None], axis=0), reached)
    return jnp.all(reached, axis=0)


# --------------------------------------------------------------------- world


def reset(params: world.Params, key, pos, alpha) -> SwarmState:
    """Robot k at ``pos`` (N, 2, *B) cm, facing ``alpha`` (N, *B) rad (plus noise) from the direction towards the centroid.

    The orientation noise is today's: ``uniform_noise(key, (N,))`` times
    init_noise.  A robot standing on the centroid measures from +x.
    """
    w = params.world
    pos = jnp.asarray(pos, jnp.float32)
    alpha = jnp.asarray(alpha, jnp.float32)
    n = pos.shape[0]
    batch = alpha.shape[1:]
    a = alpha + world.uniform_noise(key, (n,)) * (w.init_noise * w.noise_scale)
    towards = jnp.mean(pos, axis=0) - pos
    norm = jnp.sqrt(towards[:, 0] * towards[:, 0] + towards[:, 1] * towards[:, 1])
    ux = jnp.where(norm > 0, towards[:, 0] / jnp.where(norm > 0, norm, 1.0), 1.0)
    uy = jnp.where(norm > 0, towards[:, 1] / jnp.where(norm > 0, norm, 1.0), 0.0)
    c, s = jnp.cos(a), jnp.sin(a)
    head = jnp.stack([ux * c - uy * s, ux * s + uy * c], axis=1)
    zero = jnp.zeros(batch, jnp.int32)
    return SwarmState(
        pos=pos,
        head=head,
        aperture=jnp.ones((n,) + batch, jnp.float32),
        ready=jnp.zeros((n, n) + batch, bool),
        y=jnp.zeros((n, ctrnn.N_HIDDEN) + batch, jnp.float32),
        t=zero,
        n_collisions=zero,
        gs_steps=zero,
        grips=jnp.zeros((n, n) + batch, bool),
        grip_step=jnp.full((n, n) + batch, -1, jnp.int32),
        done=jnp.zeros(batch, bool),
    )


def with_firing(params: world.Params, state: SwarmState) -> SwarmState:
    """``state`` carrying its networks' firing rates (as world.with_firing): bitwise the same trial."""
    return state._replace(firing=ctrnn.firing(params.net, state.y))


def perceive(w: world.WorldParams, state: SwarmState, noise, gs_missed=None):
    """The 11 network inputs of every robot (N, 11, *B), GS (N, *B), and the pairwise geometry (pair arrays)."""
    nb = state.t.ndim
    geometry = sensors.relative(_pair(state.pos, nb), _pair(state.head, nb))
    forward, left, distance, bearing = geometry
    # Each pair's two views through today's camera: (2, 8, P, *B).
    dist_noise, angle_noise = (_pair(noise[:, k], nb) * (scale * w.noise_scale) for k, scale in
                               enumerate((w.dist_noise, w.angle_noise)))
    cam = sensors.camera(distance, bearing, w.radius, w.camera_range, dist_noise, angle_noise,
                         w.camera_distance_gain, w.camera_distance_bias)
    cam = nearest_in_sector(jnp.moveaxis(_views(jnp.moveaxis(cam, 1, 0), 0.0, nb), 0, 1), _views(distance, FAR, nb))
    cam = world.quantise(cam, w.camera_levels)
    gs = sensors.optical_barrier(distance - 2.0 * w.radius, bearing, w.gs_range, w.gs_half_angle)
    gs = jnp.any(_views(gs, False, nb), axis=1)
    if gs_missed is not None:
        gs = gs & ~gs_missed
    gg = jnp.any(state.grips, axis=1)
    inputs = jnp.concatenate(
        [state.aperture[:, None], gg[:, None].astype(jnp.float32), cam, gs[:, None].astype(jnp.float32)],
        axis=1,
    )
    return inputs, gs, geometry


def _select(mask, a, b):
    """Per robot (N, *B) mask over (N, comp..., *B) arrays."""
    return jnp.where(mask.reshape(mask.shape[:1] + (1,) * (a.ndim - mask.ndim) + mask.shape[1:]), a, b)


def step(params: world.Params, state: SwarmState, key):
    """Advance one 0.2 s cycle: perceive, think, act, resolve collisions and grips (the module's Model).

    The step's noise is drawn from (key, state.t), as in world.step.
    """
    w = params.world
    n = state.pos.shape[0]
    nb = state.t.ndim
    first, second, _ = _pairs(n)
    noise = world.uniform_noise(key, (n, 4), state.t)
    inputs, gs, before = perceive(w, state, noise, world.gs_misses(w, key, state.t, n))
    inputs = materialise(inputs)  # as in world.step
    network = jax.lax.optimization_barrier(ctrnn.step(params.net, state.y, inputs, w.dt, state.firing))
    y, outputs = network[:2]
    firing = None if state.firing is None else network[2]

    motor = world.motor_commands(w, outputs[:, :2], noise[:, 2:4])
    gripping = jnp.any(state.grips, axis=1)
    stopped = gripping | jnp.any(state.grips, axis=0)
    # A gripping robot's claws stay closed on the robot it holds.
    aperture = jnp.where(gripping, state.aperture, world.gripper_aperture(w, state.aperture, outputs[:, 2]))
    pos, head = jax.lax.optimization_barrier(world.move(w, state.pos, state.head, motor[:, 0], motor[:, 1]))
    # A robot in a structure has its wheels off.
    pos, head = _select(stopped, state.pos, pos), _select(stopped, state.head, head)

    # Collision manager, pair by pair, on the proposed configuration.
    ready_pairs = jnp.stack([state.ready[first, second], state.ready[second, first]])
    aperture_before = _pair(state.aperture, nb)
    after = sensors.relative(_pair(pos, nb), _pair(head, nb))
    penalised, contact, revert, claws = world.collisions(w, ready_pairs, aperture_before, _pair(aperture, nb), after)
    reverted = _per_robot(revert, nb)
    claw_reverted = _per_robot(revert & claws, nb)

    def configuration(reverted, claw_reverted):
        return (_select(reverted, state.pos, pos), _select(reverted, state.head, head),
                jnp.where(claw_reverted, state.aperture, aperture))

    if n > 2:
        # A pair with one robot reverted and one not is judged again where they now stand.
        def settle(carry):
            k, reverted, claw_reverted, penalised, contact, _ = carry
            p, h, a = configuration(reverted, claw_reverted)
            pen, con, rev, cl = world.collisions(w, ready_pairs, aperture_before, _pair(a, nb),
                                                 sensors.relative(_pair(p, nb), _pair(h, nb)))
            mixed = reverted[first] != reverted[second]
            rev = rev & mixed
            now = reverted | _per_robot(rev, nb)
            return (k + 1, now, claw_reverted | _per_robot(rev & cl, nb), penalised | (pen & mixed),
                    contact | (con & mixed), jnp.any(now != reverted))

        # Each pass that changes anything reverts one robot more: N - 2 passes reach the end.
        carry = (jnp.int32(0), reverted, claw_reverted, penalised, contact, jnp.any(reverted))
        _, reverted, claw_reverted, penalised, contact, _ = jax.lax.while_loop(
            lambda c: (c[0] < n - 2) & c[-1], settle, carry)
    pos, head, aperture = configuration(reverted, claw_reverted)

    # Grip: as in world.step, on the final configuration: the geometry perceived
    # at the start of the step where both robots reverted, the proposal's where neither did.
    both = reverted[first] & reverted[second]
    distance, bearing = (jnp.where(both, b, a) for a, b in zip(after[2:], before[2:]))
    if n > 2:
        mixed = reverted[first] != reverted[second]
        now = sensors.relative(_pair(pos, nb), _pair(head, nb))
        distance, bearing = (jnp.where(mixed, b, a) for a, b in zip((distance, bearing), now[2:]))
    ready = _views(world.in_socket(w, distance, bearing), False, nb) & (state.ready | (state.aperture >= 1.0)[:, None])
    closed_on = ready & (aperture <= 0.0)[:, None] & ~gripping[:, None]
    new_grips = closed_on & (jnp.cumsum(closed_on, axis=1) == 1)  # one gripper: one robot
    grips = state.grips | new_grips
    # The structures change only with a new grip: most steps skip the connectivity test.
    joined = jax.lax.cond(jnp.any(new_grips), connected, lambda g: jnp.zeros(g.shape[2:], bool), grips)
    t = state.t + 1
    n_collisions = state.n_collisions + jnp.sum(penalised, axis=0, dtype=jnp.int32)
    new_state = SwarmState(
        pos, head, aperture, ready, y, t,
        n_collisions=n_collisions,
        gs_steps=state.gs_steps + jnp.any(gs, axis=0).astype(jnp.int32),  # as world.step counts K(t)
        grips=grips,
        grip_step=jnp.where(new_grips, t, state.grip_step),
        done=state.done | joined | (t >= w.max_steps) | (n_collisions >= w.max_collisions),
        firing=firing,
    )
    info = StepInfo(inputs=inputs, outputs=outputs, collisions=jnp.sum(penalised, axis=0, dtype=jnp.int32),
                    contacts=jnp.sum(contact, axis=0, dtype=jnp.int32), new_grips=new_grips)
    return new_state, info


# ---------------------------------------------------------------- the runner


class Starts(NamedTuple):
    """Start conditions, one row per trial (NumPy)."""

    pos: np.ndarray  # (T, N, 2) float32 cm, robot centres
    alpha: np.ndarray  # (T, N) float32 rad from the direction towards the centroid (reset)
    keys: np.ndarray  # (T, 2) uint32 per-trial keys (the format of evaluate.Trials.key)


class Result(NamedTuple):
    """Per-trial results of :func:`run` (NumPy, trial axis first)."""

    grip_step: np.ndarray  # (T, N, N) int32: step at which robot i gripped robot j, -1 never
    first_grip_step: np.ndarray  # (T,) int32, -1 none
    n_collisions: np.ndarray  # (T,) int32 penalised collisions: pairs per step (for N = 2 today's count)
    steps: np.ndarray  # (T,) int32 steps run (trial end: one structure, or max_steps)
    gs_steps: np.ndarray  # (T,) int32 steps in which any robot's GS was on (sum K(t) of eq. 7)
    final_pos: np.ndarray  # (T, N, 2) float32 cm, the robots' centres at the trial's end
    # Only with run(..., frames=True): step 0 is the start, step s the state after s steps;
    # after a trial's end its final state repeats.
    pos: np.ndarray | None = None  # (T, max_steps + 1, N, 2)
    head: np.ndarray | None = None  # (T, max_steps + 1, N, 2)
    aperture: np.ndarray | None = None  # (T, max_steps + 1, N)


_RING_BLOCK = 1024


@partial(jax.jit, static_argnums=(2, 3))
def _ring_draws(base, index, n_robots: int, n_orientations: int):
    def one(k):
        layout, orient, sim = jax.random.split(jax.random.fold_in(base, k), 3)
        return (jax.random.uniform(layout, (2,)), jax.random.randint(orient, (n_robots,), 0, n_orientations),
                jax.random.key_data(sim))

    return jax.vmap(one)(index)


def ring_starts(seed: int, n_robots: int, n_trials: int, spacing=SPACING_RANGE, orientations=8) -> Starts:
    """Robots on a ring, neighbours ``spacing`` cm apart (uniform, one draw per trial), the ring rotated at random,
    each orientation drawn from Theta_orientations.

    Trial k's key folds (seed, n_robots, k), so a trial never depends on how
    many trials were asked for.  The ring's centre is the origin (the robots' centroid).
    """
    n_robots, n_trials, n_orient = _count("n_robots", n_robots, 2), _count("n_trials", n_trials, 1), \
        _count("orientations", orientations, 1)
    base, lo, hi = _ring_base(seed, n_robots, spacing)
    # Drawn in fixed blocks of trial indices (one compilation); each trial's draws depend on its index alone.
    blocks = [_ring_draws(base, jnp.arange(start, start + _RING_BLOCK), n_robots, n_orient)
              for start in range(0, n_trials, _RING_BLOCK)]
    u, idx, keys = (np.concatenate([np.asarray(b[k]) for b in blocks])[:n_trials] for k in range(3))
    return Starts(pos=_ring_positions(u, n_robots, lo, hi), alpha=theta(n_orient)[idx].astype(np.float32),
                  keys=keys.astype(np.uint32))


def _ring_base(seed, n_robots: int, spacing, stream=()):
    """(key of (seed, n_robots, *stream), low, high spacing): what every ring start rule draws from."""
    if not is_seed(seed):
        raise ValueError(f"seed must be an integer in [0, 2**32), got {seed!r}")
    lo, hi = map(float, spacing)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo <= hi):
        raise ValueError(f"spacing must satisfy 0 < low <= high, got {spacing!r}")
    base = jax.random.fold_in(jax.random.key(int(seed)), n_robots)
    for s in stream:
        if not is_seed(s):
            raise ValueError(f"stream entries must be integers in [0, 2**32), got {s!r}")
        base = jax.random.fold_in(base, int(s))
    return base, lo, hi


def _ring_positions(u, n_robots: int, lo: float, hi: float) -> np.ndarray:
    """(T, N, 2) float32 centres: neighbours lo + (hi - lo) u[:, 0] cm apart, the ring turned by u[:, 1] turns."""
    side = lo + (hi - lo) * u[:, 0].astype(np.float64)
    radius = side / (2.0 * np.sin(np.pi / n_robots))
    angle = 2.0 * np.pi * (u[:, 1:2].astype(np.float64) + np.arange(n_robots) / n_robots)
    return (radius[:, None, None] * np.stack([np.cos(angle), np.sin(angle)], axis=-1)).astype(np.float32)





@partial(jax.jit, static_argnums=(2,))
def _evolution_draws(base, index, n_robots: int):
    def one(k):
        layout, order, sim = jax.random.split(jax.random.fold_in(base, k), 3)
        return (jax.random.uniform(layout, (2,)), jax.random.permutation(order, n_robots),
                jax.random.key_data(sim))

    return jax.vmap(one)(index)


def evolution_starts(seed: int, n_robots: int, stream=(), theta_n: int = 4, spacing=SPACING_RANGE) -> Starts:
    """Section 5's trial set for N robots: each orientation combination of Theta_n (``evolution_trials``), repeated,
    on the ring of ``ring_starts`` (neighbours ``spacing`` cm apart, the ring turned at random).

    A combination's orientations go to the ring's places in a random order drawn per trial (a ring has a
    direction, so (0, 90, 180) and (0, 180, 90) are different starts).  Trial k (combination k // repeats) is keyed
    by (seed, n_robots, *stream, k): ``stream`` separates uses of one seed, (generation,) in evolution.
    """
    n_robots = _count("n_robots", n_robots, 2)
    combos, repeats = evolution_trials(n_robots, theta_n)
    base, lo, hi = _ring_base(seed, n_robots, spacing, stream)
    u, order, keys = (np.asarray(a) for a in _evolution_draws(base, jnp.arange(combos * repeats), n_robots))
    combo = combinations(theta_n, n_robots)[np.repeat(np.arange(combos), repeats)]
    alpha = np.take_along_axis(combo, order, axis=1)
    return Starts(pos=_ring_positions(u, n_robots, lo, hi), alpha=alpha.astype(np.float32), keys=keys.astype(np.uint32))


def mean_fitness(genotypes, seed: int, n_robots: int, stream=(), theta_n: int = 4, world_overrides=None,
                 noise_scale=1.0) -> tuple[np.ndarray, int]:
    """Mean N-robot fitness (``fitness.swarm_trial_fitness``) of each genotype over ``evolution_starts``: the GA's
    fitness for evolving N robots.  Returns ((G,) float64, trial-steps simulated); for N = 2 on the same trials
    the fitness is section 5's."""
    F, _, steps = evolution_outcomes(genotypes, seed, n_robots, stream, theta_n, world_overrides, noise_scale)
    return F.mean(axis=1), steps


def evolution_outcomes(genotypes, seed: int, n_robots: int, stream=(), theta_n: int = 4, world_overrides=None,
                       noise_scale=1.0) -> tuple[np.ndarray, np.ndarray, int]:
    """Every genotype on the trial set ``evolution_starts(seed, n_robots, stream, theta_n)`` under the evolution's
    limits: ((G, T) fitness, (G, T) whether all N robots ended in one structure, trial-steps simulated)."""
    starts = evolution_starts(seed, n_robots, stream, theta_n)
    max_steps, max_collisions = evolution_limits(n_robots)
    r = run_population(genotypes, starts, max_steps, max_collisions, world_overrides, noise_scale)
    grips = r.grip_step >= 0
    F = fitness.swarm_trial_fitness(r.final_pos, r.n_collisions, grips, r.gs_steps, r.steps)
    one = grip_graph.one_structure(grips)
    return F, one, int(r.steps.astype(np.int64).sum())


def _validate_starts(starts: Starts, radius: float) -> Starts:
    if not isinstance(starts, Starts):
        raise ValueError(f"starts must be a sbotlab.engine.swarm.Starts, got {type(starts).__name__}")
    pos = np.asarray(starts.pos, np.float32)
    if pos.ndim != 3 or pos.shape[2] != 2 or pos.shape[0] < 1 or pos.shape[1] < 2:
        raise ValueError(f"Starts.pos must have shape (trials >= 1, robots >= 2, 2), got {pos.shape}")
    t, n = pos.shape[:2]
    alpha, keys = np.asarray(starts.alpha, np.float32), np.asarray(starts.keys)
    if alpha.shape != (t, n):
        raise ValueError(f"Starts.alpha must have shape {(t, n)} for {t} trials of {n} robots, got {alpha.shape}")
    if keys.shape != (t, 2):
        raise ValueError(f"Starts.keys must have shape {(t, 2)}, got {keys.shape}")
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(alpha))):
        raise ValueError("Starts hold a non-finite position or orientation")
    gap = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1) + np.where(np.eye(n, dtype=bool), np.inf, 0.0)
    if np.any(gap < 2.0 * radius):
        k = int(np.argwhere(gap < 2.0 * radius)[0][0])
        raise ValueError(f"trial {k} starts with two turrets overlapping (centres closer than {2.0 * radius} cm)")
    return Starts(pos=pos, alpha=alpha, keys=keys.astype(np.uint32))


# The state the results read: a finished trial keeps these; its networks may run on unseen.
_RESULT_STATE = ("pos", "head", "aperture", "t", "n_collisions", "gs_steps", "grips", "grip_step", "done")


def advancing(params, run_keys):
    """One step of a run: ``state -> (state, info)``, a finished trial keeping its results (_RESULT_STATE)."""
    def advance(s):
        new, info = step(params, s, run_keys)
        return loop.keep_finished(s.done, s, new, _RESULT_STATE), info

    return advance


@partial(jax.jit, static_argnums=(6,))
def _run_rows(nets, row_genotype, pos, alpha, keys, w, n_frames: int):
    """Trials of the genotypes ``nets`` (batch axis last), row k run by genotype ``row_genotype[k]``; n_frames 0:
    to the end (early exit), else every step's frame."""
    net = jax.tree.map(lambda p: jnp.take(p, row_genotype, axis=-1), nets)
    params = world.Params(net=net, world=w)
    reset_keys, run_keys = evaluate._split_keys(keys)
    state = with_firing(params, reset(params, reset_keys, pos, alpha))
    advance = advancing(params, run_keys)
    frames = None
    if n_frames:
        def frame(s):
            return s.pos, s.head, s.aperture

        def recording(s):
            s = advance(s)[0]
            return s, frame(s)

        final, frames = loop.recorded(recording, state, n_frames, frame(state))
    else:
        final, _ = loop.until_done(lambda s: advance(s)[0], state)
    return final.grip_step, final.n_collisions, final.t, final.gs_steps, final.pos, frames


def _world_for(max_steps, max_collisions, world_overrides, noise_scale):
    overrides = dict(world_overrides or {})
    clash = sorted({"max_steps", "max_collisions"} & set(overrides))
    if clash:
        raise ValueError(f"world_overrides cannot set {', '.join(clash)}: the swarm takes max_steps and the collision "
                         "limit as arguments (run has no collision limit)")
    w = evaluate._world(noise_scale, {**overrides, "max_steps": max_steps, "max_collisions": max_collisions})
    return w, jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), w)


def _run_all(nets, row_genotype, starts: Starts, w_tree, n_frames: int):
    """Every row through ``_run_rows`` in calls of TRAJECTORY_ROWS_PER_CALL, each padded: (T, ...) NumPy results."""
    pos = np.moveaxis(starts.pos, 0, -1)  # (N, 2, T)
    alpha = np.moveaxis(starts.alpha, 0, -1)  # (N, T)
    parts = []
    n_rows = len(starts.keys)
    for start in range(0, n_rows, ROWS_PER_CALL):
        stop = min(start + ROWS_PER_CALL, n_rows)
        size = call_rows(stop - start)
        pad = lambda a: np.moveaxis(evaluate._pad(np.moveaxis(a[..., start:stop], -1, 0), size), 0, -1)  # noqa: E731
        res = _run_rows(nets, evaluate._pad(row_genotype[start:stop], size), pad(pos), pad(alpha),
                        evaluate._pad(starts.keys[start:stop], size), w_tree, n_frames)
        parts.append(jax.tree.map(lambda a: np.moveaxis(np.asarray(a), -1, 0)[:stop - start], res))
    return tuple(jax.tree.map(lambda *xs: np.concatenate(xs), *[p[i] for p in parts]) for i in range(6))


def _result(grip_step, n_collisions, steps, gs_steps, final_pos) -> Result:
    never = np.iinfo(np.int32).max
    gripped = np.where(grip_step >= 0, grip_step, never).min(axis=(-2, -1))
    return Result(grip_step=grip_step.astype(np.int32), first_grip_step=np.where(gripped == never, -1, gripped).astype(np.int32),
                  n_collisions=n_collisions.astype(np.int32), steps=steps.astype(np.int32),
                  gs_steps=gs_steps.astype(np.int32), final_pos=final_pos)


def run(genotype, starts: Starts, max_steps: int, world_overrides=None, noise_scale=1.0, frames=False) -> Result:
    """Every trial of one genotype through one batched, jitted path (the module's Model).

    Each trial's result is independent of its batch (per-trial keys, batches
    padded to a multiple of rows.PAD_MULTIPLE rows).  ``frames`` adds
    every step's positions, headings and apertures; the results are the same.
    ``world_overrides`` are WorldParams fields, except max_steps (an argument)
    and max_collisions (there is no collision limit).
    """
    g = ctrnn.validate_genotypes(genotype)
    if g.shape[0] != 1:
        raise ValueError(f"the swarm runs one genotype at a time, got {g.shape[0]}")
    max_steps = _count("max_steps", max_steps, 1)
    w, w_tree = _world_for(max_steps, NO_COLLISION_LIMIT, world_overrides, noise_scale)
    starts = _validate_starts(starts, w.radius)
    nets = ctrnn.decode(g)
    rows = np.zeros(len(starts.keys), np.int32)
    *results, frame_parts = _run_all(nets, rows, starts, w_tree, max_steps if frames else 0)
    result = _result(*results)
    if not frames:
        return result
    f_pos, f_head, f_aperture = frame_parts  # (T, S + 1, N, ...)
    return result._replace(pos=f_pos, head=f_head, aperture=f_aperture)


def run_population(genotypes, starts: Starts, max_steps: int, max_collisions: int, world_overrides=None,
                   noise_scale=1.0) -> Result:
    """Every genotype (G, 263) on every trial of ``starts`` (the same trials for all: common random numbers), as
    evolution evaluates a population; a trial also ends at ``max_collisions`` penalised collisions.

    Results have the axes (genotype, trial, ...); row (g, t) is bitwise what ``run`` would give genotype g
    on trial t with the same limits, whatever else is in the batch.
    """
    g = ctrnn.validate_genotypes(genotypes)
    max_steps = _count("max_steps", max_steps, 1)
    max_collisions = _count("max_collisions", max_collisions, 1)
    w, w_tree = _world_for(max_steps, max_collisions, world_overrides, noise_scale)
    starts = _validate_starts(starts, w.radius)
    n_genotypes, n_trials = len(g), len(starts.keys)
    rows = np.repeat(np.arange(n_genotypes, dtype=np.int32), n_trials)
    tiled = Starts(*(np.tile(a, (n_genotypes,) + (1,) * (a.ndim - 1)) for a in starts))
    *results, _ = _run_all(ctrnn.decode(g), rows, tiled, w_tree, 0)
    return _result(*(a.reshape((n_genotypes, n_trials) + a.shape[1:]) for a in results))
