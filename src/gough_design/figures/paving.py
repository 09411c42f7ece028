"""A paving's boxes on the design plane (``plot --paving``, the certified engine's answer).

:func:`~gough_design.figures.region.figure` draws them with ``paving=``: inner
boxes grey, boundary boxes orange, outer boxes very light, one collection per
class so that thousands of boxes are three artists.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import shapely
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.patches import Patch
from shapely.geometry.base import BaseGeometry

from .._types import Array, Key
from ..io.fmt import significant
from ..vocabulary import BoxClass
from . import style

__all__ = ["PAVING_CLASSES", "PavingBox", "area_label", "check_paving", "draw_paving", "handles"]

#: One box: ``((R1_lo, r1_lo, R1_hi, r1_hi), cls)``.
PavingBox = tuple[tuple[float, float, float, float], str]

#: The classes a paving box may have.
PAVING_CLASSES = tuple(BoxClass)

_LABEL = {"inner": "inner boxes", "boundary": "boundary boxes", "outer": "outer boxes"}


def check_paving(
    paving: Mapping[Key, Sequence[PavingBox]], keys: Sequence[Key]
) -> dict[Key, tuple[Array, Array]]:
    """Paving as arrays: (n, 4) box bounds and (n,) classes, per plane."""
    out: dict[Key, tuple[Array, Array]] = {}
    for key, items in paving.items():
        if key not in keys:
            raise ValueError(f"paving has a design plane {key!r}; the problem has {list(keys)}")
        items = list(items)
        xy = np.array([b for b, _ in items], dtype=float).reshape(-1, 4)
        cls = np.array([c for _, c in items], dtype=object).astype(str)
        bad = ~np.isin(cls, PAVING_CLASSES)
        if bad.any():
            raise ValueError(
                f"unknown paving box class {cls[bad][0]!r}; expected one of "
                + ", ".join(repr(c) for c in PAVING_CLASSES)
            )
        out[key] = (xy, cls)
    return out


def draw_paving(ax: Axes, xy: Array, cls: Array) -> None:
    """One collection per class, so thousands of boxes are three artists."""
    for name in PAVING_CLASSES:
        b = xy[cls == name]
        if not len(b):
            continue
        x0, y0, x1, y1 = b.T
        quads = np.stack([np.c_[x0, y0], np.c_[x1, y0], np.c_[x1, y1], np.c_[x0, y1]], axis=1)
        ax.add_collection(
            PolyCollection(
                # An (n, 4, 2) array takes matplotlib's fast path; the stubs
                # only name sequences.
                quads,  # type: ignore[arg-type]
                facecolors=style.PAVING_FACE[name],
                edgecolors=style.PAVING_EDGE[name],
                linewidths=0.2,
                alpha=style.PAVING_ALPHA[name],
                zorder=0.5,
                gid=f"paving-{name}",
            ),
            autolim=False,
        )


def area_label(xy: Array, cls: Array, square: str) -> tuple[str, BaseGeometry | None]:
    """The bounds on the region's area a paving proves, and the boxes it covers.

    The region holds the inner boxes and lies within the inner and boundary
    boxes; ``square`` is the area's unit (``" mm²"`` or ``""``).
    """
    areas = (xy[:, 2] - xy[:, 0]) * (xy[:, 3] - xy[:, 1])
    inner = float(areas[cls == "inner"].sum())
    upper = inner + float(areas[cls == "boundary"].sum())
    label = f"area in [{significant(inner)}, {significant(upper)}]{square}"
    keep = cls != "outer"
    covered = shapely.union_all(shapely.box(*xy[keep].T)) if keep.any() else None
    return label, covered


def handles(boxes: Mapping[Key, tuple[Array, Array]]) -> list[Any]:
    """Legend entries for the classes present, in :data:`PAVING_CLASSES` order."""
    present = {c for _, cls in boxes.values() for c in np.unique(cls)}
    return [
        Patch(
            facecolor=style.PAVING_FACE[n],
            edgecolor=style.PAVING_EDGE[n],
            alpha=style.PAVING_ALPHA[n],
            linewidth=0.5,
            label=_LABEL[n],
        )
        for n in PAVING_CLASSES
        if n in present
    ]
