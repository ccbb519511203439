"""Modelling switches, reconstruction variants, the noise breakdown and the sensitivity statistics."""
import json
import subprocess
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest
import yaml

from conftest import snakemake
from placed import placed_state
from sbotlab.analysis import statistics
from sbotlab.analysis.trials import condition_trials
from sbotlab.data import contracts
from sbotlab.engine import evaluate, sensors, world
from sbotlab.settings import variants
from sbotlab.settings.config import resolve
from sbotlab.stages import noise
from sbotlab.stages import sensitivity as av

ROOT = Path(__file__).resolve().parents[1]
STUDY = yaml.safe_load((ROOT / "config" / "sensitivity.yaml").read_text())["variants"]


# ---------------------------------------------------------------- switches


def _w(**kw):
    return jax_world(world.WorldParams(**kw))


def jax_world(w):
    import jax

    return jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), w)


Z = jnp.asarray(np.array([[0.0, 0.3, 0.5, 0.97], [1.0, 0.61, 0.02, 0.5]], np.float32))
U = jnp.asarray(np.array([[1.0, -1.0, 0.5, 0.7], [-0.25, 0.9, -1.0, 0.0]], np.float32))


def test_default_motor_commands_are_the_additive_rule_bit_for_bit():
    got = np.asarray(world.motor_commands(_w(), Z, U))
    want = np.asarray(jnp.clip(Z + U * np.float32(0.1), 0.0, 1.0))
    assert np.array_equal(got, want)


def test_relative_motor_noise_scales_with_the_command():
    got = np.asarray(world.motor_commands(_w(motor_noise_relative=True), Z, U))
    want = np.clip(np.asarray(Z, np.float64) * (1 + 0.1 * np.asarray(U, np.float64)), 0, 1)
    np.testing.assert_allclose(got, want, atol=1e-6)
    # A stopped wheel (Z = 0) gets no noise; additive noise would move it.
    assert got[0, 0] == 0.0 and np.asarray(world.motor_commands(_w(), Z, U))[0, 0] == pytest.approx(0.1)


def test_motor_levels_round_commands_to_equal_steps():
    got = np.asarray(world.motor_commands(_w(motor_levels=4), Z, U * 0))
    np.testing.assert_array_equal(got, np.round(np.asarray(Z) * 4) / 4)
    assert set(np.unique(got)) <= {0.0, 0.25, 0.5, 0.75, 1.0}


def test_camera_levels_quantise_readings_and_zero_means_continuous():
    s = placed_state([-13.37, 0.0], 0.0, [13.37, 0.0], 180.0)
    noise = jnp.zeros((2, 4))
    cont, _, _ = world.perceive(_w(), s, noise)
    quant, _, _ = world.perceive(_w(camera_levels=50), s, noise)
    cam_c, cam_q = np.asarray(cont)[:, 2:10], np.asarray(quant)[:, 2:10]
    assert not np.all(np.isin(cam_c[cam_c > 0] * 50, np.arange(51)))  # 1 - (26.74 - 5.8) / 50 is off the grid
    np.testing.assert_allclose(cam_q, np.round(cam_c * 50) / 50, atol=1e-7)
    assert np.array_equal(cam_q > 0, cam_c > 0)


def _gripper_at(gap, bearing_deg):
    """L's gripper facing R's turret at ``gap`` cm, R seen ``bearing_deg`` off L's heading; R faces away."""
    d = 2 * world.WorldParams().radius + gap
    b = np.radians(bearing_deg)
    return placed_state([0.0, 0.0], 0.0, [d * np.cos(b), d * np.sin(b)], bearing_deg)


@pytest.mark.parametrize("gap, bearing, default, strict", [
    (0.8, 7.0, True, False),  # inside the default socket, outside the strict one on both counts
    (0.4, 7.0, True, False),  # close enough, but the impact angle is too wide for the strict rule
    (0.8, 3.0, True, False),  # straight enough, but too far
    (0.4, 3.0, True, True),
    (1.2, 3.0, False, False),
])
def test_strict_grip_geometry_rejects_placements_the_default_accepts(gap, bearing, default, strict):
    s = _gripper_at(gap, bearing)
    forward, left, distance, bear = sensors.relative(s.pos, s.head)
    for overrides, want in (({}, default), (STUDY["strict_grip"]["world"], strict)):
        w = world.WorldParams(**overrides)
        got = sensors.in_socket(distance - 2 * w.radius, bear, w.socket_gap, w.impact_max, w.gripper_half_width)
        assert bool(got[0]) is want, (overrides, gap, bearing)
        assert not bool(got[1])  # R does not face L


def test_switches_default_off_give_identical_trials():
    g = np.random.default_rng(0).uniform(-10, 10, (3, 263)).astype(np.float32)
    trials = evaluate.make_trials(7, [(0.0, 0.0), (0.0, np.pi / 2)], 4)
    base = evaluate.run_trials(g, trials)
    off = evaluate.run_trials(g, trials, world_overrides={"motor_noise_relative": False, "motor_levels": 0, "camera_levels": 0})
    on = evaluate.run_trials(g, trials, world_overrides={"motor_levels": 8, "camera_levels": 10})
    for k in base:
        assert np.array_equal(base[k], off[k]), k
    assert any(not np.array_equal(base[k], on[k]) for k in base)


# ---------------------------------------------------------------- sbotlab --world


def test_use_world_applies_under_each_call_and_resets():
    g = np.random.default_rng(1).uniform(-10, 10, (2, 263)).astype(np.float32)
    trials = evaluate.make_trials(3, [(0.0, np.pi)], 8)
    try:
        evaluate.use_world({"motor_levels": 4})
        a = evaluate.run_trials(g, trials)
    finally:
        evaluate.use_world({})
    b = evaluate.run_trials(g, trials, world_overrides={"motor_levels": 4})
    assert all(np.array_equal(a[k], b[k]) for k in a)
    with pytest.raises(ValueError, match="no_such_field"):
        evaluate.use_world({"no_such_field": 1})
    with pytest.raises(ValueError, match="noise_scale"):
        evaluate.use_world({"noise_scale": 0.5})


@pytest.mark.slow  # a pipeline command in its own process
@pytest.mark.parametrize("arg, message", [("{not json", "not valid JSON"), ("[1]", "JSON object"),
                                          ('{"wheel_bass": 8}', "wheel_bass")])
def test_bad_world_option_exits_2_naming_the_problem(arg, message):
    r = subprocess.run([sys.executable, "-m", "sbotlab", "--world", arg, "noise-sweep", "--selection", "x.nc",
                        "--out", "y.nc", "--levels", "0", "--trials", "1", "--seed", "1"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and message in r.stderr


# ---------------------------------------------------------------- variants config


def _config(variants_section):
    cfg = resolve({"scale": "test"}, scales_dir=ROOT / "config" / "scales")
    cfg["variants"] = variants_section
    return cfg


def _schema_validate(cfg):
    from sbotlab.settings.config import validate

    validate(cfg)  # as workflow/rules/common.smk validates


def test_study_variants_resolve_and_validate():
    out = variants.resolve(_config(STUDY), _schema_validate)
    assert list(out) == list(STUDY)
    assert out["sigma_one"]["evolution"]["mutation_sigma"] == 1.0
    assert out["sigma_one"]["evolution"]["runs"] == _config({})["evolution"]["runs"]
    assert json.loads(variants.world_json(out["quantised"])) == {"camera_levels": 50, "motor_levels": 32}


@pytest.mark.parametrize("section, message", [
    ({"baseline": {}}, "reserved"),
    ({"Bad-Name": {}}, "must match"),
    ({"x": {"wrold": {}}}, "wrold"),
    ({"x": {"world": {"motor_levles": 3}}}, "motor_levles"),
    ({"x": {"world": {"motor_levels": -1}}}, "-1"),
    ({"x": {"evolution": {"generatoins": 3}}}, "generatoins"),
    ({"x": {"evolution": {"runs": 0}}}, "0"),
])
def test_bad_variants_are_named(section, message):
    with pytest.raises(ValueError, match=message):
        variants.resolve(_config(section), _schema_validate)


@pytest.mark.slow
def test_bad_variant_stops_snakemake_before_any_job(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("variants:\n  fine: {}\n  x:\n    world: {motor_levles: 3}\n")
    r = snakemake(ROOT, "-n", "--cores", "1", "--configfile", str(cfg), "--config", "scale=test", check=False,
                  timeout=120)
    assert r.returncode != 0 and "motor_levles" in (r.stdout + r.stderr)


# ---------------------------------------------------------------- noise breakdown and statistics


def test_breakdown_all_matches_the_sweep_and_silenced_sources_are_silent():
    g = np.random.default_rng(5).uniform(-10, 10, 263).astype(np.float32)
    levels = [0.0, 0.3, 1.0]
    sweep = noise.sweep(g, levels, 16, seed=11, symmetry_trials=1)
    br = noise.breakdown(g, levels, 16, seed=11)
    np.testing.assert_array_equal(br["F"].sel(component="all").values, sweep["F"].sel(condition="symmetric").values)
    # At level 0 every component is the noiseless trial.
    for c in br.component.values:
        np.testing.assert_array_equal(br["F"].sel(component=c, noise_scale=0.0).values,
                                      br["F"].sel(component="all", noise_scale=0.0).values)
    # Each component is the world with the other sources at zero.
    t = condition_trials("symmetric", 16, 11)
    direct = evaluate.evaluate(g, t, noise_scale=1.0, world_overrides={"dist_noise": 0.0, "angle_noise": 0.0,
                                                                      "init_noise": 0.0}).isel(genotype=0)
    np.testing.assert_array_equal(br["F"].sel(component="motor", noise_scale=1.0).values, direct["F"].values)


def test_the_share_interval_is_exact_and_symmetric_reach():
    # Clopper-Pearson's closed forms at the ends: 0 of n has upper edge 1 - 0.025^(1/n), n of n lower edge 0.025^(1/n)
    assert statistics.binomial_ci(0, 10) == (0.0, pytest.approx(1 - 0.025 ** 0.1, abs=1e-12))
    assert statistics.binomial_ci(10, 10) == (pytest.approx(0.025 ** 0.1, abs=1e-12), 1.0)
    lo, hi = statistics.binomial_ci(95, 100)
    assert 0.88 < lo < 0.95 < hi < 0.99
    assert statistics.BINOMIAL_INTERVAL == "Clopper-Pearson"
    levels = [0, 0.01, 0.1, 1]
    assert av.symmetric_reach(levels, [1, 1, 1, 1], [0, 0.5, 0.96, 0.99]) == 0.1
    assert av.symmetric_reach(levels, [1, 1, 1, 1], [0, 0.96, 0.5, 0.99]) == 1  # must stay reached
    assert np.isnan(av.symmetric_reach(levels, [1, 1, 1, 1], [0, 0, 0, 0.5]))
    assert np.isnan(av.symmetric_reach(levels, [0, 0, 0, 0], [0, 0, 0, 0]))  # nothing succeeds: not reached


def test_the_share_interval_is_scipy_s_beta_quantiles_bit_for_bit():
    """binomial_ci takes scipy.special's inverse incomplete beta (lighter to import): the same bits as
    scipy.stats.beta.ppf, so every interval in every dataset and chapter is unchanged."""
    from scipy.stats import beta

    a = (1 - statistics.CI_LEVEL) / 2
    for n in (1, 2, 3, 4, 10, 20, 36, 100, 1000):
        for k in sorted({0, 1, n // 3, n // 2, n - 1, n}):
            lo, hi = statistics.binomial_ci(k, n)
            assert lo == (0.0 if k == 0 else float(beta.ppf(a, k, n - k + 1))), (k, n)
            assert hi == (1.0 if k == n else float(beta.ppf(1 - a, k + 1, n - k))), (k, n)


def test_paired_tie():
    rng = np.random.default_rng(0)
    chosen = rng.uniform(90, 100, 500)
    assert statistics.paired_tie(chosen + rng.normal(0, 1, 500), chosen)[2]
    assert not statistics.paired_tie(chosen - 5 + rng.normal(0, 1, 500), chosen)[2]


# ---------------------------------------------------------------- the test-scale study, end to end


@pytest.mark.slow
def test_variants_run_at_the_test_scale_and_the_chapter_renders_them(e2e_root):
    data = e2e_root / "data" / "test"
    cfg = yaml.safe_load((e2e_root / "config" / "scales" / "test.yaml").read_text())
    names = list(cfg["variants"])
    assert names == ["quantised"] and not (data / "variants" / "baseline").exists()  # the baseline is the main results
    for name in names:
        for ds in ("evolution.nc", "selection.nc", "posteval.nc", "noise_sweep.nc", "noise_breakdown.nc",
                   "phases.nc", "pool_roles.nc", "run_findings.nc"):
            assert (data / "variants" / name / ds).exists(), (name, ds)
        provenance = json.loads((data / "variants" / name / "config.json").read_text())
        assert provenance["world"] == cfg["variants"][name]["world"]
    # A variant's own settings reach its jobs: the quantised variant runs one evolutionary run.

    assert contracts.load_evolution(data / "variants" / "quantised" / "evolution.nc").sizes["run"] == 1
    # Its world is really another world: the same seed, another evolution (the fitness records, not the
    # embedded config, which differs whatever the world does).
    base = contracts.load_evolution(data / "evolution.nc").sel(run=[1])
    other = contracts.load_evolution(data / "variants" / "quantised" / "evolution.nc")
    assert list(other.run.values) == [1]
    assert not np.array_equal(base.mean_fitness.values, other.mean_fitness.values)
    summary = contracts.load_variants_summary(data / "variants_summary.nc")
    assert list(summary.variant.values) == ["baseline", *names]
    page = (e2e_root / "book" / "_build" / "test" / "html" / "sensitivity.html").read_text()
    for name in ["baseline", *names]:
        assert f">{name}<" in page, name
    assert "Does the strategy skip the RA-phase" in page and "Selection ties" in page
    assert "Every run, not only the chosen controller" in page
    # each variant is read on every run's best controller: as many runs as the variant evolved
    assert [int(summary.runs_read.sel(variant=n)) for n in ["baseline", *names]] == [
        contracts.load_evolution((data if n == "baseline" else data / "variants" / n) / "evolution.nc").sizes["run"]
        for n in ["baseline", *names]]


def _traces(amplitude_deg, period_steps=10, offset_deg=20.0, ra_steps=60, end=80):
    """One successful hand-made trial, built from the traces contract: L holds R 20 degrees off its heading and
    swings by +-amplitude, then turns straight at R for the last steps and grips."""
    steps = np.arange(251)
    t = steps * 0.2
    head_l = np.where(steps < ra_steps, offset_deg + amplitude_deg * np.sin(2 * np.pi * steps / period_steps), 0.0)
    heading = np.stack([head_l, np.full_like(head_l, 180.0)], axis=-1)[None]
    pos = np.broadcast_to(np.array([[-10.0, 0.0], [10.0, 0.0]]), (1, len(steps), 2, 2))
    return contracts.TRACES.build(heading=heading, pos=pos, gripper=[0], end_step=[end], time=t, other_sizes=1)


def test_ra_diagnostics_tell_a_weak_oscillation_from_none():
    # Swing of +-1.5 degree every 2 s: turning rates up to 4.7 degree/s, under the detector's 10 degree/s.
    weak = av.ra_diagnostics(_traces(1.5))
    assert weak["ra_share"][0] == 0.0 and weak["ra_share"][-1] == 1.0
    assert weak["t_gripping_median_s"] == pytest.approx(12.0, abs=0.5)
    assert weak["sign_changes_per_s_median"] > 0.5
    # No swing at all: no threshold finds an RA phase.
    none = av.ra_diagnostics(_traces(0.0))
    assert none["ra_share"] == [0.0, 0.0, 0.0] and none["sign_changes_per_s_median"] == 0.0
    # A strong swing is found at the detector's own threshold.
    assert av.ra_diagnostics(_traces(5.0))["ra_share"][0] == 1.0


def test_compiled_trials_match_the_original_additive_motor_rule_bit_for_bit(monkeypatch):
    """Inside the compiled kernel, not only eagerly: XLA may contract a * b + c differently."""
    import jax

    g = np.random.default_rng(0).uniform(-10, 10, (8, 263)).astype(np.float32)
    trials = evaluate.make_trials(5, [(0.0, np.pi / 2), (np.pi, 0.0), (0.0, 0.0)], 8)
    jax.clear_caches()
    now = evaluate.run_trials(g, trials)

    def original(w, z, noise):  # the rule before the switches existed
        return jnp.clip(z + noise * (w.motor_noise * w.noise_scale), 0.0, 1.0)

    monkeypatch.setattr(world, "motor_commands", original)
    monkeypatch.setattr(world, "quantise", lambda x, levels: x)
    jax.clear_caches()
    try:
        before = evaluate.run_trials(g, trials)
    finally:
        monkeypatch.undo()
        jax.clear_caches()
    for k in now:
        assert np.array_equal(now[k], before[k]), k
