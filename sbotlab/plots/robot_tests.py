"""Figures of the robot-test protocol (Table 1 in simulation), from ``robot_tests.nc``.

* ``plot_attempts(ds, config) -> Figure``: the share of trials connecting at
  each attempt, per condition, beside the paper's Table 1.
* ``plot_sweep(ds, config) -> Figure``: first-attempt success, all successes,
  failures and failed attempts against the perception profile's strength.
* ``animate_recovery_i1(ds, config)`` / ``animate_recovery_i2(ds, config) -> Animation``:
  the recorded trial whose first attempt failed as I1 (I2) and that then connected.
"""
from __future__ import annotations

import numpy as np

from sbotlab.data import paper
from sbotlab.plots.common import PAGE_WIDTH_IN, PALETTE, SMALL_PT, Animation, gif_stride, scale_caption
from sbotlab.stages import robot_tests as rt

ATTEMPT_LABELS = ("1st", "2nd", "3rd", "later", "failures", "unresolved")


def _shares(row: dict) -> list[float]:
    n = row["trials"]
    return [row[k] / n if n else np.nan for k in ATTEMPT_LABELS]


def plot_attempts(ds, config=None):
    """Stacked shares of trials by the attempt at which they connected, simulation beside the paper."""
    import matplotlib.pyplot as plt

    printed, n_p = paper.TABLE1["rows"], paper.TABLE1["trials_per_test"]
    fig, ax = plt.subplots(figsize=(PAGE_WIDTH_IN, 4.2), constrained_layout=True)
    labels, bars = [], []
    sim = rt.table(ds)
    sim_n = sim[0]["trials"]
    for row, test in zip(sim, ds.condition_table1.values):
        p = printed.get(str(test))
        if p is not None:
            labels.append(f"paper\n{test}")
            bars.append([p["1st"] / n_p, p["2nd"] / n_p, p["3rd"] / n_p, 0.0, p["failures"] / n_p, 0.0])
        labels.append("\n".join(row["condition"].split("-")))  # sim-G30-apart -> three short lines
        bars.append(_shares(row))
    bars = np.asarray(bars, float)
    x = np.arange(len(labels))
    bottom = np.zeros(len(labels))
    for j, name in enumerate(ATTEMPT_LABELS):
        ax.bar(x, 100 * bars[:, j], bottom=100 * bottom, color=PALETTE[j % len(PALETTE)], label=name, width=0.7,
               edgecolor="white", linewidth=0.5)
        bottom += np.nan_to_num(bars[:, j])
    ax.set_xticks(x, labels, fontsize=SMALL_PT)
    ax.set_ylabel("trials (%)")
    ax.set_ylim(0, 105)
    ax.legend(title="connected at attempt", fontsize=SMALL_PT, title_fontsize=SMALL_PT, ncol=1,
              loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.9)
    ax.set_title(f"Attempts to connect: Table 1 (real s-bots, {n_p} trials per test) and the simulated\n"
                 f"protocol ({sim_n} trials per condition)", fontsize=SMALL_PT + 1)
    cap = scale_caption(config or {})
    if cap:
        fig.text(0.01, -0.02, cap, fontsize=SMALL_PT, color="0.3", va="top")
    return fig


def plot_sweep(ds, config=None):
    """Outcomes against the strength of the swept perception profile (0 nominal, 1 as defined)."""
    import matplotlib.pyplot as plt

    s = rt.sweep_summary(ds)
    n = s["trials"].astype(float)
    fig, (ax_o, ax_a) = plt.subplots(1, 2, figsize=(PAGE_WIDTH_IN, 3.6), constrained_layout=True)
    for j, (key, label) in enumerate((("first", "connected at the 1st attempt"), ("success", "connected"),
                                      ("failure", "failed (partner lost 60 s)"), ("unresolved", "unresolved"))):
        ax_o.plot(s["strength"], 100 * s[key] / n, marker="o", ms=3.5, color=PALETTE[j], label=label)
    ax_o.set_ylim(-2, 102)
    ax_o.set_ylabel(f"trials (%), n = {int(n[0])} per point")
    for j, kind in enumerate(("I1", "I2")):
        ax_a.plot(s["strength"], s[kind] / n, marker="o", ms=3.5, color=PALETTE[4 + j], label=f"{kind} attempts")
    ax_a.set_ylabel("failed attempts per trial")
    profile = ds.attrs.get("sweep_profile", "?")
    for ax in (ax_o, ax_a):
        ax.set_xlabel(f"strength of profile '{profile}'")
        ax.axvline(1.0, color="0.5", linestyle=":", linewidth=1)
        ax.legend(fontsize=SMALL_PT, framealpha=0.9)
    ax_o.set_title("Outcomes")
    ax_a.set_title("Inaccuracies")
    cap = scale_caption(config or {})
    if cap:
        fig.text(0.01, -0.02, cap, fontsize=SMALL_PT, color="0.3", va="top")
    return fig



def animate_recovery(ds, kind: str) -> Animation:
    """The recorded recovery from a failed first attempt of ``kind`` ("I1" or "I2"), or a frame saying there is none."""
    from sbotlab.plots.trial import animate_trial

    snap = rt.as_snapshots(ds, kind)
    stride = gif_stride(int(snap.end_step.values[0])) if snap.sizes.get("trial") else 4
    missing = f"No trial of this controller failed its first attempt as {kind} and then connected."
    return animate_trial(snap, example=kind, title=f"{kind} recovery", missing=missing, step_stride=stride)


def animate_recovery_i1(ds, config=None) -> Animation:
    """A recovery after an I1 inaccuracy (maladroit manoeuvres) at the first attempt."""
    return animate_recovery(ds, "I1")


def animate_recovery_i2(ds, config=None) -> Animation:
    """A recovery after an I2 inaccuracy (both robots gripping) at the first attempt."""
    return animate_recovery(ds, "I2")
