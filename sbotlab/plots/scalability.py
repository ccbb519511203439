"""Figures of the scalability stage (beyond two robots), from ``scalability.nc``.

* ``plot_success(ds, config) -> Figure``: the share of trials in which all N
  robots form one structure (and in which any grip forms), and the size of the
  largest structure, against N, with 95 % intervals.
* ``plot_shapes(ds, config) -> Figure``: the trials' final shapes (pairs,
  chains, stars ...) for N = 3 and N = 4.
* ``animate_structure(ds, config)`` / ``animate_failure(ds, config) -> Animation``:
  the recorded example trials, one that formed one structure and one that
  did not, every robot drawn as in ``plots.trial`` and each grip as a link.
"""
from __future__ import annotations

import textwrap

import numpy as np

from sbotlab.plots.common import PAGE_WIDTH_IN, PALETTE, SMALL_PT, Animation, arena_axes, gif_stride, scale_caption
from sbotlab.stages import scalability as sc

SHAPE_NS = (3, 4)  # the numbers of robots whose shapes are shown


def _caption(fig, config) -> None:
    cap = scale_caption(config or {})
    if cap:
        fig.text(0.01, -0.02, cap, fontsize=SMALL_PT, color="0.3", va="top")


def _errorbar(ax, x, rows, key, scale, color, label, marker="o"):
    """``key``'s values with their intervals (``<measure>_low`` and ``_high``; a share's measure drops ``_rate``)."""
    y = np.array([r[key] for r in rows], float) * scale
    key = key.removesuffix("_rate")
    lo = np.array([r[f"{key}_low"] for r in rows], float) * scale
    hi = np.array([r[f"{key}_high"] for r in rows], float) * scale
    ax.errorbar(x, y, yerr=[np.maximum(y - lo, 0), np.maximum(hi - y, 0)], color=color, marker=marker, ms=4,
                capsize=3, label=label)


def plot_success(ds, config=None):
    """One structure and any grip (% of trials), and the largest structure's mean size, against N."""
    import matplotlib.pyplot as plt

    rows = sc.summary(ds)
    n = np.array([r["n_robots"] for r in rows], float)
    fig, (ax_s, ax_l) = plt.subplots(1, 2, figsize=(PAGE_WIDTH_IN, 3.6), constrained_layout=True)
    _errorbar(ax_s, n, rows, "one_structure_rate", 100, PALETTE[0], "all robots in one structure")
    _errorbar(ax_s, n + 0.06, rows, "any_grip_rate", 100, PALETTE[1], "at least one grip", marker="s")
    ax_s.set_ylim(-2, 102)
    ax_s.set_ylabel(f"trials (%), {rows[0]['trials'] if rows else 0} per N")
    ax_s.set_title("Assembly")
    _errorbar(ax_l, n, rows, "largest", 1, PALETTE[2], "largest structure")
    _errorbar(ax_l, n + 0.06, rows, "n_alone", 1, PALETTE[3], "robots left alone", marker="s")
    if len(n):
        ax_l.plot(n, n, color="0.5", linestyle=":", linewidth=1, label="all N robots")
    ax_l.set_ylabel("robots (mean)")
    ax_l.set_title("Structure size")
    for ax in (ax_s, ax_l):
        ax.set_xlabel("robots N")
        ax.set_xticks(n)
        ax.legend(fontsize=SMALL_PT, framealpha=0.9)
    _caption(fig, config)
    return fig


def plot_shapes(ds, config=None):
    """The share of trials ending in each shape, for N = 3 and N = 4 (those of them the dataset holds)."""
    import matplotlib.pyplot as plt

    shown = [n for n in SHAPE_NS if n in [int(v) for v in ds.n_robots.values]]
    fig, axes = plt.subplots(1, max(1, len(shown)), figsize=(PAGE_WIDTH_IN, 3.8), constrained_layout=True,
                             squeeze=False)
    if not shown:
        axes[0, 0].axis("off")
        axes[0, 0].text(0.5, 0.5, "No trials with 3 or 4 robots in this build.", ha="center", va="center")
    for ax, n in zip(axes[0], shown):
        counts = sc.shape_counts(ds, n)
        total = sum(c for _, c in counts)
        names = [s for s, _ in counts][::-1]
        shares = [100 * c / total if total else 0.0 for _, c in counts][::-1]
        y = np.arange(len(names))
        ax.barh(y, shares, color=PALETTE[0], height=0.7)
        for yi, share, (_, c) in zip(y, shares, counts[::-1]):
            ax.text(share + 1, yi, str(c), va="center", fontsize=SMALL_PT)
        ax.set_yticks(y, names, fontsize=SMALL_PT)
        ax.set_xlim(0, 115)
        ax.set_xlabel(f"trials (%), of {total}")
        ax.set_title(f"N = {n}")
    _caption(fig, config)
    return fig


def _example(ds, kind):
    """(positions, headings, apertures, grip steps, end step, robots) of one example, or None without one."""
    x = list(ds.example.values).index(kind) if kind in list(ds.example.values) else None
    if x is None or int(ds.example_end_step.values[x]) < 0:
        return None
    end = int(ds.example_end_step.values[x])
    pos = np.asarray(ds.example_pos.values[x])
    robots = np.flatnonzero(np.all(np.isfinite(pos[0]), axis=-1))
    return (pos[:, robots], np.asarray(ds.example_heading.values[x])[:, robots],
            np.asarray(ds.example_aperture.values[x])[:, robots],
            np.asarray(ds.example_grip_step.values[x])[np.ix_(robots, robots)], end, len(robots))


def _limits(pos, end, margin):
    p = pos[: end + 1].reshape(-1, 2)
    p = p[np.all(np.isfinite(p), axis=1)]
    if not len(p):
        return (-1.0, 1.0), (-1.0, 1.0)
    lo, hi = p.min(axis=0) - margin, p.max(axis=0) + margin
    centre, half = (lo + hi) / 2, max(hi - lo) / 2
    return (centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half)


def animate_example(ds, kind: str, title: str, fps: int = 8) -> Animation:
    """An example trial of N robots, one frame every ``gif_stride`` steps, the last held a second."""
    import matplotlib.pyplot as plt

    from sbotlab.engine.params import WorldParams
    from sbotlab.plots.trial import draw_robot

    found = _example(ds, kind)
    if found is None:
        fig, ax = plt.subplots(figsize=(5, 2.5))
        ax.axis("off")
        text = {"structure": "No trial of this build formed a structure.",
                "failure": "Every trial of this build formed one structure."}.get(kind, f"No {kind} example.")
        ax.text(0.5, 0.5, text, ha="center", va="center", fontsize=11)
        return Animation(fig, lambda i: (), [0], fps)
    pos, heading, aperture, grip_step, end, n = found
    w = WorldParams()
    dt = float(ds.attrs.get("dt_s", w.dt))
    limits = _limits(pos, end, w.radius + 3)
    colors = [PALETTE[i % len(PALETTE)] for i in range(n)]
    stride = gif_stride(end)
    frames = list(range(0, end + 1, stride))
    if frames[-1] != end:
        frames.append(end)
    frames += [end] * int(fps)
    fig, ax = plt.subplots(figsize=(4.8, 5.2))
    fig.subplots_adjust(top=0.8, bottom=0.1)
    trial = int(ds.example_trial.values[list(ds.example.values).index(kind)])
    head = textwrap.fill(f"{title}: {n} robots, trial {trial}", 55)

    def draw(step):
        ax.clear()
        for r in range(n):
            ax.plot(pos[: step + 1, r, 0], pos[: step + 1, r, 1], color=colors[r], linewidth=1.0, alpha=0.7)
            draw_robot(ax, pos[step, r], heading[step, r], aperture[step, r], colors[r], label=str(r + 1))
        held = np.argwhere((grip_step >= 0) & (grip_step <= step))
        for i, j in held:
            ax.annotate("", xy=pos[step, j], xytext=pos[step, i], zorder=8,
                        arrowprops={"arrowstyle": "->", "color": "black", "linewidth": 1.5})
        arena_axes(ax, limits)
        ax.set_title(f"{head}\nt = {step * dt:.1f} s, {len(held)} grip(s) (arrow: gripper to gripped)",
                     fontsize=SMALL_PT, loc="left")
        return ()

    return Animation(fig, draw, frames, fps)


def animate_structure(ds, config=None) -> Animation:
    """The example trial that formed one structure (or its largest), animated."""
    return animate_example(ds, "structure", "robots forming a structure")


def animate_failure(ds, config=None) -> Animation:
    """The example trial that did not join all robots into one structure, animated."""
    return animate_example(ds, "failure", "no single structure")
