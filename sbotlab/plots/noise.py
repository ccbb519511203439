"""Fig. 5: average fitness against the noise factor, one line per condition."""
from __future__ import annotations

import numpy as np

from sbotlab.data import paper
from sbotlab.plots.common import PAGE_WIDTH_IN, PALETTE, PAPER_STYLE, SMALL_PT, scale_caption

LABELS = {"asymmetric": "asymmetric (α ≠ β)", "symmetric": "symmetric (α = β)", "symmetric+1": "symmetric + 1° (α = β + 1°)"}
STYLES = {"asymmetric": "-", "symmetric": "--", "symmetric+1": ":"}


def _symlog_threshold(levels) -> float:
    positive = np.asarray(levels)[np.asarray(levels) > 0]
    return float(positive.min()) if len(positive) else 1.0


def plot_noise_sweep(ds, config=None):
    """Mean fitness (95 % bootstrap band) and success rate against the noise factor.

    The x axis is symlog: logarithmic above the smallest non-zero level and
    linear below it, so noise 0 appears at the left edge of the same axis.
    """
    import matplotlib.pyplot as plt

    levels = ds["noise_scale"].values
    thresh = _symlog_threshold(levels)
    fig, (ax_f, ax_s) = plt.subplots(2, 1, figsize=(PAGE_WIDTH_IN, 8.0), constrained_layout=True)
    n_trials = ds.sizes["trial"]
    for i, cond in enumerate(ds["condition"].values):
        row = ds.sel(condition=cond)
        colour = PALETTE[i % len(PALETTE)]
        label = LABELS.get(str(cond), str(cond))
        ax_f.plot(levels, row["mean_fitness"], STYLES.get(str(cond), "-"), marker="o", ms=3.5, color=colour, label=label)
        ax_f.fill_between(levels, row["fitness_ci_low"], row["fitness_ci_high"], color=colour, alpha=0.2, lw=0)
        ax_s.plot(levels, 100 * row["success_rate"], STYLES.get(str(cond), "-"), marker="o", ms=3.5, color=colour, label=label)
    threshold = paper.value(paper.NOISE, "symmetric_threshold")
    for ax in (ax_f, ax_s):
        ax.set_xscale("symlog", linthresh=thresh, linscale=0.5)
        ax.set_xlim(0, levels.max() * 1.1)
        ax.axvline(threshold, **PAPER_STYLE)
        ax.set_xlabel(f"noise factor (symlog axis, linear below {thresh:g}: 0 is the left edge)")
    ax_f.set_ylabel(f"mean fitness, {n_trials} trials (95 % bootstrap CI)")
    ax_s.set_ylabel("success rate (%)")
    ax_f.set_ylim(0, max(float(ds["fitness_ci_high"].max()), 1.0) * 1.3)  # headroom for the note
    ax_s.set_ylim(-2, 102)
    ax_s.legend(loc="best", fontsize=SMALL_PT, framealpha=0.9)
    ax_f.text(
        0.02, 0.97,
        "paper: asymmetric and symmetric+1° flat;\nsymmetric needs noise > 10 % (dashed) to reach them",
        transform=ax_f.transAxes, fontsize=SMALL_PT, va="top", color=PAPER_STYLE["color"],
        bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"},
    )
    ax_f.set_title("Mean fitness against noise (cf. Fig. 5)")
    ax_s.set_title("Success rate against noise")
    caption = scale_caption(config or {})
    if caption:
        fig.suptitle(caption, fontsize=SMALL_PT, color="0.4")
    return fig
