"""The certified engine: interval enclosures, verification at a design, pavings.

``verify`` encloses every constraint's worst value at one design to a given
width; ``pave`` covers the design plane with boxes proved correct, proved
wrong, or undecided at a given width.  Both handle what the exact (conic)
engine cannot: orientation ranges, twists and sliding robots.

``Paving``, ``pave`` and ``verify`` are imported at their first use (PEP 562):
a constraint kind imports :mod:`.intervals` for its enclosures, and that must
not load the whole engine (``gough-design check`` needs none of it; see
``bench/bench_startup.py``).  As before, ``gough_design.certify.pave`` and
``gough_design.certify.verify`` are the functions, not the modules.
"""

from __future__ import annotations

import sys
import types
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .pave import Paving, pave
    from .verify import verify

__all__ = ["Paving", "pave", "verify"]

#: The public names that are also the names of modules of this package.
_SHADOWED = frozenset({"pave", "verify"})


def __getattr__(name: str) -> Any:
    """``Paving``, ``pave`` or ``verify``, imported from its module at its first use."""
    found: Any
    if name == "Paving":
        from .pave import Paving as found
    elif name == "pave":
        from .pave import pave as found
    elif name == "verify":
        from .verify import verify as found
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = found
    return found


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """Importing the module ``certify.pave`` (or ``certify.verify``) binds it to the
    package's attribute of that name (the import system does); these attributes
    name the functions, so the binding is dropped."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _SHADOWED and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
