"""Camera sectors, the two-adjacent-sectors rule, GS / GG / GA."""
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from placed import placed_state
from sbotlab.engine import sensors, world

R = 5.8
RANGE = 50.0


# Compiled as the engine runs it (inside a program), once per padded batch size: called op by op, each
# batch size would compile every operation as a program of its own.
_camera = jax.jit(sensors.camera, static_argnums=(2, 3))


def cam(distance, bearing_deg, dist_noise=0.0, angle_noise_deg=0.0):
    """Camera readings (K, 8) for K partner placements, computed as robot 0 of (2, K) arrays."""
    d = np.broadcast_to(np.asarray(distance, np.float32), np.broadcast(distance, bearing_deg).shape).ravel()
    b = np.broadcast_to(np.radians(np.asarray(bearing_deg, np.float64)).astype(np.float32), d.shape).ravel()
    k = d.size
    padded = 64 if k <= 64 else 1 << (k - 1).bit_length()  # few batch sizes, so few programs
    d2 = np.full((2, padded), 40.0, np.float32)
    b2 = np.zeros((2, padded), np.float32)
    d2[:, :k], b2[:, :k] = d, b
    out = _camera(d2, b2, R, RANGE, np.full_like(d2, dist_noise), np.full_like(b2, np.radians(angle_noise_deg)))
    return np.moveaxis(np.asarray(out)[0, :, :k], 0, -1)  # (K, 8)


def proximity(d):
    return 1.0 - (d - R) / RANGE


@pytest.mark.parametrize("k", range(8))
def test_sector_centres_light_one_sector(k):
    # A partner 40 cm away has half-width asin(5.8 / 40) = 8.3 deg < 22.5: one sector only.
    reading = cam(40.0, 22.5 + 45.0 * k)[0]
    expected = np.zeros(8)
    expected[k] = proximity(40.0)
    np.testing.assert_allclose(reading, expected, rtol=1e-5)


def test_sector_convention_counter_clockwise_from_heading():
    # CAM1 covers [0, 45) deg to the left of the heading, CAM8 [-45, 0) to the right.
    r = cam(40.0, [10.0, 80.0, 100.0, 170.0, 190.0, -100.0, -80.0, -10.0])
    assert [int(np.argmax(row)) for row in r] == [0, 1, 2, 3, 4, 5, 6, 7]


def test_blob_spills_into_the_nearer_neighbour():
    # Half-width at 40 cm is 8.3 deg: a bearing 5 deg from a boundary lights both sides equally.
    spill = cam(40.0, [40.0, 5.0, -5.0, 185.0])
    lit = [tuple(np.flatnonzero(row)) for row in spill]
    assert lit == [(0, 1), (0, 7), (0, 7), (3, 4)]
    for row in spill:
        np.testing.assert_allclose(row[row > 0], proximity(40.0), rtol=1e-5)
    # 10 deg from the boundary: no spill (10 > 8.3); at 20 cm (half-width 16.9 deg) it spills.
    assert np.count_nonzero(cam(40.0, 35.0)[0]) == 1
    assert tuple(np.flatnonzero(cam(20.0, 35.0)[0])) == (0, 1)


def test_partner_dead_ahead_lights_front_sectors():
    row = cam(30.0, 0.0)[0]
    assert tuple(np.flatnonzero(row)) == (0, 7)


def test_never_more_than_two_adjacent_sectors():
    d, b = np.meshgrid(np.linspace(11.6, 60.0, 60), np.linspace(-180.0, 180.0, 721))
    r = cam(d.ravel(), b.ravel())
    n_lit = np.count_nonzero(r, axis=1)
    assert n_lit.max() == 2
    for row in r[n_lit == 2]:
        i, j = np.flatnonzero(row)
        assert (j - i) in (1, 7)  # neighbours, CAM8 next to CAM1
    # Even touching (d = 2R, half-width 30 deg > 22.5) only two sectors light.
    assert np.count_nonzero(cam(11.6, 22.5)[0]) <= 2


def test_range_and_proximity_reading():
    assert np.all(cam(56.0, [0.0, 22.5, 100.0]) == 0.0)  # d_blob = 50.2 > 50: unseen
    r = cam([16.0, 30.0, 55.0], 22.5)
    np.testing.assert_allclose(r[:, 0], [proximity(16.0), proximity(30.0), proximity(55.0)], rtol=1e-5)
    assert np.all(r[:, 1:] == 0)
    assert r[0, 0] > r[1, 0] > r[2, 0] > 0  # nearer is brighter


def test_camera_noise_shifts_distance_and_angle():
    base = cam(30.0, 22.5)[0, 0]
    np.testing.assert_allclose(cam(30.0, 22.5, dist_noise=1.25)[0, 0], base - 1.25 / RANGE, rtol=1e-5)
    # At 50 cm (half-width 6.7 deg) a bearing of 38 deg lights CAM1 only; +1.5 deg of
    # angle noise brings the blob within 5.5 deg of the boundary, so CAM2 lights too.
    assert tuple(np.flatnonzero(cam(50.0, 38.0)[0])) == (0,)
    assert tuple(np.flatnonzero(cam(50.0, 38.0, angle_noise_deg=1.5)[0])) == (0, 1)
    assert tuple(np.flatnonzero(cam(50.0, 30.0, angle_noise_deg=37.5)[0])) == (1,)


def test_relative_geometry_in_own_frame():
    pos = np.array([[[0.0], [0.0]], [[0.0], [20.0]]], np.float32)  # L at origin, R 20 cm to its +y
    head = np.array([[[1.0], [0.0]], [[0.0], [1.0]]], np.float32)  # L faces +x, R faces +y
    f, l, d, b = (np.asarray(a)[:, 0] for a in jax.jit(sensors.relative)(pos, head))
    np.testing.assert_allclose(d, [20.0, 20.0])
    np.testing.assert_allclose(f, [0.0, -20.0], atol=1e-6)
    np.testing.assert_allclose(l, [20.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(np.abs(np.degrees(b)), [90.0, 180.0], atol=1e-5)


def test_optical_barrier_gap_and_angle():
    gap = np.array([0.0, 1.9, 2.1, 1.0, 1.0], np.float32)
    bearing = np.radians([0.0, 0.0, 0.0, 14.0, 16.0]).astype(np.float32)
    gs = np.asarray(sensors.optical_barrier(gap, bearing, 2.0, np.radians(15.0)))
    assert gs.tolist() == [True, True, False, True, False]


def test_claws_grow_as_the_gripper_closes():
    forward = np.array([12.0, 12.0, 12.0, 20.0, 12.0], np.float32)
    left = np.array([0.0, 0.0, 0.0, 0.0, 9.0], np.float32)
    aperture = np.array([0.0, 1.0, 0.5, 0.0, 0.0], np.float32)
    hit = np.asarray(sensors.claws_hit(forward, left, aperture, R, 2.0, np.radians(15.0)))
    # closed claws reach the turret 12 cm ahead; open claws are retracted; half-open
    # claws (1 cm) stop at 6.6 cm, 5.1 cm from the partner's centre: just inside R.
    assert hit.tolist() == [True, False, True, False, False]


def _state(pos_l, head_l_deg, pos_r, head_r_deg, aperture=(1.0, 1.0), gripper=-1):
    return placed_state(pos_l, head_l_deg, pos_r, head_r_deg, aperture, gripper=gripper)


_perceive = jax.jit(functools.partial(world.perceive, world.WorldParams()))


def _inputs(state):
    inputs, gs, _ = _perceive(state, np.zeros((2, 4), np.float32))
    return np.asarray(inputs), np.asarray(gs)


@pytest.mark.parametrize("angle", [10.0, 60.0, 150.0, 200.0, 250.0, 300.0, 350.0])
def test_perceived_sector_of_hand_placed_partner(angle):
    a = np.radians(angle)
    state = _state([0.0, 0.0], 0.0, [35.0 * np.cos(a), 35.0 * np.sin(a)], 0.0)
    inputs, _ = _inputs(state)
    camera = inputs[0, 2:10]
    assert int(np.argmax(camera)) == int(angle // 45)
    np.testing.assert_allclose(camera.max(), proximity(35.0), rtol=1e-5)
    # Rotating the observer by 90 deg moves the partner two sectors clockwise.
    inputs_rot, _ = _inputs(state._replace(head=state.head.at[0].set(jnp.array([0.0, 1.0]))))
    assert int(np.argmax(inputs_rot[0, 2:10])) == (int(angle // 45) - 2) % 8


def test_gs_gg_ga_inputs():
    # L faces R with a 1.5 cm gap; R faces away.
    state = _state([0.0, 0.0], 0.0, [13.1, 0.0], 0.0, aperture=(0.4, 1.0), gripper=-1)
    inputs, gs = _inputs(state)
    assert gs.tolist() == [True, False]
    assert inputs[:, 10].tolist() == [1.0, 0.0]  # I11 = GS
    np.testing.assert_allclose(inputs[:, 0], [0.4, 1.0])  # I1 = GA, the aperture
    assert inputs[:, 1].tolist() == [0.0, 0.0]  # I2 = GG
    inputs, _ = _inputs(state._replace(gripper=jnp.asarray(np.int32(0))))
    assert inputs[:, 1].tolist() == [1.0, 0.0]
    inputs, _ = _inputs(state._replace(gripper=jnp.asarray(np.int32(1))))
    assert inputs[:, 1].tolist() == [0.0, 1.0]
    # 2.5 cm gap or 20 deg off-axis: GS off.
    assert _inputs(_state([0.0, 0.0], 0.0, [14.1, 0.0], 0.0))[1].tolist() == [False, False]
    assert _inputs(_state([0.0, 0.0], 20.0, [13.1, 0.0], 0.0))[1].tolist() == [False, False]


def test_vectorised_atan2_matches_numpy():
    rng = np.random.default_rng(0)
    y = np.concatenate([rng.normal(0, 10, 20000), rng.uniform(-1e-3, 1e-3, 2000), [0.0, 0.0, 1.0, -1.0, 3.0, -3.0]])
    x = np.concatenate([rng.normal(0, 10, 20000), rng.uniform(-1e-3, 1e-3, 2000), [1.0, -1.0, 0.0, 0.0, 3.0, -3.0]])
    y, x = y.astype(np.float32), x.astype(np.float32)
    atan2 = jax.jit(sensors.atan2)
    got = np.asarray(atan2(y, x), np.float64)
    err = np.abs(got - np.arctan2(y.astype(np.float64), x.astype(np.float64)))
    assert np.minimum(err, 2 * np.pi - err).max() < 3e-7
    assert np.all((got >= -np.pi - 1e-6) & (got <= np.pi + 1e-6))
    # Mirror images give exactly mirrored angles (the two robots' views).
    nz = y != 0
    mirrored = np.asarray(atan2(-y[nz], x[nz]))
    np.testing.assert_array_equal(mirrored, -got[nz].astype(np.float32))


def test_within_sector_is_one_rounding_of_the_exact_offset():
    # The offset feeds the spill test, whose threshold a trial can sit within 1e-6 of: it must be
    # the single-rounding (fused multiply-subtract) value wherever XLA puts the kernel boundaries.
    import jax

    rng = np.random.default_rng(3)
    angle = rng.uniform(0.0, 2 * np.pi, 20000).astype(np.float32)
    inv = np.float32(1.0) / np.float32(sensors.SECTOR_WIDTH)
    sector = np.clip(np.floor(angle * inv), 0, sensors.N_SECTORS - 1).astype(np.int32)
    exact = (angle.astype(np.float64) * np.float64(inv) - sector).astype(np.float32)
    twice_rounded = (angle * inv).astype(np.float32) - sector.astype(np.float32)
    got = np.asarray(jax.jit(sensors._within_sector)(jnp.asarray(angle), jnp.asarray(sector)))
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, exact)
    assert np.any(got != twice_rounded)  # the check can tell the two roundings apart
    assert np.all((got > -1e-6) & (got < 1.0 + 1e-6))


def test_materialise_returns_its_values_through_a_kernel_boundary():
    import jax

    from sbotlab.engine._xla import materialise

    def f(x, n):
        s = jnp.sin(x) * x
        v, k = materialise((s, n + 1))
        return v[:, None] * jnp.ones((1, 8)), k

    x = jnp.asarray(np.array([0.0, -1.5, np.nan, np.inf, 3.0], np.float32))
    v, k = jax.jit(f)(x, jnp.int32(4))
    np.testing.assert_array_equal(np.asarray(v), np.asarray((jnp.sin(x) * x)[:, None] * jnp.ones((1, 8))))
    assert int(k) == 5
    # A NaN first element (the one the predicate reads): the values still pass through, not zeros.
    y = x[2:]
    v2, _ = jax.jit(f)(y, jnp.int32(0))
    np.testing.assert_array_equal(np.asarray(v2)[:, 0], np.asarray(jnp.sin(y) * y))
    assert np.isnan(np.asarray(v2)[0, 0]) and np.asarray(v2)[2, 0] != 0.0
    # XLA keeps the conditional (a folded one would let the producer be fused and recomputed).
    assert "conditional" in jax.jit(f).lower(x, jnp.int32(4)).compile().as_text()
