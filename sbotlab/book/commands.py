"""The book's commands: execute a notebook, build the HTML, digest datasets.

The work is done elsewhere: ``sbotlab.book.dag`` (the pages and what each
notebook reads, for the workflow's DAG), ``sbotlab.book.run`` (execution and
the HTML build), ``sbotlab.tools.reproducibility`` (checks the pages run) and
``sbotlab.book.chapter`` (the helpers the chapters display with).

Command line (``workflow/rules/book.smk`` uses ``python -m sbotlab.cli.book``, the same three commands
without the engine's ``--world`` option)::

    sbotlab book-execute book/evolution.md book/_executed/quick/evolution.ipynb --scale quick
    sbotlab book-build --scale quick --out book/_build/quick/html
    sbotlab digest data/quick/*.nc     # content digests, to compare two runs

``execute`` fails (exit 1) if any cell raises; ``build`` runs ``jupyter-book
build`` with execution off and warnings as errors, then refuses HTML that
holds an error output or a traceback.
"""
from __future__ import annotations

import sys

from sbotlab.book.dag import BOOK_DIR, TOC
from sbotlab.book.run import CELL_TIMEOUT_S, build, execute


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
        out = build(args.scale, args.out, book_dir=args.book, executed_dir=args.executed, toc=args.toc)
    except Exception as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {out}")
    return 0


def _run_digest(args) -> int:
    from sbotlab.data.io import digests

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
    p.add_argument("--toc", default=TOC, help=f"the table of contents in --book that lists the pages (default {TOC})")
    return _run_build


def digest_arguments(p):
    p.add_argument("datasets", nargs="+")
    p.add_argument("--ignore-attr", action="append", default=[], metavar="NAME",
                   help="leave this dataset attribute out too (repeatable), e.g. config")
    return _run_digest
