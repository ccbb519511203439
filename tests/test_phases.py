"""Phase analysis: detection on synthetic traces with known phases, spectra, classifier, schemas, command line."""
from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from conftest import assert_figure
from sbotlab.analysis import behaviour, statistics, trials
from sbotlab.data import contracts
from sbotlab.engine import ctrnn
from sbotlab.stages import phases

DT = 0.2
STEPS = 251
T_RA, T_GP, T_GRIP = 40, 150, 200  # known phase boundaries of the synthetic trials
F_OSC = 0.5  # Hz
RULE = behaviour.PhaseRule()


def oscillating_heading(base, amplitude_deg, f, steps, phase=0.0):
    t = np.arange(steps) * DT
    return base + amplitude_deg * np.sin(2 * np.pi * f * t + phase)


def synthetic_trial(gripper=1, oscillate=True, success=True):
    """Headings, positions and hidden states of one trial with known phases.

    The robots sit on the x axis (L at -x, R at +x): far apart (40 cm) and
    turning steadily slowly in the starting phase, 20 cm apart afterwards.
    In the RA phase both heading angles oscillate at F_OSC around a bearing of
    60 degrees; from T_GP the gripper heads straight at its partner while the
    grippee keeps oscillating; the grip closes at T_GRIP.
    """
    steps = np.arange(STEPS)
    x = np.where(steps < T_RA, 20.0, 10.0)
    pos = np.zeros((STEPS, 2, 2))
    pos[:, 0, 0] = -x
    pos[:, 1, 0] = x
    # bearing b means heading = direction to partner - b
    to_partner = np.array([0.0, 180.0])
    bearing = np.zeros((STEPS, 2))
    bearing[:T_RA] = 60.0 + 0.5 * steps[:T_RA, None]  # slow drift: 2.5 degree/s, below the amplitude
    bearing[:T_RA] -= bearing[T_RA - 1] - 60.0  # continuous at T_RA
    amp = 8.0 if oscillate else 0.0  # 8 degree at 0.5 Hz: turning-rate amplitude 25 degree/s
    for r in range(2):
        bearing[T_RA:, r] = 60.0 + oscillating_heading(0.0, amp, F_OSC, STEPS - T_RA, phase=r * 1.0)
    end = T_GRIP if success else STEPS - 1
    if success:
        bearing[T_GP - 1:, gripper] = 0.0  # turns onto its partner at step T_GP - 1, then goes straight
    heading = to_partner[None, :] - bearing
    y = np.zeros((STEPS, 2, ctrnn.N_HIDDEN))
    if success:
        y[:, gripper, 0] = 2.0  # neuron 1: high in the future gripper from the start
        y[:, 1 - gripper, 0] = -2.0
        y[T_GP:, gripper, 1] = 3.0  # neuron 2: on in the gripper during the gripping phase
    return pos, heading, y, end, (gripper if success else -1)


def synthetic_traces(specs):
    """A traces.nc-like dataset from a list of synthetic_trial kwargs, plus a condition per trial."""
    parts = [synthetic_trial(**{k: v for k, v in s.items() if k != "condition"}) for s in specs]
    pos = np.stack([p[0] for p in parts]).astype(np.float32)
    heading = np.stack([p[1] for p in parts]).astype(np.float32)
    y = np.stack([p[2] for p in parts]).astype(np.float32)
    # add a little trial-specific jitter to the hidden states
    rng = np.random.default_rng(0)
    y = y + rng.normal(0, 0.05, y.shape).astype(np.float32)
    N = len(specs)
    steps = np.arange(STEPS)
    return contracts.TRACES.build(
        pos=pos, heading=heading, y=y, gripper=[p[4] for p in parts], end_step=[p[3] for p in parts],
        genotype=np.zeros(ctrnn.GENOTYPE_LENGTH),  # all biases 0: Z(y + bias) = Z(y)
        step=steps, time=steps * DT, robot=["L", "R"], neuron=np.arange(1, 11),
        condition=[s.get("condition", "asymmetric") for s in specs], alpha=np.zeros(N), beta=np.zeros(N),
        other_sizes=1, attrs={"noise_scale": 1.0},
    )


def signals(trace):
    pos, heading = trace[0], trace[1]
    omega = behaviour.turning_rate(heading.T, DT)  # (robot, steps)
    bearing, distance = behaviour.bearing_and_distance(pos, heading)
    return omega, bearing.T, distance


# ---------------------------------------------------------------- signals


def test_turning_rate_and_bearing_on_hand_made_geometry():
    heading = np.array([[170.0, -175.0, -160.0]])  # crosses +-180
    np.testing.assert_allclose(behaviour.turning_rate(heading, 0.2), [[0.0, 75.0, 75.0]])
    pos = np.array([[[0.0, 0.0], [10.0, 10.0]]])  # L at origin, R at (10, 10)
    bearing, distance = behaviour.bearing_and_distance(pos, np.array([[0.0, 180.0]]))
    np.testing.assert_allclose(bearing, [[45.0, 45.0]])  # each sees the other 45 deg to its left (point symmetry)
    np.testing.assert_allclose(distance, [np.sqrt(200.0)])


def test_sign_change_events_ignore_small_excursions():
    omega = np.array([0, 20, 5, -5, 20, -20, -3, 3, 15, 0])
    ev = behaviour.sign_change_events(omega, 10.0)
    np.testing.assert_array_equal(np.flatnonzero(ev), [5, 8])  # 20 -> -20 and -20 -> 15 only
    np.testing.assert_array_equal(behaviour.window_count(ev, 3), [0, 0, 0, 0, 1, 1, 1, 1, 1, 1])


# ---------------------------------------------------------------- phase detection


def test_detect_phases_of_a_synthetic_successful_trial():
    trace = synthetic_trial(gripper=1)
    omega, bearing, distance = signals(trace)
    ph = behaviour.detect_trial(omega, bearing, distance, trace[3], trace[4], RULE)
    assert ph.t_gp == T_GP
    assert abs(ph.t_ra - T_RA) <= RULE.window // 2  # the centred window reaches back half its width
    assert not ph.ra_skipped
    labels = ph.labels
    assert np.all(labels[: ph.t_ra] == 0)
    assert np.all(labels[ph.t_ra:T_GP] == 1)
    assert np.all(labels[T_GP:T_GRIP] == 2)
    assert labels[T_GRIP] == 3
    assert np.all(labels[T_GRIP + 1:] == -1)


def test_gripper_robot_matters():
    """The same trial read with the other robot as gripper has no straight approach at the grip."""
    trace = synthetic_trial(gripper=0)
    omega, bearing, distance = signals(trace)
    good = behaviour.detect_trial(omega, bearing, distance, trace[3], 0, RULE)
    wrong = behaviour.detect_trial(omega, bearing, distance, trace[3], 1, RULE)
    assert good.t_gp == T_GP
    assert wrong.t_gp > T_GRIP - 5


def test_ra_skipped_without_oscillation():
    trace = synthetic_trial(gripper=1, oscillate=False)
    omega, bearing, distance = signals(trace)
    ph = behaviour.detect_trial(omega, bearing, distance, trace[3], trace[4], RULE)
    assert ph.ra_skipped and ph.t_ra == -1
    assert ph.t_gp == T_GP
    assert np.all(ph.labels[:T_GP] == 0) and not np.any(ph.labels == 1)


def test_failed_trial_has_no_gripping_phase():
    trace = synthetic_trial(success=False)
    omega, bearing, distance = signals(trace)
    ph = behaviour.detect_trial(omega, bearing, distance, trace[3], -1, RULE)
    assert ph.t_gp == -1 and not ph.ra_skipped
    assert not np.any(ph.labels >= 2)
    assert np.all(ph.labels[ph.t_ra:STEPS - 1] == 1)


def test_far_robots_are_not_in_ra_phase():
    trace = synthetic_trial(gripper=1)
    omega, bearing, distance = signals(trace)
    ph = behaviour.detect_trial(omega, bearing, distance + 100.0, trace[3], 1, RULE)
    assert ph.ra_skipped


# ---------------------------------------------------------------- spectrum and classifier


@pytest.mark.parametrize("f", [0.3, 0.7, 1.2])
def test_dominant_frequency_of_a_known_oscillation(f):
    t = np.arange(120) * DT
    rng = np.random.default_rng(1)
    x = 25 * np.sin(2 * np.pi * f * t + 0.4) + 3.0 * t + rng.normal(0, 2, len(t))  # trend removed by detrending
    peak, freqs, power = statistics.dominant_frequency(x, 1 / DT)
    assert abs(peak - f) < 0.03
    assert freqs.max() == pytest.approx(2.5)


def test_dominant_frequency_of_a_constant_is_nan():
    assert np.isnan(statistics.dominant_frequency(np.full(50, 3.0), 5.0)[0])


def test_cv_accuracy():
    rng = np.random.default_rng(2)
    y = np.repeat([0, 1], 40)
    X = rng.normal(0, 1, (80, 10))
    X_sep = X + 5.0 * y[:, None] * np.eye(10)[0]  # Bayes accuracy 99 %
    assert statistics.cv_accuracy(X_sep, y) > 0.9
    acc = statistics.cv_accuracy(X, y)
    assert 0.25 < acc < 0.75
    assert np.isnan(statistics.cv_accuracy(X[:44], y[:44]))  # only 4 of class 1: fewer than 5 folds
    w, b = statistics.fit_lda(X_sep, y)
    assert w[0] > 0 and np.all(np.abs(w[1:]) < w[0] / 3)  # the informative feature dominates


# ---------------------------------------------------------------- the analysis on synthetic traces


SPECS = (
    [{"gripper": g, "condition": c} for g in (0, 1) for c in ("asymmetric", "symmetric") for _ in range(5)]
    + [{"success": False, "condition": "symmetric"}, {"gripper": 1, "oscillate": False, "condition": "asymmetric"}]
)


@pytest.fixture(scope="module")
def analysed():
    return phases.analyse(synthetic_traces(SPECS))


def test_analyse_known_answers(analysed):
    ds = analysed
    n = len(SPECS)
    assert ds.sizes["trial"] == n
    assert ds.n_trials.sel(group="all") == n
    assert ds.n_success.sel(group="all") == n - 1
    assert ds.n_gripper_L.sel(group="all") == 10 and ds.n_gripper_R.sel(group="all") == 11
    np.testing.assert_array_equal(ds.t_gripping.values[:20], T_GP)
    dur = ds.duration.values
    np.testing.assert_allclose(dur[:20, 2], (T_GRIP - T_GP) * DT)
    assert np.all(np.abs(dur[:20, 0] - T_RA * DT) <= RULE.window // 2 * DT)
    assert np.isnan(dur[20, 2])  # the failure has no gripping phase
    assert ds.ra_skipped.values[21] and not ds.ra_skipped.values[:21].any()
    assert ds.ra_skip_fraction.sel(group="asymmetric", outcome="success") == pytest.approx(1 / 11)
    assert ds.ra_skip_fraction.sel(group="symmetric", outcome="failure") == 0.0
    # oscillation frequency of both roles in the RA phase
    f = ds.ra_frequency.values[:20]
    np.testing.assert_allclose(f, F_OSC, atol=0.06)
    # activation: Z(2) for neuron 1 of the gripper throughout, Z(3) for neuron 2 in its gripping phase
    z = lambda v: 1 / (1 + np.exp(-v))
    act = ds.activation
    np.testing.assert_allclose(act.sel(role="gripper", neuron=1).values, z(2.0), atol=0.01)
    np.testing.assert_allclose(act.sel(role="grippee", neuron=1).values, z(-2.0), atol=0.01)
    assert act.sel(role="gripper", phase="gripping", neuron=2) == pytest.approx(z(3.0), abs=0.01)
    assert act.sel(role="gripper", phase="RA", neuron=2) == pytest.approx(0.5, abs=0.01)
    assert act.sel(role="grippee", phase="gripping", neuron=2) == pytest.approx(0.5, abs=0.01)
    assert ds.activation_n.sel(role="gripper", phase="RA") == 20
    assert ds.activation_n.sel(role="gripper", phase="gripping") == 21
    # roles are written in y_L - y_R from the start: perfectly predictable
    acc = ds.role_accuracy.sel(group="all").values
    assert np.nanmin(acc[1:T_GRIP]) == 1.0
    assert ds.role_predictable_time.sel(group="all") <= DT
    assert np.all(np.isnan(acc[T_GRIP:]))  # no successful trial still running
    # symmetry breaking: |y_L - y_R| about 4 (neuron 1), more in the gripping phase
    assert ds.ydist.values[0, 10] == pytest.approx(4.0, abs=0.3)
    assert np.isnan(ds.ydist.values[0, T_GRIP + 1])
    assert ds.attrs["example_trial"] in range(20)


def test_analyse_schema(analysed):
    ds = analysed
    expected = {
        "duration": ("trial", "phase"), "phase_label": ("trial", "step"), "ra_frequency": ("trial", "role"),
        "activation": ("role", "phase", "neuron"), "activation_n": ("role", "phase"), "ydist": ("trial", "step"),
        "ydist_quantiles": ("trace_condition", "quantile", "step"), "growth_rate": ("trial",),
        "role_accuracy": ("group", "step"), "ra_skip_fraction": ("group", "outcome"),
        "example_activation": ("step", "robot", "neuron"), "ra_spectrum": ("role", "frequency"),
    }
    for name, dims in expected.items():
        assert ds[name].dims == dims, name
    assert list(ds.phase.values) == list(behaviour.PHASES)
    assert list(ds.role.values) == list(phases.ROLES)
    assert ds.attrs["rule_amplitude"] == RULE.amplitude


def test_per_quantity_functions_give_the_dataset_s_variables(analysed):
    tr = phases.read_traces(synthetic_traces(SPECS))
    ph = phases.detect_phases(tr)
    parts = {**phases.phase_records(ph), "duration": phases.phase_durations(tr, ph), **phases.ra_oscillation(tr, ph),
             **phases.symmetry_breaking(tr, ph), **phases.role_predictability(tr), **phases.ra_skips(tr, ph)}
    for name, da in parts.items():
        assert da.dims == analysed[name].dims, name
        np.testing.assert_array_equal(da.values, analysed[name].values, err_msg=name)
    np.testing.assert_array_equal(parts["ra_spectrum"]["frequency"].values, analysed.frequency.values)


def test_trace_signals_are_the_single_trial_signals():
    traces = synthetic_traces(SPECS[:2])
    omega, bearing, distance = behaviour.trace_signals(traces.heading.values, traces.pos.values, DT)
    for n in range(2):
        trace = (traces.pos.values[n].astype(np.float64), traces.heading.values[n].astype(np.float64))
        one = signals(trace)
        np.testing.assert_array_equal(omega[n].T, one[0])
        np.testing.assert_array_equal(bearing[n].T, one[1])
        np.testing.assert_array_equal(distance[n], one[2])


def test_analyse_with_no_success_reports_zero_counts_not_numbers():
    ds = phases.analyse(synthetic_traces([{"success": False}, {"success": False, "condition": "symmetric"}]))
    assert int(ds.n_success.sel(group="all")) == 0
    assert np.all(ds.activation_n.values == 0)
    assert np.all(np.isnan(ds.activation.values))
    assert np.all(np.isnan(ds.ra_frequency.values))
    assert np.all(np.isnan(ds.role_accuracy.values))
    assert ds.attrs["example_trial"] == -1


# ---------------------------------------------------------------- recording and command line


def test_trace_trials_split():
    tr, names = trials.trace_trials(11, 4004)
    assert len(tr) == 11 and list(names).count("asymmetric") == 6
    sym = names == "symmetric"
    np.testing.assert_array_equal(tr.alpha[sym], tr.beta[sym])
    assert not np.any(np.isclose(tr.alpha[~sym], tr.beta[~sym]))


@pytest.mark.slow  # three stages' commands end to end
def test_cli_traces_phases_figures(tmp_path):
    from sbotlab import cli
    from test_noise import random_genotype, write_selection

    sel = write_selection(tmp_path / "selection.nc", random_genotype(3))
    traces = tmp_path / "traces.nc"
    assert cli.main(["traces", "--selection", str(sel), "--out", str(traces), "--trials", "8", "--seed", "4"]) == 0
    tr = contracts.load_traces(traces)
    assert tr.sizes["trial"] == 8 and tr.sizes["step"] == 251
    assert tr["y"].dtype == np.float32 and tr["pos"].dtype == np.float32
    assert list(tr.condition.values) == ["asymmetric"] * 4 + ["symmetric"] * 4
    raw = xr.open_dataset(traces, engine="h5netcdf")
    assert raw["y"].encoding.get("zlib") or raw["y"].encoding.get("compression") == "gzip"
    raw.close()
    out = tmp_path / "phases.nc"
    assert cli.main(["phases", str(traces), "--out", str(out)]) == 0
    ds = contracts.load_phases(out)
    assert ds.sizes["trial"] == 8
    figs = {k: tmp_path / "fig" / f"sbotlab-phases-{k}.png" for k in ("durations", "activation", "example", "symmetry")}
    for k, png in figs.items():
        assert cli.main(["figure", png.stem, str(out), "--out", str(png)]) == 0
    assert all(p.exists() and p.with_suffix(".pdf").exists() for p in figs.values())


def test_phases_figures_with_successes(tmp_path, analysed):
    from sbotlab.plots import phases as plot
    from sbotlab.plots.common import save_figure

    for fn in (plot.plot_durations, plot.plot_activation, plot.plot_example, plot.plot_symmetry):
        # PNG only: test_cli_traces_phases_figures checks the PDFs of the same figures
        written = save_figure(fn(analysed, {"scale": "test"}), tmp_path / f"{fn.__name__}.png", formats=("png",))
        assert written
        for p in written:
            assert_figure(p)


# ---------------------------------------------------------------- end to end


@pytest.mark.slow
def test_phases_outputs(e2e_root):
    from sbotlab.settings.config import resolve

    cfg = resolve({"scale": "test"}, scales_dir=e2e_root / "config" / "scales")["phases"]
    tr = xr.open_dataset(e2e_root / "data/test/traces.nc", engine="h5netcdf")
    assert tr.sizes["trial"] == cfg["trials"]
    for name in ("pos", "heading", "y", "inputs", "outputs", "gripper", "end_step", "genotype"):
        assert name in tr
    assert tr["y"].dtype == np.float32
    ds = xr.open_dataset(e2e_root / "data/test/phases.nc", engine="h5netcdf")
    assert ds.sizes["trial"] == cfg["trials"]
    assert ds.duration.dims == ("trial", "phase") and ds.activation.dims == ("role", "phase", "neuron")
    assert int(ds.n_trials.sel(group="all")) == cfg["trials"]
    assert int(ds.n_success.sel(group="all")) == int((tr.gripper >= 0).sum())
    for name in ("durations", "activation", "example", "symmetry"):
        assert_figure(e2e_root / f"figures/test/sbotlab-phases-{name}.png")
