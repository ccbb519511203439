"""Helpers the book's chapters share: where the build's data lives, tables, figures and notes.

Every chapter opens with ``ctx = chapter.context()`` and displays what it
computes through ``chapter.table``, ``chapter.show_figure``, ``chapter.note``
and their kin.  The kernel learns its scale and project root from
``SBOTLAB_SCALE`` and ``SBOTLAB_ROOT``, which ``sbotlab.book.run.execute`` sets.
"""
from __future__ import annotations

import html
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from sbotlab.data.io import read_yaml

SCALE_ENV = "SBOTLAB_SCALE"
ROOT_ENV = "SBOTLAB_ROOT"


def find_root(start=None) -> Path:
    """The project root: $SBOTLAB_ROOT, else the first folder upwards holding a Snakefile."""
    if os.environ.get(ROOT_ENV):
        return Path(os.environ[ROOT_ENV])
    here = Path(start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / "Snakefile").exists():
            return folder
    return here


def current_scale(root=None) -> str:
    """$SBOTLAB_SCALE (set by the workflow), else the ``scale`` of config/config.yaml."""
    if os.environ.get(SCALE_ENV):
        return os.environ[SCALE_ENV]
    cfg = Path(root or find_root()) / "config" / "config.yaml"
    if cfg.exists():
        return (read_yaml(cfg.read_text()) or {}).get("scale", "quick")
    return "quick"


@dataclass
class Context:
    """Where this build's datasets, figures and benchmarks live."""

    root: Path
    scale: str
    config: dict = field(default_factory=dict)

    @property
    def data(self) -> Path:
        return self.root / "data" / self.scale

    @property
    def figures(self) -> Path:
        return self.root / "figures" / self.scale

    @property
    def benchmarks(self) -> Path:
        return self.root / "benchmarks" / self.scale

    def open(self, name, required=()):
        """Open ``data/<scale>/<name>`` and check it against its contract (:func:`sbotlab.data.contracts.load`)."""
        from sbotlab.data import contracts

        return contracts.load(self.data / name, required=required)

    def caption(self, ds=None) -> str:
        """The scale line for a figure caption, from the dataset's own config when given."""
        from sbotlab.data.io import dataset_config

        cfg = (dataset_config(ds) if ds is not None else {}) or self.config
        from sbotlab.plots.common import scale_words

        return scale_words({"scale": self.scale, **cfg}) if cfg else f"scale '{self.scale}'"


def context(root=None, scale=None) -> Context:
    """The context of the build a notebook runs in (its scale's resolved config from data/<scale>/config.json).

    In the book each figure's caption names the scale, so figures drawn from
    here on leave out the scale line they draw in ``figures/<scale>/``.
    """
    from sbotlab.plots.common import scale_in_figures

    scale_in_figures(False)
    root = Path(root) if root else find_root()
    scale = scale or current_scale(root)
    cfg_path = root / "data" / scale / "config.json"
    cfg = json.loads(cfg_path.read_text()) if cfg_path.exists() else {}
    return Context(root=root, scale=scale, config=cfg)


def format_number(value, digits: int = 3) -> str:
    """A number as a reader wants it: thousands separators, no exponents for ordinary sizes."""
    import numpy as np

    if value is None:
        return "–"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return f"{int(value):,}"
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if v != v:
            return "n/a"
        if v == 0:
            return "0"
        if abs(v) >= 10 ** (digits - 1):
            return f"{v:,.0f}"
        if abs(v) >= 1e-3:
            return f"{v:.{digits}g}"
        return f"{v:.1e}"
    return str(value)


def format_hours(hours) -> str:
    """A duration given in hours, in the unit that keeps it readable (never "0.0")."""
    if hours is None or hours != hours:
        return "–"
    seconds = float(hours) * 3600
    if seconds < 60:
        return f"{seconds:.2g} s"
    if seconds < 3600:
        return f"{seconds / 60:.2g} min"
    return f"{format_number(float(hours))} h"


def _is_number(value) -> bool:
    import numpy as np

    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


class Table:
    """A table computed by a cell, rendered with the theme's table styling (class ``table``).

    Columns whose values are all numbers are formatted by :func:`format_number`
    (or by ``formats[column]``, a format string or a function) and right-aligned
    together with their header.
    """

    def __init__(self, df, formats=None, index: bool = False):
        self.df = df.reset_index() if index else df
        self.formats = dict(formats or {})

    def _cells(self):
        cols = list(self.df.columns)
        numeric = {c: len(self.df) > 0 and all(_is_number(v) or v is None for v in self.df[c].tolist())
                   for c in cols}
        rows = []
        for rec in self.df.itertuples(index=False):
            row = []
            for c, v in zip(cols, rec):
                f = self.formats.get(c)
                if f is None:
                    text = format_number(v)
                elif callable(f):
                    text = f(v)
                else:
                    text = "n/a" if _is_number(v) and v != v else format(v, f)
                row.append(text)
            rows.append(row)
        return cols, numeric, rows

    def _repr_html_(self) -> str:
        cols, numeric, rows = self._cells()
        cls = lambda c: ' class="text-right"' if numeric[c] else ""
        head = "".join(f"<th{cls(c)}>{html.escape(str(c))}</th>" for c in cols)
        body = "".join(
            "<tr>" + "".join(f"<td{cls(c)}>{html.escape(t)}</td>" for c, t in zip(cols, row)) + "</tr>"
            for row in rows
        )
        return f'<table class="table sbotlab-table"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'

    def to_markdown(self) -> str:
        cols, numeric, rows = self._cells()
        esc = lambda s: str(s).replace("|", "\\|").replace("\n", " ")
        lines = ["| " + " | ".join(esc(c) for c in cols) + " |",
                 "|" + "|".join("---:" if numeric[c] else "---" for c in cols) + "|"]
        lines += ["| " + " | ".join(esc(t) for t in row) + " |" for row in rows]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.to_markdown()


def table(df, formats=None, index: bool = False) -> Table:
    """Display ``df`` (a pandas DataFrame) as a styled table; see :class:`Table`."""
    return Table(df, formats=formats, index=index)


class ScorecardTable:
    """The scorecard's rows (:class:`sbotlab.book.compare.Row`) as one HTML table with links to the chapters.

    With ``reference`` (a record of :mod:`sbotlab.book.reference`), a column beside this build's shows the
    reference build's value and verdict for the same claim, and says so visibly when the record is stale.
    """

    HEADER = ("claim (the chapter that shows it)", "paper", "this build, 95 % interval", "measured at", "verdict",
              "across runs: best controllers reproducing it")

    def __init__(self, rows, reference=None, stale: bool | None = None):
        self.rows = list(rows)
        self.reference = reference
        if reference is not None and stale is None:
            from sbotlab.book.reference import is_stale

            stale = is_stale(reference)
        self.stale = bool(stale)

    def _reference_header(self) -> str:
        from sbotlab.book.reference import label

        return f"{label(self.reference)['column']}" + (f" – {STALE_NOTE}" if self.stale else "")

    def _reference_cell(self, claim: str) -> tuple[str, str]:
        """(html, markdown) of the reference build's value and verdict for ``claim``; a dash where it has none."""
        ref = next((r for r in self.reference["scorecard"] if r["claim"] == claim), None)
        if ref is None:
            return "–", "–"
        kind = ref["verdict"].split(" at ")[0].replace(" ", "-")
        cell = (f'{html.escape(ref["build"])}<br><small>{html.escape(ref["scale"])}</small><br>'
                f'<span class="sbotlab-verdict {kind}">{html.escape(ref["verdict"])}</span>')
        return cell, f'{ref["build"]} ({ref["scale"]}): {ref["verdict"]}'

    def _repr_html_(self) -> str:
        from sbotlab.book.compare import NOT_REPRODUCED

        esc = html.escape
        across = any(r.across_runs for r in self.rows)  # the last column only where some row reads the runs
        head = "".join(f"<th>{esc(h)}</th>" for h in self.HEADER[:None if across else -1])
        if self.reference is not None:
            from sbotlab.book.reference import label

            stale = f'<br><span class="sbotlab-stale">{esc(STALE_NOTE)}</span>' if self.stale else ""
            head += f"<th>{esc(label(self.reference)['column'])}{stale}</th>"
        body = []
        for r in self.rows:
            kind = r.verdict.status.split(" at ")[0].replace(" ", "-")
            verdict = f'<span class="sbotlab-verdict {kind}">{esc(r.verdict.status)}</span>'
            if r.verdict.reason:
                verdict += f"<br><small>{esc(r.verdict.reason)}</small>"
            if r.verdict.status == NOT_REPRODUCED and r.measured:
                verdict += (f'<br><small>what produces this value is measured: <a href="{esc(r.measured)}">what '
                            "sets the role</a>; why evolution gives it is unknown")
                if r.why:
                    verdict += f' (<a href="{esc(r.why)}">where this build differs</a>)'
                verdict += "</small>"
            elif r.verdict.status == NOT_REPRODUCED:
                verdict += "<br><small>reason: unknown"
                if r.why:
                    verdict += f' (untested hypotheses: <a href="{esc(r.why)}">where this build differs</a>)'
                verdict += "</small>"
            claim = (f'{esc(r.claim)}<br><small><a href="{esc(r.chapter)}.html">'
                     f'{esc(CHAPTER_TITLES.get(r.chapter, r.chapter))}</a></small>')
            cells = (claim, esc(r.paper), esc(r.build), esc(r.scale), verdict) + ((esc(r.across_runs),) if across else ())
            if self.reference is not None:
                cells += (self._reference_cell(r.claim)[0],)
            body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
        return (f'<table class="table sbotlab-table sbotlab-scorecard"><thead><tr>{head}</tr></thead>'
                f'<tbody>{"".join(body)}</tbody></table>')

    def to_markdown(self) -> str:
        header = list(self.HEADER) + ([self._reference_header()] if self.reference is not None else [])
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for r in self.rows:
            cells = [f"{r.claim} ({r.chapter})", r.paper, r.build, r.scale, r.verdict, r.across_runs]
            if self.reference is not None:
                cells.append(self._reference_cell(r.claim)[1])
            lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.to_markdown()


# Page titles of the chapters the scorecard links to.
CHAPTER_TITLES = {
    "evolution": "Evolution",
    "selection": "Selection",
    "posteval": "Post-evaluation",
    "roles": "What sets the role",
    "noise": "Noise and symmetry",
    "dynamics": "Neural dynamics",
    "robot_tests": "Robot-test protocol (Table 1)",
}

STALE_NOTE = "stale: the code that decides results has changed since this reference build"


def reference_record(root=None):
    """The committed reference record under the project root (``reference/paper/reference.json``), or None."""
    from sbotlab.book.reference import find

    return find(root or find_root())


def reference_note(record) -> None:
    """What the reference column shows: which build, its controller, whether it is stale, and the engine check."""
    if record is None:
        note("No reference build is committed yet. `sbotlab reference write data/paper` writes one from a "
             f"finished paper-scale build to `reference/paper/reference.json`; every book then shows its values "
             "beside its own.")
        return
    from sbotlab.book.reference import changed_parts, engine_reproduces, is_stale, label

    lab, p, c = label(record), record["provenance"], record["controller"]
    runs = record["runs"]
    reached = sum(r["reached_F100"] for r in runs)
    cpu_h = sum(s["cpu_s"] for s in record["stages"].values()) / 3600
    written = p["built"].replace("T", " ").replace("+00:00", " UTC")
    text = (f"**Reference build** (the last column of every scorecard table): the {lab['scale']} scale, commit "
            f"`{lab['commit']}`, its datasets written {written} on {p['machine']}, {cpu_h:.1f} CPU-hours in all; "
            f"{reached} of {len(runs)} runs reached F = 100. Its controller, the reference controller, is run {c['run']}, generation {c['generation']:,} "
            f"(mean fitness {c['mean_fitness']:.1f} in selection).")
    if is_stale(record):
        text += (f" <span class=\"sbotlab-stale\">{STALE_NOTE}</span>: {' and '.join(changed_parts(record))} "
                 "changed. "
                 + ("The current engine still gives the reference controller's "
                    f"{c['engine_check']['n_trials']} engine-check trials bit for bit, so its simulations are "
                    "unchanged; the analyses may not be." if engine_reproduces(record) else
                    "The current engine no longer gives the reference controller's engine-check trials bit for "
                    "bit: every reference value may differ from what this code would produce."))
    else:
        text += " The code that decides results is the one that made it."
    note(text)


def scorecard_table(rows, reference="committed") -> None:
    """Display the scorecard (rows from :func:`sbotlab.book.compare.scorecard`).

    ``reference``: a reference record to show beside this build, ``"committed"`` (the default) for the
    project's committed record where there is one, or None for no reference column.
    """
    from IPython.display import display

    if isinstance(reference, str) and reference == "committed":
        reference = reference_record()
    display(ScorecardTable(rows, reference=reference))


def show_figure(fig, caption: str, scale_line: str = "") -> None:
    """Display ``fig`` as a PNG with a caption that names the scale; closes the figure."""
    import io as _io

    import matplotlib.pyplot as plt
    from IPython.display import Image, Markdown, display

    from sbotlab.plots.common import fit_to_page, png_metadata

    fit_to_page(fig)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight", metadata=png_metadata(fig))
    plt.close(fig)
    display(Image(data=buf.getvalue(), format="png"))
    text = f"**Figure.** {caption.strip()}"
    if scale_line:
        text += f" *({scale_line})*"
    display(Markdown(text))


def show_gif(path, caption: str, scale_line: str = "") -> None:
    """Display an animated GIF file with a caption."""
    from IPython.display import Image, Markdown, display

    display(Image(data=Path(path).read_bytes(), format="gif"))
    text = f"**Animation.** {caption.strip()}"
    if scale_line:
        text += f" *({scale_line})*"
    display(Markdown(text))


def note(text: str) -> None:
    """Display a markdown paragraph computed by a cell."""
    from IPython.display import Markdown, display

    display(Markdown(text))


def scale_header(ctx: Context, ds=None) -> None:
    """The line every chapter opens with: which scale this build ran at."""
    note(f"**This build:** {ctx.caption(ds) or 'scale ' + repr(ctx.scale)}.")


def controller(ctx: Context) -> dict:
    """The chosen controller of this build (from ``selection.nc``): run, generation, fallback, mean fitness."""
    sel = ctx.open("selection.nc", required=("chosen_run", "chosen_generation", "fallback_used"))
    return {
        "run": int(sel.chosen_run),
        "generation": int(sel.chosen_generation),
        "fallback": bool(sel.fallback_used),
        "mean_fitness": float(sel.chosen_mean_fitness) if "chosen_mean_fitness" in sel else float("nan"),
    }


def controller_note(ctx: Context) -> dict:
    """Display which controller a chapter studies; returns :func:`controller`'s dict."""
    c = controller(ctx)
    if ctx.config.get("chosen") == "reference":
        sel = ctx.open("selection.nc")
        note(f"**Controller:** {sel.attrs['selection_rule']}: run {c['run']}, generation {c['generation']:,}. "
             "This build ran no evolution or selection of its own (`chosen: reference`); it analyses that "
             "controller with this scale's settings.")
        return c
    text = f"**Controller:** run {c['run']}, generation {c['generation']:,}"
    if c["fallback"]:
        text += (" — chosen by the fallback rule, because no run of this build reached F = 100 (the paper's "
                 "controller came from a run that did)")
    note(text + ".")
    return c
