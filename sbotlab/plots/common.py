"""Common plotting helpers: style, colour-blind-safe palette, atomic PNG + PDF and GIF output."""
from __future__ import annotations

import io as _io
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from sbotlab.data import io  # noqa: E402

# seaborn 0.13's "colorblind" palette and what its set_theme(context="notebook", style="whitegrid",
# palette=PALETTE) sets, written out: importing seaborn (it imports scipy.stats) cost each figure
# job about a second of its four.  tests/test_figures.py checks both against seaborn itself.
PALETTE = [
    (0.00392156862745098, 0.45098039215686275, 0.6980392156862745),
    (0.8705882352941177, 0.5607843137254902, 0.0196078431372549),
    (0.00784313725490196, 0.6196078431372549, 0.45098039215686275),
    (0.8352941176470589, 0.3686274509803922, 0.0),
    (0.8, 0.47058823529411764, 0.7372549019607844),
    (0.792156862745098, 0.5686274509803921, 0.3803921568627451),
    (0.984313725490196, 0.6862745098039216, 0.8941176470588236),
    (0.5803921568627451, 0.5803921568627451, 0.5803921568627451),
    (0.9254901960784314, 0.8823529411764706, 0.2),
    (0.33725490196078434, 0.7058823529411765, 0.9137254901960784),
]
# seaborn also sets image.cmap to its own "rocket", which needs seaborn's colour maps; every figure
# names its colour map, so matplotlib's default stays.
THEME = {
    "axes.axisbelow": True, "axes.edgecolor": ".8", "axes.grid": True, "axes.labelcolor": ".15",
    "axes.labelsize": 12.0, "axes.linewidth": 1.25, "axes.prop_cycle": matplotlib.cycler(color=PALETTE),
    "axes.titlesize": 12.0, "font.sans-serif": ["Arial", "DejaVu Sans", "Liberation Sans", "Bitstream Vera Sans",
                                                "sans-serif"],
    "font.size": 12.0, "grid.color": ".8", "grid.linewidth": 1.0, "legend.fontsize": 11.0,
    "legend.title_fontsize": 12.0, "lines.solid_capstyle": "round", "patch.edgecolor": "w",
    "patch.force_edgecolor": True, "text.color": ".15", "xtick.bottom": False, "xtick.color": ".15",
    "xtick.labelsize": 11.0, "xtick.major.size": 6.0, "xtick.major.width": 1.25, "xtick.minor.size": 4.0,
    "xtick.minor.width": 1.0, "ytick.color": ".15", "ytick.labelsize": 11.0, "ytick.left": False,
    "ytick.major.size": 6.0, "ytick.major.width": 1.25, "ytick.minor.size": 4.0, "ytick.minor.width": 1.0,
}
matplotlib.rcParams.update(THEME)

PAPER_STYLE = {"color": "0.2", "linestyle": "--", "linewidth": 1.2}

# The smallest font any figure uses, and the widest a figure is drawn.  Figures are
# shown at the width of the book's text column (676 CSS px in a 1280 px wide window), so a
# figure PAGE_WIDTH_IN wide with text of SMALL_PT shows that text at about 9 pt.
SMALL_PT = 10
PAGE_WIDTH_IN = 7.5


# The PNG text chunk that records a figure's smallest font, so the book's browser test
# can check how large the text is where the figure is shown.
MIN_FONT_KEY = "sbotlab-min-font-pt"


def min_font_pt(fig) -> float:
    """The smallest font size (points) of any visible, non-empty text of ``fig``."""
    from matplotlib.text import Text

    fig.canvas.draw()
    sizes = [t.get_fontsize() for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()
             and (t.axes is None or t.axes.get_visible())]
    return float(min(sizes)) if sizes else float("nan")


def png_metadata(fig) -> dict:
    """PNG metadata of ``fig``: its smallest font size, under :data:`MIN_FONT_KEY`."""
    return {MIN_FONT_KEY: f"{min_font_pt(fig):g}"}


def fit_to_page(fig, width_in: float = PAGE_WIDTH_IN, tries: int = 4) -> None:
    """Shrink ``fig`` until everything it draws (labels and notes outside the axes too) is ``width_in`` wide.

    Text keeps its size in points, so it stays readable where the figure is
    shown at the width of a page; only the axes get smaller.
    """
    import warnings

    for _ in range(tries):
        fig.canvas.draw()
        width = fig.get_tightbbox(fig.canvas.get_renderer()).width
        if width <= width_in * 1.01:
            return
        w, h = fig.get_size_inches()
        scale = max(0.5, (w - (width - width_in)) / w)
        fig.set_size_inches(w * scale, h * scale)
        if fig.get_layout_engine() is None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                fig.tight_layout()


def save_figure(fig, path_png, formats=("png", "pdf"), dpi=150):
    """Save ``fig`` next to ``path_png`` in each format, atomically.  Returns the written paths."""
    fit_to_page(fig)
    base = Path(path_png).with_suffix("")
    written = []
    for fmt in formats:
        buf = _io.BytesIO()
        meta = {"CreationDate": None} if fmt == "pdf" else png_metadata(fig) if fmt == "png" else None
        fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight", metadata=meta)
        written.append(io.write_bytes_atomic(buf.getvalue(), base.with_suffix("." + fmt)))
    plt.close(fig)
    return written


@dataclass
class Animation:
    """What an ``animate_*(dataset, config)`` function returns: a figure, the frames and how to draw one."""

    figure: object  # matplotlib Figure
    draw: Callable  # draw(frame): redraws the figure for one entry of ``frames``
    frames: Sequence
    fps: int = 8


def save_animation(anim: Animation, path, dpi=72) -> Path:
    """Write ``anim`` to ``path`` as a looping GIF, atomically; closes its figure.  Returns the path.

    Each run of equal frames is drawn once and its image repeated (matplotlib's
    FuncAnimation with PillowWriter draws every frame twice, repeats included);
    the file is saved as PillowWriter saves it: one duration per frame, looping.
    """
    from PIL import Image

    path = Path(path)
    fig = anim.figure
    try:
        fig.set_dpi(dpi)
        images, last = [], object()
        for frame in anim.frames:
            if frame != last:
                anim.draw(frame)
                fig.canvas.draw()
                size = fig.canvas.get_width_height(physical=True)
                image = Image.frombuffer("RGBA", size, bytes(fig.canvas.buffer_rgba()), "raw", "RGBA", 0, 1)
                last = frame
            images.append(image)
        buf = _io.BytesIO()
        images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / anim.fps),
                       loop=0)
        io.write_bytes_atomic(buf.getvalue(), path)
    finally:
        plt.close(fig)
    return path


# Whether figures draw their scale line themselves.  The workflow's figure files
# do (figures/<scale>/ must say what they show); the book turns it off, because
# there each figure's caption names the scale.
_SCALE_IN_FIGURES = [True]


def scale_in_figures(on: bool) -> None:
    """Turn the scale line drawn inside figures on or off (see :func:`scale_caption`)."""
    _SCALE_IN_FIGURES[0] = bool(on)


def scale_words(config: dict) -> str:
    """The words naming the scale of a build's resolved config."""
    ev = config.get("evolution", {})
    pe = config.get("posteval", {})
    return (
        f"scale '{config.get('scale', '?')}': {ev.get('runs', '?')} runs × {ev.get('generations', '?')} generations, "
        f"{pe.get('trials_per_duplet', '?')} post-evaluation trials per duplet"
    )


def arena_axes(ax, limits) -> None:
    """Axes of a top view of the arena: ``limits`` ((x0, x1), (y0, y1)) in cm, equal scales, small labels."""
    (x0, x1), (y0, y1) = limits
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=SMALL_PT)
    ax.set_xlabel("x (cm)", fontsize=SMALL_PT)
    ax.set_ylabel("y (cm)", fontsize=SMALL_PT, labelpad=0)


GIF_FRAMES = 80  # about this many frames in a long trial's animation


def gif_stride(end_step: int) -> int:
    """Steps between an animation's frames: every fourth step, or sparser to keep to about GIF_FRAMES frames."""
    return max(4, -(-int(end_step) // GIF_FRAMES))


def scale_caption(config: dict) -> str:
    """One line naming the scale a figure was made at ("" when figures do not draw it)."""
    if not config or not _SCALE_IN_FIGURES[0]:
        return ""
    return scale_words(config)
