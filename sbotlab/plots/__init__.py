"""Layer 8: the plotting functions shared by the workflow and the book.

Every figure is ``plot_*(dataset, config=None) -> matplotlib Figure`` and
every animation ``animate_*(dataset, config=None) -> common.Animation``;
``save_figure`` writes a Figure as PNG and PDF, ``save_animation`` an
Animation as a GIF, both atomically.  ``sbotlab.plots.figures.FIGURES`` names the
ones the workflow draws, by figure ID.

Importing the package imports no plotting library: the Snakefile reads the
figure table (``sbotlab.plots.figures``) in every Snakemake process, and
matplotlib alone costs about a second there.  ``save_figure``, ``scale_caption``
and ``PALETTE`` are still importable from here; they load ``plots.common`` when
first asked for.
"""
_FROM_COMMON = ("save_figure", "scale_caption", "PALETTE")


def __getattr__(name):
    if name in _FROM_COMMON:
        from sbotlab.plots import common

        return getattr(common, name)
    raise AttributeError(f"module 'sbotlab.plots' has no attribute {name!r}")
