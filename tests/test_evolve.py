"""Evolution runs: dataset content, resume after SIGKILL (bitwise), CLI errors."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sbotlab.data import contracts, io
from sbotlab.evolution import evolve
from settings import run_config

SMALL = dict(population=10, n_parents=2, copies=5, theta_n=2, trials_per_duplet=1, checkpoint_every=2)
CLI_SMALL = [f"--{k.replace('_', '-')}={v}" for k, v in SMALL.items()]
REPO = Path(__file__).resolve().parents[1]


def _cli(*args, env=None, **kw):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.Popen([sys.executable, "-m", "sbotlab", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=e, **kw)


def _vars_equal(a: Path, b: Path):
    da, db = io.open_dataset(a), io.open_dataset(b)
    assert set(da.data_vars) == set(db.data_vars)
    for name in da.data_vars:
        np.testing.assert_array_equal(da[name].values, db[name].values, err_msg=name)


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run.nc"
    evolve.evolve(run_config(3, generations=8, **SMALL), out, log=lambda s: None)
    return out


def test_run_dataset_contents(reference_run):
    ds = io.open_dataset(reference_run)
    assert ds.sizes == {"generation": 8, "gene": 263, "individual": 10}
    for name in ("best_fitness", "mean_fitness", "min_fitness"):
        assert ds[name].dims == ("generation",)
        assert "long_name" in ds[name].attrs
    assert np.all(ds.min_fitness <= ds.mean_fitness) and np.all(ds.mean_fitness <= ds.best_fitness)
    assert ds.best_genotype.dims == ("generation", "gene")
    assert ds.final_population.dims == ("individual", "gene")
    # the stored best genotype of the last generation is in the final population with the best fitness
    i = int(np.argmax(ds.final_fitness.values))
    np.testing.assert_array_equal(ds.final_population.values[i], ds.best_genotype.values[-1])
    assert ds.final_fitness.max() == ds.best_fitness.values[-1]
    for key in ("sbotlab_version", "git_commit", "config", "seed", "created"):
        assert key in ds.attrs
    assert ds.attrs["seed"] == 3
    # the checkpoint outlives the run: it holds the last generation, to rewrite or extend the run from
    ckpt = io.open_dataset(reference_run.parent / (reference_run.name + ".checkpoint.nc"))
    assert ckpt.attrs["next_generation"] == 8
    np.testing.assert_array_equal(ckpt.final_population.values, ds.final_population.values)
    np.testing.assert_array_equal(ckpt.final_fitness.values, ds.final_fitness.values)


def test_best_genotype_fitness_reproduces(reference_run):
    """Re-evaluating a stored best genotype on its generation's trials gives the stored fitness."""
    from sbotlab.engine.evaluate import mean_fitness

    ds = io.open_dataset(reference_run)
    cfg = run_config(3, generations=8, **SMALL)
    g = 5
    f = mean_fitness(ds.best_genotype.values[g], evolve.generation_trials(cfg, g))
    assert f[0] == ds.best_fitness.values[g]


def test_trial_steps_are_the_generations_simulated_steps(reference_run):
    """Each generation records the summed lengths of the trials it ran: its population re-run gives them again."""
    from sbotlab.engine.evaluate import run_trials

    ds = io.open_dataset(reference_run)
    cfg = run_config(3, generations=8, **SMALL)
    last = ds.sizes["generation"] - 1
    raw = run_trials(ds.final_population.values, evolve.generation_trials(cfg, last))
    assert ds.trial_steps.dtype == np.int64
    assert int(ds.trial_steps.values[last]) == int(raw["end_step"].sum())
    rows = SMALL["population"] * len(evolve.generation_trials(cfg, 0))
    assert np.all(ds.trial_steps.values >= rows) and np.all(ds.trial_steps.values <= rows * 250)
    assert len(set(ds.trial_steps.values.tolist())) > 1  # lengths follow the trials, not a constant


def test_checkpoint_without_trial_steps_resumes_with_unknowns(reference_run, tmp_path):
    """A checkpoint written before the record existed still resumes; its generations' trial-steps read -1."""
    ckpt = tmp_path / "old.nc"
    saved = io.open_dataset(reference_run.parent / (reference_run.name + ".checkpoint.nc")).load()
    io.write_dataset(saved.drop_vars("trial_steps"), ckpt, config={}, seed=3)
    cfg = run_config(3, generations=10, **SMALL)
    out = evolve.evolve(cfg, tmp_path / "run.nc", checkpoint=ckpt, log=lambda s: None)
    steps = io.open_dataset(out).trial_steps.values
    assert steps.tolist()[:8] == [-1] * 8 and np.all(steps[8:] > 0)


def test_same_seed_same_dataset(reference_run, tmp_path):
    out = tmp_path / "again.nc"
    evolve.evolve(run_config(3, generations=8, **SMALL), out, log=lambda s: None)
    _vars_equal(reference_run, out)


def _kill_when(proc, marker, timeout=120, occurrence=1):
    """SIGKILL ``proc`` as soon as its output shows ``marker`` for the given time."""
    deadline = time.time() + timeout
    seen = []
    for line in proc.stdout:
        seen.append(line)
        if marker in line:
            occurrence -= 1
        if marker in line and occurrence == 0:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            return "".join(seen)
        if time.time() > deadline:
            break
    proc.kill()
    raise AssertionError(f"never saw {marker!r}:\n{''.join(seen)}")


@pytest.mark.slow  # a pipeline command in its own process
@pytest.mark.parametrize("when", ["after_checkpoint", "during_checkpoint_write"])
def test_resume_after_sigkill_is_bitwise_identical(reference_run, tmp_path, when):
    out = tmp_path / "run.nc"
    ckpt = tmp_path / "ckpt.nc"
    args = ["evolve", "--seed=3", "--generations=8", f"--out={out}", f"--checkpoint={ckpt}", "--no-progress", *CLI_SMALL]
    if when == "during_checkpoint_write":
        # Each checkpoint is held before its rename; the job is killed while the
        # second one (after generation 4) is being written.
        proc = _cli(*args, env={"SBOTLAB_TEST_CHECKPOINT_DELAY": "1"})
        first = _kill_when(proc, "checkpoint-writing", occurrence=2)
        # the previous checkpoint is intact under the final name; the new one only as a temporary file
        assert io.open_dataset(ckpt).attrs["next_generation"] == 2
        assert list(tmp_path.glob(".ckpt.nc.*.tmp")), "the half-written checkpoint should be a temporary file"
    else:
        proc = _cli(*args)
        first = _kill_when(proc, "generation 5/8")
        assert ckpt.exists()
        assert io.open_dataset(ckpt).attrs["next_generation"] == 4
    assert not out.exists()
    assert "wrote" not in first
    resumed = _cli(*args)
    log = resumed.communicate(timeout=300)[0]
    assert resumed.returncode == 0, log
    if when == "after_checkpoint":
        assert "resuming seed 3" in log and "at generation 4" in log
    _vars_equal(reference_run, out)
    assert io.open_dataset(ckpt).attrs["next_generation"] == 8
    assert not list(tmp_path.glob(".*.tmp")), "the resumed run clears the killed attempt's temporaries"


# ------------------------------------------------------------------ N robots


@pytest.fixture(scope="module")
def three_robot_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("three") / "run.nc"
    evolve.evolve(evolve.RunConfig(3, run_config(3, generations=6, **SMALL).evolution, n_robots=3), out,
                  log=lambda s: None)
    return out


def test_a_three_robot_run_records_its_robots_and_the_n_robot_fitness(three_robot_run, reference_run):
    ds = io.open_dataset(three_robot_run)
    assert ds.sizes == {"generation": 6, "gene": 263, "individual": 10}
    assert json.loads(ds.attrs["evolution_config"])["n_robots"] == 3
    assert "n_robots" not in json.loads(io.open_dataset(reference_run).attrs["evolution_config"])
    # the best genotype of the last generation scores its recorded fitness on that generation's N-robot trials
    from sbotlab.engine import swarm

    F, _ = swarm.mean_fitness(ds.best_genotype.values[-1:], 3, 3, stream=(5,), theta_n=SMALL["theta_n"])
    assert F[0] == ds.best_fitness.values[-1]
    steps = ds.trial_steps.values
    assert np.all(steps >= 10 * 40) and np.all(steps <= 10 * 40 * 500)
    assert not np.array_equal(ds.best_fitness.values, io.open_dataset(reference_run).best_fitness.values[:6])


@pytest.mark.slow  # a pipeline command in its own process
def test_a_three_robot_run_resumes_bitwise_after_sigkill(three_robot_run, tmp_path):
    out, ckpt = tmp_path / "run.nc", tmp_path / "ckpt.nc"
    args = ["evolve", "--seed=3", "--generations=6", "--n-robots=3", f"--out={out}", f"--checkpoint={ckpt}",
            "--no-progress", *CLI_SMALL]
    _kill_when(_cli(*args), "generation 5/6")
    assert io.open_dataset(ckpt).attrs["next_generation"] == 4 and not out.exists()
    resumed = _cli(*args)
    log = resumed.communicate(timeout=300)[0]
    assert resumed.returncode == 0, log
    assert "resuming seed 3" in log and "at generation 4" in log
    _vars_equal(three_robot_run, out)
    # a two-robot run refuses the three-robot checkpoint
    two = _cli("evolve", "--seed=3", "--generations=6", f"--out={tmp_path / 'two.nc'}", f"--checkpoint={ckpt}",
               "--no-progress", *CLI_SMALL)
    log = two.communicate(timeout=300)[0]
    assert two.returncode != 0 and "n_robots" in log, log


def test_n_robots_below_two_is_refused():
    with pytest.raises(ValueError, match="n_robots"):
        evolve.RunConfig(3, run_config(3, **SMALL).evolution, n_robots=1)


def test_checkpoint_of_other_config_is_refused(tmp_path):
    out = tmp_path / "run.nc"
    ckpt = tmp_path / "ckpt.nc"
    cfg = run_config(3, generations=8, **SMALL)
    state, history = evolve.ga.init(cfg.ga_params(), 3), evolve.History()
    io.write_dataset(evolve._checkpoint_dataset(cfg, state, history), ckpt, seed=cfg.seed,
                     contract=contracts.CHECKPOINT)
    other = run_config(3, generations=8, **{**SMALL, "mutation_sigma": 2.0})
    with pytest.raises(ValueError, match="mutation_sigma"):
        evolve.evolve(other, out, ckpt, log=lambda s: None)


# The refusals run in the test's process (the command is the same function ``python -m sbotlab`` calls; the
# unwritable-output test below runs the process): a process of its own spent about 2.5 CPU-s importing JAX.
@pytest.mark.parametrize(
    "args, message",
    [
        (["--generations=-3"], "evolution.generations = -3: must be an integer >= 1"),
        (["--generations=0"], "evolution.generations = 0: must be an integer >= 1"),
        (["--theta-n=1000"], "evolution.theta_n = 1000: must be an integer >= 1 and <= 360"),
        (["--mutation-sigma=inf"], "evolution.mutation_sigma must be a finite number"),
        (["--mutation-rate=2"], "mutation_rate"),
        (["--population=99"], "population"),
        (["--noise-scale=-1"], "noise_scale"),
    ],
)
def test_cli_bad_values_exit_2(tmp_path, capsys, args, message):
    from sbotlab import cli

    with pytest.raises(SystemExit) as exc:
        cli.main(["evolve", "--seed=1", f"--out={tmp_path / 'x.nc'}", *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


@pytest.mark.slow  # a pipeline command in its own process
def test_cli_unwritable_output_exits_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    proc = _cli("evolve", "--seed=1", "--generations=2", f"--out={blocker / 'sub' / 'run.nc'}")
    out = proc.communicate(timeout=120)[0]
    assert proc.returncode == 2, out
    assert "cannot create output folder" in out and str(blocker) in out
    if os.geteuid() != 0:  # root can write anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        proc = _cli("evolve", "--seed=1", "--generations=2", f"--out={ro / 'run.nc'}")
        assert proc.communicate(timeout=120)[0] and proc.returncode == 2


def test_combine_flags_runs_reaching_F100(tmp_path):
    paths = []
    for seed, best in [(1, [5.0, 100.0, 99.0]), (2, [1.0, 2.0, 3.0])]:
        h = evolve.History.from_arrays(best, np.zeros(3), np.zeros(3), np.zeros((3, 263), np.float32))
        cfg = run_config(seed, generations=3, **SMALL)
        ds = evolve.run_dataset(cfg, h, np.zeros((10, 263), np.float32), np.zeros(10))
        paths.append(io.write_dataset(ds, tmp_path / f"run{seed}.nc", seed=seed))
    evo = io.open_dataset(evolve.combine(paths, tmp_path / "evolution.nc"))
    assert list(evo.run.values) == [1, 2]
    assert list(evo.reached_F100.values) == [True, False]
    assert list(evo.first_generation_F100.values) == [1, -1]
    assert list(evo.max_fitness.values) == [100.0, 3.0]
    from sbotlab.plots import evolution as plots

    fig = plots.plot_run_table(evo, {"scale": "test"})
    assert "1 of 2" in fig.axes[0].get_title() and "4 of 20 within 10,000 generations" in fig.axes[0].get_title()
    fig = plots.plot_evolution_curves(evo, {"evolution": {"theta_n": 4, "trials_per_duplet": 2}})
    assert fig.axes[0].get_ylabel() == "fitness F (mean over 20 trials)"


def test_combine_names_a_missing_run(tmp_path):
    with pytest.raises(io.DatasetError, match="run9.nc"):
        evolve.combine([tmp_path / "run9.nc"], tmp_path / "evolution.nc")


def test_log_line_per_generation_and_progress_bar(tmp_path, capsys):
    lines = []
    cfg = run_config(4, generations=3, **SMALL)
    evolve.evolve(cfg, tmp_path / "run.nc", log=lines.append, progress=True)
    gens = [ln for ln in lines if ln.startswith("generation ")]
    assert len(gens) == 3
    import re

    pattern = r"generation (\d+)/3 best (-?[\d.]+) mean (-?[\d.]+) s/gen ([\d.]+) ETA (\d+):(\d\d):(\d\d)$"
    ds = io.open_dataset(tmp_path / "run.nc")
    for i, ln in enumerate(gens):
        m = re.match(pattern, ln)
        assert m, ln
        assert int(m.group(1)) == i + 1
        assert float(m.group(2)) == pytest.approx(ds.best_fitness.values[i], abs=1e-3)
        assert float(m.group(3)) == pytest.approx(ds.mean_fitness.values[i], abs=1e-3)
    assert gens[-1].endswith("ETA 0:00:00")
    bar = capsys.readouterr().err
    assert "seed 4" in bar and "3/3" in bar and "gen" in bar


def test_eta_is_not_wrapped_at_a_day():
    assert evolve._hms(0) == "0:00:00"
    assert evolve._hms(3 * 86400 + 3661) == "73:01:01"


def test_run_dataset_cf_attributes(reference_run):
    ds = io.open_dataset(reference_run)
    for name in ds.variables:
        assert ds[name].attrs.get("long_name"), name
    for name in ("best_fitness", "mean_fitness", "min_fitness", "final_fitness"):
        assert ds[name].attrs["units"] == "1"


def test_combine_refuses_repeated_seeds(tmp_path):
    h = evolve.History.from_arrays([1.0, 2.0], np.zeros(2), np.zeros(2), np.zeros((2, 263), np.float32))
    cfg = run_config(1, generations=2, **SMALL)
    ds = evolve.run_dataset(cfg, h, np.zeros((10, 263), np.float32), np.zeros(10))
    paths = [io.write_dataset(ds, tmp_path / f"run{i}.nc", seed=1) for i in (1, 2)]
    with pytest.raises(ValueError, match="share a seed: 1"):
        evolve.combine(paths, tmp_path / "evolution.nc")
    assert not (tmp_path / "evolution.nc").exists()
    # On the command line: a message, exit status 1, no traceback.
    from sbotlab import cli

    assert cli.main(["evolution-combine", *map(str, paths), "--out", str(tmp_path / "evolution.nc")]) == 1


def test_cli_refuses_checkpoint_of_other_config_with_a_message(tmp_path, capsys):
    from sbotlab import cli

    ckpt = tmp_path / "ckpt.nc"
    cfg = run_config(3, generations=8, **SMALL)
    io.write_dataset(evolve._checkpoint_dataset(cfg, evolve.ga.init(cfg.ga_params(), 3), evolve.History()), ckpt,
                     seed=cfg.seed, contract=contracts.CHECKPOINT)
    args = ["evolve", "--seed=3", "--generations=8", f"--out={tmp_path / 'run.nc'}", f"--checkpoint={ckpt}",
            "--no-progress", *CLI_SMALL, "--mutation-sigma=2"]
    assert cli.main(args) == 1
    err = capsys.readouterr().err
    assert "error:" in err and "mutation_sigma" in err and str(ckpt) in err


def test_curve_label_counts_the_configured_trials():
    from sbotlab.plots import evolution as plots

    assert plots._trials_per_genotype({"evolution": {"theta_n": 4, "trials_per_duplet": 4}}) == 40
    assert plots._trials_per_genotype({"evolution": {"theta_n": 2, "trials_per_duplet": 1}}) == 3
    assert plots._trials_per_genotype({}) == 40


def test_figures_cli_names_a_missing_dataset(tmp_path, capsys):
    from sbotlab import cli

    missing = tmp_path / "evolution.nc"
    assert cli.main(["figure", "sbotlab-evolution-curves", str(missing), "--out", str(tmp_path / "c.png")]) == 1
    assert str(missing) in capsys.readouterr().err


def test_default_log_goes_to_stdout_beside_the_bar(tmp_path, capsys):
    cfg = run_config(4, generations=2, **SMALL)
    evolve.evolve(cfg, tmp_path / "run.nc", progress=True)
    captured = capsys.readouterr()
    assert [ln for ln in captured.out.splitlines() if ln.startswith("generation ")][-1].startswith("generation 2/2 best")
    assert "wrote" in captured.out and "seed 4" in captured.err
