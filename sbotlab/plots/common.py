"""Common plotting helpers: style, colour-blind-safe palette, atomic PNG + PDF output."""
from __future__ import annotations

import io as _io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import seaborn as sns  # noqa: E402

from .. import io  # noqa: E402

PALETTE = sns.color_palette("colorblind")
sns.set_theme(context="notebook", style="whitegrid", palette=PALETTE)

PAPER_STYLE = {"color": "0.2", "linestyle": "--", "linewidth": 1.2}


def save_figure(fig, path_png, formats=("png", "pdf"), dpi=150):
    """Save ``fig`` next to ``path_png`` in each format, atomically.  Returns the written paths."""
    base = Path(path_png).with_suffix("")
    written = []
    for fmt in formats:
        buf = _io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight", metadata=None if fmt != "pdf" else {"CreationDate": None})
        written.append(io.write_bytes_atomic(buf.getvalue(), base.with_suffix("." + fmt)))
    plt.close(fig)
    return written


def scale_caption(config: dict) -> str:
    """One line naming the scale a figure was made at."""
    if not config:
        return ""
    ev = config.get("evolution", {})
    pe = config.get("posteval", {})
    return (
        f"scale '{config.get('scale', '?')}': {ev.get('runs', '?')} runs x {ev.get('generations', '?')} generations, "
        f"{pe.get('trials_per_duplet', '?')} post-evaluation trials per duplet"
    )
