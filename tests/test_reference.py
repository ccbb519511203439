"""The reference build record (sbotlab.book.reference): written from a build, checked on load, shown in the book."""
import copy
import json
import subprocess

import numpy as np
import pytest

from sbotlab import cli
from sbotlab.book import chapter, compare, reference
from sbotlab.data import contracts
from sbotlab.engine import ctrnn


def _record(**changes) -> dict:
    """A small valid record, built by hand; ``changes`` maps dotted keys to new values (None deletes)."""
    rec = {
        "format": reference.FORMAT, "version": reference.VERSION, "scale": "paper",
        "provenance": {"commit": "0123456789abcdef", "written": "2026-12-23T10:00:00+00:00",
                       "built": "2026-12-22T06:00:00+00:00 to 2026-12-22T11:00:00+00:00", "machine": "a machine",
                       "sbotlab_version": "0.1.0", "config_digest": "c" * 64, "code_digest": reference.code_digest(),
                       "engine_code_digest": reference.code_digest(patterns=reference.ENGINE_CODE),
                       "analysis_code_digest": reference.code_digest(patterns=reference.ANALYSIS_CODE),
                       "code_digest_from": "commit 0123456789abcdef"},
        "config": {"scale": "paper"}, "stages": {"evolve": {"jobs": 20, "cpu_s": 1.0, "wall_s": 1.0, "max_rss_mb": 1.0}},
        "scorecard": [{"claim": "runs reaching F = 100", "paper": "4 of 20 (20 %)", "build": "6 of 20 [12 %, 54 %]",
                       "scale": "20 runs × 10,000 generations", "verdict": compare.REPRODUCED, "reason": "",
                       "chapter": "evolution", "across_runs": ""}],
        "runs": [{"run": 1, "reached_F100": True, "first_generation_F100": 440, "max_fitness": 100.0}],
        "run_findings": [],
        "controller": {"genotype": [0.25] * ctrnn.GENOTYPE_LENGTH, "run": 1, "generation": 9950, "mean_fitness": 90.0,
                       "success_rate": 0.97, "selection": {}, "engine_check": {"digest": "d" * 64, "n_trials": 40}},
    }
    for dotted, value in changes.items():
        *path, last = dotted.split(".")
        node = rec
        for key in path:
            node = node[key]
        if value is None:
            del node[last]
        else:
            node[last] = value
    return rec


def test_a_hand_made_record_is_valid():
    assert reference.problems(_record()) == []


@pytest.mark.parametrize("changes, message", [
    ({"controller.genotype": [0.25] * 262}, "'controller.genotype' must hold 263 genes, got 262"),
    ({"controller.genotype": [float("nan")] * 263}, "not a finite number"),
    ({"controller.genotype": "abc"}, "'controller.genotype' must be list"),
    ({"provenance.commit": None}, "'provenance.commit' is missing"),
    ({"provenance.code_digest": ""}, "'provenance.code_digest' is empty"),
    ({"provenance": None}, "'provenance' is missing"),
    ({"format": "something else"}, "'format' must be 'sbotlab-reference'"),
    ({"version": 99}, "'version' 99 is not this package's"),
    ({"controller.run": "1"}, "'controller.run' must be int"),
    ({"scorecard": [{"claim": "x", "build": "y", "verdict": "maybe"}]}, "'scorecard[0].verdict' must be one of"),
])
def test_a_tampered_record_fails_with_a_message_naming_the_field(tmp_path, changes, message):
    path = tmp_path / "reference.json"
    path.write_text(json.dumps(_record(**changes)))
    with pytest.raises(reference.ReferenceError, match="is not valid") as info:
        reference.load(path)
    assert message in str(info.value) and str(path) in str(info.value)


def test_a_missing_or_unreadable_record_names_its_file(tmp_path):
    with pytest.raises(reference.ReferenceError, match="not found"):
        reference.load(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(reference.ReferenceError, match=f"cannot read reference record {bad}"):
        reference.load(bad)
    assert cli.main(["reference", "check", str(bad)]) == 1


def test_the_scorecard_shows_the_reference_column_and_marks_a_stale_one():
    row = compare.Row("runs reaching F = 100", "4 of 20 (20 %)", "2 of 2 [16 %, 100 %]", "2 runs × 10,000 generations",
                      compare.Verdict(compare.NOT_COMPARABLE, "runs: 2, 5 needed"), "evolution")
    current = _record()
    table = chapter.ScorecardTable([row], reference=current)
    html = table._repr_html_()
    assert "paper scale (reference build, 2026-12-22, 0123456)" in html
    assert "6 of 20 [12 %, 54 %]" in html and "stale" not in html
    assert "6 of 20 [12 %, 54 %] (20 runs × 10,000 generations): reproduced" in table.to_markdown()
    stale = _record(**{"provenance.code_digest": "0" * 64})
    html = chapter.ScorecardTable([row], reference=stale)._repr_html_()
    assert 'class="sbotlab-stale"' in html and chapter.STALE_NOTE in html
    assert chapter.STALE_NOTE in chapter.ScorecardTable([row], reference=stale).to_markdown()
    # A claim the reference does not hold gets a dash; without a reference there is no column.
    other = compare.Row("another claim", "", "", "", compare.Verdict(compare.REPRODUCED), "posteval")
    assert "<td>–</td>" in chapter.ScorecardTable([other], reference=current)._repr_html_()
    assert "reference build" not in chapter.ScorecardTable([row])._repr_html_()


def test_a_stale_record_says_which_part_of_the_code_changed():
    assert reference.changed_parts(_record()) == []
    assert reference.changed_parts(_record(**{"provenance.analysis_code_digest": "0" * 64})) == [
        "the settings, stages and analyses"]
    assert reference.changed_parts(_record(**{"provenance.engine_code_digest": "0" * 64})) == ["the engine and GA"]


def test_the_code_digest_covers_the_result_code_and_only_it(tmp_path):
    package = tmp_path / "sbotlab"
    for layer in ("engine", "stages", "book"):
        (package / layer).mkdir(parents=True)
    (package / "engine" / "world.py").write_text("x = 1\n")
    (package / "stages" / "noise.py").write_text("y = 2\n")
    (package / "book" / "chapter.py").write_text("z = 3\n")
    before = reference.code_digest(package)
    (package / "book" / "chapter.py").write_text("z = 4\n")  # shows results only
    assert reference.code_digest(package) == before
    (package / "stages" / "noise.py").write_text("y = 3\n")
    assert reference.code_digest(package) != before
    before = reference.code_digest(package)
    (package / "engine" / "world.py").write_text("x = 2\n")
    assert reference.code_digest(package) != before


def test_the_digest_of_a_commit_is_read_from_git():
    assert reference.commit_code_digest("0123abc-dirty") is None
    assert reference.commit_code_digest("0" * 40) is None  # not a commit of this repository
    changed = [subprocess.run(cmd, cwd=reference.PACKAGE, capture_output=True, text=True)
               for cmd in (["git", "diff", "--name-only", "--relative", "HEAD"],
                           ["git", "ls-files", "--others", "--exclude-standard"])]
    if any(c.returncode != 0 for c in changed):
        pytest.skip("not a git checkout")
    if reference._result_files(name for c in changed for name in c.stdout.splitlines()):
        pytest.skip("the result code has uncommitted changes: HEAD's code is not the working tree's")
    assert reference.commit_code_digest("HEAD") == reference.code_digest()


@pytest.mark.slow
def test_the_record_of_the_test_build_holds_its_scorecard_controller_and_provenance(e2e_root, tmp_path):
    data = e2e_root / "data" / "test"
    out = tmp_path / "reference.json"
    assert cli.main(["reference", "write", str(data), "--out", str(out),
                     "--benchmarks", str(e2e_root / "benchmarks" / "test")]) == 0
    rec = reference.load(out)
    assert out.stat().st_size < reference.MAX_BYTES
    sel = contracts.load_selection(data / "selection.nc")
    assert np.array_equal(reference.genotype(rec), contracts.chosen_genotype(sel).astype(np.float32))
    assert (rec["controller"]["run"], rec["controller"]["generation"]) == (int(sel.chosen_run),
                                                                           int(sel.chosen_generation))
    rows = compare.scorecard(data)
    assert [(r["claim"], r["build"], r["verdict"]) for r in rec["scorecard"]] == [
        (r.claim, r.build, r.verdict.status) for r in rows]
    evo = contracts.load_evolution(data / "evolution.nc")
    assert [r["reached_F100"] for r in rec["runs"]] == [bool(v) for v in evo.reached_F100.values]
    assert rec["stages"]["evolve"]["jobs"] == int(evo.sizes["run"])
    assert rec["provenance"]["commit"] == sel.attrs["git_commit"]
    assert reference.engine_reproduces(rec)  # the engine that made it gives its check trials bit for bit
    tampered = copy.deepcopy(rec)
    tampered["controller"]["genotype"][0] += 1.0
    assert not reference.engine_reproduces(tampered)
