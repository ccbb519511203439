"""``sbotlab demo``: run and print one trial with a random controller (a smoke test of the engine)."""
from __future__ import annotations

import numpy as np

from sbotlab.settings.arguments import UsageError


def demo_arguments(p):
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--alpha", type=float, default=0.0, help="degrees")
    p.add_argument("--beta", type=float, default=90.0, help="degrees")
    return run


def run(args):
    from sbotlab.engine import ctrnn, evaluate

    try:
        trials = evaluate.make_trials(args.seed, np.radians([[args.alpha, args.beta]]), 1)
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    genotype = np.random.default_rng(args.seed).uniform(-ctrnn.GENE_RANGE, ctrnn.GENE_RANGE, ctrnn.GENOTYPE_LENGTH)
    ds = evaluate.evaluate(genotype, trials)
    rec = ds.isel(genotype=0, trial=0)
    for name in ("F", "A", "C", "S", "d_rr", "n_collisions", "gripped", "gripper", "end_step", "gs_steps"):
        print(f"{name:>13}: {rec[name].item()}")
    return 0
