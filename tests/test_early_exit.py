"""Early-exit batches: finished trials leave the batch, and every trial's result stays bitwise the same."""
import numpy as np
import pytest

from sbotlab.engine import ctrnn, evaluate, orientations


def _genotypes(n, seed=3):
    return np.random.default_rng(seed).uniform(-10, 10, (n, ctrnn.GENOTYPE_LENGTH)).astype(np.float32)


@pytest.mark.parametrize("max_collisions", [2, 20])
def test_early_exit_equals_full_batch_per_trial(max_collisions):
    # 110 x 40 = 4,400 rows: more than one working batch, so rows are refilled as trials end;
    # few allowed collisions make trials end at many different steps.
    g = _genotypes(110)
    trials = evaluate.make_trials(11, orientations.duplets(4), 4)
    over = {"max_collisions": max_collisions}
    full_count, early_count = evaluate.ExecutedSteps(), evaluate.ExecutedSteps()
    full = evaluate.run_trials(g, trials, world_overrides=over, early_exit=False, executed=full_count)
    early = evaluate.run_trials(g, trials, world_overrides=over, executed=early_count)
    for name in evaluate.RESULT_FIELDS:
        assert early[name].dtype == full[name].dtype, name
        np.testing.assert_array_equal(early[name], full[name], err_msg=name)
    needed = int(full["end_step"].sum())
    assert len(np.unique(full["end_step"])) > 20  # the lengths really differ
    assert needed <= early_count.trial_steps < full_count.trial_steps


def test_early_exit_any_segment_length_and_small_batches():
    g = _genotypes(2, seed=5)
    trials = evaluate.make_trials(4, orientations.duplets(8), 1)
    over = {"max_collisions": 1}
    ref = evaluate.run_trials(g, trials, world_overrides=over, early_exit=False)
    for seg in (1, 7, 250, 1000):
        res = evaluate.run_trials(g, trials, world_overrides=over, segment_steps=seg)
        for name in evaluate.RESULT_FIELDS:
            np.testing.assert_array_equal(res[name], ref[name], err_msg=f"{name} segment {seg}")
    with pytest.raises(ValueError, match="segment_steps"):
        evaluate.run_trials(g, trials, segment_steps=0)


def test_bench_compares_both_engines_and_profiles_the_parts():
    from sbotlab.tools import bench

    r = bench.run(genotypes=2, trials=3, repeats=1, mode="compare")
    assert r["mode"] == "compare" and r["full_batch"]["trial_steps"] == r["trial_steps"]
    assert r["executed_trial_steps"] >= r["trial_steps"] and r["full_batch"]["executed_per_needed"] >= 1.0
    assert "speed-up" in bench.format_table(r)
    p = bench.profile_parts(rows=64, steps=5, repeats=1)
    parts = p["part_ns_per_trial_step"]
    assert p["whole_ns_per_trial_step"] > 0 and len(parts) == 5
    assert sum(parts.values()) == pytest.approx(p["whole_ns_per_trial_step"])
    assert p["hlo_instructions"] > 100 and p["entry_kernels"] > 0
