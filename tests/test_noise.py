"""Noise sweep (Fig. 5): trials, symmetry at noise 0, statistics, schema, command line."""
from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from conftest import assert_figure
from sbotlab.analysis import statistics, trials
from sbotlab.data import contracts, io
from sbotlab.engine import ctrnn, evaluate
from sbotlab.stages import noise


def random_genotype(seed):
    return np.random.default_rng(seed).uniform(-ctrnn.GENE_RANGE, ctrnn.GENE_RANGE, ctrnn.GENOTYPE_LENGTH)


def write_selection(path, genotype, run=3, generation=17):
    """A selection.nc built from its contract, holding ``genotype`` as the chosen controller."""
    ds = contracts.SELECTION.build(sizes={"member": 1, "duplet": 1, "evolution_run": 1},
                                   chosen_genotype=genotype, chosen_run=run, chosen_generation=generation)
    io.write_dataset(ds, path, contract=contracts.SELECTION)
    return path


# ---------------------------------------------------------------- trials


def test_condition_duplets():
    asym = trials.condition_duplets("asymmetric")
    sym = trials.condition_duplets("symmetric")
    plus = trials.condition_duplets("symmetric+1")
    assert asym.shape == (28, 2) and sym.shape == (8, 2) and plus.shape == (8, 2)
    assert not np.any(np.isclose(asym[:, 0], asym[:, 1]))
    np.testing.assert_array_equal(sym[:, 0], sym[:, 1])
    np.testing.assert_allclose(np.degrees(plus[:, 0] - plus[:, 1]), 1.0, atol=1e-9)
    np.testing.assert_array_equal(plus[:, 1], sym[:, 1])
    np.testing.assert_allclose(np.degrees(sym[:, 0]), np.arange(8) * 45.0)
    with pytest.raises(ValueError, match="condition must be one of"):
        trials.condition_duplets("sideways")


def test_round_robin_trials_cover_duplets_evenly_and_keep_their_keys():
    d = trials.condition_duplets("symmetric")
    tr = trials.round_robin_trials(5, d, 20, stream=(1,))
    assert len(tr) == 20
    np.testing.assert_array_equal(tr.duplet, np.arange(20) % 8)
    np.testing.assert_array_equal(tr.repeat, np.arange(20) // 8)
    # the keys are those make_trials gives the same (duplet, repeat): independent of the batch
    full = evaluate.make_trials(5, d, 3, stream=(1,))
    for i in range(20):
        j = int(np.flatnonzero((full.duplet == tr.duplet[i]) & (full.repeat == tr.repeat[i]))[0])
        np.testing.assert_array_equal(tr.key[i], full.key[j])
        assert tr.distance[i] == full.distance[j]


def test_symmetric_and_plus_one_share_keys_and_distances():
    a = trials.condition_trials("symmetric", 16, 3003)
    b = trials.condition_trials("symmetric+1", 16, 3003)
    c = trials.condition_trials("asymmetric", 16, 3003)
    np.testing.assert_array_equal(a.key, b.key)
    np.testing.assert_array_equal(a.distance, b.distance)
    np.testing.assert_allclose(np.degrees(b.alpha - a.alpha), 1.0, atol=1e-9)
    assert not np.array_equal(a.key, c.key)


# ---------------------------------------------------------------- symmetry at noise 0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noise0_symmetric_starts_stay_exactly_symmetric(seed):
    g = random_genotype(seed)
    sym = trials.condition_trials("symmetric", 16, 11)
    rec = evaluate.record(g, sym, noise_scale=0.0)
    y, pos = rec["y"].values, rec["pos"].values
    np.testing.assert_array_equal(y[:, :, 0], y[:, :, 1])  # hidden states bitwise equal
    np.testing.assert_array_equal(pos[:, :, 1], -pos[:, :, 0])  # point symmetry
    np.testing.assert_array_equal(rec["inputs"].values[:, :, 0], rec["inputs"].values[:, :, 1])
    np.testing.assert_array_equal(rec["outputs"].values[:, :, 0], rec["outputs"].values[:, :, 1])
    assert np.all(rec["gripper"].values == -1)
    ds = evaluate.evaluate(g, sym, noise_scale=0.0)
    assert np.all(ds["gripper"].values == -1)
    check = noise.symmetry_check(g, sym)
    assert check["bitwise_identical_fraction"] == 1.0
    assert check["point_symmetric_fraction"] == 1.0
    assert check["max_abs_dy"] == 0.0
    assert check["any_gripper"] is False


def test_one_degree_or_noise_breaks_the_symmetry():
    """The negative control: the same check does detect asymmetry."""
    g = random_genotype(0)
    plus = trials.condition_trials("symmetric+1", 8, 11)
    check = noise.symmetry_check(g, plus)
    assert check["bitwise_identical_fraction"] < 1.0 and check["max_abs_dy"] > 0
    sym = trials.condition_trials("symmetric", 8, 11)
    rec = evaluate.record(g, sym, noise_scale=0.1)
    assert not np.array_equal(rec["y"].values[:, :, 0], rec["y"].values[:, :, 1])


def test_sweep_at_noise0_symmetric_condition_has_no_gripper():
    ds = noise.sweep(random_genotype(1), [0.0, 1.0], 16, seed=7, symmetry_trials=16)
    at0 = ds.sel(condition="symmetric", noise_scale=0.0)
    assert np.all(at0["gripper"].values == -1)
    assert not at0["success"].any()
    assert ds["sym0_bitwise_identical_fraction"].item() == 1.0
    assert ds["sym0_n_trials"].item() == 16
    assert ds.attrs["sym0_gripper_chosen_trials"] == 0
    assert ds["sym0_ulp_n_trials"].item() == 16
    assert 0.0 <= ds["sym0_ulp_success_rate"].item() <= 1.0
    assert ds["sym0_ulp_rad"].item() == pytest.approx(4.768e-7, rel=1e-3)


def test_ulp_trials_differ_by_one_float32_step():
    sym = trials.condition_trials("symmetric", 8, 3)
    ulp = noise.ulp_trials(sym)
    a32, b32 = np.asarray(ulp.alpha, np.float32), np.asarray(ulp.beta, np.float32)
    assert np.all(a32 != b32)
    np.testing.assert_allclose(a32.astype(np.float64) - b32, noise.ULP_RAD, rtol=0.5)
    np.testing.assert_array_equal(ulp.key, sym.key)


# ---------------------------------------------------------------- statistics and schema


def test_bootstrap_ci():
    lo, hi = statistics.bootstrap_mean_ci(np.full((2, 50), 3.0))
    np.testing.assert_array_equal(lo, 3.0)
    np.testing.assert_array_equal(hi, 3.0)
    x = np.random.default_rng(0).normal(10.0, 2.0, 400)
    lo, hi = statistics.bootstrap_mean_ci(x, seed=1)
    assert lo < x.mean() < hi
    expected = 2 * 1.96 * x.std(ddof=1) / np.sqrt(len(x))
    assert abs((hi - lo) - expected) < 0.15 * expected


def test_sweep_schema_and_summaries():
    levels = [0.1, 0.0, 1.0]
    ds = noise.sweep(random_genotype(2), levels, 12, seed=9, symmetry_trials=4)
    assert dict(ds.sizes) == {"condition": 3, "noise_scale": 3, "trial": 12}
    assert list(ds.condition.values) == list(trials.CONDITIONS)
    np.testing.assert_array_equal(ds.noise_scale.values, [0.0, 0.1, 1.0])  # sorted
    for name in ("F", "success", "gripper", "n_collisions", "end_step"):
        assert ds[name].dims == ("condition", "noise_scale", "trial")
    for name in ("alpha", "beta", "distance", "duplet", "repeat"):
        assert ds[name].dims == ("condition", "trial")
    np.testing.assert_array_equal(ds.success.values, ds.gripper.values >= 0)
    np.testing.assert_allclose(ds.mean_fitness.values, ds.F.values.mean(axis=-1))
    np.testing.assert_allclose(ds.success_rate.values, ds.success.values.mean(axis=-1))
    assert np.all(ds.fitness_ci_low <= ds.mean_fitness + 1e-12)
    assert np.all(ds.fitness_ci_high >= ds.mean_fitness - 1e-12)
    sym = ds.sel(condition="symmetric")
    np.testing.assert_array_equal(sym.alpha, sym.beta)
    np.testing.assert_allclose(ds.sel(condition="symmetric+1").alpha - sym.beta, 1.0, atol=1e-9)
    # each level's numbers are those of evaluate() on the same trials at that level
    tr = trials.condition_trials("asymmetric", 12, 9)
    direct = evaluate.evaluate(random_genotype(2), tr, noise_scale=0.1).isel(genotype=0)
    np.testing.assert_array_equal(ds.F.sel(condition="asymmetric", noise_scale=0.1).values, direct.F.values)


def test_sweep_rejects_bad_levels():
    with pytest.raises(ValueError, match="noise levels"):
        noise.sweep(random_genotype(0), [0.0, -0.1], 4, seed=1)
    with pytest.raises(ValueError, match="distinct"):
        noise.sweep(random_genotype(0), [0.1, 0.1], 4, seed=1)


# ---------------------------------------------------------------- selection loader and command line


def test_load_chosen_genotype(tmp_path):
    g = random_genotype(4)
    path = write_selection(tmp_path / "selection.nc", g)
    got, info = trials.load_chosen_genotype(path)
    np.testing.assert_array_equal(got, g)
    assert info["chosen_run"] == 3 and info["chosen_generation"] == 17
    with pytest.raises(io.DatasetError, match="missing.nc"):
        trials.load_chosen_genotype(tmp_path / "missing.nc")
    bad = tmp_path / "bad.nc"
    io.write_dataset(xr.Dataset({"something": ("gene", g)}), bad)
    with pytest.raises(io.DatasetError, match="bad.nc.*selection dataset contract.*missing data variable 'chosen_genotype'"):
        trials.load_chosen_genotype(bad)
    short = write_selection(tmp_path / "short.nc", g[:10])  # meets the contract, but is no controller
    with pytest.raises(io.DatasetError, match=r"short.nc: chosen_genotype has shape \(10,\)"):
        trials.load_chosen_genotype(short)


def test_cli_noise_sweep_and_figure(tmp_path, capsys):
    from sbotlab import cli

    sel = write_selection(tmp_path / "selection.nc", random_genotype(5))
    out = tmp_path / "noise_sweep.nc"
    rc = cli.main(["noise-sweep", "--selection", str(sel), "--out", str(out), "--levels", "0", "0.1", "1",
                   "--trials", "8", "--seed", "3"])
    assert rc == 0 and out.exists()
    ds = contracts.load_noise_sweep(out, required=contracts.NOISE_SWEEP.data_vars)  # levels hold 0: sym0_* too
    assert ds.attrs["seed"] == 3 and ds.attrs["selection_chosen_run"] == 3
    png = tmp_path / "fig" / "fig5.png"
    assert cli.main(["figure", "fig5", str(out), "--out", str(png)]) == 0
    assert png.exists() and png.with_suffix(".pdf").exists()
    # a missing selection fails with a message naming the file
    rc = cli.main(["noise-sweep", "--selection", str(tmp_path / "nope.nc"), "--out", str(out), "--levels", "0", "1",
                   "--trials", "8", "--seed", "3"])
    assert rc == 1 and "nope.nc" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        cli.main(["noise-sweep", "--selection", str(sel), "--out", str(out), "--levels", "0", "-1",
                  "--trials", "8", "--seed", "3"])
    assert exc.value.code == 2


# ---------------------------------------------------------------- end to end


@pytest.mark.slow
def test_noise_sweep_outputs(e2e_root):
    from sbotlab.settings.config import resolve

    cfg = resolve({"scale": "test"}, scales_dir=e2e_root / "config" / "scales")["noise"]
    # the levels hold 0, so the optional sym0_* variables must be there too
    ds = contracts.load_noise_sweep(e2e_root / "data/test/noise_sweep.nc", required=contracts.NOISE_SWEEP.data_vars)
    assert dict(ds.sizes) == {"condition": 3, "noise_scale": len(cfg["levels"]), "trial": cfg["trials"]}
    np.testing.assert_allclose(ds.noise_scale.values, sorted(cfg["levels"]))
    assert ds.attrs["seed"] == cfg["seed"]
    # exact symmetry at noise 0 in the sweep itself
    assert ds["sym0_bitwise_identical_fraction"].item() == 1.0
    assert np.all(ds.gripper.sel(condition="symmetric", noise_scale=0.0).values == -1)
    assert_figure(e2e_root / "figures/test/fig5.png")
    assert_figure(e2e_root / "figures/test/fig5.pdf")
