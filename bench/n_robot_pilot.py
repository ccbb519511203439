"""Evolved for N robots or cloned from two: a pilot reading of runs made by ``sbotlab evolve --n-robots N``.

    python bench/n_robot_pilot.py --evolved n3_run1.nc n3_run2.nc --cloned n2_run1.nc n2_run2.nc

Each run's best genotype of its last generation (or of ``--generation``) is tested as the scalability stage tests the chosen
controller (``sbotlab.stages.scalability``): ``--trials`` ring starts per robot count (neighbours
25-30 cm apart, orientations from Theta_8, the paper's noise), no collision limit, the robot-test
stage's time cap of 3,000 steps; one structure means all N robots joined by grips.  It prints one row
per run and robot count (one structure, any grip, the largest structure, time to the first grip,
penalised collisions, the three commonest shapes) with 95 % Clopper-Pearson intervals, and a JSON line of the same for a
measurement file.  A run's robot count is read from its ``evolution_config`` (2 when it names none).
"""
from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

import numpy as np

from sbotlab.analysis.statistics import binomial_ci
from sbotlab.data import io
from sbotlab.engine import swarm
from sbotlab.engine.params import WorldParams
from sbotlab.stages.scalability import graph_measures, trial_shape

TIME_CAP = 3000  # steps: robot_tests.time_cap at every scale, which the scalability stage reads
SEED = 7008  # the scalability stage's seed at the test and quick scales


def read_run(path: Path, generation: int | None = None) -> dict:
    """A run's best genotype of ``generation`` (0-based; None: its last) and its record up to there."""
    ds = io.open_dataset(path)
    settings = json.loads(ds.attrs["evolution_config"])
    g = ds.sizes["generation"] - 1 if generation is None else int(generation)
    if not 0 <= g < ds.sizes["generation"]:
        raise SystemExit(f"{path} holds generations 0-{ds.sizes['generation'] - 1}, not {generation}")
    best = ds.best_fitness.values[:g + 1]
    return {"run": path.name, "seed": int(settings["seed"]), "evolved_for": int(settings.get("n_robots", 2)),
            "generation": g, "best_F": float(best[-1]), "best_F_max": float(best.max()),
            "genotype": ds.best_genotype.values[g:g + 1]}


def test_controller(genotype, n_robots: int, trials: int) -> dict:
    starts = swarm.ring_starts(SEED, n_robots, trials)
    result = swarm.run(genotype, starts, TIME_CAP)
    m = graph_measures(result.grip_step >= 0)
    one, grip = int(m["one_structure"].sum()), int((result.first_grip_step >= 0).sum())
    first = result.first_grip_step[result.first_grip_step >= 0]
    shapes = Counter(trial_shape(g >= 0) for g in result.grip_step).most_common(3)
    return {"shapes": shapes, "n_robots": n_robots, "trials": trials, "one_structure": one, "one_ci": binomial_ci(one, trials),
            "any_grip": grip, "grip_ci": binomial_ci(grip, trials), "largest": float(m["largest"].mean()),
            "first_grip_s": float(np.median(first) * WorldParams().dt) if len(first) else float("nan"),
            "collisions": float(result.n_collisions.mean())}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--evolved", nargs="+", type=Path, default=[], help="runs evolved for N > 2 robots")
    p.add_argument("--cloned", nargs="+", type=Path, default=[], help="two-robot runs, their controller cloned")
    p.add_argument("--robots", nargs="+", type=int, default=[2, 3, 4, 6])
    p.add_argument("--trials", type=int, default=200)
    p.add_argument("--generation", type=int, default=None,
                   help="test each run's best of this generation (0-based; default: its last), to compare runs "
                        "of different lengths at the same generation")
    args = p.parse_args(argv)
    rows = []
    for path in [*args.evolved, *args.cloned]:
        run = read_run(path, args.generation)
        for n in args.robots:
            row = {k: v for k, v in run.items() if k != "genotype"} | test_controller(run["genotype"], n, args.trials)
            rows.append(row)
            lo, hi = row["one_ci"]
            print(f"{row['run']:>12} (evolved for {row['evolved_for']}, generation {row['generation']}, best F "
                  f"{row['best_F']:.1f}) N={n}: "
                  f"one structure {row['one_structure']}/{row['trials']} [{lo:.0%}, {hi:.0%}], any grip "
                  f"{row['any_grip']}/{row['trials']}, largest {row['largest']:.2f}, first grip "
                  f"{row['first_grip_s']:.0f} s, collisions {row['collisions']:.0f}; "
                  + ", ".join(f"{name} {k}" for name, k in row["shapes"]), flush=True)
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
