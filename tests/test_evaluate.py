"""Batch evaluation: symmetry, determinism, batch invariance, bad input."""
import numpy as np
import pytest

from sbotlab.engine import ctrnn, evaluate, orientations, rows

FIELDS = ("F", "A", "C", "S", "d_rr", "n_collisions", "n_contacts", "gripped", "gripper", "end_step", "gs_steps")
TRACES = ("pos", "heading", "aperture", "y", "inputs", "outputs", "collision", "contact", "active")


@pytest.fixture(scope="module")
def genotypes():
    return np.random.default_rng(42).uniform(-10, 10, (3, ctrnn.GENOTYPE_LENGTH)).astype(np.float32)


@pytest.fixture(scope="module")
def trials():
    return evaluate.make_trials(123, orientations.duplets(4), 4)


def test_dataset_layout(genotypes, trials):
    ds = evaluate.evaluate(genotypes, trials)
    assert dict(ds.sizes) == {"genotype": 3, "trial": 40}
    for name in FIELDS:
        assert name in ds
    np.testing.assert_allclose(ds.F, ds.A * ds.C * ds.S)
    assert set(np.unique(ds.alpha)) == {0.0, 90.0, 180.0, 270.0}
    assert ((ds.end_step >= 1) & (ds.end_step <= 250)).all()
    assert (ds.gripped == (ds.gripper >= 0)).all()
    np.testing.assert_allclose(evaluate.mean_fitness(genotypes, trials), ds.F.mean("trial"))


def test_symmetric_duplets_stay_bitwise_symmetric():
    d8 = orientations.duplets(8)
    sym = d8[orientations.is_symmetric(d8)]
    assert len(sym) == 8
    trials = evaluate.make_trials(9, sym, 1)
    travelled = 0.0
    for seed in range(4):
        g = np.random.default_rng(seed).uniform(-10, 10, ctrnn.GENOTYPE_LENGTH)
        rec = evaluate.record(g, trials, noise_scale=0.0)
        # Not vacuous: over many steps the camera readings change (turning or driving).
        assert rec.active.sum() > 8 * 200 and np.ptp(rec.inputs.values[:, :, 0, 2:10], axis=1).max() > 0.1
        pos = rec.pos.values[:, :, 0]
        travelled = max(travelled, float(np.hypot(*np.moveaxis(pos - pos[:, :1], -1, 0)).max()))
        L, R = rec.isel(robot=0), rec.isel(robot=1)
        for name in ("inputs", "y", "outputs", "aperture"):
            np.testing.assert_array_equal(L[name].values, R[name].values, err_msg=name)
        np.testing.assert_array_equal(R.pos.values, -L.pos.values)
        dh = (R.heading.values - L.heading.values) % 360.0
        np.testing.assert_allclose(np.minimum(dh, 360 - dh), 180.0, atol=1e-3)
    assert travelled > 20.0  # some of these controllers drive far from the start


def test_trials_replace_and_make():
    t = evaluate.make_trials(2, orientations.duplets(4), 2)  # 20 trials, not 6 fields
    shifted = t._replace(alpha=t.alpha + 1.0)
    assert isinstance(shifted, evaluate.Trials) and len(shifted) == 20
    np.testing.assert_array_equal(shifted.alpha, t.alpha + 1.0)
    np.testing.assert_array_equal(shifted.key, t.key)
    assert len(evaluate.Trials._make(list(t))) == 20


def test_datasets_carry_cf_attributes(genotypes, trials):
    ds = evaluate.evaluate(genotypes[:1], trials.subset([0, 1]))
    rec = evaluate.record(genotypes[0], trials.subset([0]))
    for d in (ds, rec):
        for name in list(d.data_vars) + ["alpha", "beta", "distance", "duplet", "repeat"]:
            assert d[name].attrs.get("long_name"), name
    for name in ("F", "A", "C", "S", "d_rr", "n_collisions", "end_step", "gs_steps"):
        assert "units" in ds[name].attrs, name
    assert ds.d_rr.attrs["units"] == "cm" and rec.pos.attrs["units"] == "cm" and rec.time.attrs["units"] == "s"


def test_asymmetric_duplet_breaks_symmetry():
    # The check above can fail: with alpha != beta the two robots see different things.
    trials = evaluate.make_trials(9, np.radians([[0.0, 90.0]]), 1)
    rec = evaluate.record(np.random.default_rng(0).uniform(-10, 10, 263), trials, noise_scale=0.0)
    assert not np.array_equal(rec.inputs.isel(robot=0).values, rec.inputs.isel(robot=1).values)


def test_noise_breaks_symmetry():
    trials = evaluate.make_trials(9, [[0.0, 0.0]], 1)
    rec = evaluate.record(np.random.default_rng(0).uniform(-10, 10, 263), trials, noise_scale=1.0)
    assert not np.array_equal(rec.y.isel(robot=0).values, rec.y.isel(robot=1).values)


def test_determinism(genotypes, trials):
    a = evaluate.evaluate(genotypes, trials)
    b = evaluate.evaluate(genotypes, evaluate.make_trials(123, orientations.duplets(4), 4))
    for name in FIELDS:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    ra = evaluate.record(genotypes[0], trials.subset(slice(0, 5)))
    rb = evaluate.record(genotypes[0], trials.subset(slice(0, 5)))
    for name in TRACES:
        np.testing.assert_array_equal(ra[name].values, rb[name].values, err_msg=name)
    c = evaluate.evaluate(genotypes, evaluate.make_trials(124, orientations.duplets(4), 4))
    assert not np.array_equal(a.d_rr.values, c.d_rr.values)  # another seed, other noise


def test_trial_keys_do_not_depend_on_the_batch():
    full = evaluate.make_trials(5, orientations.duplets(4), 4)
    part = evaluate.make_trials(5, orientations.duplets(4)[:3], 2)
    idx = [i for i in range(len(full)) if full.duplet[i] < 3 and full.repeat[i] < 2]
    np.testing.assert_array_equal(full.subset(idx).key, part.key)
    np.testing.assert_array_equal(full.subset(idx).distance, part.distance)
    assert len(np.unique(full.key, axis=0)) == len(full)
    other = evaluate.make_trials(5, orientations.duplets(4), 4, stream=(1,))
    assert not np.array_equal(other.key, full.key)


def test_each_trial_s_key_is_the_documented_fold_of_seed_stream_duplet_and_repeat():
    """make_trials computes its keys in one padded call (rows.call_rows); each is still jax.random's own
    fold of (seed, *stream, duplet, repeat), split into (distance, run) keys, trial by trial."""
    import jax

    duplets = orientations.duplets(4)
    t = evaluate.make_trials(9, duplets, 3, stream=(2, 7), distance_range=(5.0, 25.0))
    assert len(t) == 30 and rows.call_rows(len(t)) == 64  # padded: 34 rows computed for nothing
    for i in (0, 1, 13, 29):
        k = jax.random.fold_in(jax.random.fold_in(jax.random.key(9), 2), 7)
        k = jax.random.fold_in(jax.random.fold_in(k, int(t.duplet[i])), int(t.repeat[i]))
        dist_key, sim_key = jax.random.split(k)
        np.testing.assert_array_equal(t.key[i], np.asarray(jax.random.key_data(sim_key), np.uint32))
        assert t.distance[i] == 5.0 + 20.0 * float(jax.random.uniform(dist_key, ()))
        assert (t.alpha[i], t.beta[i]) == tuple(duplets[t.duplet[i]])


def test_compiled_call_sizes_are_few_powers_of_two():
    sizes = {rows.call_rows(n) for n in range(1, rows.TRAJECTORY_ROWS_PER_CALL + 1)}
    assert sizes == {64, 128, 256, 512}  # four compilations serve every trajectory call
    for n in (1, 63, 64, 65, 300, 512, 513, 4000):
        c = rows.call_rows(n)
        assert c >= n and c % rows.PAD_MULTIPLE == 0 and c & (c - 1) == 0, n
    # the estimator counts what the calls compute: full calls, then the last one padded
    assert rows.computed_rows(1100) == 2 * 512 + 128 and rows.computed_rows(1024) == 1024


def test_batch_invariance(genotypes, trials):
    ref = evaluate.evaluate(genotypes, trials)
    # Single trials, other offsets and orders.
    for idx in ([7], [0, 1, 2], list(range(5, 40, 3)), [39, 3, 17]):
        part = evaluate.evaluate(genotypes, trials.subset(idx))
        for name in FIELDS:
            np.testing.assert_array_equal(part[name].values, ref[name].values[:, idx], err_msg=f"{name} {idx}")
    one = evaluate.evaluate(genotypes[1], trials)
    for name in FIELDS:
        np.testing.assert_array_equal(one[name].values[0], ref[name].values[1], err_msg=name)
    # The same trials padded out to a batch of 23 x 40 rows (several pad blocks).
    many = np.concatenate([np.random.default_rng(1).uniform(-10, 10, (20, 263)).astype(np.float32), genotypes])
    res = evaluate.evaluate(many, trials)
    for name in FIELDS:
        np.testing.assert_array_equal(res[name].values[20:], ref[name].values, err_msg=name)


def test_record_batch_invariance_and_agreement(genotypes, trials):
    ref = evaluate.record(genotypes[2], trials)
    for idx in ([11], [30, 2, 9]):
        part = evaluate.record(genotypes[2], trials.subset(idx))
        for name in TRACES + ("gripper", "end_step", "n_collisions"):
            np.testing.assert_array_equal(part[name].values, ref[name].values[idx], err_msg=name)
    ev = evaluate.evaluate(genotypes[2], trials).isel(genotype=0)
    np.testing.assert_array_equal(ref.end_step.values, ev.end_step.values)
    np.testing.assert_array_equal(ref.n_collisions.values, ev.n_collisions.values)
    np.testing.assert_array_equal(ref.gripper.values, ev.gripper.values)
    final = ref.pos.values[:, -1]
    d = np.hypot(*np.moveaxis(final[:, 1] - final[:, 0], -1, 0))
    np.testing.assert_allclose(d, ev.d_rr.values, rtol=1e-6)
    assert (ref.collision.sum("step") == ref.n_collisions).all()


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda t: evaluate.evaluate(np.zeros(262), t), "263 genes"),
        (lambda t: evaluate.evaluate(np.r_[np.zeros(262), np.nan], t), "non-finite"),
        (lambda t: evaluate.evaluate(np.r_[np.zeros(262), np.inf], t), "non-finite"),
        (lambda t: evaluate.evaluate(np.zeros(263), t, noise_scale=-0.1), "noise_scale"),
        (lambda t: evaluate.evaluate(np.zeros(263), t, noise_scale=np.nan), "noise_scale"),
        (lambda t: evaluate.record(np.zeros(263), t, noise_scale=-1.0), "noise_scale"),
        (lambda t: evaluate.record(np.zeros((2, 263)), t), "one genotype"),
        (lambda t: evaluate.evaluate(np.zeros(263), t.subset([])), "zero trials"),
        (lambda t: evaluate.record(np.zeros(263), t.subset([])), "zero trials"),
        (lambda t: evaluate.make_trials(0, [[0.0, 1.0, 2.0]], 1), "duplets"),
        (lambda t: evaluate.make_trials(0, [[0.0, np.nan]], 1), "non-finite"),
        (lambda t: evaluate.make_trials(0, [[0.0, 0.0]], 0), "repeats"),
        (lambda t: evaluate.make_trials(-1, [[0.0, 0.0]], 1), "seed"),
        (lambda t: evaluate.make_trials(0, [[0.0, 0.0]], 1, distance_range=(30, 25)), "distance_range"),
        (lambda t: evaluate.make_trials(0, np.zeros((0, 2)), 1), "at least one"),
        (lambda t: evaluate.make_trials(0, [[0.0, 0.0]], 1, stream=(-1,)), "stream"),
        (lambda t: evaluate.evaluate(np.zeros((0, 263)), t), "zero genotypes"),
        (lambda t: evaluate.evaluate(np.zeros(263), t._replace(beta=t.beta[:3])), "Trials.beta"),
        (lambda t: evaluate.evaluate(np.zeros(263), t._replace(key=t.key[:, :1])), "Trials.key"),
        (lambda t: evaluate.evaluate(np.zeros(263), t, world_overrides={"bogus": 1}), "bogus"),
        (lambda t: evaluate.evaluate(np.zeros(263), t, world_overrides={"noise_scale": 0.0}), "noise_scale"),
        (lambda t: t._replace(gamma=t.alpha), "gamma"),
    ],
)
def test_bad_input_raises_value_error(trials, call, message):
    with pytest.raises(ValueError, match=message):
        call(trials)


def test_bench_prints_one_json_object(capsys):
    import json

    from sbotlab.tools import bench

    assert bench.main(["--json", "--genotypes", "2", "--trials", "3", "--repeats", "1"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    r = json.loads(out[0])
    assert r["batch_shape"] == [2, 3] and 6 <= r["trial_steps"] <= 2 * 3 * 250
    assert r["padded_trial_steps"] >= r["trial_steps"] and r["ns_per_trial_step"] > 0
    for key in ("compile_s", "peak_rss_mb", "device", "cpu", "jax"):
        assert key in r
    assert bench.main(["--genotypes", "1", "--trials", "1", "--repeats", "1"]) == 0
    assert "ns per trial-step" in capsys.readouterr().out
    for bad in (["--genotypes", "0"], ["--noise-scale", "-1"]):
        with pytest.raises(SystemExit) as exc:
            bench.main(bad)
        assert exc.value.code == 2


def test_demo_prints_one_trial_and_rejects_bad_input(capsys):
    from sbotlab import cli

    assert cli.main(["demo", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    for name in ("F", "A", "C", "S", "d_rr", "n_collisions", "gripped", "gripper", "end_step", "gs_steps"):
        assert any(line.split(":")[0].strip() == name for line in out.splitlines()), name
    for bad, message in ((["--alpha", "nan"], "non-finite"), (["--seed", "-1"], "seed")):
        with pytest.raises(SystemExit) as exc:
            cli.main(["demo", *bad])
        assert exc.value.code == 2 and message in capsys.readouterr().err
