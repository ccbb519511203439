"""The workflow on a real SLURM cluster: munged, slurmctld and slurmd on this machine.

tests/slurm/start-cluster.sh starts a one-node cluster (2 CPUs, no accounting
daemon); the workflow then runs at the test scale through profiles/slurm, with
tests/slurm/profile on top (job status from squeue).  Skipped where there is no
sbatch, so `make test` passes on a laptop; CI installs slurm-wlm and munge.

Through SLURM goes the chain of the paper's main result at the test scale: both
evolution runs, their combination, the selection chunks and their merge, the
post-evaluation, the figure job of it (Fig. 4a and the other figures of
``posteval.nc``) and one chapter.  The other stages'
jobs are the same kind of job (one ``python -m sbotlab <command>`` on datasets,
with its rule's runtime and memory); the local run of the whole DAG
(``e2e_root``) builds them, and a dry run checks that every job of the whole DAG
asks for a runtime and memory.  Each SLURM job here costs two Snakemake start-ups
(the job script's and its job step's), about 4 s of CPU on these 2-core machines,
which is why not every job is sent through.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import REPO, copy_worktree, snakemake

SBATCH = shutil.which("sbatch")
on_cluster = [
    pytest.mark.slurm,
    pytest.mark.slow,
    pytest.mark.xdist_group("slurm"),  # one test worker holds the cluster (its daemons and /etc/slurm/slurm.conf)
    pytest.mark.skipif(
        SBATCH is None,
        reason="sbatch not found: the SLURM tests need slurm-wlm and munge (as root: apt-get install slurm-wlm munge)",
    ),
]

SLURM_DIR = REPO / "tests" / "slurm"
PROFILE_ARGS = ("--profile", "profiles/slurm", "--profile", "tests/slurm/profile")
# Evolution, selection and post-evaluation, its figures' job and a chapter that reads it (and the role map,
# which that chapter reads too).
TARGETS = ("data/test/posteval.nc", "figures/test/fig4a.png", "book/_executed/test/posteval.ipynb")
CHAIN = {"evolve", "evolution_combined", "select_chunk", "select_merge", "posteval", "role_map",
         "figures_posteval", "book_notebook"}
SUBMITTED = re.compile(r"Job (\d+) has been submitted with SLURM jobid (\d+) \(log: (.+)\)\.")
RUN_ID = re.compile(r"SLURM run ID: (\S+)")


@pytest.fixture(scope="module")
def slurm_env(tmp_path_factory):
    """Start the single-host cluster; yield the environment that points sbatch & co. at it; stop it."""
    if os.geteuid() != 0:
        pytest.skip("the SLURM test cluster runs its daemons as root; run the tests as root")
    if Path("/etc/slurm/slurm.conf").exists():
        pytest.skip("/etc/slurm/slurm.conf exists: this machine has its own SLURM; the test starts one only where there is none")
    cluster = tmp_path_factory.mktemp("slurm")
    started = subprocess.run([str(SLURM_DIR / "start-cluster.sh"), str(cluster)], capture_output=True, text=True, timeout=180)
    if started.returncode != 0:
        logs = "\n".join(f"--- {p.name}\n{p.read_text()[-2000:]}" for p in sorted((cluster / "log").glob("*")) if p.is_file())
        raise AssertionError(f"start-cluster.sh failed:\n{started.stdout}\n{started.stderr}\n{logs}")
    env = dict(os.environ, SLURM_CONF=str(cluster / "slurm.conf"))
    try:
        yield env
    finally:
        subprocess.run([str(SLURM_DIR / "stop-cluster.sh"), str(cluster)], capture_output=True, timeout=120)


def run_snakemake(root, env, *args, timeout=1800, check=True):
    """Snakemake from this interpreter in ``root`` with ``env`` (the cluster's SLURM_CONF)."""
    proc = subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=root, env=env,
                          capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed ({proc.returncode}):\n"
                             f"{proc.stdout[-4000:]}\n{proc.stderr[-8000:]}")
    return proc


def planned_jobs(root, targets=TARGETS) -> dict[str, dict]:
    """{SLURM comment: {rule, runtime, mem_mb, threads, outputs}} for every job of a local dry run (the rules' own resources)."""
    out = snakemake(root, *targets, "-n", "--cores", "1", "--config", "scale=test", timeout=300).stdout
    jobs = {}
    for block in re.split(r"\n(?=rule \w+:\n)", out):
        head = re.match(r"rule (\w+):\n", block)
        if not head:
            continue
        fields = dict(re.findall(r"^    (\w+): (.*)$", block, re.M))
        resources = dict(item.split("=", 1) for item in fields.get("resources", "").split(", ") if "=" in item)
        wildcards = [item.split("=", 1)[1] for item in fields["wildcards"].split(", ")] if "wildcards" in fields else []
        comment = f"rule_{head.group(1)}" + (f"_wildcards_{'_'.join(wildcards)}" if wildcards else "")
        assert comment not in jobs, f"two planned jobs map to the SLURM comment {comment}"
        jobs[comment] = {"rule": head.group(1), "runtime": int(resources.get("runtime", 0)), "mem_mb": int(resources.get("mem_mb", 0)),
                         "threads": int(fields.get("threads", 1)), "outputs": fields.get("output", "").split(", ")}
    return jobs


def minutes(limit: str) -> int:
    """SLURM's time limit ([D-]HH:MM:SS, MM:SS) in minutes."""
    days, _, hms = limit.rpartition("-")
    parts = [int(p) for p in hms.split(":")]
    while len(parts) < 3:
        parts.insert(0, 0)
    h, m, s = parts
    return int(days or 0) * 1440 + h * 60 + m + (1 if s else 0)


def megabytes(mem: str) -> int:
    value, unit = float(mem[:-1]), mem[-1]
    return int(value * {"M": 1, "G": 1024, "T": 1024 ** 2}[unit])


def slurm_jobs(env, **filters) -> dict[str, dict]:
    """{job id: {comment, minutes, mem_mb, cpus, state}} of the jobs squeue still reports (finished ones too)."""
    args = [f"--{k}={v}" for k, v in filters.items()]
    out = subprocess.run(["squeue", "--states=all", "--noheader", "--format=%i|%k|%l|%m|%C|%T", *args],
                         env=env, capture_output=True, text=True, check=True).stdout
    jobs = {}
    for line in filter(None, out.splitlines()):
        jobid, comment, limit, mem, cpus, state = line.split("|")
        jobs[jobid] = {"comment": comment, "minutes": minutes(limit), "mem_mb": megabytes(mem), "cpus": int(cpus),
                       "state": state}
    return jobs


def digests(root, pattern="data/test/**/*.nc") -> dict[str, str]:
    """{path relative to root: content digest}, by `python -m sbotlab.cli.book digest`."""
    files = sorted(str(p.relative_to(root)) for p in Path(root).glob(pattern))
    assert files, f"no datasets {pattern} under {root}"
    out = subprocess.run([sys.executable, "-m", "sbotlab.cli.book", "digest", *files], cwd=root,
                         capture_output=True, text=True, check=True).stdout
    return {path: digest for digest, path in (line.split(None, 1) for line in out.splitlines())}


def apply(marks):
    def decorate(fn):
        for mark in reversed(marks):
            fn = mark(fn)
        return fn
    return decorate


@pytest.mark.slow
def test_profiles_combine(monkeypatch, tmp_path):
    """profiles/default (read on every run) must not override what profiles/slurm sets for a cluster."""
    from snakemake.cli import parse_args

    monkeypatch.chdir(REPO)
    _, cluster = parse_args(["--profile", "profiles/slurm", "--config", "scale=paper"])
    assert cluster.executor == "slurm" and cluster.jobs == 40
    assert cluster.latency_wait == 60 and cluster.retries == 1 and cluster.rerun_incomplete
    assert not cluster.set_resources, "runtime and memory come from the rules' resources, not the profile"
    _, local = parse_args([])
    assert local.executor is None and local.rerun_incomplete and local.cores == 2
    # The workflow profile's cores also cap each cluster job's threads: no rule may ask for more.
    root = copy_worktree(tmp_path / "sbotlab")
    plan = snakemake(root, "-n", "--cores", "1024", "--config", "scale=paper", timeout=300).stdout
    threads = [int(t) for t in re.findall(r"^    threads: (\d+)$", plan, re.M)]
    assert max(threads, default=1) <= cluster.cores, (
        f"a rule asks for {max(threads)} threads, but profiles/default's cores: {cluster.cores} caps cluster jobs")


@apply(on_cluster)
def test_workflow_through_slurm(slurm_env, request, tmp_path_factory, capsys):
    """Evolution, selection, post-evaluation, a figure job and a chapter job go through sbatch with their
    rule's runtime and memory, and the datasets are bitwise those of the local `--cores 2` run."""
    root = copy_worktree(tmp_path_factory.mktemp("slurm-run") / "sbotlab")
    whole = planned_jobs(root, targets=())
    lacking = sorted(c for c, job in whole.items() if job["rule"] not in ("all", "workflow_config")
                     and not (job["runtime"] > 0 and job["mem_mb"] > 0))
    assert not lacking, f"jobs of the DAG without a runtime and memory for SLURM: {lacking}"
    plan = planned_jobs(root)
    assert {job["rule"] for job in plan.values()} == CHAIN, "the planned SLURM jobs are not the chain to Fig. 4a"
    started = time.monotonic()
    proc = run_snakemake(root, slurm_env, *PROFILE_ARGS, *TARGETS, "--config", "scale=test")
    elapsed = time.monotonic() - started
    log = proc.stderr + proc.stdout
    run_id = RUN_ID.search(log).group(1)
    submitted = SUBMITTED.findall(log)
    # Local rules (the target `all`, writing config.json) run in Snakemake itself; none computes anything.
    local_rules = set(re.findall(r"^localrule (\w+):$", log, re.M))
    assert all(not plan[c]["runtime"] for c in plan if plan[c]["rule"] in local_rules), f"local rules {local_rules}"
    plan = {c: job for c, job in plan.items() if job["rule"] not in local_rules}

    # every planned job was submitted once, as its own SLURM job
    jobs = slurm_jobs(slurm_env, name=run_id)
    assert len(submitted) == len(plan), f"{len(submitted)} sbatch submissions for {len(plan)} planned jobs"
    assert sorted(jobid for _, jobid, _ in submitted) == sorted(jobs), "submissions and squeue's jobs differ"
    assert sorted(job["comment"] for job in jobs.values()) == sorted(plan), "not one SLURM job per planned job"
    # ... with the runtime and memory of its rule's resources, and it completed
    for jobid, job in jobs.items():
        want = plan[job["comment"]]
        assert (job["minutes"], job["mem_mb"], job["cpus"]) == (want["runtime"], want["mem_mb"], want["threads"]), (
            f"SLURM job {jobid} ({job['comment']}) asked for {job['minutes']} min, {job['mem_mb']} MB, {job['cpus']} CPUs; "
            f"rule {want['rule']} says runtime={want['runtime']}, mem_mb={want['mem_mb']}, threads={want['threads']}")
        assert job["state"] == "COMPLETED", f"SLURM job {jobid} ({job['comment']}) is {job['state']}"
    # each job's SLURM log is where docs/cluster.md says
    for _, jobid, path in submitted:
        assert Path(path).is_file() and Path(path).is_relative_to(root / ".snakemake" / "slurm_logs"), path

    # the same datasets as the local run, bit for bit (the local run may still be building in another
    # test worker: asked for only now, it ran beside the SLURM run)
    e2e_root = request.getfixturevalue("e2e_root")
    local, cluster = digests(e2e_root), digests(root)
    made = {out for job in plan.values() for out in job["outputs"] if out.endswith(".nc")}
    assert {"data/test/evolution.nc", "data/test/selection.nc", "data/test/posteval.nc"} <= made
    # the planned datasets and the evolution runs' checkpoints, nothing else, and each one the local run made too
    checkpoints = {path for path in cluster if path.startswith("data/test/checkpoints/")}
    assert len(checkpoints) == 2 and set(cluster) == made | checkpoints, (sorted(made ^ set(cluster)), sorted(checkpoints))
    assert set(cluster) <= set(local), sorted(set(cluster) - set(local))
    differ = [path for path in cluster if cluster[path] != local[path]]
    assert not differ, f"datasets differ between the SLURM run and the local --cores 2 run: {differ}"

    rules = sorted({job["rule"] for job in plan.values()})
    with capsys.disabled():
        print(f"\nSLURM: evolution, selection, post-evaluation, a figure and a chapter completed through SLURM in {elapsed:.0f} s: "
              f"{len(submitted)} jobs submitted "
              f"({len(rules)} rules; {len(local_rules)} local: {', '.join(sorted(local_rules))}), all COMPLETED; "
              f"{len(cluster)} datasets bitwise equal to the local --cores 2 run")


@apply(on_cluster)
def test_cancelled_evolution_resumes(slurm_env, request, tmp_path_factory):
    """An evolution job cancelled with scancel after its first checkpoint is resubmitted on the rerun,
    resumes from the checkpoint, and gives the same run as an uninterrupted one."""
    root = copy_worktree(tmp_path_factory.mktemp("slurm-cancel") / "sbotlab")
    target = "data/test/runs/run1.nc"
    checkpoints = root / "data/test/checkpoints"  # run1-<settings tag>.nc
    args = (target, *PROFILE_ARGS, "--retries", "0", "--config", "scale=test")
    # Each checkpoint write holds 20 s before its rename: the job is still running when the first
    # checkpoint (generation 2 of 6) appears, and the next one cannot land before the cancel.
    env = dict(slurm_env, SBOTLAB_TEST_CHECKPOINT_DELAY="20")
    first_log = root / "first-attempt.log"
    with open(first_log, "w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "snakemake", *args], cwd=root, env=env,
                                stdout=out, stderr=subprocess.STDOUT, text=True)
        try:
            deadline = time.monotonic() + 600
            while not list(checkpoints.glob("run1-*.nc")):
                assert proc.poll() is None, f"snakemake ended before the first checkpoint:\n{first_log.read_text()[-6000:]}"
                assert time.monotonic() < deadline, "no checkpoint after 600 s"
                time.sleep(0.2)
            (_, cancelled, _), = SUBMITTED.findall(first_log.read_text())
            assert slurm_jobs(slurm_env, jobs=cancelled)[cancelled]["state"] == "RUNNING"
            subprocess.run(["scancel", cancelled], env=slurm_env, check=True)
            rc = proc.wait(timeout=600)
        finally:
            if proc.poll() is None:
                proc.kill()
    text = first_log.read_text()
    assert rc != 0, f"snakemake did not notice the cancelled job:\n{text[-6000:]}"
    assert "CANCELLED" in text
    assert slurm_jobs(slurm_env, jobs=cancelled)[cancelled]["state"] == "CANCELLED"
    (checkpoint,) = checkpoints.glob("run1-*.nc")
    assert not (root / target).exists()

    rerun = run_snakemake(root, slurm_env, *args)
    (_, resubmitted, _), = SUBMITTED.findall(rerun.stderr + rerun.stdout)
    assert resubmitted != cancelled
    job = slurm_jobs(slurm_env, jobs=resubmitted)[resubmitted]
    assert (job["comment"], job["state"]) == ("rule_evolve_wildcards_1", "COMPLETED")
    run_log = (root / "logs/test/evolve/run1.log").read_text()
    resumed = re.search(r"resuming seed 1 from (\S+) at generation (\d+)", run_log)
    assert resumed, f"the rerun did not resume from the checkpoint:\n{run_log}"
    assert (resumed.group(1), int(resumed.group(2))) == (str(checkpoint.relative_to(root)), 2)
    assert "generation 1/6" not in run_log and "generation 3/6" in run_log
    # the interrupted run equals the uninterrupted one of the local run, bit for bit
    assert digests(root, target) == digests(request.getfixturevalue("e2e_root"), target)
