"""Benchmark of the full engine: ``python -m sbotlab.tools.bench [--json]``.

Times ``evaluate.run_trials`` on random genotypes x Theta_4 trials (by
default 100 genotypes x 40 trials, the evolution's batch) and reports the
time per simulated trial-step (one step of both robots of one trial): per
trial-step the trials needed, and per trial-step the kernel executed
(padding and finished rows included).  ``--full-batch`` times the engine
without early exit (every batch runs until its slowest trial ends);
``--compare`` times both in one run, interleaved.
JAX picks the device, so the same command measures a GPU where one is present.
On the CPU it runs XLA on one thread (PJRT_NPROC=1 unless set), so the figure
is per core; ``cpu_ns_per_trial_step`` (process time) checks that.
"""
from __future__ import annotations

import argparse
import json
import platform
import resource
import statistics
import sys
import time

import os

import numpy as np

# Per-core figures: XLA's CPU client otherwise runs on one thread per core.
# Read when the client starts, i.e. at the first computation.
os.environ.setdefault("PJRT_NPROC", "1")

from sbotlab.engine import _jaxsetup  # noqa: F401
import jax

from sbotlab.data import paper
from sbotlab.engine import ctrnn, evaluate, orientations
from sbotlab.tools.machine import cpu_model, device_description


def padded_trial_steps(end_step: np.ndarray) -> int:
    """Trial-steps the full-batch kernel computes: each chunk runs all its padded rows until its last trial ends."""
    flat = np.asarray(end_step).reshape(-1)
    total = 0
    for start, stop, size in evaluate._padded_chunks(flat.size):
        total += size * int(flat[start:stop].max())
    return total


def bench_batch(genotypes: int, trials: int, seed: int):
    """Random genotypes and trials cycling through the Theta_4 duplets."""
    rng = np.random.default_rng(seed)
    g = rng.uniform(-ctrnn.GENE_RANGE, ctrnn.GENE_RANGE, (genotypes, ctrnn.GENOTYPE_LENGTH))
    d4 = orientations.duplets(4)
    per_duplet = -(-trials // len(d4))
    tr = evaluate.make_trials(seed, d4, per_duplet)
    # Cycle through the duplets, so any number of trials covers them evenly.
    return g, tr.subset(np.lexsort((tr.duplet, tr.repeat))[:trials])


def time_engine(g, tr, repeats: int, noise_scale: float = 1.0, modes=(True,), world_overrides=None) -> dict:
    """Median wall and process times of run_trials per mode (early_exit True/False), runs interleaved."""
    first = {}
    for ee in modes:
        t0 = time.perf_counter()
        evaluate.run_trials(g, tr, noise_scale, world_overrides, early_exit=ee)
        first[ee] = time.perf_counter() - t0
    times = {ee: [] for ee in modes}
    cpu = {ee: [] for ee in modes}
    out = {}
    for _ in range(repeats):
        for ee in modes:
            count = evaluate.ExecutedSteps()
            t0, c0 = time.perf_counter(), time.process_time()
            raw = evaluate.run_trials(g, tr, noise_scale, world_overrides, early_exit=ee, executed=count)
            times[ee].append(time.perf_counter() - t0)
            cpu[ee].append(time.process_time() - c0)
            out[ee] = (raw, count.trial_steps)
    res = {}
    for ee in modes:
        raw, executed = out[ee]
        median = statistics.median(times[ee])
        steps = int(raw["end_step"].sum())
        res[ee] = {
            "ns_per_trial_step": median / steps * 1e9,
            "ns_per_executed_trial_step": median / executed * 1e9,
            "cpu_ns_per_trial_step": statistics.median(cpu[ee]) / steps * 1e9,
            "median_s": median,
            "times_s": times[ee],
            "compile_s": max(first[ee] - median, 0.0),
            "first_call_s": first[ee],
            "trial_steps": steps,
            "executed_trial_steps": executed,
            "executed_per_needed": executed / steps,
            "padded_trial_steps": padded_trial_steps(raw["end_step"]),
        }
    return res


def evolved_genotypes(path, genotypes: int) -> np.ndarray:
    """The population of an evolution checkpoint, or the last best genotypes of an evolution dataset."""
    import xarray as xr

    with xr.open_dataset(path) as ds:
        if "population" in ds:
            g = np.asarray(ds["population"].values)
        elif "best_genotype" in ds:
            g = np.asarray(ds["best_genotype"].values).reshape(-1, ctrnn.GENOTYPE_LENGTH)
        else:
            raise ValueError(f"{path} holds neither 'population' nor 'best_genotype'")
    return g[-genotypes:]


def run(genotypes: int = 100, trials: int = 40, repeats: int = 5, seed: int = 0, noise_scale: float = 1.0,
        mode: str = "early-exit", genotypes_from=None) -> dict:
    if genotypes < 1 or trials < 1 or repeats < 1:
        raise ValueError("genotypes, trials and repeats must be positive")
    if mode not in ("early-exit", "full-batch", "compare"):
        raise ValueError(f"mode must be early-exit, full-batch or compare, got {mode!r}")
    g, tr = bench_batch(genotypes, trials, seed)
    if genotypes_from is not None:
        g = evolved_genotypes(genotypes_from, genotypes)
        genotypes = len(g)
    modes = {"early-exit": (True,), "full-batch": (False,), "compare": (False, True)}[mode]
    timed = time_engine(g, tr, repeats, noise_scale, modes)
    main = timed[modes[-1]]
    r = {
        **main,
        "ns_per_padded_trial_step": main["median_s"] / main["padded_trial_steps"] * 1e9,
        "mode": mode,
        "genotypes_from": None if genotypes_from is None else str(genotypes_from),
        "genotypes": genotypes,
        "trials": trials,
        "batch_shape": [genotypes, trials],
        "repeats": repeats,
        "noise_scale": noise_scale,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "device": device_description(),
        "cpu": cpu_model(),
        "jax": jax.__version__,
        "pjrt_nproc": os.environ.get("PJRT_NPROC"),
        "python": platform.python_version(),
    }
    if mode == "compare":
        r["full_batch"] = timed[False]
    return r


def format_table(r: dict) -> str:
    rows = [
        ("ns per trial-step", f"{r['ns_per_trial_step']:.1f}  (median of {r['repeats']} runs)"),
        ("CPU-time ns per trial-step", f"{r['cpu_ns_per_trial_step']:.1f}  (process time; wall time above)"),
        ("ns per executed trial-step", f"{r['ns_per_executed_trial_step']:.1f}"),
        ("median run", f"{r['median_s']:.3f} s"),
        ("compile", f"{r['compile_s']:.2f} s  (first call {r['first_call_s']:.2f} s)"),
        ("trial-steps", f"{r['trial_steps']} needed, {r['executed_trial_steps']} executed "
                        f"({r['executed_per_needed']:.3f} x)"),
        ("batch", f"{r['genotypes']} genotypes x {r['trials']} trials"),
        ("peak RSS", f"{r['peak_rss_mb']:.0f} MB"),
        ("device", r["device"]),
        ("cpu", r["cpu"]),
        ("jax", r["jax"]),
    ]
    rows.insert(0, ("engine", "early exit" if r["mode"] != "full-batch" else "full batch (no early exit)"))
    if "full_batch" in r:
        f = r["full_batch"]
        rows += [
            ("full batch: ns per trial-step", f"{f['ns_per_trial_step']:.1f}  (same run, interleaved)"),
            ("full batch: CPU-time ns", f"{f['cpu_ns_per_trial_step']:.1f}"),
            ("full batch: ns per executed", f"{f['ns_per_executed_trial_step']:.1f}"),
            ("full batch: trial-steps", f"{f['executed_trial_steps']} executed ({f['executed_per_needed']:.3f} x)"),
            ("speed-up", f"{f['median_s'] / r['median_s']:.2f} x"),
        ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m sbotlab.tools.bench", description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--genotypes", type=int, default=100)
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise-scale", type=float, default=1.0)
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--full-batch", action="store_true", help="time the engine without early exit")
    mode.add_argument("--compare", action="store_true", help="time both engines in one run, interleaved")
    p.add_argument("--genotypes-from", default=None, metavar="NC",
                   help="evolved genotypes: an evolution checkpoint's population or an evolution dataset's best genotypes")
    mode.add_argument("--parts", action="store_true", help="time each part of the step alone (CPU time)")
    args = p.parse_args(argv)
    for name in ("genotypes", "trials", "repeats"):
        if getattr(args, name) < 1:
            p.error(f"--{name} must be a positive integer, got {getattr(args, name)}")
    if not (np.isfinite(args.noise_scale) and args.noise_scale >= 0):
        p.error(f"--noise-scale must be a finite number >= 0, got {args.noise_scale}")
    if args.parts:
        r = profile_parts(repeats=args.repeats)
        if args.json:
            print(json.dumps(r))
        else:
            print(f"{'whole step':<54}{r['whole_ns_per_trial_step']:8.1f} ns per trial-step")
            for k, v in r["part_ns_per_trial_step"].items():
                print(f"  {k:<52}{v:8.1f}")
            print(f"compiled step: {r['hlo_instructions']} HLO instructions, {r['entry_kernels']} kernels "
                  f"({r['rows']} rows x {r['steps']} steps; {r['cpu']})")
        return 0
    mode = "full-batch" if args.full_batch else "compare" if args.compare else "early-exit"
    r = run(args.genotypes, args.trials, args.repeats, args.seed, args.noise_scale, mode, args.genotypes_from)
    if args.json:
        print(json.dumps(r))
    else:
        print(format_table(r))
    return 0



# ----------------------------------------------------------- per-part profile


def profile_parts(rows: int | None = None, steps: int = 4 * paper.MAX_STEPS, repeats: int = 3, seed: int = 0) -> dict:
    """Marginal ns per trial-step of each part of world.step, by ablation (CPU time).

    The whole step runs ``steps`` times on ``rows`` trials (by default the
    engine's block, ``evaluate.BLOCK`` rows, in the engine's loop form); then again with
    one part replaced by a stand-in of no cost (the noise by zeros, the
    camera by zeros, the network by its inputs, the relative geometry by a
    fixed view).  The difference is what that part costs inside the fused
    step.  Dynamics change under the stand-ins, which does not matter for
    timing: trials never end here (max_steps is raised).  Also counts the
    compiled step's HLO instructions and kernels.
    """
    from contextlib import ExitStack
    from unittest import mock

    import jax.numpy as jnp

    from sbotlab.engine import sensors, world

    rows = evaluate.BLOCK if rows is None else rows
    rng = np.random.default_rng(seed)
    # One network per row, batch axis last, weights target-major and firing
    # rates carried, as the evaluator runs them.
    net = ctrnn.target_major(
        ctrnn.decode(rng.uniform(-ctrnn.GENE_RANGE, ctrnn.GENE_RANGE, (rows, ctrnn.GENOTYPE_LENGTH))))
    w = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), evaluate.world_params(max_steps=10**6))
    params = world.Params(net=net, world=w)
    keys = jax.random.key_data(jax.random.split(jax.random.key(seed), rows))
    alpha = jnp.asarray(rng.uniform(0, 2 * np.pi, rows), jnp.float32)
    state = world.with_firing(params, world.reset(params, keys, alpha, alpha[::-1], jnp.full(rows, 27.0, jnp.float32)))
    real_relative = sensors.relative

    def fixed_view(pos, head):
        f = pos[:, 0] * 0 + 20.0
        return f, f * 0, f, f * 0 + 0.1

    stand_ins = {
        "whole step": {},
        "noise (Threefry draw)": {"uniform_noise": lambda key, shape, counter=0: jnp.zeros(tuple(shape) + (rows,))},
        "camera (8 sectors)": {"camera": lambda d, b, *a: jnp.zeros((2, sensors.N_SECTORS, rows))},
        "network (CTRNN step)": {"ctrnn_step": lambda p, y, inputs, dt, firing: (y, inputs[:, :3], firing)},
        "relative geometry (x2, atan2)": {"relative": fixed_view},
    }
    out = {}
    for name, patch in stand_ins.items():
        with ExitStack() as stack:
            if "uniform_noise" in patch:
                stack.enter_context(mock.patch.object(world, "uniform_noise", patch["uniform_noise"]))
            if "camera" in patch:
                stack.enter_context(mock.patch.object(sensors, "camera", patch["camera"]))
            if "ctrnn_step" in patch:
                stack.enter_context(mock.patch.object(ctrnn, "step", patch["ctrnn_step"]))
            if "relative" in patch:
                stack.enter_context(mock.patch.object(sensors, "relative", patch["relative"]))
            fn = jax.jit(lambda s: jax.lax.fori_loop(0, steps, lambda i, c: world.step(params, c, keys)[0], s))
            jax.block_until_ready(fn(state))
            times = []
            for _ in range(repeats):
                t0 = time.process_time()
                jax.block_until_ready(fn(state))
                times.append(time.process_time() - t0)
        out[name] = statistics.median(times) / (rows * steps) * 1e9
    whole = out["whole step"]
    parts = {name: whole - v for name, v in out.items() if name != "whole step"}
    parts["rest (inputs, gripper, move, collisions, grips, loop)"] = whole - sum(parts.values())
    assert sensors.relative is real_relative
    hlo = jax.jit(world.step).lower(params, state, keys).compile().as_text()
    entry = hlo[hlo.find("ENTRY"):]
    return {"whole_ns_per_trial_step": whole, "part_ns_per_trial_step": parts,
            "hlo_instructions": sum(1 for ln in hlo.splitlines() if " = " in ln),
            "entry_kernels": sum(1 for ln in entry.splitlines() if " = " in ln and ("fusion" in ln or "custom-call" in ln)),
            "rows": rows, "steps": steps, "cpu": cpu_model(), "device": device_description()}


if __name__ == "__main__":
    sys.exit(main())
