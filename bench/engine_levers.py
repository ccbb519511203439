"""The engine's levers, measured one by one on the bare step: ``python bench/engine_levers.py``.

Each configuration runs ``world.step`` ``STEPS`` times on a block of trials (random
genotypes, Theta_1-like random orientations, trials never end) and reports the median
CPU ns per trial-step over interleaved rounds, and whether every state bit after the
last step equals the baseline's (the engine's layout today: one weight copy per row,
128 rows a block).  Layouts:

- ``rows R``: the engine's layout, R rows of one genotype each;
- ``shared S x L``: S genotypes, L trials each, weights broadcast over the L lanes
  (the trials of one genotype kept together, lanes innermost);
- ``shared L x S``: the same with the genotypes innermost.

Levers that change results (``--all``; they cannot be used bitwise and are reported
to size what giving up bitwise equality would buy): sin and cos as vectorised
polynomials instead of XLA's scalar library calls, and XLA's fast-math flag (a fresh
process each, since XLA reads its flags at start).  The engine's fixed cost per
segment call is reported too (``evaluate._advance_blocks`` with 0 steps on a full
working batch).  See docs/measurements/2026-12-22-engine-levers.md.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
import types

os.environ.setdefault("PJRT_NPROC", "1")
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402

from sbotlab.engine import _jaxsetup# noqa: E402,F401
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from sbotlab.engine import ctrnn, evaluate, sensors, world# noqa: E402
from sbotlab.tools.machine import cpu_model  # noqa: E402

STEPS_TRIAL_STEPS = 102_400  # trial-steps per timed call, whatever the block's size
CHECK_STEPS = 400  # steps of the bitwise comparison


def _poly_sin(x):
    """sin on [-pi, pi] by reflection onto [-pi/2, pi/2] and a degree-9 odd Taylor polynomial."""
    x = jnp.where(x > np.pi / 2, np.float32(np.pi) - x, jnp.where(x < -np.pi / 2, np.float32(-np.pi) - x, x))
    z = x * x
    return x * (1 + z * (-1 / 6 + z * (1 / 120 + z * (-1 / 5040 + z * (1 / 362880)))))


def _use_polynomial_trig():
    """Swap the world's and the camera's sin and cos for the polynomials (this process only)."""
    for module in (world, sensors):
        shim = types.SimpleNamespace(**{k: getattr(jnp, k) for k in dir(jnp) if not k.startswith("__")})
        shim.sin = _poly_sin
        shim.cos = lambda x: _poly_sin(jnp.where(x > np.pi / 2, x - np.float32(1.5 * np.pi), x + np.float32(np.pi / 2)))
        module.jnp = shim


def _block(layout: str, rows: int, lanes: int, genotypes):
    """(weights, batch shape, row -> genotype) of one layout."""
    full = ctrnn.target_major(ctrnn.decode(jnp.asarray(genotypes)))
    if layout == "rows":
        row_g = np.repeat(np.arange(rows // lanes), lanes)
        net = jax.tree.map(lambda p: jnp.take(p, jnp.asarray(row_g), axis=-1), full)
        return net, (rows,), row_g
    slots = rows // lanes
    if layout == "shared-lanes-inner":
        net = jax.tree.map(lambda p: p[..., :slots, None], full)
        return net, (slots, lanes), np.repeat(np.arange(slots), lanes)
    net = jax.tree.map(lambda p: p[..., None, :slots], full)
    return net, (lanes, slots), np.tile(np.arange(slots), lanes)


def _stepper(net, shape, row_g, steps, seed=0):
    rows = int(np.prod(shape))
    rng = np.random.default_rng(seed)
    w = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), evaluate.world_params(max_steps=10**6))
    # Every row's trial depends only on its own genotype and index, so layouts compare row by row.
    flat_keys = jax.random.key_data(jax.random.split(jax.random.key(seed), rows))
    alpha_flat = jnp.asarray(rng.uniform(0, 2 * np.pi, rows), jnp.float32)
    # order[k]: the position of the k-th trial when trials are numbered genotype by genotype.
    order = np.argsort(row_g * rows + np.arange(rows), kind="stable")
    trial_at = np.argsort(order)
    keys = flat_keys[trial_at].reshape(shape + (2,))
    alpha = alpha_flat[trial_at].reshape(shape)
    params = world.Params(net=net, world=w)
    state = world.with_firing(params, world.reset(params, keys, alpha, alpha, jnp.full(shape, 27.0, jnp.float32)))
    fn = jax.jit(lambda p, s: jax.lax.fori_loop(0, steps, lambda i, c: world.step(world.Params(net=p, world=w), c, keys)[0], s))
    return fn, state, order


def _final_by_row(net, shape, row_g, steps):
    fn, state, order = _stepper(net, shape, row_g, steps)
    out = fn(net, state)._replace(firing=None)
    rows = int(np.prod(shape))
    return [np.asarray(x).reshape(np.shape(x)[: np.ndim(x) - len(shape)] + (rows,))[..., order]
            for x in jax.tree.leaves(out)]


def measure(configs, rounds: int, seed: int = 0, check_steps: int = CHECK_STEPS) -> list[dict]:
    genotypes = np.random.default_rng(seed).uniform(-10, 10, (4096, ctrnn.GENOTYPE_LENGTH)).astype(np.float32)
    # Baseline for the bitwise check: the engine's layout on the same rows and genotypes.
    prepared = []
    for name, layout, rows, lanes in configs:
        net, shape, row_g = _block(layout, rows, lanes, genotypes)
        ref_net, ref_shape, _ = _block("rows", rows, lanes, genotypes) if layout != "rows" else (net, shape, row_g)
        same = None
        if layout != "rows":
            a = _final_by_row(net, shape, row_g, check_steps)
            b = _final_by_row(ref_net, ref_shape, np.sort(row_g), check_steps)
            same = all(np.array_equal(x, y) for x, y in zip(a, b))
        steps = STEPS_TRIAL_STEPS // rows
        fn, state, _ = _stepper(net, shape, row_g, steps)
        jax.block_until_ready(fn(net, state))
        prepared.append((name, fn, net, state, rows * steps, same))
    times = {p[0]: [] for p in prepared}
    for _ in range(rounds):
        for name, fn, net, state, n, _ in prepared:
            t0 = time.process_time()
            jax.block_until_ready(fn(net, state))
            times[name].append((time.process_time() - t0) / n * 1e9)
    return [{"config": name, "cpu_ns_per_trial_step": statistics.median(times[name]),
             "rounds": [round(t, 1) for t in times[name]], "bitwise_as_rows": same}
            for name, *_, same in prepared]


def segment_fixed_cost(rounds: int) -> dict:
    """CPU ms of one ``_advance_blocks`` call on a full working batch, at 0 and 50 steps."""
    from sbotlab.tools import bench
    g, tr = bench.bench_batch(100, 40, 0)
    w_tree = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), evaluate._world(1.0, {"max_steps": 10**6}))
    nets = ctrnn.decode(jnp.asarray(ctrnn.validate_genotypes(g)))
    slots = evaluate._genotype_slots(len(g))
    nets = jax.tree.map(lambda p: jnp.concatenate([p, jnp.repeat(p[..., -1:], slots - len(g), axis=-1)], axis=-1), nets)
    row_g, cols = evaluate._rows(g, tr)
    index = evaluate._pad(np.arange(len(row_g)), evaluate.MAX_CHUNK)
    state, run_keys = evaluate._start_rows(*(evaluate._pad(c, evaluate.MAX_CHUNK) for c in cols), w_tree)
    batch = jax.tree.map(lambda x: evaluate._blocked(np.asarray(x)), state)
    keys = np.asarray(run_keys).reshape(evaluate.N_BLOCKS, evaluate.BLOCK, 2)

    def call(n):
        return jax.block_until_ready(evaluate._advance_blocks(nets, evaluate._blocked(row_g[index]), batch, keys,
                                                              w_tree, np.int32(n), np.int32(evaluate.N_BLOCKS)))
    call(0), call(50)
    out = {0: [], 50: []}
    for _ in range(rounds):
        for n in out:
            t0 = time.process_time()
            call(n)
            out[n].append((time.process_time() - t0) * 1e3)
    fixed, fifty = statistics.median(out[0]), statistics.median(out[50])
    return {"ms_0_steps": fixed, "ms_50_steps": fifty, "fixed_share_of_a_50_step_segment": fixed / fifty}


LAYOUTS = [
    ("rows 128 (today)", "rows", 128, 1),
    ("rows 256", "rows", 256, 1),
    ("shared 8 x 32", "shared-lanes-inner", 256, 32),
    ("shared 16 x 16", "shared-lanes-inner", 256, 16),
    ("shared 8 lanes x 32 genotypes", "shared-genotypes-inner", 256, 8),
    ("shared 8 lanes x 16 genotypes", "shared-genotypes-inner", 128, 8),
]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--all", action="store_true", help="also the levers that change results (fresh processes)")
    parser.add_argument("--lever", choices=["none", "polynomial-trig"], default="none", help=argparse.SUPPRESS)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.lever == "polynomial-trig":
        _use_polynomial_trig()
    configs = LAYOUTS if args.lever == "none" and "fast_math" not in os.environ.get("XLA_FLAGS", "") else [LAYOUTS[0], LAYOUTS[2]]
    result = {"cpu": cpu_model(), "jax": jax.__version__, "layouts": measure(configs, args.rounds)}
    if args.lever == "none" and "fast_math" not in os.environ.get("XLA_FLAGS", ""):
        result["segment_fixed_cost"] = segment_fixed_cost(args.rounds)
    if args.all:
        result["result_changing"] = {}
        base_flags = os.environ.get("XLA_FLAGS", "")
        for name, extra, flags in (("polynomial sin and cos", ["--lever", "polynomial-trig"], base_flags),
                                   ("XLA fast math", [], base_flags + " --xla_cpu_enable_fast_math=true"),
                                   ("both", ["--lever", "polynomial-trig"], base_flags + " --xla_cpu_enable_fast_math=true")):
            env = {**os.environ, "XLA_FLAGS": flags.strip()}
            out = subprocess.run([sys.executable, __file__, "--json", "--rounds", str(args.rounds), *extra],
                                 env=env, capture_output=True, text=True, check=True)
            result["result_changing"][name] = json.loads(out.stdout)["layouts"]
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    print(f"bare step, CPU ns per trial-step (median of {args.rounds} interleaved rounds); {result['cpu']}, jax {result['jax']}")
    for r in result["layouts"]:
        same = "" if r["bitwise_as_rows"] is None else ("  bitwise the same" if r["bitwise_as_rows"] else "  DIFFERS")
        print(f"  {r['config']:<32} {r['cpu_ns_per_trial_step']:7.1f}{same}")
    if "segment_fixed_cost" in result:
        s = result["segment_fixed_cost"]
        print(f"segment call on a full working batch: {s['ms_0_steps']:.2f} ms at 0 steps, {s['ms_50_steps']:.2f} ms at 50 "
              f"({100 * s['fixed_share_of_a_50_step_segment']:.0f} % fixed)")
    for name, rows in result.get("result_changing", {}).items():
        print(f"changes results: {name}: " + ", ".join(f"{r['config']} {r['cpu_ns_per_trial_step']:.1f}" for r in rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
