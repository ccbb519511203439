"""Dataset I/O: atomic netCDF writes with provenance, and loud reads."""
from __future__ import annotations

import json
import os
import subprocess
import tempfile
from datetime import datetime, timezone
from pathlib import Path

import xarray as xr

from . import __version__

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


def provenance(config=None, seed=None) -> dict:
    """Attributes every sbotlab dataset carries."""
    attrs = {
        "sbotlab_version": __version__,
        "git_commit": git_commit(),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "config": json.dumps(config if config is not None else {}, sort_keys=True, default=str),
    }
    if seed is not None:
        attrs["seed"] = int(seed)
    return attrs


def atomic_path(path: str | os.PathLike):
    """A temporary path in the same folder, to be renamed onto ``path`` when complete."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    return Path(tmp)


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def commit_atomic(tmp: Path, path: str | os.PathLike) -> None:
    """fsync ``tmp``, give it normal permissions (mkstemp makes it owner-only), rename it onto ``path``."""
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.chmod(tmp, _default_mode())
    os.replace(tmp, path)


def write_dataset(ds: xr.Dataset, path, config=None, seed=None, extra_attrs=None, before_commit=None,
                  contract=None) -> Path:
    """Write ``ds`` to ``path`` as netCDF (h5netcdf) atomically, adding provenance attributes.

    Nothing is ever left half-written under ``path``: the data goes to a
    temporary file in the same folder, which is renamed when complete.  With
    a ``contract`` (``sbotlab.contracts``) the dataset, provenance included,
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
    tmp = atomic_path(path)
    try:
        ds.to_netcdf(tmp, engine=ENGINE)
        if before_commit is not None:
            before_commit(tmp)
        commit_atomic(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_bytes_atomic(data: bytes, path) -> Path:
    path = Path(path)
    tmp = atomic_path(path)
    try:
        tmp.write_bytes(data)
        commit_atomic(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


class DatasetError(ValueError):
    """A dataset is missing, unreadable or lacks what the caller needs."""


def open_dataset(path, required=(), load=True) -> xr.Dataset:
    """Open a sbotlab dataset; raise DatasetError naming the file if it is missing, corrupt or incomplete."""
    path = Path(path)
    if not path.exists():
        raise DatasetError(f"dataset not found: {path}")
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
