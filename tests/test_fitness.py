"""Fitness components (eqs. 4-7) at their edges."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from sbotlab.engine import fitness


def test_aggregation_edges():
    A = fitness.aggregation(np.array([0.0, 11.6, 16.0, 32.0, 48.0]))
    np.testing.assert_allclose(A, [1.0, 1.0, 1.0, 1 / (1 + np.pi / 4), 1 / (1 + np.arctan(2.0))])
    assert fitness.aggregation(16.0 + 1e-9) < 1.0
    assert np.all(np.diff(fitness.aggregation(np.linspace(16, 200, 50))) < 0)


def test_collision_edges():
    C = fitness.collision(np.array([0, 1, 4, 20, 21, 100]))
    np.testing.assert_allclose(C, [1.0, 1 / 1.5, 1 / 2.5, 1 / (0.5 + np.sqrt(20)), 0.0, 0.0])


def test_self_assembly_edges():
    # Gripped: S = 100 whatever the GS history.
    np.testing.assert_array_equal(fitness.self_assembly([True, True], [0, 250], [3, 250]), [100.0, 100.0])
    S = fitness.self_assembly([False, False, False], [0, 125, 250], [250, 250, 250])
    np.testing.assert_allclose(S, [1.0, 15.5, 30.0])
    # T is the number of steps the trial ran, not 250.
    np.testing.assert_allclose(fitness.self_assembly(False, 10, 20), 1 + 29 * 0.5)
    with pytest.raises(ValueError, match="T"):
        fitness.self_assembly(False, 0, 0)


def test_trial_fitness_is_product_and_vectorised():
    d = np.array([10.0, 32.0, 16.0, 40.0])
    n = np.array([0, 1, 21, 0])
    grip = np.array([True, False, True, False])
    gs = np.array([0, 50, 10, 0])
    T = np.array([120, 250, 80, 250])
    F = fitness.trial_fitness(d, n, grip, gs, T)
    assert F.shape == (4,)
    expected = fitness.aggregation(d) * fitness.collision(n) * fitness.self_assembly(grip, gs, T)
    np.testing.assert_allclose(F, expected)
    assert F[0] == 100.0  # close, no collision, gripped: the maximum
    assert F[2] == 0.0  # more than 20 collisions
    np.testing.assert_allclose(F[1], 1 / (1 + np.pi / 4) / 1.5 * (1 + 29 * 50 / 250))


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: fitness.aggregation(np.nan), "d_rr"),
        (lambda: fitness.aggregation(-1.0), "d_rr"),
        (lambda: fitness.collision(-1), "n_collisions"),
        (lambda: fitness.collision(np.inf), "n_collisions"),
        (lambda: fitness.self_assembly(False, -1, 250), "gs_steps"),
        (lambda: fitness.self_assembly(False, 251, 250), "exceed"),
        (lambda: fitness.self_assembly(False, 0, np.nan), "T"),
        (lambda: fitness.trial_fitness([10.0, np.nan], [0, 0], [True, True], [0, 0], [10, 10]), "d_rr"),
    ],
)
def test_bad_values_raise(call, message):
    # A NaN distance would otherwise score A = 1 and a negative count C = 2.
    with pytest.raises(ValueError, match=message):
        call()



@settings(max_examples=200, deadline=None)
@given(
    d=st.floats(0.0, 1e4), n=st.integers(0, 20), grip=st.booleans(),
    T=st.integers(1, 250), share=st.floats(0.0, 1.0),
)
def test_fitness_bounds_property(d, n, grip, T, share):
    gs = int(share * T)
    A, C, S = fitness.aggregation(d), fitness.collision(n), fitness.self_assembly(grip, gs, T)
    assert 0.0 < A <= 1.0 and 0.0 < C <= 1.0 and 1.0 <= S <= (100.0 if grip else 30.0)
    F = fitness.trial_fitness(d, n, grip, gs, T)
    assert 0.0 < F <= 100.0
    assert (F == 100.0) == (grip and n == 0 and d <= 16.0)


# ------------------------------------------------------------------ N robots


def grips(n, *pairs):
    g = np.zeros((n, n), bool)
    for i, j in pairs:
        g[i, j] = True
    return g


def line(n, gap):
    """n robot centres on the x axis, gap cm apart."""
    return np.stack([np.arange(n) * gap, np.zeros(n)], axis=-1)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 300.0), st.integers(0, 40), st.booleans(), st.integers(0, 250), st.integers(1, 250),
       st.floats(0.0, 6.3))
def test_two_robots_give_eqs_4_to_7(d, n, grip, gs, T, angle):
    gs = min(gs, T)
    pos = np.array([[3.0, -7.0], [3.0 + d * np.cos(angle), -7.0 + d * np.sin(angle)]])
    g = grips(2, (1, 0)) if grip else grips(2)
    d_rr = np.hypot(*(pos[1] - pos[0]))
    assert fitness.swarm_trial_fitness(pos, n, g, gs, T) == fitness.trial_fitness(d_rr, n, grip, gs, T)
    assert fitness.spanning_distance(pos) == d_rr


def test_the_spanning_tree_joins_groups_by_their_nearest_robots():
    assert fitness.spanning_distance(line(3, 10.0)) == pytest.approx(10.0)
    # two pairs 12 cm apart inside, 100 cm between the pairs: edges 12, 12 and 88
    two_pairs = np.array([[0.0, 0.0], [12.0, 0.0], [100.0, 0.0], [112.0, 0.0]])
    assert fitness.spanning_distance(two_pairs) == pytest.approx((12 + 88 + 12) / 3)
    # a triangle's tree takes its two shortest sides
    assert fitness.spanning_distance(np.array([[0.0, 0.0], [30.0, 0.0], [0.0, 40.0]])) == pytest.approx(35.0)
    batch = np.stack([line(3, 10.0), line(3, 20.0)])
    np.testing.assert_allclose(fitness.spanning_distance(batch), [10.0, 20.0])


@pytest.mark.parametrize("n, pairs, largest, expected_s", [
    (3, [(0, 1), (2, 1)], 3, 100.0),  # one structure of three (a star)
    (3, [(0, 1), (1, 2)], 3, 100.0),  # one structure of three (a chain)
    (3, [(0, 1)], 2, 1 + 29 * 50 / 250 + 70 * 1 / 2),  # a pair and a single
    (3, [], 1, 1 + 29 * 50 / 250),  # three singles
    (4, [(0, 1), (3, 2)], 2, 1 + 29 * 50 / 250 + 70 * 1 / 3),  # two pairs: still the largest is a pair
    (4, [(0, 1), (2, 1)], 3, 1 + 29 * 50 / 250 + 70 * 2 / 3),  # a star of three and a single
])
def test_hand_made_grip_graphs(n, pairs, largest, expected_s):
    g = grips(n, *pairs)
    assert fitness.grip_graph.largest_structure(g) == largest
    together = line(n, 12.0)  # within 16 cm of each other: A = 1
    F = fitness.swarm_trial_fitness(together, 0, g, 50, 250)
    assert F == pytest.approx(expected_s)
    # collisions count per spanning pair: 2 (N - 1) collisions cost what 2 cost two robots
    F_hit = fitness.swarm_trial_fitness(together, 2 * (n - 1), g, 50, 250)
    assert F_hit == pytest.approx(expected_s * fitness.collision(2))
    assert fitness.swarm_trial_fitness(together, 20 * (n - 1) + 1, g, 50, 250) == 0.0


@given(st.integers(3, 6), st.integers(0, 250), st.data())
@settings(max_examples=100, deadline=None)
def test_only_one_structure_reaches_100(n, gs, data):
    gs_steps = min(gs, 250)
    largest = data.draw(st.integers(1, n - 1))
    S = fitness.swarm_self_assembly(largest, n, gs_steps, 250)
    assert 1.0 <= S < 100.0
    assert fitness.swarm_self_assembly(n, n, gs_steps, 250) == 100.0
    # a larger partial structure always scores more
    if largest > 1:
        assert S > fitness.swarm_self_assembly(largest - 1, n, gs_steps, 250)


@pytest.mark.parametrize("call, message", [
    (lambda: fitness.swarm_self_assembly(4, 3, 0, 250), "from 1 to 3"),
    (lambda: fitness.swarm_self_assembly(0, 3, 0, 250), "from 1 to 3"),
    (lambda: fitness.swarm_collision(0, 1), "N >= 2"),
    (lambda: fitness.spanning_distance(np.zeros((1, 2))), "N >= 2"),
    (lambda: fitness.spanning_distance([[0.0, 0.0], [np.nan, 1.0]]), "NaN"),
    (lambda: fitness.swarm_trial_fitness(line(3, 10.0), 0, grips(4), 0, 250), "3 robot centres"),
    (lambda: fitness.swarm_trial_fitness(line(3, 10.0), 0, grips(3, (0, 1), (0, 2)), 0, 250), "one gripper"),
])
def test_impossible_n_robot_inputs_are_refused(call, message):
    with pytest.raises(ValueError, match=message):
        call()
