"""Selection: runs, pool, chunks, merge, the fallback rule, the dataset schema and input errors."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import assert_figure
from sbotlab.cli import main
from sbotlab.data import contracts, io
from sbotlab.engine import ctrnn
from sbotlab.stages import selection


def make_evolution(runs=(1, 2, 3), generations=6, reached=(False, False, False), max_fitness=(3.0, 5.0, 4.0), seed=0):
    """A stand-in evolution.nc dataset with random genotypes, built from its contract."""
    rng = np.random.default_rng(seed)
    R, G = len(runs), generations
    best = np.tile(np.asarray(max_fitness, float)[:, None], (1, G))
    reached = np.asarray(reached, bool)
    return contracts.EVOLUTION.build(
        best_fitness=best, mean_fitness=best / 2, min_fitness=best / 4,
        best_genotype=rng.uniform(-10, 10, (R, G, ctrnn.GENOTYPE_LENGTH)),
        reached_F100=reached, first_generation_F100=np.where(reached, 1, -1), max_fitness=max_fitness, run=runs,
    )


def test_runs_that_reached_f100_make_the_pool():
    evo = make_evolution(reached=(True, False, True), max_fitness=(100.0, 100.0, 100.0))
    runs, fallback = selection.pooled_runs(evo)
    assert runs.tolist() == [1, 3] and fallback is False


def test_fallback_takes_the_runs_with_the_highest_best_fitness():
    runs, fallback = selection.pooled_runs(make_evolution(max_fitness=(3.0, 5.0, 4.0)))
    assert runs.tolist() == [2] and fallback is True
    runs, fallback = selection.pooled_runs(make_evolution(max_fitness=(5.0, 2.0, 5.0)))
    assert runs.tolist() == [1, 3] and fallback is True


def test_pool_generations_with_stride():
    assert selection.pool_generations(np.arange(10), 5, 2).tolist() == [5, 7, 9]
    assert selection.pool_generations(np.arange(10), 5, 1).tolist() == [5, 6, 7, 8, 9]
    with pytest.raises(ValueError, match="no generation >= first_generation 12"):
        selection.pool_generations(np.arange(10), 12, 1)
    with pytest.raises(ValueError, match="stride"):
        selection.pool_generations(np.arange(10), 0, 0)


def test_pool_members_order_and_genotypes():
    evo = make_evolution(reached=(True, False, True))
    pool = selection.pool_members(evo, 3, 2)
    assert pool["run"].values.tolist() == [1, 1, 3, 3]
    assert pool["generation"].values.tolist() == [3, 5, 3, 5]
    np.testing.assert_array_equal(pool["genotype"].values[2], evo["best_genotype"].sel(run=3, generation=3).values)
    assert pool.attrs["fallback_used"] == 0


@pytest.mark.parametrize("n,chunks", [(10, 3), (3, 5), (1, 1), (7, 7)])
def test_chunks_cover_the_pool_exactly_once(n, chunks):
    parts = [selection.chunk_index(n, chunks, k) for k in range(chunks)]
    assert np.concatenate(parts).tolist() == list(range(n))
    sizes = [len(p) for p in parts]
    assert max(sizes) - min(sizes) <= 1
    with pytest.raises(ValueError):
        selection.chunk_index(n, chunks, chunks)


def fake_chunk(members, runs, gens, fitness, chunks=2, **attrs):
    """A chunk dataset built from its contract by hand (no simulation): every member ran all 3 trials."""
    a = {"first_generation": 3, "stride": 1, "theta_n": 2, "trials_per_duplet": 1, "seed": 1, "noise_scale": 1.0,
         "max_collisions": 20, "chunks": chunks, "n_trials": 3, "seconds_per_member": 0.5, "machine": "test",
         "method": "exhaustive"}
    a.update(attrs)
    fitness = np.asarray(fitness, float)
    return contracts.SELECTION_CHUNK.build(
        sizes={"duplet": 3}, attrs=a, member=members, run=runs, generation=gens, mean_fitness=fitness,
        success_rate=fitness / 100, trials_evaluated=np.full(len(members), 3), dropped_round=np.full(len(members), -1),
    )


def test_merge_picks_the_best_mean_fitness_and_records_the_fallback():
    evo = make_evolution(max_fitness=(3.0, 5.0, 4.0))  # no run reached F = 100: pool from run 2
    c0 = fake_chunk([0, 1], [2, 2], [3, 4], [10.0, 42.0])
    c1 = fake_chunk([2], [2], [5], [7.0])
    sel = selection.merge_chunks(evo, [c1, c0])  # order of the chunk files does not matter
    assert sel["member"].values.tolist() == [0, 1, 2]
    assert int(sel["chosen_run"]) == 2 and int(sel["chosen_generation"]) == 4 and int(sel["chosen_member"]) == 1
    np.testing.assert_array_equal(sel["chosen_genotype"].values, evo["best_genotype"].sel(run=2, generation=4).values)
    assert bool(sel["fallback_used"]) is True and sel.attrs["fallback_used"] == 1
    assert "fallback" in sel.attrs["selection_rule"]
    assert sel["pooled"].values.tolist() == [False, True, False]
    assert sel.attrs["seconds_per_trial"] == pytest.approx(0.5 / 3)
    assert sel.attrs["paper_scale_estimate_core_hours"] == pytest.approx(0.5 / 3 * 20_000 * 36_000 / 3600)


def test_merge_without_fallback():
    evo = make_evolution(runs=(1, 2), reached=(True, False), max_fitness=(100.0, 7.0), generations=5)
    c0 = fake_chunk([0], [1], [3], [5.0])
    c1 = fake_chunk([1], [1], [4], [5.0])
    sel = selection.merge_chunks(evo, [c0, c1])
    assert bool(sel["fallback_used"]) is False
    assert int(sel["chosen_generation"]) == 3  # ties go to the earliest pool member


def test_merge_rejects_missing_or_inconsistent_chunks():
    evo = make_evolution()
    c0 = fake_chunk([0, 1], [2, 2], [3, 4], [1.0, 2.0])
    with pytest.raises(io.DatasetError, match="2 chunks"):
        selection.merge_chunks(evo, [c0])
    with pytest.raises(io.DatasetError, match="cover pool members"):
        selection.merge_chunks(evo, [c0, fake_chunk([], [], [], [])])
    with pytest.raises(io.DatasetError, match="seed"):
        selection.merge_chunks(evo, [c0, fake_chunk([2], [2], [5], [1.0], seed=9)], names=["a.nc", "b.nc"])


@pytest.fixture(scope="module")
def evo_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("sel") / "evolution.nc"
    io.write_dataset(make_evolution(generations=5), path)
    return path


def _chunk_args(evo_path, out, k, chunks):
    return ["select-chunk", "--evolution", str(evo_path), "--out", str(out), "--chunk", str(k), "--chunks",
            str(chunks), "--first-generation", "2", "--stride", "1", "--theta-n", "2", "--trials-per-duplet", "2",
            "--seed", "11"]


def test_cli_chunks_and_merge_schema(evo_path, tmp_path):
    files = []
    for k in range(2):
        out = tmp_path / f"chunk{k}.nc"
        assert main(_chunk_args(evo_path, out, k, 2)) == 0
        files.append(str(out))
    assert main(_chunk_args(evo_path, tmp_path / "single.nc", 0, 1)) == 0
    assert main(["select-merge", "--evolution", str(evo_path), "--out", str(tmp_path / "selection.nc"), *files]) == 0
    sel = contracts.load_selection(tmp_path / "selection.nc")
    assert sel.sizes["member"] == 3 and sel.sizes["duplet"] == 3 and sel.sizes["gene"] == ctrnn.GENOTYPE_LENGTH
    assert sel["run"].values.tolist() == [2, 2, 2] and sel["generation"].values.tolist() == [2, 3, 4]
    assert sel["symmetric"].values.tolist() == [True, False, True]
    assert sel["fallback_used"].dtype == bool and bool(sel["fallback_used"])
    best = int(np.argmax(sel["mean_fitness"].values))
    assert int(sel["chosen_generation"]) == sel["generation"].values[best]
    assert np.all((sel["success_rate"] >= 0) & (sel["success_rate"] <= 1))
    np.testing.assert_allclose(sel["duplet_mean_fitness"].mean("duplet"), sel["mean_fitness"])
    assert sel.attrs["n_trials"] == 6 and sel.attrs["seconds_per_member"] > 0
    unnamed = [v for v in sel.data_vars if "long_name" not in sel[v].attrs]
    assert not unnamed, f"variables without a long_name: {unnamed}"
    # Every member sees the same trials whatever the chunking: one chunk gives the same numbers.
    single = io.open_dataset(tmp_path / "single.nc")
    np.testing.assert_array_equal(single["mean_fitness"].values, sel["mean_fitness"].values)


def test_missing_or_corrupt_evolution_names_the_file(tmp_path, capsys):
    missing = tmp_path / "nowhere" / "evolution.nc"
    assert main(_chunk_args(missing, tmp_path / "c.nc", 0, 1)) == 1
    assert str(missing) in capsys.readouterr().err
    corrupt = tmp_path / "evolution.nc"
    corrupt.write_bytes(b"this is not netCDF")
    assert main(_chunk_args(corrupt, tmp_path / "c.nc", 0, 1)) == 1
    assert str(corrupt) in capsys.readouterr().err
    lacking = tmp_path / "lacking.nc"
    io.write_dataset(make_evolution().drop_vars("reached_F100"), lacking)
    assert main(_chunk_args(lacking, tmp_path / "c.nc", 0, 1)) == 1
    err = capsys.readouterr().err
    assert str(lacking) in err and "reached_F100" in err
    assert not (tmp_path / "c.nc").exists()


def test_bad_chunk_index_exits_2(evo_path, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(_chunk_args(evo_path, tmp_path / "c.nc", 3, 2))
    assert exc.value.code == 2 and "--chunk" in capsys.readouterr().err


@pytest.mark.slow
def test_selection_outputs_e2e(e2e_root):
    sel = contracts.load_selection(e2e_root / "data/test/selection.nc")
    evo = contracts.load_evolution(e2e_root / "data/test/evolution.nc")
    cfg = io.dataset_config(sel)["selection"]
    gens = [g for g in evo["generation"].values if g >= cfg["first_generation"]][:: cfg["stride"]]
    assert sel.sizes["member"] == len(gens) * int(sel["pooled"].sum())
    assert sel.sizes["duplet"] == 36
    assert bool(sel["fallback_used"]) == (not bool(evo["reached_F100"].any()))
    chosen = evo["best_genotype"].sel(run=int(sel["chosen_run"]), generation=int(sel["chosen_generation"]))
    np.testing.assert_array_equal(sel["chosen_genotype"].values, chosen.values)
    assert int(sel["chosen_member"]) == int(np.argmax(sel["mean_fitness"].values))
    for k in range(cfg["chunks"]):
        assert (e2e_root / f"data/test/selection/chunk{k}.nc").exists()
        assert (e2e_root / f"benchmarks/test/selection/chunk{k}.tsv").exists()
    for ext in ("png", "pdf"):
        assert_figure(e2e_root / f"figures/test/sbotlab-selection-pool.{ext}")
