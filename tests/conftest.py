"""Shared fixtures.  ``e2e_root`` runs the whole workflow once at the test scale.

Every test that runs Snakemake, or a pipeline command (``python -m sbotlab...``) in a process of
its own, is marked ``slow``, so that ``pytest -m "not slow"`` runs in-process tests only: a test
without the marker that starts one fails (``_pipeline_processes_need_the_slow_marker``).

`make test` runs the suite in parallel test workers (pytest-xdist, ``-n auto --dist
loadgroup``).  ``e2e_root`` is built once for all of them: the first worker that needs
it builds it under a file lock, the others wait and reuse it.  ``pytest_collection_modifyitems`` orders
the tests so that the longest chains (the cluster run, the build) start at once.
"""
from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# The suite's persistent compilation cache, for the tests in this process (sbotlab reads it when first
# imported, which is after this file) and for the processes they start: a second run of the suite, or
# of part of it, loads the kernels the first one compiled.
os.environ.setdefault("SBOTLAB_JAX_CACHE", str(REPO / ".cache" / "jax"))
# The processes the suite starts (a few hundred: builds, jobs, commands) import sbotlab from copies of the
# project; where PYTHONDONTWRITEBYTECODE is set, each would compile its modules from source again (about
# 0.15 CPU-s), so they keep their bytecode (in __pycache__, which git ignores).
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
_RUNNING: dict = {}  # the test being set up or run


def _cpu_seconds() -> float:
    """CPU time of this process and of every child process it has waited for (their children included)."""
    import resource

    me, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + children.ru_utime + children.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """With SBOTLAB_TEST_CPU=FILE, append each test's CPU seconds (set-up, call and tear-down, the processes it
    waited for included) and its id to FILE: where the suite's CPU time goes (docs/testing.md)."""
    log = os.environ.get("SBOTLAB_TEST_CPU")
    start = _cpu_seconds() if log else 0.0
    yield
    if log:
        with open(log, "a") as fh:
            fh.write(f"{_cpu_seconds() - start:.2f}\t{item.nodeid}\n")


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    # before the item's fixtures are made, so that a session fixture (e2e_root) sees the test that needs it
    _RUNNING["item"] = item


def _pipeline_command(args) -> str | None:
    """The module a command line runs with ``-m`` when it is a pipeline command (sbotlab or snakemake)."""
    words = [str(w) for w in ([args] if isinstance(args, (str, os.PathLike)) else args)]
    if len(words) == 1:
        words = words[0].split()
    for flag, module in zip(words, words[1:]):
        if flag == "-m" and module.split(".")[0] in ("sbotlab", "snakemake"):
            return module
    return None


@pytest.fixture(autouse=True)
def _each_test_forgets_the_command_line_it_ran():
    """A test that runs a command in its process (``cli.main``) leaves its command line recorded for every dataset
    the process writes afterwards (``io.set_process_provenance``); the next test starts without it."""
    yield
    from sbotlab.data import io

    io.set_process_provenance(command=None)


@pytest.fixture(autouse=True)
def _pipeline_processes_need_the_slow_marker(request, monkeypatch):
    if request.node.get_closest_marker("slow") is not None:
        return
    popen_init = subprocess.Popen.__init__

    def guarded(self, args, *rest, **kwargs):
        module = _pipeline_command(args)
        if module is not None:
            raise AssertionError(f"{request.node.nodeid} starts 'python -m {module}' in a process of its own "
                                 "but is not marked slow")
        popen_init(self, args, *rest, **kwargs)

    monkeypatch.setattr(subprocess.Popen, "__init__", guarded)


def copy_worktree(dest: Path) -> Path:
    """Copy the project's tracked and untracked-but-not-ignored files to ``dest`` (a clean clone)."""
    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
        cwd=REPO, capture_output=True, check=True,
    ).stdout.decode().split("\0")
    for rel in filter(None, files):
        src = REPO / rel
        if src.is_file():
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)
    return dest


def snakemake(root: Path, *args, timeout=None, check=True):
    """Run snakemake from this interpreter's environment in ``root`` (only in a test marked slow).

    No timeout unless a test names one: a build is slow on a loaded machine, not hung, and CI's own
    limit ends a hung one.  Tests that wait on other processes (locks, kills) name theirs.
    """
    item = _RUNNING.get("item")
    if item is not None and item.get_closest_marker("slow") is None:
        raise AssertionError(f"{item.nodeid} runs snakemake but is not marked slow")
    cmd = [sys.executable, "-m", "snakemake", *args]
    proc = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(
            f"snakemake {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}"
        )
    return proc


def pytest_collection_modifyitems(items):
    """Order for the parallel workers: the SLURM tests (the longest chain), one test that needs the
    test-scale build (so that it starts at once), every test that does not, then the rest of those
    that do: a worker then waits on the build only once no other test is left.  The in-process tests
    of a file are one group (``--dist loadgroup``)."""
    def needs_build(item):  # built_html (test_browser) asks for e2e_root unless given a built book
        return bool({"e2e_root", "built_html"} & set(getattr(item, "fixturenames", ())))

    first = next(filter(needs_build, items), None)

    def rank(item):
        if item.get_closest_marker("slurm") is not None:
            return 0
        if item is first:
            return 1
        return 3 if needs_build(item) else 2

    items.sort(key=rank)  # stable: collection order within each rank
    for item in items:
        # The in-process tests of one file run on one worker: they compile the same kernels, which a worker keeps
        # in memory, where tests spread over the workers would each compile them (measured: about 8 % of the
        # in-process tests' CPU time with an empty compilation cache).
        if item.get_closest_marker("slow") is None and item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.path.name))


@pytest.fixture(scope="session")
def e2e_root(tmp_path_factory) -> Path:
    """A clean copy of the project in which ``snakemake --cores 2 --config scale=test`` has run.

    Shared by every test worker of the session: the folder above the workers' own base
    folders is common to them all.
    """
    shared = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):  # each worker's base folder is one level down
        shared = shared.parent
    root, failed = shared / "e2e" / "sbotlab", shared / "e2e.failed"
    with open(shared / "e2e.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if failed.exists():
            raise AssertionError(f"the test-scale workflow failed in another test worker:\n{failed.read_text()}")
        if not (shared / "e2e.done").exists():
            try:
                snakemake(copy_worktree(root), "--cores", "2", "--config", "scale=test")
            except BaseException as error:
                failed.write_text(str(error))
                raise
            (shared / "e2e.done").write_text(str(root))
    return root


def assert_figure(path, min_px: int = 200) -> None:
    """A written figure holds a picture: a PNG at least ``min_px`` square and not one flat colour, or a PDF with
    a page and its end-of-file marker."""
    path = Path(path)
    if path.suffix == ".pdf":
        data = path.read_bytes()
        assert data.startswith(b"%PDF-") and b"%%EOF" in data[-64:], f"{path} is not a complete PDF"
        assert b"/Type /Page" in data, f"{path} has no page"
        return
    from PIL import Image

    with Image.open(path) as im:
        assert im.format == "PNG", f"{path} is {im.format}, not PNG"
        assert min(im.size) >= min_px, f"{path} is only {im.size[0]} x {im.size[1]} pixels"
        low, high = im.convert("L").getextrema()
    assert low < high, f"{path} is one flat colour"
