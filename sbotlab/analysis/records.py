"""Per-duplet records: one controller post-evaluated on every Theta_n duplet, as (duplet, trial) arrays.

Layer: lower (trial records).  The post-evaluation stage writes these records
as ``posteval.nc``; the sensitivity study post-evaluates pool members with
them on the same trials.  It imports no stage.

The simulated post-evaluation is binary and allows no recovery manoeuvre
(``END_CRITERION``); ``max_collisions`` above 1 gives the section-5 rule
instead.
"""
from __future__ import annotations

import warnings

import numpy as np
import xarray as xr

from sbotlab.analysis import roles
from sbotlab.analysis.trials import theta_trials
from sbotlab.data import paper

POSTEVAL_MAX_COLLISIONS = 1
END_CRITERION = (
    "a post-evaluation trial ends at a grip (success), at the first penalised collision, i.e. one that is "
    "not an accepted grasping manoeuvre (failure), or after 250 steps = 50 s (failure)"
)


def run_attrs(theta_n, trials_per_duplet, seed, noise_scale, max_collisions) -> dict:
    """The trial conditions a post-evaluation or snapshot dataset records."""
    return {
        "theta_n": int(theta_n),
        "trials_per_duplet": int(trials_per_duplet),
        "seed": int(seed),
        "noise_scale": float(noise_scale),
        "max_collisions": int(max_collisions),
        "end_criterion": end_criterion(max_collisions),
    }


def end_criterion(max_collisions: int) -> str:
    if int(max_collisions) == 1:
        return END_CRITERION
    return (
        f"a post-evaluation trial ends at a grip (success), at {int(max_collisions)} penalised collisions "
        "(failure), or after 250 steps = 50 s (failure)"
    )


def to_duplet_trial(res: xr.Dataset, duplets_rad, n_per_duplet: int) -> xr.Dataset:
    """Reshape the (trial,) records of one genotype from ``evaluate.evaluate`` to (duplet, trial)."""
    from sbotlab.engine import orientations

    m = len(duplets_rad)
    duplet = np.asarray(res["duplet"].values)
    order = np.lexsort((np.asarray(res["repeat"].values), duplet))
    if len(duplet) != m * n_per_duplet or np.any(np.bincount(duplet, minlength=m) != n_per_duplet):
        raise ValueError(f"expected {n_per_duplet} trials for each of {m} duplets")
    r = res.isel(trial=order)

    def grid(name, dtype):
        return np.asarray(r[name].values, dtype=dtype).reshape(m, n_per_duplet)

    dims = ("duplet", "trial")
    ds = xr.Dataset(
        {
            "success": (dims, grid("gripped", bool), {"long_name": "a grip within the time limit, no penalised collision"}),
            "gripper": (dims, grid("gripper", np.int8), {"long_name": "gripping robot: 0 s-bot L, 1 s-bot R, -1 none"}),
            "fitness": (dims, grid("F", np.float64), {"long_name": "trial fitness F = A C S (eq. 4)"}),
            "end_step": (dims, grid("end_step", np.int32), {"long_name": "steps the trial ran"}),
            "n_collisions": (dims, grid("n_collisions", np.int32), {"long_name": "penalised collisions"}),
            "d_rr": (dims, grid("d_rr", np.float64), {"units": "cm", "long_name": "final centre distance"}),
            "distance": (dims, grid("distance", np.float64), {"units": "cm", "long_name": "initial distance"}),
        },
        coords={
            "duplet": ("duplet", np.arange(m)),
            "trial": ("trial", np.arange(n_per_duplet)),
            "alpha": ("duplet", np.degrees(duplets_rad[:, 0]), {"units": "degree", "long_name": "orientation of s-bot L"}),
            "beta": ("duplet", np.degrees(duplets_rad[:, 1]), {"units": "degree", "long_name": "orientation of s-bot R"}),
            "symmetric": ("duplet", orientations.is_symmetric(duplets_rad), {"long_name": "alpha == beta"}),
        },
    )
    return roles.summarise(ds)


def posteval_dataset(genotype, theta_n: int = paper.POSTEVAL_THETA_N,
                     trials_per_duplet: int = paper.POSTEVAL_TRIALS_PER_DUPLET, seed: int = 2002,
                     noise_scale: float = 1.0, max_collisions: int = POSTEVAL_MAX_COLLISIONS) -> xr.Dataset:
    """Post-evaluate one genotype on Theta_n duplets x trials_per_duplet; dims (duplet, trial)."""
    from sbotlab.engine import evaluate

    trials, d = theta_trials(theta_n, trials_per_duplet, seed)
    res = evaluate.evaluate(genotype, trials, noise_scale=noise_scale,
                            world_overrides={"max_collisions": int(max_collisions)}).isel(genotype=0)
    ds = to_duplet_trial(res, d, trials_per_duplet)
    ds.attrs.update(run_attrs(theta_n, trials_per_duplet, seed, noise_scale, max_collisions))
    return ds


# A controller "does both" of section 6.2's findings when its symmetric success and its median asymmetric
# role ratio each reach the lower edge of the scorecard's band for them (about 95 %, near 100 %).
DOES_BOTH = 0.9


def does_both(success_sym, role_ratio_asym):
    """Symmetric starts solved and roles in asymmetric starts set by the start (see DOES_BOTH)."""
    return (np.asarray(success_sym) >= DOES_BOTH) & (np.asarray(role_ratio_asym) >= DOES_BOTH)


def per_controller(ds: xr.Dataset) -> xr.Dataset:
    """Each (run, generation)'s success, median role ratio and RA share, from ``run_findings.nc``.

    Success pools the trials of each kind of start; the role ratio is the
    median over its duplets (NaN for a controller that never grips there).
    """
    n = int(ds.attrs["trials_per_duplet"])
    k, n_l = ds["n_success"].values, ds["n_l_gripper"].values
    rr = roles.role_ratio_from_counts(n_l, k - n_l)
    sym = ds["symmetric"].values.astype(bool)
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a controller that never grips: NaN medians
        for name, mask in (("asym", ~sym), ("sym", sym)):
            out[f"success_{name}"] = (("run", "generation"), k[..., mask].sum(-1) / (n * mask.sum()))
            out[f"role_ratio_{name}"] = (("run", "generation"), np.nanmedian(rr[..., mask], axis=-1))
    ra_n = ds["ra_n_success"].values
    with np.errstate(invalid="ignore", divide="ignore"):
        out["ra_share"] = (("run", "generation"), np.where(ra_n > 0, ds["ra_n_with_phase"].values / np.maximum(ra_n, 1),
                                                          np.nan))
    out["role_ratio"] = (("run", "generation", "duplet"), rr)
    return xr.Dataset(out, coords={"run": ds["run"], "generation": ds["generation"], "duplet": ds["duplet"],
                                   "symmetric": ds["symmetric"]})
