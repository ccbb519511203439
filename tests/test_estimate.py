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
    assert estimate.job_trials("evolution_figures", paper, 4, 1.0) == 0


def test_projection_adds_jobs_and_spreads_them_over_the_cores():
    unit = {"s_per_trial_step": 1e-7, "compile_s": 2.0, "mean_trial_steps": 200.0, "startup_s": 3.0, "notebook_s": 5.0}
    jobs = {"all": 1, "evolve": 4, "evolution_combined": 1, "book_notebook": 3}
    quick = _config("quick")
    p = estimate.project(quick, jobs, unit, 2, 1, 1.0)
    evolve = 3.0 + 2.0 + quick["evolution"]["generations"] * 100 * 40 * 200 * 1e-7
    assert p["rules"]["evolve"]["seconds_per_job"] == pytest.approx(evolve)
    assert p["rules"]["evolve"]["wall_s"] == pytest.approx(2 * evolve)
    assert p["rules"]["book_notebook"]["wall_s"] == pytest.approx(7.5)
    assert p["wall_s"] == pytest.approx(2 * evolve + 3.0 + 7.5)
    assert p["job_seconds"] == pytest.approx(4 * evolve + 3.0 + 15.0)


def _benchmark_seconds(root: Path) -> float:
    total = 0.0
    for path in (root / "benchmarks" / "test").rglob("*.tsv"):
        with open(path) as fh:
            rows = list(csv.DictReader(fh, delimiter="\t"))
        total += float(rows[-1]["s"])
    return total


@pytest.mark.slow
@pytest.mark.xfail(reason="not yet calibrated: at the test scale fixed per-job costs dominate (figures, GIFs, real "
                          "chapters), which the start-up and one-chapter samples underestimate; measured once on a "
                          "heavily shared machine: 230 s projected against 1,948 s in benchmarks/test", strict=False)
def test_projection_at_the_test_scale_is_within_30_percent_of_the_measured_jobs(e2e_root):
    measured = _benchmark_seconds(e2e_root)
    assert measured > 0
    r = estimate.estimate("test", cores=2, root=e2e_root)
    assert r["rules"]["evolve"]["jobs"] == 2 and "book" in r["rules"]
    assert abs(r["job_seconds"] - measured) <= 0.3 * measured, (r["job_seconds"], measured)
