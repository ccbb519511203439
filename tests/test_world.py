"""World dynamics with hand-built controllers: motors, collisions, the +-10 deg exemption, grips."""
import numpy as np
import pytest
import jax
import jax.numpy as jnp

from placed import placed_state
from sbotlab.engine import ctrnn, evaluate, world

GA, GG, CAM1, CAM8, GS = 0, 1, 2, 9, 10
BIG = 50.0
STEP_CM = 3.2 * 0.2  # full speed for one step


def net(**fields):
    base = dict(
        w_in=np.zeros((11, 10)), w_rec=np.zeros((10, 10)), w_out=np.zeros((10, 3)),
        tau=np.full(10, 0.2), bias=np.zeros(10), out_bias=np.zeros(3),
    )
    base.update(fields)
    return ctrnn.Params(**{k: np.asarray(v, np.float32) for k, v in base.items()})


def constant(left, right, grip=0.5):
    """A controller whose outputs Z(o) are constant: zero weights, output biases logit(z)."""
    logit = lambda z: BIG if z >= 1 else (-BIG if z <= 0 else np.log(z / (1 - z)))
    return net(out_bias=[logit(left), logit(right), logit(grip)])


def gs_seeker(grip_out_bias=0.0):
    """Drives straight at full speed while GS is on, stands still otherwise; gripper held."""
    w_in = np.zeros((11, 10))
    w_in[GS, 0] = BIG
    w_out = np.zeros((10, 3))
    w_out[0, :2] = BIG
    bias = np.zeros(10)
    bias[0] = -BIG / 2
    return net(w_in=w_in, w_out=w_out, bias=bias, out_bias=[0.0, 0.0, grip_out_bias])


def gripper_controller():
    """Drives at the partner seen ahead (CAM1 / CAM8); closes the gripper once GS has been on ~6 steps."""
    w_in = np.zeros((11, 10))
    w_in[CAM1, 0] = w_in[CAM8, 0] = BIG
    w_in[GS, 1] = BIG
    w_out = np.zeros((10, 3))
    w_out[0, :2] = BIG
    w_out[1, 2] = BIG
    tau = np.full(10, 0.2)
    tau[1] = 2.0  # neuron 2 integrates GS: a timer
    bias = np.zeros(10)
    bias[:2] = -BIG / 2
    return net(w_in=w_in, w_out=w_out, tau=tau, bias=bias)


def state(pos_l, head_l_deg, pos_r, head_r_deg, aperture=(1.0, 1.0), ready=(False, False)):
    return placed_state(pos_l, head_l_deg, pos_r, head_r_deg, aperture, ready=ready)


_step = jax.jit(world.step)


def step(controller, s, noise_scale=0.0, key=(0, 0), **overrides):
    w = world.WorldParams(noise_scale=noise_scale, **overrides)
    w = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), w)
    new, info = _step(world.Params(net=controller, world=w), s, jnp.asarray(np.array(key, np.uint32)))
    return jax.tree.map(np.asarray, new), jax.tree.map(np.asarray, info)


# ------------------------------------------------------------------ motors


@pytest.mark.parametrize("z, speed", [(1.0, 3.2), (0.0, -3.2), (0.5, 0.0), (0.75, 1.6), (0.25, -1.6)])
def test_motor_scaling_straight(z, speed):
    s = state([-20.0, 0.0], 90.0, [20.0, 0.0], 90.0)
    new, info = step(constant(z, z), s)
    np.testing.assert_allclose(new.pos[:, 1], speed * 0.2, atol=1e-5)
    np.testing.assert_allclose(new.pos[:, 0], [-20.0, 20.0], atol=1e-5)
    np.testing.assert_allclose(new.head, np.asarray(s.head), atol=1e-6)
    np.testing.assert_allclose(info.outputs[:, :2], z, atol=1e-6)
    assert new.n_collisions == 0 and new.t == 1


def test_motor_scaling_turn_on_the_spot():
    s = state([-20.0, 0.0], 0.0, [20.0, 0.0], 180.0)
    new, _ = step(constant(0.0, 1.0), s)
    np.testing.assert_allclose(new.pos, np.asarray(s.pos), atol=1e-6)
    turn = 6.4 / 8.8 * 0.2  # (v_r - v_l) / wheel base * dt, counter-clockwise
    heading = np.arctan2(new.head[:, 1], new.head[:, 0])
    np.testing.assert_allclose(heading, [turn, np.pi + turn - 2 * np.pi], atol=1e-5)
    np.testing.assert_allclose(np.hypot(new.head[:, 0], new.head[:, 1]), 1.0, atol=1e-6)


def test_motor_noise_bounds():
    # Z(o) = 0.5 on both wheels: only the +-0.1 motor noise moves the robots.
    g = ctrnn.encode(constant(0.5, 0.5))
    trials = evaluate.make_trials(7, [[0.0, 0.0], [np.pi / 2, np.pi]], 16)
    rec = evaluate.record(g, trials, noise_scale=1.0)
    assert rec.active.all() and (rec.n_collisions == 0).all()
    step_len = np.hypot(*np.moveaxis(np.diff(rec.pos.values, axis=1), -1, 0))
    bound = 0.1 * 2 * 3.2 * 0.2  # |speed| <= 0.64 cm/s
    assert step_len.max() <= bound + 1e-5
    assert step_len.max() > 0.8 * bound  # the noise is really there
    dh = np.abs((np.diff(rec.heading.values, axis=1) + 180.0) % 360.0 - 180.0)
    turn_bound = np.degrees(2 * 0.64 / 8.8 * 0.2)
    assert dh.max() <= turn_bound + 1e-3 and dh.max() > 0.7 * turn_bound
    # Without noise, nothing moves.
    rec0 = evaluate.record(g, trials, noise_scale=0.0)
    assert np.all(rec0.pos.values == rec0.pos.values[:, :1])


def test_initial_orientation_and_camera_noise_bounds():
    g = ctrnn.encode(constant(0.5, 0.5))
    trials = evaluate.make_trials(8, [[0.0, np.pi / 2]], 64)
    rec = evaluate.record(g, trials, noise_scale=1.0, world_overrides={"motor_noise": 0.0})
    h0 = rec.heading.isel(step=0).values  # world frame: L faces +x at alpha = 0, R faces L at beta = 0
    dev_l = (h0[:, 0] - 0.0 + 180) % 360 - 180
    dev_r = (h0[:, 1] - (180.0 + 90.0) + 180) % 360 - 180
    for dev in (dev_l, dev_r):
        assert np.abs(dev).max() <= 5.0 + 1e-4 and np.abs(dev).max() > 4.0
    d = np.hypot(*np.moveaxis(rec.pos.values[:, :, 1] - rec.pos.values[:, :, 0], -1, 0))
    reading = rec.inputs.sel(input=[f"CAM{i}" for i in range(1, 9)]).max("input").values  # (trial, step, robot)
    clean = 1.0 - (d - 5.8) / 50.0
    err = reading - clean[:, :, None]
    assert np.abs(err).max() <= 1.25 / 50 + 1e-5 and np.abs(err).max() > 0.9 * 1.25 / 50
    np.testing.assert_allclose(rec.distance.values, d[:, 0], atol=1e-4)
    assert np.all((rec.distance >= 25) & (rec.distance <= 30))


# -------------------------------------------------------------- collisions


def test_head_on_collision_is_penalised_and_reverted():
    s = state([-6.1, 0.0], 0.0, [6.1, 0.0], 180.0)  # facing each other, gap 0.6 cm
    new, info = step(constant(1.0, 1.0), s)
    assert bool(info.collision) and not bool(info.contact)
    assert new.n_collisions == 1 and new.n_contacts == 0
    np.testing.assert_array_equal(new.pos, np.asarray(s.pos))
    np.testing.assert_array_equal(new.head, np.asarray(s.head))
    # Far apart: no collision.
    new, info = step(constant(1.0, 1.0), state([-10.0, 0.0], 0.0, [10.0, 0.0], 180.0))
    assert not bool(info.collision) and new.n_collisions == 0


@pytest.mark.parametrize("angle, accepted", [(0.0, True), (5.0, True), (-5.0, True), (9.0, True), (12.0, False), (-12.0, False)])
def test_impact_angle_exemption(angle, accepted):
    # L's socket meets R's turret (R faces away) with a gap of 0.3 cm; L drives in at `angle`.
    s = state([0.0, 0.0], angle, [11.9, 0.0], 0.0)
    new, info = step(gs_seeker(), s)
    assert info.inputs[0, GS] == 1.0 and info.outputs[0, 0] > 0.99  # L drives forward
    assert bool(info.collision) is (not accepted)
    assert bool(info.contact) is accepted
    assert new.n_collisions == (0 if accepted else 1)
    assert new.n_contacts == (1 if accepted else 0)
    np.testing.assert_array_equal(new.pos, np.asarray(s.pos))  # reverted either way
    assert bool(new.ready[0]) is accepted  # socket holds the partner with the gripper open


def test_socket_against_partner_gripper_is_not_accepted():
    # Facing each other, gripper against gripper: not the accepted manoeuvre.
    s = state([0.0, 0.0], 0.0, [11.9, 0.0], 180.0)
    new, info = step(constant(1.0, 1.0), s)
    assert bool(info.collision) and new.n_collisions == 1


def test_claw_collision_reverts_aperture():
    # Gap 1.3 cm: the closing claws (0.8 -> 1.2 cm) reach R while L moves 0.64 cm in.
    s = state([0.0, 0.0], 0.0, [12.9, 0.0], 0.0, aperture=(0.6, 1.0))
    new, info = step(gs_seeker(grip_out_bias=BIG), s)
    assert bool(info.collision) and new.n_collisions == 1
    np.testing.assert_array_equal(new.pos, np.asarray(s.pos))
    np.testing.assert_allclose(new.aperture, [0.6, 1.0])
    # The same claws closing around a partner that entered the open gripper are the grasp itself.
    new, info = step(gs_seeker(grip_out_bias=BIG), s._replace(ready=jnp.asarray([True, False])))
    assert not bool(info.collision) and new.n_collisions == 0
    np.testing.assert_allclose(new.aperture, [0.4, 0.8], atol=1e-6)  # both robots got the close command
    np.testing.assert_allclose(new.pos[0], [STEP_CM, 0.0], atol=1e-5)


def test_gripper_rate_and_command_thresholds():
    s = state([-20.0, 0.0], 0.0, [20.0, 0.0], 180.0, aperture=(0.6, 0.6))
    for z, expected in [(0.9, 0.4), (0.76, 0.4), (0.74, 0.6), (0.26, 0.6), (0.24, 0.8), (0.1, 0.8)]:
        new, _ = step(constant(0.5, 0.5, grip=z), s)
        np.testing.assert_allclose(new.aperture, expected, atol=1e-6)
    new, _ = step(constant(0.5, 0.5, grip=0.0), s._replace(aperture=jnp.asarray([1.0, 0.1], jnp.float32)))
    np.testing.assert_allclose(new.aperture, [1.0, 0.3], atol=1e-6)  # clipped to [0, 1]
    # Five steps close a fully open gripper exactly, and five open it again.
    a = s._replace(aperture=jnp.asarray([1.0, 1.0], jnp.float32))
    for command, end in ((1.0, 0.0), (0.0, 1.0)):
        for _ in range(5):
            a, _ = step(constant(0.5, 0.5, grip=command), a)
            a = a._replace(t=np.int32(0))
        assert a.aperture.tolist() == [end, end]


def test_trial_ends_at_20_collisions():
    g = ctrnn.encode(constant(1.0, 1.0))  # both robots drive straight into each other
    trials = evaluate.make_trials(1, [[0.0, 0.0]], 2)
    ds = evaluate.evaluate(g, trials, noise_scale=0.0)
    assert (ds.n_collisions == 20).all() and (ds.end_step < 250).all()
    assert (ds.C == 1 / (0.5 + np.sqrt(20))).all() and not ds.gripped.any()


# -------------------------------------------------------------------- grip


@pytest.mark.parametrize("alpha, beta, gripper", [(0.0, 180.0, 0), (180.0, 0.0, 1)])
def test_full_grip_by_hand_driven_controller(alpha, beta, gripper):
    g = ctrnn.encode(gripper_controller())
    trials = evaluate.make_trials(5, np.radians([[alpha, beta]]), 3)
    ds = evaluate.evaluate(g, trials, noise_scale=0.0).isel(genotype=0)
    assert ds.gripped.all() and (ds.gripper == gripper).all()
    assert (ds.n_collisions == 0).all() and (ds.n_contacts > 0).all()
    assert (ds.S == 100).all() and (ds.A == 1).all() and (ds.F == 100).all()
    assert (ds.d_rr < 11.6 + 1.0).all() and (ds.end_step < 250).all()
    rec = evaluate.record(g, trials, noise_scale=0.0)
    gr = rec.isel(robot=gripper)
    for i in range(len(trials)):
        T = int(rec.end_step[i])
        assert bool(rec.active[i, T]) and not bool(rec.active[i, T + 1])
        ap = gr.aperture[i].values
        np.testing.assert_allclose(ap[T], 0.0, atol=1e-6)
        # Closing takes exactly 5 steps (1 s); the grip is recorded as the claws reach 0.
        np.testing.assert_allclose(ap[T - 5:T + 1], [1.0, 0.8, 0.6, 0.4, 0.2, 0.0], atol=1e-5)
        assert ap[T] == 0.0
        assert gr.inputs[i, T - 1].sel(input="GS") == 1.0
        np.testing.assert_allclose(rec.isel(robot=1 - gripper).aperture[i].values, 1.0)
        assert int(ds.end_step[i]) == T and int(rec.gripper[i]) == gripper


# ------------------------------------------------------------------- noise


def test_threefry_matches_jax():
    from jax.extend.random import threefry_2x32

    key = np.array([123456789, 987654321], np.uint32)
    count = np.arange(16, dtype=np.uint32)
    a, b = world.threefry2x32(jnp.uint32(key[0]), jnp.uint32(key[1]), jnp.asarray(count[:8]), jnp.asarray(count[8:]))
    np.testing.assert_array_equal(np.concatenate([a, b]), np.asarray(threefry_2x32(jnp.asarray(key), jnp.asarray(count))))


def test_uniform_noise_streams():
    keys = jnp.asarray(np.random.default_rng(0).integers(0, 2**32, (500, 2), dtype=np.uint32))
    u0 = np.asarray(world.uniform_noise(keys, (2, 4), 0))
    u1 = np.asarray(world.uniform_noise(keys, (2, 4), 1))
    assert u0.shape == (2, 4, 500)
    assert u0.min() >= -1.0 and u0.max() < 1.0 and abs(u0.mean()) < 0.05
    assert not np.any(u0 == u1)  # another step, other numbers
    # A key's stream does not depend on the other keys of the batch.
    np.testing.assert_array_equal(np.asarray(world.uniform_noise(keys[7], (2, 4), 0)), u0[..., 7])
    typed = jax.random.wrap_key_data(keys)
    np.testing.assert_array_equal(np.asarray(world.uniform_noise(typed, (2, 4), 0)), u0)
