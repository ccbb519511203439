"""Behavioural phases and neural dynamics of the chosen controller (section 6.1 and 6.2).

``sbotlab traces`` records full per-step traces (positions, headings, hidden
states, inputs, outputs) of the chosen controller at the normal noise level
over ``phases.trials`` trials: the first half from the 28 asymmetric Theta_8
duplets, the second half from the 8 symmetric ones (round-robin over the
duplets).  ``sbotlab phases`` reads them and detects the paper's phases from
behaviour alone with the rule below, then measures durations, the heading
oscillation, the activations by role and phase, and symmetry breaking.

Behavioural signals (per trial, step t and robot)
-------------------------------------------------
turning rate
    omega(t) = wrap(heading(t) - heading(t-1)) / dt, degree/s (omega(0) = 0).
bearing
    the direction of the partner's centre in the robot's own frame, degree in
    (-180, 180]; 0 = straight ahead.
distance
    centre-to-centre distance d(t), cm.

Phase rule (``PhaseRule`` holds the thresholds)
-----------------------------------------------
oscillating
    a robot oscillates at step t when its turning rate changes sign at least
    ``min_sign_changes`` times within the centred window of ``window`` steps,
    counting only changes between excursions beyond +-``amplitude`` degree/s
    (the default 10 degree/s lies above the largest turning rate the motor
    noise alone can cause, 8.3 degree/s).
gripping phase
    in a successful trial, the last stretch before the grip in which the
    s-bot-gripper heads straight at the other robot: |bearing| <
    ``straight_bearing`` and |omega| < ``amplitude`` at every step, allowing
    gaps of up to ``gap`` steps.  It starts at step t_gp and ends at the grip.
role-allocation (RA) phase
    from the first step t_ra before t_gp (before the end of a failed trial)
    at which the robots are near each other (d < ``near_distance``) and at
    least one of them oscillates, up to t_gp.  If fewer than
    ``min_ra_steps`` such steps exist the trial *skips* the RA phase.
starting phase
    from step 0 to t_ra (to t_gp when the RA phase is skipped).
grip
    the step at which the grip closes (end_step of a successful trial).

Step labels (``phase_label``): 0 starting, 1 RA, 2 gripping, 3 grip, -1 outside
the trial (after its end, or the final step of a failed trial).  Failed
trials have no gripping phase and no roles; they enter the phase durations
and RA-skip fractions but not the by-role analyses.

Everything by role uses the successful trials only; ``phases.nc`` records how
many there were per condition and role, and every summary that has too few
trials is NaN rather than estimated.
"""
from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np
import xarray as xr

from .. import contracts
from ..cli import UsageError, load_workflow_config, writable_output
from ..io import write_dataset
from .noise import condition_duplets, load_chosen_genotype, round_robin_trials

PHASES = ("starting", "RA", "gripping")
LABELS = {0: "starting", 1: "RA", 2: "gripping", 3: "grip", -1: "outside"}
ROLES = ("gripper", "grippee")
TRACE_CONDITIONS = ("asymmetric", "symmetric")
GROUPS = ("asymmetric", "symmetric", "all")
OUTCOMES = ("success", "failure", "all")
NFFT = 512
TRACE_FLOAT_VARS = ("pos", "heading", "aperture", "y", "inputs", "outputs")


class PhaseRule(NamedTuple):
    """Thresholds of the phase-detection rule (see the module docstring)."""

    amplitude: float = 10.0  # degree/s: turning excursions that count for sign changes
    window: int = 25  # steps (5 s) of the centred oscillation window
    min_sign_changes: int = 2
    near_distance: float = 35.0  # cm
    straight_bearing: float = 15.0  # degree
    gap: int = 2  # steps of tolerance in the straight approach
    min_ra_steps: int = 5
    min_spectrum_steps: int = 16  # RA steps needed for a spectrum (3.2 s)


class RoleRule(NamedTuple):
    """Settings of the role-predictability classifier."""

    folds: int = 5
    shrinkage: float = 0.1
    accuracy_threshold: float = 0.8
    seed: int = 0


# ---------------------------------------------------------------- behavioural signals


def wrap_degrees(a):
    """Angles wrapped to [-180, 180)."""
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def turning_rate(heading, dt):
    """omega(t) = wrap(heading(t) - heading(t-1)) / dt along the last axis (step); omega(0) = 0."""
    h = np.asarray(heading, dtype=np.float64)
    d = wrap_degrees(np.diff(h, axis=-1)) / float(dt)
    return np.concatenate([np.zeros(h.shape[:-1] + (1,)), d], axis=-1)


def bearing_and_distance(pos, heading):
    """Bearing of the partner in each robot's frame (degree) and the distance (cm).

    pos (..., robot=2, xy=2), heading (..., robot=2) degree -> bearing (..., 2), distance (...).
    """
    pos = np.asarray(pos, dtype=np.float64)
    rel = pos[..., ::-1, :] - pos
    angle = np.degrees(np.arctan2(rel[..., 1], rel[..., 0]))
    bearing = wrap_degrees(angle - np.asarray(heading, dtype=np.float64))
    distance = np.linalg.norm(pos[..., 1, :] - pos[..., 0, :], axis=-1)
    return bearing, distance


def sign_change_events(omega, amplitude):
    """Boolean array: True at steps where omega crosses to the opposite excursion (beyond +-amplitude)."""
    w = np.asarray(omega, dtype=np.float64)
    s = np.where(w > amplitude, 1, np.where(w < -amplitude, -1, 0))
    T = s.shape[-1]
    idx = np.where(s != 0, np.arange(T), 0)
    idx = np.maximum.accumulate(idx, axis=-1)
    filled = np.take_along_axis(s, idx, axis=-1)  # last non-zero sign up to t (0 before the first)
    prev = np.concatenate([np.zeros(s.shape[:-1] + (1,), s.dtype), filled[..., :-1]], axis=-1)
    return (s != 0) & (prev != 0) & (s != prev)


def window_count(events, window):
    """Number of True entries in the centred window of ``window`` steps around each step (last axis)."""
    e = np.asarray(events, dtype=np.int64)
    T = e.shape[-1]
    half = int(window) // 2
    c = np.concatenate([np.zeros(e.shape[:-1] + (1,), np.int64), np.cumsum(e, axis=-1)], axis=-1)
    hi = np.minimum(np.arange(T) + half + 1, T)
    lo = np.maximum(np.arange(T) - half, 0)
    return c[..., hi] - c[..., lo]


def oscillating(omega, rule: PhaseRule = PhaseRule()):
    """True where the turning rate oscillates (see the module docstring)."""
    return window_count(sign_change_events(omega, rule.amplitude), rule.window) >= rule.min_sign_changes


def _straight_run_start(straight, end, gap):
    """First step of the last run of ``straight`` steps ending at ``end`` (gaps <= ``gap`` allowed)."""
    start = end + 1
    missed = 0
    for t in range(end, 0, -1):
        if straight[t]:
            start = t
            missed = 0
        else:
            missed += 1
            if missed > gap:
                break
    return min(start, end)


class TrialPhases(NamedTuple):
    t_ra: int  # first RA step, -1 if skipped
    t_gp: int  # first gripping-phase step, -1 for a failed trial
    end: int  # last step of the trial (grip step if successful)
    ra_skipped: bool
    labels: np.ndarray  # (steps,) int8


def detect_trial(omega, bearing, distance, end_step, gripper, rule: PhaseRule = PhaseRule()) -> TrialPhases:
    """Phases of one trial from its behaviour.

    omega, bearing: (robot=2, steps); distance: (steps,); end_step: last step
    of the trial; gripper: 0/1 for the gripping robot, -1 for a failure.
    """
    omega = np.asarray(omega, dtype=np.float64)
    bearing = np.asarray(bearing, dtype=np.float64)
    distance = np.asarray(distance, dtype=np.float64)
    n_steps = omega.shape[-1]
    end = int(min(int(end_step), n_steps - 1))
    osc = oscillating(omega, rule)  # (2, steps)
    success = int(gripper) >= 0
    if success:
        g = int(gripper)
        straight = (np.abs(bearing[g]) < rule.straight_bearing) & (np.abs(omega[g]) < rule.amplitude)
        t_gp = _straight_run_start(straight, end, rule.gap)
        limit = t_gp
    else:
        t_gp = -1
        limit = end
    candidates = (distance[:limit] < rule.near_distance) & np.any(osc[:, :limit], axis=0)
    ra_skipped = int(candidates.sum()) < rule.min_ra_steps
    t_ra = -1 if ra_skipped else int(np.argmax(candidates))
    labels = np.full(n_steps, -1, np.int8)
    first_after_start = limit if ra_skipped else t_ra
    labels[:first_after_start] = 0
    if not ra_skipped:
        labels[t_ra:limit] = 1
    if success:
        labels[t_gp:end] = 2
        labels[end] = 3
    return TrialPhases(t_ra, t_gp, end, bool(ra_skipped), labels)


# ---------------------------------------------------------------- spectra


def dominant_frequency(signal, fs, nfft=NFFT):
    """(frequency of the highest non-zero-frequency peak, frequencies, power) of a linearly detrended signal.

    Uses scipy.signal.periodogram with a Hann window, zero-padded to ``nfft``
    points (interpolates the peak; the resolution is still ~fs/len(signal)).
    The frequency is NaN for a constant signal.
    """
    from scipy import signal as sps

    x = np.asarray(signal, dtype=np.float64)
    n = max(int(nfft), len(x))
    f, p = sps.periodogram(x, fs=fs, window="hann", detrend="linear", nfft=n, scaling="density")
    if len(f) < 2 or not np.any(p[1:] > 1e-12 * max(1.0, np.max(np.abs(x)) ** 2)):
        return np.nan, f, p
    return float(f[1:][np.argmax(p[1:])]), f, p


# ---------------------------------------------------------------- classifier


def fit_lda(X, y, shrinkage=0.1):
    """Linear discriminant with a shrunk pooled covariance: (w, b), predict class 1 where X @ w + b > 0.

    The nearest-centroid rule in the metric of the pooled within-class
    covariance S, shrunk towards (trace S / d) I by ``shrinkage`` so that it
    stays invertible with few trials; equal class priors.
    """
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y).astype(bool)
    m0, m1 = X[~y].mean(axis=0), X[y].mean(axis=0)
    centred = np.concatenate([X[~y] - m0, X[y] - m1])
    d = X.shape[1]
    S = centred.T @ centred / max(len(X) - 2, 1)
    scale = np.trace(S) / d
    if not scale > 0:
        scale = 1.0
    S = (1 - shrinkage) * S + shrinkage * scale * np.eye(d)
    w = np.linalg.solve(S, m1 - m0)
    return w, -0.5 * float(w @ (m0 + m1))


def predict_lda(model, X):
    w, b = model
    return np.asarray(X, np.float64) @ w + b > 0


def stratified_folds(y, folds, rng):
    """Fold index per sample, classes spread evenly over the folds."""
    y = np.asarray(y)
    fold = np.empty(len(y), np.int64)
    for cls in np.unique(y):
        idx = np.flatnonzero(y == cls)
        idx = idx[rng.permutation(len(idx))]
        fold[idx] = np.arange(len(idx)) % folds
    return fold


def cv_accuracy(X, y, rule: RoleRule = RoleRule()):
    """Stratified k-fold accuracy of the linear discriminant; NaN when a class has fewer samples than folds."""
    y = np.asarray(y).astype(int)
    counts = np.bincount(y, minlength=2)
    if len(counts) != 2 or counts.min() < rule.folds:
        return np.nan
    X = np.asarray(X, dtype=np.float64)
    fold = stratified_folds(y, rule.folds, np.random.default_rng(rule.seed))
    correct = 0
    for k in range(rule.folds):
        train, test = fold != k, fold == k
        model = fit_lda(X[train], y[train], rule.shrinkage)
        correct += int(np.sum(predict_lda(model, X[test]) == y[test]))
    return correct / len(y)


# ---------------------------------------------------------------- recording


def trace_trials(n_trials: int, seed: int):
    """(Trials, condition names per trial): first half asymmetric, second half symmetric."""
    from .. import evaluate

    n_trials = int(n_trials)
    if n_trials < 2:
        raise ValueError(f"phases need at least 2 trials (one per condition), got {n_trials}")
    n_asym = n_trials - n_trials // 2
    parts = [
        round_robin_trials(seed, condition_duplets("asymmetric"), n_asym, stream=(0,)),
        round_robin_trials(seed, condition_duplets("symmetric"), n_trials - n_asym, stream=(1,)),
    ]
    trials = evaluate.Trials(*(np.concatenate([a, b]) for a, b in zip(*parts)))
    names = np.array(["asymmetric"] * n_asym + ["symmetric"] * (n_trials - n_asym))
    return trials, names


def record_traces(genotype, n_trials: int, seed: int, noise_scale: float = 1.0) -> xr.Dataset:
    """The ``traces.nc`` dataset: evaluate.record of the chosen controller, float32, with its genotype."""
    from .. import evaluate

    trials, names = trace_trials(n_trials, seed)
    rec = evaluate.record(genotype, trials, noise_scale=noise_scale)
    rec = rec.assign_coords(
        trial=("trial", np.arange(len(trials))),
        condition=("trial", names.astype(str)),
    )
    for name in TRACE_FLOAT_VARS:
        rec[name] = rec[name].astype(np.float32)
    rec["genotype"] = ("gene", np.asarray(genotype, np.float64), {"long_name": "the recorded controller"})
    rec.attrs["noise_scale"] = float(noise_scale)
    return rec


def compression_encoding(ds: xr.Dataset, level: int = 4) -> dict:
    """zlib + shuffle for every data variable of ``ds``."""
    return {name: {"zlib": True, "complevel": int(level), "shuffle": True} for name in ds.data_vars}


def set_encoding(ds: xr.Dataset, encoding: dict) -> xr.Dataset:
    for name, enc in encoding.items():
        ds[name].encoding.update(enc)
    return ds


# ---------------------------------------------------------------- the analysis


def analyse(traces: xr.Dataset, rule: PhaseRule = PhaseRule(), role_rule: RoleRule = RoleRule()) -> xr.Dataset:
    """The ``phases.nc`` dataset from a ``traces.nc`` dataset."""
    from .. import ctrnn

    dt = float(traces["time"].values[1] - traces["time"].values[0])
    fs = 1.0 / dt
    N = traces.sizes["trial"]
    n_steps = traces.sizes["step"]
    heading = traces["heading"].values.astype(np.float64)  # trial, step, robot
    pos = traces["pos"].values.astype(np.float64)  # trial, step, robot, xy
    y = traces["y"].values.astype(np.float64)  # trial, step, robot, neuron
    gripper = traces["gripper"].values.astype(int)
    end_step = traces["end_step"].values.astype(int)
    condition = np.asarray(traces["condition"].values).astype(str)
    bias = np.asarray(ctrnn.decode(np.asarray(traces["genotype"].values, np.float32)).bias, np.float64)
    act = 1.0 / (1.0 + np.exp(-(y + bias)))  # Z(y + bias): trial, step, robot, neuron

    omega = np.moveaxis(turning_rate(np.moveaxis(heading, 1, -1), dt), -1, 1)  # trial, step, robot
    bearing, distance = bearing_and_distance(pos, heading)

    t_ra = np.full(N, -1, np.int32)
    t_gp = np.full(N, -1, np.int32)
    skipped = np.zeros(N, bool)
    labels = np.full((N, n_steps), -1, np.int8)
    durations = np.full((N, len(PHASES)), np.nan)
    freq = np.full((N, len(ROLES)), np.nan)
    spectra = {r: [] for r in ROLES}
    spec_freq = None
    act_trial = np.full((N, len(ROLES), len(PHASES), ctrnn.N_HIDDEN), np.nan)
    for n in range(N):
        ph = detect_trial(omega[n].T, bearing[n].T, distance[n], end_step[n], gripper[n], rule)
        t_ra[n], t_gp[n], skipped[n], labels[n] = ph.t_ra, ph.t_gp, ph.ra_skipped, ph.labels
        for p in range(len(PHASES)):
            durations[n, p] = np.sum(ph.labels == p) * dt
        if gripper[n] < 0:
            durations[n, 2] = np.nan  # no gripping phase in a failed trial
            continue
        g = gripper[n]
        role_robot = (g, 1 - g)
        for p in range(len(PHASES)):
            mask = ph.labels == p
            if mask.any():
                for r, robot in enumerate(role_robot):
                    act_trial[n, r, p] = act[n, mask, robot].mean(axis=0)
        ra = ph.labels == 1
        if ra.sum() >= rule.min_spectrum_steps:
            for r, robot in enumerate(role_robot):
                f_peak, f, p = dominant_frequency(omega[n, ra, robot], fs)
                freq[n, r] = f_peak
                spec_freq = f
                if np.isfinite(f_peak):
                    spectra[ROLES[r]].append(p / p.sum())

    success = gripper >= 0
    group_masks = {"asymmetric": condition == "asymmetric", "symmetric": condition == "symmetric", "all": np.ones(N, bool)}
    outcome_masks = {"success": success, "failure": ~success, "all": np.ones(N, bool)}

    # Activation by role and phase: trial means, averaged over successful trials having that phase.
    valid = np.isfinite(act_trial[..., 0])  # trial, role, phase
    activation_n = valid.sum(axis=0).astype(np.int32)
    activation = np.full((len(ROLES), len(PHASES), ctrnn.N_HIDDEN), np.nan)
    for r in range(len(ROLES)):
        for p in range(len(PHASES)):
            if activation_n[r, p]:
                activation[r, p] = act_trial[valid[:, r, p], r, p].mean(axis=0)

    # Symmetry breaking: |y_L - y_R| over time.
    active_step = np.arange(n_steps)[None, :] <= end_step[:, None]
    ydist = np.linalg.norm(y[:, :, 0] - y[:, :, 1], axis=-1)
    ydist = np.where(active_step, ydist, np.nan)
    growth = np.full(N, np.nan)
    growth_pre = np.full(N, np.nan)
    time = traces["time"].values
    for n in range(N):
        ra = (labels[n] == 1) & (ydist[n] > 0)
        if ra.sum() >= rule.min_ra_steps:
            growth[n] = np.polyfit(time[ra], np.log(ydist[n, ra]), 1)[0]
        growth_pre[n] = _growth_before_grip(time, ydist[n], t_gp[n] if t_gp[n] > 0 else end_step[n], rule.min_ra_steps)
    curves = np.full((len(TRACE_CONDITIONS), 3, n_steps), np.nan)
    curve_n = np.zeros((len(TRACE_CONDITIONS), n_steps), np.int32)
    for c, cond in enumerate(TRACE_CONDITIONS):
        sel = ydist[group_masks[cond]]
        curve_n[c] = np.sum(np.isfinite(sel), axis=0)
        if len(sel):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN steps after every trial ended
                curves[c] = np.nanquantile(sel, [0.25, 0.5, 0.75], axis=0)

    # Role predictability: linear discriminant on y_L - y_R at step t (trials still running).
    feats = y[:, :, 0] - y[:, :, 1]
    label_l = (gripper == 0).astype(int)
    accuracy = np.full((len(GROUPS), n_steps), np.nan)
    chance = np.full((len(GROUPS), n_steps), np.nan)
    n_used = np.zeros((len(GROUPS), n_steps), np.int32)
    t_predict = np.full(len(GROUPS), np.nan)
    for k, grp in enumerate(GROUPS):
        for t in range(n_steps):
            use = group_masks[grp] & success & (end_step > t)
            n_used[k, t] = int(use.sum())
            if not use.any():
                continue
            frac = label_l[use].mean()
            chance[k, t] = max(frac, 1 - frac)
            accuracy[k, t] = cv_accuracy(feats[use, t], label_l[use], role_rule)
        ok = np.flatnonzero(accuracy[k] >= role_rule.accuracy_threshold)
        if len(ok):
            t_predict[k] = time[ok[0]]

    # Counts and RA-skip fractions.
    n_trials = np.array([group_masks[g].sum() for g in GROUPS], np.int32)
    n_success = np.array([(group_masks[g] & success).sum() for g in GROUPS], np.int32)
    n_grip_l = np.array([(group_masks[g] & (gripper == 0)).sum() for g in GROUPS], np.int32)
    n_grip_r = np.array([(group_masks[g] & (gripper == 1)).sum() for g in GROUPS], np.int32)
    skip_frac = np.full((len(GROUPS), len(OUTCOMES)), np.nan)
    skip_n = np.zeros((len(GROUPS), len(OUTCOMES)), np.int32)
    for i, g in enumerate(GROUPS):
        for j, o in enumerate(OUTCOMES):
            m = group_masks[g] & outcome_masks[o]
            skip_n[i, j] = int(m.sum())
            if m.any():
                skip_frac[i, j] = skipped[m].mean()

    # Mean RA spectra per role.
    if spec_freq is None:
        from scipy.signal import periodogram

        spec_freq = periodogram(np.zeros(rule.min_spectrum_steps), fs=fs, nfft=max(NFFT, rule.min_spectrum_steps))[0]
    mean_spec = np.full((len(ROLES), len(spec_freq)), np.nan)
    for r, role in enumerate(ROLES):
        if spectra[role]:
            mean_spec[r] = np.mean(spectra[role], axis=0)

    ex = _example_trial(success, skipped, durations, labels)
    ex_act = act[ex] if ex >= 0 else np.full((n_steps, 2, ctrnn.N_HIDDEN), np.nan)
    ex_labels = labels[ex] if ex >= 0 else np.full(n_steps, -1, np.int8)
    ex_omega = omega[ex] if ex >= 0 else np.full((n_steps, 2), np.nan)

    coords = {
        "trial": ("trial", np.arange(N)),
        "condition": ("trial", condition),
        "step": ("step", traces["step"].values),
        "time": ("step", time, {"units": "s"}),
        "phase": ("phase", list(PHASES)),
        "role": ("role", list(ROLES)),
        "neuron": ("neuron", np.arange(1, ctrnn.N_HIDDEN + 1)),
        "group": ("group", list(GROUPS)),
        "outcome": ("outcome", list(OUTCOMES)),
        "trace_condition": ("trace_condition", list(TRACE_CONDITIONS)),
        "quantile": ("quantile", [0.25, 0.5, 0.75]),
        "frequency": ("frequency", spec_freq, {"units": "Hz"}),
        "robot": ("robot", ["L", "R"]),
    }
    ds = xr.Dataset(
        {
            "gripper": ("trial", gripper.astype(np.int8), {"long_name": "gripping robot: 0 L, 1 R, -1 none"}),
            "success": ("trial", success),
            "end_step": ("trial", end_step.astype(np.int32)),
            "alpha": ("trial", traces["alpha"].values, {"units": "degree"}),
            "beta": ("trial", traces["beta"].values, {"units": "degree"}),
            "t_ra": ("trial", t_ra, {"long_name": "first RA-phase step, -1 if skipped"}),
            "t_gripping": ("trial", t_gp, {"long_name": "first gripping-phase step, -1 for failures"}),
            "ra_skipped": ("trial", skipped),
            "duration": (("trial", "phase"), durations, {"units": "s", "long_name": "phase duration (NaN: no such phase)"}),
            "phase_label": (("trial", "step"), labels,
                            {"long_name": "0 starting, 1 RA, 2 gripping, 3 grip, -1 outside the trial"}),
            "ra_frequency": (("trial", "role"), freq,
                             {"units": "Hz", "long_name": "dominant frequency of the turning rate in the RA phase"}),
            "ra_spectrum": (("role", "frequency"), mean_spec,
                            {"long_name": "mean normalised periodogram of the RA turning rate"}),
            "activation": (("role", "phase", "neuron"), activation,
                           {"long_name": "mean Z(y + bias) per neuron (mean of trial means)"}),
            "activation_n": (("role", "phase"), activation_n, {"long_name": "successful trials with that phase"}),
            "ydist": (("trial", "step"), ydist.astype(np.float32), {"long_name": "|y_L - y_R| (Euclidean)"}),
            "ydist_quantiles": (("trace_condition", "quantile", "step"), curves),
            "ydist_n": (("trace_condition", "step"), curve_n, {"long_name": "trials running at that step"}),
            "growth_rate": ("trial", growth, {"units": "1/s", "long_name": "slope of log |y_L - y_R| in the RA phase"}),
            "growth_rate_pregrip": ("trial", growth_pre, {
                "units": "1/s",
                "long_name": "slope of log |y_L - y_R| from step 1 until it first reaches 90 % of its maximum "
                             "before the gripping phase (the trial end for failures)"}),
            "role_accuracy": (("group", "step"), accuracy,
                              {"long_name": f"{role_rule.folds}-fold CV accuracy of a linear discriminant predicting the gripper from y_L - y_R"}),
            "role_chance": (("group", "step"), chance, {"long_name": "majority-class fraction"}),
            "role_n": (("group", "step"), n_used, {"long_name": "successful trials still running"}),
            "role_predictable_time": ("group", t_predict,
                                      {"units": "s", "long_name": f"first time CV accuracy >= {role_rule.accuracy_threshold}"}),
            "n_trials": ("group", n_trials),
            "n_success": ("group", n_success),
            "n_gripper_L": ("group", n_grip_l),
            "n_gripper_R": ("group", n_grip_r),
            "ra_skip_fraction": (("group", "outcome"), skip_frac, {"long_name": "fraction of trials that skip the RA phase"}),
            "ra_skip_n": (("group", "outcome"), skip_n, {"long_name": "trials behind the fraction"}),
            "example_activation": (("step", "robot", "neuron"), ex_act, {"long_name": "Z(y + bias) in the example trial"}),
            "example_phase": ("step", ex_labels),
            "example_turning_rate": (("step", "robot"), ex_omega, {"units": "degree/s"}),
        },
        coords=coords,
        attrs={
            "example_trial": int(ex),
            "example_gripper": int(gripper[ex]) if ex >= 0 else -1,
            **{f"rule_{k}": v for k, v in rule._asdict().items()},
            **{f"role_{k}": v for k, v in role_rule._asdict().items()},
            "noise_scale": float(traces.attrs.get("noise_scale", np.nan)),
        },
    )
    return ds


def _growth_before_grip(time, ydist, limit, min_points):
    """Slope of log ydist over steps 1.. the first step reaching 90 % of its maximum before ``limit``; NaN if too short."""
    seg = ydist[1:int(limit)]
    if len(seg) < min_points or not np.any(seg > 0):
        return np.nan
    k = int(np.argmax(seg >= 0.9 * np.nanmax(seg)))
    t = time[1:k + 2]
    v = seg[:k + 1]
    ok = v > 0
    if ok.sum() < min_points:
        return np.nan
    return float(np.polyfit(t[ok], np.log(v[ok]), 1)[0])


def _example_trial(success, skipped, durations, labels) -> int:
    """A successful trial with all three phases, its RA duration closest to the median; -1 if none succeeded."""
    ok = np.flatnonzero(success & ~skipped & (durations[:, 2] > 0))
    if len(ok):
        ra = durations[ok, 1]
        return int(ok[np.argmin(np.abs(ra - np.median(ra)))])
    ok = np.flatnonzero(success)
    return int(ok[0]) if len(ok) else -1


def summary_lines(ds: xr.Dataset) -> list[str]:
    """A short text summary (printed by the command, used in logs)."""
    lines = []
    for g in GROUPS:
        row = ds.sel(group=g)
        lines.append(
            f"{g:>10}: {int(row.n_trials)} trials, {int(row.n_success)} successful "
            f"(gripper L {int(row.n_gripper_L)}, R {int(row.n_gripper_R)}); RA skipped in "
            f"{_pct(row.ra_skip_fraction.sel(outcome='success'))} of successes, "
            f"{_pct(row.ra_skip_fraction.sel(outcome='failure'))} of failures"
        )
    med = np.nanmedian(ds.duration.where(ds.success).values, axis=0) if ds.success.any() else [np.nan] * 3
    lines.append("median phase durations of successful trials (s): " + ", ".join(
        f"{p} {m:.1f}" for p, m in zip(PHASES, med)))
    for r in ROLES:
        f = ds.ra_frequency.sel(role=r).values
        n = int(np.isfinite(f).sum())
        lines.append(f"RA oscillation of the {r}: " + (f"median {np.nanmedian(f):.2f} Hz over {n} trials" if n else "no trial with a long enough RA phase"))
    return lines


def _pct(x):
    v = float(x)
    return "n/a" if not np.isfinite(v) else f"{v:.0%}"


# ---------------------------------------------------------------- command line


def traces_arguments(p):
    from .. import stages

    p.add_argument("--selection", required=True, help="selection.nc holding the chosen genotype")
    p.add_argument("--out", required=True, help="traces.nc to write")
    p.add_argument("--noise-scale", type=float, default=1.0)
    stages.add_options(p, stages.PhasesConfig)
    return run_traces


def phases_arguments(q):
    q.add_argument("traces", help="traces.nc")
    q.add_argument("--out", required=True, help="phases.nc to write")
    q.add_argument("--workflow-config", default=None)
    return run_phases


def figures_arguments(f):
    f.add_argument("phases", help="phases.nc")
    f.add_argument("--durations", required=True, help="PNG: phase durations and RA oscillation")
    f.add_argument("--activation", required=True, help="PNG: activation heat map")
    f.add_argument("--example", required=True, help="PNG: example neuron time series")
    f.add_argument("--symmetry", required=True, help="PNG: symmetry breaking and role predictability")
    return run_figures


def run_traces(args):
    from .. import stages

    (phases,), config = stages.from_args(args, stages.PhasesConfig)  # the schema: trials >= 2
    if not np.isfinite(args.noise_scale) or args.noise_scale < 0:
        raise UsageError(f"--noise-scale must be a finite number >= 0, got {args.noise_scale}")
    out = writable_output(args.out)
    genotype, info = load_chosen_genotype(args.selection)
    ds = record_traces(genotype, phases.trials, phases.seed, args.noise_scale)
    ds.attrs.update({f"selection_{k}": v for k, v in info.items()})
    set_encoding(ds, compression_encoding(ds))
    write_dataset(ds, out, config=config, seed=phases.seed, contract=contracts.TRACES)
    size = out.stat().st_size
    print(f"wrote {out}: {ds.sizes['trial']} trials, {size / 2**20:.2f} MiB "
          f"({ds.nbytes / 2**20:.1f} MiB uncompressed); {int((ds.gripper >= 0).sum())} successful")
    return 0


def run_phases(args):
    out = writable_output(args.out)
    config = load_workflow_config(args.workflow_config)
    traces = contracts.load_traces(args.traces)
    ds = analyse(traces)
    ds.attrs.update({k: v for k, v in traces.attrs.items() if k.startswith("selection_")})
    write_dataset(ds, out, config=config, seed=traces.attrs.get("seed"), contract=contracts.PHASES)
    for line in summary_lines(ds):
        print(line)
    print(f"wrote {out}")
    return 0


def run_figures(args):
    from ..plots import phases as plot

    ds = contracts.load_phases(args.phases)
    written = []
    written += plot.durations_figure(ds, args.durations)
    written += plot.activation_figure(ds, args.activation)
    written += plot.example_figure(ds, args.example)
    written += plot.symmetry_figure(ds, args.symmetry)
    for path in written:
        print(f"wrote {path}")
    return 0
