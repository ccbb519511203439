"""The scalability stage (sbotlab.stages.scalability): structures and shapes of hand-made grip graphs, the
per-trial measures, the summaries and the verdict, the examples' rule, the stage's plumbing on a stand-in
engine, its config and its chapter."""
from __future__ import annotations

import re
import sys
import types
from typing import NamedTuple

import numpy as np
import pytest

import sbotlab.engine
from sbotlab.analysis import statistics
from sbotlab.data import contracts, io
from sbotlab.plots.scalability import SHAPE_NS
from sbotlab.settings import config, sections
from sbotlab.stages import scalability as sc

from conftest import REPO


def graph(n, *grips):
    """An (n, n) grip graph from (gripper, gripped) pairs."""
    g = np.zeros((n, n), bool)
    for i, j in grips:
        g[i, j] = True
    return g


# ------------------------------------------------------------------ shapes


@pytest.mark.parametrize("n, grips, shape", [
    (1, [], "single"),
    (2, [(0, 1)], "pair"),
    (3, [], "3 singles"),
    (3, [(2, 0)], "pair + single"),
    (3, [(0, 1), (1, 2)], "chain-3"),
    (3, [(0, 1), (2, 1)], "star-3"),  # robot 1 gripped by both others
    (4, [(0, 1), (1, 2), (3, 0)], "chain-4"),  # 3 -> 0 -> 1 -> 2
    (4, [(0, 3), (1, 3), (2, 3)], "star-4"),
    (4, [(0, 1), (2, 1)], "star-3 + single"),
    (4, [(0, 1), (3, 2)], "2 pairs"),
    (4, [(1, 0)], "pair + 2 singles"),
    (4, [(0, 1), (2, 1), (1, 3)], "tree-4"),  # two grip robot 1, which grips robot 3
    (3, [(0, 1), (1, 2), (2, 0)], "ring-3"),
    (4, [(0, 1), (1, 2), (2, 0), (3, 0)], "looped-4"),
    (6, [(0, 1), (1, 2), (3, 4)], "chain-3 + pair + single"),
    (6, [(0, 1), (2, 3), (4, 5)], "3 pairs"),
])
def test_trial_shape_names_each_structure(n, grips, shape):
    assert sc.trial_shape(graph(n, *grips)) == shape


def test_component_shape_refuses_a_graph_of_two_structures():
    with pytest.raises(ValueError, match="one connected structure"):
        sc.component_shape(graph(4, (0, 1), (2, 3)))


@pytest.mark.parametrize("g, message", [
    (graph(3, (0, 1), (0, 2)), "one gripper"),
    (graph(2, (1, 1)), "grip itself"),
    (np.zeros((2, 3), bool), "square"),
])
def test_impossible_grip_graphs_are_refused(g, message):
    with pytest.raises(ValueError, match=message):
        sc.trial_shape(g)


def test_structures_follow_grips_in_either_direction():
    assert sc.structures(graph(5, (1, 0), (2, 0), (4, 3))).tolist() == [0, 0, 0, 3, 3]
    assert sc.structures(graph(3)).tolist() == [0, 1, 2]


# ------------------------------------------------------------------ measures


def test_graph_measures_of_hand_made_trials():
    g = np.stack([graph(4, (0, 1), (1, 2), (3, 0)),  # one chain of four
                  graph(4, (0, 1), (3, 2)),  # two pairs
                  graph(4, (1, 0)),  # a pair, two robots alone
                  graph(4)])  # nothing
    m = sc.graph_measures(g)
    assert m["n_grips"].tolist() == [3, 2, 1, 0]
    assert m["largest"].tolist() == [4, 2, 2, 1]
    assert m["one_structure"].tolist() == [True, False, False, False]
    assert m["n_structures"].tolist() == [1, 2, 1, 0]
    assert m["n_alone"].tolist() == [0, 0, 2, 4]


def _dataset(n_robots=(2, 4), shapes=None, one=None, largest=None, steps=None, first=None, grips=None, trials=3,
             **extra):
    """A scalability dataset of hand-set per-trial values (``trials`` per N)."""
    k, t = len(n_robots), trials
    n_max = max(n_robots)
    values = {
        "n_robots": list(n_robots),
        "one_structure": np.asarray(one if one is not None else np.zeros((k, t), bool)),
        "largest": np.asarray(largest if largest is not None else np.ones((k, t), int)),
        "steps": np.asarray(steps if steps is not None else np.full((k, t), 100)),
        "first_grip_step": np.asarray(first if first is not None else np.full((k, t), -1)),
        "n_grips": np.asarray(grips if grips is not None else np.zeros((k, t), int)),
        "shape": np.asarray(shapes if shapes is not None else np.full((k, t), "x")),
        "example": list(sc.EXAMPLES),
        **extra,
    }
    values["time_to_first_grip"] = np.where(values["first_grip_step"] >= 0, values["first_grip_step"] * 0.2, np.nan)
    return contracts.SCALABILITY.build(sizes={"robot": n_max, "other": n_max, "xy": 2, "step": 1}, **values)


def test_summary_counts_and_intervals():
    ds = _dataset(one=[[True, True, True], [True, False, False]], largest=[[2, 2, 2], [4, 2, 1]],
                  first=[[5, 10, 15], [20, -1, 30]])
    two, four = sc.summary(ds)
    assert (two["n_robots"], two["trials"], two["one_structure"], two["any_grip"]) == (2, 3, 3, 3)
    assert (four["one_structure"], four["any_grip"]) == (1, 2)
    assert (four["one_structure_low"], four["one_structure_high"]) == statistics.binomial_ci(1, 3)
    assert (two["any_grip_low"], two["any_grip_high"]) == statistics.binomial_ci(3, 3)
    assert four["largest"] == pytest.approx(7 / 3) and four["largest_low"] <= 7 / 3 <= four["largest_high"]
    assert two["time_to_first_grip"] == pytest.approx(2.0)  # median of 1, 2, 3 s
    assert (two["stuck"], four["stuck"]) == (0, 0)
    stuck = _dataset(one=[[True, False, False], [False, False, False]], n_collisions=[[90, 60, 40], [51, 50, 0]])
    assert [r["stuck"] for r in sc.summary(stuck)] == [1, 1]  # more than half of the 100 steps, without one structure
    assert four["time_to_first_grip"] == pytest.approx(5.0)  # only the trials with a grip


def test_shape_counts_most_frequent_first():
    ds = _dataset(n_robots=(3, 4), shapes=[["chain-3", "pair + single", "chain-3"], ["2 pairs"] * 3])
    assert sc.shape_counts(ds, 3) == [("chain-3", 2), ("pair + single", 1)]
    assert sc.shape_counts(ds, 4) == [("2 pairs", 3)]
    assert sc.shape_counts(ds, 6) == []


def test_verdict_is_written_from_the_data():
    many = _dataset(n_robots=(3, 4), one=np.ones((2, 20), bool), first=np.full((2, 20), 5), trials=20)
    text = sc.verdict(many)
    assert text.startswith("Yes") and "in most trials at every N all robots join" in text and "20 of 20 trials" in text
    none = sc.verdict(_dataset(n_robots=(3, 4), trials=20))
    assert none.startswith("No") and "exception" in none and "0 of 20 trials formed at least one grip" in none
    # pairs at every N but one structure only with 3: the verdict says which N does what
    first = np.full((2, 20), 5)
    mixed = sc.verdict(_dataset(n_robots=(3, 4), one=[[True] * 20, [False] * 20], first=first, trials=20))
    assert "One single structure forms in most trials with 3 robots; forms in few trials with 4 robots." in mixed
    few = sc.verdict(_dataset(n_robots=(3, 4), one=np.ones((2, 3), bool), first=np.full((2, 3), 5)))
    assert few.startswith("This build's trials are too few")  # 3 of 3: the interval still holds one half
    rare = sc.verdict(_dataset(n_robots=(3, 4), first=[[5] + [-1] * 19, [5] * 10 + [-1] * 10], trials=20))
    assert rare.startswith("Rarely: few trials form a grip with 3 robots; not settled with 4 robots.")
    assert "cannot answer" in sc.verdict(_dataset(n_robots=(2,)))


def test_examples_follow_the_documented_rule():
    ds = _dataset(n_robots=(2, 4), one=[[True] * 3, [False, True, True]], steps=[[5] * 3, [300, 90, 40]],
                  largest=[[2] * 3, [3, 4, 4]])
    assert sc.example_n([2, 3, 6]) == 3 and sc.example_n([2, 6]) == 6 and sc.example_n([3, 5]) == 5
    assert sc.pick_examples(ds) == {"structure": 2, "failure": 0}  # the earliest one structure; the only failure
    ds = _dataset(n_robots=(4,), one=[[False] * 3], largest=[[3, 2, 2]], grips=[[2, 1, 1]])
    assert sc.pick_examples(ds) == {"structure": 0, "failure": 1}  # the largest structure; the smallest, then first


# ------------------------------------------------------------------ the stage, on a stand-in engine


class Starts(NamedTuple):
    pos: np.ndarray
    alpha: np.ndarray
    keys: np.ndarray


class Result(NamedTuple):
    grip_step: np.ndarray
    first_grip_step: np.ndarray
    n_collisions: np.ndarray
    steps: np.ndarray
    pos: np.ndarray | None = None
    head: np.ndarray | None = None
    aperture: np.ndarray | None = None


def _fake_engine():
    """sbotlab.engine.swarm's interface: in even trials (key[1] even) robot i grips robot i + 1 at step 10 + i (one chain),
    in odd ones nobody grips."""
    def ring_starts(seed, n_robots, n_trials, spacing=(25.0, 30.0), orientations=8):
        angle = 2 * np.pi * np.arange(n_robots) / n_robots
        radius = spacing[0] / (2 * np.sin(np.pi / n_robots))
        pos = np.broadcast_to(radius * np.stack([np.cos(angle), np.sin(angle)], -1), (n_trials, n_robots, 2))
        keys = np.stack([np.full(n_trials, seed), np.arange(n_trials)], -1).astype(np.uint32)
        return Starts(pos.astype(np.float32), np.zeros((n_trials, n_robots), np.float32), keys)

    def run(genotype, starts, max_steps, world_overrides=None, noise_scale=1.0, frames=False):
        t, n = starts.alpha.shape
        grip = np.full((t, n, n), -1, np.int32)
        chained = starts.keys[:, 1] % 2 == 0
        for i in range(n - 1):
            grip[chained, i, i + 1] = 10 + i
        steps = np.where(chained, 10 + n - 2, max_steps).astype(np.int32)
        first = np.where(chained, 10, -1).astype(np.int32)
        rec = {}
        if frames:
            s = max_steps + 1
            rec = {"pos": np.broadcast_to(starts.pos[:, None], (t, s, n, 2)).copy(),
                   "head": np.tile(np.array([1.0, 0.0], np.float32), (t, s, n, 1)),
                   "aperture": np.ones((t, s, n), np.float32)}
        return Result(grip, first, np.arange(t, dtype=np.int32), steps, **rec)

    return types.SimpleNamespace(ring_starts=ring_starts, run=run, Starts=Starts, Result=Result)


@pytest.fixture
def fake_engine(monkeypatch):
    fake = _fake_engine()
    monkeypatch.setitem(sys.modules, "sbotlab.engine.swarm", fake)
    monkeypatch.setattr(sbotlab.engine, "swarm", fake, raising=False)
    return fake


def test_the_stage_derives_its_measures_from_the_engine_s_grips(fake_engine, tmp_path):
    cfg = {"n_robots": [2, 4], "trials": 3, "spacing": [25.0, 30.0], "seed": 9}
    ds = sc.scalability(np.zeros(263), cfg, time_cap=50, seed=9)
    ds.attrs.update({f"selection_{k}": v for k, v in
                     {"source": "s.nc", "variable": "chosen_genotype", "chosen_run": 1, "chosen_generation": 2}.items()})
    io.write_dataset(ds, tmp_path / "scalability.nc", config={}, seed=9, contract=contracts.SCALABILITY)
    back = contracts.load_scalability(tmp_path / "scalability.nc")
    assert back.one_structure.values.tolist() == [[True, False, True], [True, False, True]]
    assert back.largest.values.tolist() == [[2, 1, 2], [4, 1, 4]]
    assert back["shape"].values.tolist() == [["pair", "2 singles", "pair"], ["chain-4", "4 singles", "chain-4"]]
    assert back.n_alone.values[1].tolist() == [0, 4, 0] and back.steps.values[1].tolist() == [12, 50, 12]
    assert back.grip_step.values[0, 0, 2:].max() == -1  # robots beyond N = 2 are padding
    assert np.isnan(back.start_pos.values[0, :, 2:]).all()
    assert back.start_spacing.values == pytest.approx(25.0)
    np.testing.assert_allclose(back.time_to_first_grip.values[:, 0], 10 * back.dt_s)
    assert back.time_cap_steps == 50 and back.example_n_robots == 4
    # the examples: trial 0 (one structure, earliest) and trial 1 (the only failure), recorded to their last step
    assert back.example_trial.values.tolist() == [0, 1] and back.example_end_step.values.tolist() == [12, 50]
    assert back.example_grip_step.values[0, 2, 3] == 12 and np.isfinite(back.example_pos.values[1, 50, :4]).all()


def test_a_bad_config_is_refused_before_any_trial(fake_engine):
    from sbotlab.settings.arguments import UsageError

    with pytest.raises(UsageError, match="n_robots"):
        sc.scalability(np.zeros(263), {"n_robots": [1], "trials": 3, "spacing": [25.0, 30.0], "seed": 1}, 50, 1)
    with pytest.raises(UsageError, match="spacing"):
        sc.scalability(np.zeros(263), {"n_robots": [3], "trials": 3, "spacing": [30.0, 25.0], "seed": 1}, 50, 1)


# ------------------------------------------------------------------ config


def test_every_scale_has_a_valid_section_and_the_time_cap_is_the_robot_tests_one():
    for scale in config.SCALES:
        cfg = config.workflow_config(overrides={"scale": scale})
        section = sections.ScalabilityConfig.from_config(cfg)
        # every scale compares the paper's two robots with more; the study's scales also hold every count
        # whose structures the chapter shows (the test scale keeps two counts: each is a program to compile)
        assert 2 in section.n_robots and max(section.n_robots) > 2
        if scale != "test":
            assert set(SHAPE_NS) <= set(section.n_robots), scale
    assert "time_cap" not in sections.ScalabilityConfig.keys(), "one time cap: robot_tests.time_cap"
    import argparse

    parser = argparse.ArgumentParser()
    sc.scalability_arguments(parser)
    options = {s for a in parser._actions for s in a.option_strings}
    assert {"--n-robots", "--trials", "--spacing", "--seed", "--time-cap"} <= options


# ------------------------------------------------------------------ the chapter


def _prose(path) -> str:
    """A chapter's markdown without its front matter and code cells."""
    text = path.read_text()
    text = text.split("---", 2)[2]
    return re.sub(r"```\{code-cell\}.*?```", "", text, flags=re.S)


def test_the_chapter_types_in_no_number():
    """Every number the chapter shows comes from the dataset: its prose holds no digit (but section numbers)."""
    prose = _prose(REPO / "book" / "scalability.md")
    prose = re.sub(r"sections? \d+(\.\d+)?( and \d+(\.\d+)?)?", "", prose)
    found = re.findall(r".{0,30}\d.{0,30}", prose)
    assert not found, f"typed-in numbers in book/scalability.md: {found}"


def test_the_no_number_check_can_fail(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("---\na: 1\n---\n# T\n\nIn 97 % of trials.\n```{code-cell} ipython3\nx = 3\n```\n")
    assert re.findall(r"\d", _prose(page)) == ["9", "7"]
