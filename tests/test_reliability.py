"""The resume and reproducibility promises of docs/reproducibility.md, each with the command that once broke it.

Command-line cases run in seconds; the workflow cases (marked slow) run the
test scale in copies of the end-to-end run's project.
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import copy_worktree, snakemake
from settings import run_config
from sbotlab.data import io
from sbotlab.evolution import evolve

SMALL = dict(population=10, n_parents=2, copies=5, theta_n=2, trials_per_duplet=1, checkpoint_every=2)
CLI_SMALL = [f"--{k.replace('_', '-')}={v}" for k, v in SMALL.items()]
TEST_SCALE = ["--config", "scale=test"]  # last on a command line: --config takes every word after it


def _sbotlab(*args, **kw):
    """Run the CLI in a subprocess: (exit status, stdout + stderr)."""
    proc = subprocess.run([sys.executable, "-m", "sbotlab", *map(str, args)], capture_output=True, text=True,
                          timeout=300, **kw)
    return proc.returncode, proc.stdout + proc.stderr


def _in_process(*args, book=False):
    """``python -m sbotlab ARGS`` (``python -m sbotlab.cli.book ARGS`` with ``book``) run in this process, as its
    ``__main__`` runs it: (exit status, stdout + stderr).  An exception that escapes fails the test, where the
    process would print a traceback."""
    import contextlib
    import io as text_io

    from sbotlab import cli
    from sbotlab.cli import book as book_cli

    out = text_io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        try:
            status = (book_cli.main if book else cli.main)(list(map(str, args)))
        except SystemExit as exc:  # a UsageError: argparse's exit
            status = exc.code
    return status or 0, out.getvalue()


def _one_line_error(status, out, *names):
    assert status in (1, 2), out
    assert "Traceback" not in out, out
    assert "error" in out
    for name in names:
        assert str(name) in out, f"{name!r} not named in:\n{out}"


# ------------------------------------------------------------------ checkpoints: same path, extension

def test_same_path_for_output_and_checkpoint_is_refused(tmp_path):
    out = tmp_path / "x.nc"
    status, text = _in_process("evolve", "--seed=7", "--generations=2", f"--out={out}", f"--checkpoint={out}",
                               *CLI_SMALL)
    assert status == 2 and "same file" in text, text
    assert "wrote" not in text
    with pytest.raises(ValueError, match="same file"):
        evolve.evolve(run_config(7, generations=2, **SMALL), out, checkpoint=out)


def test_extending_a_run_equals_the_longer_run(tmp_path):
    """A finished G-generation run extended to 2G is bitwise the straight 2G run (checkpoint_every may change)."""
    straight = tmp_path / "straight.nc"
    evolve.evolve(run_config(5, generations=6, **SMALL), straight, log=lambda s: None)
    out, ckpt = tmp_path / "run.nc", tmp_path / "run.ckpt.nc"
    evolve.evolve(run_config(5, generations=3, **{**SMALL, "checkpoint_every": 1}), out, ckpt,
                  log=lambda s: None)
    lines = []
    evolve.evolve(run_config(5, generations=6, **SMALL), out, ckpt, log=lines.append)
    assert any("at generation 3" in line for line in lines), lines
    assert sum(line.startswith("generation ") for line in lines) == 3  # only generations 4-6 evaluated
    assert io.dataset_digest(out) == io.dataset_digest(straight)


def test_a_finished_run_is_rewritten_from_its_checkpoint_without_evaluating(tmp_path):
    out, ckpt = tmp_path / "run.nc", tmp_path / "run.ckpt.nc"
    cfg = run_config(5, generations=4, **SMALL)
    evolve.evolve(cfg, out, ckpt, log=lambda s: None)
    before = io.dataset_digest(out)
    out.unlink()
    lines = []
    evolve.evolve(cfg, out, ckpt, log=lines.append)
    assert not any(line.startswith("generation ") for line in lines), lines
    assert io.dataset_digest(out) == before


def test_shortening_a_run_is_refused(tmp_path):
    out, ckpt = tmp_path / "run.nc", tmp_path / "run.ckpt.nc"
    evolve.evolve(run_config(5, generations=4, **SMALL), out, ckpt, log=lambda s: None)
    with pytest.raises(evolve.CheckpointError, match="beyond the 2 generations"):
        evolve.evolve(run_config(5, generations=2, **SMALL), out, ckpt, log=lambda s: None)


# ------------------------------------------------------------------ messages, not tracebacks

@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """(run.nc, checkpoint) of a finished 4-generation run."""
    folder = tmp_path_factory.mktemp("finished")
    out, ckpt = folder / "run.nc", folder / "run.ckpt.nc"
    evolve.evolve(run_config(6, generations=4, **SMALL), out, ckpt, log=lambda s: None)
    return out, ckpt


def _damaged_checkpoint(src: Path, dest: Path, how: str) -> Path:
    ds = io.open_dataset(src)
    if how == "no evolution_config":
        del ds.attrs["evolution_config"]
    elif how == "no mean_fitness":
        ds = ds.drop_vars("mean_fitness")
    elif how == "half the population":
        ds = ds.isel(individual=slice(0, 5))
    ds.to_netcdf(dest, engine=io.ENGINE)
    return dest


@pytest.mark.parametrize("how, message", [
    ("no evolution_config", "evolution_config"),
    ("no mean_fitness", "mean_fitness"),
    ("half the population", "shape"),
])
def test_damaged_checkpoint_is_refused_with_a_message(finished_run, tmp_path, how, message):
    ckpt = _damaged_checkpoint(finished_run[1], tmp_path / "ckpt.nc", how)
    status, text = _in_process("evolve", "--seed=6", "--generations=6", f"--out={tmp_path / 'run.nc'}",
                               f"--checkpoint={ckpt}", "--no-progress", *CLI_SMALL)
    _one_line_error(status, text, ckpt, message)
    assert not (tmp_path / "run.nc").exists()


@pytest.mark.parametrize("content", ["missing", "text", "truncated"])
def test_digest_of_a_bad_file_is_a_message(finished_run, tmp_path, content):
    path = tmp_path / "bad.nc"
    if content == "text":
        path.write_text("not a dataset\n")
    elif content == "truncated":
        data = finished_run[0].read_bytes()
        path.write_bytes(data[: len(data) // 2])
    for book in (False, True):  # python -m sbotlab digest, python -m sbotlab.cli.book digest
        _one_line_error(*_in_process("digest", path, book=book), path)


@pytest.mark.slow  # a pipeline command in its own process: the one case here that a real process prints
def test_broken_workflow_config_is_a_message(tmp_path):
    bad = tmp_path / "config.json"
    bad.write_text('{"scale": "test",')
    status, text = _sbotlab("evolve", "--seed=1", "--generations=1", f"--out={tmp_path / 'run.nc'}",
                            f"--workflow-config={bad}", *CLI_SMALL)
    _one_line_error(status, text, bad)


@pytest.mark.slow
@pytest.mark.parametrize("figure_id", ["fig5", "sbotlab-evolution-curves", "sbotlab-phases-durations",
                                       "sbotlab-trial-success"])
def test_figures_into_a_folder_that_cannot_be_made(e2e_root, tmp_path, figure_id):
    from sbotlab.plots import figures

    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    out = blocker / "figs" / figures.output_files(figure_id)[0]
    status, text = _in_process("figure", figure_id, *figures.dataset_paths(figure_id, e2e_root / "data/test"),
                               "--out", out)
    _one_line_error(status, text, blocker)


# ------------------------------------------------------------------ the workflow (test scale)

def _copy_project(src: Path, dest: Path) -> Path:
    """A copy of a project that has run, with its data, logs and Snakemake metadata (mtimes kept)."""
    shutil.copytree(src, dest, symlinks=True)
    return dest


def _digests(root: Path, pattern: str) -> dict:
    return {str(p.relative_to(root)): io.dataset_digest(p) for p in sorted(root.glob(pattern))}


def _job_counts(dry_run_stdout: str) -> dict:
    """{rule: count} from the 'Job stats' table of a dry run."""
    counts, in_table = {}, False
    for line in dry_run_stdout.splitlines():
        if line.startswith("Job stats"):
            in_table = True
            continue
        parts = line.split()
        if in_table and len(parts) == 2 and parts[1].isdigit():
            counts[parts[0]] = int(parts[1])
        elif in_table and counts and not parts:
            break
    return counts


def _wait_until(predicate, timeout=300, what="condition"):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def _evolve_jobs(root: Path) -> list[int]:
    """PIDs of `sbotlab evolve` processes working in ``root`` (never other runs on the machine)."""
    pids, root = [], os.path.realpath(root)
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmd = (proc / "cmdline").read_bytes()
            cwd = os.readlink(proc / "cwd")
        except OSError:
            continue
        if b"sbotlab" in cmd and b"evolve" in cmd and cwd == root:
            pids.append(int(proc.name))
    return pids


def _popen_snakemake(root: Path, *args, env=None):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.Popen([sys.executable, "-m", "snakemake", *args], cwd=root, env=e,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.slow
def test_plain_rerun_after_snakemake_itself_was_killed(e2e_root, tmp_path):
    """SIGKILL snakemake (not its jobs) mid-evolution; `snakemake` with no extra flags then completes.

    The orphaned evolution jobs finish their outputs, which Snakemake's
    metadata still marks incomplete.  The workflow profile's rerun-incomplete
    reruns them, and they rewrite their outputs from the kept checkpoints
    without evaluating a generation again.
    """
    root = copy_worktree(tmp_path / "sbotlab")
    targets = ["data/test/evolution.nc"]
    # hold each checkpoint a moment before its rename, so the kill lands mid-run
    proc = _popen_snakemake(root, *targets, *TEST_SCALE, env={"SBOTLAB_TEST_CHECKPOINT_DELAY": "1.5"})
    _wait_until(lambda: list((root / "data/test/checkpoints").glob(".run*.tmp")), what="a checkpoint being written")
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    _wait_until(lambda: not _evolve_jobs(root), what="the orphaned evolution jobs to finish")
    assert (root / "data/test/runs/run1.nc").exists() and (root / "data/test/runs/run2.nc").exists()

    rerun = snakemake(root, *targets, *TEST_SCALE, timeout=600)  # no --cores, no --rerun-incomplete
    assert "IncompleteFilesException" not in rerun.stdout + rerun.stderr
    for seed in (1, 2):
        log = (root / f"logs/test/evolve/run{seed}.log").read_text()
        assert f"resuming seed {seed}" in log and "at generation 6" in log, log
        assert not any(line.startswith("generation ") for line in log.splitlines()), log
    want = _digests(e2e_root, "data/test/runs/*.nc") | _digests(e2e_root, "data/test/evolution.nc")
    got = _digests(root, "data/test/runs/*.nc") | _digests(root, "data/test/evolution.nc")
    assert got == want


@pytest.mark.slow
def test_dry_run_beside_a_running_workflow_leaves_its_provenance(tmp_path):
    root = copy_worktree(tmp_path / "sbotlab")
    config_json = root / "data/test/config.json"
    proc = _popen_snakemake(root, "data/test/runs/run1.nc", *TEST_SCALE,
                            env={"SBOTLAB_TEST_CHECKPOINT_DELAY": "8"})
    try:
        _wait_until(config_json.exists, what="the running workflow's config.json")
        before = config_json.read_text()
        assert json.loads(before)["noise"]["trials"] == 64
        for extra in (["-n"], []):  # a dry run, then a real one that cannot get the lock
            other = snakemake(root, *extra, "--config", "scale=test", "noise={trials: 5}", check=False, timeout=120)
            assert config_json.read_text() == before, (other.stdout + other.stderr)[-2000:]
        assert proc.poll() is None, "the workflow ended before the second snakemake ran: nothing was tested"
        assert proc.wait(timeout=600) == 0
    finally:
        proc.kill()
    run = io.open_dataset(root / "data/test/runs/run1.nc")
    assert json.loads(run.attrs["config"])["workflow"]["noise"]["trials"] == 64


@pytest.mark.slow
def test_two_identical_runs_give_identical_digests(e2e_root, tmp_path):
    """Selection datasets carry timing attributes; the digest's declared volatile list leaves them out."""
    root = _copy_project(e2e_root, tmp_path / "again")
    snakemake(root, "data/test/selection.nc", "--forcerun", "select_chunk", *TEST_SCALE, timeout=600)
    pattern = "data/test/selection*"
    want = _digests(e2e_root, f"{pattern}/*.nc") | _digests(e2e_root, "data/test/selection.nc")
    got = _digests(root, f"{pattern}/*.nc") | _digests(root, "data/test/selection.nc")
    assert len(got) == 3 and got == want
    timing = [io.open_dataset(root / name).attrs.get("eval_seconds") for name in got if "chunk" in name]
    assert all(t is not None for t in timing), "timing attributes stay in the datasets"


@pytest.mark.slow
def test_moved_or_symlinked_checkout_schedules_no_reruns(e2e_root, tmp_path):
    """The same checkout under another path, with a space, run by the same environment through a symlink."""
    moved = _copy_project(e2e_root, tmp_path / "moved dir" / "sbotlab")
    venv_link = tmp_path / "venv link"
    venv_link.symlink_to(Path(sys.executable).parent.parent, target_is_directory=True)
    python = venv_link / "bin" / Path(sys.executable).name
    proc = subprocess.run([str(python), "-m", "snakemake", "-n", *TEST_SCALE], cwd=moved, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Nothing to be done" in proc.stdout + proc.stderr, (proc.stdout + proc.stderr)[-3000:]


@pytest.mark.slow
def test_a_deleted_intermediate_dataset_is_rebuilt(e2e_root, tmp_path):
    root = _copy_project(e2e_root, tmp_path / "deleted")
    for name, rule in [("noise_sweep.nc", "noise_sweep"), ("evolution.nc", "evolution_combined"),
                       ("runs/run1.nc", "evolve")]:
        path = root / "data/test" / name
        path.rename(path.with_name(path.name + ".kept"))
        dry = snakemake(root, "-n", *TEST_SCALE, timeout=300)
        assert _job_counts(dry.stdout).get(rule) == 1, dry.stdout[-3000:]
        path.with_name(path.name + ".kept").rename(path)
    # really rebuilt by a plain run: the evolution job rewrites it from its checkpoint
    want = io.dataset_digest(root / "data/test/runs/run1.nc")
    (root / "data/test/runs/run1.nc").unlink()
    snakemake(root, "--until", "evolve", *TEST_SCALE, timeout=600)
    assert io.dataset_digest(root / "data/test/runs/run1.nc") == want
    assert "resuming seed 1" in (root / "logs/test/evolve/run1.log").read_text()


# Jobs that read none of these sections, whichever of them changes.
_UPSTREAM = {prefix + rule for prefix in ("", "variant_") for rule in ("evolve", "evolution_combined", "select_chunk",
                                                                       "select_merge")}


@pytest.mark.slow
@pytest.mark.parametrize("override, reruns, untouched", [
    ("noise={trials: 65}", {"noise_sweep", "noise_breakdown", "variant_noise_sweep"},
     {"posteval", "snapshots", "traces", "phases", "robot_tests", "pool_roles"}),
    ("posteval={seed: 2003}", {"posteval", "pool_roles", "variant_posteval"},
     {"snapshots", "noise_sweep", "noise_breakdown", "traces", "robot_tests"}),
    ("robot_tests={seed: 6007}", {"robot_tests"}, {"posteval", "snapshots", "noise_sweep", "traces", "pool_roles",
                                                   "scalability"}),
    ("scalability={seed: 7008}", {"scalability"}, {"posteval", "snapshots", "noise_sweep", "traces", "robot_tests"}),
    # the trial's time cap is the robot-test protocol's: both stages read it
    ("robot_tests={time_cap: 2999}", {"robot_tests", "scalability"}, {"posteval", "snapshots", "traces"}),
    # the N-robot study's selection seed: its selection and what is made from it, not its evolution
    ("swarm_evolution={seed: 1102}", {"swarm_select", "swarm_scalability"},
     {"swarm_evolve", "swarm_evolution_combined", "scalability", "posteval"}),
])
def test_a_changed_setting_reruns_the_stages_that_read_it_and_no_others(e2e_root, tmp_path, override, reruns,
                                                                       untouched):
    """Rules pass the config file, and keep in their params the settings the job reads: Snakemake's params
    trigger re-runs exactly those jobs (and what is made from their outputs)."""
    root = _copy_project(e2e_root, tmp_path / "changed")
    counts = _job_counts(snakemake(root, "-n", *TEST_SCALE, override, timeout=300).stdout)
    assert reruns <= counts.keys(), counts
    assert not (untouched | _UPSTREAM) & counts.keys(), counts


def test_bitwise_digest_ignores_only_the_declared_volatile_attributes(finished_run, tmp_path):
    ds = io.open_dataset(finished_run[0])
    a, b, c = tmp_path / "a.nc", tmp_path / "b.nc", tmp_path / "c.nc"
    ds.to_netcdf(a, engine=io.ENGINE)
    ds.assign_attrs(eval_seconds=1.23, created="another time", machine="elsewhere").to_netcdf(b, engine=io.ENGINE)
    ds.assign_attrs(trials=5).to_netcdf(c, engine=io.ENGINE)
    assert io.dataset_digest(a) == io.dataset_digest(b)
    assert io.dataset_digest(a) != io.dataset_digest(c)
    assert np.array_equal(io.open_dataset(a).best_fitness, ds.best_fitness)


# ------------------------------------------------------------------ stale locks

def _lock_dir_with_owner(root: Path, pid: int, host=None, start="unknown") -> Path:
    from sbotlab.tools import locks

    (root / locks.LOCK_DIR).mkdir(parents=True)
    (root / locks.LOCK_DIR / "0.output.lock").write_text("data/test/runs/run1.nc\n")
    import socket

    (root / locks.OWNER_FILE).write_text(json.dumps({"host": host or socket.gethostname(), "pid": pid,
                                                      "start": start}))
    return root / locks.LOCK_DIR


@pytest.mark.parametrize("owner", ["exited", "pid reused by another process"])
def test_a_lock_whose_owner_is_gone_is_removed(tmp_path, owner):
    from sbotlab.tools import locks

    proc = subprocess.Popen(["sleep", "30"])
    if owner == "exited":
        proc.kill()
        proc.wait()
        start = None
    else:  # a live process with that PID, started at another time than the recorded owner
        start = str(int(locks._start_time(proc.pid)) - 1)
    try:
        lock_dir = _lock_dir_with_owner(tmp_path, proc.pid, start=start)
        said = []
        assert locks.clear_stale_lock(tmp_path, log=said.append)
        assert not list(lock_dir.glob("*.lock")) and str(proc.pid) in said[0]
    finally:
        proc.kill()


@pytest.mark.parametrize("owner", ["alive", "other host", "alive, start time unknown"])
def test_a_lock_that_may_be_live_is_kept(tmp_path, owner):
    from sbotlab.tools import locks

    live = subprocess.Popen(["sleep", "30"])
    try:
        start = locks._start_time(live.pid)
        args = {"alive": dict(start=start), "other host": dict(host="elsewhere", start=start),
                "alive, start time unknown": dict(start=None)}[owner]
        lock_dir = _lock_dir_with_owner(tmp_path, live.pid, **args)
        assert not locks.clear_stale_lock(tmp_path, log=lambda s: None)
        assert list(lock_dir.glob("*.lock"))
    finally:
        live.kill()


def test_the_owner_recorded_is_this_process(tmp_path):
    from sbotlab.tools import locks

    locks.record_owner(tmp_path)
    owner = json.loads((tmp_path / locks.OWNER_FILE).read_text())
    assert owner["pid"] == os.getpid() and owner["start"] == locks._start_time(os.getpid())
