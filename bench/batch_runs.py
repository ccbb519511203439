"""Generations per second: R runs evolved one after the other against the same R runs as one batched program.

    python bench/batch_runs.py --scale quick --runs 4 --generations 30 --repeats 3

Both ways evolve the same runs (seeds 1..R, the scale's evolution settings,
``--generations`` of them) in this one process, after a warm-up that compiles
both; the repeats alternate (separate, batched, separate, ...) so that the
machine's load falls on both alike.  Prints medians of wall and CPU time, and
checks that both ways wrote bitwise the same run datasets.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from sbotlab.data import io
from sbotlab.evolution import evolve
from sbotlab.settings import config, sections
from sbotlab.tools.machine import cpu_model

ROOT = Path(__file__).resolve().parents[1]


def _settings(scale: str, generations: int) -> sections.EvolutionConfig:
    cfg = config.resolve({"scale": scale}, scales_dir=ROOT / "config" / "scales")
    return sections.EvolutionConfig.from_config(cfg).replace(generations=generations)


def _timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scale", default="quick", choices=config.SCALES)
    p.add_argument("--runs", type=int, default=4)
    p.add_argument("--generations", type=int, default=30)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    settings = _settings(args.scale, args.generations)
    cfgs = evolve.run_configs(settings, range(1, args.runs + 1))
    quiet = lambda line: None  # noqa: E731
    times = {"separate": [], "batched": []}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)

        def separate(tag):
            for c in cfgs:
                evolve.evolve(c, tmp / f"{tag}-s{c.seed}.nc", tmp / f"{tag}-s{c.seed}.ckpt.nc", log=quiet, progress=False)

        def batched(tag):
            evolve.evolve_runs(cfgs, [tmp / f"{tag}-b{c.seed}.nc" for c in cfgs],
                               [tmp / f"{tag}-b{c.seed}.ckpt.nc" for c in cfgs], log=quiet, progress=False)

        # Warm-up: compile the engine for both table sizes (one run's genotypes, all runs').
        warm = evolve.run_configs(settings.replace(generations=1), range(1, args.runs + 1))
        evolve.evolve(warm[0], tmp / "w.nc", tmp / "w.ckpt.nc", log=quiet, progress=False)
        evolve.evolve_runs(warm, [tmp / f"w{c.seed}.nc" for c in warm], [tmp / f"wc{c.seed}.nc" for c in warm],
                           log=quiet, progress=False)
        for i in range(args.repeats):
            for way, fn in (("separate", separate), ("batched", batched)):
                times[way].append(_timed(lambda: fn(i)))
                print(f"repeat {i + 1} {way}: {times[way][-1][0]:.1f} s wall, {times[way][-1][1]:.1f} s CPU",
                      file=sys.stderr, flush=True)
        same = all(io.dataset_digest(tmp / f"0-s{c.seed}.nc") == io.dataset_digest(tmp / f"0-b{c.seed}.nc") for c in cfgs)
    work = args.runs * args.generations
    result = {"cpu": cpu_model(), "scale": args.scale, "runs": args.runs, "generations": args.generations,
              "population": settings.ga.population, "repeats": args.repeats, "bitwise_same_runs": same}
    for way, ts in times.items():
        wall, cpu = statistics.median(t[0] for t in ts), statistics.median(t[1] for t in ts)
        result[way] = {"wall_s": [round(t[0], 2) for t in ts], "cpu_s": [round(t[1], 2) for t in ts],
                       "run_generations_per_s_wall": work / wall, "run_generations_per_s_cpu": work / cpu}
    result["speedup_wall"] = result["batched"]["run_generations_per_s_wall"] / result["separate"]["run_generations_per_s_wall"]
    result["speedup_cpu"] = result["batched"]["run_generations_per_s_cpu"] / result["separate"]["run_generations_per_s_cpu"]
    print(json.dumps(result, indent=1))
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
