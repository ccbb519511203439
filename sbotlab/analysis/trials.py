"""Trial building: the controller the stages run and the trial sets they run it on.

Layer: lower (trial building).  Stage modules import it; it imports no stage.

The conditions of Theta_8 (``CONDITIONS``; ``condition_duplets`` says which
duplets each holds) get round-robin trials: trial i uses duplet ``i mod m``,
repeat ``i div m``.  The symmetric and symmetric+1 conditions share one key
stream, so their trials differ only by s-bot L's 1 degree.
"""
from __future__ import annotations

import numpy as np

from sbotlab.data import contracts

CONDITIONS = ("asymmetric", "symmetric", "symmetric+1")
# Key streams under a seed: symmetric and symmetric+1 share one.
_STREAMS = {"asymmetric": 0, "symmetric": 1, "symmetric+1": 1}
OFFSET_DEG = 1.0


def load_chosen_genotype(path) -> tuple[np.ndarray, dict]:
    """The selected controller in ``selection.nc`` (or an N-robot study's ``swarm_selection.nc``): (genotype (263,),
    info dict).

    ``info`` says where it came from: the file, the variable and the chosen
    run and generation.  Raises DatasetError naming the file when it is
    missing, unreadable, breaks its contract or holds no usable genotype.
    """
    sel = contracts.load_chosen(path)
    genotype = contracts.chosen_genotype(sel, f"dataset {path}")
    info = {"source": str(path), "variable": "chosen_genotype",
            "chosen_run": int(sel["chosen_run"].item()), "chosen_generation": int(sel["chosen_generation"].item())}
    return genotype, info


def theta_trials(theta_n: int, trials_per_duplet: int, seed: int):
    """Every Theta_n duplet ``trials_per_duplet`` times, keyed by ``seed``: (Trials, duplets in radians)."""
    from sbotlab.engine import evaluate, orientations

    d = orientations.duplets(theta_n)
    return evaluate.make_trials(seed, d, trials_per_duplet), d


def condition_duplets(condition: str) -> np.ndarray:
    """The (alpha, beta) duplets of a condition, radians."""
    from sbotlab.engine import orientations
    from sbotlab.data import paper

    d = orientations.duplets(paper.NOISE_THETA_N)
    sym = orientations.is_symmetric(d)
    if condition == "asymmetric":
        return d[~sym]
    if condition == "symmetric":
        return d[sym]
    if condition == "symmetric+1":
        s = d[sym].copy()
        s[:, 0] += np.radians(OFFSET_DEG)  # alpha = beta + 1 degree
        return s
    raise ValueError(f"condition must be one of {', '.join(CONDITIONS)}; got {condition!r}")


def round_robin_trials(seed: int, duplets, n_trials: int, stream=()):
    """``n_trials`` trials spread over ``duplets``: trial i has duplet i mod m and repeat i div m."""
    from sbotlab.engine import evaluate

    m = len(duplets)
    repeats = -(-int(n_trials) // m)
    trials = evaluate.make_trials(seed, duplets, repeats, stream=stream)
    # make_trials orders by (duplet, repeat); reorder by (repeat, duplet).
    order = np.lexsort((trials.duplet, trials.repeat))[: int(n_trials)]
    return trials.subset(order)


def condition_trials(condition: str, n_trials: int, seed: int):
    """``n_trials`` round-robin trials of a condition, on the condition's key stream under ``seed``."""
    return round_robin_trials(seed, condition_duplets(condition), n_trials, stream=(_STREAMS[condition],))


def trace_trials(n_trials: int, seed: int):
    """(Trials, condition names per trial): first half asymmetric, second half symmetric (the traced trials)."""
    from sbotlab.engine import evaluate

    n_trials = int(n_trials)
    if n_trials < 2:
        raise ValueError(f"phases need at least 2 trials (one per condition), got {n_trials}")
    n_asym = n_trials - n_trials // 2
    parts = [condition_trials("asymmetric", n_asym, seed), condition_trials("symmetric", n_trials - n_asym, seed)]
    trials = evaluate.Trials(*(np.concatenate([a, b]) for a, b in zip(*parts)))
    names = np.array(["asymmetric"] * n_asym + ["symmetric"] * (n_trials - n_asym))
    return trials, names
