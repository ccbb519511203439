"""The minimal 2D two-s-bot simulator (sections 3 and 5).

Every array is (robot, component..., *batch): the robot axis first, any
batch axes last.  A single trial has no batch axes; the evaluator passes a
whole batch of trials at once (batch axis trailing, so XLA vectorises along
it) instead of vmapping, which measured about 3x faster on the CPU.

``reset(params, key, alpha, beta, distance)`` and ``step(params, state, key)``
are pure functions in the style of gymnax: all randomness comes from the key,
all constants from ``params``.  Robot index 0 is s-bot L, index 1 is s-bot R.

Geometry keeps a symmetric start exactly symmetric in floating point: the
origin is the midpoint of the two robots (p_R = -p_L), headings are unit
vectors (h_R = -h_L when alpha = beta), both robots perceive before either
moves, and each robot's view of its partner is computed by the same code in
its own frame.  Negation is exact, so with no noise the trial stays
point-symmetric bit for bit.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from sbotlab.engine import ctrnn, sensors
from sbotlab.engine._xla import materialise
from sbotlab.engine.params import DEG, WorldParams  # noqa: F401  (world.DEG, world.WorldParams)


class State(NamedTuple):
    pos: jnp.ndarray  # (2, 2, *B) cm
    head: jnp.ndarray  # (2, 2, *B) unit heading vectors
    aperture: jnp.ndarray  # (2, *B) 1 open .. 0 closed
    ready: jnp.ndarray  # (2, *B) bool: partner entered the socket with the gripper open
    y: jnp.ndarray  # (2, 10, *B) CTRNN hidden states
    t: jnp.ndarray  # steps run
    n_collisions: jnp.ndarray
    n_contacts: jnp.ndarray  # accepted grasping contacts (not penalised)
    gs_steps: jnp.ndarray  # sum over t of K(t)
    gripper: jnp.ndarray  # -1 none, 0 L, 1 R
    done: jnp.ndarray
    # (2, 10, *B) firing rates Z(y + bias) that a loop carries from step to
    # step (see with_firing); None: each step computes them from y.
    firing: jnp.ndarray | None = None


class StepInfo(NamedTuple):
    """What happened in one step (for recording mode)."""

    inputs: jnp.ndarray  # (2, 11, *B)
    outputs: jnp.ndarray  # (2, 3, *B)
    collision: jnp.ndarray  # penalised collision this step
    contact: jnp.ndarray  # accepted grasping contact this step


class Params(NamedTuple):
    net: ctrnn.Params
    world: WorldParams


_ROTATIONS = ((13, 15, 26, 6), (17, 29, 16, 24))


def threefry2x32(k0, k1, x0, x1):
    """The Threefry-2x32 block cipher (20 rounds), elementwise on uint32 arrays.

    Same output as JAX's threefry primitive, written with plain integer ops
    so that XLA fuses it with the batch axis trailing: about 20x faster
    than vmapping jax.random over per-trial keys.
    """
    ks = (k0, k1, k0 ^ k1 ^ np.uint32(0x1BD11BDA))
    x0 = x0 + ks[0]
    x1 = x1 + ks[1]
    for i in range(5):
        for r in _ROTATIONS[i % 2]:
            x0 = x0 + x1
            x1 = (x1 << np.uint32(r)) | (x1 >> np.uint32(32 - r))
            x1 = x0 ^ x1
        x0 = x0 + ks[(i + 1) % 3]
        x1 = x1 + ks[(i + 2) % 3] + np.uint32(i + 1)
    return x0, x1


def key_words(key):
    """The two uint32 words of each key, each of the key batch shape.

    ``key`` is a typed JAX key array or raw key data of shape (*B, 2).
    """
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    key = jnp.asarray(key, jnp.uint32)
    return key[..., 0], key[..., 1]


def uniform_noise(key, shape, counter=0):
    """U[-1, 1) numbers of ``shape + key batch shape``: one counter-based stream per key.

    Block ``j`` of ``counter`` is Threefry(key, (counter, j)); the top 23 bits
    of each word make an exactly representable float, so the draw is bitwise
    the same on every device and in every batch.
    """
    k0, k1 = key_words(key)
    n = int(np.prod(shape))
    n_blocks = -(-n // 2)
    batch = k0.shape
    c = jnp.broadcast_to(jnp.asarray(counter, jnp.uint32), batch)
    j = jnp.arange(n_blocks, dtype=jnp.uint32).reshape((n_blocks,) + (1,) * len(batch))
    a, b = threefry2x32(k0, k1, jnp.broadcast_to(c, (n_blocks,) + batch), j + jnp.zeros(batch, jnp.uint32))
    # The barrier materialises the draw once: otherwise XLA fuses the cipher
    # into every consumer of the noise and recomputes it there.
    bits = jax.lax.optimization_barrier(jnp.concatenate([a, b])[:n])
    one_two = jax.lax.bitcast_convert_type((bits >> np.uint32(9)) | np.uint32(0x3F800000), jnp.float32)
    return (2.0 * one_two - 3.0).reshape(tuple(shape) + batch)


def reset(params: Params, key, alpha, beta, distance) -> State:
    """Place the robots ``distance`` cm apart on the x axis, with orientations (alpha, beta).

    Each orientation is measured counter-clockwise from the line towards the
    partner (Fig. 2b), so alpha = beta gives both robots the same perception.
    """
    w = params.world
    noise = uniform_noise(key, (2,)) * (w.init_noise * w.noise_scale)
    a = jnp.asarray(alpha, jnp.float32) + noise[0]
    b = jnp.asarray(beta, jnp.float32) + noise[1]
    half = jnp.asarray(distance, jnp.float32) / 2.0
    batch = half.shape
    left = jnp.stack([-half, jnp.zeros_like(half)])
    pos = jnp.stack([left, -left])  # exact point symmetry: p_R = -p_L
    head = jnp.stack([jnp.stack([jnp.cos(a), jnp.sin(a)]), -jnp.stack([jnp.cos(b), jnp.sin(b)])])
    zero = jnp.zeros(batch, jnp.int32)
    return State(
        pos=pos,
        head=head,
        aperture=jnp.ones((2,) + batch, jnp.float32),
        ready=jnp.zeros((2,) + batch, bool),
        y=jnp.zeros((2, ctrnn.N_HIDDEN) + batch, jnp.float32),
        t=zero,
        n_collisions=zero,
        n_contacts=zero,
        gs_steps=zero,
        gripper=zero - 1,
        done=jnp.zeros(batch, bool),
    )


def with_firing(params: Params, state: State) -> State:
    """``state`` carrying its network's firing rates, so that each step computes them once, not twice.

    Bitwise the same trial; a loop sets this once before it and
    ``state._replace(firing=None)`` drops it after.
    """
    return state._replace(firing=ctrnn.firing(params.net, state.y))


def quantise(x, levels):
    """``x`` in [0, 1] rounded to ``levels`` equal steps; unchanged when ``levels`` is 0."""
    n = jnp.maximum(levels, 1.0)
    return jnp.where(levels > 0, jnp.round(x * n) / n, x)


def motor_commands(w: WorldParams, z, noise):
    """Z(o1), Z(o2) after motor noise (additive or relative), clipped to [0, 1], then quantised."""
    # Relative noise is the same draw scaled by Z; the sum keeps the baseline's
    # form z + u * m (bit for bit the same arithmetic when the switch is off).
    u = jnp.where(w.motor_noise_relative > 0, noise * z, noise)
    return quantise(jnp.clip(z + u * (w.motor_noise * w.noise_scale), 0.0, 1.0), w.motor_levels)


# The GS misses draw from counters t + 2**31, apart from the step noise's t.
GS_MISS_COUNTER = 2**31


def gs_misses(w: WorldParams, key, t, n_robots: int = 2):
    """(n_robots, *B) bool: where GS misses this step; drawn only when ``w.gs_miss_rate`` > 0.

    The draw is skipped otherwise (a scalar condition, so no cost in every
    other trial), which keeps the nominal sensors' results bit for bit.
    """
    batch = jnp.shape(t)

    def draw():
        u = uniform_noise(key, (n_robots,), jnp.asarray(t, jnp.uint32) + np.uint32(GS_MISS_COUNTER))
        return 0.5 * (u + 1.0) < w.gs_miss_rate

    return jax.lax.cond(w.gs_miss_rate > 0, draw, lambda: jnp.zeros((n_robots,) + batch, bool))


def perceive(w: WorldParams, state: State, noise, gs_missed=None):
    """The 11 network inputs of both robots, (2, 11, *B), GS, and the relative geometry.

    ``gs_missed`` (2, *B) bool, if given, blanks GS where it is True.
    """
    geometry = sensors.relative(state.pos, state.head)
    forward, left, distance, bearing = geometry
    cam = sensors.camera(
        distance,
        bearing,
        w.radius,
        w.camera_range,
        noise[:, 0] * (w.dist_noise * w.noise_scale),
        noise[:, 1] * (w.angle_noise * w.noise_scale),
        w.camera_distance_gain,
        w.camera_distance_bias,
    )
    cam = quantise(cam, w.camera_levels)
    gs = sensors.optical_barrier(distance - 2.0 * w.radius, bearing, w.gs_range, w.gs_half_angle)
    if gs_missed is not None:
        gs = gs & ~gs_missed
    gg = state.gripper == jnp.arange(2).reshape((2,) + (1,) * state.gripper.ndim)
    inputs = jnp.concatenate(
        [state.aperture[:, None], gg[:, None].astype(jnp.float32), cam, gs[:, None].astype(jnp.float32)],
        axis=1,
    )
    return inputs, gs, geometry


def move(w: WorldParams, pos, head, z_left, z_right):
    """Differential drive: wheel speeds from Z(o) in [0, 1] to [-3.2, 3.2] cm/s."""
    v_left = (2.0 * z_left - 1.0) * w.max_speed
    v_right = (2.0 * z_right - 1.0) * w.max_speed
    speed = 0.5 * (v_left + v_right)
    turn = (v_right - v_left) / w.wheel_base * w.dt
    new_pos = pos + (speed * w.dt)[:, None] * head
    c, s = materialise((jnp.cos(turn), jnp.sin(turn)))  # else computed once per output component
    hx = c * head[:, 0] - s * head[:, 1]
    hy = s * head[:, 0] + c * head[:, 1]
    norm = jnp.sqrt(hx * hx + hy * hy)
    return new_pos, jnp.stack([hx / norm, hy / norm], axis=1)


def gripper_aperture(w: WorldParams, aperture, command):
    """The aperture after one step of the gripper command Z(o3): closes above 0.75, opens below 0.25."""
    closing = command > 0.75
    opening = command < 0.25
    aperture = aperture - w.gripper_rate * closing.astype(jnp.float32) + w.gripper_rate * opening.astype(jnp.float32)
    # Snap the ends: in float32 five steps of 0.2 leave 3e-8, which would
    # cost a sixth step to close (or open) fully.
    return jnp.where(aperture < 1e-6, 0.0, jnp.where(aperture > 1.0 - 1e-6, 1.0, aperture))


def in_socket(w: WorldParams, distance, bearing):
    """(2, *B) bool: each robot's gripper socket holds its partner's turret at an accepted angle."""
    return sensors.in_socket(distance - 2.0 * w.radius, bearing, w.socket_gap, w.impact_max, w.gripper_half_width)


def collisions(w: WorldParams, ready, aperture_before, aperture, geometry):
    """The collision manager's verdict on one pair of robots in a proposed configuration.

    ``geometry`` is ``sensors.relative`` of the proposal, ``ready`` and
    ``aperture_before`` (2, *B) the pair's state at the start of the step,
    ``aperture`` the proposed apertures.  Returns (penalised, contact,
    revert, claws), each of the batch shape: a penalised collision, an
    accepted grasping contact, whether both robots revert their step, and
    whether claws hit (the apertures revert too).
    """
    forward, left, distance, bearing = geometry
    socket = in_socket(w, distance, bearing)
    # Claws closing around a turret that entered the open gripper are the grasp itself.
    wrapping = socket & (ready | (aperture_before >= 1.0))
    claws = sensors.claws_hit(forward, left, aperture, w.radius, w.claw_length, w.claw_base_angle) & ~wrapping
    claws = jnp.any(claws, axis=0)
    bodies = distance[0] < 2.0 * w.radius  # both entries are the same distance
    # A turret-turret contact is the accepted grasping manoeuvre when it is one
    # robot's socket meeting the other's turret at |impact angle| <= 10 deg.
    accepted = jnp.any(socket, axis=0)
    penalised = (bodies & ~accepted) | claws
    contact = bodies & accepted & ~claws
    return penalised, contact, bodies | claws, claws


def step(params: Params, state: State, key):
    """Advance one 0.2 s cycle: perceive, think, act, resolve collisions and grips.

    The step's noise is drawn from (key, state.t), so one key per trial can
    serve the whole trial; a fresh key per step works as well.
    """
    w = params.world
    noise = uniform_noise(key, (2, 4), state.t)
    inputs, gs, before = perceive(w, state, noise, gs_misses(w, key, state.t))
    inputs = materialise(inputs)  # else recomputed per hidden neuron inside the network
    # The barriers below do not stop XLA's CPU fusion from recomputing a value
    # in each consumer (materialise does); they are kept because removing
    # them moves kernel boundaries, which can change how results round.
    network = jax.lax.optimization_barrier(ctrnn.step(params.net, state.y, inputs, w.dt, state.firing))
    y, outputs = network[:2]
    firing = None if state.firing is None else network[2]

    motor = motor_commands(w, outputs[:, :2], noise[:, 2:4])
    aperture = gripper_aperture(w, state.aperture, outputs[:, 2])
    pos, head = jax.lax.optimization_barrier(move(w, state.pos, state.head, motor[:, 0], motor[:, 1]))

    # Collision manager on the proposed configuration.
    after = sensors.relative(pos, head)
    penalised, contact, revert, claws = collisions(w, state.ready, state.aperture, aperture, after)
    pos = jnp.where(revert, state.pos, pos)
    head = jnp.where(revert, state.head, head)
    aperture = jnp.where(revert & claws, state.aperture, aperture)

    # Grip: the partner is in the socket of a gripper that was open when it
    # arrived, and the claws have now closed around it.
    # After a revert the geometry is the one perceived at the start of the step.
    distance, bearing = (jnp.where(revert, b, a) for a, b in zip(after[2:], before[2:]))
    ready = in_socket(w, distance, bearing) & (state.ready | (state.aperture >= 1.0))
    grips = ready & (aperture <= 0.0)
    gripper = jnp.where(grips[0], 0, jnp.where(grips[1], 1, -1)).astype(jnp.int32)

    n_collisions = state.n_collisions + penalised.astype(jnp.int32)
    t = state.t + 1
    done = (gripper >= 0) | (n_collisions >= w.max_collisions) | (t >= w.max_steps)
    new_state = State(
        pos=pos,
        head=head,
        aperture=aperture,
        ready=ready,
        y=y,
        t=t,
        n_collisions=n_collisions,
        n_contacts=state.n_contacts + contact.astype(jnp.int32),
        gs_steps=state.gs_steps + jnp.any(gs, axis=0).astype(jnp.int32),
        gripper=gripper,
        done=done,
        firing=firing,
    )
    return new_state, StepInfo(inputs=inputs, outputs=outputs, collision=penalised, contact=contact)


def distance_between(state: State):
    """d_rr: centre-to-centre distance, cm."""
    rel = state.pos[1] - state.pos[0]  # (2, *B)
    return jnp.sqrt(rel[0] * rel[0] + rel[1] * rel[1])
