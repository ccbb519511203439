"""``sbotlab figure NAME --out PATH DATASET...``: draw a registered figure from datasets.

A registry maps figure names to makers.  Plotting modules add their figures
when imported, so a new stage needs no edit here beyond its module name in
``PLOT_MODULES`` (a misspelt name fails on import).  ``sbotlab/plots/posteval.py``
registers Fig. 4 this way::

    from .. import contracts, figures
    figures.register_figure("fig4", figures.simple(plot_fig4, contracts.POSTEVAL),
                            help="Fig. 4a/4b box plots from posteval.nc")

``simple(plot_fn, contract)`` wraps a plotting function ``plot_fn(ds, config=None) -> Figure``
of one dataset: it opens the dataset with the contract's loader (``DatasetError``
naming the file if it is missing, corrupt or breaks its contract), draws, and writes
``PATH`` as PNG plus a PDF beside it, atomically.  A maker with other needs
(several datasets, an animation) is any callable ``make(inputs, out, config)
-> list of written paths``.  ``config`` is the resolved workflow config given
by ``--workflow-config``, else the one stored in the first dataset.

The book calls the plotting functions themselves, not this command.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .cli import UsageError, load_workflow_config, writable_output

# Modules whose import registers figures.
PLOT_MODULES = (
    "sbotlab.plots.evolution",
    "sbotlab.plots.posteval",
    "sbotlab.plots.trial",
    "sbotlab.plots.noise",
    "sbotlab.plots.phases",
)


@dataclass(frozen=True)
class FigureEntry:
    make: Callable  # make(inputs: list[str], out: Path, config: dict) -> list[Path]
    help: str = ""
    n_inputs: int | None = 1  # how many dataset paths it takes; None: any number >= 1


FIGURES: dict[str, FigureEntry] = {}


def register_figure(name: str, make: Callable, help: str = "", n_inputs: int | None = 1) -> None:
    """Add (or replace) the figure ``name``; ``make(inputs, out, config)`` writes it and returns the paths."""
    if not name or any(c.isspace() for c in name):
        raise ValueError(f"figure names must be non-empty and without spaces, got {name!r}")
    FIGURES[name] = FigureEntry(make=make, help=help, n_inputs=n_inputs)


def simple(plot_fn: Callable, contract) -> Callable:
    """A maker for ``plot_fn(ds, config=None) -> Figure`` of one dataset under ``contract``, saved as PNG + PDF."""

    def make(inputs, out, config):
        from .io import dataset_config
        from .plots.common import save_figure

        ds = contract.load(inputs[0])
        fig = plot_fn(ds, config=config or dataset_config(ds))
        return save_figure(fig, out)

    make.__doc__ = f"Draw {getattr(plot_fn, '__name__', 'the figure')} from one dataset."
    return make


def load_plot_modules() -> dict[str, FigureEntry]:
    """Import every module of PLOT_MODULES (a misspelt one is an ImportError) and return the registry."""
    for name in PLOT_MODULES:
        importlib.import_module(name)
    return FIGURES


def make_figure(name: str, inputs, out, config=None):
    """Draw figure ``name`` from ``inputs`` to ``out`` (what ``sbotlab figure`` runs)."""
    load_plot_modules()
    if name not in FIGURES:
        raise KeyError(f"unknown figure {name!r}; known: {', '.join(sorted(FIGURES))}")
    entry = FIGURES[name]
    inputs = [str(p) for p in inputs]
    if entry.n_inputs is not None and len(inputs) != entry.n_inputs:
        raise ValueError(f"figure {name!r} takes {entry.n_inputs} dataset(s), got {len(inputs)}")
    return entry.make(inputs, Path(out), config or {})


def figure_arguments(p):
    # The plotting modules (matplotlib) are imported only when a figure is drawn,
    # so that other commands start fast.
    p.add_argument("name", help="figure to draw; 'list' prints the registered figures")
    p.add_argument("inputs", nargs="*", metavar="DATASET")
    p.add_argument("--out", help="output path (.png; a .pdf is written beside it) or .gif")
    p.add_argument("--workflow-config", default=None, help="resolved workflow config, for captions")
    return run


def run(args) -> int:
    load_plot_modules()
    if args.name == "list":
        for name, entry in sorted(FIGURES.items()):
            print(f"{name}: {entry.help}")
        return 0
    if args.name not in FIGURES:
        raise UsageError(f"unknown figure {args.name!r}; known: {', '.join(sorted(FIGURES))}")
    entry = FIGURES[args.name]
    if not args.out or not args.inputs:
        raise UsageError("figure: give the input dataset(s) and --out")
    if entry.n_inputs is not None and len(args.inputs) != entry.n_inputs:
        raise UsageError(f"figure {args.name!r} takes {entry.n_inputs} dataset(s), got {len(args.inputs)}")
    out = writable_output(args.out)
    config = load_workflow_config(args.workflow_config)
    for path in make_figure(args.name, args.inputs, out, config) or []:
        print(f"wrote {path}")
    return 0
