"""The constraint kinds: one class in one module each, found by :data:`KINDS`.

A module defining a kind registers its class (:func:`~.kind.register`), so
adding a kind is adding one module (see ``docs/architecture.md``).  :mod:`.kind`
states the interface, :mod:`.fast` the shapes of the tests a kind gives the fast
paths; :mod:`.poses`, :mod:`.cosine`, :mod:`.length` and :mod:`.shared` hold the
geometry the kinds share.

Each kind's module is imported at its first need, the four this package names
(``JointAngle``, ...) included (start-up: ``gough-design check`` on a problem
of leg speeds must not pay for ``leg_stroke``, ``leg_clearance`` and their
certified engine; ``bench/bench_startup.py``).  :func:`find` reads one kind by its ``kind``
string, importing the module of that name; :data:`KINDS` (the registry, every
kind) imports every module of the package the first time it is read.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

from . import kind as _kind
from .kind import Constraint

if TYPE_CHECKING:
    from .joint_angle import JointAngle
    from .leg_length import LegLength
    from .leg_velocity import LegVelocity
    from .rail_stroke import RailStroke

#: The kinds this package names: always first in :data:`KINDS`, in this order (the
#: order of the registry when the package imported them first, kept).
_FIRST = ("joint_angle", "leg_length", "leg_velocity", "rail_stroke")

if TYPE_CHECKING:
    KINDS: dict[str, type[Constraint]]

_discovered = False


def _discover() -> None:
    """Import every module of the package (each kind registers itself), once.

    The registry keeps one order whatever was imported before: this package's
    own four kinds, then the others by module name (as when every module was
    imported with the package).
    """
    global _discovered
    if _discovered:
        return
    import pkgutil

    names = [info.name for info in pkgutil.iter_modules(__path__)]
    for name in names:
        importlib.import_module(f"{__name__}.{name}")
    rank = {f"{__name__}.{name}": i for i, name in enumerate(names)}
    registry = _kind.REGISTRY
    ordered = sorted(
        registry.items(),
        key=lambda item: (
            _FIRST.index(item[0]) if item[0] in _FIRST else len(_FIRST),
            rank.get(item[1].__module__, len(rank)),
        ),
    )
    registry.clear()
    registry.update(ordered)
    _discovered = True


def find(kind: str) -> type[Constraint] | None:
    """The class of ``kind`` (a ``kind`` string of the files), or None if there is none.

    A kind not registered yet is looked for in the module of its name first,
    then in every module of the package.
    """
    registry = _kind.REGISTRY
    found = registry.get(kind)
    if found is None and not _discovered:
        if (
            kind.isidentifier()
            and not kind.startswith("_")
            and importlib.util.find_spec(f"{__name__}.{kind}") is not None
        ):
            importlib.import_module(f"{__name__}.{kind}")
            found = registry.get(kind)
        if found is None:
            _discover()
            found = registry.get(kind)
    return found


# check_problem's message names every kind a robot may use: the registry's whole.
_kind.complete_registry = _discover


def __getattr__(name: str) -> Any:
    """:data:`KINDS`: every constraint kind by its ``kind`` string (the file's
    ``[[constraint]]`` tables), every module imported at its first reading; or one of
    the four kinds the package names, its module imported at its first use."""
    found: Any
    if name == "KINDS":
        _discover()
        return _kind.REGISTRY
    if name == "JointAngle":
        from .joint_angle import JointAngle as found
    elif name == "LegLength":
        from .leg_length import LegLength as found
    elif name == "LegVelocity":
        from .leg_velocity import LegVelocity as found
    elif name == "RailStroke":
        from .rail_stroke import RailStroke as found
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = found
    return found


__all__ = [
    "KINDS",
    "Constraint",
    "JointAngle",
    "LegLength",
    "LegVelocity",
    "RailStroke",
    "find",
]
