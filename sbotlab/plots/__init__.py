"""Plotting functions shared by the workflow and the book.

Two kinds of function live here:

* ``plot_*(ds, config=None)`` (evolution, geometry, posteval, trial) and
  ``variants.noise_curves`` take a dataset and return a matplotlib Figure;
  ``save_figure`` writes a Figure as PNG and PDF atomically.
* ``noise.noise_figure`` and the ``*_figure`` functions of ``phases`` take a
  dataset and a PNG path, draw, write PNG + PDF and return the written paths.
"""
from .common import save_figure, scale_caption, PALETTE  # noqa: F401
