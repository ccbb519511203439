"""The book's sources as the workflow's DAG sees them: its pages, which are notebooks, and what each reads.

Chapters are MyST-markdown notebooks in ``book/`` (jupytext front matter).
A notebook's front matter may list the datasets it reads, relative to
``data/<scale>/``, and the figure files, relative to ``figures/<scale>/``::

    sbotlab:
      datasets: [evolution.nc, posteval.nc]

``workflow/rules/book.smk`` turns that list into the inputs of the
notebook's job, so a changed dataset re-executes exactly the chapters that
read it.  A chapter on the N-robot study lists its datasets and figures under
``swarm_datasets`` and ``swarm_figures``, relative to ``data/<scale>/swarm/n<N>/``
and ``figures/<scale>/swarm/n<N>/``: they are inputs once for every robot count
the build evolves for (none when it runs no study).  This module imports no
JAX, so parsing the DAG stays fast.
"""
from __future__ import annotations

import re
from pathlib import Path

from sbotlab.data.io import read_yaml

BOOK_DIR = "book"
TOC = "_toc.yml"  # the book of a build that evolves its controller
# The book of a build that analyses the reference controller (chosen: reference): no evolution, no
# selection, so only the chapters on the stages after selection, under a root page of their own.
REFERENCE_TOC = "_toc_reference.yml"


def front_matter_text(path) -> str | None:
    """The YAML text of a markdown file's front matter, unparsed (None when it has none)."""
    text = Path(path).read_text(encoding="utf-8")
    if not text.startswith("---"):
        return None
    end = re.search(r"^---\s*$", text[3:], flags=re.MULTILINE)
    return None if end is None else text[3 : 3 + end.start()]


def front_matter(path) -> dict:
    """The YAML front matter of a markdown file ({} when it has none)."""
    text = front_matter_text(path)
    meta = (read_yaml(text) or {}) if text is not None else {}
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


def swarm_dir(n_robots: int) -> str:
    """Where the N-robot study's outputs for ``n_robots`` go, relative to data/<scale>/ and figures/<scale>/."""
    return f"swarm/n{int(n_robots)}"


def notebook_inputs(source, data_dir, figures_dir, swarm_n=()) -> list[str]:
    """The files a notebook's job needs: its declared datasets and figures, as workflow paths; the N-robot
    study's once per robot count of ``swarm_n``."""
    per_n = [(d, name) for n in swarm_n for d, name in
             [(f"{data_dir}/{swarm_dir(n)}", x) for x in _declared(source, "swarm_datasets")]
             + [(f"{figures_dir}/{swarm_dir(n)}", x) for x in _declared(source, "swarm_figures")]]
    return [f"{data_dir}/{name}" for name in notebook_datasets(source)] + [
        f"{figures_dir}/{name}" for name in notebook_figures(source)
    ] + [f"{d}/{name}" for d, name in per_n]


def toc_files(toc_path) -> list[str]:
    """Every file named in a Jupyter Book ``_toc.yml``, in reading order, without extensions."""
    toc = read_yaml(Path(toc_path).read_text(encoding="utf-8")) or {}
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


def chapters(book_dir=BOOK_DIR, toc: str = TOC) -> dict[str, bool]:
    """{name: is_notebook} for every page of the table of contents ``book_dir/toc``."""
    book_dir = Path(book_dir)
    pages = {}
    for name in toc_files(book_dir / toc):
        src = book_dir / f"{name}.md"
        if not src.exists():
            raise FileNotFoundError(f"{book_dir / toc} lists {name!r} but {src} does not exist")
        pages[name] = is_notebook(src)
    return pages
