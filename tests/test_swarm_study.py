"""The N-robot study (workflow/rules/swarm.smk): its selection (sbotlab.stages.swarm_selection), the evolution record
of the robot count, the readings of the chapter "Evolved for N robots" (roles, assembly time, the verdict), its
config section and its place in the book's DAG."""
from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from sbotlab import cli
from sbotlab.book import dag
from sbotlab.data import contracts, io
from sbotlab.data.genotype import GENOTYPE_LENGTH
from sbotlab.evolution import evolve
from sbotlab.settings import config
from sbotlab.stages import scalability as sc
from sbotlab.stages import swarm_selection as ss

from conftest import REPO


def _evolution(n_robots=3, runs=2, generations=4, seed=0, max_fitness=None):
    """An evolution dataset of random genotypes, as `evolution-combine` writes it for N-robot runs."""
    rng = np.random.default_rng(seed)
    best = rng.uniform(-4, 4, (runs, generations, GENOTYPE_LENGTH)).astype(np.float32)
    fit = rng.uniform(0, 50, (runs, generations))
    if max_fitness is not None:
        fit[:, -1] = max_fitness
    ds = contracts.EVOLUTION.build(
        run=np.arange(1, runs + 1), best_genotype=best, best_fitness=fit, max_fitness=fit.max(axis=1),
        reached_F100=np.zeros(runs, bool), first_generation_F100=np.full(runs, -1, np.int32),
        attrs={"runs": json.dumps(list(range(1, runs + 1))), **({"n_robots": n_robots} if n_robots != 2 else {})},
        other_sizes=1)
    return ds


SW = {"first_generation": 2, "stride": 1, "repeats": 1, "seed": 1101}


# ------------------------------------------------------------------ selection


def test_the_chosen_member_has_the_highest_mean_fitness_and_every_run_is_read(monkeypatch):
    calls = []

    def fake_outcomes(genotypes, seed, n_robots, stream, theta_n, noise_scale):
        calls.append((len(genotypes), seed, n_robots, stream))
        F = np.repeat(genotypes[:, :1] * 10, 40, axis=1)  # fitness: the first gene, x 10
        return F, F > 0, 0

    import sbotlab.engine.swarm as swarm

    monkeypatch.setattr(swarm, "evolution_outcomes", fake_outcomes)
    evo = _evolution(max_fitness=(30.0, 45.0))  # run 2 has the highest best fitness: the fallback pools it alone
    ds = ss.swarm_selection(evo, {**SW, "repeats": 2}, theta_n=4, noise_scale=1.0)
    assert ds.attrs["n_robots"] == 3 and bool(ds.fallback_used)
    assert ds.run.values.tolist() == [2, 2] and ds.generation.values.tolist() == [2, 3]
    first_gene = evo.best_genotype.sel(run=2).values[2:, 0].astype(np.float64)
    assert ds.mean_fitness.values.tolist() == pytest.approx((first_gene * 10).tolist())
    k = int(np.argmax(first_gene))
    assert int(ds.chosen_generation) == [2, 3][k] and int(ds.chosen_run) == 2
    assert ds.chosen_genotype.values.tolist() == evo.best_genotype.sel(run=2).values[2 + k].astype(np.float64).tolist()
    # every run's last best on the same trials, pooled or not
    last = evo.best_genotype.isel(generation=-1).values[:, 0].astype(np.float64)
    assert ds.last_mean_fitness.values.tolist() == pytest.approx((last * 10).tolist())
    assert ds.pooled.values.tolist() == [False, True]
    assert ds.attrs["n_trials"] == 80 and {c[3] for c in calls} == {(ss.SELECTION_STREAM, 0), (ss.SELECTION_STREAM, 1)}
    assert {c[1] for c in calls} == {1101} and {c[2] for c in calls} == {3}


def test_the_selection_refuses_two_robot_runs():
    with pytest.raises(io.DatasetError, match="two-robot runs"):
        ss.swarm_selection(_evolution(n_robots=2), SW, theta_n=4, noise_scale=1.0)


def test_each_member_s_numbers_are_those_it_gets_alone(monkeypatch):
    """Members share trials in batches; a member's mean fitness and one-structure share do not depend on them."""
    monkeypatch.setattr(ss, "ROWS_PER_CALL", 80)  # two members per engine call: batches of 2 and 1
    rng = np.random.default_rng(3)
    g = rng.uniform(-4, 4, (3, GENOTYPE_LENGTH))
    together = ss.evaluate_members(g, 3, 1, 1101, 4, 1.0)
    for i in range(3):
        alone = ss.evaluate_members(g[i:i + 1], 3, 1, 1101, 4, 1.0)
        assert alone[0][0] == together[0][i] and alone[1][0] == together[1][i]
    assert together[2] == 40


@pytest.mark.slow
def test_swarm_select_writes_a_dataset_the_scalability_stage_reads(tmp_path):
    """The command writes swarm_selection.nc under its contract, and `sbotlab scalability` takes it as its controller."""
    evo_path = tmp_path / "evolution.nc"
    io.write_dataset(_evolution(runs=1, generations=3), evo_path, contract=contracts.EVOLUTION)
    out = tmp_path / "swarm_selection.nc"
    assert cli.main(["swarm-select", "--evolution", str(evo_path), "--out", str(out), "--scale", "test"]) == 0
    sel = contracts.load_swarm_selection(out)
    assert sel.attrs["n_robots"] == 3 and sel.sizes["member"] == 1
    scal = tmp_path / "scalability.nc"
    assert cli.main(["scalability", "--selection", str(out), "--out", str(scal), "--scale", "test",
                     "--n-robots", "2", "3", "--trials", "2"]) == 0
    ds = contracts.load_scalability(scal)
    assert ds.attrs["selection_source"] == str(out) and ds.attrs["selection_chosen_generation"] == 2


def test_a_chosen_controller_is_read_only_from_a_selection_dataset(tmp_path):
    path = tmp_path / "evolution.nc"
    io.write_dataset(_evolution(), path, contract=contracts.EVOLUTION)
    with pytest.raises(contracts.ContractError, match="a chosen controller is read from"):
        contracts.load_chosen(path)


# ------------------------------------------------------------------ the evolution's record


def _run(n_robots, seed):
    from sbotlab.settings import sections

    evolution = sections.EvolutionConfig.from_config(config.workflow_config(overrides={"scale": "test"}))
    cfg = evolve.RunConfig(seed, evolution, n_robots)
    history = evolve.History()
    pop = np.zeros((4, GENOTYPE_LENGTH), np.float32)
    for _ in range(2):
        history.add(pop, np.arange(4.0), 10)
    return evolve.run_dataset(cfg, history, pop, np.arange(4.0))


def test_combine_records_the_robot_count_and_refuses_a_mix(tmp_path):
    paths = []
    for seed, n in ((1, 3), (2, 3), (3, 2)):
        paths.append(tmp_path / f"run{seed}.nc")
        io.write_dataset(_run(n, seed), paths[-1], seed=seed, contract=contracts.RUN)
    three = contracts.load_evolution(evolve.combine(paths[:2], tmp_path / "e3.nc"))
    assert three.attrs["n_robots"] == 3
    two = contracts.load_evolution(evolve.combine(paths[2:], tmp_path / "e2.nc"))
    assert "n_robots" not in two.attrs  # a two-robot evolution's record is as before
    with pytest.raises(io.DatasetError, match="different numbers of robots"):
        evolve.combine(paths, tmp_path / "mixed.nc")


# ------------------------------------------------------------------ the chapter's readings


def graph(n, *grips):
    g = np.full((n, n), -1, np.int32)
    for i, j in grips:
        g[i, j] = 10
    return g


def _scal(grip_graphs, alpha, steps, n=3):
    t = len(grip_graphs)
    grips = np.stack(grip_graphs)[None]
    one = np.array([[len(set(sc.structures(g >= 0).tolist())) == 1 for g in grip_graphs]])
    return contracts.SCALABILITY.build(
        sizes={"robot": n, "other": n, "xy": 2, "step": 1}, n_robots=[n], grip_step=grips, one_structure=one,
        start_alpha=np.asarray(alpha, np.float32)[None], steps=np.asarray(steps)[None], example=list(sc.EXAMPLES),
        time_to_first_grip=np.full((1, t), np.nan), attrs={"dt_s": 0.1})


def test_roles_in_hand_made_structures():
    chain = graph(3, (0, 1), (1, 2))  # 0 grips 1, 1 grips 2
    star = graph(3, (0, 1), (2, 1))  # 1 is gripped by both
    pair = graph(3, (0, 1))  # not one structure: not counted
    ds = _scal([chain, star, pair], alpha=[[10, 20, 30], [40, 50, 60], [0, 0, 0]], steps=[100, 200, 300])
    r = sc.robot_roles(ds, 3)
    assert r["trials"] == 2 and r["common_grippee"] == 1
    assert r["roles"] == {"grips only": 3, "grips and is gripped": 1, "gripped only": 2, "alone": 0}
    assert r["mean_abs_alpha"]["grips only"] == pytest.approx((10 + 40 + 60) / 3)
    assert r["mean_abs_alpha"]["gripped only"] == pytest.approx((30 + 50) / 2)
    assert sc.robot_roles(ds, 4)["trials"] == 0
    median, low, high = sc.assembly_time(ds, 3)
    assert median == pytest.approx(15.0) and low <= median <= high  # 10 s and 20 s: the pair's trial is left out


def _rates(n_ones, trials=100, ns=(3,)):
    one = np.zeros((len(ns), trials), bool)
    for i, k in enumerate(n_ones):
        one[i, :k] = True
    return contracts.SCALABILITY.build(sizes={"robot": max(ns), "other": max(ns), "xy": 2, "step": 1},
                                       n_robots=list(ns), one_structure=one, example=list(sc.EXAMPLES),
                                       steps=np.full((len(ns), trials), 10), first_grip_step=np.full((len(ns), trials), -1),
                                       time_to_first_grip=np.full((len(ns), trials), np.nan), attrs={"dt_s": 0.2})


def test_the_verdict_compares_intervals_and_counts_runs():
    high, low, same = _rates([80]), _rates([10]), _rates([12])
    yes = sc.evolved_verdict(high, low, 3, [0.9, 0.1, 0.0, 0.2])
    assert yes.startswith("Yes, with 3 robots") and "80 % [" in yes and "1 of 4 runs" in yes
    assert sc.evolved_verdict(low, high, 3, [0.0]).startswith("No: with 3 robots")
    assert sc.evolved_verdict(same, low, 3, [0.0]).startswith("Not shown")
    assert "cannot answer" in sc.evolved_verdict(high, low, 4, [0.9])
    both = sc.evolved_verdict(_rates([80, 5], ns=(3, 4)), _rates([10, 5], ns=(3, 4)), 3, [0.9])
    assert "4 robots: 5.0 % against 5.0 % (not distinguishable)" in both


def test_run_rows_give_each_run_s_last_best_with_an_interval():
    sel = contracts.SWARM_SELECTION.build(
        evolution_run=[1, 2], last_success_rate=[0.5, 0.0], last_mean_fitness=[60.0, 20.0], max_fitness=[90.0, 30.0],
        pooled=[True, False], reached_F100=[False, False], attrs={"n_trials": 40}, other_sizes=1)
    rows = ss.run_rows(sel)
    assert [r["run"] for r in rows] == [1, 2] and rows[0]["pooled"] and not rows[1]["pooled"]
    assert rows[0]["last_success_low"] < 0.5 < rows[0]["last_success_high"]
    assert rows[1]["last_success_low"] == 0.0 < rows[1]["last_success_high"] < 0.1


# ------------------------------------------------------------------ config and DAG


def test_the_study_s_section_is_checked():
    base = config.workflow_config(overrides={"scale": "test"})
    with pytest.raises(config.ConfigError, match="swarm_evolution.first_generation"):
        config.check({**base, "swarm_evolution": {**base["swarm_evolution"], "first_generation": 4}})
    bad = {**base, "swarm_evolution": {**base["swarm_evolution"], "n_robots": [2]}}
    with pytest.raises(config.ConfigError, match="swarm_evolution.n_robots"):
        config.validate(bad)
    on = config.workflow_config(overrides=json.loads(json.dumps(
        __import__("yaml").safe_load((REPO / "config" / "swarm.yaml").read_text()))))
    assert on["swarm_evolution"]["n_robots"] == [3] and on["swarm_evolution"]["runs"] >= 4
    assert config.workflow_config()["swarm_evolution"]["n_robots"] == []  # not in the default build


def test_the_chapter_reads_each_robot_count_s_datasets():
    page = REPO / "book" / "swarm.md"
    assert dag.notebook_inputs(page, "data/q", "figures/q") == ["data/q/scalability.nc"]
    with_study = dag.notebook_inputs(page, "data/q", "figures/q", swarm_n=[3, 4])
    assert "data/q/swarm/n3/swarm_selection.nc" in with_study and "data/q/swarm/n4/scalability.nc" in with_study
    assert "figures/q/swarm/n4/sbotlab-scalability-structure.gif" in with_study
    assert "swarm" in dag.toc_files(REPO / "book" / dag.TOC)


def test_the_evolution_curves_of_n_robot_runs_name_the_robot_count():
    """The paper's run count is for two robots: an N-robot evolution's figure says what it was evolved for."""
    import matplotlib

    matplotlib.use("Agg")
    from sbotlab.plots.evolution import plot_evolution_curves

    three = plot_evolution_curves(_evolution(n_robots=3)).axes[0].get_title()
    two = plot_evolution_curves(_evolution(n_robots=2)).axes[0].get_title()
    assert three.endswith("evolved for 3 robots") and "paper" not in three
    assert "(paper: 4 of 20)" in two


def test_one_structure_is_the_largest_structure_holding_every_robot():
    """The vectorised check the N-robot selection counts success with agrees with the grip graph's structures."""
    from sbotlab.engine import grip_graph

    rng = np.random.default_rng(5)
    for n in (2, 3, 4, 6):
        g = np.zeros((400, n, n), bool)
        target = rng.integers(0, n, (400, n))
        grips = (rng.random((400, n)) < 0.7) & (target != np.arange(n))
        rows, cols = np.nonzero(grips)
        g[rows, cols, target[rows, cols]] = True
        assert (grip_graph.one_structure(g) == (grip_graph.largest_structure(g) == n)).all()
    chain, pairs = graph(4, (0, 1), (1, 2), (3, 2)) >= 0, graph(4, (0, 1), (2, 3)) >= 0
    assert grip_graph.one_structure(np.stack([chain, pairs])).tolist() == [True, False]
