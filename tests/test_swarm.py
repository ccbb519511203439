"""The N-robot world (sbotlab.engine.swarm): hand-placed chains, crowds and cameras, its runner, and N = 2 as today's world."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sbotlab.engine import ctrnn, evaluate, orientations, swarm, world
from test_world import BIG, CAM1, CAM8, gripper_controller, net

RADIUS = world.WorldParams().radius


def placed(positions, headings_deg, aperture=None, **fields):
    """One trial (no batch axes) with robot k at positions[k] (cm) heading headings_deg[k] (degrees, world frame)."""
    pos = np.asarray(positions, np.float32)
    n = len(pos)
    s = swarm.reset(world.Params(net=None, world=world.WorldParams()), np.zeros(2, np.uint32), pos, np.zeros(n))
    h = np.radians(np.asarray(headings_deg, np.float64))
    fields = {k: jnp.asarray(np.asarray(v, dtype=getattr(s, k).dtype)) for k, v in fields.items()}
    return s._replace(
        head=jnp.asarray(np.stack([np.cos(h), np.sin(h)], axis=1).astype(np.float32)),
        aperture=jnp.asarray(np.ones(n, np.float32) if aperture is None else np.asarray(aperture, np.float32)),
        **fields,
    )


def seeker():
    """Drives straight at full speed while another robot is seen dead ahead (CAM1 / CAM8); gripper held open."""
    w_in = np.zeros((11, 10))
    w_in[CAM1, 0] = w_in[CAM8, 0] = BIG
    w_out = np.zeros((10, 3))
    w_out[0, :2] = BIG
    bias = np.zeros(10)
    bias[0] = -BIG / 2
    return net(w_in=w_in, w_out=w_out, bias=bias, out_bias=[0.0, 0.0, -BIG])


def _rollout(params, state, key, n_steps):
    advance = swarm.advancing(params, key)

    def body(s, _):
        s, info = advance(s)
        return s, (s.pos, info.outputs)

    final, frames = jax.lax.scan(body, state, None, length=n_steps)
    return final, frames


_rollout_jit = jax.jit(_rollout, static_argnums=(3,))


def rollout(controller, state, n_steps=300, noise_scale=0.0, **overrides):
    """A hand-placed trial: (final state, per-step positions (steps, N, 2), per-step outputs (steps, N, 3)), NumPy."""
    w = world.WorldParams(noise_scale=noise_scale, max_steps=n_steps, **overrides)
    w = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), w)
    params = world.Params(net=controller, world=w)
    final, (pos, outputs) = _rollout_jit(params, swarm.with_firing(params, state), jnp.zeros(2, jnp.uint32), n_steps)
    return jax.tree.map(np.asarray, final), np.asarray(pos), np.asarray(outputs)


def min_gap(pos):
    """The smallest centre distance between two robots over (..., N, 2) positions, minus two radii."""
    d = np.linalg.norm(pos[..., :, None, :] - pos[..., None, :, :], axis=-1)
    n = pos.shape[-2]
    return float((d + np.where(np.eye(n, dtype=bool), np.inf, 0.0)).min() - 2.0 * RADIUS)


# ------------------------------------------------------------------ hand-placed trials


def test_a_robot_gripping_a_gripper_makes_a_three_chain():
    # All three face +x in a line: B drives at C's back and grips it; A, following B, then grips B.
    s = placed([[-30.0, 0.0], [-15.0, 0.0], [0.0, 0.0]], [0.0, 0.0, 0.0])
    final, pos, _ = rollout(gripper_controller(), s)
    A, B, C = 0, 1, 2
    expected = np.zeros((3, 3), bool)
    expected[A, B] = expected[B, C] = True
    np.testing.assert_array_equal(final.grips, expected)
    assert 0 < final.grip_step[B, C] < final.grip_step[A, B] == final.t, "B grips C first; the chain ends the trial"
    assert final.done and final.n_collisions == 0


def held(state, gripper, gripped):
    """``state`` with robot ``gripper`` already gripping robot ``gripped`` (claws closed, the grip's step 1)."""
    grips = np.zeros(state.grips.shape, bool)
    grips[gripper, gripped] = True
    aperture = np.asarray(state.aperture).copy()
    aperture[gripper] = 0.0
    return state._replace(grips=jnp.asarray(grips), ready=jnp.asarray(grips), aperture=jnp.asarray(aperture),
                          grip_step=jnp.asarray(np.where(grips, 1, -1).astype(np.int32)))


def test_a_gripped_structure_stops():
    # A grips B (B faces away and stands still); C stands 100 cm off, out of sight, so the trial runs on.
    s = placed([[-15.0, 0.0], [0.0, 0.0], [0.0, 100.0]], [0.0, 0.0, 90.0])
    final, pos, outputs = rollout(gripper_controller(), s)
    assert final.grips[0, 1] and final.grips.sum() == 1 and final.t == 300  # no one structure: the trial runs on
    t = int(final.grip_step[0, 1])
    assert 10 < t < 200
    np.testing.assert_array_equal(pos[t:], np.broadcast_to(pos[t - 1], pos[t:].shape))  # pos[k] is after step k + 1
    assert final.aperture[0] == 0.0  # the claws stay closed on B
    # A holds B, and both see a robot ahead (B sees C 30 cm off): both networks drive forward, nothing moves.
    s = held(placed([[-11.9, 0.0], [0.0, 0.0], [30.0, 0.0]], [0.0, 0.0, 0.0]), 0, 1)
    final, pos, outputs = rollout(gripper_controller(), s)
    assert (outputs[:, :2, :2] > 0.99).all()
    np.testing.assert_array_equal(pos, np.broadcast_to(np.asarray(s.pos), pos.shape))
    assert final.n_collisions == 0 and final.grips.sum() == 1


def test_a_gripped_robot_still_grips_with_its_own_gripper():
    # B (gripped by A from behind) faces C's back: B's own gripper grips C when C backs into its socket.
    s = held(placed([[-11.9, 0.0], [0.0, 0.0], [12.9, 0.0]], [0.0, 0.0, 0.0]), 0, 1)
    # Every robot drives backwards slowly and closes its gripper once GS has been on a while.
    controller = gripper_controller()._replace(out_bias=jnp.asarray([-0.5, -0.5, 0.0], jnp.float32))
    final, pos, _ = rollout(controller, s, n_steps=200)
    assert final.grips[1, 2] and final.grips[0, 1], "B grips C while A holds B"
    assert final.done and final.grips.sum() == 2
    np.testing.assert_array_equal(pos[:, :2], np.broadcast_to(np.asarray(s.pos)[:2], pos[:, :2].shape))


@pytest.mark.parametrize("positions, headings", [
    # A queue: B right behind A, A right behind C, both driving at C: A reverts against C, then B against A.
    ([[-11.9, 0.0], [-24.0, 0.0], [0.0, 0.0]], [0.0, 0.0, 90.0]),
    # From two sides at 60 degrees: each reaches C and the two meet each other beside it.
    ([[-12.2 * np.cos(np.radians(30)), -12.2 * np.sin(np.radians(30))],
      [-12.2 * np.cos(np.radians(30)), 12.2 * np.sin(np.radians(30))], [0.0, 0.0]], [30.0, -30.0, 90.0]),
])
def test_two_robots_driving_at_a_third_never_overlap(positions, headings):
    s = placed(positions, headings)
    final, pos, outputs = rollout(seeker(), s, n_steps=100)
    assert (outputs[:, :2, :2] > 0.99).all(), "A and B drive at full speed throughout"
    assert min_gap(np.concatenate([np.asarray(s.pos)[None], pos])) >= -1e-5
    np.testing.assert_array_equal(pos[:, 2], np.broadcast_to(np.asarray(s.pos)[2], pos[:, 2].shape))  # C stands


@pytest.mark.slow
def test_crowded_rings_never_overlap():
    # Six robots 12-13 cm apart (turrets almost touching), full noise, a controller that drives and grips.
    starts = swarm.ring_starts(5, 6, 64, spacing=(12.0, 13.0))
    res = swarm.run(ctrnn.encode(gripper_controller()), starts, 300, frames=True)
    assert res.n_collisions.sum() > 0
    assert min_gap(res.pos) >= -1e-4


def _camera(state):
    w = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), world.WorldParams(noise_scale=0.0))
    n = state.pos.shape[0]
    inputs, _, _ = jax.jit(swarm.perceive)(w, state, jnp.zeros((n, 4), jnp.float32))
    return np.asarray(inputs)[:, 2:10]


@pytest.mark.parametrize("order", [(0, 1, 2), (0, 2, 1)])
def test_the_nearest_robot_in_a_sector_is_the_one_seen(order):
    # Robot 0 faces +x; one robot at 20 cm, bearing 20 deg, one at 35 cm, bearing 25 deg: both in CAM1 only.
    at = lambda d, deg: [d * np.cos(np.radians(deg)), d * np.sin(np.radians(deg))]
    positions = [[0.0, 0.0], at(20.0, 20.0), at(35.0, 25.0)]
    s = placed([positions[k] for k in order], [0.0, 180.0, 180.0])
    cam = _camera(s)[0]
    assert cam[0] == pytest.approx(1.0 - (20.0 - RADIUS) / 50.0, abs=1e-6)
    assert (cam[1:] == 0).all()
    # The nearer robot's reading alone, as the two-robot world gives it.
    alone = _camera(placed([[0.0, 0.0], positions[1]], [0.0, 180.0]))[0]
    np.testing.assert_array_equal(cam, alone)
    # Without the nearer robot the farther one is seen.
    far = _camera(placed([[0.0, 0.0], positions[2]], [0.0, 180.0]))[0]
    assert far[0] == pytest.approx(1.0 - (35.0 - RADIUS) / 50.0, abs=1e-6)


# ------------------------------------------------------------------ the runner


@pytest.fixture(scope="module")
def genotypes():
    """A hand-built controller that grips from some starts, and two random ones."""
    return np.vstack([ctrnn.encode(gripper_controller()), np.random.default_rng(3).uniform(-4, 4, (2, 263))])


def test_ring_starts():
    few, many = swarm.ring_starts(9, 4, 10), swarm.ring_starts(9, 4, 100)
    for name in swarm.Starts._fields:
        np.testing.assert_array_equal(getattr(few, name), getattr(many, name)[:10], err_msg=name)
    assert few.pos.shape == (10, 4, 2) and few.alpha.shape == (10, 4) and few.keys.shape == (10, 2)
    assert few.pos.dtype == np.float32 and few.keys.dtype == np.uint32
    spacing = np.linalg.norm(many.pos - np.roll(many.pos, 1, axis=1), axis=-1)
    assert (spacing >= 25.0 - 1e-4).all() and (spacing <= 30.0 + 1e-4).all()
    np.testing.assert_allclose(spacing, spacing[:, :1].repeat(4, axis=1), atol=1e-4)  # one spacing per trial
    assert spacing.min() < 25.5 and spacing.max() > 29.5
    np.testing.assert_allclose(many.pos.mean(axis=1), 0.0, atol=1e-4)  # centred on the origin
    theta8 = orientations.theta(8)
    assert np.isin(np.round(many.alpha, 5), np.round(theta8, 5).astype(np.float32)).all()
    assert len(np.unique(many.alpha)) == 8
    assert len(np.unique(many.keys, axis=0)) == 100
    other = swarm.ring_starts(9, 5, 10)
    assert not (other.keys == few.keys).all(axis=1).any(), "the number of robots enters the keys"


@pytest.mark.parametrize("bad, message", [
    (dict(seed=-1), "seed"), (dict(n_robots=1), "n_robots"), (dict(n_trials=0), "n_trials"),
    (dict(spacing=(30.0, 25.0)), "spacing"), (dict(orientations=0), "orientations"),
])
def test_ring_starts_refuse_bad_arguments(bad, message):
    args = {**dict(seed=1, n_robots=3, n_trials=4), **bad}
    with pytest.raises(ValueError, match=message):
        swarm.ring_starts(**args)


def test_run_refuses_bad_input(genotypes):
    starts = swarm.ring_starts(1, 3, 4)
    with pytest.raises(ValueError, match="overlapping"):
        swarm.run(genotypes[0], starts._replace(pos=starts.pos * 0.1), 10)
    with pytest.raises(ValueError, match="collision limit"):
        swarm.run(genotypes[0], starts, 10, world_overrides={"max_collisions": 5})
    with pytest.raises(ValueError, match="alpha"):
        swarm.run(genotypes[0], starts._replace(alpha=starts.alpha[:, :2]), 10)
    with pytest.raises(ValueError, match="one genotype"):
        swarm.run(genotypes, starts, 10)


@pytest.mark.slow
def test_results_do_not_depend_on_the_batch(genotypes):
    starts = swarm.ring_starts(2, 3, 70)
    full = swarm.run(genotypes[0], starts, 300)
    assert (full.first_grip_step >= 0).any() and (full.n_collisions > 0).any()
    for idx in ([5], [40, 3, 17]):
        part = swarm.run(genotypes[0], swarm.Starts(*(a[idx] for a in starts)), 300)
        for name in ("grip_step", "first_grip_step", "n_collisions", "steps"):
            np.testing.assert_array_equal(getattr(part, name), getattr(full, name)[idx], err_msg=name)


def line_starts(gaps, n_trials, seed=0):
    """Three robots in a line along +x, all facing +x, ``gaps`` (cm, one per trial, cycled) between centres."""
    gaps = np.resize(np.asarray(gaps, np.float32), n_trials)
    pos = np.zeros((n_trials, 3, 2), np.float32)
    pos[:, 0, 0], pos[:, 2, 0] = -gaps, gaps
    # alpha is measured from the direction towards the centroid (robot 1; it faces +x from there)
    alpha = np.tile(np.array([0.0, 0.0, np.pi], np.float32), (n_trials, 1))
    return swarm.Starts(pos=pos, alpha=alpha, keys=swarm.ring_starts(seed, 3, n_trials).keys)


def test_frames_and_early_exit_give_the_same_trials(genotypes):
    # Lines (which form chains) and rings (which mostly do not) in one batch.
    starts = swarm.Starts(*(np.concatenate(a) for a in zip(line_starts(np.linspace(14.0, 24.0, 11), 20),
                                                            swarm.ring_starts(3, 3, 20))))
    ended = swarm.run(genotypes[0], starts, 300, noise_scale=0.5)
    framed = swarm.run(genotypes[0], starts, 300, noise_scale=0.5, frames=True)
    assert (ended.steps < 300).any() and (ended.steps == 300).any(), "some trials end early (one structure), some not"
    for name in ("grip_step", "first_grip_step", "n_collisions", "steps"):
        np.testing.assert_array_equal(getattr(framed, name), getattr(ended, name), err_msg=name)
    assert framed.pos.shape == (40, 301, 3, 2) and framed.aperture.shape == (40, 301, 3)
    np.testing.assert_array_equal(framed.pos[:, 0], starts.pos)
    # After its end a trial's frames repeat its final state.
    k = int(np.argmin(ended.steps))
    np.testing.assert_array_equal(framed.pos[k, ended.steps[k]:], np.broadcast_to(framed.pos[k, -1], framed.pos[k, ended.steps[k]:].shape))
    # One structure: every robot is in the grip graph, which is connected.
    grips = ended.grip_step[k] >= 0
    assert (grips | grips.T).any(axis=0).all()


# ------------------------------------------------------------------ N = 2 is today's world


def _today_starts(trials):
    """The two-robot world's starts (world.reset: p_R = -p_L on the x axis) as swarm Starts."""
    half = np.asarray(trials.distance, np.float32) / np.float32(2.0)
    pos = np.zeros((len(trials), 2, 2), np.float32)
    pos[:, 0, 0], pos[:, 1, 0] = -half, half
    return swarm.Starts(pos=pos, alpha=np.stack([trials.alpha, trials.beta], axis=1).astype(np.float32),
                        keys=np.asarray(trials.key, np.uint32))


@pytest.mark.slow
@pytest.mark.parametrize("overrides", [{}, {"gs_miss_rate": 0.2, "camera_levels": 4}])
def test_two_robots_are_today_s_world_bit_for_bit(genotypes, overrides):
    """Same keys, starts and genotypes, noise on: the swarm at N = 2 follows world.step's trial (as
    evaluate.record runs it) bit for bit until that trial ends (a grip, 20 collisions or 250 steps)."""
    trials = evaluate.make_trials(11, orientations.duplets(8), 2)
    starts = _today_starts(trials)
    grips_seen = 0
    for g in genotypes:
        today = evaluate.record(g, trials, 1.0, overrides)
        mine = swarm.run(g, starts, 250, world_overrides=overrides, frames=True)
        end = today.end_step.values
        heading = np.degrees(np.arctan2(mine.head[..., 1], mine.head[..., 0])).astype(np.float32)
        for k in range(len(trials)):
            upto = slice(0, end[k] + 1)
            np.testing.assert_array_equal(mine.pos[k, upto], today.pos.values[k, upto], err_msg=f"trial {k}")
            np.testing.assert_array_equal(heading[k, upto], today.heading.values[k, upto], err_msg=f"trial {k}")
            np.testing.assert_array_equal(mine.aperture[k, upto], today.aperture.values[k, upto], err_msg=f"trial {k}")
        gripped = today.gripper.values >= 0
        np.testing.assert_array_equal(mine.first_grip_step, np.where(gripped, end, -1))
        who = np.where(gripped, today.gripper.values, 0)
        np.testing.assert_array_equal(mine.grip_step[gripped, who[gripped], 1 - who[gripped]], end[gripped])
        below = today.n_collisions.values < 20  # the swarm has no collision limit
        np.testing.assert_array_equal(mine.n_collisions[below], today.n_collisions.values[below])
        np.testing.assert_array_equal(mine.steps[below], end[below])
        grips_seen += gripped.sum()
    assert grips_seen > 0, "the comparison must cover grips"


def test_two_robots_count_k_t_and_score_eqs_4_to_7_as_today(genotypes):
    """At N = 2 the swarm's sum of K(t) and final centres are the two-robot world's, and the N-robot fitness
    of its trials is evaluate's eq. 4-7 fitness of the same trials (those below the world's collision limit,
    which the swarm does not have)."""
    from sbotlab.engine import fitness

    trials = evaluate.make_trials(12, orientations.duplets(8), 2)
    starts = _today_starts(trials)
    today = evaluate.evaluate(genotypes, trials)
    compared = 0
    for k, g in enumerate(genotypes):
        mine = swarm.run(g, starts, 250)
        ref = today.isel(genotype=k)
        below = ref.n_collisions.values < 20
        np.testing.assert_array_equal(mine.gs_steps[below], ref.gs_steps.values[below])
        d_rr = np.hypot(*np.moveaxis(mine.final_pos[:, 1] - mine.final_pos[:, 0], -1, 0))
        np.testing.assert_allclose(d_rr[below], ref.d_rr.values[below], rtol=1e-6)
        grips = mine.grip_step >= 0
        F = fitness.swarm_trial_fitness(mine.final_pos, mine.n_collisions, grips, mine.gs_steps, mine.steps)
        np.testing.assert_allclose(F[below], ref.F.values[below], rtol=1e-5)
        compared += below.sum()
    assert today.gs_steps.values.any() and today.gripped.values.any(), "the comparison must cover K(t) and grips"
    assert compared > 0


def test_a_population_at_n_2_with_the_paper_s_limits_is_evaluate_trial_for_trial(genotypes):
    """run_population with 250 steps and the 20-collision limit is the two-robot evaluation of section 5: every
    trial's steps, collisions, sum of K(t) and grip are evaluate's, and its N-robot fitness is eq. 4-7's."""
    from sbotlab.engine import fitness

    trials = evaluate.make_trials(13, orientations.duplets(4), 4)  # evolution's 40 trials
    today = evaluate.evaluate(genotypes, trials)
    mine = swarm.run_population(genotypes, _today_starts(trials), 250, 20)
    assert mine.steps.shape == (len(genotypes), len(trials))
    np.testing.assert_array_equal(mine.steps, today.end_step.values)
    np.testing.assert_array_equal(mine.n_collisions, today.n_collisions.values)
    np.testing.assert_array_equal(mine.gs_steps, today.gs_steps.values)
    np.testing.assert_array_equal(mine.first_grip_step >= 0, today.gripped.values)
    F = fitness.swarm_trial_fitness(mine.final_pos, mine.n_collisions, mine.grip_step >= 0, mine.gs_steps, mine.steps)
    np.testing.assert_allclose(F, today.F.values, rtol=1e-5)
    assert (today.n_collisions.values == 20).any() and today.gripped.values.any(), "cover the limit and grips"


def test_a_population_row_is_the_genotype_run_alone(genotypes):
    """Each (genotype, trial) row of run_population is bitwise run() of that genotype with the same limit, at N = 3."""
    starts = swarm.ring_starts(21, 3, 24, orientations=4)
    pop = swarm.run_population(genotypes, starts, 300, 40)
    for k, g in enumerate(genotypes):
        alone = swarm.run_population(g[None], starts, 300, 40)
        for field in ("grip_step", "n_collisions", "steps", "gs_steps", "final_pos"):
            np.testing.assert_array_equal(getattr(pop, field)[k], getattr(alone, field)[0], err_msg=field)
    assert (pop.n_collisions == 40).any() or (pop.steps < 300).any(), "some trial must end before max_steps"
    # Without a limit (run) the same trials run on past 40 collisions.
    free = swarm.run(genotypes[1], starts, 300)
    assert (free.n_collisions >= pop.n_collisions[1]).all()


@pytest.mark.parametrize("n, combos, repeats", [(2, 10, 4), (3, 20, 2), (4, 35, 2)])
def test_the_evolution_trial_set_holds_every_combination_of_theta_4(n, combos, repeats):
    assert swarm.evolution_trials(n) == (combos, repeats)
    starts = swarm.evolution_starts(7, n, stream=(3,))
    assert starts.pos.shape == (combos * repeats, n, 2) and starts.alpha.shape == (combos * repeats, n)
    # each trial's orientations, sorted, are its combination's; every combination `repeats` times
    got = np.sort(starts.alpha, axis=1).reshape(combos, repeats, n)
    want = orientations.combinations(4, n).astype(np.float32)
    np.testing.assert_array_equal(got, np.broadcast_to(want[:, None], got.shape))
    # ring neighbours 25-30 cm apart, centred on the origin
    side = np.linalg.norm(starts.pos - np.roll(starts.pos, 1, axis=1), axis=-1)
    assert np.all((side > 25 - 1e-3) & (side < 30 + 1e-3)) and np.allclose(starts.pos.mean(axis=1), 0, atol=1e-4)
    assert len({tuple(k) for k in starts.keys}) == len(starts.keys)


def test_the_evolution_trial_set_is_keyed_by_seed_robots_and_generation():
    a, again = swarm.evolution_starts(7, 3, stream=(3,)), swarm.evolution_starts(7, 3, stream=(3,))
    for x, y in zip(a, again):
        np.testing.assert_array_equal(x, y)
    for other in (swarm.evolution_starts(7, 3, stream=(4,)), swarm.evolution_starts(8, 3, stream=(3,))):
        assert not np.array_equal(a.keys, other.keys) and not np.array_equal(a.pos, other.pos)
    # a ring has a direction: both orders of a combination of three different orientations occur
    distinct = [tuple(row) for row in a.alpha if len(set(row.tolist())) == 3]
    canonical = {min(r[i:] + r[:i] for i in range(3)) for r in distinct}
    assert len(canonical) > len({tuple(sorted(r)) for r in distinct})
    with pytest.raises(ValueError, match="n_robots"):
        swarm.evolution_starts(7, 1)


def test_evolution_limits_scale_with_the_spanning_pairs():
    assert swarm.evolution_limits(2) == (250, 20)
    assert swarm.evolution_limits(3) == (500, 40)
    assert swarm.evolution_limits(4) == (750, 60)


def test_n_robot_mean_fitness_is_batch_invariant(genotypes):
    full, steps = swarm.mean_fitness(genotypes, 5, 3, stream=(0,))
    assert full.shape == (len(genotypes),) and np.all((full >= 0) & (full <= 100))
    assert len(genotypes) * 40 <= steps <= len(genotypes) * 40 * 500
    for k in range(len(genotypes)):
        assert swarm.mean_fitness(genotypes[k:k + 1], 5, 3, stream=(0,))[0][0] == full[k]
    assert not np.array_equal(full, swarm.mean_fitness(genotypes, 5, 3, stream=(1,))[0])


def test_two_robot_start_is_today_s():
    """world.reset's positions and noisy headings, bit for bit (the orientation noise is today's stream)."""
    trials = evaluate.make_trials(4, [[0.3, 1.2]], 64)
    params = world.Params(net=None, world=world.WorldParams())
    reset_keys, _ = evaluate._split_keys(jnp.asarray(trials.key))
    today = jax.jit(world.reset)(params, reset_keys, trials.alpha, trials.beta, trials.distance)
    starts = _today_starts(trials)
    mine = jax.jit(swarm.reset)(params, reset_keys, np.moveaxis(starts.pos, 0, -1), np.moveaxis(starts.alpha, 0, -1))
    np.testing.assert_array_equal(mine.pos, today.pos)
    np.testing.assert_array_equal(mine.head, today.head)
