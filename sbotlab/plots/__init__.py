"""Layer 8: the plotting functions shared by the workflow and the book.

Every figure is ``plot_*(dataset, config=None) -> matplotlib Figure`` and
every animation ``animate_*(dataset, config=None) -> common.Animation``;
``save_figure`` writes a Figure as PNG and PDF, ``save_animation`` an
Animation as a GIF, both atomically.  ``sbotlab.plots.figures.FIGURES`` names the
ones the workflow draws, by figure ID.
"""
from sbotlab.plots.common import save_figure, scale_caption, PALETTE  # noqa: F401
