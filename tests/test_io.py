import json
import os

import numpy as np
import pytest
import xarray as xr

from sbotlab import __version__
from sbotlab.data import io


def test_write_dataset_adds_provenance_and_is_readable(tmp_path):
    path = io.write_dataset(xr.Dataset({"a": ("x", np.arange(3))}), tmp_path / "sub" / "d.nc",
                            config={"scale": "test"}, seed=7)
    ds = io.open_dataset(path, required=("a",))
    assert ds.attrs["sbotlab_version"] == __version__
    assert json.loads(ds.attrs["config"]) == {"scale": "test"}
    assert ds.attrs["seed"] == 7
    assert ds.attrs["git_commit"]
    assert oct(os.stat(path).st_mode & 0o777) != oct(0o600)  # not left owner-only by mkstemp
    assert not list(tmp_path.rglob("*.tmp"))


def test_failed_write_leaves_nothing_under_the_final_name(tmp_path):
    class Boom(Exception):
        pass

    def explode(tmp):
        raise Boom()

    target = tmp_path / "d.nc"
    with pytest.raises(Boom):
        io.write_dataset(xr.Dataset({"a": ("x", [1])}), target, before_commit=explode)
    assert not target.exists()
    assert not list(tmp_path.glob("*.tmp"))


def test_open_dataset_errors_name_the_file(tmp_path):
    with pytest.raises(io.DatasetError, match="missing.nc"):
        io.open_dataset(tmp_path / "missing.nc")
    bad = tmp_path / "corrupt.nc"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"garbage" * 20)
    with pytest.raises(io.DatasetError, match="corrupt.nc"):
        io.open_dataset(bad)
    ok = io.write_dataset(xr.Dataset({"a": ("x", [1])}), tmp_path / "ok.nc")
    with pytest.raises(io.DatasetError, match="ok.nc.*lacks required variables: b"):
        io.open_dataset(ok, required=("a", "b"))


def test_cli_reports_a_missing_input_naming_the_file(tmp_path, capsys):
    from sbotlab import cli

    missing = tmp_path / "selection.nc"
    code = cli.main(["noise-sweep", "--selection", str(missing), "--out", str(tmp_path / "n.nc"),
                     "--levels", "0", "1", "--trials", "4", "--seed", "1"])
    err = capsys.readouterr().err
    assert code == 1
    assert "sbotlab noise-sweep: error:" in err and str(missing) in err
