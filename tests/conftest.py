"""Shared fixtures.  ``e2e_root`` runs the whole workflow once at the test scale.

Every test that runs Snakemake is marked ``slow`` (``pytest -m "not slow"`` skips them all):
``snakemake()`` refuses to run inside a test without the marker.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
_RUNNING: dict = {}  # the test being set up or run


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    # before the item's fixtures are made, so that a session fixture (e2e_root) sees the test that needs it
    _RUNNING["item"] = item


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


def snakemake(root: Path, *args, timeout=900, check=True):
    """Run snakemake from this interpreter's environment in ``root`` (only in a test marked slow)."""
    item = _RUNNING.get("item")
    if item is not None and item.get_closest_marker("slow") is None:
        raise AssertionError(f"{item.nodeid} runs snakemake but is not marked slow")
    env = dict(os.environ)
    env.setdefault("SBOTLAB_JAX_CACHE", str(REPO / ".cache" / "jax"))
    cmd = [sys.executable, "-m", "snakemake", *args]
    proc = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=timeout, env=env)
    if check and proc.returncode != 0:
        raise AssertionError(
            f"snakemake {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}"
        )
    return proc


@pytest.fixture(scope="session")
def e2e_root(tmp_path_factory) -> Path:
    """A clean copy of the project in which ``snakemake --cores 2 --config scale=test`` has run."""
    root = copy_worktree(tmp_path_factory.mktemp("e2e") / "sbotlab")
    snakemake(root, "--cores", "2", "--config", "scale=test")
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
