"""Figures of the behavioural-phase and neural-dynamics analysis (``phases.nc``).

``plot_durations``, ``plot_activation``, ``plot_example`` and ``plot_symmetry``,
each ``(ds, config) -> Figure``.
"""
from __future__ import annotations

import textwrap

import numpy as np

from sbotlab.plots.common import PAGE_WIDTH_IN, PALETTE, SMALL_PT, scale_caption

PHASE_COLOURS = {0: PALETTE[7], 1: PALETTE[2], 2: PALETTE[1], 3: PALETTE[3]}
PHASE_NAMES = {0: "starting", 1: "RA", 2: "gripping", 3: "grip"}
# Characters per line at SMALL_PT: a figure-wide caption, and a note inside an axes that spans the page.
# Longer lines would make the figure wider than the page, and fitting it would shrink the axes to nothing.
CAPTION_CHARS, NOTE_CHARS = 85, 70


def _caption(fig, config, extra=""):
    caption = scale_caption(config or {})
    text = "; ".join(t for t in (caption, extra) if t)
    if text:
        fig.suptitle(textwrap.fill(text, CAPTION_CHARS), fontsize=SMALL_PT, color="0.4")


def _empty(ax, message):
    ax.text(0.5, 0.5, message, ha="center", va="center", transform=ax.transAxes, fontsize=SMALL_PT, color="0.3", wrap=True)


def _counts_line(ds):
    parts = []
    for g in ("asymmetric", "symmetric"):
        row = ds.sel(group=g)
        parts.append(f"{g}: {int(row.n_success)}/{int(row.n_trials)} successful "
                     f"(gripper L {int(row.n_gripper_L)}, R {int(row.n_gripper_R)})")
    return "; ".join(parts)


def plot_durations(ds, config=None):
    """Phase durations of successful trials, RA-skip fractions, and the RA oscillation spectra by role."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(PAGE_WIDTH_IN, 10.5), constrained_layout=True)
    ax = axes[0]
    success = ds["success"].values
    cond = ds["condition"].values.astype(str)
    phases = list(ds["phase"].values)
    positions, data, colours = [], [], []
    for p, phase in enumerate(phases):
        for c, name in enumerate(("asymmetric", "symmetric")):
            d = ds["duration"].values[success & (cond == name), p]
            d = d[np.isfinite(d)]
            positions.append(p * 3 + c)
            data.append(d)
            colours.append(PALETTE[c])
    if any(len(d) for d in data):
        bp = ax.boxplot([d if len(d) else [np.nan] for d in data], positions=positions, widths=0.8, patch_artist=True,
                        showfliers=True, flierprops={"markersize": 2})
        for patch, colour in zip(bp["boxes"], colours):
            patch.set_facecolor(colour)
            patch.set_alpha(0.6)
        ax.set_xticks([p * 3 + 0.5 for p in range(len(phases))], phases)
        ax.legend([plt.Rectangle((0, 0), 1, 1, fc=PALETTE[c], alpha=0.6) for c in range(2)],
                  ["asymmetric", "symmetric"], fontsize=SMALL_PT, loc="upper right")
    else:
        _empty(ax, "no successful trial: no phase durations")
    skip = ds["ra_skip_fraction"]
    lines = [f"RA skipped ({g}): " + ", ".join(
        f"{o} {_pct(skip.sel(group=g, outcome=o))} of {int(ds.ra_skip_n.sel(group=g, outcome=o))}"
        for o in ("success", "failure")) for g in ("asymmetric", "symmetric")]
    ax.set_xlabel("\n".join(lines), fontsize=SMALL_PT)
    ax.set_ylabel("duration (s), successful trials")
    ax.set_title("Phase durations")

    ax = axes[1]
    freq = ds["ra_frequency"]
    bins = np.linspace(0, float(ds["frequency"].max()), 26)
    any_freq = False
    for r, role in enumerate(ds["role"].values):
        f = freq.sel(role=role).values
        f = f[np.isfinite(f)]
        if len(f):
            any_freq = True
            ax.hist(f, bins=bins, alpha=0.55, color=PALETTE[r + 3], label=f"{role} (n = {len(f)}, median {np.median(f):.2f} Hz)")
    if any_freq:
        ax.legend(fontsize=SMALL_PT)
    else:
        _empty(ax, "no successful trial with an RA phase long enough for a spectrum")
    ax.set_xlabel("dominant frequency of the turning rate in the RA phase (Hz)")
    ax.set_ylabel("trials")
    ax.set_title("Heading oscillation")

    ax = axes[2]
    spec = ds["ra_spectrum"]
    if np.isfinite(spec.values).any():
        for r, role in enumerate(ds["role"].values):
            ax.plot(ds["frequency"], spec.sel(role=role), color=PALETTE[r + 3], label=str(role))
        ax.legend(fontsize=SMALL_PT)
    else:
        _empty(ax, "no RA spectra")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("mean normalised periodogram")
    ax.set_title("RA-phase turning-rate spectrum")
    _caption(fig, config, _counts_line(ds))
    return fig


def _pct(x):
    v = float(x)
    return "n/a" if not np.isfinite(v) else f"{v:.0%}"


def plot_activation(ds, config=None):
    """Heat maps of the mean Z(y + bias) per neuron and phase, for gripper and grippee, and their difference."""
    import matplotlib.pyplot as plt

    act = ds["activation"]
    fig, axes = plt.subplots(3, 1, figsize=(PAGE_WIDTH_IN, 9.0), constrained_layout=True)
    neurons = ds["neuron"].values
    phases = list(ds["phase"].values)
    for ax, role in zip(axes[:2], ds["role"].values):
        a = act.sel(role=role).values
        im = ax.imshow(a, vmin=0, vmax=1, cmap="viridis", aspect="auto")
        n = ds["activation_n"].sel(role=role).values
        ax.set_yticks(range(len(phases)), [f"{p} (n={k})" for p, k in zip(phases, n)])
        ax.set_xticks(range(len(neurons)), neurons)
        ax.set_xlabel("hidden neuron")
        ax.grid(False)
        ax.set_title(f"s-bot-{role}")
        if not np.isfinite(a).any():
            _empty(ax, "no successful trial")
    fig.colorbar(im, ax=axes[:2], label="mean Z(y + β)", shrink=0.9)
    diff = act.sel(role="gripper").values - act.sel(role="grippee").values
    lim = max(0.05, float(np.nanmax(np.abs(diff))) if np.isfinite(diff).any() else 0.05)
    im2 = axes[2].imshow(diff, vmin=-lim, vmax=lim, cmap="RdBu_r", aspect="auto")
    axes[2].set_yticks(range(len(phases)), phases)
    axes[2].set_xticks(range(len(neurons)), neurons)
    axes[2].set_xlabel("hidden neuron")
    axes[2].set_title("gripper − grippee")
    axes[2].grid(False)
    fig.colorbar(im2, ax=axes[2], label="difference", shrink=0.9)
    _caption(fig, config, "phases detected from behaviour; mean of per-trial means over successful trials")
    return fig


def _shade(ax, time, labels):
    labels = np.asarray(labels)
    start = 0
    for t in range(1, len(labels) + 1):
        if t == len(labels) or labels[t] != labels[start]:
            code = int(labels[start])
            if code in PHASE_COLOURS:
                t1 = time[min(t, len(time) - 1)] if code != 3 else time[start] + (time[1] - time[0])
                ax.axvspan(time[start], t1, color=PHASE_COLOURS[code], alpha=0.18, lw=0)
            start = t


def plot_example(ds, config=None):
    """All 10 neurons of both robots in one trial, phases shaded, with both turning rates."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(PAGE_WIDTH_IN, 8.5), sharex=True, constrained_layout=True)
    ex = int(ds.attrs.get("example_trial", -1))
    time = ds["time"].values
    labels = ds["example_phase"].values
    inside = labels >= 0
    last = int(np.flatnonzero(inside)[-1]) if inside.any() else len(time) - 1
    grip = int(ds.attrs.get("example_gripper", -1))
    # seaborn's colour-blind palette; neurons 6-10 dashed so that no two lines rely on hue alone
    neuron_style = lambda k: {"color": PALETTE[k % len(PALETTE)], "ls": "-" if k < 5 else "--"}  # noqa: E731
    for r, ax in enumerate(axes[:2]):
        robot = str(ds["robot"].values[r])
        role = "" if grip < 0 else (" (gripper)" if grip == r else " (grippee)")
        if ex < 0:
            _empty(ax, "no successful trial to show")
        else:
            _shade(ax, time, labels)
            a = ds["example_activation"].values[: last + 1, r]
            for k in range(a.shape[1]):
                ax.plot(time[: last + 1], a[:, k], lw=1.1, label=f"{k + 1}", **neuron_style(k))
        ax.set_ylim(-0.02, 1.02)
        ax.set_ylabel(f"s-bot {robot}{role}\nZ(y + β)")
    if ex >= 0:
        axes[0].legend(title="neuron", ncol=1, fontsize=SMALL_PT, title_fontsize=SMALL_PT, loc="upper left",
                       bbox_to_anchor=(1.01, 1.0))
        ax = axes[2]
        _shade(ax, time, labels)
        for r in range(2):
            ax.plot(time[: last + 1], ds["example_turning_rate"].values[: last + 1, r], color=PALETTE[r],
                    label=f"s-bot {ds['robot'].values[r]}")
        ax.legend(fontsize=SMALL_PT, loc="upper right")
        handles = [plt.Rectangle((0, 0), 1, 1, color=PHASE_COLOURS[c], alpha=0.3) for c in PHASE_COLOURS]
        axes[2].legend(handles + ax.get_legend_handles_labels()[0],
                       [PHASE_NAMES[c] for c in PHASE_COLOURS] + ax.get_legend_handles_labels()[1],
                       fontsize=SMALL_PT, ncol=1, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    else:
        _empty(axes[2], "no successful trial to show")
    axes[2].set_ylabel("turning rate (°/s)")
    axes[2].set_xlabel("time (s)")
    title = f"example trial {ex}" if ex >= 0 else "example trial: none"
    if ex >= 0:
        title += f" ({ds['condition'].values[ex]}, α = {float(ds.alpha[ex]):.0f}°, β = {float(ds.beta[ex]):.0f}°)"
    axes[0].set_title(title)
    _caption(fig, config)
    return fig


# The two growth rates of |y_L - y_R|, by variable of phases.nc, each with the one name the book uses for it.
GROWTH_RATES = {
    "growth_rate": "growth rate in the RA phase",
    "growth_rate_pregrip": "growth rate from the start to 90 % of its maximum",
}


def symmetric_growth(ds, name="growth_rate"):
    """The finite values of growth rate ``name`` over the successful symmetric trials."""
    g = ds[name].where((ds["condition"] == "symmetric") & ds["success"].astype(bool)).values
    return g[np.isfinite(g)]


def plot_symmetry(ds, config=None):
    """|y_L - y_R| over time (log scale) and the role predictability from y_L - y_R against time."""
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(PAGE_WIDTH_IN, 8.0), constrained_layout=True)
    time = ds["time"].values
    for c, cond in enumerate(ds["trace_condition"].values):
        q = ds["ydist_quantiles"].sel(trace_condition=cond).values
        ok = np.isfinite(q[1]) & (q[1] > 0)
        if ok.any():
            n = int(ds["ydist_n"].sel(trace_condition=cond).values[0])
            ax.plot(time[ok], q[1, ok], color=PALETTE[c], label=f"{cond} starts (median, n = {n})")
            lo = np.where(q[0] > 0, q[0], np.nan)
            ax.fill_between(time[ok], lo[ok], q[2, ok], color=PALETTE[c], alpha=0.2, lw=0)
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("|y_L − y_R| (median, interquartile band)")
    notes = []
    for name, what in GROWTH_RATES.items():
        if name not in ds:
            continue
        g = symmetric_growth(ds, name)
        notes.append(f"{what}: median {np.median(g):.3f} /s ({len(g)} successful symmetric trials)"
                     if len(g)
                     else f"{what}: no successful symmetric trial qualifies")
    note = "\n".join(textwrap.fill(n, NOTE_CHARS) for n in notes)
    ax.set_title("Symmetry breaking of the hidden states")
    ax.text(0.02, 0.02, note, transform=ax.transAxes, fontsize=SMALL_PT)
    if ax.get_legend_handles_labels()[0]:
        # Headroom on the log axis so the legend (top) and the notes (bottom) leave the curves readable.
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo / 3, hi * 5)
        ax.legend(fontsize=SMALL_PT, loc="upper left")

    shown = False
    missing = []
    # Same colour per group as in the left panel (asymmetric, symmetric), plus all starts.
    for k, grp in enumerate(("asymmetric", "symmetric", "all")):
        acc = ds["role_accuracy"].sel(group=grp).values
        ok = np.isfinite(acc)
        if not ok.any():
            row = ds.sel(group=grp)
            missing.append(f"{grp}: too few successes per role for {int(ds.attrs.get('role_folds', 5))}-fold CV "
                           f"(gripper L {int(row.n_gripper_L)}, R {int(row.n_gripper_R)})")
        if ok.any():
            shown = True
            ax2.plot(time[ok], acc[ok], color=PALETTE[k], label=f"{grp} starts")
            ax2.plot(time[ok], ds["role_chance"].sel(group=grp).values[ok], color=PALETTE[k], ls=":", lw=1,
                     label=f"{grp}: majority-class rate")
            tp = float(ds["role_predictable_time"].sel(group=grp))
            if np.isfinite(tp):
                ax2.axvline(tp, color=PALETTE[k], ls="--", lw=0.8)
    thr = float(ds.attrs.get("role_accuracy_threshold", 0.8))
    ax2.axhline(thr, color="0.5", lw=0.8, ls="--")
    if shown:
        ax2.legend(fontsize=SMALL_PT, loc="upper left", ncol=2)
    else:
        _empty(ax2, "\n".join(missing))
    if missing and shown:
        ax2.text(0.02, 0.02, "\n".join(missing), transform=ax2.transAxes, fontsize=SMALL_PT, color="0.3")
    ax2.set_ylim(0.3, 1.02)
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel(f"{int(ds.attrs.get('role_folds', 5))}-fold CV accuracy")
    ax2.set_title("Who becomes the gripper? Linear discriminant on y_L − y_R")
    _caption(fig, config, _counts_line(ds))
    return fig
