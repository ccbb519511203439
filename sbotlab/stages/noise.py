"""Noise sweep (section 6.2, Fig. 5): what breaks the symmetry between two identical s-bots.

All noise terms of the world (camera distance and angle, motors, initial
orientations) are multiplied by one factor, swept over ``noise.levels``.  At
each level the chosen controller runs ``noise.trials`` trials under three
conditions drawn from Theta_8:

asymmetric
    alpha != beta, the 28 asymmetric duplets;
symmetric
    alpha == beta, the 8 symmetric duplets;
symmetric+1
    alpha == beta + 1 degree, the same 8 duplets with s-bot L turned by 1 degree.

Trials are spread round-robin over the condition's duplets (trial i uses
duplet ``i mod m``, repeat ``i div m``).  Every level reuses the same trials
(common random numbers): the noise draws are U[-1, 1] numbers from each
trial's key, multiplied by the level, so the curves differ only by the noise
amplitude.  The symmetric and symmetric+1 conditions share their keys and
distances too, so they differ only by the 1 degree.

``noise_sweep.nc`` (dims condition, noise_scale, trial) holds each trial's
fitness ``F``, ``success``, ``gripper``, its ``alpha``/``beta``, and the summaries
``mean_fitness``, ``fitness_ci_low``/``fitness_ci_high`` (95 % percentile
bootstrap of the mean), ``success_rate``.  Its ``sym0_*`` variables record the
symmetry check at noise 0 (traces of the symmetric trials compared bitwise
between the two robots), and ``sym0_ulp_*`` the same symmetric trials at
noise 0 with s-bot L turned by one float32 ulp (4.8e-7 rad): whether an
asymmetry of the size of a rounding error is enough to allocate roles.

Layer: stage.  It imports ``sbotlab.analysis`` and the layers below, never another stage.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from sbotlab.analysis.statistics import BOOTSTRAP_RESAMPLES, CI_LEVEL, bootstrap_mean_ci
from sbotlab.analysis.trials import CONDITIONS, OFFSET_DEG, condition_trials, load_chosen_genotype
from sbotlab.data import contracts
from sbotlab.data.io import write_dataset
from sbotlab.settings.arguments import writable_output

SYMMETRY_CHECK_TRIALS = 64

# ---------------------------------------------------------------- symmetry at noise 0


ULP_RAD = float(np.spacing(np.float32(2 * np.pi)))  # 4.8e-7 rad: the float32 resolution of an angle


def ulp_trials(trials):
    """The same trials with s-bot L turned by ULP_RAD (alpha = beta + one float32 ulp at 2 pi)."""
    from sbotlab.engine import evaluate

    alpha = np.asarray(trials.alpha, np.float64) + ULP_RAD
    return evaluate.Trials(alpha, *trials[1:])


def symmetry_check(genotype, trials) -> dict:
    """Record ``trials`` at noise 0 and compare the two robots bitwise.

    Returns the fraction of trials whose hidden states y are bitwise equal
    for both robots at every step, the largest |y_L - y_R| seen, whether
    positions stay point-symmetric (p_R == -p_L) bitwise, and whether any
    trial chose a gripper.
    """
    from sbotlab.engine import evaluate

    rec = evaluate.record(genotype, trials, noise_scale=0.0)
    y = rec["y"].values  # trial, step, robot, neuron
    same_y = np.all(y[:, :, 0] == y[:, :, 1], axis=(1, 2))
    pos = rec["pos"].values  # trial, step, robot, xy
    same_pos = np.all(pos[:, :, 1] == -pos[:, :, 0], axis=(1, 2))
    return {
        "n_trials": int(len(trials)),
        "bitwise_identical_fraction": float(same_y.mean()),
        "max_abs_dy": float(np.abs(y[:, :, 0] - y[:, :, 1]).max()),
        "point_symmetric_fraction": float(same_pos.mean()),
        "any_gripper": bool(np.any(rec["gripper"].values >= 0)),
        "steps": int(rec.sizes["step"] - 1),
    }


# ---------------------------------------------------------------- the sweep


def sweep(genotype, levels, n_trials: int, seed: int, bootstrap_seed: int | None = None,
          symmetry_trials: int = SYMMETRY_CHECK_TRIALS) -> xr.Dataset:
    """Run the sweep; returns the ``noise_sweep.nc`` dataset (without provenance)."""
    from sbotlab.engine import evaluate

    levels = np.asarray(levels, dtype=np.float64)
    if levels.ndim != 1 or len(levels) < 1 or np.any(~np.isfinite(levels)) or np.any(levels < 0):
        raise ValueError(f"noise levels must be finite numbers >= 0, got {levels.tolist()}")
    if len(np.unique(levels)) != len(levels):
        raise ValueError(f"noise levels must be distinct, got {levels.tolist()}")
    levels = np.sort(levels)
    n_trials = int(n_trials)
    if n_trials < 1:
        raise ValueError(f"trials must be a positive integer, got {n_trials}")
    C, L, N = len(CONDITIONS), len(levels), n_trials
    shape = (C, L, N)
    out = {k: np.empty(shape, dt) for k, dt in (
        ("F", np.float64), ("success", bool), ("gripper", np.int8), ("n_collisions", np.int32), ("end_step", np.int32))}
    per_trial = {k: np.empty((C, N), dt) for k, dt in (
        ("alpha", np.float64), ("beta", np.float64), ("distance", np.float64), ("duplet", np.int32), ("repeat", np.int32))}
    trials_by_condition = {}
    for c, cond in enumerate(CONDITIONS):
        trials = condition_trials(cond, N, seed)
        trials_by_condition[cond] = trials
        per_trial["alpha"][c] = np.degrees(trials.alpha)
        per_trial["beta"][c] = np.degrees(trials.beta)
        per_trial["distance"][c] = trials.distance
        per_trial["duplet"][c] = trials.duplet
        per_trial["repeat"][c] = trials.repeat
        for l, level in enumerate(levels):
            ds = evaluate.evaluate(genotype, trials, noise_scale=float(level)).isel(genotype=0)
            out["F"][c, l] = ds["F"].values
            out["success"][c, l] = ds["gripped"].values
            out["gripper"][c, l] = ds["gripper"].values
            out["n_collisions"][c, l] = ds["n_collisions"].values
            out["end_step"][c, l] = ds["end_step"].values

    mean_f = out["F"].mean(axis=-1)
    lo, hi = bootstrap_mean_ci(out["F"], seed=seed if bootstrap_seed is None else bootstrap_seed)
    dims3 = ("condition", "noise_scale", "trial")
    dims2 = ("condition", "noise_scale")
    data = {
        "F": (dims3, out["F"], {"long_name": "trial fitness F = A C S"}),
        "success": (dims3, out["success"], {"long_name": "a grip was achieved"}),
        "gripper": (dims3, out["gripper"], {"long_name": "gripping robot: 0 L, 1 R, -1 none"}),
        "n_collisions": (dims3, out["n_collisions"]),
        "end_step": (dims3, out["end_step"]),
        "alpha": (("condition", "trial"), per_trial["alpha"], {"units": "degree", "long_name": "orientation of s-bot L"}),
        "beta": (("condition", "trial"), per_trial["beta"], {"units": "degree", "long_name": "orientation of s-bot R"}),
        "distance": (("condition", "trial"), per_trial["distance"], {"units": "cm"}),
        "duplet": (("condition", "trial"), per_trial["duplet"], {"long_name": "index into the condition's duplets"}),
        "repeat": (("condition", "trial"), per_trial["repeat"]),
        "mean_fitness": (dims2, mean_f, {"long_name": "mean trial fitness"}),
        "fitness_ci_low": (dims2, lo, {"long_name": f"{CI_LEVEL:.0%} percentile bootstrap CI of the mean, low"}),
        "fitness_ci_high": (dims2, hi, {"long_name": f"{CI_LEVEL:.0%} percentile bootstrap CI of the mean, high"}),
        "success_rate": (dims2, out["success"].mean(axis=-1)),
        "gripper_L_fraction": (dims2, _gripper_l_fraction(out["gripper"]),
                               {"long_name": "fraction of successes with s-bot L as gripper"}),
    }
    attrs = {
        "offset_deg": OFFSET_DEG,
        "bootstrap_resamples": BOOTSTRAP_RESAMPLES,
        "ci_level": CI_LEVEL,
        "trial_assignment": "round-robin over the condition's duplets; same trials at every noise level",
    }
    if 0.0 in levels:
        sym = trials_by_condition["symmetric"]
        k = min(len(sym), int(symmetry_trials))
        check = symmetry_check(genotype, sym.subset(np.arange(k)))
        data.update({
            f"sym0_{key}": ((), value) for key, value in check.items()
        })
        zero = int(np.flatnonzero(levels == 0.0)[0])
        attrs["sym0_gripper_chosen_trials"] = int(np.sum(out["gripper"][CONDITIONS.index("symmetric"), zero] >= 0))
        # Would rounding-sized differences break the symmetry?  Turn s-bot L by one float32 ulp at 2 pi.
        ulp = ulp_trials(sym)
        res = evaluate.evaluate(genotype, ulp, noise_scale=0.0).isel(genotype=0)
        ulp_check = symmetry_check(genotype, ulp.subset(np.arange(k)))
        data.update({
            "sym0_ulp_rad": ((), ULP_RAD, {"long_name": "offset of s-bot L: one float32 ulp at 2 pi"}),
            "sym0_ulp_success_rate": ((), float(res["gripped"].mean())),
            "sym0_ulp_mean_fitness": ((), float(res["F"].mean())),
            "sym0_ulp_n_trials": ((), int(len(ulp))),
            "sym0_ulp_max_abs_dy": ((), ulp_check["max_abs_dy"]),
        })
    return xr.Dataset(
        data,
        coords={
            "condition": ("condition", list(CONDITIONS)),
            "noise_scale": ("noise_scale", levels, {"long_name": "factor on all noise terms"}),
            "trial": ("trial", np.arange(N)),
        },
        attrs=attrs,
    )


# ---------------------------------------------------------------- breakdown by noise source

# Each component scales one source of noise by the level and silences the
# others (the world's own amplitudes otherwise: a variant's world keeps its own).
COMPONENTS = {
    "motor": ("dist_noise", "angle_noise", "init_noise"),
    "sensors": ("motor_noise", "init_noise"),
    "initial": ("dist_noise", "angle_noise", "motor_noise"),
}


def breakdown(genotype, levels, n_trials: int, seed: int, condition: str = "symmetric") -> xr.Dataset:
    """Success and fitness of ``condition`` when only one noise source is scaled (motor, sensors, initial).

    The trials are those of the sweep's ``condition`` at the same seed, so the
    ``all`` component equals the sweep's row for that condition.
    """
    from sbotlab.engine import evaluate

    levels = np.sort(np.asarray(levels, dtype=np.float64))
    if levels.ndim != 1 or len(levels) < 1 or np.any(~np.isfinite(levels)) or np.any(levels < 0):
        raise ValueError(f"noise levels must be finite numbers >= 0, got {levels.tolist()}")
    trials = condition_trials(condition, int(n_trials), seed)
    names = ("all", *COMPONENTS)
    F = np.empty((len(names), len(levels), int(n_trials)))
    gripper = np.empty(F.shape, np.int8)
    for k, name in enumerate(names):
        silenced = {field: 0.0 for field in COMPONENTS.get(name, ())}
        for l, level in enumerate(levels):
            ds = evaluate.evaluate(genotype, trials, noise_scale=float(level), world_overrides=silenced).isel(genotype=0)
            F[k, l] = ds["F"].values
            gripper[k, l] = ds["gripper"].values
    dims2 = ("component", "noise_scale")
    dims3 = dims2 + ("trial",)
    return xr.Dataset(
        {
            "F": (dims3, F, {"long_name": "trial fitness F = A C S"}),
            "gripper": (dims3, gripper, {"long_name": "gripping robot: 0 L, 1 R, -1 none"}),
            "success_rate": (dims2, (gripper >= 0).mean(axis=-1), {"long_name": "fraction of trials with a grip"}),
            "mean_fitness": (dims2, F.mean(axis=-1), {"long_name": "mean trial fitness"}),
            "gripper_L_fraction": (dims2, _gripper_l_fraction(gripper),
                                   {"long_name": "fraction of successes with s-bot L as gripper"}),
        },
        coords={
            "component": ("component", list(names), {"long_name": "noise source scaled by the factor; others 0"}),
            "noise_scale": ("noise_scale", levels, {"long_name": "factor on the component's noise terms"}),
            "trial": ("trial", np.arange(int(n_trials))),
        },
        attrs={"condition": condition,
               "components": "; ".join(f"{k}: {', '.join(v)} set to 0" for k, v in COMPONENTS.items())},
    )


def _gripper_l_fraction(gripper):
    g = np.asarray(gripper)
    n_success = np.sum(g >= 0, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n_success > 0, np.sum(g == 0, axis=-1) / np.maximum(n_success, 1), np.nan)


# ---------------------------------------------------------------- command line


def _sweep_arguments(p, out: str):
    from sbotlab.settings import sections

    p.add_argument("--selection", required=True, help="selection.nc holding the chosen genotype")
    p.add_argument("--out", required=True, help=f"{out} to write")
    sections.add_options(p, sections.NoiseConfig)


def sweep_arguments(p):
    _sweep_arguments(p, "noise_sweep.nc")
    return run


def breakdown_arguments(p):
    _sweep_arguments(p, "noise_breakdown.nc")
    return run_breakdown


def _sweep_inputs(args):
    """Read a sweep command's settings; (output path, workflow config, genotype, selection info, noise settings)."""
    from sbotlab.settings import sections

    (noise,), config = sections.from_args(args, sections.NoiseConfig)
    out = writable_output(args.out)
    genotype, info = load_chosen_genotype(args.selection)
    return out, config, genotype, info, noise


def run(args):
    out, config, genotype, info, noise = _sweep_inputs(args)
    ds = sweep(genotype, list(noise.levels), noise.trials, noise.seed)
    ds.attrs.update({f"selection_{k}": v for k, v in info.items()})
    write_dataset(ds, out, config=config, seed=noise.seed, contract=contracts.NOISE_SWEEP)
    for cond in CONDITIONS:
        row = ds.sel(condition=cond)
        print(f"{cond:>12}: " + "  ".join(
            f"{s:g}:{f:.1f}" for s, f in zip(row.noise_scale.values, row.mean_fitness.values)))
    if "sym0_bitwise_identical_fraction" in ds:
        print(f"noise 0, symmetric: y bitwise identical in {ds.sym0_bitwise_identical_fraction.item():.0%} "
              f"of {ds.sym0_n_trials.item()} recorded trials (max |y_L - y_R| = {ds.sym0_max_abs_dy.item():g})")
    print(f"wrote {out}")
    return 0


def run_breakdown(args):
    out, config, genotype, info, noise = _sweep_inputs(args)
    ds = breakdown(genotype, list(noise.levels), noise.trials, noise.seed)
    ds.attrs.update({f"selection_{k}": v for k, v in info.items()})
    write_dataset(ds, out, config=config, seed=noise.seed, contract=contracts.NOISE_BREAKDOWN)
    for name in ds.component.values:
        row = ds.sel(component=name)
        print(f"{name:>8}: " + "  ".join(f"{s:g}:{r:.0%}" for s, r in zip(row.noise_scale.values, row.success_rate.values)))
    print(f"wrote {out}")
    return 0
