"""Dataset I/O: atomic netCDF writes with provenance, and loud reads."""
from __future__ import annotations

import glob
import json
import os
import socket
import subprocess
import tempfile
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING

from sbotlab import __version__

if TYPE_CHECKING:  # imported where a dataset is read: the workflow's own files are written without xarray
    import xarray as xr

ENGINE = "h5netcdf"


def git_commit(cwd: str | os.PathLike | None = None) -> str:
    """The commit of the source tree, with '-dirty' if it has uncommitted changes; 'unknown' outside git."""
    cwd = cwd or Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, check=True, timeout=10
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=cwd, capture_output=True, text=True, check=True, timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")


# What this process was started with, recorded in every dataset it writes:
# ``command`` (the command line, set by ``sbotlab.cli``) and ``world`` (the
# ``--world`` overrides, set by ``sbotlab.engine.evaluate.use_world``; absent for
# the default world, so default datasets keep their digests).
_PROCESS_PROVENANCE: dict[str, str] = {}


def set_process_provenance(**attrs) -> None:
    """Record (a str) or forget (None) attributes that every dataset this process writes carries."""
    for name, value in attrs.items():
        if value is None:
            _PROCESS_PROVENANCE.pop(name, None)
        else:
            _PROCESS_PROVENANCE[name] = str(value)


def provenance(config=None, seed=None) -> dict:
    """Attributes every sbotlab dataset carries."""
    attrs = {
        "sbotlab_version": __version__,
        "git_commit": git_commit(),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "config": json.dumps(config if config is not None else {}, sort_keys=True, default=str),
        **_PROCESS_PROVENANCE,
    }
    if seed is not None:
        attrs["seed"] = int(seed)
    return attrs


class WriteError(OSError):
    """An output that could not be written (no space, no permission, a vanished folder).

    Its message names the final output, never the temporary file, and the
    reason; nothing is left under either name.
    """


def _writer_tag() -> str:
    # Who writes a temporary file, in its name: a later writer removes it only once that process is gone.
    return f"{os.getpid()}@{socket.gethostname()}"


def _is_stale(tmp: Path, final: Path) -> bool:
    """True if temporary file ``tmp`` of ``final`` was left by a process of this machine that is gone."""
    middle = tmp.name[len(final.name) + 2:-len(".tmp")]  # .NAME.<pid>@<host>.<random>.tmp
    writer, _, _ = middle.rpartition(".")
    pid, at, host = writer.partition("@")
    if not at or not pid.isdigit():
        return True  # an older sbotlab's name, without its writer: no process of this version holds it
    if host != socket.gethostname():
        return False  # a job on another node of a shared file system may still be writing it
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def remove_stale_temporaries(path) -> list[Path]:
    """Remove the temporary files of ``path`` that writers killed earlier left behind; the paths removed."""
    path = Path(path)
    removed = []
    for tmp in path.parent.glob(f".{glob.escape(path.name)}.*.tmp"):
        if _is_stale(tmp, path):
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def write_bytes_atomic(data, path, before_commit=None) -> Path:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, fsynced, then renamed.

    Any failure (no space, no permission, the folder gone) is a WriteError
    naming ``path`` and the reason; the temporary file is removed and an
    earlier ``path`` stays as it was.  ``before_commit(tmp)`` runs just before
    the rename (a test hook).
    """
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(path)
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.{_writer_tag()}.", suffix=".tmp", dir=path.parent)
        tmp = Path(name)
        try:
            view = memoryview(data).cast("B")
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
            os.fchmod(fd, _default_mode())  # mkstemp makes it owner-only
        finally:
            os.close(fd)
        if before_commit is not None:
            before_commit(tmp)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise WriteError(exc.errno, f"cannot write {path}: {exc.strerror or exc}") from exc
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
    return path


def write_dataset(ds: xr.Dataset, path, config=None, seed=None, extra_attrs=None, before_commit=None,
                  contract=None) -> Path:
    """Write ``ds`` to ``path`` as netCDF (h5netcdf) atomically, adding provenance attributes.

    Nothing is ever left half-written under ``path``: the dataset is
    serialised in memory (HDF5 then never meets a full disk, which it does
    not survive) and the bytes are written by :func:`write_bytes_atomic`.  With
    a ``contract`` (``sbotlab.data.contracts``) the dataset, provenance included,
    is checked first: one that breaks it raises ContractError and no file is
    written.
    """
    path = Path(path)
    ds = ds.copy()
    ds.attrs.update(provenance(config, seed))
    if extra_attrs:
        ds.attrs.update(extra_attrs)
    if contract is not None:
        contract.validate(ds, f"the dataset to be written to {path}")
    return write_bytes_atomic(ds.to_netcdf(engine=ENGINE), path, before_commit=before_commit)


def read_yaml(source):
    """YAML text (or an open file) as Python values: ``yaml.safe_load``, with PyYAML's C parser where it is
    built in.  Every Snakemake process reads the config, its schema and each chapter's front matter; the
    C parser reads them about ten times faster, into the same values (tests/test_stages.py)."""
    import yaml

    return yaml.load(source, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


class DatasetError(ValueError):
    """A dataset is missing, unreadable or lacks what the caller needs."""


def open_dataset(path, required=(), load=True) -> xr.Dataset:
    """Open a sbotlab dataset; raise DatasetError naming the file if it is missing, corrupt or incomplete."""
    path = Path(path)
    if not path.exists():
        raise DatasetError(f"dataset not found: {path}")
    import xarray as xr

    try:
        ds = xr.open_dataset(path, engine=ENGINE)
        if load:
            ds = ds.load()
            ds.close()
    except Exception as exc:  # h5py / h5netcdf raise many types for a damaged file
        raise DatasetError(f"cannot read dataset {path}: {exc}") from exc
    missing = [name for name in required if name not in ds.variables]
    if missing:
        raise DatasetError(f"dataset {path} lacks required variables: {', '.join(missing)}")
    return ds


def dataset_config(ds: xr.Dataset) -> dict:
    """The config a dataset was made with (its 'config' attribute, parsed)."""
    return json.loads(ds.attrs.get("config", "{}"))


# --------------------------------------------------------------------------- content digests

# Attributes that legitimately differ between two runs of the same workflow on
# the same inputs: when and from which commit a file was made, and how long its
# computation took on which machine.  The one list the digest leaves out.
VOLATILE_ATTRS = (
    "created", "git_commit", "sbotlab_version",  # provenance()
    "command",  # provenance(): the command line names this run's paths
    "machine", "eval_seconds", "seconds_per_member", "seconds_per_trial",  # selection timing
    "paper_scale_estimate_core_hours",
)


def dataset_digest(path, ignore_attrs=()) -> str:
    """SHA-256 of a dataset's content: every variable's name, dims, dtype, shape, values and attributes.

    The attributes in VOLATILE_ATTRS are left out, so two runs of the same
    workflow on the same inputs give the same digest exactly when their data
    and every other attribute are bitwise identical.  ``ignore_attrs`` leaves
    out more dataset attributes, e.g. ``("config",)`` to compare the data of
    two builds whose configs differ in an unrelated section.  DatasetError for
    a missing or unreadable file.
    """
    import hashlib

    import numpy as np

    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"dataset not found: {path}")
    h = hashlib.sha256()

    def attrs(a, skip=VOLATILE_ATTRS):
        return json.dumps({k: v for k, v in a.items() if k not in skip}, sort_keys=True, default=str)

    import xarray as xr

    try:
        with xr.open_dataset(path, engine=ENGINE, decode_cf=False, decode_times=False) as ds:
            h.update(attrs(ds.attrs, (*VOLATILE_ATTRS, *ignore_attrs)).encode())
            for name in sorted(map(str, ds.variables)):
                var = ds.variables[name]
                values = np.ascontiguousarray(var.values)
                h.update(f"{name}|{var.dims}|{values.dtype.str}|{values.shape}|{attrs(var.attrs)}".encode())
                if values.dtype.kind == "O":
                    h.update(json.dumps(values.tolist(), default=str).encode())
                else:
                    h.update(values.tobytes())
    except Exception as exc:  # h5py / h5netcdf raise many types for a damaged or foreign file
        raise DatasetError(f"cannot read dataset {path}: {exc}") from exc
    return h.hexdigest()


def digests(paths, ignore_attrs=()) -> dict[str, str]:
    """{path: dataset_digest(path, ignore_attrs)} for each path, sorted by path."""
    return {str(p): dataset_digest(p, ignore_attrs) for p in sorted(map(str, paths))}
