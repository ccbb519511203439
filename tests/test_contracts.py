"""Dataset contracts: the real datasets meet them, broken ones fail loudly, writers refuse to break them."""
from __future__ import annotations

import numpy as np
import pytest

from sbotlab.data import contracts, io


def _dims(contract):
    return {d for spec in contract.variables.values() for d in spec.dims}


@pytest.mark.parametrize("name", sorted(contracts.CONTRACTS))
def test_a_dataset_built_from_a_contract_meets_it_after_a_write_and_a_read(name, tmp_path):
    contract = contracts.CONTRACTS[name]
    ds = contract.build(other_sizes=2)
    assert set(ds.variables) == {n for n, s in contract.variables.items() if not s.optional}
    path = io.write_dataset(ds, tmp_path / "d.nc", contract=contract)
    back = contract.load(path)  # the dtypes survive netCDF: text, bool, int8 ...
    for var_name in back.variables:
        assert back[var_name].dims == contract.variables[var_name].dims


def test_contract_for_names_the_dataset_from_its_path(tmp_path):
    for rel, name in [("runs/run3.nc", "run"), ("checkpoints/run3-77c2f10474.nc", "checkpoint"),
                      ("evolution.nc", "evolution"), ("selection/chunk0.nc", "selection_chunk"),
                      ("selection.nc", "selection"), ("variants/quantised/phases.nc", "phases"),
                      ("variants_summary.nc", "variants_summary")]:
        assert contracts.contract_for(f"data/test/{rel}").name == name
    with pytest.raises(contracts.ContractError, match="no dataset contract for data/test/other.nc"):
        contracts.contract_for("data/test/other.nc")


def _without_attr(ds, name):
    ds = ds.copy()
    del ds.attrs[name]
    return ds


def _posteval(**values):
    return contracts.POSTEVAL.build(sizes={"duplet": 3, "trial": 4}, **values)


@pytest.mark.parametrize("breaks, message", [
    (lambda ds: ds.drop_vars("success"), "missing data variable 'success'"),
    (lambda ds: ds.drop_vars("symmetric"), "missing coordinate 'symmetric'"),
    (lambda ds: ds.reset_coords("symmetric"), "'symmetric' should be a coordinate"),
    (lambda ds: ds.assign(fitness=ds.fitness.T), r"'fitness' has dims \('trial', 'duplet'\), expected \('duplet', 'trial'\)"),
    (lambda ds: ds.assign(fitness=ds.fitness.astype(np.float32)), "'fitness' has dtype float32, expected float64"),
    (lambda ds: ds.assign(gripper=ds.gripper.astype(np.int64)), "'gripper' has dtype int64, expected int8"),
    (lambda ds: ds.assign(d_rr=ds.d_rr.assign_attrs(units="m")), "'d_rr' has units 'm', expected 'cm'"),
    (lambda ds: ds.assign(extra=ds.fitness), "variables not in the contract: extra"),
    (lambda ds: _without_attr(ds, "theta_n"), "missing attribute 'theta_n'"),
    (lambda ds: ds.assign_attrs(theta_n="eight"), "attribute 'theta_n' = 'eight' is not of kind int"),
    (lambda ds: ds.assign_attrs(unplanned=1), "attribute 'unplanned' is not in the contract"),
])
def test_a_broken_dataset_fails_naming_the_file_and_what_is_wrong(breaks, message, tmp_path):
    path = tmp_path / "posteval.nc"
    broken = breaks(_posteval())
    broken.to_netcdf(path, engine=io.ENGINE)
    with pytest.raises(io.DatasetError, match=rf"dataset {path} does not meet the posteval dataset contract.*{message}"):
        contracts.load_posteval(path)
    with pytest.raises(contracts.ContractError, match=message):
        contracts.load(path)  # the path names the contract


def test_every_problem_is_reported_at_once():
    ds = _posteval().drop_vars(["success", "gripper"]).assign_attrs(seed="x")
    problems = contracts.POSTEVAL.problems(ds)
    assert "missing data variable 'success'" in problems and "missing data variable 'gripper'" in problems
    assert any("'seed'" in p for p in problems)


def test_a_writer_cannot_write_a_dataset_that_breaks_its_contract(tmp_path):
    path = tmp_path / "posteval.nc"
    with pytest.raises(contracts.ContractError, match=f"the dataset to be written to {path} does not meet.*'success'"):
        io.write_dataset(_posteval().drop_vars("success"), path, contract=contracts.POSTEVAL)
    assert list(tmp_path.iterdir()) == []  # no file under its final name, no temporary left behind
    io.write_dataset(_posteval(), path, contract=contracts.POSTEVAL)
    assert contracts.load_posteval(path).sizes == {"duplet": 3, "trial": 4}


def test_optional_variables_may_be_absent_but_must_be_right_when_present():
    spec = contracts.NOISE_SWEEP
    ds = spec.build(other_sizes=2)
    assert "sym0_n_trials" not in ds and spec.problems(ds) == []
    ds["sym0_n_trials"] = ((), np.float64(3.0))
    assert spec.problems(ds) == ["'sym0_n_trials' has dtype float64, expected int64"]


def test_build_casts_to_the_contract_and_checks_shapes():
    ds = _posteval(success=np.ones((3, 4), int), end_step=np.full((3, 4), 7))
    assert ds.success.dtype == bool and ds.end_step.dtype == np.int32
    with pytest.raises(ValueError, match="dimension 'trial' of size 5, elsewhere 4"):
        _posteval(success=np.ones((3, 5)))
    with pytest.raises(ValueError, match="no variable nonsense"):
        _posteval(nonsense=1)
    with pytest.raises(ValueError, match="give the size of"):
        contracts.POSTEVAL.build()


def test_chosen_genotype_needs_a_whole_controller():
    sel = contracts.SELECTION.build(other_sizes=1)
    with pytest.raises(contracts.ContractError, match=r"sel.nc: chosen_genotype has shape \(1,\)"):
        contracts.chosen_genotype(sel, "sel.nc")


@pytest.mark.slow
def test_every_dataset_of_the_test_scale_meets_its_contract(e2e_root):
    data = e2e_root / "data" / "test"
    paths = sorted(data.rglob("*.nc"))
    met = {contracts.contract_for(p).name for p in paths if contracts.load(p, load=False) is not None}
    assert met == set(contracts.CONTRACTS), f"no test-scale dataset for {set(contracts.CONTRACTS) - met}"
