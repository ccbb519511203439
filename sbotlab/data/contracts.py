"""Dataset contracts: what each dataset the workflow writes under ``data/<scale>/`` holds.

One :class:`Contract` per dataset names its coordinates and data variables
(dims, dtype, units) and its attributes (name and kind).  Writers check a
dataset against its contract before the atomic write
(``io.write_dataset(ds, path, contract=SELECTION)``), readers open datasets
with the typed loaders (``load_selection(path)`` and the others below), and
test fixtures are made with :meth:`Contract.build`, so the writers, the
readers and the fixtures cannot drift apart: a changed dataset is a visible
diff in this file.

A dataset meets its contract when

* every variable the contract names is there, as a coordinate or a data
  variable as the contract says, with exactly its dims and dtype (text: any
  string dtype) and, where the contract gives units, that ``units``
  attribute; an optional variable may be absent;
* every attribute the contract names is there with its kind (``int``,
  ``float``, ``str``, ``ints``: an integer or an array of them); an optional
  attribute may be absent;
* it holds no variable and no attribute the contract does not name.

The variants' folders (``data/<scale>/variants/<name>/``) hold the same
datasets under the same contracts.
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from fnmatch import fnmatch
from pathlib import Path
from typing import TYPE_CHECKING, Mapping

import numpy as np

from sbotlab.data.genotype import GENOTYPE_LENGTH
from sbotlab.data.io import DatasetError, open_dataset

if TYPE_CHECKING:  # xarray is imported where a dataset is opened or made: the figure table is read without it
    import xarray as xr

TEXT = "str"  # the dtype of a text variable: stored as any string dtype (fixed-width or object)


class ContractError(DatasetError):
    """A dataset that does not hold what its contract says."""


@dataclass(frozen=True)
class Var:
    """One variable: its dims (in order), dtype (a NumPy dtype name, or TEXT) and units (None: not checked)."""

    dims: tuple[str, ...]
    dtype: str
    units: str | None = None
    optional: bool = False  # absent in some datasets (the contract's comment says when)


def var(dims: str, dtype: str, units: str | None = None, optional: bool = False) -> Var:
    """A :class:`Var` with its dims written as one space-separated string ("" for a scalar)."""
    return Var(tuple(dims.split()), dtype, units, optional)


def _is_int(v) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def _is_ints(v) -> bool:
    # netCDF reads a one-element attribute array back as a scalar
    return _is_int(v) or (isinstance(v, (np.ndarray, list, tuple)) and np.asarray(v).dtype.kind in "iu")


ATTR_KINDS = {
    "int": _is_int,
    "float": lambda v: isinstance(v, numbers.Real) and not isinstance(v, bool),
    "str": lambda v: isinstance(v, str),
    "ints": _is_ints,
}
_ATTR_DEFAULTS = {"int": 0, "float": 0.0, "str": "", "ints": np.zeros(1, np.int64)}

# What io.write_dataset adds to every dataset (io.provenance); ``seed`` only when the writer gives one.
PROVENANCE = {"sbotlab_version": "str", "git_commit": "str", "created": "str", "config": "str"}
# io.provenance's record of the process: its command line (sbotlab's CLI) and ``--world`` (when not the default).
OPTIONAL_PROVENANCE = {"command": "str", "world": "str"}


@dataclass(frozen=True)
class Contract:
    """What one dataset holds; ``problems``/``validate`` check a dataset, ``load`` opens and checks a file,
    ``build`` makes a dataset that meets it (test fixtures)."""

    name: str
    path: str  # where the workflow writes it, relative to data/<scale>/ (a glob pattern)
    doc: str
    coords: Mapping[str, Var]
    data_vars: Mapping[str, Var]
    attrs: Mapping[str, str] = field(default_factory=dict)  # name -> kind (ATTR_KINDS), besides PROVENANCE
    optional_attrs: Mapping[str, str] = field(default_factory=dict)
    finite: tuple[str, ...] = ()  # variables whose every value must be a finite number (genotypes, fitness)

    def __post_init__(self):
        for name, kind in {**self.attrs, **self.optional_attrs}.items():
            if kind not in ATTR_KINDS:
                raise ValueError(f"contract {self.name}: attribute {name!r} has unknown kind {kind!r}")
        both = set(self.coords) & set(self.data_vars)
        if both:
            raise ValueError(f"contract {self.name}: {sorted(both)} are both coordinates and data variables")

    @property
    def variables(self) -> dict[str, Var]:
        return {**self.coords, **self.data_vars}

    @property
    def all_attrs(self) -> dict[str, str]:
        return {**PROVENANCE, **OPTIONAL_PROVENANCE, **self.attrs, **self.optional_attrs}

    def problems(self, ds: xr.Dataset) -> list[str]:
        """What in ``ds`` breaks the contract (empty: it meets it)."""
        found = []
        for where, expected, present, other in (("coordinate", self.coords, ds.coords, ds.data_vars),
                                                ("data variable", self.data_vars, ds.data_vars, ds.coords)):
            for name, spec in expected.items():
                if name not in present:
                    if name in other:
                        found.append(f"{name!r} should be a {where}")
                    elif not spec.optional:
                        found.append(f"missing {where} {name!r}")
                    continue
                found += _var_problems(name, ds.variables[name], spec)
        unexpected = sorted(str(n) for n in ds.variables if n not in self.coords and n not in self.data_vars)
        if unexpected:
            found.append(f"variables not in the contract: {', '.join(unexpected)}")
        kinds = self.all_attrs
        for name in {**PROVENANCE, **self.attrs}:
            if name not in ds.attrs:
                found.append(f"missing attribute {name!r}")
        for name, value in ds.attrs.items():
            if name not in kinds:
                found.append(f"attribute {name!r} is not in the contract")
            elif not ATTR_KINDS[kinds[name]](value):
                found.append(f"attribute {name!r} = {value!r} is not of kind {kinds[name]}")
        if not found:
            found += [p for name in self.finite if name in ds.variables for p in _non_finite(ds, name)]
        return found

    def validate(self, ds: xr.Dataset, source="dataset") -> xr.Dataset:
        """``ds`` itself; ContractError naming ``source`` and every problem unless it meets the contract."""
        found = self.problems(ds)
        if found:
            raise ContractError(f"{source} does not meet the {self.name} dataset contract (sbotlab.data.contracts): "
                                + "; ".join(found))
        return ds

    def load(self, path, load: bool = True, required=()) -> xr.Dataset:
        """Open ``path`` (``io.open_dataset``) and check it: DatasetError naming the file and what is wrong.

        ``required``: variables the caller needs even where the contract makes them optional.
        """
        return self.validate(open_dataset(path, required=required, load=load), f"dataset {path}")

    def build(self, sizes: Mapping[str, int] | None = None, attrs: Mapping | None = None, other_sizes: int | None = None,
              **values) -> xr.Dataset:
        """A dataset that meets this contract, for tests.

        ``values`` gives variables by name (cast to the contract's dtype); the
        others are filled: dimension coordinates 0..n-1 (text: 'dim0', 'dim1',
        ...), other variables zeros, False or ''.  Optional variables are
        included only when given.  Dimension sizes come from ``sizes``, from
        the shapes of ``values``, else ``other_sizes`` (None: an error).
        ``attrs`` overrides the filled attributes (0, 0.0, '', provenance
        placeholders).
        """
        specs = self.variables
        unknown = sorted(set(values) - set(specs))
        if unknown:
            raise ValueError(f"contract {self.name} has no variable {', '.join(unknown)}")
        sizes = dict(sizes or {})
        for name, value in values.items():
            shape, dims = np.shape(value), specs[name].dims
            if len(shape) != len(dims):
                raise ValueError(f"{name!r} has dims {dims} but the value given has shape {shape}")
            for dim, n in zip(dims, shape):
                if sizes.setdefault(dim, n) != n:
                    raise ValueError(f"{name!r}: dimension {dim!r} of size {n}, elsewhere {sizes[dim]}")
        if other_sizes is not None:
            for spec in specs.values():
                for dim in spec.dims:
                    sizes.setdefault(dim, int(other_sizes))

        def array(name, spec):
            missing = [d for d in spec.dims if d not in sizes]
            if missing:
                raise ValueError(f"contract {self.name}: give the size of {', '.join(missing)} (for {name!r})")
            shape = tuple(sizes[d] for d in spec.dims)
            dtype = str if spec.dtype == TEXT else np.dtype(spec.dtype)
            if name in values:
                data = np.asarray(values[name], dtype=dtype)
            elif spec.dims == (name,):
                data = np.array([f"{name}{i}" for i in range(shape[0])]) if spec.dtype == TEXT else np.arange(shape[0], dtype=dtype)
            else:
                data = np.full(shape, "" if spec.dtype == TEXT else 0, dtype=dtype)
            return spec.dims, data, ({"units": spec.units} if spec.units is not None else {})

        def included(group):
            return {n: array(n, s) for n, s in group.items() if not s.optional or n in values}

        import xarray as xr

        filled = {name: _ATTR_DEFAULTS[kind] for name, kind in {**PROVENANCE, **self.attrs}.items()}
        filled["config"] = "{}"
        ds = xr.Dataset(included(self.data_vars), coords=included(self.coords), attrs={**filled, **(attrs or {})})
        return self.validate(ds, f"dataset built from the {self.name} contract")


def _non_finite(ds: xr.Dataset, name: str) -> list[str]:
    """Where variable ``name`` first holds NaN or inf, by coordinate ('run 3, generation 5'); [] if nowhere."""
    values = np.asarray(ds[name].values, dtype=np.float64)
    bad = np.argwhere(~np.isfinite(values))
    if not len(bad):
        return []
    at = [f"{dim} {ds[dim].values[i] if dim in ds.coords else i}" for dim, i in zip(ds[name].dims, bad[0])
          if dim != "gene"]
    if "run" not in ds[name].dims and "seed" in ds.attrs:
        at.insert(0, f"run {ds.attrs['seed']}")
    return [f"{name} holds {len(bad)} non-finite value(s) (NaN or inf), the first at {', '.join(at) or 'its only element'}"]


def _var_problems(name, variable, spec: Var) -> list[str]:
    found = []
    if tuple(variable.dims) != spec.dims:
        found.append(f"{name!r} has dims {tuple(variable.dims)}, expected {spec.dims}")
    dtype = variable.dtype
    ok = dtype.kind in "USO" if spec.dtype == TEXT else dtype == np.dtype(spec.dtype)
    if not ok:
        found.append(f"{name!r} has dtype {dtype}, expected {spec.dtype}")
    if spec.units is not None and variable.attrs.get("units") != spec.units:
        found.append(f"{name!r} has units {variable.attrs.get('units')!r}, expected {spec.units!r}")
    return found


# --------------------------------------------------------------------------- shared parts


def _history(lead: str) -> dict[str, Var]:
    """The per-generation records of evolve.History; ``lead``: dims before 'generation' ('run ' when stacked)."""
    return {
        "best_fitness": var(lead + "generation", "float64", "1"),
        "mean_fitness": var(lead + "generation", "float64", "1"),
        "min_fitness": var(lead + "generation", "float64", "1"),
        "best_genotype": var(lead + "generation gene", "float32", "1"),
        # the trial-steps the generation simulated (each trial until it ended); -1: not recorded
        "trial_steps": var(lead + "generation", "int64", "1"),
    }


_DUPLET_COORDS = {
    "duplet": var("duplet", "int64"),
    "alpha": var("duplet", "float64", "degree"),
    "beta": var("duplet", "float64", "degree"),
    "symmetric": var("duplet", "bool"),
}

_MEMBER_COORDS = {
    "member": var("member", "int64"),
    "run": var("member", "int64"),
    "generation": var("member", "int64"),
}

# select-chunk's per-member results, kept by select-merge
_MEMBER_VARS = {
    "mean_fitness": var("member", "float64"),
    "success_rate": var("member", "float64"),
    "mean_collisions": var("member", "float64"),
    "duplet_mean_fitness": var("member duplet", "float64"),
    "duplet_success_rate": var("member duplet", "float64"),
    "trials_evaluated": var("member", "int64", "1"),
    "dropped_round": var("member", "int64"),
}

# the trial set every chunk of one selection shares (stages.selection.SETTINGS), and its size
_SELECTION_SETTINGS = {
    "first_generation": "int", "stride": "int", "theta_n": "int", "trials_per_duplet": "int", "seed": "int",
    "noise_scale": "float", "max_collisions": "int", "chunks": "int", "method": "str", "race_first": "int",
    "race_z": "float", "n_trials": "int", "pool_size": "int", "fallback_used": "int", "pooled_runs": "ints",
    "seconds_per_member": "float", "machine": "str",
}

# evaluate.record: per-step recordings of trials
_RECORD_COORDS = {
    "trial": var("trial", "int64"),
    "step": var("step", "int64"),
    "time": var("step", "float64", "s"),
    "robot": var("robot", TEXT),
    "xy": var("xy", TEXT),
    "neuron": var("neuron", "int64"),
    "input": var("input", TEXT),
    "output": var("output", TEXT),
    "alpha": var("trial", "float64", "degree"),
    "beta": var("trial", "float64", "degree"),
    "distance": var("trial", "float64", "cm"),
    "duplet": var("trial", "int32"),
    "repeat": var("trial", "int32"),
}
_RECORD_VARS = {
    "pos": var("trial step robot xy", "float32", "cm"),
    "heading": var("trial step robot", "float32", "degree"),
    "aperture": var("trial step robot", "float32", "1"),
    "y": var("trial step robot neuron", "float32"),
    "inputs": var("trial step robot input", "float32"),
    "outputs": var("trial step robot output", "float32"),
    "collision": var("trial step", "bool"),
    "contact": var("trial step", "bool"),
    "active": var("trial step", "bool"),
    "gripper": var("trial", "int8"),
    "end_step": var("trial", "int32", "1"),
    "n_collisions": var("trial", "int32", "1"),
}

# records.run_attrs: the trial conditions of a post-evaluation or snapshot dataset
_TRIAL_ATTRS = {"theta_n": "int", "trials_per_duplet": "int", "seed": "int", "noise_scale": "float",
                "max_collisions": "int", "end_criterion": "str"}
# posteval._selection_attrs: the chosen controller
_CHOSEN_ATTRS = {"chosen_run": "int", "chosen_generation": "int", "fallback_used": "int"}
# trials.load_chosen_genotype's info, prefixed 'selection_' (noise sweep, breakdown, traces, phases)
_SELECTION_INFO_ATTRS = {"selection_source": "str", "selection_variable": "str", "selection_chosen_run": "int",
                         "selection_chosen_generation": "int"}


# --------------------------------------------------------------------------- the datasets

RUN = Contract(
    "run", "runs/run*.nc", "one evolutionary run (sbotlab evolve)",
    coords={"generation": var("generation", "int64"), "gene": var("gene", "int64"),
            "individual": var("individual", "int64")},
    data_vars={**_history(""),
               "final_population": var("individual gene", "float32", "1"),
               "final_fitness": var("individual", "float64", "1")},
    attrs={"reached_F100": "int", "first_generation_F100": "int", "evolution_config": "str", "seed": "int"},
    finite=("best_fitness", "mean_fitness", "min_fitness", "best_genotype", "final_population", "final_fitness"),
)

CHECKPOINT = Contract(
    "checkpoint", "checkpoints/run*.nc", "an evolutionary run's checkpoint (sbotlab evolve)",
    coords={"generation": var("generation", "int64")},
    data_vars={**_history(""),
               # absent in checkpoints written before the record existed: resumed as -1
               "trial_steps": var("generation", "int64", "1", optional=True),
               "population": var("individual gene", "float32"),
               # the last evaluated generation: absent before generation 1
               "final_population": var("individual gene", "float32", optional=True),
               "final_fitness": var("individual", "float64", optional=True)},
    attrs={"next_generation": "int", "evolution_config": "str", "seed": "int"},
    finite=("best_fitness", "mean_fitness", "min_fitness", "best_genotype", "population", "final_population",
            "final_fitness"),
)

EVOLUTION = Contract(
    "evolution", "evolution.nc", "the runs stacked along 'run' (sbotlab evolve-combine)",
    coords={"run": var("run", "int64"), "generation": var("generation", "int64"), "gene": var("gene", "int64")},
    data_vars={**_history("run "),
               "reached_F100": var("run", "bool", "1"),
               "first_generation_F100": var("run", "int32", "1"),
               "max_fitness": var("run", "float64", "1")},
    attrs={"runs": "str"},
    optional_attrs={"n_robots": "int"},  # runs evolved for N > 2 robots (sbotlab evolve --n-robots): N
    finite=("best_fitness", "mean_fitness", "min_fitness", "best_genotype", "max_fitness"),
)

SELECTION_CHUNK = Contract(
    "selection_chunk", "selection/chunk*.nc", "one chunk of the selection pool, evaluated (sbotlab select-chunk)",
    coords={**_MEMBER_COORDS, **_DUPLET_COORDS},
    data_vars=_MEMBER_VARS,
    attrs={**_SELECTION_SETTINGS, "chunk": "int", "race_round_trials": "ints", "eval_seconds": "float"},
)

RACE_SAMPLE = Contract(
    "race_sample", "race_sample.nc",
    "one chunk of the pool raced at another scale's selection settings, for the estimate (sbotlab race-sample)",
    coords=SELECTION_CHUNK.coords,
    data_vars=SELECTION_CHUNK.data_vars,
    attrs={**SELECTION_CHUNK.attrs, "sample_of": "str", "sample_members_per_chunk": "int"},
)

# The chosen controller and the runs it was chosen from: every selection dataset's (two robots and N)
_CHOSEN_VARS = {
    "chosen_genotype": var("gene", "float64"),
    "chosen_member": var("", "int64"),
    "chosen_run": var("", "int64"),
    "chosen_generation": var("", "int64"),
    "chosen_mean_fitness": var("", "float64"),
    "chosen_success_rate": var("", "float64"),
    "fallback_used": var("", "bool"),
    "reached_F100": var("evolution_run", "bool"),
    "max_fitness": var("evolution_run", "float64"),
    "pooled": var("evolution_run", "bool"),
}

SELECTION = Contract(
    "selection", "selection.nc", "the selection pool's results and the chosen controller (sbotlab select-merge)",
    coords={**_MEMBER_COORDS, **_DUPLET_COORDS, "evolution_run": var("evolution_run", "int64"),
            "gene": var("gene", "int64")},
    data_vars={**_MEMBER_VARS, **_CHOSEN_VARS},
    attrs={**_SELECTION_SETTINGS, "selection_rule": "str", "members_dropped": "int", "member_trials_evaluated": "int",
           "seconds_per_trial": "float", "paper_scale_estimate_core_hours": "float",
           "paper_scale_estimate_note": "str"},
    # written by `sbotlab reference selection` (chosen: reference): the record the controller was read from
    optional_attrs={"reference_record": "str"},
)

SWARM_SELECTION = Contract(
    "swarm_selection", "swarm_selection.nc",
    "the N-robot selection pool's results and the chosen controller (sbotlab swarm-select)",
    coords={**_MEMBER_COORDS, "evolution_run": var("evolution_run", "int64"), "gene": var("gene", "int64")},
    data_vars={"mean_fitness": var("member", "float64"),
               "success_rate": var("member", "float64"),
               **_CHOSEN_VARS,
               "last_generation": var("", "int64"),
               "last_mean_fitness": var("evolution_run", "float64"),
               "last_success_rate": var("evolution_run", "float64")},
    attrs={"n_robots": "int", "first_generation": "int", "stride": "int", "repeats": "int", "seed": "int",
           "theta_n": "int", "noise_scale": "float", "n_trials": "int", "max_steps": "int", "max_collisions": "int",
           "selection_rule": "str", "eval_seconds": "float", "machine": "str"},
)

POSTEVAL = Contract(
    "posteval", "posteval.nc", "the chosen controller post-evaluated on (duplet, trial) (sbotlab posteval)",
    coords={**_DUPLET_COORDS, "trial": var("trial", "int64")},
    data_vars={"success": var("duplet trial", "bool"),
               "gripper": var("duplet trial", "int8"),
               "fitness": var("duplet trial", "float64"),
               "end_step": var("duplet trial", "int32"),
               "n_collisions": var("duplet trial", "int32"),
               "d_rr": var("duplet trial", "float64", "cm"),
               "distance": var("duplet trial", "float64", "cm"),
               "success_rate": var("duplet", "float64", "1"),
               "n_success": var("duplet", "int32"),
               "role_ratio": var("duplet", "float64", "1"),
               "l_gripper_fraction": var("duplet", "float64", "1")},
    attrs={**_TRIAL_ATTRS, **_CHOSEN_ATTRS},
)

SNAPSHOTS = Contract(
    "snapshots", "snapshots.nc", "a typical successful and a typical failed recorded trial (sbotlab snapshots)",
    coords={**_RECORD_COORDS, "example": var("trial", TEXT), "recorded_index": var("trial", "int64"),
            "phase": var("phase", TEXT)},
    data_vars={**_RECORD_VARS, "phase_step": var("trial phase", "int64"), "phases_detected": var("trial", "bool")},
    attrs={**_TRIAL_ATTRS, **_CHOSEN_ATTRS, "n_recorded": "int", "n_recorded_success": "int", "success_found": "int",
           "failure_found": "int", "choice_rule": "str"},
)

# sym0_*: the symmetry check at noise 0, present when the levels include 0
_SYM0_VARS = {
    "sym0_n_trials": var("", "int64", optional=True),
    "sym0_bitwise_identical_fraction": var("", "float64", optional=True),
    "sym0_max_abs_dy": var("", "float64", optional=True),
    "sym0_point_symmetric_fraction": var("", "float64", optional=True),
    "sym0_any_gripper": var("", "bool", optional=True),
    "sym0_steps": var("", "int64", optional=True),
    "sym0_ulp_rad": var("", "float64", optional=True),
    "sym0_ulp_success_rate": var("", "float64", optional=True),
    "sym0_ulp_mean_fitness": var("", "float64", optional=True),
    "sym0_ulp_n_trials": var("", "int64", optional=True),
    "sym0_ulp_max_abs_dy": var("", "float64", optional=True),
}

def _noise_levels(lead: str) -> tuple[dict[str, Var], dict[str, Var]]:
    """The coordinates and the per-trial and per-level variables the noise sweep and breakdown share.

    ``lead`` is the first dim: 'condition' (sweep) or 'component' (breakdown).
    """
    per_trial, per_level = f"{lead} noise_scale trial", f"{lead} noise_scale"
    coords = {lead: var(lead, TEXT), "noise_scale": var("noise_scale", "float64"), "trial": var("trial", "int64")}
    data_vars = {"F": var(per_trial, "float64"), "gripper": var(per_trial, "int8")}
    data_vars.update({name: var(per_level, "float64")
                      for name in ("success_rate", "mean_fitness", "gripper_L_fraction")})
    return coords, data_vars


_SWEEP_COORDS, _SWEEP_VARS = _noise_levels("condition")
NOISE_SWEEP = Contract(
    "noise_sweep", "noise_sweep.nc", "success and fitness against the noise factor, per condition (sbotlab noise-sweep)",
    coords=_SWEEP_COORDS,
    data_vars={**_SWEEP_VARS,
               "success": var("condition noise_scale trial", "bool"),
               "n_collisions": var("condition noise_scale trial", "int32"),
               "end_step": var("condition noise_scale trial", "int32"),
               "alpha": var("condition trial", "float64", "degree"),
               "beta": var("condition trial", "float64", "degree"),
               "distance": var("condition trial", "float64", "cm"),
               "duplet": var("condition trial", "int32"),
               "repeat": var("condition trial", "int32"),
               "fitness_ci_low": var("condition noise_scale", "float64"),
               "fitness_ci_high": var("condition noise_scale", "float64"),
               **_SYM0_VARS},
    attrs={"offset_deg": "float", "bootstrap_resamples": "int", "ci_level": "float", "trial_assignment": "str",
           **_SELECTION_INFO_ATTRS, "seed": "int"},
    optional_attrs={"sym0_gripper_chosen_trials": "int"},  # with the sym0_* variables
)

_BREAKDOWN_COORDS, _BREAKDOWN_VARS = _noise_levels("component")
NOISE_BREAKDOWN = Contract(
    "noise_breakdown", "noise_breakdown.nc", "symmetric success with one noise source scaled (sbotlab noise-breakdown)",
    coords=_BREAKDOWN_COORDS,
    data_vars=_BREAKDOWN_VARS,
    attrs={"condition": "str", "components": "str", **_SELECTION_INFO_ATTRS, "seed": "int"},
)

TRACES = Contract(
    "traces", "traces.nc", "per-step recordings of the chosen controller, float32 (sbotlab traces)",
    coords={**_RECORD_COORDS, "condition": var("trial", TEXT)},
    data_vars={**_RECORD_VARS, "genotype": var("gene", "float64")},
    attrs={"noise_scale": "float", **_SELECTION_INFO_ATTRS, "seed": "int"},
)

PHASES = Contract(
    "phases", "phases.nc", "behavioural phases and neural dynamics from traces.nc (sbotlab phases)",
    coords={"trial": var("trial", "int64"),
            "condition": var("trial", TEXT),
            "step": var("step", "int64"),
            "time": var("step", "float64", "s"),
            "phase": var("phase", TEXT),
            "role": var("role", TEXT),
            "neuron": var("neuron", "int64"),
            "group": var("group", TEXT),
            "outcome": var("outcome", TEXT),
            "trace_condition": var("trace_condition", TEXT),
            "quantile": var("quantile", "float64"),
            "frequency": var("frequency", "float64", "Hz"),
            "robot": var("robot", TEXT)},
    data_vars={"gripper": var("trial", "int8"),
               "success": var("trial", "bool"),
               "end_step": var("trial", "int32"),
               "alpha": var("trial", "float64", "degree"),
               "beta": var("trial", "float64", "degree"),
               "t_ra": var("trial", "int32"),
               "t_gripping": var("trial", "int32"),
               "ra_skipped": var("trial", "bool"),
               "duration": var("trial phase", "float64", "s"),
               "phase_label": var("trial step", "int8"),
               "ra_frequency": var("trial role", "float64", "Hz"),
               "ra_spectrum": var("role frequency", "float64"),
               "activation": var("role phase neuron", "float64"),
               "activation_n": var("role phase", "int32"),
               "ydist": var("trial step", "float32"),
               "ydist_quantiles": var("trace_condition quantile step", "float64"),
               "ydist_n": var("trace_condition step", "int32"),
               "growth_rate": var("trial", "float64", "1/s"),
               "growth_rate_pregrip": var("trial", "float64", "1/s"),
               "role_accuracy": var("group step", "float64"),
               "role_chance": var("group step", "float64"),
               "role_n": var("group step", "int32"),
               "role_predictable_time": var("group", "float64", "s"),
               "n_trials": var("group", "int32"),
               "n_success": var("group", "int32"),
               "n_gripper_L": var("group", "int32"),
               "n_gripper_R": var("group", "int32"),
               "ra_skip_fraction": var("group outcome", "float64"),
               "ra_skip_n": var("group outcome", "int32"),
               "example_activation": var("step robot neuron", "float64"),
               "example_phase": var("step", "int8"),
               "example_turning_rate": var("step robot", "float64", "degree/s")},
    attrs={"example_trial": "int", "example_gripper": "int",
           # analysis.behaviour.PhaseRule and stages.phases.RoleRule, prefixed rule_ and role_
           "rule_amplitude": "float", "rule_window": "int", "rule_min_sign_changes": "int",
           "rule_near_distance": "float", "rule_straight_bearing": "float", "rule_gap": "int",
           "rule_min_ra_steps": "int", "rule_min_spectrum_steps": "int",
           "role_folds": "int", "role_shrinkage": "float", "role_accuracy_threshold": "float", "role_seed": "int",
           "noise_scale": "float", **_SELECTION_INFO_ATTRS, "seed": "int"},
)

_RUN_GEN = "run generation"
RUN_FINDINGS = Contract(
    "run_findings", "run_findings.nc",
    "every run's best genotype at several generations, post-evaluated, swept and traced (sbotlab run-findings)",
    coords={"run": var("run", "int64"), "generation": var("generation", "int64"), "gene": var("gene", "int64"),
            **_DUPLET_COORDS, "condition": var("condition", TEXT), "noise_scale": var("noise_scale", "float64")},
    data_vars={"evolution_best_fitness": var(_RUN_GEN, "float64"),
               "genotype": var(_RUN_GEN + " gene", "float32"),
               "n_success": var(_RUN_GEN + " duplet", "int32"),
               "n_l_gripper": var(_RUN_GEN + " duplet", "int32"),
               "mean_fitness": var(_RUN_GEN + " condition noise_scale", "float64"),
               "fitness_ci_low": var(_RUN_GEN + " condition noise_scale", "float64"),
               "fitness_ci_high": var(_RUN_GEN + " condition noise_scale", "float64"),
               "success_rate": var(_RUN_GEN + " condition noise_scale", "float64"),
               "ra_n_success": var(_RUN_GEN, "int32"),
               "ra_n_with_phase": var(_RUN_GEN, "int32")},
    attrs={**_TRIAL_ATTRS, "stride": "int", "noise_trials": "int", "ra_trials": "int"},
)

_CTRL_DUPLET = "controller duplet"
ROLE_MAP = Contract(
    "role_map", "role_map.nc", "who grips over a grid of start conditions, noise off and on (sbotlab role-map)",
    coords={"controller": var("controller", TEXT), "run": var("controller", "int64"),
            "generation": var("controller", "int64"), **_DUPLET_COORDS,
            "distance": var("distance", "float64", "cm"), "offset_l": var("offset_l", "float64", "degree"),
            "offset_r": var("offset_r", "float64", "degree"), "start": var("start", "int64"),
            "repeat": var("repeat", "int64")},
    data_vars={**{name: var(_CTRL_DUPLET, "float64") for name in (
                   "zero_noise_role_ratio", "grip_share", "changes_along_distance", "changes_along_offset_l",
                   "changes_along_offset_r", "distance_share", "offset_share", "offset_follow_share", "noise_share",
                   "noise_role_ratio")},
               "gripper": var(_CTRL_DUPLET + " distance offset_l offset_r", "int8"),
               "fixed_start_gripper": var(_CTRL_DUPLET + " start", "int8"),
               "noisy_gripper": var(_CTRL_DUPLET + " start repeat", "int8")},
    attrs={"theta_n": "int", "seed": "int", "max_collisions": "int", "offset_limit_deg": "float"},
)

POOL_ROLES = Contract(
    "pool_roles", "pool_roles.nc", "the top selection pool members post-evaluated (sbotlab pool-roles)",
    coords={"rank": var("rank", "int64")},
    data_vars={"run": var("rank", "int32"),
               "generation": var("rank", "int32"),
               "selection_mean_F": var("rank", "float64"),
               "posteval_mean_F": var("rank", "float64"),
               "success_asym": var("rank", "float64"),
               "success_sym": var("rank", "float64"),
               "role_ratio_asym": var("rank", "float64"),
               "role_ratio_sym": var("rank", "float64"),
               "diff_F": var("rank", "float64"),
               "diff_half_width": var("rank", "float64"),
               "tied": var("rank", "bool")},
    attrs={"theta_n": "int", "trials_per_duplet": "int", "seed": "int", "max_collisions": "int", "tie_rule": "str"},
)


def _per_variant(kind: str, *names: str) -> dict[str, Var]:
    return {name: var("variant", kind) for name in names}


VARIANTS_SUMMARY = Contract(
    "variants_summary", "variants_summary.nc", "the sensitivity study's rows, one per variant (sbotlab variants-summary)",
    coords={"variant": var("variant", TEXT), "description": var("variant", TEXT),
            "noise_scale": var("noise_scale", "float64"), "component": var("component", TEXT),
            "rank": var("rank", "int64"), "run_index": var("run_index", "int64")},
    data_vars={**_per_variant("int64", "runs", "generations", "runs_F100", "first_F100"),
               **_per_variant("float64", "best_F", *(f"{q}_{c}{end}" for c in ("asym", "sym")
                                                   for q in ("success", "role_ratio") for end in ("", "_low", "_high")),
                              "sym_reach", "ra_share"),
               **_per_variant("int64", "ra_n", "pool_n"),
               **_per_variant("float64", "pool_rr_asym_min", "pool_rr_asym_median", "pool_rr_asym_max"),
               **_per_variant("int64", "tied_n"),
               **_per_variant("float64", "tied_rr_asym_min", "tied_rr_asym_max"),
               "sym_success": var("variant noise_scale", "float64"),
               "asym_success": var("variant noise_scale", "float64"),
               "breakdown_success": var("variant component noise_scale", "float64"),
               "pool_rr_asym": var("variant rank", "float64"),
               "pool_tied": var("variant rank", "bool"),
               # each run's best controller of its last generation read (run_findings.nc)
               **_per_variant("int64", "runs_read", "runs_both", "runs_rr_asym_high", "runs_sym_success_high"),
               **{f"run_{q}": var("variant run_index", "float64")
                  for q in ("success_asym", "success_sym", "role_ratio_asym", "role_ratio_sym")}},
    attrs={"ratio_of_asymmetric": "float", "does_both": "float"},
)

_TRIAL = "condition duplet trial"
_SWEEP_TRIAL = "strength duplet trial"
ROBOT_TESTS = Contract(
    "robot_tests", "robot_tests.nc",
    "the real-robot test protocol (Table 1) on the chosen controller, per condition and sweep strength "
    "(sbotlab robot-tests)",
    coords={
        "condition": var("condition", TEXT),
        "condition_distance": var("condition", "float64", "cm"),
        "condition_profile": var("condition", TEXT),
        "condition_table1": var("condition", TEXT),
        "condition_reposition_gap": var("condition", "float64", "cm"),
        **_DUPLET_COORDS,
        "trial": var("trial", "int64"),
        "attempt": var("attempt", "int64"),
        "strength": var("strength", "float64"),
        "example": var("example", TEXT),
        "step": var("step", "int64"),
    },
    data_vars={
        "outcome": var(_TRIAL, "int8"),
        "gripper": var(_TRIAL, "int8"),
        "attempts": var(_TRIAL, "int16", "1"),
        "success_attempt": var(_TRIAL, "int16", "1"),
        "end_step": var(_TRIAL, "int32", "1"),
        "time_to_connection": var(_TRIAL, "float64", "s"),
        "time_out_of_range": var(_TRIAL, "float64", "s"),
        "n_collisions": var(_TRIAL, "int32", "1"),
        "attempt_kind": var(_TRIAL + " attempt", "int8"),
        "attempt_start": var(_TRIAL + " attempt", "int32", "1"),
        "attempt_end": var(_TRIAL + " attempt", "int32", "1"),
        "ra_before": var(_TRIAL + " attempt", "int8"),
        "sweep_outcome": var(_SWEEP_TRIAL, "int8"),
        "sweep_success_attempt": var(_SWEEP_TRIAL, "int16", "1"),
        "sweep_attempts": var(_SWEEP_TRIAL, "int16", "1"),
        "sweep_attempt_kind": var(_SWEEP_TRIAL + " attempt", "int8"),
        "example_pos": var("example step robot xy", "float32", "cm"),
        "example_heading": var("example step robot", "float32", "degree"),
        "example_aperture": var("example step robot", "float32", "1"),
        "example_collision": var("example step", "bool"),
        **{f"example_{k}": var("example", "int32")
           for k in ("condition_index", "duplet", "trial", "gripper", "end_step")},
    },
    attrs={"time_cap_steps": "int", "lost_steps": "int", "attempt_gap_cm": "float", "release_gap_cm": "float",
           "dt_s": "float", "sweep_profile": "str", "sweep_distance_cm": "float", "profiles": "str",
           **_SELECTION_INFO_ATTRS, "seed": "int"},
)

_SWARM_TRIAL = "n_robots trial"
SCALABILITY = Contract(
    "scalability", "scalability.nc",
    "the chosen controller cloned onto N robots on a ring, per number of robots and trial (sbotlab scalability)",
    coords={
        "n_robots": var("n_robots", "int64"),
        "trial": var("trial", "int64"),
        "robot": var("robot", "int64"),
        "other": var("other", "int64"),
        "xy": var("xy", TEXT),
        "example": var("example", TEXT),
        "step": var("step", "int64"),
    },
    data_vars={
        # robots beyond a trial's N are padding: grip_step -1, start_pos and start_alpha NaN
        "grip_step": var(_SWARM_TRIAL + " robot other", "int32", "1"),
        "first_grip_step": var(_SWARM_TRIAL, "int32", "1"),
        "time_to_first_grip": var(_SWARM_TRIAL, "float64", "s"),
        "steps": var(_SWARM_TRIAL, "int32", "1"),
        "n_collisions": var(_SWARM_TRIAL, "int32", "1"),
        "n_grips": var(_SWARM_TRIAL, "int32", "1"),
        "largest": var(_SWARM_TRIAL, "int32", "1"),
        "one_structure": var(_SWARM_TRIAL, "bool"),
        "n_structures": var(_SWARM_TRIAL, "int32", "1"),
        "n_alone": var(_SWARM_TRIAL, "int32", "1"),
        "shape": var(_SWARM_TRIAL, TEXT),
        "start_pos": var(_SWARM_TRIAL + " robot xy", "float32", "cm"),
        "start_alpha": var(_SWARM_TRIAL + " robot", "float32", "degree"),
        "start_spacing": var(_SWARM_TRIAL, "float64", "cm"),
        "example_pos": var("example step robot xy", "float32", "cm"),
        "example_heading": var("example step robot", "float32", "degree"),
        "example_aperture": var("example step robot", "float32", "1"),
        "example_grip_step": var("example robot other", "int32", "1"),
        "example_trial": var("example", "int32"),
        "example_end_step": var("example", "int32", "1"),
    },
    attrs={"time_cap_steps": "int", "dt_s": "float", "spacing_low_cm": "float", "spacing_high_cm": "float",
           "theta_n": "int", "shape_rule": "str", "example_rule": "str", "example_n_robots": "int",
           **_SELECTION_INFO_ATTRS, "seed": "int"},
)

CONTRACTS: dict[str, Contract] = {c.name: c for c in (
    RUN, CHECKPOINT, EVOLUTION, SELECTION_CHUNK, RACE_SAMPLE, SELECTION, SWARM_SELECTION, POSTEVAL, SNAPSHOTS, NOISE_SWEEP, NOISE_BREAKDOWN,
    TRACES, PHASES, POOL_ROLES, RUN_FINDINGS, ROLE_MAP, VARIANTS_SUMMARY, ROBOT_TESTS, SCALABILITY,
)}


def contract_for(path) -> Contract:
    """The contract of a dataset the workflow writes, from its path (``.../data/<scale>/selection.nc`` and so on).

    ContractError when no contract's path pattern matches the path's last components.
    """
    parts = Path(path).parts
    for contract in CONTRACTS.values():
        pattern = Path(contract.path).parts
        if len(parts) >= len(pattern) and all(fnmatch(p, q) for p, q in zip(parts[-len(pattern):], pattern)):
            return contract
    raise ContractError(f"no dataset contract for {path} (sbotlab.data.contracts.CONTRACTS: "
                        + ", ".join(c.path for c in CONTRACTS.values()) + ")")


def load_chosen(path) -> xr.Dataset:
    """A dataset holding a chosen controller: ``selection.nc`` (two robots) or ``swarm_selection.nc`` (evolved
    for N robots), checked against its contract (a file of another name: as ``selection.nc``)."""
    try:
        contract = contract_for(path)
    except ContractError:
        contract = SELECTION
    if contract is not SELECTION and contract is not SWARM_SELECTION:
        raise ContractError(f"{path}: a chosen controller is read from {SELECTION.path} or {SWARM_SELECTION.path}, "
                            f"not from a {contract.name} dataset")
    return contract.load(path)


def chosen_genotype(selection: xr.Dataset, source="selection dataset") -> np.ndarray:
    """The chosen controller's genotype (float64) from a selection dataset.

    The one check a contract cannot make from the file alone: ContractError
    naming ``source`` unless ``chosen_genotype`` holds GENOTYPE_LENGTH finite genes.
    """
    g = np.asarray(selection["chosen_genotype"].values, dtype=np.float64)
    if g.shape != (GENOTYPE_LENGTH,):
        raise ContractError(f"{source}: chosen_genotype has shape {g.shape}, expected ({GENOTYPE_LENGTH},) genes")
    if not np.all(np.isfinite(g)):
        raise ContractError(f"{source}: chosen_genotype holds non-finite genes")
    return g


def load(path, load: bool = True, required=()) -> xr.Dataset:
    """Open a workflow dataset and check it against the contract its path names (``contract_for``)."""
    return contract_for(path).load(path, load=load, required=required)


# The typed loaders: open the file, check it against its contract, return the dataset.
load_run = RUN.load
load_checkpoint = CHECKPOINT.load
load_evolution = EVOLUTION.load
load_selection_chunk = SELECTION_CHUNK.load
load_race_sample = RACE_SAMPLE.load
load_selection = SELECTION.load
load_swarm_selection = SWARM_SELECTION.load
load_posteval = POSTEVAL.load
load_snapshots = SNAPSHOTS.load
load_noise_sweep = NOISE_SWEEP.load
load_noise_breakdown = NOISE_BREAKDOWN.load
load_traces = TRACES.load
load_phases = PHASES.load
load_pool_roles = POOL_ROLES.load
load_run_findings = RUN_FINDINGS.load
load_role_map = ROLE_MAP.load
load_variants_summary = VARIANTS_SUMMARY.load
load_robot_tests = ROBOT_TESTS.load
load_scalability = SCALABILITY.load
