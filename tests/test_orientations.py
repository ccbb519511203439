"""Orientation duplets (eqs. 2-3)."""
import numpy as np
import pytest

from sbotlab.engine import orientations


def test_theta():
    np.testing.assert_allclose(np.degrees(orientations.theta(4)), [0, 90, 180, 270])
    assert len(orientations.theta(8)) == 8
    with pytest.raises(ValueError, match="positive integer"):
        orientations.theta(0)
    with pytest.raises(ValueError, match="positive integer"):
        orientations.theta(2.5)


@pytest.mark.parametrize("n, m, n_sym", [(1, 1, 1), (4, 10, 4), (8, 36, 8)])
def test_duplet_counts(n, m, n_sym):
    d = orientations.duplets(n)
    assert d.shape == (m, 2)
    assert m == orientations.n_duplets(n)
    assert orientations.is_symmetric(d).sum() == n_sym
    assert np.all(d[:, 0] <= d[:, 1])  # (alpha, beta) == (beta, alpha): listed once
    assert len({tuple(np.round(np.degrees(r), 6)) for r in d}) == m
    allowed = set(np.round(np.degrees(orientations.theta(n)), 6))
    assert set(np.round(np.degrees(d.ravel()), 6)) <= allowed


def test_theta4_duplets_explicit():
    got = {tuple(r) for r in np.round(np.degrees(orientations.duplets(4))).astype(int)}
    want = {(a, b) for a in (0, 90, 180, 270) for b in (0, 90, 180, 270) if a <= b}
    assert got == want


@pytest.mark.parametrize(
    "bad, message",
    [([[0.0, 1.0, 2.0]], "shape"), ([0.0], "shape"), ([[0.0, np.nan]], "non-finite"), ([[np.inf, 0.0]], "non-finite")],
)
def test_malformed_duplets(bad, message):
    with pytest.raises(ValueError, match=message):
        orientations.validate_duplets(bad)
    with pytest.raises(ValueError, match=message):
        orientations.is_symmetric(bad)
