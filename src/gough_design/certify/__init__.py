"""The certified engine: interval enclosures, verification at a design, pavings.

``verify`` encloses every constraint's worst value at one design to a given
width; ``pave`` covers the design plane with boxes proved correct, proved
wrong, or undecided at a given width.  Both handle what the exact (conic)
engine cannot: orientation ranges, twists and sliding robots.
"""

from __future__ import annotations

from .pave import Paving, pave
from .verify import verify

__all__ = ["Paving", "pave", "verify"]
