"""Batched runs (evolution.batch_runs): R runs evolved as one program equal each run evolved alone, bitwise."""
from pathlib import Path

import numpy as np
import pytest

from sbotlab.data import io
from sbotlab.engine import evaluate
from sbotlab.evolution import evolve
from sbotlab.settings import config as cfg

from settings import run_config
from test_evolve import CLI_SMALL, SMALL, _cli, _kill_when

REPO = Path(__file__).resolve().parents[1]


def _quiet(line):
    pass


def _test_scale_settings(generations=None):
    """The test scale's run count and evolution settings (as ``run_config`` changes)."""
    evo = cfg.resolve({"scale": "test"}, scales_dir=REPO / "config" / "scales")["evolution"]
    settings = {} if generations is None else {"generations": generations}
    return evo["runs"], {"generations": evo["generations"], **settings}


def _assert_same_files(a, b, ignore_attrs=()):
    for pa, pb in zip(a, b):
        assert io.dataset_digest(pa, ignore_attrs) == io.dataset_digest(pb, ignore_attrs), (pa, pb)


def test_trial_sets_in_one_batch_equal_each_set_alone():
    """Rows of several populations x trial sets, sharing the working batch, are bitwise their own batch's rows."""
    rng = np.random.default_rng(0)
    from sbotlab.engine import orientations

    sets = [(rng.uniform(-10, 10, (g, 263)).astype(np.float32),
             evaluate.make_trials(seed, orientations.duplets(4), 4, stream=(0,)))
            for seed, g in ((1, 100), (2, 100), (3, 7))]
    together = evaluate.run_trial_sets(sets)
    for (g, t), raw in zip(sets, together):
        alone = evaluate.run_trials(g, t)
        for name in evaluate.RESULT_FIELDS:
            np.testing.assert_array_equal(raw[name], alone[name], err_msg=name)


@pytest.mark.slow  # the test scale's whole evolution, twice
def test_batched_runs_equal_separate_runs_at_the_test_scale(tmp_path):
    """The test scale's runs (population 100 x 40 trials: a generation of two runs fills two working batches)."""
    runs, settings = _test_scale_settings()
    cfgs = [run_config(s, **settings) for s in range(1, runs + 1)]
    alone = [evolve.evolve(c, tmp_path / f"alone{c.seed}.nc", log=_quiet, progress=False) for c in cfgs]
    lines = []
    batched = evolve.evolve_runs(cfgs, [tmp_path / f"batch{c.seed}.nc" for c in cfgs], log=lines.append,
                                 progress=False)
    _assert_same_files(alone, batched)
    _assert_same_files([p.with_name(p.name + ".checkpoint.nc") for p in alone],
                       [p.with_name(p.name + ".checkpoint.nc") for p in batched])
    gens = [ln for ln in lines if " generation " in ln]
    assert len(gens) == runs * settings["generations"] and gens[0].startswith("seed 1 generation 1/")


def test_a_batch_resumes_runs_that_stand_at_different_generations(tmp_path):
    """Run 1 already further than run 2 (its checkpoint from a longer job): the batch finishes both, bitwise."""
    cfgs = [run_config(s, generations=6, **SMALL) for s in (5, 6, 7)]
    alone = [evolve.evolve(c, tmp_path / f"alone{c.seed}.nc", log=_quiet, progress=False) for c in cfgs]
    outs = [tmp_path / f"batch{c.seed}.nc" for c in cfgs]
    evolve.evolve(run_config(5, generations=4, **SMALL), outs[0], log=_quiet, progress=False)
    evolve.evolve(run_config(7, generations=6, **SMALL), outs[2], log=_quiet, progress=False)
    lines = []
    evolve.evolve_runs(cfgs, outs, log=lines.append, progress=False)
    assert "resuming seed 5" in "\n".join(lines) and "at generation 4" in "\n".join(lines)
    assert not any(ln.startswith("seed 7 generation") for ln in lines)  # finished: it only rewrites its output
    _assert_same_files(alone, outs)


@pytest.mark.slow  # a pipeline command in its own process
@pytest.mark.parametrize("when", ["after_checkpoint", "during_checkpoint_write"])
def test_batched_job_killed_and_resumed_equals_separate_runs(tmp_path, when):
    seeds = (3, 4)
    alone = [evolve.evolve(run_config(s, generations=8, **SMALL), tmp_path / f"alone{s}.nc",
                           log=_quiet, progress=False) for s in seeds]
    outs = [tmp_path / f"run{s}.nc" for s in seeds]
    ckpts = [tmp_path / f"ckpt{s}.nc" for s in seeds]
    args = ["evolve", "--seed", *map(str, seeds), "--generations=8", "--out", *map(str, outs),
            "--checkpoint", *map(str, ckpts), "--no-progress", *CLI_SMALL]
    if when == "during_checkpoint_write":
        # Checkpoints are written run by run; the job dies while run 4's second one is being
        # written, so run 3 stands at generation 4 and run 4 at generation 2.
        first = _kill_when(_cli(*args, env={"SBOTLAB_TEST_CHECKPOINT_DELAY": "1"}), "checkpoint-writing", occurrence=4)
        assert [io.open_dataset(c).attrs["next_generation"] for c in ckpts] == [4, 2]
    else:
        first = _kill_when(_cli(*args), "seed 4 generation 5/8")
        assert [io.open_dataset(c).attrs["next_generation"] for c in ckpts] == [4, 4]
    assert "wrote" not in first and not any(o.exists() for o in outs)
    resumed = _cli(*args)
    log = resumed.communicate(timeout=300)[0]
    assert resumed.returncode == 0, log
    assert "resuming seed 3" in log and "resuming seed 4" in log
    # The job, run by hand, embeds the scale's config it read (the runs above embed none); the run's own
    # settings (attribute evolution_config) and every variable are compared.
    _assert_same_files(alone, outs, ignore_attrs=("config",))
    _assert_same_files([p.with_name(p.name + ".checkpoint.nc") for p in alone], ckpts, ignore_attrs=("config",))
    assert not list(tmp_path.glob(".*.tmp")), "the resumed job clears the killed attempt's temporaries"


@pytest.mark.parametrize(  # in the test's process: the command ``python -m sbotlab evolve`` runs
    "args, message",
    [
        (["--seed", "1", "2", "--out", "a.nc"], "2 seed(s) need as many --out files"),
        (["--seed", "1", "1", "--out", "a.nc", "b.nc"], "runs share a seed: 1"),
        (["--seed", "1", "2", "--out", "a.nc", "a.nc"], "share a file"),
        (["--seed", "1", "2", "--out", "a.nc", "b.nc", "--checkpoint", "c.nc"], "and --checkpoint files"),
    ],
)
def test_cli_refuses_a_batch_that_does_not_fit_together(tmp_path, capsys, monkeypatch, args, message):
    from sbotlab import cli

    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        cli.main(["evolve", "--generations=1", *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.glob("*.nc"))


def test_batch_runs_keeps_the_checkpoint_tag():
    evo = cfg.resolve({"scale": "test"}, scales_dir=REPO / "config" / "scales")["evolution"]
    assert evo["batch_runs"] is False  # the scale files hold the default
    assert cfg.checkpoint_tag({**evo, "batch_runs": True}) == cfg.checkpoint_tag(evo)
    assert cfg.checkpoint_tag({**evo, "mutation_rate": 0.5}) != cfg.checkpoint_tag(evo)


def _jobs(extra=()):
    from sbotlab.tools.estimate import snakemake_jobs

    return snakemake_jobs("test", REPO, extra=extra)


@pytest.mark.slow  # a pipeline command in its own process
def test_dag_has_one_evolution_job_when_runs_are_batched():
    """One job for the main runs and one per variant; the default keeps one job per run."""
    test = cfg.resolve({"scale": "test"}, scales_dir=REPO / "config" / "scales")
    variants = sorted(test["variants"])
    default = _jobs()
    assert default["evolve"] == test["evolution"]["runs"] and "evolve_runs" not in default
    assert default["variant_evolve"] == sum(v.get("evolution", {}).get("runs", test["evolution"]["runs"])
                                            for v in test["variants"].values())
    batched = _jobs(("evolution={batch_runs: true}",))
    assert batched["evolve_runs"] == 1 and "evolve" not in batched and "variant_evolve" not in batched
    assert all(batched[f"variant_evolve_runs_{name}"] == 1 for name in variants)
    same = {k: v for k, v in default.items() if "evolve" not in k}
    assert {k: v for k, v in batched.items() if "evolve" not in k} == same
