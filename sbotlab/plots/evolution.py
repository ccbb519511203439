"""Evolution figures: fitness curves of every run, and the run table (section 6)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import xarray as xr

from sbotlab.data import paper
from sbotlab.plots.common import PAGE_WIDTH_IN, PALETTE, SMALL_PT, scale_caption


def run_table(evo: xr.Dataset) -> pd.DataFrame:
    """One row per run: best fitness, whether F = 100 was reached, and the first generation that reached it."""
    first = evo.first_generation_F100.values
    return pd.DataFrame(
        {
            "run (seed)": evo.run.values.astype(int),
            "best fitness": np.round(evo.max_fitness.values, 2),
            "reached F = 100": evo.reached_F100.values.astype(bool),
            "first generation with F = 100": [int(g) if g >= 0 else None for g in first],
            "final mean fitness": np.round(evo.mean_fitness.isel(generation=-1).values, 2),
        }
    )


def _trials_per_genotype(config) -> int:
    """Trials per fitness evaluation in the run's config (Theta_n duplets x trials per duplet); the paper's 40 if unknown."""
    from math import comb

    evo = (config or {}).get("evolution", {})
    try:
        n, k = int(evo["theta_n"]), int(evo["trials_per_duplet"])
    except (KeyError, TypeError, ValueError):
        return int(paper.value(paper.EVOLUTION, "trials_per_genotype"))
    return comb(n + 1, 2) * k


def plot_evolution_curves(evo: xr.Dataset, config=None):
    """Best (solid) and population-mean (thin) fitness per generation, one colour per run."""
    fig, ax = plt.subplots(figsize=(PAGE_WIDTH_IN, 4.5))
    gens = evo.generation.values
    for i, run in enumerate(evo.run.values):
        colour = PALETTE[i % len(PALETTE)]
        ax.plot(gens, evo.best_fitness.sel(run=run), color=colour, lw=1.4, label=f"run {int(run)} best")
        ax.plot(gens, evo.mean_fitness.sel(run=run), color=colour, lw=0.7, alpha=0.6)
    ax.axhline(100.0, color="0.3", ls="--", lw=1.0)
    ax.text(gens[0], 100.0, " F = 100", va="bottom", ha="left", fontsize=SMALL_PT, color="0.3")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylim(0.0, 130.0)  # fitness lies in [0, 100]; the headroom holds the legend
    ax.set_xlabel("generation")
    ax.set_ylabel(f"fitness F (mean over {_trials_per_genotype(config)} trials)")
    n_reached = int(evo.reached_F100.sum())
    robots = int(evo.attrs.get("n_robots", 2))  # runs evolved for N > 2 robots record N; the paper evolved for two
    paper_runs = (f" (paper: {paper.value(paper.EVOLUTION, 'runs_reaching_F100')} of "
                  f"{paper.value(paper.EVOLUTION, 'runs')})" if robots == 2 else f", evolved for {robots} robots")
    ax.set_title(f"Evolution: {n_reached} of {evo.sizes['run']} runs reached F = 100{paper_runs}", fontsize=10)
    if evo.sizes["run"] <= 10:
        ax.legend(fontsize=SMALL_PT, ncol=2, loc="lower right")
    cap = scale_caption(config or {})
    if cap:
        fig.text(0.01, -0.02, cap + "; thin lines: population mean", fontsize=SMALL_PT, color="0.35")
    fig.tight_layout()
    return fig


def plot_run_table(evo: xr.Dataset, config=None):
    """The run table as a figure."""
    table = run_table(evo).astype(str).replace({"None": "-"})
    fig, ax = plt.subplots(figsize=(8, 0.4 + 0.3 * (len(table) + 1)))
    ax.axis("off")
    t = ax.table(cellText=table.values, colLabels=table.columns, loc="center", cellLoc="center")
    t.auto_set_font_size(False)
    t.set_fontsize(SMALL_PT)
    t.scale(1, 1.2)
    cap = scale_caption(config or {})
    ax.set_title(
        f"Runs reaching F = 100: {int(evo.reached_F100.sum())} of {evo.sizes['run']} "
        f"(paper: {paper.value(paper.EVOLUTION, 'runs_reaching_F100')} of {paper.value(paper.EVOLUTION, 'runs')} "
        f"within {paper.value(paper.EVOLUTION, 'generations'):,} generations)" + (f"\n{cap}" if cap else ""),
        fontsize=SMALL_PT,
    )
    return fig
