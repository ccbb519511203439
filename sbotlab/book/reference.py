"""The reference build record: a finished build's headline results, its controller and its provenance.

``sbotlab reference write data/paper --out reference/paper/reference.json``
writes it from a finished build. It is a small JSON file (tens of kB) and is
committed with the code, so that every book, whatever its own scale, shows the
paper-scale values beside its own. It holds:

- the scorecard (each claim's value, interval, scale and verdict), the run
  table (F = 100 per run, first generation) and, where the build has them,
  every run's last best controller's findings;
- the **reference controller**: the chosen genotype (263 numbers, exact) with
  its selection record;
- provenance: the commit, the date, the machine, a digest of the build's
  config, the CPU and wall time of every stage (Snakemake's benchmark files),
  a digest of the code that decides results (engine, GA, analyses), and the
  outcomes of a few fixed trials of the reference controller (the *engine
  check*: the same code gives them bit for bit).

:func:`load` checks a record against :data:`FIELDS` and names what is wrong.
A record whose code digest differs from the current code's is *stale*: the
book says so where it shows the record (:func:`is_stale`).
"""
from __future__ import annotations

import fnmatch
import hashlib
import json
import math
from datetime import datetime, timezone
from pathlib import Path

from sbotlab.data.io import DatasetError

FORMAT = "sbotlab-reference"
VERSION = 1
# Where the committed record lives, relative to the project's root; the book reads it from there.
RECORD = Path("reference") / "paper" / "reference.json"
MAX_BYTES = 1_000_000

PACKAGE = Path(__file__).resolve().parents[1]  # sbotlab/
# The code whose change can change a result, in two parts: the simulator and the GA with the paper's
# constants, which decide every trial and so evolution; and the settings, stages and analyses after it.
# Plots, the book, the command line and the tools are left out: they only show results.
ENGINE_CODE = ("engine/*.py", "evolution/*.py", "data/paper.py", "data/seeds.py", "data/genotype.py")
ANALYSIS_CODE = ("settings/config.py", "settings/sections.py", "analysis/*.py", "stages/*.py")
RESULT_CODE = ENGINE_CODE + ANALYSIS_CODE

# Trials of the engine check: Theta_4, 4 repeats each, the paper's noise, a seed of its own.
CHECK_THETA, CHECK_REPEATS, CHECK_SEED = 4, 4, 20261222


class ReferenceError(DatasetError):
    """A reference record that is missing, unreadable or does not match :data:`FIELDS`."""


def _result_files(names, patterns=RESULT_CODE) -> list[str]:
    """The paths (relative to the package) among ``names`` that ``patterns`` cover, sorted."""
    return sorted(n for n in names if any(fnmatch.fnmatchcase(n, pattern) for pattern in patterns))


def _digest(files: dict[str, bytes]) -> str:
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name] + b"\0")
    return h.hexdigest()


def code_digest(package: Path = PACKAGE, patterns=RESULT_CODE) -> str:
    """SHA-256 over the modules ``patterns`` cover (the result-deciding code) as they are in ``package``."""
    names = [p.relative_to(package).as_posix() for p in package.rglob("*.py")]
    return _digest({name: (package / name).read_bytes() for name in _result_files(names, patterns)})


def commit_code_digest(commit: str, package: Path = PACKAGE, patterns=RESULT_CODE) -> str | None:
    """:func:`code_digest` of the package as it was at ``commit`` (from git); None where git cannot tell."""
    import subprocess

    if not commit or commit == "unknown" or commit.endswith("-dirty"):
        return None
    top = subprocess.run(["git", "rev-parse", "--show-toplevel", "--show-prefix"], cwd=package, capture_output=True,
                         text=True)
    if top.returncode != 0:
        return None
    root, where = (top.stdout.splitlines() + [""])[:2]  # the repository, and the package's folder in it ("sbotlab/")
    listed = subprocess.run(["git", "ls-tree", "-r", "--name-only", commit, where], cwd=root,
                            capture_output=True, text=True)
    if listed.returncode != 0:
        return None
    names = [n[len(where):] for n in listed.stdout.splitlines() if n.endswith(".py")]
    files = {}
    for name in _result_files(names, patterns):
        shown = subprocess.run(["git", "show", f"{commit}:{where}{name}"], cwd=root, capture_output=True)
        if shown.returncode != 0:
            return None
        files[name] = shown.stdout
    return _digest(files)


def config_digest(config: dict) -> str:
    """SHA-256 of a resolved workflow config, keys sorted (the one in ``data/<scale>/config.json``)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()


def engine_check(genotype) -> dict:
    """The reference controller's outcomes on the engine check's trials, and their digest."""
    import numpy as np

    from sbotlab.engine import evaluate, orientations

    trials = evaluate.make_trials(CHECK_SEED, orientations.duplets(CHECK_THETA), CHECK_REPEATS)
    raw = evaluate.run_trials(np.asarray(genotype, np.float32)[None], trials)
    h = hashlib.sha256()
    for name in sorted(raw):
        h.update(name.encode() + np.ascontiguousarray(raw[name]).tobytes())
    return {"trials": f"Theta_{CHECK_THETA} x {CHECK_REPEATS}, seed {CHECK_SEED}, noise scale 1",
            "n_trials": len(trials), "n_gripped": int((raw["gripper"] >= 0).sum()), "digest": h.hexdigest()}


# --------------------------------------------------------------------------- the record's fields

# key -> (type, what it holds); nested dicts list their own keys.  One declaration, read by write and load.
FIELDS = {
    "format": (str, f"'{FORMAT}'"),
    "version": (int, f"the record's layout version ({VERSION})"),
    "scale": (str, "the build's scale"),
    "provenance": ({
        "commit": (str, "the commit the build's datasets were made with"),
        "written": (str, "when the record was written (UTC, ISO 8601)"),
        "built": (str, "when the build's first and last datasets were written"),
        "machine": (str, "the machine the build ran on"),
        "sbotlab_version": (str, "the package version"),
        "config_digest": (str, "SHA-256 of the build's resolved config"),
        "code_digest": (str, "SHA-256 of the result-deciding code (sbotlab.book.reference.RESULT_CODE) that made the build"),
        "engine_code_digest": (str, "the same over the engine and GA alone (sbotlab.book.reference.ENGINE_CODE)"),
        "analysis_code_digest": (str, "the same over the settings, stages and analyses (ANALYSIS_CODE)"),
        "code_digest_from": (str, "where that code was read: the build's commit, or this working tree"),
    }, "where the record comes from"),
    "config": (dict, "the build's resolved config"),
    "stages": (dict, "per stage: jobs, CPU and wall seconds summed over its jobs, peak memory (Snakemake's benchmark files)"),
    "scorecard": (list, "one entry per headline claim: claim, paper, build, scale, verdict, reason, chapter"),
    "runs": (list, "one entry per evolutionary run: run, reached_F100, first_generation_F100, max_fitness"),
    "run_findings": (list, "per run, its last best controller's findings (empty where the build has none)"),
    "controller": ({
        "genotype": (list, "the chosen genotype, 263 numbers (float32 values, written exactly)"),
        "run": (int, "the evolutionary run it comes from"),
        "generation": (int, "its generation"),
        "mean_fitness": (float, "its mean fitness in selection"),
        "success_rate": (float, "its share of gripping trials in selection"),
        "selection": (dict, "the selection's settings and pool"),
        "engine_check": (dict, "its outcomes on fixed trials (sbotlab.book.reference.engine_check)"),
    }, "the reference controller"),
}


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def problems(record) -> list[str]:
    """What is wrong with ``record`` (a parsed JSON object), one line each; empty when it is valid."""
    from sbotlab.engine.ctrnn import GENOTYPE_LENGTH
    from sbotlab.book.compare import VERDICTS

    if not isinstance(record, dict):
        return [f"a reference record is a JSON object, got {type(record).__name__}"]
    out = []

    def check(obj, spec, where):
        for key, (kind, what) in spec.items():
            name = f"{where}{key}"
            if key not in obj:
                out.append(f"'{name}' is missing ({what})")
                continue
            want = dict if isinstance(kind, dict) else kind
            value = obj[key]
            # JSON has one number type: a float field takes an integer too; neither takes true or false.
            ok = (_is_number(value) and (want is float or isinstance(value, int))) if want in (int, float) \
                else isinstance(value, want)
            if not ok:
                out.append(f"'{name}' must be {want.__name__} ({what}), got {type(value).__name__}")
            elif want is str and not value:
                out.append(f"'{name}' is empty ({what})")
            elif isinstance(kind, dict):
                check(value, kind, name + ".")

    check(record, FIELDS, "")
    if record.get("format") not in (None, FORMAT):
        out.append(f"'format' must be '{FORMAT}', got {record.get('format')!r}")
    if isinstance(record.get("version"), int) and record["version"] != VERSION:
        out.append(f"'version' {record['version']} is not this package's ({VERSION})")
    genotype = (record.get("controller") or {}).get("genotype") if isinstance(record.get("controller"), dict) else None
    if isinstance(genotype, list):
        if len(genotype) != GENOTYPE_LENGTH:
            out.append(f"'controller.genotype' must hold {GENOTYPE_LENGTH} genes, got {len(genotype)}")
        elif not all(_is_number(g) and math.isfinite(g) for g in genotype):
            out.append("'controller.genotype' holds a gene that is not a finite number")
    for i, row in enumerate(record.get("scorecard") or []):
        if not isinstance(row, dict) or not {"claim", "build", "verdict"} <= set(row):
            out.append(f"'scorecard[{i}]' must name its claim, build value and verdict")
        elif row["verdict"] not in VERDICTS:
            out.append(f"'scorecard[{i}].verdict' must be one of {', '.join(VERDICTS)}, got {row['verdict']!r}")
    return out


def load(path) -> dict:
    """The reference record at ``path``, checked; ReferenceError naming the file and every problem otherwise."""
    path = Path(path)
    if not path.is_file():
        raise ReferenceError(f"reference record not found: {path}")
    try:
        record = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ReferenceError(f"cannot read reference record {path}: {exc}") from exc
    found = problems(record)
    if found:
        raise ReferenceError(f"reference record {path} is not valid:\n  " + "\n  ".join(found))
    return record


def find(root) -> dict | None:
    """The committed record under the project root ``root`` (:data:`RECORD`), checked; None where there is none."""
    path = Path(root) / RECORD
    return load(path) if path.exists() else None




# The parts of the result-deciding code, each with its own digest in a record's provenance.
CODE_PARTS = {"engine_code_digest": ("the engine and GA", ENGINE_CODE),
              "analysis_code_digest": ("the settings, stages and analyses", ANALYSIS_CODE)}


def changed_parts(record: dict, package: Path = PACKAGE) -> list[str]:
    """Which parts of the result-deciding code changed since the record's build (empty: none)."""
    p = record["provenance"]
    return [name for key, (name, patterns) in CODE_PARTS.items() if p[key] != code_digest(package, patterns)]


def is_stale(record: dict, package: Path = PACKAGE) -> bool:
    """Whether the code that decides results has changed since the record's build."""
    return record["provenance"]["code_digest"] != code_digest(package)


def label(record: dict) -> dict:
    """How the book names a record: its scale, the date its build ended, its commit, and the column's heading."""
    built = record["provenance"]["built"]
    date = built.split(" to ")[-1][:10] if built != "unknown" else record["provenance"]["written"][:10]
    commit = record["provenance"]["commit"]
    short = commit[:7] + ("-dirty" if commit.endswith("-dirty") else "")
    return {"scale": record["scale"], "date": date, "commit": short,
            "column": f"{record['scale']} scale (reference build, {date}, {short})"}


def engine_reproduces(record: dict) -> bool:
    """Whether the current engine gives the reference controller's engine-check trials bit for bit."""
    return engine_check(genotype(record))["digest"] == record["controller"]["engine_check"]["digest"]


def genotype(record: dict):
    """The reference controller's genotype, float32 (263,)."""
    import numpy as np

    return np.asarray(record["controller"]["genotype"], np.float64).astype(np.float32)


# --------------------------------------------------------------------------- writing


def _scalar(x):
    """A NumPy or xarray scalar as a JSON value (NaN as None)."""
    value = x.item() if hasattr(x, "item") else x
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _stages(bench_dir) -> dict:
    from sbotlab.tools.reproducibility import benchmark_table

    table = benchmark_table(bench_dir)
    out = {}
    for stage, group in table.groupby("stage", sort=True):
        out[str(stage)] = {"jobs": int(len(group)), "cpu_s": round(float(group["cpu_time"].sum()), 1),
                           "wall_s": round(float(group["s"].sum()), 1),
                           "max_rss_mb": round(float(group["max_rss"].max()), 1)}
    return out


def _run_findings(data: Path) -> list[dict]:
    if not (data / "run_findings.nc").exists():
        return []
    from sbotlab.data import contracts
    from sbotlab.analysis.records import does_both, per_controller

    pc = per_controller(contracts.load_run_findings(data / "run_findings.nc"))
    last = pc.isel(generation=-1)
    rows = []
    for run in last["run"].values:
        c = last.sel(run=run)
        values = {name: _scalar(c[name]) for name in ("success_sym", "success_asym", "role_ratio_asym",
                                                       "role_ratio_sym", "ra_share")}
        rows.append({"run": int(run), "generation": int(c["generation"]), **values,
                     "does_both": bool(does_both(c["success_sym"].values, c["role_ratio_asym"].values))})
    return rows


def _build_code_digest(commit: str) -> dict:
    """The code digests of the build's commit where git has it; else this working tree's, and that said."""
    digest = commit_code_digest(commit)
    if digest is not None:
        return {"code_digest": digest,
                **{key: commit_code_digest(commit, patterns=patterns) for key, (_, patterns) in CODE_PARTS.items()},
                "code_digest_from": f"commit {commit}"}
    return {"code_digest": code_digest(), **{key: code_digest(patterns=patterns) for key, (_, patterns) in CODE_PARTS.items()},
            "code_digest_from": f"the working tree that wrote this record (the build's commit {commit} cannot be read "
                                "back from git)"}


def build_record(data_dir, bench_dir=None) -> dict:
    """The reference record of the finished build in ``data_dir`` (data/<scale>/); see the module's text."""
    import numpy as np

    from sbotlab.book import compare
    from sbotlab.data import contracts
    from sbotlab.tools.machine import cpu_model

    data = Path(data_dir)
    config_path = data / "config.json"
    if not config_path.is_file():
        raise ReferenceError(f"{data} holds no config.json: is it a finished build's data folder?")
    config = json.loads(config_path.read_text())
    scale = str(config.get("scale", data.name))
    bench = Path(bench_dir) if bench_dir else data.parent.parent / "benchmarks" / data.name
    evo = contracts.load_evolution(data / "evolution.nc")
    sel = contracts.load_selection(data / "selection.nc")
    chosen = contracts.chosen_genotype(sel, f"dataset {data / 'selection.nc'}")
    written = sorted({*data.glob("*.nc"), *data.glob("runs/*.nc")})
    created = sorted(str(contracts.load(p).attrs.get("created", "")) for p in written)
    created = [c for c in created if c]
    a = sel.attrs
    selection = {key: _scalar(a[key]) for key in ("method", "theta_n", "trials_per_duplet", "seed", "first_generation",
                                                  "stride", "pool_size", "n_trials") if key in a}
    selection["fallback_used"] = bool(sel.fallback_used)
    selection["pooled_runs"] = [int(r) for r in np.atleast_1d(a.get("pooled_runs", []))]
    first = evo.first_generation_F100.values
    record = {
        "format": FORMAT,
        "version": VERSION,
        "scale": scale,
        "provenance": {
            "commit": str(a.get("git_commit", "unknown")),
            "written": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "built": f"{created[0]} to {created[-1]}" if created else "unknown",
            "machine": str(a.get("machine", cpu_model())),
            "sbotlab_version": str(a.get("sbotlab_version", "unknown")),
            "config_digest": config_digest(config),
            **_build_code_digest(str(a.get("git_commit", "unknown"))),
        },
        "config": config,
        "stages": _stages(bench),
        "scorecard": [{"claim": r.claim, "paper": r.paper, "build": r.build, "scale": r.scale,
                       "verdict": r.verdict.status, "reason": r.verdict.reason, "chapter": r.chapter,
                       "across_runs": r.across_runs} for r in compare.scorecard(data)],
        "runs": [{"run": int(run), "reached_F100": bool(evo.reached_F100.values[i]),
                  "first_generation_F100": int(first[i]) if first[i] >= 0 else None,
                  "max_fitness": float(evo.max_fitness.values[i])} for i, run in enumerate(evo["run"].values)],
        "run_findings": _run_findings(data),
        "controller": {
            # float32 -> float64 is exact, and JSON writes the shortest text that reads back to it.
            "genotype": [float(g) for g in np.asarray(chosen, np.float32)],
            "run": int(sel.chosen_run),
            "generation": int(sel.chosen_generation),
            "mean_fitness": float(sel.chosen_mean_fitness),
            "success_rate": float(sel.chosen_success_rate),
            "selection": selection,
            "engine_check": engine_check(chosen),
        },
    }
    found = problems(record)
    if found:  # a bug here, not a user's mistake: say what
        raise ReferenceError("the record built from " + str(data) + " is not valid:\n  " + "\n  ".join(found))
    return record


def write(data_dir, out, bench_dir=None) -> Path:
    """Write the reference record of ``data_dir`` to ``out`` (atomically); returns the path."""
    from sbotlab.data.io import write_bytes_atomic

    text = json.dumps(build_record(data_dir, bench_dir), indent=1, sort_keys=False) + "\n"
    if len(text.encode()) > MAX_BYTES:
        raise ReferenceError(f"the reference record would be {len(text.encode()):,} bytes, over {MAX_BYTES:,}")
    return write_bytes_atomic(text.encode(), out)


# --------------------------------------------------------------------------- analysing the reference controller


def selection_dataset(record: dict, source: str = str(RECORD)):
    """A selection dataset (contract SELECTION) whose chosen controller is the reference controller.

    With ``chosen: reference`` it stands in for selection's output, so the stages after selection read the
    reference controller as they read a selected one.  Its pool is that one controller, with the mean
    fitness and success rate the reference build's selection measured; the per-duplet values were not
    recorded and are NaN.  The evolutionary runs are the reference build's (its run table).
    """
    import numpy as np
    import xarray as xr

    from sbotlab.engine import orientations
    from sbotlab.stages.selection import duplet_coords
    from sbotlab.data.paper import MAX_COLLISIONS

    c, sel, lab = record["controller"], record["controller"]["selection"], label(record)
    theta_n = int(sel.get("theta_n", 8))
    d = orientations.duplets(theta_n)
    runs = record["runs"]
    member = {"member": ("member", [0]), "run": ("member", [c["run"]]), "generation": ("member", [c["generation"]])}
    nan_duplets = np.full((1, len(d)), np.nan)
    n_trials = int(sel.get("n_trials", 0))
    ds = xr.Dataset(
        {
            "mean_fitness": ("member", [float(c["mean_fitness"])]),
            "success_rate": ("member", [float(c["success_rate"])]),
            "mean_collisions": ("member", [np.nan]),
            "duplet_mean_fitness": (("member", "duplet"), nan_duplets),
            "duplet_success_rate": (("member", "duplet"), nan_duplets.copy()),
            "trials_evaluated": ("member", np.array([n_trials], np.int64), {"units": "1"}),
            "dropped_round": ("member", np.array([-1], np.int64)),
            "chosen_genotype": ("gene", genotype(record).astype(np.float64),
                                {"long_name": "genotype of the chosen controller: the reference controller"}),
            "chosen_member": ((), np.int64(0)),
            "chosen_run": ((), np.int64(c["run"]), {"long_name": "its evolutionary run in the reference build"}),
            "chosen_generation": ((), np.int64(c["generation"]), {"long_name": "its generation"}),
            "chosen_mean_fitness": ((), float(c["mean_fitness"])),
            "chosen_success_rate": ((), float(c["success_rate"])),
            "fallback_used": ((), bool(sel.get("fallback_used", False))),
            "reached_F100": ("evolution_run", np.array([bool(r["reached_F100"]) for r in runs])),
            "max_fitness": ("evolution_run", np.array([float(r["max_fitness"]) for r in runs])),
            "pooled": ("evolution_run", np.isin([r["run"] for r in runs], sel.get("pooled_runs", []))),
        },
        coords={**member, **duplet_coords(d), "evolution_run": ("evolution_run", np.array([r["run"] for r in runs])),
                "gene": ("gene", np.arange(len(c["genotype"])))},
    )
    ds.attrs = {
        "first_generation": int(sel.get("first_generation", 0)), "stride": int(sel.get("stride", 1)),
        "theta_n": theta_n, "trials_per_duplet": int(sel.get("trials_per_duplet", 0)),
        "seed": int(sel.get("seed", 0)), "noise_scale": 1.0,
        "max_collisions": int(record["config"].get("selection", {}).get("max_collisions", MAX_COLLISIONS)),
        "chunks": 0, "method": str(sel.get("method", "")), "race_first": 0, "race_z": 0.0,
        "n_trials": n_trials, "pool_size": int(sel.get("pool_size", 1)),
        "fallback_used": int(bool(sel.get("fallback_used", False))),
        "pooled_runs": np.asarray(sel.get("pooled_runs", []), np.int64),
        "seconds_per_member": float("nan"), "machine": record["provenance"]["machine"],
        "selection_rule": (f"the reference controller: the chosen controller of the {lab['scale']}-scale reference "
                           f"build (commit {lab['commit']}, datasets written {record['provenance']['built']}), "
                           f"read from {source}"),
        "members_dropped": 0, "member_trials_evaluated": 0, "seconds_per_trial": float("nan"),
        "paper_scale_estimate_core_hours": float("nan"),
        "paper_scale_estimate_note": "not measured here: no selection ran (chosen: reference)",
        "reference_record": source,
    }
    return ds


def reference_arguments(parser):
    """``sbotlab reference write DATA --out FILE``, ``sbotlab reference check FILE``, or
    ``sbotlab reference selection FILE --out selection.nc`` (the reference controller as selection's output)."""
    parser.add_argument("action", choices=("write", "check", "selection"),
                        help="write a record from a build, check one, or write its controller as a selection dataset")
    parser.add_argument("path", help="write: the build's data folder (data/<scale>); check, selection: the record")
    parser.add_argument("--out", default=None,
                        help=f"write: the record to write (default {RECORD}); selection: the dataset to write (required)")
    parser.add_argument("--workflow-config", default=None, help="selection: the resolved config, for provenance")
    parser.add_argument("--benchmarks", default=None,
                        help="write: the build's benchmark folder (default benchmarks/<scale> beside data/)")

    def run(args):
        if args.action == "selection":
            from sbotlab.data import contracts
            from sbotlab.settings.arguments import load_workflow_config, writable_output
            from sbotlab.data.io import write_dataset

            if args.out is None:
                from sbotlab.settings.arguments import UsageError

                raise UsageError("selection needs --out, the selection dataset to write")
            record = load(args.path)
            out = writable_output(args.out)
            write_dataset(selection_dataset(record, args.path), out, config=load_workflow_config(args.workflow_config),
                          contract=contracts.SELECTION)
            lab = label(record)
            print(f"wrote {out}: the reference controller (run {record['controller']['run']}, generation "
                  f"{record['controller']['generation']:,} of the {lab['scale']}-scale build {lab['commit']})")
        elif args.action == "write":
            path = write(args.path, args.out or RECORD, args.benchmarks)
            record = load(path)
            print(f"wrote {path} ({path.stat().st_size:,} bytes): scale {record['scale']}, "
                  f"commit {record['provenance']['commit'][:12]}")
        else:
            record = load(args.path)
            print(f"{args.path}: valid; scale {record['scale']}, commit {record['provenance']['commit'][:12]}, "
                  + ("stale: the result-deciding code changed since" if is_stale(record) else "current code"))
        return 0

    return run
