"""Behavioural phases and neural dynamics of the chosen controller (section 6.1 and 6.2).

``sbotlab traces`` records full per-step traces (positions, headings, hidden
states, inputs, outputs) of the chosen controller at the normal noise level
over ``phases.trials`` trials: the first half from the 28 asymmetric Theta_8
duplets, the second half from the 8 symmetric ones (round-robin over the
duplets).  ``sbotlab phases`` reads them and detects the paper's phases from
behaviour alone, then measures durations, the heading oscillation, the
activations by role and phase, and symmetry breaking: ``analyse`` assembles
``phases.nc`` from one function per quantity.

The behavioural signals and the phase rule are those of
``sbotlab.analysis.behaviour``; ``phase_label`` holds its step labels (0
starting, 1 RA, 2 gripping, 3 grip, -1 outside the trial).  Failed trials
have no gripping phase and no roles; they enter the phase durations and
RA-skip fractions but not the by-role analyses.

Everything by role uses the successful trials only; ``phases.nc`` records how
many there were per condition and role, and every summary that has too few
trials is NaN rather than estimated.

Layer: stage.  It imports ``sbotlab.analysis`` and the layers below, never another stage.
"""
from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np
import xarray as xr

from sbotlab.analysis.behaviour import PHASES, PhaseRule, detect_trial, trace_signals
from sbotlab.analysis.statistics import NFFT, cv_accuracy, dominant_frequency
from sbotlab.analysis.trials import load_chosen_genotype, trace_trials
from sbotlab.data import contracts
from sbotlab.data.io import write_dataset
from sbotlab.settings.arguments import UsageError, load_workflow_config, writable_output

ROLES = ("gripper", "grippee")
TRACE_CONDITIONS = ("asymmetric", "symmetric")
GROUPS = ("asymmetric", "symmetric", "all")
OUTCOMES = ("success", "failure", "all")
QUANTILES = [0.25, 0.5, 0.75]  # of |y_L - y_R| per trace condition
TRACE_FLOAT_VARS = ("pos", "heading", "aperture", "y", "inputs", "outputs")


class RoleRule(NamedTuple):
    """Settings of the role-predictability classifier."""

    folds: int = 5
    shrinkage: float = 0.1
    accuracy_threshold: float = 0.8
    seed: int = 0


# ---------------------------------------------------------------- recording


def record_traces(genotype, n_trials: int, seed: int, noise_scale: float = 1.0) -> xr.Dataset:
    """The ``traces.nc`` dataset: evaluate.record of the chosen controller, float32, with its genotype."""
    from sbotlab.engine import evaluate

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


class TraceData(NamedTuple):
    """What the analysis reads from ``traces.nc``, with the behavioural signals derived from it."""

    dt: float  # s per step
    time: np.ndarray  # (step,) s
    gripper: np.ndarray  # (trial,) 0 L, 1 R, -1 none
    end_step: np.ndarray  # (trial,)
    condition: np.ndarray  # (trial,) str
    y: np.ndarray  # (trial, step, robot, neuron) hidden states
    act: np.ndarray  # (trial, step, robot, neuron) Z(y + bias)
    omega: np.ndarray  # (trial, step, robot) turning rate, degree/s
    bearing: np.ndarray  # (trial, step, robot) degree
    distance: np.ndarray  # (trial, step) cm

    @property
    def success(self) -> np.ndarray:
        return self.gripper >= 0

    def group_masks(self) -> dict:
        """{group: trial mask} for GROUPS."""
        n = len(self.gripper)
        return {"asymmetric": self.condition == "asymmetric", "symmetric": self.condition == "symmetric",
                "all": np.ones(n, bool)}


class Phases(NamedTuple):
    """The detected phases of every trial (``behaviour.detect_trial``)."""

    t_ra: np.ndarray  # (trial,) int32, -1 if skipped
    t_gp: np.ndarray  # (trial,) int32, -1 for a failure
    skipped: np.ndarray  # (trial,) bool
    labels: np.ndarray  # (trial, step) int8


def read_traces(traces: xr.Dataset) -> TraceData:
    """The arrays of a ``traces.nc`` dataset in float64, and the robots' behavioural signals."""
    from sbotlab.engine import ctrnn

    dt = float(traces["time"].values[1] - traces["time"].values[0])
    heading = traces["heading"].values.astype(np.float64)  # trial, step, robot
    pos = traces["pos"].values.astype(np.float64)  # trial, step, robot, xy
    y = traces["y"].values.astype(np.float64)  # trial, step, robot, neuron
    bias = np.asarray(ctrnn.decode(np.asarray(traces["genotype"].values, np.float32)).bias, np.float64)
    omega, bearing, distance = trace_signals(heading, pos, dt)
    return TraceData(
        dt=dt, time=traces["time"].values, gripper=traces["gripper"].values.astype(int),
        end_step=traces["end_step"].values.astype(int), condition=np.asarray(traces["condition"].values).astype(str),
        y=y, act=1.0 / (1.0 + np.exp(-(y + bias))), omega=omega, bearing=bearing, distance=distance,
    )


def detect_phases(tr: TraceData, rule: PhaseRule = PhaseRule()) -> Phases:
    """The phases of every trial, detected from its behaviour."""
    N, n_steps = tr.distance.shape
    t_ra = np.full(N, -1, np.int32)
    t_gp = np.full(N, -1, np.int32)
    skipped = np.zeros(N, bool)
    labels = np.full((N, n_steps), -1, np.int8)
    for n in range(N):
        ph = detect_trial(tr.omega[n].T, tr.bearing[n].T, tr.distance[n], tr.end_step[n], tr.gripper[n], rule)
        t_ra[n], t_gp[n], skipped[n], labels[n] = ph.t_ra, ph.t_gp, ph.ra_skipped, ph.labels
    return Phases(t_ra, t_gp, skipped, labels)


def _role_robots(gripper: int) -> tuple[int, int]:
    """(the gripper's robot index, the grippee's), the order of ROLES."""
    return gripper, 1 - gripper


def trial_records(traces: xr.Dataset, tr: TraceData) -> dict[str, xr.DataArray]:
    """Each trial's outcome and orientations."""
    return {
        "gripper": xr.DataArray(tr.gripper.astype(np.int8), dims="trial",
                                attrs={"long_name": "gripping robot: 0 L, 1 R, -1 none"}),
        "success": xr.DataArray(tr.success, dims="trial"),
        "end_step": xr.DataArray(tr.end_step.astype(np.int32), dims="trial"),
        "alpha": xr.DataArray(traces["alpha"].values, dims="trial", attrs={"units": "degree"}),
        "beta": xr.DataArray(traces["beta"].values, dims="trial", attrs={"units": "degree"}),
    }


def phase_records(ph: Phases) -> dict[str, xr.DataArray]:
    """The detected phases: their first steps, RA skips and step labels."""
    return {
        "t_ra": xr.DataArray(ph.t_ra, dims="trial", attrs={"long_name": "first RA-phase step, -1 if skipped"}),
        "t_gripping": xr.DataArray(ph.t_gp, dims="trial",
                                   attrs={"long_name": "first gripping-phase step, -1 for failures"}),
        "ra_skipped": xr.DataArray(ph.skipped, dims="trial"),
        "phase_label": xr.DataArray(ph.labels, dims=("trial", "step"),
                                    attrs={"long_name": "0 starting, 1 RA, 2 gripping, 3 grip, -1 outside the trial"}),
    }


def phase_durations(tr: TraceData, ph: Phases) -> xr.DataArray:
    """Seconds each trial spends in each phase; NaN for the gripping phase of a failure."""
    durations = np.full((len(tr.gripper), len(PHASES)), np.nan)
    for n in range(len(tr.gripper)):
        for p in range(len(PHASES)):
            durations[n, p] = np.sum(ph.labels[n] == p) * tr.dt
        if tr.gripper[n] < 0:
            durations[n, 2] = np.nan  # no gripping phase in a failed trial
    return xr.DataArray(durations, dims=("trial", "phase"),
                        attrs={"units": "s", "long_name": "phase duration (NaN: no such phase)"})


def ra_oscillation(tr: TraceData, ph: Phases, rule: PhaseRule = PhaseRule()) -> dict[str, xr.DataArray]:
    """The RA phase's turning rate: dominant frequency per successful trial and role, mean spectrum per role."""
    fs = 1.0 / tr.dt
    N = len(tr.gripper)
    freq = np.full((N, len(ROLES)), np.nan)
    spectra = {r: [] for r in ROLES}
    spec_freq = None
    for n in np.flatnonzero(tr.success):
        ra = ph.labels[n] == 1
        if ra.sum() >= rule.min_spectrum_steps:
            for r, robot in enumerate(_role_robots(tr.gripper[n])):
                f_peak, f, p = dominant_frequency(tr.omega[n, ra, robot], fs)
                freq[n, r] = f_peak
                spec_freq = f
                if np.isfinite(f_peak):
                    spectra[ROLES[r]].append(p / p.sum())
    if spec_freq is None:
        from scipy.signal import periodogram

        spec_freq = periodogram(np.zeros(rule.min_spectrum_steps), fs=fs, nfft=max(NFFT, rule.min_spectrum_steps))[0]
    mean_spec = np.full((len(ROLES), len(spec_freq)), np.nan)
    for r, role in enumerate(ROLES):
        if spectra[role]:
            mean_spec[r] = np.mean(spectra[role], axis=0)
    return {
        "ra_frequency": xr.DataArray(freq, dims=("trial", "role"), attrs={
            "units": "Hz", "long_name": "dominant frequency of the turning rate in the RA phase"}),
        "ra_spectrum": xr.DataArray(
            mean_spec, dims=("role", "frequency"),
            coords={"frequency": ("frequency", spec_freq, {"units": "Hz"})},
            attrs={"long_name": "mean normalised periodogram of the RA turning rate"}),
    }


def activation_by_role(tr: TraceData, ph: Phases) -> dict[str, xr.DataArray]:
    """Mean activation per role, phase and neuron: trial means, averaged over successful trials having that phase."""
    N, n_neurons = len(tr.gripper), tr.act.shape[-1]
    act_trial = np.full((N, len(ROLES), len(PHASES), n_neurons), np.nan)
    for n in np.flatnonzero(tr.success):
        for p in range(len(PHASES)):
            mask = ph.labels[n] == p
            if mask.any():
                for r, robot in enumerate(_role_robots(tr.gripper[n])):
                    act_trial[n, r, p] = tr.act[n, mask, robot].mean(axis=0)
    valid = np.isfinite(act_trial[..., 0])  # trial, role, phase
    activation_n = valid.sum(axis=0).astype(np.int32)
    activation = np.full((len(ROLES), len(PHASES), n_neurons), np.nan)
    for r in range(len(ROLES)):
        for p in range(len(PHASES)):
            if activation_n[r, p]:
                activation[r, p] = act_trial[valid[:, r, p], r, p].mean(axis=0)
    return {
        "activation": xr.DataArray(activation, dims=("role", "phase", "neuron"),
                                   attrs={"long_name": "mean Z(y + bias) per neuron (mean of trial means)"}),
        "activation_n": xr.DataArray(activation_n, dims=("role", "phase"),
                                     attrs={"long_name": "successful trials with that phase"}),
    }


def symmetry_breaking(tr: TraceData, ph: Phases, rule: PhaseRule = PhaseRule()) -> dict[str, xr.DataArray]:
    """|y_L - y_R| over time: per trial, its quartiles per trace condition, and its growth rates."""
    N, n_steps = ph.labels.shape
    active_step = np.arange(n_steps)[None, :] <= tr.end_step[:, None]
    ydist = np.linalg.norm(tr.y[:, :, 0] - tr.y[:, :, 1], axis=-1)
    ydist = np.where(active_step, ydist, np.nan)
    growth = np.full(N, np.nan)
    growth_pre = np.full(N, np.nan)
    for n in range(N):
        ra = (ph.labels[n] == 1) & (ydist[n] > 0)
        if ra.sum() >= rule.min_ra_steps:
            growth[n] = np.polyfit(tr.time[ra], np.log(ydist[n, ra]), 1)[0]
        limit = ph.t_gp[n] if ph.t_gp[n] > 0 else tr.end_step[n]
        growth_pre[n] = _growth_before_grip(tr.time, ydist[n], limit, rule.min_ra_steps)
    curves = np.full((len(TRACE_CONDITIONS), 3, n_steps), np.nan)
    curve_n = np.zeros((len(TRACE_CONDITIONS), n_steps), np.int32)
    masks = tr.group_masks()
    for c, cond in enumerate(TRACE_CONDITIONS):
        sel = ydist[masks[cond]]
        curve_n[c] = np.sum(np.isfinite(sel), axis=0)
        if len(sel):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN steps after every trial ended
                curves[c] = np.nanquantile(sel, QUANTILES, axis=0)
    return {
        "ydist": xr.DataArray(ydist.astype(np.float32), dims=("trial", "step"),
                              attrs={"long_name": "|y_L - y_R| (Euclidean)"}),
        "ydist_quantiles": xr.DataArray(curves, dims=("trace_condition", "quantile", "step")),
        "ydist_n": xr.DataArray(curve_n, dims=("trace_condition", "step"),
                                attrs={"long_name": "trials running at that step"}),
        "growth_rate": xr.DataArray(growth, dims="trial", attrs={
            "units": "1/s", "long_name": "slope of log |y_L - y_R| in the RA phase"}),
        "growth_rate_pregrip": xr.DataArray(growth_pre, dims="trial", attrs={
            "units": "1/s",
            "long_name": "slope of log |y_L - y_R| from step 1 until it first reaches 90 % of its maximum "
                         "before the gripping phase (the trial end for failures)"}),
    }


def role_predictability(tr: TraceData, role_rule: RoleRule = RoleRule()) -> dict[str, xr.DataArray]:
    """Cross-validated prediction of the gripper from y_L - y_R at each step (successful trials still running)."""
    n_steps = tr.y.shape[1]
    feats = tr.y[:, :, 0] - tr.y[:, :, 1]
    label_l = (tr.gripper == 0).astype(int)
    accuracy = np.full((len(GROUPS), n_steps), np.nan)
    chance = np.full((len(GROUPS), n_steps), np.nan)
    n_used = np.zeros((len(GROUPS), n_steps), np.int32)
    t_predict = np.full(len(GROUPS), np.nan)
    masks = tr.group_masks()
    for k, grp in enumerate(GROUPS):
        for t in range(n_steps):
            use = masks[grp] & tr.success & (tr.end_step > t)
            n_used[k, t] = int(use.sum())
            if not use.any():
                continue
            frac = label_l[use].mean()
            chance[k, t] = max(frac, 1 - frac)
            accuracy[k, t] = cv_accuracy(feats[use, t], label_l[use], role_rule.folds, role_rule.shrinkage,
                                         role_rule.seed)
        ok = np.flatnonzero(accuracy[k] >= role_rule.accuracy_threshold)
        if len(ok):
            t_predict[k] = tr.time[ok[0]]
    return {
        "role_accuracy": xr.DataArray(accuracy, dims=("group", "step"), attrs={
            "long_name": f"{role_rule.folds}-fold CV accuracy of a linear discriminant predicting the gripper "
                         "from y_L - y_R"}),
        "role_chance": xr.DataArray(chance, dims=("group", "step"), attrs={"long_name": "majority-class fraction"}),
        "role_n": xr.DataArray(n_used, dims=("group", "step"), attrs={"long_name": "successful trials still running"}),
        "role_predictable_time": xr.DataArray(t_predict, dims="group", attrs={
            "units": "s", "long_name": f"first time CV accuracy >= {role_rule.accuracy_threshold}"}),
    }


def group_counts(tr: TraceData) -> dict[str, xr.DataArray]:
    """Trials, successes and each robot's grips per group."""
    masks = tr.group_masks()

    def count(extra):
        return xr.DataArray(np.array([(masks[g] & extra).sum() for g in GROUPS], np.int32), dims="group")

    return {"n_trials": count(True), "n_success": count(tr.success),
            "n_gripper_L": count(tr.gripper == 0), "n_gripper_R": count(tr.gripper == 1)}


def ra_skips(tr: TraceData, ph: Phases) -> dict[str, xr.DataArray]:
    """The fraction of trials that skip the RA phase, per group and outcome."""
    masks = tr.group_masks()
    outcome_masks = {"success": tr.success, "failure": ~tr.success, "all": np.ones(len(tr.gripper), bool)}
    skip_frac = np.full((len(GROUPS), len(OUTCOMES)), np.nan)
    skip_n = np.zeros((len(GROUPS), len(OUTCOMES)), np.int32)
    for i, g in enumerate(GROUPS):
        for j, o in enumerate(OUTCOMES):
            m = masks[g] & outcome_masks[o]
            skip_n[i, j] = int(m.sum())
            if m.any():
                skip_frac[i, j] = ph.skipped[m].mean()
    return {
        "ra_skip_fraction": xr.DataArray(skip_frac, dims=("group", "outcome"),
                                         attrs={"long_name": "fraction of trials that skip the RA phase"}),
        "ra_skip_n": xr.DataArray(skip_n, dims=("group", "outcome"), attrs={"long_name": "trials behind the fraction"}),
    }


def example(tr: TraceData, ph: Phases, durations) -> tuple[int, dict[str, xr.DataArray]]:
    """The example trial (``_example_trial``; -1 if none succeeded) and its activations, labels and turning rates."""
    ex = _example_trial(tr.success, ph.skipped, np.asarray(durations), ph.labels)
    n_steps, n_neurons = tr.act.shape[1], tr.act.shape[-1]
    ex_act = tr.act[ex] if ex >= 0 else np.full((n_steps, 2, n_neurons), np.nan)
    ex_labels = ph.labels[ex] if ex >= 0 else np.full(n_steps, -1, np.int8)
    ex_omega = tr.omega[ex] if ex >= 0 else np.full((n_steps, 2), np.nan)
    return ex, {
        "example_activation": xr.DataArray(ex_act, dims=("step", "robot", "neuron"),
                                           attrs={"long_name": "Z(y + bias) in the example trial"}),
        "example_phase": xr.DataArray(ex_labels, dims="step"),
        "example_turning_rate": xr.DataArray(ex_omega, dims=("step", "robot"), attrs={"units": "degree/s"}),
    }


def analyse(traces: xr.Dataset, rule: PhaseRule = PhaseRule(), role_rule: RoleRule = RoleRule()) -> xr.Dataset:
    """The ``phases.nc`` dataset from a ``traces.nc`` dataset, assembled from the per-quantity functions above."""
    tr = read_traces(traces)
    ph = detect_phases(tr, rule)
    durations = phase_durations(tr, ph)
    oscillation = ra_oscillation(tr, ph, rule)
    ex, example_vars = example(tr, ph, durations)
    parts = {
        **trial_records(traces, tr),
        **phase_records(ph),
        "duration": durations,
        **oscillation,
        **activation_by_role(tr, ph),
        **symmetry_breaking(tr, ph, rule),
        **role_predictability(tr, role_rule),
        **group_counts(tr),
        **ra_skips(tr, ph),
        **example_vars,
    }
    frequency = oscillation["ra_spectrum"]["frequency"]
    coords = {
        "trial": ("trial", np.arange(len(tr.gripper))),
        "condition": ("trial", tr.condition),
        "step": ("step", traces["step"].values),
        "time": ("step", tr.time, {"units": "s"}),
        "phase": ("phase", list(PHASES)),
        "role": ("role", list(ROLES)),
        "neuron": ("neuron", np.arange(1, tr.y.shape[-1] + 1)),
        "group": ("group", list(GROUPS)),
        "outcome": ("outcome", list(OUTCOMES)),
        "trace_condition": ("trace_condition", list(TRACE_CONDITIONS)),
        "quantile": ("quantile", QUANTILES),
        "frequency": ("frequency", frequency.values, frequency.attrs),
        "robot": ("robot", ["L", "R"]),
    }
    return xr.Dataset(
        {name: (da.dims, da.values, da.attrs) for name, da in parts.items()},
        coords=coords,
        attrs={
            "example_trial": int(ex),
            "example_gripper": int(tr.gripper[ex]) if ex >= 0 else -1,
            **{f"rule_{k}": v for k, v in rule._asdict().items()},
            **{f"role_{k}": v for k, v in role_rule._asdict().items()},
            "noise_scale": float(traces.attrs.get("noise_scale", np.nan)),
        },
    )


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
    from sbotlab.settings import sections

    p.add_argument("--selection", required=True, help="selection.nc holding the chosen genotype")
    p.add_argument("--out", required=True, help="traces.nc to write")
    p.add_argument("--noise-scale", type=float, default=1.0)
    sections.add_options(p, sections.PhasesConfig)
    return run_traces


def phases_arguments(q):
    q.add_argument("traces", help="traces.nc")
    q.add_argument("--out", required=True, help="phases.nc to write")
    q.add_argument("--workflow-config", default=None)
    return run_phases


def run_traces(args):
    from sbotlab.settings import sections

    (phases,), config = sections.from_args(args, sections.PhasesConfig)  # the schema: trials >= 2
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
