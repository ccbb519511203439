"""The paper's method constants (sbotlab/data/paper.py) are the ones the paper scale, the engine, the GA and the
commands run with ``--scale paper`` use."""
from __future__ import annotations

import argparse
from pathlib import Path

import yaml

from sbotlab import cli
from sbotlab.data import paper
from sbotlab.engine import fitness, world
from sbotlab.evolution import ga
from sbotlab.settings import config, sections

SCALE = yaml.safe_load((Path(__file__).resolve().parents[1] / "config/scales/paper.yaml").read_text())


def _defaults(command: str, *required: str) -> argparse.Namespace:
    """The options a command gets when only ``required`` ones (and ``--scale paper``) are given."""
    parser = argparse.ArgumentParser()
    cli.resolve(cli.COMMANDS[command][0])(parser)
    return parser.parse_args([*required, "--scale", "paper"])


def test_the_paper_scale_is_the_papers_method():
    ev, sel, post = SCALE["evolution"], SCALE["selection"], SCALE["posteval"]
    assert (ev["population"], ev["n_parents"], ev["copies"], ev["mutation_rate"]) == (
        paper.POPULATION, paper.N_PARENTS, paper.COPIES, paper.MUTATION_RATE)
    assert (ev["theta_n"], ev["trials_per_duplet"]) == (paper.EVOLUTION_THETA_N, paper.EVOLUTION_TRIALS_PER_DUPLET)
    assert (sel["theta_n"], sel["trials_per_duplet"], sel["first_generation"]) == (
        paper.SELECTION_THETA_N, paper.SELECTION_TRIALS_PER_DUPLET, paper.POOL_FIRST_GENERATION)
    assert (post["theta_n"], post["trials_per_duplet"]) == (paper.POSTEVAL_THETA_N, paper.POSTEVAL_TRIALS_PER_DUPLET)
    assert ev["runs"] == paper.value(paper.EVOLUTION, "runs")
    assert ev["generations"] == paper.value(paper.EVOLUTION, "generations")


def test_engine_and_ga_defaults_are_the_papers():
    w = world.WorldParams()
    assert (w.max_steps, w.max_collisions, fitness.MAX_COLLISIONS) == (250, 20, 20)
    g = ga.GAParams()
    assert (g.population, g.n_parents, g.copies, g.mutation_rate) == (100, 5, 20, 0.25)
    c = sections.EvolutionConfig.from_config(config.resolve({"scale": "paper"}, scales_dir=config.ROOT / "config/scales"))
    assert (c.ga.population, c.theta_n, c.trials_per_duplet) == (100, 4, 4)
    assert paper.value(paper.EVOLUTION, "trials_per_genotype") == 40
    assert paper.value(paper.SELECTION, "trials") == 36_000


def test_command_line_defaults_are_the_papers():
    args = _defaults("select-chunk", "--evolution", "e.nc", "--out", "c.nc", "--chunk", "0")
    (sel,), _ = sections.from_args(args, sections.SelectionConfig)
    assert (sel.first_generation, sel.theta_n, sel.trials_per_duplet, args.max_collisions) == (5000, 8, 1000, 20)
    (post,), _ = sections.from_args(_defaults("posteval", "--selection", "s.nc", "--out", "p.nc"), sections.PostevalConfig)
    assert (post.theta_n, post.trials_per_duplet) == (8, 1000)
