"""One recorded trial drawn as snapshots (Fig. 3) and as an animated GIF.

``snap`` is ``snapshots.nc`` (``sbotlab snapshots``): per-step recordings of
the chosen controller, one trial per ``example`` ("success", "failure"),
with the steps to show in ``phase_step``.  Robots are drawn to scale: the
turret (11.6 cm), the heading, the gripper socket and the two claws, whose
length grows as the gripper closes (claw length 2 cm x (1 - aperture)), as
in the simulator; trajectories are drawn up to the shown step and penalised
collisions are marked with a cross.

* ``plot_snapshots(snap, config)`` (Fig. 3) and ``plot_snapshots_failure(snap, config)``: Figures
* ``animate_trial_success(snap, config)`` / ``animate_trial_failure(snap, config)``: Animations
  (``animate_trial`` with its options; ``plots.common.save_animation`` writes the GIF)

When the requested kind of trial was not found among the recorded ones, the
figure says so instead of showing something else under that name.
"""
from __future__ import annotations

import textwrap

import numpy as np
import matplotlib.pyplot as plt
from matplotlib.patches import Circle, Polygon

from sbotlab.engine.params import WorldParams
from sbotlab.plots.common import PAGE_WIDTH_IN, PALETTE, SMALL_PT, Animation, arena_axes, scale_caption

_W = WorldParams()
ROBOT_COLORS = {"L": PALETTE[0], "R": PALETTE[1]}
PANEL_TITLES = ("(a) initial configuration", "(b) starting phase", "(c) role allocation phase",
                "(d) gripping phase", "(e) success (grip)")
# A failed trial has no gripping phase: its panels are named by time only.
FAILURE_TITLES = ("(a) initial configuration", "(b) a third of the trial", "(c) half of the trial",
                  "(d) 2 s before the end", "(e) end of the trial (failure)")
ROBOT_NAMES = {0: "s-bot L", 1: "s-bot R"}


def examples(snap) -> list[str]:
    """The kinds of trial present in a snapshots dataset."""
    if "example" not in snap.coords or snap.sizes.get("trial", 0) == 0:
        return []
    return [str(e) for e in snap["example"].values]


def _trial(snap, example):
    names = examples(snap)
    if example not in names:
        return None
    return snap.isel(trial=names.index(example))


def _outcome(tr) -> str:
    g = int(tr["gripper"].item())
    T = int(tr["end_step"].item())
    if g >= 0:
        return f"{ROBOT_NAMES[g]} grips at t = {T * _W.dt:.1f} s"
    if int(tr["n_collisions"].item()) > 0 and T < _W.max_steps:
        return f"failure: penalised collision at t = {T * _W.dt:.1f} s"
    return f"failure: no grip within {_W.max_steps * _W.dt:.0f} s"


def draw_robot(ax, xy, heading_deg, aperture, color, label=None, radius=_W.radius):
    """Draw one s-bot: turret, heading line, socket and claws (claw length 2 cm x (1 - aperture))."""
    x, y = float(xy[0]), float(xy[1])
    h = np.radians(float(heading_deg))
    fwd = np.array([np.cos(h), np.sin(h)])
    side = np.array([-fwd[1], fwd[0]])
    c = np.array([x, y])
    ax.add_patch(Circle((x, y), radius, facecolor=(*color[:3], 0.25), edgecolor=color, linewidth=1.5, zorder=3))
    ax.plot(*zip(c, c + 0.8 * radius * fwd), color=color, linewidth=1.5, zorder=4)
    # gripper socket: a dark arc of +-gripper_half_width at the front
    arc = np.linspace(-_W.gripper_half_width, _W.gripper_half_width, 12)
    pts = c + radius * (np.cos(arc)[:, None] * fwd + np.sin(arc)[:, None] * side)
    ax.plot(pts[:, 0], pts[:, 1], color="black", linewidth=2.5, zorder=4, solid_capstyle="butt")
    reach = _W.claw_length * (1.0 - float(aperture))
    x0 = radius * np.cos(_W.claw_base_angle)
    lateral = radius * np.sin(_W.claw_base_angle)
    for s in (-1.0, 1.0):
        base_out = c + x0 * fwd + s * lateral * side
        base_in = c + (x0 + 0.15) * fwd + s * (lateral - 0.9) * side
        tip = c + (x0 + max(reach, 0.25)) * fwd + s * (lateral - 0.2) * side
        ax.add_patch(Polygon([base_out, tip, base_in], closed=True, facecolor="black", edgecolor="black",
                             linewidth=0.5, zorder=5))
    if label:
        ax.text(x, y, label, ha="center", va="center", fontsize=SMALL_PT, color="black", zorder=6, fontweight="bold")


def _limits(tr, T):
    pos = np.asarray(tr["pos"].values)[: T + 1].reshape(-1, 2)
    lo = pos.min(axis=0) - _W.radius - 3
    hi = pos.max(axis=0) + _W.radius + 3
    centre, half = (lo + hi) / 2, max(hi - lo) / 2
    return (centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half)


def draw_state(ax, tr, step, limits=None, title=None):
    """Trajectories up to ``step``, collisions so far and both robots at ``step``."""
    T = int(tr["end_step"].item())
    step = int(min(step, T))
    pos = np.asarray(tr["pos"].values)
    heading = np.asarray(tr["heading"].values)
    aperture = np.asarray(tr["aperture"].values)
    for r, name in enumerate(("L", "R")):
        ax.plot(pos[: step + 1, r, 0], pos[: step + 1, r, 1], color=ROBOT_COLORS[name], linewidth=1.0, alpha=0.8)
        draw_robot(ax, pos[step, r], heading[step, r], aperture[step, r], ROBOT_COLORS[name], label=name)
    hits = np.flatnonzero(np.asarray(tr["collision"].values)[: step + 1])
    if len(hits):
        mid = pos[hits].mean(axis=1)
        ax.scatter(mid[:, 0], mid[:, 1], marker="x", color="crimson", s=40, zorder=7, linewidths=1.5)
    arena_axes(ax, limits or _limits(tr, T))
    ap = " / ".join(f"{a:.1f}" for a in aperture[step])
    label = f"t = {step * _W.dt:.1f} s\naperture L/R {ap}"
    ax.set_title(f"{title}\n{label}" if title else label, fontsize=SMALL_PT, loc="left")


def _message_figure(text, size=(8, 3)):
    fig, ax = plt.subplots(figsize=size)
    ax.axis("off")
    ax.text(0.5, 0.5, text, ha="center", va="center", fontsize=11, wrap=True)
    return fig


def _missing_text(snap, example) -> str:
    a = snap.attrs
    return (f"No {'successful' if example == 'success' else 'failed'} trial among the "
            f"{a.get('n_recorded', '?')} recorded trials of the chosen controller "
            f"({a.get('n_recorded_success', '?')} succeeded)")


def plot_snapshots(snap, config=None):
    """Fig. 3: the successful trial at five steps (initial, starting, role allocation, gripping, grip)."""
    return snapshots_figure(snap, "success", config)


def plot_snapshots_failure(snap, config=None):
    """Fig. 3's panels for the recorded failed trial (beyond the paper)."""
    return snapshots_figure(snap, "failure", config)


def snapshots_figure(snap, example="success", config=None):
    """The trial of kind ``example`` at five steps, as in Fig. 3.

    The steps are ``phase_step``: for a successful trial whose detected phases
    include an RA phase (``phases_detected``), the middle step of each detected
    phase (``sbotlab.stages.posteval.phase_snapshot_steps``); otherwise fixed
    fractions of the trial (``snapshot_steps``), titled by time.  If no
    trial of that kind was recorded, the figure shows the other kind under a
    title that says so, or only a message.
    """
    tr = _trial(snap, example)
    heading = f"Fig. 3: snapshots of a {'successful' if example == 'success' else 'failed'} trial"
    if tr is None:
        other = "failure" if example == "success" else "success"
        tr = _trial(snap, other)
        if tr is None:
            return _message_figure(_missing_text(snap, example) + ".")
        heading = _missing_text(snap, example) + f"; showing a {'failed' if other == 'failure' else 'successful'} trial instead"
        example = other
    steps = np.asarray(tr["phase_step"].values, dtype=int)
    T = int(tr["end_step"].item())
    detected = bool(tr["phases_detected"].item()) if "phases_detected" in tr else False
    titles = list(PANEL_TITLES) if detected else list(FAILURE_TITLES[:4]) + [
        PANEL_TITLES[4] if example == "success" else FAILURE_TITLES[4]]
    # Three panels a row, so that each is large enough to read at the width of a page.
    ncols = 3
    nrows = -(-len(steps) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(PAGE_WIDTH_IN, 3.3 * nrows + 0.9), squeeze=False)
    axes = axes.ravel()
    for ax in axes[len(steps):]:
        fig.delaxes(ax)
    limits = _limits(tr, T)
    for ax, s, title in zip(axes, steps, titles):
        draw_state(ax, tr, s, limits, title)
    alpha, beta = float(tr["alpha"]), float(tr["beta"])
    fig.suptitle(f"{heading}\n(alpha, beta) = ({alpha:.0f}, {beta:.0f}) deg, d = {float(tr['distance']):.1f} cm; "
                 f"{_outcome(tr)}", fontsize=11)
    if detected:
        note = ("snapshot steps: 0, the middle step of each phase detected from behaviour (starting, RA, gripping; "
                "rule in sbotlab.analysis.behaviour), and the grip; x: penalised collision")
    else:
        note = ("snapshot steps: 0, T/3, T/2, T - 2 s, T (fixed fractions of the trial of T steps: "
                "no detected RA phase); x: penalised collision")
    cap = "\n".join(textwrap.fill(p, 95) for p in (scale_caption(config or {}), note) if p)
    fig.tight_layout()
    fig.text(0.01, -0.03, cap, ha="left", va="top", fontsize=SMALL_PT, color="0.3")
    return fig


def animate_trial(snap, example="success", step_stride=4, fps=8, title=None, missing=None) -> Animation:
    """The trial of kind ``example`` animated, one frame every ``step_stride`` steps, the last held a second.

    ``title`` replaces the first line of the frame's title.  Without such a
    trial the animation is a single frame saying so (``missing``, if given, says why).
    """
    tr = _trial(snap, example)
    if tr is None:
        fig = _message_figure(textwrap.fill(missing or _missing_text(snap, example) + ".", 50), size=(5, 2.5))
        return Animation(fig, lambda i: (), [0], fps)
    T = int(tr["end_step"].item())
    frames = list(range(0, T + 1, max(1, int(step_stride))))
    if frames[-1] != T:
        frames.append(T)
    frames += [T] * int(fps)  # hold the last frame for a second (repeats are cheap to draw)
    limits = _limits(tr, T)
    fig, ax = plt.subplots(figsize=(4.5, 5.2))
    fig.subplots_adjust(top=0.76, bottom=0.1)  # room for the four-line title
    kind = "successful" if example == "success" else "failed"
    head = f"{kind} trial" if title is None else textwrap.fill(title, 60)
    head += f", (alpha, beta) = ({float(tr['alpha']):.0f}, {float(tr['beta']):.0f}) deg"

    def draw(step):
        ax.clear()
        draw_state(ax, tr, step, limits, head + ("\n" + _outcome(tr) if step >= T else ""))
        return ()

    return Animation(fig, draw, frames, fps)


def animate_trial_success(snap, config=None) -> Animation:
    """The recorded successful trial, every fourth step (figures/<scale>/sbotlab-trial-success.gif)."""
    return animate_trial(snap, "success")


def animate_trial_failure(snap, config=None) -> Animation:
    """The recorded failed trial, every fourth step (figures/<scale>/sbotlab-trial-failure.gif)."""
    return animate_trial(snap, "failure")
