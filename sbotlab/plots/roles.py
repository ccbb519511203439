"""Figures of what sets the role (chapter "What sets the role").

* ``plot_role_map(rm, config)``: who grips over start distance for every
  duplet, noise off, for the first controller of ``role_map.nc`` (the chosen
  one), and per controller the shares of the role that (alpha, beta), the
  start distance, the orientation offsets and noise decide.
* ``plot_run_findings(rf, config)``: every run's best controller at every
  generation read in ``run_findings.nc``, in the plane symmetric success x
  asymmetric role ratio (the paper's controller marked), and both findings
  against the generation.
"""
from __future__ import annotations

import numpy as np
import matplotlib.pyplot as plt
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch

from sbotlab.data import paper
from sbotlab.plots.common import PALETTE, PAPER_STYLE, SMALL_PT, scale_caption

GRIP_COLOURS = {"none": "0.88", "L": PALETTE[0], "R": PALETTE[1]}  # gripper -1, 0, 1
SHARES = (("zero_noise_role_ratio", "(α, β): zero-noise role ratio"),
          ("distance_share", "start distance: minority share"),
          ("offset_share", "orientation offsets: minority share"),
          ("noise_share", "noise in the trial: roles changed"))


def _finding_medians(rm, name):
    asym = ~rm["symmetric"].values.astype(bool)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmedian(rm[name].values[:, asym], axis=1)


def plot_role_map(rm, config):
    """Role map of the first controller (duplet x distance at zero offsets) and every controller's shares."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(7.5, 5.2), gridspec_kw={"width_ratios": [1.25, 1]})
    sym = rm["symmetric"].values.astype(bool)
    order = np.concatenate([np.flatnonzero(~sym), np.flatnonzero(sym)])
    mid_l, mid_r = rm.sizes["offset_l"] // 2, rm.sizes["offset_r"] // 2
    g = rm["gripper"].values[0][order][:, :, mid_l, mid_r].astype(int) + 1  # 0 none, 1 L, 2 R
    dist = rm["distance"].values
    step = (dist[-1] - dist[0]) / max(len(dist) - 1, 1)
    ax.imshow(g, aspect="auto", interpolation="nearest", vmin=0, vmax=2,
              cmap=ListedColormap([GRIP_COLOURS["none"], GRIP_COLOURS["L"], GRIP_COLOURS["R"]]),
              extent=(dist[0] - step / 2, dist[-1] + step / 2, len(order) - 0.5, -0.5))
    n_asym = int((~sym).sum())
    ax.axhline(n_asym - 0.5, color="black", linewidth=1)
    ax.set_yticks([(n_asym - 1) / 2, n_asym + (len(order) - n_asym - 1) / 2])
    ax.set_yticklabels([f"asymmetric\n({n_asym})", f"symmetric\n({len(order) - n_asym})"], fontsize=SMALL_PT)
    ax.set_xlabel("start distance (cm)", fontsize=SMALL_PT)
    ax.tick_params(axis="x", labelsize=SMALL_PT)
    ax.grid(False)
    label = str(rm["controller"].values[0])
    ax.set_title(f"who grips, noise off: {label}\n(orientation offsets 0)", fontsize=SMALL_PT)
    ax.legend(handles=[Patch(color=GRIP_COLOURS[k], label=k if k != "none" else "no grip") for k in ("L", "R", "none")],
              fontsize=SMALL_PT, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, frameon=False)

    labels = [str(c) for c in rm["controller"].values]
    x = np.arange(len(labels))
    width = 0.8 / len(SHARES)
    for i, (name, text) in enumerate(SHARES):
        bx.bar(x + (i - (len(SHARES) - 1) / 2) * width, _finding_medians(rm, name), width, label=text,
               color=PALETTE[i + 2])
    bx.set_xticks(x)
    bx.set_xticklabels(labels, fontsize=SMALL_PT, rotation=45 if len(labels) > 4 else 0, ha="right"
                       if len(labels) > 4 else "center")
    bx.set_ylim(0, 1.05)
    bx.set_ylabel("median over asymmetric duplets", fontsize=SMALL_PT)
    bx.tick_params(axis="y", labelsize=SMALL_PT)
    bx.set_title("what decides the role", fontsize=SMALL_PT)
    bx.legend(fontsize=SMALL_PT, loc="upper center", bbox_to_anchor=(0.5, -0.12), frameon=False)
    cap = scale_caption(config or {})
    if cap:
        fig.text(0.01, -0.02, cap, ha="left", va="top", fontsize=SMALL_PT, color="0.3")
    fig.tight_layout()
    return fig


def plot_run_findings(rf, config):
    """Every (run, generation) controller: symmetric success x asymmetric role ratio, and both by generation."""
    from sbotlab.analysis.records import per_controller

    pc = per_controller(rf)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(7.5, 4.2))
    gens = pc["generation"].values
    for i, run in enumerate(pc["run"].values):
        colour = PALETTE[i % len(PALETTE)]
        xs, ys = pc["success_sym"].values[i], pc["role_ratio_asym"].values[i]
        ax.plot(xs, ys, "-", color=colour, linewidth=0.8, alpha=0.6)
        ax.scatter(xs, ys, s=12 + 40 * gens / max(gens.max(), 1), color=colour, label=f"run {int(run)}", zorder=3)
        ax.scatter(xs[-1:], ys[-1:], s=90, facecolor="none", edgecolor="black", zorder=4)
        bx.plot(gens, pc["success_sym"].values[i], "-", color=colour, linewidth=1.2)
        bx.plot(gens, pc["role_ratio_asym"].values[i], ":", color=colour, linewidth=1.6)
    px = paper.value(paper.POSTEVAL, "median_success_symmetric")
    py = paper.value(paper.POSTEVAL, "role_ratio_asymmetric")
    ax.scatter([px], [py], marker="*", s=200, color=PAPER_STYLE["color"], label="the paper's controller", zorder=5)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(0.45, 1.02)
    ax.set_xlabel("symmetric starts: success", fontsize=SMALL_PT)
    ax.set_ylabel("asymmetric starts: median role ratio", fontsize=SMALL_PT)
    ax.tick_params(labelsize=SMALL_PT)
    ax.set_title("each run's best controller\n(larger: later generation; ring: the last)", fontsize=SMALL_PT)
    ax.legend(fontsize=SMALL_PT, loc="best", frameon=True)
    bx.set_xlabel("generation", fontsize=SMALL_PT)
    bx.set_ylim(-0.02, 1.02)
    bx.tick_params(labelsize=SMALL_PT)
    bx.set_title("solid: symmetric success\ndotted: asymmetric role ratio", fontsize=SMALL_PT)
    cap = scale_caption(config or {})
    if cap:
        fig.text(0.01, -0.02, cap, ha="left", va="top", fontsize=SMALL_PT, color="0.3")
    fig.tight_layout()
    return fig
