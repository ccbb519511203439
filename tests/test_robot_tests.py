"""The robot-test stage (sbotlab.stages.robot_tests): profiles, RA-phases between attempts, the tables,
the config checks, and Table 1 as printed."""
import numpy as np
import pytest
import xarray as xr

from sbotlab.book import compare
from sbotlab.data import contracts, paper
from sbotlab.engine import protocol, world
from sbotlab.settings import config
from sbotlab.stages import robot_tests as rt

KIND = {k: i for i, k in enumerate(protocol.ATTEMPT_KINDS)}
OUTCOME = {k: i for i, k in enumerate(protocol.OUTCOMES)}


# ------------------------------------------------------------------ profiles


def test_profile_strength_scales_from_nominal():
    nominal = world.WorldParams()
    prof = {"camera_distance_gain": 1.2, "camera_distance_bias": 2.0, "camera_range": 40.0,
            "angle_noise_extra": 3.0, "gs_miss_rate": 0.1}
    zero = rt.profile_world(prof, 0.0)
    assert zero == {"camera_distance_gain": 1.0, "camera_distance_bias": 0.0, "camera_range": nominal.camera_range,
                    "angle_noise": nominal.angle_noise, "gs_miss_rate": 0.0}
    one = rt.profile_world(prof, 1.0)
    assert one["camera_distance_gain"] == pytest.approx(1.2) and one["camera_range"] == pytest.approx(40.0)
    assert one["angle_noise"] == pytest.approx(nominal.angle_noise + np.radians(3.0))
    three = rt.profile_world(prof, 3.0)
    assert three["camera_range"] == pytest.approx(20.0) and three["gs_miss_rate"] == pytest.approx(0.3)
    assert rt.profile_world({"gs_miss_rate": 0.5}, 3.0)["gs_miss_rate"] == 1.0  # a rate stays a rate
    assert rt.profile_world({}, 2.0) == {}


@pytest.mark.parametrize("profile, strength, message", [
    ({"camera_gain": 1.1}, 1.0, "unknown field"),
    ({}, -1.0, "strength"),
    ({}, float("nan"), "strength"),
])
def test_bad_profiles_fail_loudly(profile, strength, message):
    with pytest.raises(ValueError, match=message):
        rt.profile_world(profile, strength)


def _section(**changes):
    """The test scale's robot_tests section as the workflow resolves it (config/config.yaml over the scale file)."""
    return config.merge(config.workflow_config(overrides={"scale": "test"})["robot_tests"], changes)


def test_the_shipped_config_names_known_profiles():
    cfg = _section()
    config.check_section("robot_tests", cfg)
    config.check({"robot_tests": cfg})
    simulated = {c["table1"] for c in cfg["conditions"].values() if "table1" in c}
    assert simulated == set(paper.TABLE1["rows"]), "every row of Table 1 has its simulated condition"


def test_an_unknown_profile_stops_the_workflow_before_any_job():
    cfg = _section(conditions={"sim-B30": {"distance": 30, "profile": "violet"}})
    with pytest.raises(config.ConfigError, match="robot_tests.conditions.sim-B30.profile.*violet"):
        config.check({"robot_tests": cfg})
    cfg = _section(sweep={"profile": "violet", "strengths": [0, 1]})
    with pytest.raises(config.ConfigError, match="robot_tests.sweep.profile"):
        config.check({"robot_tests": cfg})


# ------------------------------------------------------------------ RA-phases between attempts


def _result(n_steps, heading, distance, start, end, kind, outcome, attempts):
    n = len(heading)
    z = np.zeros(n, np.int32)
    return protocol.Result(outcome=np.asarray(outcome, np.int8), gripper=np.where(np.asarray(outcome) == 0, 0, -1),
                           end_step=np.full(n, n_steps - 1), n_collisions=z, attempts=np.asarray(attempts),
                           out_of_range=z, kind=np.asarray(kind, np.int8), start=np.asarray(start),
                           end=np.asarray(end), heading=np.asarray(heading, np.float32),
                           distance=np.asarray(distance, np.float32))


def test_ra_phase_is_found_only_where_the_robots_oscillate_near_each_other():
    T, dt = 200, 0.2
    t = np.arange(T)
    still = np.zeros((T, 2))
    wobble = still.copy()
    wobble[100:150, 0] = 8.0 * np.sign(np.sin(2 * np.pi * t[100:150] / 10))  # +-40 deg/s turns, period 2 s
    wobble[:, 0] = np.cumsum(wobble[:, 0])
    near, far = np.full(T, 20.0), np.full(T, 45.0)
    # Attempt 1 over steps 40-60, attempt 2 from step 170: the oscillation lies between them.
    start, end = [[40, 170, -1]] * 3, [[60, 180, -1]] * 3
    kind = [[KIND["I1"], KIND["success"], 0]] * 3
    res = _result(T, [wobble, still, wobble], [near, near, far], start, end, kind, [0, 0, 0], [2, 2, 2])
    ra = rt.ra_before_attempts(res, dt)
    assert ra.tolist() == [[0, 1, -1], [0, 0, -1], [0, 0, -1]]


# ------------------------------------------------------------------ tables from a constructed dataset


def _dataset():
    """Two conditions x 3 duplets x 2 repeats, with hand-set outcomes."""
    I1, I2, S, N = KIND["I1"], KIND["I2"], KIND["success"], KIND["none"]
    kinds = np.full((2, 3, 2, 4), N, np.int8)
    outcome = np.zeros((2, 3, 2), np.int8)
    ra = np.full((2, 3, 2, 4), -1, np.int8)
    # condition 0: four first-attempt successes, one I1 -> success at 2 (new RA), one I2, I1 -> success at 3
    kinds[0, :2, :, 0] = S
    kinds[0, 2, 0, :2] = (I1, S)
    ra[0, 2, 0, :2] = (0, 1)
    kinds[0, 2, 1, :3] = (I2, I1, S)
    ra[0, 2, 1, :3] = (0, 0, 1)
    # condition 1: one failure after an I1, one unresolved without attempts, four successes at 1
    kinds[1, :2, :, 0] = S
    kinds[1, 2, 0, 0] = I1
    outcome[1, 2, 0] = OUTCOME["failure"]
    outcome[1, 2, 1] = OUTCOME["unresolved"]
    success_attempt = np.where(outcome == 0, (kinds != N).sum(-1), 0)
    return contracts.ROBOT_TESTS.build(other_sizes=2, outcome=outcome, success_attempt=success_attempt,
                                       attempt_kind=kinds, ra_before=ra, condition=["a", "b"],
                                       condition_table1=["G25", "G30"])


def test_trials_are_keyed_by_their_start_not_by_the_condition_list():
    a, b = rt.start_trials(7, 30.0, 2), rt.start_trials(7, 30.0, 2)
    assert (a.key == b.key).all() and (a.distance == 30.0).all()
    other = rt.start_trials(7, 25.0, 2)
    assert not (other.key == a.key).all(axis=-1).any(), "another start distance draws other trials"
    assert not (rt.start_trials(8, 30.0, 2).key == a.key).all(axis=-1).any(), "another seed draws other trials"


def test_table_counts_attempts_and_their_inaccuracies():
    rows = rt.table(_dataset())
    a, b = rows
    assert (a["trials"], a["1st"], a["2nd"], a["2nd I1"], a["2nd I2"], a["3rd"], a["3rd I1"], a["3rd I2"]) == \
        (6, 4, 1, 1, 0, 1, 1, 1)
    assert (a["failures"], a["unresolved"], a["later"]) == (0, 0, 0)
    assert (b["1st"], b["2nd"], b["failures"], b["unresolved"]) == (4, 0, 1, 1)


def test_recovery_counts_connections_and_new_ra_phases():
    a, b = rt.recovery(_dataset())
    assert (a["failed_first"], a["connected"], a["new_ra"], a["first_I1"], a["first_I2"]) == (2, 2, 1, 1, 1)
    assert (b["failed_first"], b["connected"], b["new_ra"]) == (1, 0, 0)


def test_scorecard_rows_judge_the_tables(tmp_path):
    from sbotlab.data import io

    ds = _dataset()
    io.write_dataset(ds, tmp_path / "robot_tests.nc", contract=contracts.ROBOT_TESTS)
    rows = compare.robot_test_rows(tmp_path)
    assert [r.chapter for r in rows] == ["robot_tests"] * 3
    # 6 trials per condition: too few for a verdict
    assert all(r.verdict.status == compare.NOT_COMPARABLE for r in rows)
    big = xr.concat([ds] * 10, dim="duplet", data_vars="minimal", coords="minimal", compat="override")  # 60 trials per condition: 40 first-attempt successes = 67 %
    io.write_dataset(big, tmp_path / "robot_tests.nc", contract=contracts.ROBOT_TESTS)
    first, recovered, connected = compare.robot_test_rows(tmp_path)
    assert first.verdict.status == compare.REPRODUCED  # 67 % in both conditions, inside 58-81 %
    assert "20 of 30" in recovered.build and recovered.verdict.status == compare.NOT_REPRODUCED
    assert "100 of 120" in connected.build and connected.verdict.status == compare.NOT_REPRODUCED
    # a condition that simulates no row of Table 1 is not judged against it
    io.write_dataset(big.assign_coords(condition_table1=("condition", ["G25", ""])), tmp_path / "robot_tests.nc",
                     contract=contracts.ROBOT_TESTS)
    first, recovered, connected = compare.robot_test_rows(tmp_path)
    assert "20 of 20" in recovered.build and recovered.verdict.status == compare.REPRODUCED
    assert "60 of 60" in connected.build


# ------------------------------------------------------------------ Table 1 as printed


def test_table1_inconsistencies_are_computed_from_the_printed_numbers():
    notes = paper.table1_inconsistencies()
    assert any("135 successes in 136 trials" in n and "144" in n for n in notes)
    assert any("R30 row adds up to 37 trials and 102.8 %" in n for n in notes)
    fixed = {"trials_per_test": 36, "rows": {"X": dict(paper.TABLE1["rows"]["G25"])}}
    assert not any("X" in n for n in paper.table1_inconsistencies(fixed))


# ------------------------------------------------------------------ the stage at the test scale


@pytest.mark.slow
def test_stage_writes_the_dataset_and_the_chapter_shows_it(e2e_root):
    import re

    from sbotlab.data import io
    from conftest import assert_figure

    ds = contracts.load_robot_tests(e2e_root / "data/test/robot_tests.nc")
    cfg = io.dataset_config(ds)["robot_tests"]
    assert list(ds.condition.values)[:4] == ["sim-G25", "sim-G30", "sim-B30", "sim-R30"], "Table 1's row order"
    expected = {"duplet": 36, "trial": cfg["trials_per_duplet"], "attempt": cfg["max_attempts"],
                "strength": len(cfg["sweep"]["strengths"])}
    assert {k: ds.sizes[k] for k in expected} == expected
    for name in ("outcome", "attempt_kind", "ra_before"):
        assert {"flag_values", "flag_meanings"} <= set(ds[name].attrs), name
    for name in ("time_to_connection", "time_out_of_range", "attempts", "n_collisions"):
        assert "units" in ds[name].attrs and "long_name" in ds[name].attrs, name
    assert {"git_commit", "config", "seed"} <= set(ds.attrs)
    # a trial's record agrees with itself
    success = ds.outcome.values == OUTCOME["success"]
    assert ((ds.success_attempt.values > 0) == success).all()
    assert np.isfinite(ds.time_to_connection.values[success]).all()
    assert np.isnan(ds.time_to_connection.values[~success]).all()
    assert (ds.end_step.values <= cfg["time_cap"]).all()
    for f in ("sbotlab-robot-tests-attempts.png", "sbotlab-robot-tests-sweep.png", "sbotlab-robot-tests-attempts.pdf"):
        assert_figure(e2e_root / "figures/test" / f)
    for f in ("sbotlab-robot-tests-recovery-i1.gif", "sbotlab-robot-tests-recovery-i2.gif"):
        assert (e2e_root / "figures/test" / f).read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    # conditions that start alike run the same trials: the sweep's nominal end is sim-G30, and
    # its strength 1 is the red profile of sim-R30, trial for trial
    for strength, condition in ((0.0, "sim-G30"), (1.0, "sim-R30")):
        for name in ("outcome", "attempts", "attempt_kind"):
            assert (ds[f"sweep_{name}"].sel(strength=strength).values == ds[name].sel(condition=condition).values).all(), name
    # the chapter's simulated Table 1 holds the dataset's counts
    page = (e2e_root / "book/_build/test/html/robot_tests.html").read_text()
    text = re.sub(r"<[^>]+>", " ", page).replace("\u2019", "'")  # Sphinx's typographic apostrophes
    for row in rt.table(ds):
        n = row["trials"]
        assert f"{row['1st']} ({100 * row['1st'] / n:.1f} %)" in text, row["condition"]
    for note in paper.table1_inconsistencies():
        assert note.split(";")[0][:40] in text
