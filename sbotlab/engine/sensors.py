"""Sensors of section 3: the 8-sector camera and the gripper's GS / GG / GA.

Every function works on one robot's view of its partner, expressed in the
robot's own frame (forward, left), so the two robots of a trial run exactly
the same arithmetic.  That is what keeps a symmetric start (alpha = beta,
no noise) bitwise symmetric.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from sbotlab.engine._xla import materialise

N_SECTORS = 8
SECTOR_WIDTH = 2.0 * jnp.pi / N_SECTORS
TWO_PI = 2.0 * jnp.pi


_TAN_PI_8 = 0.41421356237309503


def atan2(y, x):
    """arctan2(y, x) in [-pi, pi] from +, *, / and selects only (Cephes atanf polynomial).

    XLA's CPU arctan2 is a scalar library call (about 27 ns per element here);
    this vectorises, and is within 3e-7 rad of the exact value.
    """
    ax, ay = jnp.abs(x), jnp.abs(y)
    hi, lo = jnp.maximum(ax, ay), jnp.minimum(ax, ay)
    a = jnp.where(hi > 0, lo / jnp.where(hi > 0, hi, 1.0), 0.0)  # in [0, 1]
    reduce = a > _TAN_PI_8
    t = jnp.where(reduce, (a - 1.0) / (a + 1.0), a)  # |t| <= tan(pi / 8)
    z = t * t
    poly = (((8.05374449538e-2 * z - 1.38776856032e-1) * z + 1.99777106478e-1) * z - 3.33329491539e-1) * z * t + t
    r = jnp.where(reduce, poly + np.float32(np.pi / 4), poly)
    r = jnp.where(ay > ax, np.float32(np.pi / 2) - r, r)
    r = jnp.where(x < 0, np.float32(np.pi) - r, r)
    return jnp.where(y < 0, -r, r)


def relative(pos, head):
    """Each robot's view of its partner: (forward, left, distance, bearing).

    pos, head: (2, 2, *batch) arrays (robot, xy, ...); head holds unit vectors.
    Results are (2, *batch).
    bearing is in (-pi, pi], 0 = straight ahead, positive = to the left.
    """
    rel = pos[::-1] - pos
    forward = head[:, 0] * rel[:, 0] + head[:, 1] * rel[:, 1]
    left = head[:, 0] * rel[:, 1] - head[:, 1] * rel[:, 0]
    distance = jnp.sqrt(rel[:, 0] * rel[:, 0] + rel[:, 1] * rel[:, 1])
    bearing = atan2(left, forward)
    # Materialise once: XLA would otherwise fuse (recompute) this chain into
    # every consumer of the geometry.
    return jax.lax.optimization_barrier((forward, left, distance, bearing))


# XLA's CPU code divides by the sector width as a multiply by this reciprocal.
_INV_SECTOR_WIDTH = np.float32(1.0) / np.float32(SECTOR_WIDTH)


def _within_sector(angle, sector):
    """angle * (1 / sector width) - sector, rounded once (a fused multiply-subtract).

    XLA's CPU code fused this multiply-subtract when the camera was computed
    inside the network's kernel; written out, the result no longer depends on
    how XLA splits the step into kernels.  Exact in float64: the product of
    two float32 numbers has at most 48 significant bits and the difference
    lies within (-1, 1.01), so the only rounding is the final one to float32.
    """
    with jax.enable_x64(True):
        exact = angle.astype(jnp.float64) * np.float64(_INV_SECTOR_WIDTH) - sector.astype(jnp.float64)
        return exact.astype(jnp.float32)


def camera(distance, bearing, radius, camera_range, dist_noise, angle_noise, distance_gain=1.0, distance_bias=0.0):
    """The 8 normalised camera readings for each robot, shape (2, 8, *batch).

    The partner is a blob of angular half-width asin(R / d).  It lights the
    sector holding its (noisy) bearing and, if the blob reaches across the
    nearer sector boundary, the neighbour on that side: never more than two
    adjacent sectors.  Sector k covers bearings [k * 45, (k + 1) * 45) degrees,
    counter-clockwise from the heading, so a partner dead ahead sits on the
    boundary between CAM_1 (front left) and CAM_8 (front right).

    The reading is the proximity 1 - d_blob / range of the nearest point of the
    partner's LED ring (d_blob = gain (d - R) + bias, plus distance noise); 0
    when unseen.  With gain 1 and bias 0 (the nominal camera) the arithmetic is
    exactly d - R + noise.
    """
    d_blob = (distance - radius) * distance_gain + distance_bias + dist_noise
    seen = d_blob <= camera_range
    reading = jnp.where(seen, jnp.clip(1.0 - d_blob / camera_range, 0.0, 1.0), 0.0)

    # Wrap into [0, 2 pi) with selects (jnp.mod is a slow call on the CPU);
    # exact for angle noise below 180 degrees.
    angle = bearing + angle_noise
    angle = jnp.where(angle < 0, angle + TWO_PI, angle)
    angle = jnp.where(angle >= TWO_PI, angle - TWO_PI, angle)
    position = angle / SECTOR_WIDTH
    sector = jnp.clip(jnp.floor(position), 0, N_SECTORS - 1).astype(jnp.int32)
    within = _within_sector(angle, sector)  # in [0, 1)
    lower_side = within < 0.5
    neighbour = jnp.where(lower_side, sector - 1, sector + 1) % N_SECTORS
    to_boundary = jnp.where(lower_side, within, 1.0 - within) * SECTOR_WIDTH
    # to_boundary < asin(R / d), the blob's half-width, written without asin
    # (a slow scalar call): to_boundary <= 22.5 deg, where sin is monotonic.
    spills = jnp.sin(to_boundary) * distance < radius
    # Computed once: fused into the one-hot below, the chain (sin included) would run once per sector.
    reading, sector, neighbour, spills = materialise((reading, sector, neighbour, spills))

    # Arrays are (robot, *batch); the sector axis goes second.
    idx = jnp.arange(N_SECTORS).reshape((1, N_SECTORS) + (1,) * (sector.ndim - 1))
    main = (idx == sector[:, None]).astype(distance.dtype)
    side = ((idx == neighbour[:, None]) & spills[:, None]).astype(distance.dtype)
    return reading[:, None] * (main + side)


def optical_barrier(gap, bearing, gs_range, gs_half_angle):
    """GS: the partner's turret is between the claws (just ahead, within the mouth)."""
    return (gap <= gs_range) & (jnp.abs(bearing) <= gs_half_angle)


def in_socket(gap, bearing, socket_gap, impact_max, gripper_half_width):
    """Partner's turret sits against this robot's gripper socket at an accepted angle.

    |impact angle| <= impact_max for this robot, and this robot is not meeting
    the partner's own gripper (the partner does not face it within
    gripper_half_width): socket on turret, not gripper on gripper.
    """
    facing = jnp.abs(bearing) <= impact_max
    partner_gripper_towards_me = jnp.abs(bearing[::-1]) <= gripper_half_width
    return (gap <= socket_gap) & facing & ~partner_gripper_towards_me


def claws_hit(forward, left, aperture, radius, claw_length, claw_base_angle):
    """Do this robot's claws overlap the partner's turret?  shape (2, *batch).

    Each claw is a segment that grows straight ahead from the body perimeter
    at +-claw_base_angle, of length claw_length * (1 - aperture): fully
    retracted when the gripper is open (aperture 1).
    """
    x0 = radius * jnp.cos(claw_base_angle)
    x1 = x0 + claw_length * (1.0 - aperture)
    lateral = radius * jnp.sin(claw_base_angle)
    dx = jnp.clip(forward, x0, x1) - forward
    out = claw_length * (1.0 - aperture) > 0.0
    hit = jnp.zeros_like(out)
    for side in (-1.0, 1.0):
        dy = side * lateral - left
        hit = hit | (dx * dx + dy * dy < radius * radius)
    return hit & out
