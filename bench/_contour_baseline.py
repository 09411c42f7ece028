"""The certified contour engine as it was before its working sets, the benches' baseline.

Inside :func:`old_path`: every graph box's designs are evaluated on every piece
(``contour.WORKING_SET = False``), only ``hi < G`` drops an item
(``contour.POINTWISE = False``) and the interval kernels round with
``np.nextafter`` (the outward step the package took before its bit-level
``intervals.up`` / ``intervals.down``, equal to it bit for bit).  The same
process can then time both, as bench_gcode does with its frozen reader.
"""

from __future__ import annotations

import contextlib
import importlib
from collections.abc import Iterator
from typing import Any

import numpy as np

#: The modules that bound ``up`` and ``down`` at import.
_USERS = (
    "gough_design.certify.intervals",
    "gough_design.certify.contour",
    "gough_design.certify.pave",
    "gough_design.certify.verify",
    "gough_design.constraints.leg_stroke",
)


def _up(x: Any) -> Any:
    return np.nextafter(x, np.inf)


def _down(x: Any) -> Any:
    return np.nextafter(x, -np.inf)


@contextlib.contextmanager
def old_path() -> Iterator[None]:
    """Run the contour engine as before the working sets (restored on exit)."""
    from gough_design.certify import contour

    saved = []
    for name in _USERS:
        m = importlib.import_module(name)
        if not hasattr(m, "up"):  # no longer rounds by itself
            continue
        saved.append((m, m.up, m.down))
        m.up, m.down = _up, _down
    contour.WORKING_SET = False
    contour.POINTWISE = False
    try:
        yield
    finally:
        contour.WORKING_SET = True
        contour.POINTWISE = True
        for m, u, d in saved:
            m.up, m.down = u, d
