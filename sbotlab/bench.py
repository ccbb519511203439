"""Benchmark of the full engine: ``python -m sbotlab.bench [--json]``.

Times ``evaluate.run_trials`` on random genotypes x Theta_4 trials (by
default 100 genotypes x 40 trials, the evolution's batch) and reports the
time per simulated trial-step (one step of both robots of one trial).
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

from . import _jaxsetup  # noqa: F401
import jax

from . import ctrnn, evaluate, orientations


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def device_description() -> str:
    d = jax.devices()[0]
    kind = getattr(d, "device_kind", "") or ""
    return f"{d.platform}:{kind}" if kind else str(d.platform)


def padded_trial_steps(end_step: np.ndarray) -> int:
    """Trial-steps the kernel actually computed: each chunk runs all its padded rows until its last trial ends."""
    flat = np.asarray(end_step).reshape(-1)
    total = 0
    for start, stop, size in evaluate._padded_chunks(flat.size):
        total += size * int(flat[start:stop].max())
    return total


def run(genotypes: int = 100, trials: int = 40, repeats: int = 5, seed: int = 0, noise_scale: float = 1.0) -> dict:
    if genotypes < 1 or trials < 1 or repeats < 1:
        raise ValueError("genotypes, trials and repeats must be positive")
    rng = np.random.default_rng(seed)
    g = rng.uniform(-ctrnn.GENE_RANGE, ctrnn.GENE_RANGE, (genotypes, ctrnn.GENOTYPE_LENGTH))
    d4 = orientations.duplets(4)
    per_duplet = -(-trials // len(d4))
    tr = evaluate.make_trials(seed, d4, per_duplet)
    # Cycle through the duplets, so any number of trials covers them evenly.
    tr = tr.subset(np.lexsort((tr.duplet, tr.repeat))[:trials])

    t0 = time.perf_counter()
    raw = evaluate.run_trials(g, tr, noise_scale)
    first = time.perf_counter() - t0
    times, cpu_times = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        raw = evaluate.run_trials(g, tr, noise_scale)
        times.append(time.perf_counter() - t0)
        cpu_times.append(time.process_time() - c0)
    median = statistics.median(times)
    cpu_median = statistics.median(cpu_times)
    steps = int(raw["end_step"].sum())
    padded = padded_trial_steps(raw["end_step"])
    return {
        "ns_per_trial_step": median / steps * 1e9,
        "ns_per_padded_trial_step": median / padded * 1e9,
        "cpu_ns_per_trial_step": cpu_median / steps * 1e9,
        "median_s": median,
        "times_s": times,
        "compile_s": max(first - median, 0.0),
        "first_call_s": first,
        "trial_steps": steps,
        "padded_trial_steps": padded,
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


def format_table(r: dict) -> str:
    rows = [
        ("ns per trial-step", f"{r['ns_per_trial_step']:.1f}  (median of {r['repeats']} runs)"),
        ("CPU-time ns per trial-step", f"{r['cpu_ns_per_trial_step']:.1f}  (process time; wall time above)"),
        ("ns per padded trial-step", f"{r['ns_per_padded_trial_step']:.1f}"),
        ("median run", f"{r['median_s']:.3f} s"),
        ("compile", f"{r['compile_s']:.2f} s  (first call {r['first_call_s']:.2f} s)"),
        ("trial-steps", f"{r['trial_steps']}  (padded {r['padded_trial_steps']})"),
        ("batch", f"{r['genotypes']} genotypes x {r['trials']} trials"),
        ("peak RSS", f"{r['peak_rss_mb']:.0f} MB"),
        ("device", r["device"]),
        ("cpu", r["cpu"]),
        ("jax", r["jax"]),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m sbotlab.bench", description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--genotypes", type=int, default=100)
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise-scale", type=float, default=1.0)
    args = p.parse_args(argv)
    for name in ("genotypes", "trials", "repeats"):
        if getattr(args, name) < 1:
            p.error(f"--{name} must be a positive integer, got {getattr(args, name)}")
    if not (np.isfinite(args.noise_scale) and args.noise_scale >= 0):
        p.error(f"--noise-scale must be a finite number >= 0, got {args.noise_scale}")
    r = run(args.genotypes, args.trials, args.repeats, args.seed, args.noise_scale)
    if args.json:
        print(json.dumps(r))
    else:
        print(format_table(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
