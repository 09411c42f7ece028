"""Figures written to files: the format from the path's suffix, whole or not at all.

A figure is rendered in memory, then written by
:func:`~gough_design.io.atomic.atomic_write_bytes`, so a rendering or writing
failure leaves no partial file.  Importing this module imports no matplotlib.
"""

from __future__ import annotations

import io
import os
from typing import TYPE_CHECKING

from ..errors import OutputError
from ..io.atomic import atomic_write_bytes

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FIGURE_FORMATS", "figure_format", "save_figure"]

#: Figure file suffixes and the matplotlib format each one selects.
FIGURE_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}


def figure_format(path: str | os.PathLike[str]) -> str:
    """The matplotlib format a figure path asks for, from its suffix.

    Raises
    ------
    OutputError
        The suffix is not one of ``.png``, ``.svg``, ``.pdf``.

    Examples
    --------
    >>> figure_format("region.SVG")
    'svg'
    >>> figure_format("region.jpg")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    gough_design.errors.OutputError: region.jpg: unknown figure format '.jpg'; use .png, ...
    """
    from pathlib import Path

    suffix = Path(path).suffix.lower()
    if suffix not in FIGURE_FORMATS:
        what = f"unknown figure format {suffix!r}" if suffix else "no figure format suffix"
        raise OutputError(f"{path}: {what}; use .png, .svg or .pdf")
    return FIGURE_FORMATS[suffix]


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> None:
    """Save a matplotlib figure to ``path`` atomically, format from the suffix.

    The figure is rendered in memory first, so a rendering failure leaves no
    file.

    Raises
    ------
    OutputError
        Unknown suffix (see :func:`figure_format`), or the file cannot be
        written.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from matplotlib.figure import Figure
    >>> fig = Figure()
    >>> _ = fig.add_subplot().plot([0, 1], [0, 1])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_figure(fig, pathlib.Path(d, "line.svg"))
    ...     pathlib.Path(d, "line.svg").read_text().count("<svg")
    1
    """
    fmt = figure_format(path)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=fmt)
    atomic_write_bytes(path, buffer.getvalue())
