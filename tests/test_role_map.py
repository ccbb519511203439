"""What sets the role: the role map's measures on hand-made gripper grids, and a stand-in controller."""
from __future__ import annotations

import numpy as np
import pytest

from sbotlab.analysis import role_map
from sbotlab.analysis.roles import GRIPPER_L, GRIPPER_R, NO_GRIPPER
from sbotlab.stages import findings

N_DUPLETS, N_DIST, N_OFF = 3, 11, 5


def grid(fill=GRIPPER_L):
    return np.full((N_DUPLETS, N_DIST, N_OFF, N_OFF), fill, np.int8)


def test_a_constant_map_has_no_role_change_and_ratio_one():
    m = role_map.grid_measures(grid())
    assert np.all(m["zero_noise_role_ratio"] == 1)
    for name in ("changes_along_distance", "changes_along_offset_l", "changes_along_offset_r",
                 "distance_share", "offset_share"):
        assert np.all(m[name] == 0), name


def test_an_alternating_map_counts_every_change():
    g = grid()
    g[:, 1::2] = GRIPPER_R  # L, R, L, ... along the distance: 10 changes over 11 distances
    m = role_map.grid_measures(g)
    assert np.all(m["changes_along_distance"] == N_DIST - 1)
    assert np.all(m["changes_along_offset_l"] == 0) and np.all(m["changes_along_offset_r"] == 0)
    assert np.allclose(m["zero_noise_role_ratio"], 6 / 11)


def test_role_changes_skip_failed_starts():
    row = np.array([GRIPPER_L, NO_GRIPPER, GRIPPER_L, GRIPPER_R, NO_GRIPPER, GRIPPER_R, GRIPPER_L])
    assert role_map.role_changes(row) == 2
    assert role_map.role_changes(np.full(4, NO_GRIPPER)) == 0


def test_a_role_set_by_the_distance_alone_is_attributed_to_the_distance():
    """A stand-in controller: R grips from 27.5 cm on, whatever the orientations."""
    distances, offsets = role_map.grid_axes(N_DIST, N_OFF)
    g = np.broadcast_to(np.where(distances >= 27.5, GRIPPER_R, GRIPPER_L)[None, :, None, None],
                        (N_DUPLETS, N_DIST, N_OFF, N_OFF)).astype(np.int8)
    m = role_map.grid_measures(g)
    assert np.all(m["zero_noise_role_ratio"] < 1)
    assert np.all(m["changes_along_distance"] == 1)
    assert np.all(m["distance_share"] > 0.4)
    assert np.all(m["offset_share"] == 0)
    assert np.all(m["changes_along_offset_l"] == 0)


def test_a_role_set_by_the_orientation_offsets_is_attributed_to_them():
    distances, offsets = role_map.grid_axes(N_DIST, N_OFF)
    larger_is_l = np.subtract.outer(offsets, offsets) > 0
    g = np.broadcast_to(np.where(larger_is_l, GRIPPER_L, GRIPPER_R)[None, None], (N_DUPLETS, N_DIST, N_OFF, N_OFF))
    g = g.astype(np.int8)
    m = role_map.grid_measures(g)
    assert np.all(m["distance_share"] == 0)
    assert np.all(m["offset_share"] > 0)
    assert np.allclose(role_map.offset_follow_share(g, offsets, offsets), 1.0)
    coin = np.random.default_rng(1).integers(0, 2, g.shape).astype(np.int8)
    assert np.all(role_map.offset_follow_share(coin, offsets, offsets) < 0.7)


def test_noise_share_counts_changed_roles_among_pairs_that_gripped():
    det = np.array([[GRIPPER_L, GRIPPER_R, NO_GRIPPER]])
    noisy = np.array([[[GRIPPER_L, GRIPPER_R], [GRIPPER_R, NO_GRIPPER], [GRIPPER_L, GRIPPER_L]]])
    # pairs where both gripped: (L,L), (L,R), (R,R): one change in three
    assert role_map.noise_share(det, noisy)[0] == pytest.approx(1 / 3)
    assert np.isnan(role_map.noise_share(np.full((1, 2), NO_GRIPPER), np.zeros((1, 2, 3), np.int8))[0])


def test_bad_gripper_codes_are_refused():
    with pytest.raises(ValueError, match="gripper codes"):
        role_map.grid_measures(np.full((1, 2, 1, 1), 3))


def test_controller_generations_read_every_stride_and_the_last():
    assert findings.controller_generations(10_000, 1_000).tolist() == [999 + 1000 * k for k in range(10)]
    assert findings.controller_generations(6, 4).tolist() == [3, 5]
    with pytest.raises(ValueError):
        findings.controller_generations(6, 0)


def test_the_engine_role_map_of_an_evolved_like_genotype_is_deterministic_and_shaped():
    """Noise off: the same grid twice gives the same grippers; a symmetric start at zero offsets grips nobody
    or is decided, but both robots never grip at once (codes stay valid)."""
    from sbotlab.engine import orientations
    from sbotlab.engine.ctrnn import GENOTYPE_LENGTH

    g = np.random.default_rng(3).uniform(-4, 4, (1, GENOTYPE_LENGTH))
    duplets = orientations.duplets(4)[:3]
    distances, offsets = role_map.grid_axes(3, 3)
    a = role_map.role_map(g, duplets, distances, offsets, seed=1, max_collisions=1)
    b = role_map.role_map(g, duplets, distances, offsets, seed=2, max_collisions=1)
    assert a.shape == (1, 3, 3, 3, 3)
    assert np.array_equal(a, b), "with every noise term off the key must not matter"
    det, noisy = role_map.noise_test(g, duplets, starts=2, repeats=3, seed=1, max_collisions=1)
    assert det.shape == (1, 3, 2) and noisy.shape == (1, 3, 2, 3)
