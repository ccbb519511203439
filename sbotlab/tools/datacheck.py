"""Damaged datasets: find them, and say the one command that rebuilds each.

``sbotlab check data/<scale>`` reads every dataset under the folder against
its contract (``sbotlab.data.contracts.contract_for``) and lists those that are
unreadable (truncated, not netCDF) or break their contract, each with its
rebuild command; exit status 1 if there is one.

The workflow runs :func:`workflow_stop` while the Snakefile is parsed, before
it plans a job: a damaged dataset stops it there, naming the file and the
command, so no job reads it and Snakemake deletes nothing.  That check opens
each file lazily (is it readable netCDF? a stale contract is left to the job
that reruns it) and remembers the size and modification time of the files it
found sound, so a run in which no dataset changed reads none.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from sbotlab.settings.config import SCALES

CACHE = Path(".snakemake") / "sbotlab-sound-datasets.json"


def datasets(folder) -> list[Path]:
    """Every dataset under ``folder`` (temporary files of writes in progress left out)."""
    return sorted(p for p in Path(folder).rglob("*.nc") if not p.name.startswith("."))


def rebuild_command(path) -> str:
    """The command that rebuilds dataset ``path`` of ``data/<scale>/``: delete it, then a plain run makes it again."""
    parts = Path(path).parts
    scale = next((p for p in parts if p in SCALES), None)
    run = f"snakemake --config scale={scale}" if scale else "snakemake"
    return f"rm {path} && {run}"


def problem(path, load: bool = True, contract: bool = True) -> str | None:
    """Why dataset ``path`` is damaged (unreadable, or breaks its contract); None if it is sound.

    A file no contract names, or any file with ``contract=False``, is checked for readability only.
    """
    from sbotlab.data import contracts, io

    try:
        contract = contracts.contract_for(path) if contract else None
    except contracts.ContractError:
        contract = None
    try:
        ds = io.open_dataset(path, load=load)
        try:
            if contract is not None:
                contract.validate(ds, f"dataset {path}")
        finally:
            ds.close()
    except io.DatasetError as exc:
        return str(exc)
    return None


def damaged(folder, load: bool = True, cache=None, contract: bool = True) -> list[tuple[Path, str]]:
    """(path, why) of every damaged dataset under ``folder``.

    ``cache``: a JSON file of the datasets found sound, by size and
    modification time; those unchanged since are not read again, and the
    file is updated.
    """
    from sbotlab.data import io

    sound = _read_cache(cache)
    found, now_sound = [], {}
    for path in datasets(folder):
        try:
            st = path.stat()
        except FileNotFoundError:  # replaced or removed meanwhile
            continue
        stamp = [st.st_size, st.st_mtime_ns]
        if sound.get(str(path)) == stamp:
            now_sound[str(path)] = stamp
            continue
        why = problem(path, load=load, contract=contract)
        if why is None:
            now_sound[str(path)] = stamp
        else:
            found.append((path, why))
    if cache is not None and now_sound != sound:
        try:
            io.write_bytes_atomic(json.dumps(now_sound, sort_keys=True).encode(), cache)
        except OSError:
            pass  # only a cache: the next run reads the datasets again
    return found


def _read_cache(cache) -> dict:
    if cache is None:
        return {}
    try:
        loaded = json.loads(Path(cache).read_text())
    except (OSError, ValueError):
        return {}
    return loaded if isinstance(loaded, dict) else {}


def report(found) -> str:
    """Two lines per damaged dataset: the file and what is wrong, then its rebuild command."""
    return "\n".join(f"damaged: {path}: {why}\n  rebuild: {rebuild_command(path)}" for path, why in found)


def workflow_stop(folder, workdir=".") -> str | None:
    """The message that stops the workflow before any job if a dataset under ``folder`` is damaged; else None."""
    if not Path(folder).is_dir():
        return None
    # Readability only: a sound dataset of an older contract is the output of a job Snakemake reruns anyway.
    found = damaged(folder, load=False, cache=Path(workdir) / CACHE, contract=False)
    if not found:
        return None
    return (f"sbotlab: {len(found)} damaged dataset(s) under {folder}; nothing was run or deleted. "
            "Rebuild each with the command given:\n" + report(found))


# ---------------------------------------------------------------- CLI


def check_arguments(p):
    p.add_argument("folders", nargs="+", metavar="FOLDER", help="a data folder, e.g. data/quick")
    return _check_cli


def _check_cli(args) -> int:
    from sbotlab.data.io import DatasetError

    missing = [f for f in args.folders if not os.path.isdir(f)]
    if missing:
        raise DatasetError(f"not a folder: {', '.join(missing)}")
    found = [item for folder in args.folders for item in damaged(folder)]
    checked = sum(len(datasets(folder)) for folder in args.folders)
    if found:
        print(report(found))
        print(f"{len(found)} of {checked} dataset(s) damaged")
        return 1
    print(f"all {checked} dataset(s) sound")
    return 0
