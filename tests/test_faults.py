"""Faults a shared cluster's jobs meet, injected: a full disk, a vanished folder, damaged or non-finite inputs,
bad world overrides, a lock taken a moment before its owner is recorded.  docs/reliability.md tabulates them.

Most run in this process in well under a second (the checkpoint cases evolve two small generations).
"""
import errno
import json
import os
import shutil
import socket
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import copy_worktree, snakemake
from settings import run_config
from sbotlab import cli
from sbotlab.data import contracts, io
from sbotlab.engine import evaluate, world
from sbotlab.evolution import evolve
from sbotlab.settings import config
from sbotlab.tools import datacheck, locks

SMALL = dict(population=10, n_parents=2, copies=5, theta_n=2, trials_per_duplet=1, checkpoint_every=1)


def _run_dataset(seed: int, generations=3, individuals=4, **values):
    """A run dataset as `sbotlab evolve` writes it (contract RUN), without evolving."""
    return contracts.RUN.build(sizes={"generation": generations, "individual": individuals}, other_sizes=62,
                               attrs={"seed": seed}, **values)


@pytest.fixture
def two_runs(tmp_path):
    paths = []
    for seed in (1, 2):
        path = tmp_path / "runs" / f"run{seed}.nc"
        path.parent.mkdir(exist_ok=True)
        _run_dataset(seed).to_netcdf(path, engine=io.ENGINE)
        paths.append(path)
    return paths


def _main(capsys, *argv):
    """(exit status, stderr) of the sbotlab command line run in this process."""
    try:
        status = cli.main([str(a) for a in argv])
    except SystemExit as exc:
        status = exc.code
    return status, capsys.readouterr().err


def _temporaries(folder: Path) -> list[Path]:
    return sorted(folder.rglob("*.tmp"))


def _inject_enospc(monkeypatch):
    """Every write to a temporary output file fails with ENOSPC, as on a full disk."""
    real_write = os.write

    def write(fd, data):
        if os.readlink(f"/proc/self/fd/{fd}").endswith(".tmp"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write(fd, data)

    monkeypatch.setattr(os, "write", write)


# ------------------------------------------------------------------ 1. failed writes


def _assert_failed_write(status, err, out: Path, before: str | None):
    assert status == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert f"cannot write {out}" in lines[0] and "No space left on device" in lines[0], err
    assert not _temporaries(out.parent), _temporaries(out.parent)
    if before is not None:
        assert io.dataset_digest(out) == before  # the previous output is intact


def test_a_full_disk_at_the_write_is_one_line_naming_the_output(two_runs, tmp_path, capsys, monkeypatch):
    out = tmp_path / "evolution.nc"
    _inject_enospc(monkeypatch)
    status, err = _main(capsys, "evolution-combine", *two_runs, "--out", out)
    _assert_failed_write(status, err, out, None)
    assert not out.exists()


def test_a_full_disk_keeps_the_previous_output(two_runs, tmp_path, capsys, monkeypatch):
    out = tmp_path / "evolution.nc"
    assert _main(capsys, "evolution-combine", *two_runs, "--out", out)[0] == 0
    before = io.dataset_digest(out)
    _inject_enospc(monkeypatch)
    status, err = _main(capsys, "evolution-combine", *two_runs, "--out", out)
    _assert_failed_write(status, err, out, before)



@pytest.fixture
def small_file_system(tmp_path):
    """A 1 MiB tmpfs (as root, where the runner may mount one); skipped elsewhere."""
    mount = tmp_path / "small"
    mount.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small file system needs root")
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mount)], capture_output=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.decode().strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def test_a_small_file_system_filling_during_the_write(two_runs, small_file_system, capsys):
    """Real ENOSPC: the old output exists, the disk is then filled to a few kB and the new output is larger."""
    out = small_file_system / "evolution.nc"
    assert _main(capsys, "evolution-combine", *two_runs, "--out", out)[0] == 0
    before = io.dataset_digest(out)
    big = []
    for seed in (1, 2):
        path = two_runs[0].parent / f"big{seed}.nc"
        _run_dataset(seed, generations=200).to_netcdf(path, engine=io.ENGINE)
        big.append(path)
    st = os.statvfs(small_file_system)
    free = st.f_bavail * st.f_frsize
    with open(small_file_system / "filler", "wb") as fh:
        fh.write(b"\0" * max(0, free - 16_384))
    status, err = _main(capsys, "evolution-combine", *big, "--out", out)
    _assert_failed_write(status, err, out, before)


def test_a_folder_that_vanishes_during_the_write(tmp_path):
    folder = tmp_path / "out"
    with pytest.raises(io.WriteError, match=f"cannot write {folder / 'x.bin'}"):
        io.write_bytes_atomic(b"data", folder / "x.bin", before_commit=lambda tmp: shutil.rmtree(folder))
    assert not folder.exists() or not _temporaries(folder)


@pytest.fixture
def checkpointed(tmp_path):
    """(config, output, checkpoint, digest of the checkpoint) of a finished 2-generation run."""
    out, ckpt = tmp_path / "run.nc", tmp_path / "ckpt.nc"
    evolve.evolve(run_config(3, generations=2, **SMALL), out, ckpt, log=lambda s: None)
    return out, ckpt, io.dataset_digest(ckpt)


def test_a_full_disk_at_a_checkpoint_keeps_the_last_good_one(checkpointed, monkeypatch):
    out, ckpt, before = checkpointed
    _inject_enospc(monkeypatch)
    with pytest.raises(io.WriteError, match=f"cannot write {ckpt}: No space left on device"):
        evolve.evolve(run_config(3, generations=3, **SMALL), out, ckpt, log=lambda s: None)
    assert io.dataset_digest(ckpt) == before and not _temporaries(ckpt.parent)


# ------------------------------------------------------------------ 2. world overrides

@pytest.mark.parametrize("world_json, key, allowed", [
    ('{"motor_levels": -3}', "motor_levels", "an integer >= 0"),
    ('{"motor_levels": NaN}', "motor_levels", "an integer >= 0"),
    ('{"motor_levels": "abc"}', "motor_levels", "an integer >= 0"),
    ('{"gs_miss_rate": 5}', "gs_miss_rate", "a number >= 0 and <= 1"),
    ('{"dt": Infinity}', "dt", "finite"),
    ('{"motor_noise_relative": "no"}', "motor_noise_relative", "true or false"),
    ('{"motor_levles": 3}', "motor_levles", "keys: "),
])
def test_a_bad_world_override_is_refused_naming_key_and_allowed_values(tmp_path, capsys, world_json, key, allowed):
    status, err = _main(capsys, "--world", world_json, "digest", tmp_path / "a.nc")
    assert status == 2, err
    message = err.strip().splitlines()[-1]
    assert "world" in message and key in message and allowed in message and "Traceback" not in err, err
    evaluate.use_world({})


def test_world_overrides_are_declared_once_for_every_world_parameter():
    """The schema's $defs.world is the declaration --world and the variants share: every WorldParams field a
    variant may set, and only those."""
    declared = set(config._schema()["$defs"]["world"]["properties"])
    set_by_each_stage = {"noise_scale", "max_collisions"}
    assert declared == set(world.WorldParams._fields) - set_by_each_stage


def test_a_good_world_override_takes_the_field_type():
    try:
        assert evaluate.use_world({"motor_levels": 32.0}) == {"motor_levels": 32}
        assert type(evaluate._world(1.0, None).motor_levels) is int
    finally:
        evaluate.use_world({})


# ------------------------------------------------------------------ 3. provenance of hand runs

def test_every_dataset_records_the_world_and_the_command(two_runs, tmp_path, capsys):
    out = tmp_path / "evolution.nc"
    try:
        assert _main(capsys, "--world", '{"motor_levels": 32}', "evolution-combine", *two_runs, "--out", out)[0] == 0
        attrs = io.open_dataset(out).attrs
        assert json.loads(attrs["world"]) == {"motor_levels": 32}
        assert attrs["command"].startswith("sbotlab --world") and "evolution-combine" in attrs["command"]
    finally:
        evaluate.use_world({})
    default = tmp_path / "default.nc"
    assert _main(capsys, "evolution-combine", *two_runs, "--out", default)[0] == 0
    assert "world" not in io.open_dataset(default).attrs  # the default world: digests as before
    assert io.dataset_digest(default) != io.dataset_digest(out)  # the world is content, the command is not
    assert "command" in io.VOLATILE_ATTRS and "world" not in io.VOLATILE_ATTRS


# ------------------------------------------------------------------ 4. non-finite genotypes and fitness

def test_a_run_with_a_nan_gene_is_refused_naming_file_run_and_generation(two_runs, capsys):
    ds = _run_dataset(2)
    ds["best_genotype"][1, 7] = np.nan
    ds.to_netcdf(two_runs[1], engine=io.ENGINE)
    status, err = _main(capsys, "evolution-combine", *two_runs, "--out", two_runs[0].parent / "evolution.nc")
    assert status == 1 and len(err.strip().splitlines()) == 1, err
    assert str(two_runs[1]) in err and "run 2, generation 1" in err and "best_genotype" in err, err


def test_an_evolution_dataset_with_nan_fitness_is_refused_where_the_pool_reads_it(two_runs, tmp_path):
    evo = tmp_path / "evolution.nc"
    evolve.combine(two_runs, evo)
    ds = io.open_dataset(evo)
    ds["best_fitness"][1, 2] = np.nan
    ds.to_netcdf(tmp_path / "bad.nc", engine=io.ENGINE)
    with pytest.raises(contracts.ContractError, match="best_fitness .* run 2, generation 2"):
        contracts.load_evolution(tmp_path / "bad.nc", load=False)  # as select-chunk opens it


def test_a_dataset_with_nan_fitness_is_never_written(tmp_path):
    ds = _run_dataset(5)
    ds["final_fitness"][0] = np.nan
    with pytest.raises(contracts.ContractError, match="final_fitness .* run 5, individual 0"):
        io.write_dataset(ds, tmp_path / "run5.nc", contract=contracts.RUN)
    assert not list(tmp_path.iterdir())


def test_a_checkpoint_with_a_nan_gene_is_refused(checkpointed):
    out, ckpt, _ = checkpointed
    ds = io.open_dataset(ckpt)
    ds["population"][0, 0] = np.nan
    ds.to_netcdf(ckpt, engine=io.ENGINE)
    with pytest.raises(evolve.CheckpointError, match="population .* run 3.*delete it"):
        evolve.evolve(run_config(3, generations=3, **SMALL), out, ckpt, log=lambda s: None)


# ------------------------------------------------------------------ 5. damaged datasets

@pytest.fixture
def data_folder(tmp_path, two_runs):
    folder = tmp_path / "data" / "test"
    (folder / "runs").mkdir(parents=True)
    shutil.copy(two_runs[0], folder / "runs" / "run1.nc")
    data = two_runs[1].read_bytes()
    (folder / "runs" / "run2.nc").write_bytes(data[: len(data) // 2])
    (folder / "posteval.nc").write_text("not a dataset\n")
    return folder


def test_check_lists_each_damaged_dataset_with_its_rebuild_command(data_folder, capsys, monkeypatch):
    monkeypatch.chdir(data_folder.parents[1])
    status = cli.main(["check", "data/test"])
    out = capsys.readouterr().out
    assert status == 1
    assert "rm data/test/runs/run2.nc && snakemake --config scale=test" in out, out
    assert "rm data/test/posteval.nc && snakemake --config scale=test" in out, out
    assert "runs/run1.nc" not in out and "2 of 3 dataset(s) damaged" in out, out


def test_the_workflow_check_reads_only_what_changed(data_folder, monkeypatch):
    monkeypatch.chdir(data_folder.parents[1])
    message = datacheck.workflow_stop("data/test")
    assert "data/test/posteval.nc" in message and "nothing was run or deleted" in message
    (data_folder / "posteval.nc").unlink()
    (data_folder / "runs" / "run2.nc").unlink()
    read = []
    monkeypatch.setattr(datacheck, "problem", lambda path, **how: read.append(path))
    assert datacheck.workflow_stop("data/test") is None
    assert read == [], "the sound, unchanged run1.nc was read again"


@pytest.mark.slow
def test_snakemake_stops_on_a_damaged_dataset_before_any_job(tmp_path):
    root = copy_worktree(tmp_path / "sbotlab")
    damaged = root / "data/test/posteval.nc"
    damaged.parent.mkdir(parents=True)
    damaged.write_bytes(b"\x89HDF\r\n\x1a\n truncated")
    proc = snakemake(root, "-n", "--config", "scale=test", check=False, timeout=300)
    text = proc.stdout + proc.stderr
    assert proc.returncode != 0, text[-3000:]
    assert "data/test/posteval.nc" in text and "rm data/test/posteval.nc && snakemake --config scale=test" in text


# ------------------------------------------------------------------ 6. checkpoints, temporaries, locks

def test_a_truncated_checkpoint_says_what_to_do(checkpointed):
    out, ckpt, _ = checkpointed
    data = ckpt.read_bytes()
    ckpt.write_bytes(data[: len(data) // 2])
    with pytest.raises(evolve.CheckpointError, match="delete the checkpoint to start this run afresh"):
        evolve.evolve(run_config(3, generations=3, **SMALL), out, ckpt, log=lambda s: None)


def test_a_write_removes_the_temporaries_of_dead_writers_only(tmp_path):
    out = tmp_path / "x.nc"
    dead = subprocess.Popen(["true"])
    dead.wait()
    host = socket.gethostname()
    stale = [tmp_path / f".x.nc.{dead.pid}@{host}.abc.tmp", tmp_path / ".x.nc.old.tmp"]
    kept = [tmp_path / f".x.nc.{os.getpid()}@{host}.def.tmp", tmp_path / f".x.nc.{dead.pid}@elsewhere.ghi.tmp",
            tmp_path / f".y.nc.{dead.pid}@{host}.jkl.tmp"]
    for path in stale + kept:
        path.write_text("")
    io.write_dataset(_run_dataset(1), out)
    assert [p for p in stale if p.exists()] == [] and all(p.exists() for p in kept)


def test_a_lock_made_before_its_owner_is_recorded_is_kept(tmp_path):
    """Snakemake creates its lock, then onstart records the owner: in that gap the record is the last run's."""
    gone = subprocess.Popen(["true"])
    gone.wait()
    owner = tmp_path / locks.OWNER_FILE
    owner.parent.mkdir(parents=True)
    owner.write_text(json.dumps({"host": socket.gethostname(), "pid": gone.pid, "start": None}))
    lock = tmp_path / locks.LOCK_DIR / "0.output.lock"
    lock.parent.mkdir(parents=True)
    lock.write_text("data/test/runs/run1.nc\n")
    recorded = owner.stat().st_mtime_ns
    os.utime(lock, ns=(recorded + 30_000_000, recorded + 30_000_000))  # 30 ms later: the new run's lock
    assert not locks.clear_stale_lock(tmp_path, log=lambda s: None)
    assert lock.exists()
    os.utime(lock, ns=(recorded - 30_000_000, recorded - 30_000_000))  # the recorded run's own lock
    assert locks.clear_stale_lock(tmp_path, log=lambda s: None) and not lock.exists()


# ------------------------------------------------------------------ 7. schema errors

def test_a_schema_error_is_one_line_with_key_value_and_rule():
    cfg = config.resolve({"scale": "test"}, scales_dir=config.ROOT / "config" / "scales")
    cfg["noise"]["levels"] = ["x"] * 500
    cfg["selection"]["method"] = "fastest"
    with pytest.raises(config.ConfigError) as info:
        config.validate(cfg)
    message = str(info.value)
    assert "\n" not in message and len(message) < 400, message
    assert 'selection.method = "fastest": must be one of racing, exhaustive' in message
    assert 'noise.levels[0] = "x": must be a number >= 0' in message


# Configs the workflow refuses, as given on Snakemake's command line: a list of --config entries, or the text of
# a YAML file given after config/config.yaml with --configfile (a list of levels needs one); what the message names.
BAD_CONFIGS = [
    (["scale=bogus"], ["scale", "bogus"]),
    (["scale=test", "bogus_key=1"], ["bogus_key"]),
    (["scale=test", "evolution={generations: -5}"], ["generations", "-5"]),
    ("noise: {levels: [0.0, -0.1], trials: 10, seed: 1}", ["levels", "-0.1"]),
    ("evolution: {mutation_rate: 1.5}", ["mutation_rate", "1.5"]),
    (["scale=test", "posteval={theta_n: 8, trials_per_duplet: 0, seed: 1}"], ["trials_per_duplet"]),
    # cross-field checks (sbotlab.settings.config.check)
    ("noise: {levels: [0.0, 0.1, 0.1], trials: 10, seed: 1}", ["noise.levels", "0.1"]),
    (["scale=test", "selection={first_generation: 6}"], ["selection.first_generation", "evolution.generations"]),
    (["scale=test", "evolution={population: 90}"], ["evolution.population", "90", "n_parents x"]),
    ("evolution: {mutation_sigma: .inf}", ["evolution.mutation_sigma", "finite"]),
]


def snakemake_config(override) -> dict:
    """The ``config`` Snakemake gives the Snakefile for ``override`` (as in BAD_CONFIGS), merged by Snakemake's own
    functions: config/config.yaml, then the YAML text's file or the --config entries on top."""
    from snakemake.cli import parse_config
    from snakemake.common.configfile import load_configfile
    from snakemake.utils import update_config

    cfg = load_configfile(str(config.ROOT / "config" / "config.yaml"))
    if isinstance(override, str):
        update_config(cfg, io.read_yaml(override))
    else:
        update_config(cfg, parse_config(override))
    return cfg


@pytest.mark.parametrize("override, names", BAD_CONFIGS)
def test_a_bad_config_is_refused_naming_key_and_value(override, names):
    """What the Snakefile runs on Snakemake's config before any job (workflow/rules/common.smk); that it stops
    the workflow there is tested with Snakemake itself (test_workflow.py::test_invalid_config_stops_before_any_job)."""
    with pytest.raises(config.ConfigError) as info:
        config.checked(snakemake_config(override), scales_dir=config.ROOT / "config" / "scales")
    for name in names:
        assert name in str(info.value), f"{name!r} not named in: {info.value}"


def test_the_good_configs_pass():
    for override in (["scale=test"], ["scale=quick", "noise={trials: 65}"], "scale: paper\nnoise: {levels: [0.0, 0.1]}"):
        cfg = config.checked(snakemake_config(override), scales_dir=config.ROOT / "config" / "scales")
        assert cfg["scale"] in ("test", "quick", "paper") and cfg["evolution"]["generations"] >= 1
