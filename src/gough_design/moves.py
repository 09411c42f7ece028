"""The moves of a tool path, as arrays: what every path reader returns.

Its own module so that the readers (:mod:`gough_design.trajectory` for CSV,
:mod:`gough_design.gcode` for G-code) share it without importing each other;
:class:`GcodeWarning` (defined in :mod:`gough_design.errors`, so that the
command line can catch a reader's warnings without importing any reader) is
exported here too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ._types import Array
from .errors import GcodeWarning

__all__ = ["INCH", "GcodeWarning", "Moves"]


#: Millimetres in an inch (G20 lengths are converted first).
INCH = 25.4


@dataclass(frozen=True, eq=False)
class Moves:
    """Straight moves of a tool path, in file units (G-code: millimetres).

    Attributes
    ----------
    starts, ends : (n, 3) arrays
        The point the file moves, at the start and end of each move.
    speeds : (n,) array
        G-code: the feed in file units per second (F / 60, inch feeds
        converted); G0 moves have NaN (no speed).  CSV: problem units per
        second (the ``speed`` column, or the distance over the time step,
        already in problem units), NaN without either column.
    lines : (n,) int array
        The line of the file each move comes from (counted from 1).
    rapid : (n,) bool array
        Whether the move is a G0 (always False for CSV).
    label : str
        The file's name as the user wrote it: move k is named ``f"{label}:{lines[k]}"``.
    start_quat, end_quat : (n, 4) arrays or None
        The tool's orientation in the file's frame at each end of each move,
        as unit quaternions in SciPy's scalar-last order (CSV ``roll pitch
        yaw`` or ``qx qy qz qw`` columns, G-code A B C words); None when the
        file carries no orientation (every move at the trajectory's own).
    durations : (n,) array or None
        Each move's duration in seconds (NaN where the file gives none);
        None when the reader does not give durations.  With orientations,
        the move's twist is ``v = (C_k - C_{k-1}) / dt`` and ``omega =
        rotvec(Rot_k Rot_{k-1}^-1) / dt``.
    """

    starts: Array
    ends: Array
    speeds: Array
    lines: NDArray[np.int64]
    rapid: NDArray[np.bool_]
    label: str
    start_quat: Array | None = None
    end_quat: Array | None = None
    durations: Array | None = None

    def __len__(self) -> int:
        return int(len(self.lines))

    def name(self, k: int) -> str:
        """The name ``FILE:LINE`` of move ``k``."""
        return f"{self.label}:{int(self.lines[k])}"

    def names(self) -> list[str]:
        """Every move's name, ``FILE:LINE``."""
        return [f"{self.label}:{n}" for n in self.lines.tolist()]
