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
