"""Plotting functions shared by the workflow and the book.

Each function takes datasets (or paths) and returns a matplotlib Figure;
``save_figure`` writes it as PNG and PDF atomically.
"""
from .common import save_figure, scale_caption, PALETTE  # noqa: F401
