"""Figures of the selection and the post-evaluation (Fig. 4 and beyond).

* ``plot_success_rate(ds, config)``: Fig. 4a; ``plot_role_ratio(ds, config)``: Fig. 4b.
* ``plot_heatmaps(ds, config)``: success rate and which robot grips over (alpha, beta).
* ``plot_selection(sel, config)``: the selection pool's mean fitness by generation.

``ds`` is ``posteval.nc`` (or any dataset with its layout), ``sel`` is
``selection.nc``.  The paper's values are drawn beside the boxes with
``PAPER_STYLE``.  Undefined role ratios (no successful trial) are left out of
the boxes and counted on the figure.
"""
from __future__ import annotations

import textwrap

import numpy as np
import matplotlib.pyplot as plt
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from sbotlab.data import paper
from sbotlab.plots.common import PAGE_WIDTH_IN, PALETTE, PAPER_STYLE, SMALL_PT, scale_caption

# the two kinds of Theta_8 duplet and their value of the "symmetric" variable
DUPLET_KINDS = (("asymmetric", False), ("symmetric", True))


def _controller_note(ds) -> str:
    a = ds.attrs
    if "chosen_run" not in a:
        return ""
    note = f"controller: run {a['chosen_run']}, generation {a['chosen_generation']}"
    if int(a.get("fallback_used", 0)):
        note += " (no run reached F = 100: fallback to the best run)"
    return note


def _caption(fig, ds, config, extra="", width=110):
    parts = [p for p in (scale_caption(config or {}), _controller_note(ds), extra) if p]
    if parts:
        text = "\n".join(textwrap.fill(p, width) for p in parts)
        fig.text(0.01, -0.02, text, ha="left", va="top", fontsize=SMALL_PT, color="0.3")


def _box_panel(ax, values_by_group, paper_values, ylabel, title, ylim):
    """Box plots (whiskers 1.5 IQR, dashed bold medians, crosses for outliers) with points and paper marks."""
    data, labels, n_nan = [], [], []
    for name, vals in values_by_group:
        v = np.asarray(vals, dtype=np.float64)
        finite = v[np.isfinite(v)]
        data.append(finite)
        n_nan.append(int(np.sum(~np.isfinite(v))))
        labels.append(f"{name}\n({len(v)} duplets)")
    positions = np.arange(1, len(data) + 1)
    drawn = [i for i, d in enumerate(data) if len(d)]
    if drawn:
        ax.boxplot(
            [data[i] for i in drawn], positions=positions[drawn], widths=0.5, whis=1.5,
            medianprops={"linestyle": "--", "linewidth": 2.5, "color": "black"},
            flierprops={"marker": "x", "markersize": 6, "markeredgecolor": "black"},
            boxprops={"color": "black"}, whiskerprops={"color": "black"}, capprops={"color": "black"},
            showfliers=True,
        )
    rng = np.random.default_rng(0)
    for i, d in enumerate(data):
        if len(d):
            ax.scatter(positions[i] + rng.uniform(-0.12, 0.12, len(d)), d, s=14, color=PALETTE[i],
                       alpha=0.7, zorder=3, linewidths=0)
        if n_nan[i]:
            where = ylim[0] + 0.06 * (ylim[1] - ylim[0])
            msg = "undefined:\nno success" if not len(d) else f"{n_nan[i]} undefined\n(no success)"
            ax.text(positions[i], where, msg, ha="center", va="bottom", fontsize=SMALL_PT, color="0.35")
    for i, pv in enumerate(paper_values):
        if pv is None:
            continue
        x = positions[i] + 0.36
        ax.plot([x], [pv], marker="<", markersize=8, color=PAPER_STYLE["color"], linestyle="none", zorder=4)
        ax.text(x + 0.08, pv, f"paper\n~{pv:.0f} %", va="center", ha="left", fontsize=SMALL_PT, color=PAPER_STYLE["color"])
    ax.set_xticks(positions, labels)
    ax.set_xlim(0.4, len(data) + 0.9)
    ax.set_ylim(*ylim)
    ax.set_ylabel(ylabel)
    ax.set_title(title, loc="left", fontsize=11)


def _groups(ds, var):
    sym = np.asarray(ds["symmetric"].values, bool)
    v = np.asarray(ds[var].values, dtype=np.float64) * 100.0
    return [(name, v[sym == flag]) for name, flag in DUPLET_KINDS]


def _fig4_panel(ds, config, var, paper_keys, ylabel, title, ylim):
    """One panel of Fig. 4 as a figure: the boxes, the paper's values beside them, a legend and the caption."""
    p = paper.POSTEVAL
    fig, ax = plt.subplots(figsize=(PAGE_WIDTH_IN * 0.6, 4.6))
    _box_panel(ax, _groups(ds, var), [100 * paper.value(p, key) for key in paper_keys], ylabel, title, ylim)
    handles = [Line2D([], [], linestyle="--", linewidth=2.5, color="black", label="median (this reproduction)"),
               Line2D([], [], marker="<", markersize=8, linestyle="none", color=PAPER_STYLE["color"],
                      label="paper, section 6.2")]
    fig.legend(handles=handles, loc="upper center", ncol=2, fontsize=SMALL_PT, frameon=False, bbox_to_anchor=(0.5, 1.06))
    n = ds.sizes.get("trial", "?")
    _caption(fig, ds, config, f"each point: one duplet, {n} trials; {ds.attrs.get('end_criterion', '')}", width=70)
    fig.tight_layout()
    return fig


def plot_success_rate(ds, config=None):
    """Fig. 4a: box plots of the per-duplet success rate (%), asymmetric vs symmetric duplets."""
    return _fig4_panel(ds, config, "success_rate", ("median_success_asymmetric", "median_success_symmetric"),
                       "success rate (%)", "(a) success rate", (-5, 105))


def plot_role_ratio(ds, config=None):
    """Fig. 4b: box plots of the per-duplet role ratio (%), asymmetric vs symmetric; NaN duplets counted."""
    return _fig4_panel(ds, config, "role_ratio", ("role_ratio_asymmetric", "role_ratio_symmetric"),
                       "role ratio (%)", "(b) role ratio", (40, 105))


# ---------------------------------------------------------------- heat maps


def _grid(ds, var):
    """(n, n) array over (alpha index, beta index); NaN where no duplet (alpha > beta)."""
    alpha = np.asarray(ds["alpha"].values, dtype=np.float64)
    beta = np.asarray(ds["beta"].values, dtype=np.float64)
    n = int(ds.attrs.get("theta_n", 0)) or len(np.unique(np.concatenate([alpha, beta])))
    step = 360.0 / n
    ia = np.rint(alpha / step).astype(int) % n
    ib = np.rint(beta / step).astype(int) % n
    grid = np.full((n, n), np.nan)
    exists = np.zeros((n, n), bool)
    grid[ia, ib] = np.asarray(ds[var].values, dtype=np.float64)
    exists[ia, ib] = True
    return grid, exists, np.arange(n) * step


def _heat_panel(ax, grid, exists, angles, cmap, label, title, fmt):
    cmap = plt.get_cmap(cmap).with_extremes(bad="white")
    undefined = exists & ~np.isfinite(grid)
    shown = np.ma.masked_invalid(grid)
    im = ax.imshow(shown, origin="lower", cmap=cmap, vmin=0, vmax=100, aspect="equal")
    ny, nx = grid.shape
    for i in range(ny):
        for j in range(nx):
            if undefined[i, j]:
                ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="0.85", edgecolor="none", hatch="///"))
                ax.text(j, i, "n/a", ha="center", va="center", fontsize=SMALL_PT, color="0.3")
            elif exists[i, j]:
                v = grid[i, j]
                r, g, b, _ = cmap(v / 100.0)
                dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5
                ax.text(j, i, fmt.format(v), ha="center", va="center", fontsize=SMALL_PT, color="white" if dark else "black")
    ticks = [f"{a:.0f}" for a in angles]
    ax.set_xticks(range(nx), ticks, fontsize=SMALL_PT)
    ax.set_yticks(range(ny), ticks, fontsize=SMALL_PT)
    ax.set_xlabel(r"$\beta$, orientation of s-bot R (deg)")
    ax.set_ylabel(r"$\alpha$, orientation of s-bot L (deg)")
    ax.set_title(title, loc="left", fontsize=10)
    ax.grid(False)
    cb = ax.figure.colorbar(im, ax=ax, shrink=0.8)
    cb.set_label(label)


def plot_heatmaps(ds, config=None):
    """Success rate and the share of successes gripped by s-bot L over (alpha, beta) (beyond the paper).

    Only alpha <= beta is a duplet ((alpha, beta) = (beta, alpha)); the
    other half is blank.  Hatched 'n/a': no successful trial, so who grips is undefined.
    """
    fig, (a, b) = plt.subplots(2, 1, figsize=(PAGE_WIDTH_IN * 0.75, 10.0))
    g, e, ang = _grid(ds, "success_rate")
    _heat_panel(a, g * 100, e, ang, "viridis", "success rate (%)", "success rate per duplet", "{:.0f}")
    g, e, ang = _grid(ds, "l_gripper_fraction")
    _heat_panel(b, g * 100, e, ang, "RdBu", "successes gripped by s-bot L (%)",
                "who grips: 100 = always s-bot L, 0 = always s-bot R", "{:.0f}")
    _caption(fig, ds, config, "the paper: in asymmetric starts the combination of alpha and beta sets the role (section 6.2)")
    fig.tight_layout()
    return fig


# ------------------------------------------------------------------ selection


def plot_selection(sel, config=None):
    """Mean fitness (and success rate) of every pool member on the selection trial set, by generation."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(PAGE_WIDTH_IN, 3.8), sharex=True)
    runs = np.asarray(sel["run"].values)
    gens = np.asarray(sel["generation"].values)
    for k, r in enumerate(np.unique(runs)):
        m = runs == r
        color = PALETTE[k % len(PALETTE)]
        a.plot(gens[m], sel["mean_fitness"].values[m], marker="o", markersize=3, color=color, label=f"run {r}")
        b.plot(gens[m], 100 * sel["success_rate"].values[m], marker="o", markersize=3, color=color)
    cg, cf = int(sel["chosen_generation"]), float(sel["chosen_mean_fitness"])
    a.scatter([cg], [cf], s=120, facecolors="none", edgecolors="black", linewidths=1.5, zorder=4, label="chosen")
    b.scatter([cg], [100 * float(sel["chosen_success_rate"])], s=120, facecolors="none", edgecolors="black",
              linewidths=1.5, zorder=4)
    for ax in (a, b):
        ax.set_xlabel("generation")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    a.set_ylabel("mean fitness F on the selection trials")
    b.set_ylabel("trials ending in a grip (%)")
    a.set_title("selection pool", loc="left", fontsize=10)
    a.legend(fontsize=SMALL_PT)
    note = str(sel.attrs.get("selection_rule", ""))
    n = sel.attrs.get("n_trials", "?")
    _caption(fig, sel, config, f"{note}; {n} trials per pool member; chosen: run {int(sel['chosen_run'])}, generation {cg}")
    fig.tight_layout()
    return fig
