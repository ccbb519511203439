import numpy as np
import pytest

from sbotlab.evolution import ga


def _state(pop, seed=7, generation=0):
    return ga.GAState(population=np.asarray(pop, np.float32), generation=generation, seed=seed)


def test_init_population_shape_and_range():
    p = ga.GAParams()
    s = ga.init(p, seed=3)
    assert s.population.shape == (100, 263)
    assert s.population.dtype == np.float32
    assert s.population.min() >= -10 and s.population.max() <= 10
    # uniform over [-10, 10]: mean near 0, sd near 20 / sqrt(12)
    assert abs(s.population.mean()) < 0.2
    assert abs(s.population.std() - 20 / np.sqrt(12)) < 0.1


def test_tell_keeps_population_size_and_elites():
    p = ga.GAParams()
    s = ga.init(p, seed=1)
    fitness = np.arange(100, dtype=float)[::-1].copy()
    fitness[[10, 50]] = fitness[[50, 10]]  # individual 50 is now second-best... check ranking order
    new = ga.tell(p, s, fitness)
    assert new.population.shape == (100, 263)
    assert new.generation == 1
    order = ga.rank(fitness)[:5]
    for k, parent in enumerate(order):
        block = new.population[k * 20:(k + 1) * 20]
        np.testing.assert_array_equal(block[0], s.population[parent])  # the elite copy is exact
        # the other 19 are mutants of the same parent: most genes still equal the parent's
        same = (block[1:] == s.population[parent]).mean()
        assert 0.6 < same < 0.9


def test_rank_is_stable_on_ties():
    assert list(ga.rank([1.0, 3.0, 3.0, 0.0])) == [1, 2, 0, 3]


def test_mutation_rate_and_sigma_statistics():
    p = ga.GAParams(mutation_rate=0.25, mutation_sigma=1.0)
    pop = np.zeros((100, 263))  # far from the bounds, so clipping never hides a mutation
    new = ga.tell(p, _state(pop), np.zeros(100))
    mutants = np.delete(new.population, np.arange(0, 100, 20), axis=0).astype(np.float64)
    changed = mutants != 0.0
    n = changed.size
    rate = changed.mean()
    assert abs(rate - 0.25) < 5 * np.sqrt(0.25 * 0.75 / n), rate
    offsets = mutants[changed]
    assert abs(offsets.std() - 1.0) < 0.05
    assert abs(offsets.mean()) < 0.05
    # elites are untouched
    assert np.all(new.population[::20] == 0.0)


def test_genes_clipped_to_bounds():
    p = ga.GAParams(mutation_rate=1.0, mutation_sigma=50.0)
    new = ga.tell(p, _state(np.full((100, 263), 9.5)), np.zeros(100))
    assert new.population.max() <= 10.0 and new.population.min() >= -10.0
    assert (new.population == 10.0).any() and (new.population == -10.0).any()


def test_deterministic_per_seed_and_generation():
    p = ga.GAParams()
    a = ga.tell(p, ga.init(p, 5), np.linspace(0, 1, 100))
    b = ga.tell(p, ga.init(p, 5), np.linspace(0, 1, 100))
    c = ga.tell(p, ga.init(p, 6), np.linspace(0, 1, 100))
    np.testing.assert_array_equal(a.population, b.population)
    assert not np.array_equal(a.population, c.population)


def test_bad_inputs():
    p = ga.GAParams()
    s = ga.init(p, 1)
    with pytest.raises(ValueError, match="shape"):
        ga.tell(p, s, np.zeros(99))
    with pytest.raises(ValueError, match="NaN"):
        ga.tell(p, s, np.r_[np.zeros(99), np.nan])
    with pytest.raises(ValueError, match="population"):
        ga.GAParams(population=100, n_parents=4, copies=20)
    with pytest.raises(ValueError, match="mutation_rate"):
        ga.GAParams(mutation_rate=1.5)
