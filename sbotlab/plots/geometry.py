"""The simulated s-bot's geometry (section 3, Figs. 1c and 2b), drawn from the simulator's own constants."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Polygon, Wedge

from sbotlab.plots.common import PAGE_WIDTH_IN, PALETTE, SMALL_PT

SECTOR_RADIUS = 16.0  # cm drawn for the camera sectors (the real range, 50 cm, would not fit)


def _claws(world, aperture):
    """The two claw triangles (as in the paper: triangles growing out of the body), robot frame, cm."""
    r, base = world.radius, world.claw_base_angle
    reach = world.claw_length * (1.0 - aperture)
    tris = []
    for side in (-1.0, 1.0):
        root = np.array([r * np.cos(base), side * r * np.sin(base)])
        inner = np.array([r * np.cos(base * 2.2), side * r * np.sin(base * 2.2)])
        tip = root + np.array([reach, 0.0])
        tris.append(np.array([inner, root, tip]))
    return tris


def _robot(ax, world, xy=(0.0, 0.0), heading=0.0, aperture=0.2, colour=None, label=None, sectors=False):
    """Draw one s-bot at ``xy`` (cm) heading ``heading`` (rad, world frame)."""
    colour = colour or PALETTE[0]
    c, s = np.cos(heading), np.sin(heading)
    rot = np.array([[c, -s], [s, c]])
    xy = np.asarray(xy, float)
    if sectors:
        for k in range(8):
            lo = np.degrees(heading) + 45.0 * k
            ax.add_patch(Wedge(xy, SECTOR_RADIUS, lo, lo + 45.0, facecolor=PALETTE[k % len(PALETTE)],
                               alpha=0.13, edgecolor="0.5", lw=0.6))
            mid = np.radians(lo + 22.5)
            ax.text(*(xy + 0.8 * SECTOR_RADIUS * np.array([np.cos(mid), np.sin(mid)])), f"CAM$_{k + 1}$",
                    ha="center", va="center", fontsize=SMALL_PT)
    ax.add_patch(Circle(xy, world.radius, facecolor=colour, alpha=0.35, edgecolor=colour, lw=1.5))
    for tri in _claws(world, aperture):
        ax.add_patch(Polygon(xy + tri @ rot.T, closed=True, facecolor="0.25", edgecolor="0.1", lw=0.8))
    nose = xy + rot @ np.array([world.radius * 0.9, 0.0])
    ax.annotate("", xy=xy + rot @ np.array([world.radius * 1.9, 0.0]), xytext=xy,
                arrowprops=dict(arrowstyle="->", color="0.15", lw=1.2))
    if sectors:
        ax.text(*(xy + rot @ np.array([world.radius * 1.2, -1.2])), "heading", fontsize=SMALL_PT, color="0.15")
    if label:
        ax.text(xy[0], xy[1] + world.radius + 1.5, label, ha="center", va="center", fontsize=SMALL_PT)
    return nose


def plot_geometry(world=None, alpha_deg: float = 45.0, beta_deg: float = 90.0, distance: float = 27.5,
                  config=None):
    """Two panels: (a) one s-bot with its turret, claws, GS beam and the eight camera sectors;
    (b) a starting configuration (alpha, beta) as in the paper's Fig. 2b.

    Everything is drawn from ``world`` (a :class:`sbotlab.engine.params.WorldParams`, default values when None).
    """
    from sbotlab.engine.params import WorldParams

    from sbotlab.plots.common import scale_caption

    world = world or WorldParams()
    # One panel above the other, so that the labels stay readable at the width of a page.
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(PAGE_WIDTH_IN * 0.85, 11.0), gridspec_kw={"height_ratios": [1, 0.8]})

    # (a) one s-bot, heading +x.
    _robot(ax1, world, aperture=0.3, sectors=True)
    gs_far = world.radius + world.gs_range
    half = world.gs_half_angle
    beam = np.array([[world.radius * np.cos(half), -world.radius * np.sin(half)],
                     [gs_far * np.cos(half), -gs_far * np.sin(half)],
                     [gs_far * np.cos(half), gs_far * np.sin(half)],
                     [world.radius * np.cos(half), world.radius * np.sin(half)]])
    ax1.add_patch(Polygon(beam, closed=True, facecolor=PALETTE[3], alpha=0.6, edgecolor=PALETTE[3], label="GS region"))
    ax1.annotate(f"turret, diameter {2 * world.radius:.1f} cm", xy=(-world.radius * 0.7, -world.radius * 0.7),
                 xytext=(-15.5, -14.5), fontsize=SMALL_PT, arrowprops=dict(arrowstyle="-", color="0.4"))
    ax1.annotate(f"claws (reach {world.claw_length:.0f} cm when closed)", xy=(world.radius + 0.8, 1.4),
                 xytext=(1.0, 13.5), fontsize=SMALL_PT, arrowprops=dict(arrowstyle="-", color="0.4"))
    ax1.annotate(f"GS: object within {world.gs_range:.0f} cm, $\\pm${np.degrees(half):.0f}$^\\circ$",
                 xy=(gs_far - 0.5, -0.5), xytext=(3.0, -14.5), fontsize=SMALL_PT, arrowprops=dict(arrowstyle="-", color="0.4"))
    ax1.set_xlim(-SECTOR_RADIUS - 1, SECTOR_RADIUS + 1)
    ax1.set_ylim(-SECTOR_RADIUS - 1, SECTOR_RADIUS + 1)
    ax1.set_title(f"(a) one s-bot; camera sectors drawn to {SECTOR_RADIUS:.0f} cm\n(camera range {world.camera_range:.0f} cm)",
                  fontsize=SMALL_PT)

    # (b) starting configuration; each orientation is measured counter-clockwise from the line to the partner.
    a, b = np.radians(alpha_deg), np.radians(beta_deg)
    left, right = np.array([-distance / 2, 0.0]), np.array([distance / 2, 0.0])
    ax2.plot([left[0], right[0]], [0, 0], color="0.6", ls=":", lw=1)
    _robot(ax2, world, left, a, aperture=1.0, colour=PALETTE[0], label="s-bot L")
    _robot(ax2, world, right, np.pi + b, aperture=1.0, colour=PALETTE[1], label="s-bot R")
    for centre, start, angle, name in ((left, 0.0, a, "\\alpha"), (right, 180.0, b, "\\beta")):
        arc_r = world.radius * 1.6
        theta = np.linspace(np.radians(start), np.radians(start) + angle, 40)
        ax2.plot(centre[0] + arc_r * np.cos(theta), centre[1] + arc_r * np.sin(theta), color="0.2", lw=1)
        mid = np.radians(start) + angle / 2
        ax2.text(centre[0] + (arc_r + 1.6) * np.cos(mid), centre[1] + (arc_r + 1.6) * np.sin(mid),
                 f"${name} = {np.degrees(angle):.0f}^\\circ$", ha="center", va="center", fontsize=SMALL_PT)
    y_d = -world.radius - 5.0
    for x in (left[0], right[0]):
        ax2.plot([x, x], [y_d - 0.8, y_d + 0.8], color="0.4", lw=0.8)
    ax2.annotate("", xy=(right[0], y_d), xytext=(left[0], y_d), arrowprops=dict(arrowstyle="<->", color="0.4", lw=0.8))
    ax2.text(0, y_d - 2.2, f"d = {distance:.1f} cm, centre to centre\n(drawn from 25-30 cm)", ha="center", va="top",
             fontsize=SMALL_PT, color="0.3")
    ax2.set_xlim(-distance / 2 - 15, distance / 2 + 15)
    ax2.set_ylim(-19, 13)
    ax2.set_title("(b) starting orientations (Fig. 2b),\nmeasured from the line towards the partner", fontsize=SMALL_PT)

    for ax in (ax1, ax2):
        ax.set_aspect("equal")
        ax.set_xlabel("x (cm)")
        ax.set_ylabel("y (cm)")
    cap = scale_caption(config or {})
    if cap:
        fig.text(0.01, -0.01, cap, fontsize=SMALL_PT, color="0.35")
    fig.tight_layout()
    return fig
