"""`chosen: reference`: the stages after selection analyse the committed reference controller, with no evolution."""
import json
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import copy_worktree, snakemake
from sbotlab.book import dag as book_dag, reference
from sbotlab.data import contracts
from sbotlab.settings import config
from sbotlab.tools import reproducibility
from sbotlab.tools import estimate

REPO = Path(__file__).resolve().parents[1]


def test_a_reference_build_has_a_folder_of_its_own():
    assert config.build_name({"scale": "quick"}) == "quick"
    assert config.build_name({"scale": "quick", "chosen": "evolved"}) == "quick"
    assert config.build_name({"scale": "quick", "chosen": "reference"}) == "quick-reference"


def test_the_schema_names_a_bad_choice():
    cfg = config.resolve({"scale": "test", "chosen": "mine"}, scales_dir=REPO / "config" / "scales")
    with pytest.raises(config.ConfigError, match="chosen"):
        config.validate(cfg)


def test_the_reference_book_is_the_full_books_chapters_after_selection_under_its_own_root():
    full = book_dag.chapters(REPO / "book")
    ref = book_dag.chapters(REPO / "book", book_dag.REFERENCE_TOC)
    assert next(iter(ref)) == "reference" and ref["reference"]
    assert set(ref) - {"reference"} <= set(full)
    # none of its chapters reads what only evolution and selection make
    for name in ref:
        read = set(book_dag.notebook_datasets(REPO / "book" / f"{name}.md")) if ref[name] else set()
        assert not read & {"evolution.nc", "run_findings.nc", "race_sample.nc", "pool_roles.nc",
                           "variants_summary.nc"}, (name, read)


@pytest.mark.slow
def test_without_a_record_the_workflow_stops_before_any_job(tmp_path):
    root = copy_worktree(tmp_path / "repo")
    (root / reference.RECORD).unlink(missing_ok=True)
    proc = snakemake(root, "-n", "--config", "scale=test", "chosen=reference", timeout=300, check=False)
    assert proc.returncode != 0
    assert "chosen: reference needs the reference build's record" in proc.stdout + proc.stderr


@pytest.mark.slow
def test_the_stages_after_selection_run_on_the_reference_controller(e2e_root, tmp_path):
    root = copy_worktree(tmp_path / "repo")
    record = root / reference.RECORD
    record.parent.mkdir(parents=True, exist_ok=True)
    reference.write(e2e_root / "data" / "test", record, e2e_root / "benchmarks" / "test")
    # A controller that is not the test build's own, so the check below can tell them apart.
    rec = reference.load(record)
    rec["controller"]["genotype"] = [float(g) for g in np.asarray(
        contracts.load_evolution(e2e_root / "data" / "test" / "evolution.nc").best_genotype.isel(run=0, generation=0),
        np.float32)]
    record.write_text(json.dumps(rec))
    args = ("--config", "scale=test", "chosen=reference")
    # The whole DAG, book and figures included, plans no evolution and no selection job, and every job it
    # plans reads this build's folders only, so every stage after selection analyses the reference controller ...
    plan = estimate._dry_run(root, *args)
    planned = set(re.findall(r"^(?:local)?rule (\w+):$", plan, re.M))
    assert {"posteval", "snapshots", "noise_sweep", "traces", "robot_tests", "scalability", "role_map",
            "figures_posteval", "book"} <= planned, planned
    assert not {r for r in planned if "evolve" in r or r.startswith("select")}, planned
    inputs = {f for line in re.findall(r"^    input: (.*)$", plan, re.M) for f in line.split(", ")}
    assert "data/test-reference/selection.nc" in inputs, sorted(inputs)
    assert not {f for f in inputs if f.split("/")[0] in ("data", "figures") and f.split("/")[1] != "test-reference"}
    # ... and two of its chapters, with the datasets they read, run on it (the other stages' rules are those of
    # every build, which the shared test-scale build runs).
    data, executed = root / "data" / "test-reference", root / "book" / "_executed" / "test-reference"
    datasets = ("selection.nc", "posteval.nc", "role_map.nc")
    snakemake(root, "--cores", "2", f"{executed.relative_to(root)}/reference.ipynb",
              f"{executed.relative_to(root)}/posteval.ipynb", *args)
    sel = contracts.load_selection(data / "selection.nc")
    assert np.array_equal(contracts.chosen_genotype(sel).astype(np.float32), reference.genotype(rec))
    # The post-evaluation ran on that genotype: a sample of its trials re-run from it is bitwise the same.
    check = reproducibility.rerun_posteval_sample(data / "posteval.nc", data / "selection.nc", n_trials=16)
    assert check["identical"] == check["n"] > 0
    for name in datasets:
        assert (data / name).exists(), name
    # No evolution and no selection ran.
    assert not (data / "evolution.nc").exists() and not (data / "runs").exists()
    assert not (data / "selection").exists() and not (root / "benchmarks" / "test-reference" / "evolve").exists()
    assert contracts.load_role_map(data / "role_map.nc").sizes["controller"] == 1
    assert "reference controller" in (executed / "reference.ipynb").read_text()
    assert "This build ran no evolution or selection of its own" in (executed / "posteval.ipynb").read_text()
    # The evolved build's folders are untouched.
    assert not (root / "data" / "test").exists()
