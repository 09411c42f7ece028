"""The package's type aliases, in one place: every module means the same by each name.

Imports NumPy's typing alone (every command imports this module: start-up,
``bench/bench_startup.py``).  :mod:`gough_design.testing.reference` keeps its
own: it is independent of the package by design.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["Array", "Index", "Ints", "Key", "Mask", "Vec"]

#: Floats, of any shape: coordinates, designs, values.
Array = NDArray[np.float64]
#: One vector of floats (a point, a direction, an axis).
Vec = NDArray[np.float64]
#: Booleans, one per item: which items pass a test.
Mask = NDArray[np.bool_]
#: Indices into an array.
Index = NDArray[np.intp]
#: 64-bit integers (counts, codes).
Ints = NDArray[np.int64]
#: A design plane's key: None for the shared plane, else its leg (per-leg planes).
Key = int | None
