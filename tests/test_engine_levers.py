"""bench/engine_levers.py: its bitwise check compares layouts row by row, and can fail."""
import importlib.util
from pathlib import Path

import numpy as np

from sbotlab.engine import ctrnn

_PATH = Path(__file__).resolve().parents[1] / "bench" / "engine_levers.py"


def _levers():
    spec = importlib.util.spec_from_file_location("engine_levers", _PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_shared_weight_layout_matches_the_engine_layout_row_by_row_and_a_wrong_genotype_does_not():
    lv = _levers()
    genotypes = np.random.default_rng(3).uniform(-10, 10, (64, ctrnn.GENOTYPE_LENGTH)).astype(np.float32)
    net, shape, row_g = lv._block("shared-genotypes-inner", 128, 8, genotypes)
    ref_net, ref_shape, _ = lv._block("rows", 128, 8, genotypes)
    steps = 60
    shared = lv._final_by_row(net, shape, row_g, steps)
    engine = lv._final_by_row(ref_net, ref_shape, np.sort(row_g), steps)
    assert all(np.array_equal(a, b) for a, b in zip(shared, engine))
    # The same check on a layout whose first genotype is another network: it must see it.
    wrong = genotypes.copy()
    wrong[0] = genotypes[1]
    net_wrong, _, _ = lv._block("shared-genotypes-inner", 128, 8, wrong)
    moved = lv._final_by_row(net_wrong, shape, row_g, steps)
    assert not all(np.array_equal(a, b) for a, b in zip(moved, engine))
