"""Reproducibility checks the book's pages run: a post-evaluation sample re-run bitwise, the benchmark files.

The content digests of datasets are ``sbotlab.data.io.dataset_digest`` and
``sbotlab.data.io.digests`` (``python -m sbotlab.cli.book digest``).
"""
from __future__ import annotations

from pathlib import Path


def rerun_posteval_sample(posteval_path, selection_path, n_trials: int = 48) -> dict:
    """Re-run ``n_trials`` post-evaluation trials now and compare them bitwise with the dataset.

    Trials are keyed by (seed, duplet, repeat), so a sample evaluated in a
    batch of its own must reproduce the stored fitness, end step and gripper
    to the last bit, provided the engine's code is the one that made the
    dataset.  Returns counts, the largest fitness difference and the indices.
    """
    import numpy as np

    from sbotlab.data import contracts
    from sbotlab.engine import evaluate
    from sbotlab.analysis.trials import theta_trials

    pe = contracts.load_posteval(posteval_path)
    sel = contracts.load_selection(selection_path)
    a = pe.attrs
    trials, _ = theta_trials(int(a["theta_n"]), int(a["trials_per_duplet"]), int(a["seed"]))
    idx = np.unique(np.linspace(0, len(trials) - 1, min(int(n_trials), len(trials))).astype(int))
    sub = trials.subset(idx)
    genotype = contracts.chosen_genotype(sel, f"dataset {selection_path}")
    res = evaluate.evaluate(genotype, sub, noise_scale=float(a.get("noise_scale", 1.0)),
                            world_overrides={"max_collisions": int(a["max_collisions"])}).isel(genotype=0)
    stored_f = pe.fitness.values[sub.duplet, sub.repeat]
    same = (
        (res.F.values == stored_f)
        & (res.end_step.values == pe.end_step.values[sub.duplet, sub.repeat])
        & (res.gripper.values == pe.gripper.values[sub.duplet, sub.repeat])
    )
    return {
        "n": int(len(idx)),
        "identical": int(same.sum()),
        "max_abs_fitness_difference": float(np.max(np.abs(res.F.values - stored_f))) if len(idx) else 0.0,
    }


def benchmark_table(bench_dir):
    """Every Snakemake benchmark TSV under ``bench_dir`` as one DataFrame (job = path without .tsv)."""
    import pandas as pd

    bench_dir = Path(bench_dir)
    frames = []
    for tsv in sorted(bench_dir.rglob("*.tsv")):
        try:
            df = pd.read_csv(tsv, sep="\t")
        except (OSError, ValueError, pd.errors.EmptyDataError):
            continue
        if df.empty:
            continue
        df.insert(0, "job", str(tsv.relative_to(bench_dir).with_suffix("")))
        df.insert(1, "stage", tsv.relative_to(bench_dir).parts[0].removesuffix(".tsv"))
        frames.append(df)
    if not frames:
        return pd.DataFrame(columns=["job", "stage", "s", "max_rss", "cpu_time"])
    return pd.concat(frames, ignore_index=True)
