"""The sensitivity study's figure: symmetric success against noise, one line per variant."""
from __future__ import annotations


from sbotlab.data import paper
from sbotlab.plots.common import PAGE_WIDTH_IN, PALETTE, PAPER_STYLE, SMALL_PT, fit_to_page, scale_caption
from sbotlab.plots.noise import _symlog_threshold


def plot_noise_curves(ds, config=None):
    """Top: symmetric success rate against the noise factor per variant (asymmetric dotted).
    Bottom: the baseline's and each variant's symmetric success with only motor noise scaled.

    Stacked at the page's width, with text no smaller than the book's other figures'."""
    import matplotlib.pyplot as plt

    levels = ds["noise_scale"].values
    thresh = _symlog_threshold(levels)
    fig, (ax, ax_m) = plt.subplots(2, 1, figsize=(PAGE_WIDTH_IN, 8.0), constrained_layout=True)
    comps = list(ds["component"].values)
    for i, name in enumerate(ds["variant"].values):
        colour = PALETTE[i % len(PALETTE)]
        row = ds.sel(variant=name)
        ax.plot(levels, 100 * row["sym_success"], "-", marker="o", ms=3.5, color=colour, label=f"{name}, symmetric")
        ax.plot(levels, 100 * row["asym_success"], ":", color=colour, lw=1, label=f"{name}, asymmetric")
        if "motor" in comps:
            ax_m.plot(levels, 100 * row["breakdown_success"].sel(component="motor"), "-", marker="o", ms=3.5,
                      color=colour, label=name)
    threshold = paper.value(paper.NOISE, "symmetric_threshold")
    for a in (ax, ax_m):
        a.set_xscale("symlog", linthresh=thresh, linscale=0.5)
        a.set_xlim(0, levels.max() * 1.1)
        a.set_ylim(-2, 102)
        a.axvline(threshold, **PAPER_STYLE)
        a.set_xlabel(f"noise factor (symlog axis, linear below {thresh:g})")
        a.set_ylabel("success rate (%)")
    ax.set_title("Symmetric starts, all noise scaled (dotted: asymmetric)")
    ax_m.set_title("Symmetric starts, only motor noise scaled")
    ax.legend(fontsize=SMALL_PT, ncol=2, loc="best", framealpha=0.9)
    ax_m.legend(fontsize=SMALL_PT, loc="best", framealpha=0.9)
    caption = scale_caption(config or {})
    if caption:
        fig.suptitle(caption, fontsize=SMALL_PT, color="0.4")
    fit_to_page(fig)
    return fig
