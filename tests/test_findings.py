"""Findings per evolutionary outcome (run_findings.nc): each (run, generation) is read as the post-evaluation reads
the chosen controller."""
from __future__ import annotations

import numpy as np
import pytest

from sbotlab.analysis import records
from sbotlab.data import contracts, io
from sbotlab.engine.ctrnn import GENOTYPE_LENGTH
from sbotlab.stages import findings

THETA_N, TRIALS, SEED = 4, 6, 11


@pytest.fixture(scope="module")
def stand_in():
    """An evolution of 2 runs x 4 generations whose best genotypes are random; row 80 of this draw grips in 2 of
    the 60 trials (found by search), the others never."""
    rng = np.random.default_rng(7)
    pool = rng.uniform(-3, 3, (256, GENOTYPE_LENGTH))
    best = pool[[0, 80, 2, 3, 4, 5, 6, 80]].reshape(2, 4, GENOTYPE_LENGTH).astype(np.float32)
    evo = contracts.EVOLUTION.build(best_genotype=best, run=[1, 2], best_fitness=rng.uniform(0, 100, (2, 4)))
    ds = findings.run_findings(evo, stride=2, trials_per_duplet=TRIALS, noise_levels=[0.0, 1.0], noise_trials=4,
                               ra_trials=4, seed=SEED, theta_n=THETA_N, max_collisions=1)
    return evo, ds


def test_each_controller_is_read_as_the_post_evaluation_reads_one(stand_in, tmp_path):
    evo, ds = stand_in
    assert ds.generation.values.tolist() == [1, 3]  # every 2nd generation, the last one included
    contracts.RUN_FINDINGS.load(io.write_dataset(ds, tmp_path / "run_findings.nc", config={"scale": "constructed"},
                                                 contract=contracts.RUN_FINDINGS))
    gripped = 0
    for i, run in enumerate(ds.run.values):
        for j, gen in enumerate(ds.generation.values):
            genotype = evo.best_genotype.sel(run=run).isel(generation=gen).values.astype(np.float64)
            pe = records.posteval_dataset(genotype, THETA_N, TRIALS, SEED)
            assert np.array_equal(ds.n_success.values[i, j], pe.success.values.sum(axis=1)), (run, gen)
            assert np.array_equal(ds.n_l_gripper.values[i, j], (pe.gripper.values == 0).sum(axis=1)), (run, gen)
            gripped += int(pe.success.values.sum())
    assert gripped > 0, "the stand-in must grip somewhere, or the comparison says nothing"


def test_per_controller_summaries(stand_in):
    _, ds = stand_in
    pc = records.per_controller(ds)
    sym = ds.symmetric.values
    k = ds.n_success.values
    assert np.allclose(pc.success_sym.values, k[..., sym].sum(-1) / (TRIALS * sym.sum()))
    n_l = ds.n_l_gripper.values
    with np.errstate(invalid="ignore", divide="ignore"):
        rr = np.where(k > 0, np.maximum(n_l, k - n_l) / np.maximum(k, 1), np.nan)
    assert np.array_equal(pc.role_ratio.values, rr, equal_nan=True)
    assert np.all((pc.ra_share.values >= 0) | np.isnan(pc.ra_share.values))


def test_does_both_needs_both_findings():
    assert records.does_both(0.95, 0.99) and not records.does_both(0.95, 0.6) and not records.does_both(0.5, 1.0)
    assert records.does_both(records.DOES_BOTH, records.DOES_BOTH)


def test_a_non_finite_best_genotype_is_refused():
    evo = contracts.EVOLUTION.build(best_genotype=np.zeros((1, 2, GENOTYPE_LENGTH), np.float32), run=[1])
    evo["best_genotype"].values[0, 1, 5] = np.nan  # past the contract, which refuses it on loading
    with pytest.raises(ValueError, match="non-finite"):
        findings.run_findings(evo, 1, 1, [0.0, 1.0], 2, 2, 1, 4, 1)


@pytest.mark.slow
def test_the_chapter_answers_from_the_datasets(e2e_root):
    """The test scale runs both stages in the DAG; the chapter's answer is computed from run_findings.nc."""
    data = e2e_root / "data" / "test"
    rf = contracts.load_run_findings(data / "run_findings.nc")
    rm = contracts.load_role_map(data / "role_map.nc")
    evo = contracts.load_evolution(data / "evolution.nc")
    assert list(rm.controller.values) == ["chosen", *(f"run {int(r)}" for r in evo.run.values)]
    pc = records.per_controller(rf)
    both = records.does_both(pc.success_sym.values, pc.role_ratio_asym.values)
    page = (e2e_root / "book" / "_build" / "test" / "html" / "roles.html").read_text()
    assert f"Of the {both.size} controllers read here, {int(both.sum())} do both" in page
    scorecard = (e2e_root / "book" / "_build" / "test" / "html" / "scorecard.html").read_text()
    assert "across runs" in scorecard


@pytest.mark.parametrize("generations, stride", [(10_000, 500), (10_000, 1_000), (6, 3), (6, 4), (7, 7), (5, 10)])
def test_the_estimate_counts_the_controllers_the_stage_reads(generations, stride):
    from sbotlab.tools import estimate

    cfg = {"evolution": {"runs": 1, "generations": generations}, "posteval": {"theta_n": 8},
           "run_findings": {"stride": stride, "trials_per_duplet": 1, "noise_levels": [], "noise_trials": 0,
                            "ra_trials": 0}}
    for section in ("selection", "noise", "phases"):
        cfg[section] = {}
    per_controller = 36
    read = len(findings.controller_generations(generations, stride))
    assert estimate.job_trials("run_findings", cfg, 1, 1.0) == read * per_controller
