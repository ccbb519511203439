"""Raced against exhaustive selection on one evolution dataset: the same pick or not, and the speed-up.

    python bench/selection_race.py data/quick/evolution.nc --scale quick

Runs both methods with the scale's selection settings (one chunk each, each
twice, the second run timed so that compilation is left out; wall and CPU
time of this process), then reports both picks, whether the
raced pick's mean fitness on the whole trial set lies within the 95 %
confidence interval of the exhaustive winner's, and the time each took.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("evolution")
    p.add_argument("--scale", default="quick")
    p.add_argument("--json", default=None, help="also write the result here")
    args = p.parse_args(argv)

    import xarray as xr

    from sbotlab.settings import config as cfg
    from sbotlab.stages import selection
    from sbotlab.analysis.trials import theta_trials

    root = Path(__file__).resolve().parents[1]
    sel = cfg.resolve({"scale": args.scale}, scales_dir=root / "config" / "scales")["selection"]
    evo = selection.check_evolution(xr.open_dataset(args.evolution))
    common = dict(first_generation=sel["first_generation"], stride=sel["stride"], theta_n=sel["theta_n"],
                  trials_per_duplet=sel["trials_per_duplet"], seed=sel["seed"])
    out = {}
    for method in ("exhaustive", "racing", "exhaustive", "racing"):
        # Each method runs twice; the second run is timed, so neither pays for compilation.
        t0, c0 = time.perf_counter(), time.process_time()
        ds = selection.chunk_dataset(evo, 0, 1, **common, method=method, race_first=sel["race_first"],
                                     race_z=sel["race_z"])
        out[method] = {"ds": ds, "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}
    # The exhaustive chunk job also runs its first batch once untimed (a warm-up that keeps compilation
    # out of its per-member timing); at small pools that is a large share, so time it without as well.
    pool = selection.pool_members(evo, sel["first_generation"], sel["stride"])
    full_set, d = theta_trials(sel["theta_n"], sel["trials_per_duplet"], sel["seed"])
    for _ in range(2):
        t0, c0 = time.perf_counter(), time.process_time()
        selection.evaluate_members(pool["genotype"].values, full_set, len(d), warmup=False)
        bare = {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}
    ex, ra = out["exhaustive"]["ds"], out["racing"]["ds"]
    n = int(ex.attrs["n_trials"])
    mf = ex["mean_fitness"].values
    best = int(np.argmax(mf))
    full = ra["trials_evaluated"].values == n
    pick = int(np.argmax(np.where(full, ra["mean_fitness"].values, -np.inf)))
    # The exhaustive winner's 95 % interval, from its per-trial fitness on the whole set.
    from sbotlab.engine import evaluate

    genotype = selection.pool_members(evo, sel["first_generation"], sel["stride"])["genotype"].values[[best]]
    full_trials = theta_trials(sel["theta_n"], sel["trials_per_duplet"], sel["seed"])[0]
    F = evaluate.evaluate(genotype, full_trials,
                          world_overrides={"max_collisions": int(ex.attrs["max_collisions"])})["F"].values[0]
    assert F.mean() == mf[best]
    half = 1.96 * F.std(ddof=1) / np.sqrt(len(F))
    result = {
        "scale": args.scale, "pool_size": int(ex.sizes["member"]), "n_trials": n,
        "exhaustive_pick": {"member": best, "run": int(ex["run"][best]), "generation": int(ex["generation"][best]),
                            "mean_fitness": float(mf[best]), "ci95": [float(mf[best] - half), float(mf[best] + half)]},
        "racing_pick": {"member": pick, "run": int(ra["run"][pick]), "generation": int(ra["generation"][pick]),
                        "mean_fitness": float(ra["mean_fitness"][pick])},
        "same_pick": pick == best,
        "racing_pick_within_ci": bool(abs(float(mf[pick]) - float(mf[best])) <= half),
        "racing_survivors": int(full.sum()),
        "racing_member_trials": int(ra["trials_evaluated"].sum()),
        "exhaustive_member_trials": int(ex["trials_evaluated"].sum()),
        "exhaustive_wall_s": out["exhaustive"]["wall_s"], "racing_wall_s": out["racing"]["wall_s"],
        "exhaustive_cpu_s": out["exhaustive"]["cpu_s"], "racing_cpu_s": out["racing"]["cpu_s"],
    }
    result["exhaustive_without_warmup_wall_s"] = bare["wall_s"]
    result["exhaustive_without_warmup_cpu_s"] = bare["cpu_s"]
    result["speedup_cpu_without_warmup"] = bare["cpu_s"] / result["racing_cpu_s"]
    result["speedup_wall"] = result["exhaustive_wall_s"] / result["racing_wall_s"]
    result["speedup_cpu"] = result["exhaustive_cpu_s"] / result["racing_cpu_s"]
    print(json.dumps(result, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
