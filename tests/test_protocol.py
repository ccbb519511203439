"""The robot-test trial rule (sbotlab.engine.protocol): hand-placed trials, hand-built event sequences, and its
agreement with the section 5 rule."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from placed import placed_state
from sbotlab.engine import ctrnn, evaluate, orientations, protocol, world
from test_world import constant, gripper_controller

KIND = {k: i for i, k in enumerate(protocol.ATTEMPT_KINDS)}
OUTCOME = {k: i for i, k in enumerate(protocol.OUTCOMES)}


# One compiled rollout per rule: the hand-placed trials share HAND (400 steps, the default limits).
_rollout = jax.jit(protocol.rollout, static_argnums=(3,))
HAND = protocol.ProtocolRule(time_cap=400)


def rollout(controller, state, rule=HAND, noise_scale=0.0, **overrides):
    """One hand-placed trial under ``rule``: (final state, monitor) as NumPy."""
    w = protocol.protocol_world(rule, overrides, noise_scale)
    w = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), w)
    final, m, _ = _rollout(world.Params(net=controller, world=w), state, jnp.zeros(2, jnp.uint32), rule)
    return jax.tree.map(np.asarray, final), jax.tree.map(np.asarray, m)


# ------------------------------------------------------------------ hand-placed trials


def test_gripper_to_gripper_collision_is_I2():
    # Face to face, 0.3 cm apart, both driving at full speed with open grippers: each gripper meets the other.
    s = placed_state([-6.1, 0.0], 0.0, [6.1, 0.0], 180.0)
    final, m = rollout(constant(1.0, 1.0), s)
    assert final.n_collisions > 0 and final.gripper == -1
    assert m.attempts == 1, "pushing against each other is one attempt, however many collisions it holds"
    assert m.kind[0] == KIND["I2"] and (m.kind[1:] == KIND["none"]).all()
    assert m.start[0] == 1 and m.end[0] == HAND.time_cap
    assert not m.failed and final.t == HAND.time_cap  # unresolved at the time cap


def test_turret_hit_off_the_socket_is_I1():
    # L drives at R's side 20 degrees off R's centre (beyond the accepted 10); R's gripper faces away from L.
    s = placed_state([0.0, -12.0], 110.0, [0.0, 0.0], 0.0)
    final, m = rollout(constant(1.0, 1.0), s)
    assert final.n_collisions > 0
    assert m.attempts >= 1 and m.kind[0] == KIND["I1"]


def test_hand_driven_grip_is_a_success_at_the_first_attempt():
    s = placed_state([-15.0, 0.0], 0.0, [15.0, 0.0], 0.0)  # L heads at R's back
    final, m = rollout(gripper_controller(), s)
    assert final.gripper == 0
    assert m.attempts == 1 and m.kind[0] == KIND["success"] and m.end[0] == final.t
    assert m.start[0] <= m.end[0]


def test_partners_apart_for_300_steps_fail_the_trial():
    s = placed_state([-40.0, 0.0], 0.0, [40.0, 0.0], 0.0)  # 80 cm apart: beyond the 50 cm camera range
    final, m = rollout(constant(0.5, 0.5), s)
    assert HAND.lost_steps == 300 and m.failed and final.t == 300 and m.out_of_range == 300
    final, m = rollout(constant(0.5, 0.5), s, protocol.ProtocolRule(time_cap=400, lost_steps=0))
    assert not m.failed and final.t == 400, "lost_steps 0 never fails a trial"


def test_lost_count_restarts_when_the_partner_is_seen_again():
    s = placed_state([-40.0, 0.0], 0.0, [40.0, 0.0], 180.0)  # R drives towards L at 0.64 cm per step
    final, m = rollout(constant(1.0, 1.0, grip=0.5), s)
    assert m.out_of_range > 0 and m.lost == 0 and not m.failed


# ------------------------------------------------------------------ hand-built event sequences


def _at(t, gap, headings=(0.0, 180.0), **fields):
    """A state at step ``t`` with the turrets ``gap`` cm apart on the x axis (L at the origin; headings in degrees)."""
    r = world.WorldParams().radius
    return placed_state([0.0, 0.0], headings[0], [2 * r + gap, 0.0], headings[1], t=np.int32(t), **fields)


def _info(collision=False, contact=False, gs=(False, False)):
    inputs = np.zeros((2, 11), np.float32)
    inputs[:, 10] = np.asarray(gs, np.float32)
    return world.StepInfo(inputs=jnp.asarray(inputs), outputs=jnp.zeros((2, 3)),
                          collision=jnp.asarray(collision), contact=jnp.asarray(contact))


def test_missed_grasp_then_grip_is_I1_then_success_at_attempt_2():
    rule = protocol.ProtocolRule(time_cap=100)
    w = protocol.protocol_world(rule)
    m = protocol.start_monitor((), rule.max_attempts)
    # R turned away from L, so only L's gripper faces its partner.
    b = (0.0, 0.0)
    seq = [
        # t=1: L approaches, 1.5 cm from R's turret: engaged, no event yet
        (_at(0, 3.0, b), _at(1, 1.5, b), _info()),
        # t=2: L's gripper closes with GS on, but R is not in the socket: the grasp misses
        (_at(1, 1.5, b, aperture=(0.2, 1.0)), _at(2, 1.5, b, aperture=(0.0, 1.0)),
         _info(gs=(True, False))),
        # t=3: the robots separate beyond the release gap: attempt 1 failed
        (_at(2, 1.5, b), _at(3, 6.0, b), _info()),
        # t=4: back within range, a penalised collision after L meets R's turret off the socket
        (_at(3, 6.0, b), _at(4, 0.5, b), _info(collision=True)),
        # t=5: L grips
        (_at(4, 0.5, b), _at(5, 0.5, b, gripper=np.int32(0)), _info(contact=True)),
    ]
    for before, after, info in seq:
        m = protocol.observe(rule, w, m, before, after, info)
    m = jax.tree.map(np.asarray, m)
    assert m.attempts == 2
    assert list(m.kind[:3]) == [KIND["I1"], KIND["success"], KIND["none"]]
    assert list(m.start[:2]) == [1, 4] and list(m.end[:2]) == [3, 5]
    assert m.done


def test_separation_without_an_event_is_no_attempt():
    rule = protocol.ProtocolRule(time_cap=100)
    w = protocol.protocol_world(rule)
    m = protocol.start_monitor((), rule.max_attempts)
    for before, after in ((3.0, 1.0), (1.0, 8.0)):
        m = protocol.observe(rule, w, m, _at(0, before), _at(1, after), _info())
    assert int(m.attempts) == 0 and not bool(m.engaged)


# ------------------------------------------------------------------ the batched path


@pytest.fixture(scope="module")
def genotypes():
    """A hand-built controller that grips from some starts, and two random ones."""
    return np.vstack([ctrnn.encode(gripper_controller()), np.random.default_rng(3).uniform(-4, 4, (2, 263))])


@pytest.fixture(scope="module")
def trials():
    return evaluate.make_trials(11, orientations.duplets(8), 2)


def test_section5_limits_give_the_section5_outcomes(genotypes, trials):
    """Time cap 250 and 20 collisions: the same outcome as the evolution's rule, trial for trial."""
    rule = protocol.ProtocolRule(time_cap=250, collision_limit=20, lost_steps=0)
    ref = evaluate.run_trials(genotypes, trials)
    assert (ref["gripper"] >= 0).any() and (ref["n_collisions"] > 0).any(), "the comparison must cover grips and collisions"
    for i, g in enumerate(genotypes):
        res = protocol.run(g, trials, rule)
        np.testing.assert_array_equal(res.gripper, ref["gripper"][i])
        np.testing.assert_array_equal(res.end_step, ref["end_step"][i])
        np.testing.assert_array_equal(res.n_collisions, ref["n_collisions"][i])
        assert (res.outcome[res.gripper >= 0] == OUTCOME["success"]).all()
        assert (res.outcome[res.gripper < 0] == OUTCOME["unresolved"]).all()


def test_results_do_not_depend_on_the_batch(genotypes, trials):
    rule = protocol.ProtocolRule(time_cap=600)
    full = protocol.run(genotypes[0], trials, rule)
    for idx in ([5], [40, 3, 17]):
        part = protocol.run(genotypes[0], trials.subset(idx), rule)
        for name in protocol.Result._fields:
            np.testing.assert_array_equal(getattr(part, name), getattr(full, name)[idx], err_msg=name)


def test_attempt_records_are_consistent(genotypes, trials):
    res = protocol.run(genotypes[1], trials, protocol.ProtocolRule(time_cap=600))
    n = np.minimum(res.attempts, res.kind.shape[1])
    for i in range(len(trials)):
        k = n[i]
        assert (res.kind[i, :k] != KIND["none"]).all() and (res.kind[i, k:] == KIND["none"]).all()
        assert (res.start[i, :k] >= 0).all() and (res.start[i, :k] <= res.end[i, :k]).all()
        assert (np.diff(res.start[i, :k]) > 0).all()
        # a success is always the last attempt, and only successful trials have one
        assert ((res.kind[i] == KIND["success"]).any()) == (res.outcome[i] == OUTCOME["success"])
    assert res.heading.shape == (len(trials), 601, 2) and res.distance.shape == (len(trials), 601)


@pytest.mark.parametrize("rule, message", [
    (protocol.ProtocolRule(time_cap=0), "time_cap"),
    (protocol.ProtocolRule(lost_steps=-1), "lost_steps"),
    (protocol.ProtocolRule(attempt_gap=6.0, release_gap=5.0), "attempt_gap"),
])
def test_bad_rules_fail_loudly(rule, message):
    with pytest.raises(ValueError, match=message):
        protocol.check_rule(rule)


def test_the_rule_owns_the_limits():
    with pytest.raises(ValueError, match="max_steps"):
        protocol.protocol_world(protocol.ProtocolRule(), {"max_steps": 10})


# ------------------------------------------------------------------ perception perturbations


def test_gs_misses_blank_the_optical_barrier():
    s = placed_state([-6.3, 0.0], 0.0, [6.3, 0.0], 0.0)  # gap 1.0 cm, R straight ahead of L
    step = jax.jit(world.step)
    for rate, seen in ((0.0, 1.0), (1.0, 0.0)):
        w = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), world.WorldParams(noise_scale=0.0, gs_miss_rate=rate))
        _, info = step(world.Params(net=constant(0.5, 0.5), world=w), s, jnp.zeros(2, jnp.uint32))
        assert float(info.inputs[0, 10]) == seen


def test_nominal_camera_gain_and_bias_change_no_bit():
    s = placed_state([-12.0, 3.0], 20.0, [9.0, -4.0], 200.0)
    step = jax.jit(world.step)
    outs = []
    for extra in ({}, {"camera_distance_gain": 1.0, "camera_distance_bias": 0.0}, {"camera_distance_gain": 1.3}):
        w = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), world.WorldParams(noise_scale=1.0, **extra))
        _, info = step(world.Params(net=constant(0.7, 0.6), world=w), s, jnp.asarray([5, 9], jnp.uint32))
        outs.append(np.asarray(info.inputs))
    np.testing.assert_array_equal(outs[0], outs[1])
    cam = slice(2, 10)
    assert outs[2][:, cam].sum() < outs[0][:, cam].sum(), "a gain above 1 reads the partner farther away"


def test_repositioning_after_a_collision_ends_the_attempt():
    # The face-to-face push of the I2 test, but each penalised collision moves the robots 6 cm apart.
    s = placed_state([-6.1, 0.0], 0.0, [6.1, 0.0], 180.0)
    final, m = rollout(constant(1.0, 1.0), s, HAND._replace(reposition_gap=6.0))
    assert m.attempts >= 3, "every collision separates the robots, so each approach is an attempt of its own"
    assert m.attempts == final.n_collisions or m.attempts == final.n_collisions + 1
    assert (m.kind[: min(int(m.attempts), 8)] == KIND["I2"]).all()
    gap = np.hypot(*(final.pos[1] - final.pos[0])) - 2 * world.WorldParams().radius
    assert gap <= 6.0 + 1e-4


def test_run_frames_are_the_run_s_trials_step_by_step(genotypes, trials):
    rule = protocol.ProtocolRule(time_cap=600)
    res = protocol.run(genotypes[0], trials.subset([0, 7]), rule)
    again, frames = protocol.run_frames(genotypes[0], trials.subset([0, 7]), rule)
    for name in protocol.Result._fields:
        np.testing.assert_array_equal(getattr(again, name), getattr(res, name), err_msg=name)
    assert frames["pos"].shape == (2, 601, 2, 2) and frames["aperture"].shape == (2, 601, 2)
    d = np.hypot(*np.moveaxis(frames["pos"][:, :, 1] - frames["pos"][:, :, 0], -1, 0))
    np.testing.assert_allclose(d, res.distance, rtol=1e-6)
    assert frames["collision"].sum(axis=1).tolist() == res.n_collisions.tolist()
