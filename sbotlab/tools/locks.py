"""Snakemake's working-directory lock, and the stale one a killed snakemake leaves behind.

Snakemake locks the files of a run in ``.snakemake/locks/`` and removes the
lock when it exits, but not when it is killed (SIGKILL, a closed terminal,
an out-of-memory kill): every later run then stops with "Directory cannot be
locked" until someone runs ``snakemake --unlock``.  sbotlab's workflow records
which process holds the lock (:func:`record_owner`, from ``onstart``) and,
when a later snakemake on the same machine finds a lock whose owner is gone
(:func:`clear_stale_lock`, while the Snakefile is parsed), removes it and says
so.  A lock whose owner is alive, runs on another machine, or is unknown is
left alone, so two live runs still cannot write the same files.

Standard library only: this runs while Snakemake parses the Snakefile.
"""
from __future__ import annotations

import json
import os
import socket
from pathlib import Path

LOCK_DIR = Path(".snakemake") / "locks"
OWNER_FILE = Path(".snakemake") / "sbotlab-lock-owner.json"


def _start_time(pid: int) -> str | None:
    """The kernel's start time of process ``pid`` (tells a reused PID apart), None where unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]  # field 22, counted after the command name


def _alive(pid: int, start: str | None) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return start is None or _start_time(pid) in (None, start)


def record_owner(workdir=".") -> None:
    """Note this process (the snakemake that now holds the lock) as the lock's owner."""
    pid = os.getpid()
    owner = {"host": socket.gethostname(), "pid": pid, "start": _start_time(pid)}
    path = Path(workdir) / OWNER_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(owner))
    os.replace(tmp, path)


def clear_stale_lock(workdir=".", log=print) -> bool:
    """Remove the lock if its recorded owner ran on this machine and is gone; True if removed."""
    locks = sorted((Path(workdir) / LOCK_DIR).glob("*.lock"))
    owner_path = Path(workdir) / OWNER_FILE
    if not locks or not owner_path.exists():
        return False
    try:
        # Snakemake makes its lock a moment before ``onstart`` records the owner: a lock newer than the
        # record belongs to a run whose owner is not recorded yet, not to the (gone) owner of the record.
        if max(lock.stat().st_mtime_ns for lock in locks) > owner_path.stat().st_mtime_ns:
            return False
        owner = json.loads(owner_path.read_text())
        host, pid, start = owner["host"], int(owner["pid"]), owner.get("start")
    except (OSError, ValueError, KeyError, TypeError):
        return False
    if host != socket.gethostname() or pid == os.getpid() or _alive(pid, start):
        return False
    for lock in locks:
        lock.unlink(missing_ok=True)
    log(f"sbotlab: removed the lock left by snakemake process {pid} on {host}, which is no longer running")
    return True
