"""The constraint kinds: one class in one module each, found by :data:`KINDS`.

Every module of this package is imported here; a module defining a kind
registers its class (:func:`~.kind.register`), so adding a kind is adding
one module (see ``docs/architecture.md``).  :mod:`.kind` states the
interface; :mod:`.poses`, :mod:`.cosine`, :mod:`.length` and :mod:`.shared`
hold the geometry the kinds share.
"""

from __future__ import annotations

import importlib
import pkgutil

from .joint_angle import JointAngle
from .kind import REGISTRY, Constraint
from .leg_length import LegLength
from .leg_velocity import LegVelocity
from .rail_stroke import RailStroke


def _discover() -> None:
    """Import every module of the package (each kind registers itself)."""
    for info in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{info.name}")


_discover()

#: Every constraint kind by its ``kind`` string (the file's ``[[constraint]]`` tables).
KINDS: dict[str, type[Constraint]] = REGISTRY

__all__ = ["KINDS", "Constraint", "JointAngle", "LegLength", "LegVelocity", "RailStroke"]
