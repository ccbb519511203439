"""The Snakemake workflow: config validation, the evolution stage end to end, determinism, resume."""
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import assert_figure, copy_worktree, snakemake
from sbotlab.data import io

pytestmark = pytest.mark.slow  # every test here runs Snakemake


@pytest.fixture(scope="module")
def clone(tmp_path_factory) -> Path:
    return copy_worktree(tmp_path_factory.mktemp("wf") / "sbotlab")


@pytest.mark.parametrize(
    # a schema error as --config entries, a cross-field one in a config file; every refusal's message is
    # tested in-process (test_faults.py::test_a_bad_config_is_refused_naming_key_and_value)
    "override, names",
    [
        (["scale=test", "evolution={generations: -5}"], ["generations", "-5"]),
        ("noise: {levels: [0.0, 0.1, 0.1], trials: 10, seed: 1}", ["noise.levels", "0.1"]),
    ],
)
def test_invalid_config_stops_before_any_job(clone, tmp_path, override, names):
    if isinstance(override, str):  # a YAML config file given with --configfile (lists need one)
        extra = tmp_path / "override.yaml"
        extra.write_text("scale: test\n" + override + "\n")
        args = ["--configfile", "config/config.yaml", str(extra)]
    else:
        args = ["--config", *override]
    # a real run, not a dry one: it must stop while parsing, before the DAG's first job
    proc = snakemake(clone, "--cores", "1", *args, check=False, timeout=120)
    text = proc.stdout + proc.stderr
    assert proc.returncode != 0, text[-2000:]
    for name in names:
        assert name in text, f"{name!r} not named in:\n{text[-3000:]}"
    assert "Job stats" not in text and "Building DAG" not in text, text[-2000:]
    assert not (clone / "data").exists() or not any((clone / "data").rglob("*.nc"))


def test_lint_is_clean(clone):
    proc = snakemake(clone, "--lint", check=False, timeout=120)
    assert "Lints for" not in proc.stdout + proc.stderr, (proc.stdout + proc.stderr)[-4000:]


# A job's command: the interpreter from PATH running sbotlab (a module or a command).
JOB_COMMAND = re.compile(r"python -m sbotlab[. ]")


def _forced_dry_run(root, *args, timeout=300) -> str:
    """The output of a forced dry run at the test scale that prints every job's shell command (snakemake -n -p)."""
    return snakemake(root, "-n", "-p", "--forceall", "--cores", "1", *args, "--config", "scale=test",
                     timeout=timeout).stdout


def _commands(dry_run: str) -> list[str]:
    """The shell command of every job in a dry run's output that runs sbotlab."""
    return [line.strip().removeprefix("Shell command:").strip() for line in dry_run.splitlines() if " -m sbotlab" in line]


def test_jobs_run_the_interpreter_of_their_environment(clone):
    # "python" from PATH, never the absolute path of the interpreter running snakemake: under
    # --sdm conda a job's PATH starts with its conda environment, whose python must run the job.
    commands = _commands(_forced_dry_run(clone))
    assert len(commands) > 20, commands
    for command in commands:
        assert JOB_COMMAND.match(command), command


@pytest.mark.skipif(shutil.which("conda") is None and shutil.which("mamba") is None,
                    reason="no conda: --sdm conda needs conda or mamba (not installable from PyPI or Debian)")
def test_every_job_has_its_conda_environment(clone):
    out = _forced_dry_run(clone, "--sdm", "conda", timeout=600)
    jobs = [block for block in out.split("\nrule ")[1:] if " -m sbotlab" in block]
    assert jobs and all("conda-env:" in block for block in jobs), out[-3000:]
    assert all(JOB_COMMAND.match(c) for c in _commands(out))


def test_scales_write_to_their_own_folders(clone):
    planned = {}
    for scale in ("test", "quick", "paper"):
        planned[scale] = snakemake(clone, "-n", "--cores", "1", "--config", f"scale={scale}", timeout=120).stdout
        assert f"data/{scale}/runs/run1.nc" in planned[scale]
        other = {"test", "quick", "paper"} - {scale}
        assert not any(f"data/{o}/" in planned[scale] for o in other)
    assert "data/paper/runs/run20.nc" in planned["paper"] and "run21.nc" not in planned["paper"]


def test_the_datasets_target_plans_every_dataset_and_no_figure_or_book(clone):
    """`snakemake datasets` (the computing part, for a cluster) makes every output under data/ that the full
    DAG makes, and nothing under figures/ or book/."""
    def outputs(*targets):
        out = snakemake(clone, *targets, "-n", "--forceall", "--cores", "1", "--config", "scale=test", timeout=120).stdout
        return {f for line in re.findall(r"^    output: (.*)$", out, re.M) for f in line.split(", ")}

    everything, datasets = outputs(), outputs("datasets")
    assert datasets == {f for f in everything if f.startswith("data/test/")}
    assert any(f.endswith("variants_summary.nc") for f in datasets) and any("/runs/" in f for f in datasets)
    assert {f.split("/")[0] for f in everything - datasets} == {"figures", "book"}


def test_evolution_stage_outputs(e2e_root):
    evo = io.open_dataset(e2e_root / "data/test/evolution.nc")
    assert evo.sizes["run"] == 2 and evo.sizes["generation"] == 6 and evo.sizes["gene"] == 263
    for name in ("best_fitness", "mean_fitness", "min_fitness", "best_genotype", "reached_F100",
                 "first_generation_F100", "max_fitness"):
        assert name in evo
    cfg = io.dataset_config(evo)
    assert cfg["scale"] == "test" and cfg["evolution"]["generations"] == 6
    for fig in ("sbotlab-evolution-curves", "sbotlab-run-table"):
        for ext in ("png", "pdf"):
            assert_figure(e2e_root / f"figures/test/{fig}.{ext}")
    log = (e2e_root / "logs/test/evolve/run1.log").read_text()
    lines = [ln for ln in log.splitlines() if ln.startswith("generation ")]
    assert len(lines) == 6 and all(("best" in ln and "mean" in ln and "s/gen" in ln and "ETA" in ln) for ln in lines)
    bench = (e2e_root / "benchmarks/test/evolve/run1.tsv").read_text().splitlines()
    assert bench[0].startswith("s\t") and len(bench) == 2
    assert not list((e2e_root / "data").rglob("*.tmp"))


def test_same_result_whatever_cores(e2e_root, clone):
    """Run 1 evolved alone with --cores 1 equals run 1 from the --cores 2 DAG."""
    snakemake(clone, "data/test/runs/run1.nc", "--cores", "1", "--config", "scale=test", timeout=600)
    a = io.open_dataset(e2e_root / "data/test/runs/run1.nc")
    b = io.open_dataset(clone / "data/test/runs/run1.nc")
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def _descendants(pid: int) -> list[int]:
    """All live descendants of ``pid`` (never processes of other runs on the machine)."""
    found, frontier = [], [pid]
    while frontier:
        parent = frontier.pop()
        out = subprocess.run(["pgrep", "-P", str(parent)], capture_output=True, text=True).stdout.split()
        kids = [int(k) for k in out]
        found += kids
        frontier += kids
    return found


def test_snakemake_resumes_a_killed_evolution_job(e2e_root, tmp_path):
    root = copy_worktree(tmp_path / "sbotlab")
    target = "data/test/runs/run2.nc"
    cmd = [target, "--cores", "1", "--config", "scale=test", "evolution={checkpoint_every: 1}"]
    import os
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "snakemake", *cmd], cwd=root,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    checkpoints = root / "data/test/checkpoints"
    deadline = time.time() + 300
    while not list(checkpoints.glob("run2-*.nc")) and time.time() < deadline:
        time.sleep(0.2)
    assert list(checkpoints.glob("run2-*.nc")), "no checkpoint appeared"
    # Kill the evolution job itself (a descendant of this snakemake), as a cluster would.
    victims = [pid for pid in _descendants(proc.pid) if b"evolve" in Path(f"/proc/{pid}/cmdline").read_bytes()]
    assert victims, "the evolution job was not found among snakemake's processes"
    for pid in victims:
        os.kill(pid, signal.SIGKILL)
    proc.wait(timeout=120)
    assert not (root / target).exists()
    snakemake(root, *cmd, timeout=600)
    log = (root / "logs/test/evolve/run2.log").read_text()
    assert "resuming seed 2" in log
    # checkpoint_every differs from the e2e run's config only in how often it saves
    a = io.open_dataset(e2e_root / "data/test/runs/run2.nc")
    b = io.open_dataset(root / target)
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
