"""Stage settings for tests: the test scale's, with a test's changes on top."""
from pathlib import Path

from sbotlab.evolution import evolve
from sbotlab.settings import config, sections

REPO = Path(__file__).resolve().parents[1]
TEST_SCALE = config.resolve({"scale": "test"}, scales_dir=REPO / "config" / "scales")


def run_config(seed: int, **changes) -> evolve.RunConfig:
    """One evolutionary run of the test scale's evolution settings, with ``changes`` (config keys)."""
    return evolve.RunConfig(seed, sections.EvolutionConfig.from_config(TEST_SCALE).replace(**changes))
