"""The wall-time estimator: its work model, and its projection at the test scale against Snakemake's benchmark files."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest

from sbotlab import config as cfg
from sbotlab import estimate

REPO = Path(__file__).resolve().parents[1]


def _config(scale):
    return cfg.resolve({"scale": scale}, scales_dir=REPO / "config" / "scales")


def test_work_model_counts_the_trials_each_job_runs():
    paper = _config("paper")
    assert estimate.job_trials("evolve", paper, 4, 1.0) == 10_000 * 100 * 40
    assert estimate.pool_size(paper, 4) == 20_000  # the paper's pool
    assert estimate.job_trials("select_chunk", paper, 4, 1.0) == 20_000 / 20 * 36_000
    # Racing's fraction applies to raced selection only.
    assert estimate.job_trials("select_chunk", paper, 4, 0.25) == 20_000 / 20 * 36_000 * 0.25
    exhaustive = cfg.merge(paper, {"selection": {"method": "exhaustive"}})
    assert estimate.job_trials("select_chunk", exhaustive, 4, 0.25) == 20_000 / 20 * 36_000
    assert estimate.job_trials("posteval", paper, 4, 1.0) == 36_000
    assert estimate.job_trials("figure", paper, 4, 1.0) == 0
    # N robots cost (N / 2)^2 two-robot trials each: N = 2, 3, 4, 6
    assert estimate.job_trials("scalability", paper, 4, 1.0) == 1000 * (1 + 2.25 + 4 + 9)


def test_projection_adds_jobs_and_spreads_them_over_the_cores():
    unit = {"s_per_trial_step": 1e-7, "mean_trial_steps": 200.0, "engine_job_s": 5.0, "data_job_s": 3.0,
            "figure_job_s": 4.0, "notebook_s": 5.0}
    jobs = {"all": 1, "evolve": 4, "evolution_combined": 1, "figure": 1, "book_notebook": 3,
            "variant_evolve": 2}
    quick = _config("quick")
    p = estimate.project(quick, jobs, unit, 2, 1, 1.0)
    evolve = 5.0 + quick["evolution"]["generations"] * 100 * 40 * 200 * 1e-7
    assert p["rules"]["evolve"]["seconds_per_job"] == pytest.approx(evolve)
    assert p["rules"]["evolve"]["wall_s"] == pytest.approx(2 * evolve)
    # A variant's rule costs what the rule it reuses costs.
    assert p["rules"]["variant_evolve"]["seconds_per_job"] == pytest.approx(evolve)
    assert p["rules"]["evolution_combined"]["kind"] == "data_job"
    assert p["rules"]["figure"]["seconds_per_job"] == 4.0
    assert p["rules"]["book_notebook"]["wall_s"] == pytest.approx(7.5)
    assert p["wall_s"] == pytest.approx(2 * evolve + 3.0 + 4.0 + 7.5 + evolve)
    assert p["job_seconds"] == pytest.approx(6 * evolve + 3.0 + 4.0 + 15.0)


def test_batched_runs_are_one_job_of_all_runs_trials():
    paper = _config("paper")
    assert estimate.job_trials("evolve_runs", paper, 4, 1.0) == 20 * estimate.job_trials("evolve", paper, 4, 1.0)


def _benchmark_seconds(root: Path, column: str = "s") -> float:
    """The sum over the test scale's benchmark files of one column: wall seconds (s) or CPU seconds (cpu_time)."""
    total = 0.0
    for path in (root / "benchmarks" / "test").rglob("*.tsv"):
        with open(path) as fh:
            rows = list(csv.DictReader(fh, delimiter="\t"))
        total += float(rows[-1][column])
    return total


@pytest.fixture(scope="module")
def test_scale_estimate(e2e_root):
    return estimate.estimate("test", cores=2, root=e2e_root)


@pytest.mark.slow
@pytest.mark.xdist_group("estimate")  # one worker samples the estimate once for both
def test_projected_cpu_time_at_the_test_scale_is_within_30_percent_of_the_measured_jobs(e2e_root, test_scale_estimate):
    """The per-job costs, in CPU time: what a job costs whatever else the machine runs."""
    measured = _benchmark_seconds(e2e_root, "cpu_time")
    assert measured > 0
    r = test_scale_estimate
    assert r["rules"]["evolve"]["jobs"] == 2 and "book" in r["rules"] and "workflow_config" not in r["rules"]
    assert abs(r["job_cpu_seconds"] - measured) <= 0.3 * measured, (r["job_cpu_seconds"], measured)


@pytest.mark.slow
@pytest.mark.xfail(reason="wall time on a shared machine follows the load, which differs between the workflow's run "
                          "and the estimator's samples: measured with other work on both cores, 1,011 s of job wall "
                          "time in benchmarks/test (250 s of CPU) against a projection of 4,471 s made under a "
                          "heavier load (234 s of CPU, 6 % below). Jobs are single-threaded, so on an idle machine the two "
                          "should be close; no idle machine was available to show it",
                   strict=False)
@pytest.mark.xdist_group("estimate")  # one worker samples the estimate once for both
def test_projection_at_the_test_scale_is_within_30_percent_of_the_measured_jobs(e2e_root, test_scale_estimate):
    measured = _benchmark_seconds(e2e_root)
    assert measured > 0
    r = test_scale_estimate
    assert abs(r["job_seconds"] - measured) <= 0.3 * measured, (r["job_seconds"], measured)


def test_chunk_runtime_estimate_grows_with_the_pool():
    cfg = {"evolution": {"runs": 20, "generations": 10_000},
           "selection": {"first_generation": 5000, "stride": 1, "theta_n": 8, "trials_per_duplet": 1000, "chunks": 20}}
    big = estimate.chunk_runtime_minutes(cfg)
    cfg["selection"]["stride"] = 100
    assert big > estimate.chunk_runtime_minutes(cfg) >= 10
    # 20 runs x 50 pooled generations over 20 chunks: 50 members x 36 000 trials x 3e-4 s, doubled, plus 5 min
    assert estimate.chunk_runtime_minutes(cfg) == 18 + 5
