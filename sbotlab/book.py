"""The Jupyter Book: executing its notebooks, building its HTML, and helpers the notebooks share.

Chapters are MyST-markdown notebooks in ``book/`` (jupytext front matter).
A notebook's front matter may list the datasets it reads, relative to
``data/<scale>/``::

    sbotlab:
      datasets: [evolution.nc, posteval.nc]

The workflow turns that list into the inputs of the notebook's job, so a
changed dataset re-executes exactly the chapters that read it.

Command line (used by ``workflow/rules/book.smk``)::

    python -m sbotlab.book execute book/evolution.md book/_executed/quick/evolution.ipynb --scale quick
    python -m sbotlab.book build --scale quick --out book/_build/quick/html
    python -m sbotlab.book digest data/quick/*.nc     # content digests, to compare two runs

``execute`` fails (exit 1) if any cell raises; ``build`` runs ``jupyter-book
build`` with execution off and warnings as errors, then refuses HTML that
holds an error output or a traceback.
"""
from __future__ import annotations

import html
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import yaml

BOOK_DIR = "book"
SCALE_ENV = "SBOTLAB_SCALE"
ROOT_ENV = "SBOTLAB_ROOT"
CELL_TIMEOUT_S = 1800
# Text that must never appear in a built page.
ERROR_MARKERS = (
    "Traceback (most recent call last)",
    'class="output traceback',
    'class="output error',
    "cell_output error",
    "CellExecutionError",
)


# --------------------------------------------------------------------------- sources


def front_matter(path) -> dict:
    """The YAML front matter of a markdown file ({} when it has none)."""
    text = Path(path).read_text(encoding="utf-8")
    if not text.startswith("---"):
        return {}
    end = re.search(r"^---\s*$", text[3:], flags=re.MULTILINE)
    if end is None:
        return {}
    meta = yaml.safe_load(text[3 : 3 + end.start()]) or {}
    return meta if isinstance(meta, dict) else {}


def is_notebook(path) -> bool:
    """True for a MyST-markdown notebook (jupytext front matter with a kernelspec)."""
    meta = front_matter(path)
    fmt = (meta.get("jupytext") or {}).get("text_representation", {}).get("format_name")
    return fmt == "myst" and bool(meta.get("kernelspec"))


def _declared(path, key: str) -> list[str]:
    meta = front_matter(path).get("sbotlab") or {}
    names = meta.get(key) or []
    if isinstance(names, str):
        names = [names]
    bad = [n for n in names if not isinstance(n, str) or n.startswith("/") or ".." in Path(n).parts]
    if bad:
        raise ValueError(f"{path}: sbotlab.{key} must be relative paths without '..', got {bad}")
    return list(names)


def notebook_datasets(path) -> list[str]:
    """The datasets (relative to ``data/<scale>/``) a notebook declares in its front matter."""
    return _declared(path, "datasets")


def notebook_figures(path) -> list[str]:
    """The figure files (relative to ``figures/<scale>/``) a notebook declares in its front matter."""
    return _declared(path, "figures")


def notebook_inputs(source, data_dir, figures_dir) -> list[str]:
    """The files a notebook's job needs: its declared datasets and figures, as workflow paths."""
    return [f"{data_dir}/{name}" for name in notebook_datasets(source)] + [
        f"{figures_dir}/{name}" for name in notebook_figures(source)
    ]


def toc_files(toc_path) -> list[str]:
    """Every file named in a Jupyter Book ``_toc.yml``, in reading order, without extensions."""
    toc = yaml.safe_load(Path(toc_path).read_text(encoding="utf-8")) or {}
    out: list[str] = []

    def strip(name):
        name = str(name)
        return name[: -len(Path(name).suffix)] if Path(name).suffix in (".md", ".ipynb") else name

    def walk(node):
        if isinstance(node, dict):
            for key in ("root", "file"):
                if key in node:
                    out.append(strip(node[key]))
            for key in ("parts", "chapters", "sections"):
                for child in node.get(key) or ():
                    walk(child)
        elif isinstance(node, list):
            for child in node:
                walk(child)

    walk(toc)
    seen, unique = set(), []
    for name in out:
        if name not in seen:
            seen.add(name)
            unique.append(name)
    return unique


def chapters(book_dir=BOOK_DIR) -> dict[str, bool]:
    """{name: is_notebook} for every page of the table of contents."""
    book_dir = Path(book_dir)
    pages = {}
    for name in toc_files(book_dir / "_toc.yml"):
        src = book_dir / f"{name}.md"
        if not src.exists():
            raise FileNotFoundError(f"{book_dir / '_toc.yml'} lists {name!r} but {src} does not exist")
        pages[name] = is_notebook(src)
    return pages


# --------------------------------------------------------------------------- execution


def execute(source, output, scale: str, root=".", timeout: int = CELL_TIMEOUT_S, log=sys.stderr) -> Path:
    """Execute MyST notebook ``source`` with the working directory at ``root``; write ``output`` (.ipynb).

    The kernel sees ``SBOTLAB_SCALE`` and ``SBOTLAB_ROOT``.  A raising cell
    raises here (nothing is written).  Text the cells print to stderr
    (warnings) goes to ``log`` instead of into the book.
    """
    import jupytext
    import nbformat
    from nbclient import NotebookClient

    from . import io

    source, output, root = Path(source), Path(output), Path(root).resolve()
    if not is_notebook(source):
        raise ValueError(f"{source} is not a MyST notebook (jupytext front matter with a kernelspec)")
    nb = jupytext.read(source)
    env = dict(os.environ)
    env[SCALE_ENV] = scale
    env[ROOT_ENV] = str(root)
    env["PYTHONPATH"] = os.pathsep.join([str(root)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    env.setdefault("MPLBACKEND", "Agg")
    client = NotebookClient(
        nb, timeout=timeout, kernel_name="python3", allow_errors=False,
        resources={"metadata": {"path": str(root)}},
    )
    client.execute(env=env)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        kept = []
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error":
                raise RuntimeError(f"{source}: cell {i} produced an error output: {out.get('ename')}")
            if out.get("output_type") == "stream" and out.get("name") == "stderr":
                text = out.get("text", "")
                if "Traceback (most recent call last)" in text:
                    raise RuntimeError(f"{source}: cell {i} printed a traceback:\n{text}")
                print(f"[{source.name} cell {i} stderr] {text}", file=log, end="" if text.endswith("\n") else "\n")
                continue
            kept.append(out)
        cell["outputs"] = kept
    nb.metadata.pop("jupytext", None)
    io.write_bytes_atomic(nbformat.writes(nb).encode("utf-8"), output)
    return output


# --------------------------------------------------------------------------- build


def _jupyter_book_cmd() -> list[str]:
    exe = Path(sys.executable).parent / "jupyter-book"
    return [str(exe)] if exe.exists() else ["jupyter-book"]


def stage(book_dir, executed_dir, stage_dir, scale: str) -> Path:
    """Assemble the sources of one scale's book: executed notebooks, plain pages, config, toc, assets."""
    book_dir, executed_dir, stage_dir = Path(book_dir), Path(executed_dir), Path(stage_dir)
    if stage_dir.exists():
        shutil.rmtree(stage_dir)
    stage_dir.mkdir(parents=True)
    cfg = yaml.safe_load((book_dir / "_config.yml").read_text(encoding="utf-8")) or {}
    cfg["title"] = f"{cfg.get('title', 'sbotlab')} (scale: {scale})"
    cfg.setdefault("execute", {})["execute_notebooks"] = "off"
    (stage_dir / "_config.yml").write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
    shutil.copy2(book_dir / "_toc.yml", stage_dir / "_toc.yml")
    for name, notebook in chapters(book_dir).items():
        target = stage_dir / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if notebook:
            executed = executed_dir / f"{name}.ipynb"
            if not executed.exists():
                raise FileNotFoundError(f"executed notebook missing: {executed} (run the workflow first)")
            shutil.copy2(executed, target.with_suffix(".ipynb"))
        else:
            shutil.copy2(book_dir / f"{name}.md", target.with_suffix(".md"))
    for extra in ("_static", "images"):
        if (book_dir / extra).is_dir():
            shutil.copytree(book_dir / extra, stage_dir / extra)
    return stage_dir


def find_errors(html_dir) -> list[str]:
    """'page: marker' for every built page that holds an error output or a traceback."""
    problems = []
    for page in sorted(Path(html_dir).rglob("*.html")):
        text = page.read_text(encoding="utf-8", errors="replace")
        for marker in ERROR_MARKERS:
            if marker in text:
                problems.append(f"{page}: {marker}")
    return problems


def build(scale: str, out, book_dir=BOOK_DIR, executed_dir=None) -> Path:
    """Build the HTML of one scale's book into ``out`` (a folder), replacing it only when complete."""
    book_dir = Path(book_dir)
    out = Path(out)
    executed_dir = Path(executed_dir) if executed_dir else book_dir / "_executed" / scale
    out.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".book.", dir=out.parent))
    try:
        src = stage(book_dir, executed_dir, work / "src", scale)
        cmd = _jupyter_book_cmd() + ["build", str(src), "--path-output", str(work), "--builder", "html",
                                     "--warningiserror", "--keep-going", "--all"]
        print("+", " ".join(cmd), flush=True)
        proc = subprocess.run(cmd, text=True, stdout=sys.stdout, stderr=sys.stderr)
        if proc.returncode != 0:
            raise RuntimeError(f"jupyter-book build failed with exit code {proc.returncode} (warnings are errors)")
        built = work / "_build" / "html"
        problems = find_errors(built)
        if problems:
            raise RuntimeError("the built book shows errors:\n" + "\n".join(problems))
        if out.exists():
            shutil.rmtree(out)
        os.replace(built, out)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return out


# --------------------------------------------------------------------------- reproducibility

def __getattr__(name):
    # The digest helpers live in sbotlab.io, beside the provenance they leave out;
    # ``book.dataset_digest`` and ``book.digests`` stay reachable for the book's pages.
    if name in ("dataset_digest", "digests", "VOLATILE_ATTRS"):
        from . import io

        return getattr(io, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def rerun_posteval_sample(posteval_path, selection_path, n_trials: int = 48) -> dict:
    """Re-run ``n_trials`` post-evaluation trials now and compare them bitwise with the dataset.

    Trials are keyed by (seed, duplet, repeat), so a sample evaluated in a
    batch of its own must reproduce the stored fitness, end step and gripper
    to the last bit, provided the engine's code is the one that made the
    dataset.  Returns counts, the largest fitness difference and the indices.
    """
    import numpy as np

    from . import contracts, evaluate, orientations

    pe = contracts.load_posteval(posteval_path)
    sel = contracts.load_selection(selection_path)
    a = pe.attrs
    trials = evaluate.make_trials(int(a["seed"]), orientations.duplets(int(a["theta_n"])), int(a["trials_per_duplet"]))
    idx = np.unique(np.linspace(0, len(trials) - 1, min(int(n_trials), len(trials))).astype(int))
    sub = trials.subset(idx)
    genotype = contracts.chosen_genotype(sel, f"dataset {selection_path}")
    res = evaluate.evaluate(genotype, sub, noise_scale=float(a.get("noise_scale", 1.0)),
                            world_overrides={"max_collisions": int(a["max_collisions"])}).isel(genotype=0)
    stored_f = pe.fitness.values[sub.duplet, sub.repeat]
    same = (
        (res.F.values == stored_f)
        & (res.end_step.values == pe.end_step.values[sub.duplet, sub.repeat])
        & (res.gripper.values == pe.gripper.values[sub.duplet, sub.repeat])
    )
    return {
        "n": int(len(idx)),
        "identical": int(same.sum()),
        "max_abs_fitness_difference": float(np.max(np.abs(res.F.values - stored_f))) if len(idx) else 0.0,
    }


def benchmark_table(bench_dir):
    """Every Snakemake benchmark TSV under ``bench_dir`` as one DataFrame (job = path without .tsv)."""
    import pandas as pd

    bench_dir = Path(bench_dir)
    frames = []
    for tsv in sorted(bench_dir.rglob("*.tsv")):
        try:
            df = pd.read_csv(tsv, sep="\t")
        except (OSError, ValueError, pd.errors.EmptyDataError):
            continue
        if df.empty:
            continue
        df.insert(0, "job", str(tsv.relative_to(bench_dir).with_suffix("")))
        df.insert(1, "stage", tsv.relative_to(bench_dir).parts[0].removesuffix(".tsv"))
        frames.append(df)
    if not frames:
        return pd.DataFrame(columns=["job", "stage", "s", "max_rss", "cpu_time"])
    return pd.concat(frames, ignore_index=True)


# --------------------------------------------------------------------------- helpers for notebooks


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
        return (yaml.safe_load(cfg.read_text()) or {}).get("scale", "quick")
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
        """Open ``data/<scale>/<name>`` and check it against its contract (:func:`sbotlab.contracts.load`)."""
        from . import contracts

        return contracts.load(self.data / name, required=required)

    def caption(self, ds=None) -> str:
        """The scale line for a figure caption, from the dataset's own config when given."""
        from .io import dataset_config

        cfg = (dataset_config(ds) if ds is not None else {}) or self.config
        from .plots.common import scale_words

        return scale_words({"scale": self.scale, **cfg}) if cfg else f"scale '{self.scale}'"


def context(root=None, scale=None) -> Context:
    """The context of the build a notebook runs in (its scale's resolved config from data/<scale>/config.json).

    In the book each figure's caption names the scale, so figures drawn from
    here on leave out the scale line they draw in ``figures/<scale>/``.
    """
    from .plots.common import scale_in_figures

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
    """The scorecard's rows (:class:`sbotlab.compare.Row`) as one HTML table with links to the chapters."""

    HEADER = ("claim (the chapter that shows it)", "paper", "this build, 95 % interval", "measured at", "verdict")

    def __init__(self, rows):
        self.rows = list(rows)

    def _repr_html_(self) -> str:
        from .compare import NOT_REPRODUCED

        esc = html.escape
        head = "".join(f"<th>{esc(h)}</th>" for h in self.HEADER)
        body = []
        for r in self.rows:
            kind = r.verdict.status.split(" at ")[0].replace(" ", "-")
            verdict = f'<span class="sbotlab-verdict {kind}">{esc(r.verdict.status)}</span>'
            if r.verdict.reason:
                verdict += f"<br><small>{esc(r.verdict.reason)}</small>"
            if r.verdict.status == NOT_REPRODUCED:
                verdict += "<br><small>reason: unknown"
                if r.why:
                    verdict += f' (untested hypotheses: <a href="{esc(r.why)}">where this build differs</a>)'
                verdict += "</small>"
            claim = (f'{esc(r.claim)}<br><small><a href="{esc(r.chapter)}.html">'
                     f'{esc(CHAPTER_TITLES.get(r.chapter, r.chapter))}</a></small>')
            cells = (claim, esc(r.paper), esc(r.build), esc(r.scale), verdict)
            body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
        return (f'<table class="table sbotlab-table sbotlab-scorecard"><thead><tr>{head}</tr></thead>'
                f'<tbody>{"".join(body)}</tbody></table>')

    def to_markdown(self) -> str:
        lines = ["| " + " | ".join(self.HEADER) + " |", "|" + "---|" * len(self.HEADER)]
        for r in self.rows:
            lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in
                                           (f"{r.claim} ({r.chapter})", r.paper, r.build, r.scale, r.verdict))
                         + " |")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.to_markdown()


# Page titles of the chapters the scorecard links to.
CHAPTER_TITLES = {
    "evolution": "Evolution",
    "selection": "Selection",
    "posteval": "Post-evaluation",
    "noise": "Noise and symmetry",
    "dynamics": "Neural dynamics",
    "robot_tests": "Robot-test protocol (Table 1)",
}


def scorecard_table(rows) -> None:
    """Display the scorecard (rows from :func:`sbotlab.compare.scorecard`)."""
    from IPython.display import display

    display(ScorecardTable(rows))


def show_figure(fig, caption: str, scale_line: str = "") -> None:
    """Display ``fig`` as a PNG with a caption that names the scale; closes the figure."""
    import io as _io

    import matplotlib.pyplot as plt
    from IPython.display import Image, Markdown, display

    from .plots.common import fit_to_page, png_metadata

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
    text = f"**Controller:** run {c['run']}, generation {c['generation']:,}"
    if c["fallback"]:
        text += (" — chosen by the fallback rule, because no run of this build reached F = 100 (the paper's "
                 "controller came from a run that did)")
    note(text + ".")
    return c


# --------------------------------------------------------------------------- command line


def _run_execute(args) -> int:
    try:
        execute(args.source, args.output, args.scale, root=args.root, timeout=args.timeout)
    except Exception as exc:  # nbclient raises CellExecutionError with the cell's traceback
        print(f"error: executing {args.source} failed:\n{exc}", file=sys.stderr)
        return 1
    print(f"wrote {args.output}")
    return 0


def _run_build(args) -> int:
    try:
        out = build(args.scale, args.out, book_dir=args.book, executed_dir=args.executed)
    except Exception as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {out}")
    return 0


def _run_digest(args) -> int:
    from .io import digests

    for path, digest in digests(args.datasets, args.ignore_attr).items():
        print(f"{digest}  {path}")
    return 0


def execute_arguments(p):
    p.add_argument("source", help="MyST notebook (book/<name>.md)")
    p.add_argument("output", help="executed notebook to write (.ipynb)")
    p.add_argument("--scale", required=True)
    p.add_argument("--root", default=".", help="working directory of the kernel (project root)")
    p.add_argument("--timeout", type=int, default=CELL_TIMEOUT_S, help="seconds per cell")
    return _run_execute


def build_arguments(p):
    p.add_argument("--scale", required=True)
    p.add_argument("--out", required=True, help="HTML folder to write (book/_build/<scale>/html)")
    p.add_argument("--book", default=BOOK_DIR, help="book sources (default: book)")
    p.add_argument("--executed", default=None, help="executed notebooks (default: book/_executed/<scale>)")
    return _run_build


def digest_arguments(p):
    p.add_argument("datasets", nargs="+")
    p.add_argument("--ignore-attr", action="append", default=[], metavar="NAME",
                   help="leave this dataset attribute out too (repeatable), e.g. config")
    return _run_digest


# ``python -m sbotlab.book <command>``: the same commands as ``sbotlab book-execute``, ``book-build`` and ``digest``.
COMMANDS = {
    "execute": ("sbotlab.book:execute_arguments", "execute one book notebook"),
    "build": ("sbotlab.book:build_arguments", "build the book's HTML"),
    "digest": ("sbotlab.book:digest_arguments", "content digests of datasets (compare two runs bitwise)"),
}


def main(argv=None) -> int:
    from . import cli

    return cli.main(argv, commands=COMMANDS, prog="python -m sbotlab.book", description=__doc__.splitlines()[0],
                    world=False)


if __name__ == "__main__":
    sys.exit(main())
