"""Success rate and role ratio from per-trial records (section 6.2, Fig. 4).

Every function takes NumPy arrays (reducing over ``axis``, the last by
default) or xarray DataArrays (reducing over ``dim``, ``"trial"`` by default),
so a user can recompute the derived variables of ``posteval.nc``::

    ds = xr.open_dataset("data/quick/posteval.nc")
    roles.success_rate(ds.success)              # == ds.success_rate
    roles.role_ratio(ds.gripper, ds.success)    # == ds.role_ratio

Definitions
-----------
success rate
    fraction of trials with ``success`` True.
gripper fraction of s-bot L
    among the successful trials, the fraction in which s-bot L (gripper 0)
    was the s-bot-gripper.  NaN when no trial succeeded.
role ratio
    the higher of the two robots' frequencies of being the s-bot-gripper,
    among successful trials: ``max(n_L, n_R) / (n_L + n_R)``, between 0.5 and
    1.  Undefined (NaN) when no trial succeeded.

Layer: lower (trial records).  ``records`` derives the summaries of
``posteval.nc`` with it; it imports no other module of sbotlab.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

GRIPPER_L = 0
GRIPPER_R = 1
NO_GRIPPER = -1


def _check_gripper(gripper, success):
    g = np.asarray(gripper)
    if g.size and not np.all(np.isin(g, (NO_GRIPPER, GRIPPER_L, GRIPPER_R))):
        bad = np.unique(g[~np.isin(g, (NO_GRIPPER, GRIPPER_L, GRIPPER_R))])
        raise ValueError(f"gripper codes must be -1 (none), 0 (s-bot L) or 1 (s-bot R); found {bad.tolist()}")
    if success is None:
        return g, g >= 0
    s = np.asarray(success)
    if s.dtype != bool:
        raise ValueError(f"success must be boolean, got dtype {s.dtype}")
    s_b, g_b = np.broadcast_arrays(s, g)
    if np.any(s_b & (g_b < 0)):
        raise ValueError("a trial marked successful has no gripping robot (gripper -1)")
    return g_b, s_b


def _reduce(func, *arrays, dim="trial", axis=-1):
    """Apply ``func(*numpy_arrays, axis=...)`` over ``dim`` for DataArrays, or ``axis`` for arrays.

    ``None`` entries (an optional argument left out) are passed through as None.
    """
    present = [a for a in arrays if a is not None]
    if any(isinstance(a, xr.DataArray) for a in present):
        if not all(isinstance(a, xr.DataArray) for a in present):
            raise ValueError("pass either all DataArrays or all NumPy arrays")
        for a in present:
            if dim not in a.dims:
                raise ValueError(f"dimension {dim!r} not in the record's dims {a.dims}")

        def inner(*xs, axis):
            it = iter(xs)
            return func(*(next(it) if a is not None else None for a in arrays), axis=axis)

        return xr.apply_ufunc(inner, *present, input_core_dims=[[dim]] * len(present), kwargs={"axis": -1})
    return func(*(np.asarray(a) if a is not None else None for a in arrays), axis=axis)


def _success_rate(success, axis=-1):
    s = np.asarray(success)
    if s.dtype != bool:
        raise ValueError(f"success must be boolean, got dtype {s.dtype}")
    if s.shape[axis] == 0:
        raise ValueError("cannot compute a success rate over zero trials")
    return s.mean(axis=axis)


def _counts(gripper, success, axis=-1):
    g, s = _check_gripper(gripper, success)
    n_l = np.sum(s & (g == GRIPPER_L), axis=axis)
    n_r = np.sum(s & (g == GRIPPER_R), axis=axis)
    return n_l, n_r


def _l_fraction(gripper, success, axis=-1):
    n_l, n_r = _counts(gripper, success, axis)
    n = n_l + n_r
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, n_l / np.maximum(n, 1), np.nan)


def role_ratio_from_counts(n_l, n_r):
    """max(n_L, n_R) / (n_L + n_R) from the counts of successes in which L and R gripped; NaN where both are 0."""
    n_l, n_r = np.asarray(n_l), np.asarray(n_r)
    n = n_l + n_r
    return np.where(n > 0, np.maximum(n_l, n_r) / np.maximum(n, 1), np.nan)


def _role_ratio(gripper, success, axis=-1):
    return role_ratio_from_counts(*_counts(gripper, success, axis))


def _n_success(gripper, success, axis=-1):
    n_l, n_r = _counts(gripper, success, axis)
    return n_l + n_r


def success_rate(success, dim="trial", axis=-1):
    """Fraction of successful trials (``success`` is boolean)."""
    return _reduce(_success_rate, success, dim=dim, axis=axis)


def n_successes(gripper, success=None, dim="trial", axis=-1):
    """Number of successful trials (counted where a robot gripped and, if given, ``success`` is True)."""
    return _reduce(_n_success, gripper, success, dim=dim, axis=axis)


def l_gripper_fraction(gripper, success=None, dim="trial", axis=-1):
    """Among successful trials, the fraction in which s-bot L gripped; NaN when none succeeded."""
    return _reduce(_l_fraction, gripper, success, dim=dim, axis=axis)


def role_ratio(gripper, success=None, dim="trial", axis=-1):
    """max(n_L, n_R) / (n_L + n_R) over successful trials (0.5 .. 1); NaN when none succeeded.

    ``gripper`` holds 0 (s-bot L gripped), 1 (s-bot R) or -1 (no grip).
    Without ``success``, a trial counts as successful when a robot gripped.
    """
    return _reduce(_role_ratio, gripper, success, dim=dim, axis=axis)


def summarise(ds: xr.Dataset, dim="trial") -> xr.Dataset:
    """Add the per-duplet derived variables to a dataset with ``success`` and ``gripper`` per trial."""
    out = ds.copy()
    out["success_rate"] = success_rate(ds["success"], dim=dim)
    out["success_rate"].attrs = {"long_name": "fraction of successful trials", "units": "1"}
    out["n_success"] = n_successes(ds["gripper"], ds["success"], dim=dim).astype(np.int32)
    out["n_success"].attrs = {"long_name": "successful trials"}
    out["role_ratio"] = role_ratio(ds["gripper"], ds["success"], dim=dim)
    out["role_ratio"].attrs = {
        "long_name": "role ratio: higher of the two robots' gripper frequencies among successes",
        "units": "1",
        "comment": "NaN where no trial succeeded (undefined)",
    }
    out["l_gripper_fraction"] = l_gripper_fraction(ds["gripper"], ds["success"], dim=dim)
    out["l_gripper_fraction"].attrs = {
        "long_name": "fraction of successes in which s-bot L was the gripper",
        "units": "1",
        "comment": "NaN where no trial succeeded (undefined)",
    }
    return out
