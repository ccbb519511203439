"""Shared fixtures.  ``e2e_root`` runs the whole workflow once at the test scale."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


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
    """Run snakemake from this interpreter's environment in ``root``."""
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
