"""Success rate and role ratio on hand-made trial records."""
from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from sbotlab.analysis import roles


def test_all_l():
    g = np.zeros(10, np.int8)
    assert roles.success_rate(g >= 0) == 1.0
    assert roles.role_ratio(g) == 1.0
    assert roles.l_gripper_fraction(g) == 1.0


def test_all_r_gives_ratio_one_and_l_fraction_zero():
    g = np.ones(7, np.int8)
    assert roles.role_ratio(g) == 1.0
    assert roles.l_gripper_fraction(g) == 0.0


def test_half_and_half():
    g = np.array([0, 1, 0, 1, 1, 0], np.int8)
    assert roles.role_ratio(g) == 0.5
    assert roles.l_gripper_fraction(g) == 0.5


def test_failures_do_not_count_in_the_role_ratio():
    g = np.array([0, 0, 0, 1, -1, -1, -1, -1], np.int8)
    s = g >= 0
    assert roles.success_rate(s) == pytest.approx(0.5)
    assert roles.role_ratio(g, s) == pytest.approx(0.75)
    assert roles.n_successes(g, s) == 4


def test_no_success_gives_nan():
    g = np.full(5, -1, np.int8)
    assert roles.success_rate(g >= 0) == 0.0
    assert np.isnan(roles.role_ratio(g))
    assert np.isnan(roles.l_gripper_fraction(g))
    assert roles.n_successes(g) == 0


def test_per_duplet_rows_numpy_and_xarray_agree():
    g = np.array([[0, 0, 0, 0], [0, 1, 0, 1], [-1, -1, -1, -1], [1, 1, 1, -1]], np.int8)
    expected = np.array([1.0, 0.5, np.nan, 1.0])
    np.testing.assert_array_equal(roles.role_ratio(g), expected)
    da = xr.DataArray(g, dims=("duplet", "trial"), coords={"alpha": ("duplet", [0.0, 45, 90, 135])})
    out = roles.role_ratio(da, da >= 0)
    assert out.dims == ("duplet",)
    np.testing.assert_array_equal(out.values, expected)
    np.testing.assert_array_equal(out["alpha"].values, [0.0, 45, 90, 135])
    np.testing.assert_allclose(roles.success_rate(da >= 0).values, [1, 1, 0, 0.75])


def test_dim_other_than_last():
    g = xr.DataArray(np.array([[0, 1], [0, 1], [0, -1]], np.int8), dims=("trial", "duplet"))
    np.testing.assert_array_equal(roles.role_ratio(g).values, [1.0, 1.0])
    np.testing.assert_allclose(roles.success_rate(g >= 0).values, [1.0, 2 / 3])


def test_summarise_adds_derived_variables():
    g = np.array([[0, 0, -1], [-1, -1, -1]], np.int8)
    ds = xr.Dataset({"gripper": (("duplet", "trial"), g), "success": (("duplet", "trial"), g >= 0)})
    out = roles.summarise(ds)
    np.testing.assert_allclose(out["success_rate"].values, [2 / 3, 0])
    assert out["role_ratio"].values[0] == 1.0 and np.isnan(out["role_ratio"].values[1])
    np.testing.assert_array_equal(out["n_success"].values, [2, 0])


def test_bad_records_are_rejected():
    with pytest.raises(ValueError, match="gripper codes"):
        roles.role_ratio(np.array([0, 2, 1]))
    with pytest.raises(ValueError, match="no gripping robot"):
        roles.role_ratio(np.array([0, -1]), np.array([True, True]))
    with pytest.raises(ValueError, match="boolean"):
        roles.success_rate(np.array([1, 0]))
    with pytest.raises(ValueError, match="dimension"):
        roles.role_ratio(xr.DataArray(np.zeros(3, np.int8), dims="x"))
