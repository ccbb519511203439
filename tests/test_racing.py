"""Raced selection: never drops the exhaustive winner when margins are large, survivors match exhaustive bitwise."""
from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from sbotlab.engine import ctrnn, evaluate
from sbotlab.stages import selection


def test_race_rounds_double_up_to_the_whole_set():
    assert selection.race_rounds(1000, 50) == [50, 100, 200, 400, 800, 1000]
    assert selection.race_rounds(20, 2) == [2, 4, 8, 16, 20]
    assert selection.race_rounds(2, 1) == [1, 2]
    assert selection.race_rounds(3, 5) == [3]
    with pytest.raises(ValueError, match="race_first"):
        selection.race_rounds(10, 0)


def _constructed_evaluate(means, spread, seed):
    """A stand-in for evaluate.evaluate: member g's trial fitness is means[g] + uniform(+-spread), fixed per (g, trial)."""

    table = np.random.default_rng([seed, 7]).uniform(-spread, spread, (len(means), 10_000 * 64))

    def fake(genotypes, trials, noise_scale=1.0, world_overrides=None):
        g = np.asarray(genotypes)[:, 0].astype(int)  # gene 0 carries the member's index
        key = np.asarray(trials.duplet) * 10_000 + np.asarray(trials.repeat)
        F = np.ascontiguousarray(np.clip(np.asarray(means)[g, None] + table[g[:, None], key[None, :]], 0, 100))
        dims = ("genotype", "trial")
        return xr.Dataset({"F": (dims, F), "gripped": (dims, F > 50), "n_collisions": (dims, np.zeros(F.shape, np.int32))})

    return fake


def _race_case(monkeypatch, means, spread, seed, z=3.0, first=2, repeats=40):
    monkeypatch.setattr(evaluate, "evaluate", _constructed_evaluate(means, spread, seed))
    trials = evaluate.make_trials(seed, np.radians([[0.0, 0.0], [0.0, 90.0], [90.0, 0.0]]), repeats)
    g = np.zeros((len(means), ctrnn.GENOTYPE_LENGTH))
    g[:, 0] = np.arange(len(means))
    race = selection.race_members(g, trials, 3, first=first, z=z)
    full = selection.evaluate_members(g, trials, 3, warmup=False)
    return race, full


@pytest.mark.parametrize("seed", range(8))
def test_racing_never_drops_the_exhaustive_winner_when_margins_are_large(monkeypatch, seed):
    rng = np.random.default_rng(seed)
    # 30 members; the best leads the next by 15 with per-trial spread +-20 (large margin), others spread below.
    means = rng.uniform(10, 60, 30)
    winner = int(rng.integers(30))
    means[winner] = means.max() + 15
    race, full = _race_case(monkeypatch, means, 20.0, seed)
    assert int(np.argmax(full["mean_fitness"])) == winner
    assert race["dropped_round"][winner] == -1
    survivors = race["dropped_round"] == -1
    pick = int(np.argmax(np.where(survivors, race["mean_fitness"], -np.inf)))
    assert pick == winner
    # Racing really raced: clearly worse members left early and saved work.
    assert (~survivors).sum() >= 20
    assert race["trials_evaluated"].sum() < 0.5 * full_trials(race, full)
    # Survivors' numbers are the exhaustive ones, bitwise.
    for name in ("mean_fitness", "success_rate", "mean_collisions", "duplet_mean_fitness", "duplet_success_rate"):
        np.testing.assert_array_equal(race[name][survivors], full[name][survivors], err_msg=name)


def full_trials(race, full):
    return len(full["mean_fitness"]) * race["round_trials"][-1]


def test_race_drops_compares_upper_with_the_best_lower_bound():
    n = 100
    sums = np.array([50.0, 49.0, 10.0]) * n
    sq = (np.array([50.0, 49.0, 10.0]) ** 2 + 25.0) * n  # standard deviation 5 per trial
    alive = np.ones(3, bool)
    assert selection.race_drops(sums, sq, n, alive, 3.0).tolist() == [False, False, True]
    assert not selection.race_drops(sums, sq, n, np.array([True, True, False]), 3.0).any()
    # z = 0: only the mean counts, so every member below the best mean goes.
    assert selection.race_drops(sums, sq, n, alive, 0.0).tolist() == [False, True, True]


def test_racing_with_the_engine_matches_exhaustive_bitwise():
    rng = np.random.default_rng(4)
    g = rng.uniform(-10, 10, (6, ctrnn.GENOTYPE_LENGTH))
    trials = evaluate.make_trials(9, np.radians([[0.0, 0.0], [0.0, 90.0], [45.0, 135.0]]), 8)
    # z = 0 drops at once every member below the first slice's best mean.
    race = selection.race_members(g, trials, 3, first=2, z=0.0)
    full = selection.evaluate_members(g, trials, 3, warmup=False)
    survivors = race["dropped_round"] == -1
    assert 0 < survivors.sum() < len(g)
    assert race["round_trials"] == [6, 12, 24]
    np.testing.assert_array_equal(race["trials_evaluated"][survivors], len(trials))
    for name in ("mean_fitness", "success_rate", "mean_collisions", "duplet_mean_fitness", "duplet_success_rate"):
        np.testing.assert_array_equal(race[name][survivors], full[name][survivors], err_msg=name)


def test_merge_picks_the_best_member_that_ran_every_trial():
    from test_selection import fake_chunk, make_evolution

    evo = make_evolution(max_fitness=(3.0, 5.0, 4.0))  # pool: run 2, generations 3, 4, 5
    c0 = fake_chunk([0, 1], [2, 2], [3, 4], [90.0, 42.0], method="racing")
    c1 = fake_chunk([2], [2], [5], [40.0], method="racing")
    c0["trials_evaluated"] = ("member", [1, 3])  # member 0 was dropped after 1 of 3 trials
    c0["dropped_round"] = ("member", [0, -1])
    c1["trials_evaluated"] = ("member", [3])
    c1["dropped_round"] = ("member", [-1])
    sel = selection.merge_chunks(evo, [c0, c1])
    assert int(sel["chosen_member"]) == 1 and sel.attrs["members_dropped"] == 1
    assert sel.attrs["method"] == "racing" and sel.attrs["member_trials_evaluated"] == 7
    assert sel["dropped_round"].values.tolist() == [0, -1, -1]


def test_a_dropped_member_s_numbers_are_those_of_the_trials_it_ran(monkeypatch):
    rng = np.random.default_rng(3)
    means = rng.uniform(10, 60, 12)
    race, _ = _race_case(monkeypatch, means, 20.0, 3, first=2, repeats=16)
    trials = evaluate.make_trials(3, np.radians([[0.0, 0.0], [0.0, 90.0], [90.0, 0.0]]), 16)
    ends = selection.race_rounds(16, 2)
    dropped = np.flatnonzero(race["dropped_round"] >= 0)
    assert len(dropped) >= 3
    for j in dropped:
        ran = np.flatnonzero(np.asarray(trials.repeat) < ends[race["dropped_round"][j]])
        assert race["trials_evaluated"][j] == len(ran)
        g = np.zeros((1, ctrnn.GENOTYPE_LENGTH))
        g[0, 0] = j
        alone = selection.evaluate_members(g, trials.subset(ran), 3, warmup=False)
        for name in ("mean_fitness", "success_rate", "mean_collisions", "duplet_mean_fitness", "duplet_success_rate"):
            np.testing.assert_array_equal(race[name][j], alone[name][0], err_msg=f"{name}, member {j}")
