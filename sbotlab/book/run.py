"""Executing the book's notebooks and building its HTML.

``execute`` runs one MyST notebook in a Jupyter kernel from the project root
and fails if any cell raises; ``build`` runs ``jupyter-book build`` with
execution off and warnings as errors, then refuses HTML that holds an error
output or a traceback.  The commands are in ``sbotlab.book.commands`` (``python -m sbotlab.cli.book``).
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

from sbotlab.book.chapter import ROOT_ENV, SCALE_ENV
from sbotlab.book.dag import BOOK_DIR, TOC, chapters, is_notebook
from sbotlab.data.io import read_yaml

CELL_TIMEOUT_S = 1800
# Text that must never appear in a built page.
ERROR_MARKERS = (
    "Traceback (most recent call last)",
    'class="output traceback',
    'class="output error',
    "cell_output error",
    "CellExecutionError",
)


def execute(source, output, scale: str, root=".", timeout: int = CELL_TIMEOUT_S, log=sys.stderr) -> Path:
    """Execute MyST notebook ``source`` with the working directory at ``root``; write ``output`` (.ipynb).

    The kernel sees ``SBOTLAB_SCALE`` and ``SBOTLAB_ROOT``.  A raising cell
    raises here (nothing is written).  Text the cells print to stderr
    (warnings) goes to ``log`` instead of into the book.
    """
    import jupytext
    import nbformat
    from nbclient import NotebookClient

    from sbotlab.data import io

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


_DOC_ROLE = re.compile(r"\{doc\}`(?:([^`<]*?)\s*<([^`>]+)>|([^`<>]+))`")


def unlink_missing(text: str, missing) -> str:
    """``text`` with each ``{doc}`` link to a page in ``missing`` turned into its plain words.

    A book of fewer chapters (another table of contents) keeps the prose of the chapters it holds; a
    link to a chapter it lacks would be a broken reference, which the build treats as an error.
    """
    def plain(m):
        target = (m.group(2) or m.group(3)).strip()
        if target.lstrip("/") not in missing:
            return m.group(0)
        return (m.group(1) or "").strip() or f"the chapter '{target}'"

    return _DOC_ROLE.sub(plain, text)


def _copy_unlinked(src: Path, target: Path, missing) -> None:
    """Copy a page (.md) or an executed notebook (.ipynb), with links to ``missing`` pages made plain."""
    if not missing:
        shutil.copy2(src, target)
        return
    if src.suffix == ".ipynb":
        nb = json.loads(src.read_text(encoding="utf-8"))
        join = lambda t: "".join(t) if isinstance(t, list) else t  # noqa: E731
        for cell in nb.get("cells", []):
            if cell.get("cell_type") == "markdown":
                cell["source"] = unlink_missing(join(cell["source"]), missing)
            for out in cell.get("outputs", []):  # markdown a cell displays is parsed as the book's own
                if "text/markdown" in out.get("data", {}):
                    out["data"]["text/markdown"] = unlink_missing(join(out["data"]["text/markdown"]), missing)
        target.write_text(json.dumps(nb, indent=1), encoding="utf-8")
    else:
        target.write_text(unlink_missing(src.read_text(encoding="utf-8"), missing), encoding="utf-8")


def stage(book_dir, executed_dir, stage_dir, scale: str, toc: str = TOC) -> Path:
    """Assemble the sources of one scale's book: executed notebooks, plain pages, config, toc, assets.

    ``toc`` is the table of contents in ``book_dir`` that lists its pages (book_dag.TOC, or REFERENCE_TOC);
    in a book of fewer pages than the full one, links to the pages it lacks become plain words.
    """
    book_dir, executed_dir, stage_dir = Path(book_dir), Path(executed_dir), Path(stage_dir)
    if stage_dir.exists():
        shutil.rmtree(stage_dir)
    stage_dir.mkdir(parents=True)
    cfg = read_yaml((book_dir / "_config.yml").read_text(encoding="utf-8")) or {}
    cfg["title"] = f"{cfg.get('title', 'sbotlab')} (scale: {scale})"
    cfg.setdefault("execute", {})["execute_notebooks"] = "off"
    (stage_dir / "_config.yml").write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
    shutil.copy2(book_dir / toc, stage_dir / "_toc.yml")
    pages = chapters(book_dir, toc)
    missing = set(chapters(book_dir)) - set(pages) if toc != TOC else set()
    for name, notebook in pages.items():
        target = stage_dir / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if notebook:
            executed = executed_dir / f"{name}.ipynb"
            if not executed.exists():
                raise FileNotFoundError(f"executed notebook missing: {executed} (run the workflow first)")
            _copy_unlinked(executed, target.with_suffix(".ipynb"), missing)
        else:
            _copy_unlinked(book_dir / f"{name}.md", target.with_suffix(".md"), missing)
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


def build(scale: str, out, book_dir=BOOK_DIR, executed_dir=None, toc: str = TOC) -> Path:
    """Build the HTML of one scale's book into ``out`` (a folder), replacing it only when complete."""
    book_dir = Path(book_dir)
    out = Path(out)
    executed_dir = Path(executed_dir) if executed_dir else book_dir / "_executed" / scale
    out.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".book.", dir=out.parent))
    try:
        src = stage(book_dir, executed_dir, work / "src", scale, toc)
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
