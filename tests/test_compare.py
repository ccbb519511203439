"""Verdicts (sbotlab.book.compare) on constructed cases, and the scorecard computed from constructed datasets."""
from __future__ import annotations

import shutil

import numpy as np
import pytest
import xarray as xr

from sbotlab.book import compare
from sbotlab.book.compare import NOT_COMPARABLE, NOT_REPRODUCED, REPRODUCED
from sbotlab.data import contracts, io

# ----------------------------------------------------------------- intervals


def test_binomial_ci_brackets_the_share_and_reaches_the_ends():
    lo, hi = compare.binomial_ci(4, 20)
    assert lo < 0.2 < hi and lo == pytest.approx(0.0573, abs=1e-3) and hi == pytest.approx(0.4366, abs=1e-3)
    assert compare.binomial_ci(0, 10)[0] == 0.0 and compare.binomial_ci(10, 10)[1] == 1.0
    assert all(np.isnan(compare.binomial_ci(0, 0)))
    with pytest.raises(ValueError, match="impossible"):
        compare.binomial_ci(11, 10)


def test_bootstrap_median_rate_covers_duplets_and_trials():
    med, lo, hi = compare.bootstrap_median_rate([95] * 28, 100)
    assert med == 0.95 and lo < 0.95 < hi and hi - lo < 0.06  # trial sampling alone: about +-4 points
    med, lo, hi = compare.bootstrap_median_rate([], 100)
    assert np.isnan(med) and np.isnan(lo)
    assert compare.bootstrap_median_rate([5, 6, 7], 10, seed=1) == compare.bootstrap_median_rate([5, 6, 7], 10, seed=1)


# ----------------------------------------------------------------- band verdicts


@pytest.mark.parametrize(
    ("value", "low", "high", "expected"),
    [
        (0.95, 0.93, 0.97, REPRODUCED),  # inside
        (0.70, 0.65, 0.75, NOT_REPRODUCED),  # wholly below
        (0.50, 0.45, 0.90, REPRODUCED),  # the interval reaches the band's lower edge exactly
        (0.50, 0.45, 0.8999, NOT_REPRODUCED),  # just short of it
        (1.00, 1.00, 1.00, REPRODUCED),  # at the upper edge
        (float("nan"), float("nan"), float("nan"), NOT_COMPARABLE),  # no data
    ],
)
def test_band_verdict(value, low, high, expected):
    assert compare.band_verdict(value, low, high, (0.90, 1.00)).status == expected


def test_band_verdict_with_too_few_trials_is_not_comparable():
    v = compare.band_verdict(0.2, 0.1, 0.3, (0.9, 1.0), n=10, min_n=20)
    assert v.status == NOT_COMPARABLE and "trials: 10, 20 needed" in v.reason
    assert compare.band_verdict(0.2, 0.1, 0.3, (0.9, 1.0), n=20, min_n=20).status == NOT_REPRODUCED


def test_rate_verdict_through_the_binomial_interval():
    assert compare.rate_verdict(90, 100, (0.75, 1.0)).status == REPRODUCED
    assert compare.rate_verdict(60, 100, (0.75, 1.0)).status == NOT_REPRODUCED
    assert compare.rate_verdict(68, 100, (0.75, 1.0)).status == REPRODUCED  # its interval reaches 0.75
    assert compare.rate_verdict(3, 5, (0.75, 1.0)).status == NOT_COMPARABLE
    assert compare.rate_verdict(0, 0, (0.75, 1.0)).status == NOT_COMPARABLE


def test_verdict_refuses_unknown_status():
    with pytest.raises(ValueError, match="verdict must be one of"):
        compare.Verdict("maybe")
    assert str(compare.Verdict(NOT_REPRODUCED, "why")) == "not reproduced (why)"


# ----------------------------------------------------------------- flatness


def test_flat_verdict_accepts_a_visibly_flat_line_with_precise_points():
    # 93-98 with +-0.6 per point: the spread is far above the points' noise, but within the plot's resolution
    means = [93, 95, 97, 98, 96, 94, 95]
    v, info = compare.flat_verdict(means, [0.6] * 7, n_trials=1000)
    assert v.status == REPRODUCED and info["spread"] == 5
    # a line that falls from 95 to 40 is not flat
    v, _ = compare.flat_verdict([95, 94, 90, 70, 40], [2] * 5, n_trials=1000)
    assert v.status == NOT_REPRODUCED


def test_flat_verdict_allows_the_spread_that_noisy_points_give_by_chance():
    # few trials per level: each point is +-15; a spread of 30 is what such points show by chance
    v, info = compare.flat_verdict([60, 75, 90, 70, 65, 80], [15] * 6, n_trials=40)
    assert v.status == REPRODUCED and info["allowed"] > 30
    v, info = compare.flat_verdict([60, 75, 90, 70, 65, 80], [1] * 6, n_trials=40)
    assert v.status == NOT_REPRODUCED


def test_flat_verdict_at_the_edge_and_without_data():
    v, _ = compare.flat_verdict([90, 95, 100], [0.1] * 3, n_trials=100)  # spread exactly the tolerance
    assert v.status == REPRODUCED
    v, _ = compare.flat_verdict([90, 95, 100.01], [0.1] * 3, n_trials=100)
    assert v.status == NOT_REPRODUCED
    assert compare.flat_verdict([np.nan] * 5, [1] * 5, n_trials=100)[0].status == NOT_COMPARABLE
    assert compare.flat_verdict([90, 95, 100], [1] * 3, n_trials=10)[0].status == NOT_COMPARABLE


# ----------------------------------------------------------------- the noise threshold and the coin


def test_threshold_level_and_verdict():
    levels = [0.0, 0.01, 0.03, 0.1, 0.3, 1.0]
    assert compare.threshold_level(levels, [0, 10, 50, 90, 95, 96], [90] * 6) == 0.1
    assert compare.threshold_level(levels, [0, 95, 50, 90, 95, 96], [90] * 6) == 0.1  # must stay above
    assert np.isnan(compare.threshold_level(levels, [0] * 6, [90] * 6))
    assert compare.threshold_verdict(0.1, 0.1, 100).status == REPRODUCED
    assert compare.threshold_verdict(0.35, 0.1, 100).status == REPRODUCED  # at the edge (factor 3.5)
    assert compare.threshold_verdict(0.36, 0.1, 100).status == NOT_REPRODUCED
    assert compare.threshold_verdict(0.0, 0.1, 100).status == NOT_REPRODUCED
    assert compare.threshold_verdict(float("nan"), 0.1, 100, never=True).status == NOT_REPRODUCED
    assert compare.threshold_verdict(float("nan"), 0.1, 100).status == NOT_COMPARABLE
    assert compare.threshold_verdict(0.1, 0.1, 10).status == NOT_COMPARABLE


def test_fair_coin_ratio_high():
    # 10 successes: a split of 8-2 or more even has probability 0.979, 9-1 or worse 0.021
    assert compare.fair_coin_ratio_high(10) == pytest.approx(0.8)
    assert 0.5 < compare.fair_coin_ratio_high(1000) < 0.54
    assert np.isnan(compare.fair_coin_ratio_high(0))


def test_count_verdict_needs_the_paper_s_generations():
    assert compare.count_verdict(4, 20, 4, 20, 1_000, 10_000).status == NOT_COMPARABLE
    assert compare.count_verdict(4, 20, 4, 20, 10_000, 10_000).status == REPRODUCED
    assert compare.count_verdict(15, 20, 4, 20, 10_000, 10_000).status == NOT_REPRODUCED
    assert compare.count_verdict(1, 3, 4, 20, 10_000, 10_000).status == NOT_COMPARABLE  # 3 runs are too few


# ----------------------------------------------------------------- the scorecard from datasets

N_TRIALS = 100


def _write(ds, path):
    return io.write_dataset(ds, path, config={"scale": "constructed"}, contract=contracts.contract_for(path))


def _evolution():
    return contracts.EVOLUTION.build(reached_F100=[1, 1, 1, 1] + [0] * 16, sizes={"generation": 10_000, "gene": 1})


def _posteval(asym_successes=95):
    rng = np.random.default_rng(0)
    sym = np.array([True] * 8 + [False] * 28)
    success = np.zeros((36, N_TRIALS), dtype=bool)
    for d in range(36):
        k = 95 if sym[d] else asym_successes
        success[d, :k] = True
    gripper = np.where(sym[:, None], rng.integers(0, 2, (36, N_TRIALS)), 0)
    share_l = np.array([(gripper[d][success[d]] == 0).mean() for d in range(36)])
    role = np.maximum(share_l, 1 - share_l)
    return contracts.POSTEVAL.build(success=success, symmetric=sym, role_ratio=role)


def _noise_sweep():
    levels = np.array([0.0, 0.01, 0.03, 0.1, 0.3, 1.0])
    mean = np.array([[95.0] * 6, [5, 20, 60, 92, 95, 95], [94.0] * 6])  # asymmetric, symmetric, symmetric+1
    return contracts.NOISE_SWEEP.build(mean_fitness=mean, fitness_ci_low=mean - 2, fitness_ci_high=mean + 2,
                                       condition=["asymmetric", "symmetric", "symmetric+1"], noise_scale=levels,
                                       sizes={"trial": N_TRIALS})


def _phases(ra_skips=10):
    skip = np.array([[ra_skips / N_TRIALS, 0.5]] * 3)
    return contracts.PHASES.build(ra_skip_fraction=skip, ra_skip_n=np.array([[N_TRIALS, 10]] * 3),
                                  group=["asymmetric", "symmetric", "all"], outcome=["success", "failure"],
                                  other_sizes=1)


def _selection():
    return contracts.SELECTION.build(fallback_used=False, chosen_run=2, chosen_generation=7_000,
                                     chosen_success_rate=0.96, attrs={"n_trials": 36_000, "pool_size": 20_000},
                                     other_sizes=1)


@pytest.fixture(scope="module")
def _default_data(tmp_path_factory):
    """The default datasets, written once for the module (writing them is what these tests spend most on)."""
    root = tmp_path_factory.mktemp("scorecard")
    for name, build in (("evolution", _evolution), ("posteval", _posteval), ("noise_sweep", _noise_sweep),
                        ("phases", _phases), ("selection", _selection), ("robot_tests", _robot_tests)):
        _write(build(), root / f"{name}.nc")
    return root


@pytest.fixture
def scorecard_data(_default_data):
    """``make(dest, asym_successes=None, ra_skips=None)``: datasets holding what the scorecard reads at a size
    where every verdict is comparable (the rest filled in from the contracts); only the dataset of a value
    given is written anew, the others are the defaults' copies."""
    def make(dest, asym_successes=None, ra_skips=None):
        dest.mkdir(parents=True, exist_ok=True)
        for f in _default_data.glob("*.nc"):
            shutil.copyfile(f, dest / f.name)
        if asym_successes is not None:
            _write(_posteval(asym_successes), dest / "posteval.nc")
        if ra_skips is not None:
            _write(_phases(ra_skips), dest / "phases.nc")
        return dest
    return make


def _robot_tests(first=252, recovered=105):
    """Table 1's four conditions x 36 duplets x 10 trials: ``first`` connect at attempt 1, ``recovered`` after
    an I1 at attempt 2, the rest lose each other."""
    from sbotlab.engine import protocol

    n = 360
    kind = np.zeros((4, n, 8), np.int8)
    kind[:, :first, 0] = protocol.ATTEMPT_KINDS.index("success")
    kind[:, first:, 0] = protocol.ATTEMPT_KINDS.index("I1")
    kind[:, first:first + recovered, 1] = protocol.ATTEMPT_KINDS.index("success")
    outcome = np.full((4, n), protocol.OUTCOMES.index("failure"), np.int8)
    outcome[:, :first + recovered] = protocol.OUTCOMES.index("success")
    attempt = np.zeros((4, n), np.int16)
    attempt[:, :first], attempt[:, first:first + recovered] = 1, 2
    shape = lambda a: a.reshape((4, 36, 10) + a.shape[2:])  # noqa: E731
    return contracts.ROBOT_TESTS.build(
        other_sizes=2, outcome=shape(outcome), success_attempt=shape(attempt), attempt_kind=shape(kind),
        ra_before=np.ones_like(shape(kind)), condition=["sim-G25", "sim-G30", "sim-B30", "sim-R30"],
        condition_table1=["G25", "G30", "B30", "R30"])


def _verdicts(data_dir):
    return {row.claim: row.verdict.status for row in compare.scorecard(data_dir)}


def test_scorecard_has_one_row_per_headline_claim(tmp_path, scorecard_data):
    rows = compare.scorecard(scorecard_data(tmp_path))
    assert len(rows) == 13
    assert {r.chapter for r in rows} == {"evolution", "posteval", "noise", "dynamics", "robot_tests", "selection"}
    verdicts = {r.claim: r.verdict.status for r in rows}
    assert set(verdicts.values()) == {REPRODUCED}, verdicts
    assert all(r.paper and r.build and r.scale for r in rows)


def test_scorecard_verdict_flips_when_a_value_crosses_the_band_edge(tmp_path, scorecard_data):
    claim = "successful trials go through a role-allocation phase"
    # 34 of 100 skip: 66 % go through, whose 95 % interval still reaches 75 %; 35 skip: it no longer does
    assert compare.binomial_ci(66, 100)[1] >= 0.75 > compare.binomial_ci(65, 100)[1]
    before = _verdicts(scorecard_data(tmp_path / "a", ra_skips=34))
    after = _verdicts(scorecard_data(tmp_path / "b", ra_skips=35))
    assert before[claim] == REPRODUCED and after[claim] == NOT_REPRODUCED
    assert {k: v for k, v in before.items() if k != claim} == {k: v for k, v in after.items() if k != claim}


def test_scorecard_success_rate_flips_at_the_band_edge(tmp_path, scorecard_data):
    claim = "median success rate, asymmetric starts (Fig. 4a)"
    assert _verdicts(scorecard_data(tmp_path / "a", asym_successes=90))[claim] == REPRODUCED
    assert _verdicts(scorecard_data(tmp_path / "b", asym_successes=80))[claim] == NOT_REPRODUCED


def test_symmetric_plus_one_must_be_flat_beside_the_asymmetric_line(tmp_path, scorecard_data):
    data = scorecard_data(tmp_path)
    claim = "Fig. 5: fitness of symmetric + 1° starts (at the asymmetric level) does not depend on noise"
    assert _verdicts(data)[claim] == REPRODUCED
    ns = xr.open_dataset(data / "noise_sweep.nc", engine="h5netcdf").load()
    for var in ("mean_fitness", "fitness_ci_low", "fitness_ci_high"):  # flat, but at zero: every trial fails
        ns[var].loc[{"condition": "symmetric+1"}] = 0.0
    ns.close()
    _write(ns, data / "noise_sweep.nc")
    row = {r.claim: r for r in compare.scorecard(data)}[claim]
    assert row.verdict.status == NOT_REPRODUCED and "below the asymmetric line" in row.verdict.reason


def test_robot_test_rows_flip_at_the_band_edges(tmp_path):
    first = "robot-test protocol: connected at the first attempt (Table 1)"
    recover = "robot-test protocol: robots recover from almost all inaccuracies"
    for name, ds, verdicts in (
        ("a", _robot_tests(first=252), {first: REPRODUCED, recover: REPRODUCED}),
        ("b", _robot_tests(first=340, recovered=20), {first: NOT_REPRODUCED, recover: REPRODUCED}),
        ("c", _robot_tests(first=252, recovered=80), {first: REPRODUCED, recover: NOT_REPRODUCED}),
    ):
        (tmp_path / name).mkdir()
        _write(ds, tmp_path / name / "robot_tests.nc")
        got = {r.claim: r.verdict.status for r in compare.robot_test_rows(tmp_path / name)}
        assert {k: got[k] for k in verdicts} == verdicts, name


def test_scorecard_reads_the_datasets_not_constants(tmp_path, scorecard_data):
    data = scorecard_data(tmp_path)
    ns = xr.open_dataset(data / "noise_sweep.nc", engine="h5netcdf").load()
    ns["mean_fitness"].loc[{"condition": "asymmetric", "noise_scale": 0.0}] = 40.0
    ns.close()
    _write(ns, data / "noise_sweep.nc")
    v = _verdicts(data)
    assert v["Fig. 5: fitness of asymmetric starts does not depend on noise"] == NOT_REPRODUCED


# ----------------------------------------------------------------- across runs (run_findings.nc)


def _run_findings(asym_l_share=(1.0, 0.5), n=100):
    """Two runs x two generations read; in the last, run i's asymmetric duplets grip with L in ``asym_l_share[i]``
    of 95 successes per duplet; symmetric duplets split evenly; a paper-like noise sweep; 60 of 60 RA phases."""
    sym = np.array([True] * 8 + [False] * 28)
    n_success = np.full((2, 2, 36), 95, np.int32)
    n_l = np.where(sym, 48, 0)[None, None, :].repeat(2, 0).repeat(2, 1).astype(np.int32)
    for i, share in enumerate(asym_l_share):
        n_l[i, -1, ~sym] = int(round(95 * share))
    mean = np.array([[95.0] * 6, [5, 20, 60, 92, 95, 95], [94.0] * 6])
    sweep = np.broadcast_to(mean, (2, 2, 3, 6))
    return contracts.RUN_FINDINGS.build(
        n_success=n_success, n_l_gripper=n_l, symmetric=sym, mean_fitness=sweep, fitness_ci_low=sweep - 2,
        fitness_ci_high=sweep + 2, condition=["asymmetric", "symmetric", "symmetric+1"],
        noise_scale=[0.0, 0.01, 0.03, 0.1, 0.3, 1.0], ra_n_success=np.full((2, 2), 60), ra_n_with_phase=np.full((2, 2), 60),
        run=[1, 2], generation=[4_999, 9_999], sizes={"gene": 1},
        attrs={"trials_per_duplet": n, "noise_trials": n})


def test_scorecard_reads_every_run_s_best_controller(tmp_path, scorecard_data):
    data = scorecard_data(tmp_path)
    rows = {r.claim: r for r in compare.scorecard(data)}
    assert all(r.across_runs == "" for r in rows.values()), "no run_findings.nc: no across-runs column"
    _write(_run_findings(asym_l_share=(1.0, 0.5)), data / "run_findings.nc")
    rows = {r.claim: r for r in compare.scorecard(data)}
    role = rows["median role ratio, asymmetric starts (Fig. 4b)"].across_runs
    assert role.startswith("1 of 2 ["), role  # run 1 sets roles by the start, run 2 flips a coin
    assert rows["median success rate, symmetric starts (Fig. 4a)"].across_runs.startswith("2 of 2")
    assert rows[compare.RA_CLAIM].across_runs.startswith("2 of 2")
    assert rows["runs reaching F = 100"].across_runs == ""  # a count over runs, not a controller's finding
    _write(_run_findings(asym_l_share=(1.0, 1.0)), data / "run_findings.nc")
    role = {r.claim: r for r in compare.scorecard(data)}["median role ratio, asymmetric starts (Fig. 4b)"]
    assert role.across_runs.startswith("2 of 2")


def test_across_runs_counts_judged_runs_only():
    v = [compare.Verdict(REPRODUCED), compare.Verdict(NOT_REPRODUCED), compare.Verdict(NOT_COMPARABLE, "few")]
    assert compare.across_runs_text(v).startswith("1 of 2 [") and "(1 not comparable)" in compare.across_runs_text(v)
    assert compare.across_runs_text(v[2:]) == "none judged (1 not comparable)"
