"""gough-design: the correct regions of parallel-robot design planes.

The public surface is what ``__all__`` names (docs/api.md shows it at work);
everything else may change.

Every name is imported at its first use (:func:`__getattr__`, PEP 562): the
command line imports this package before any command runs, and a command
such as ``gough-design check`` needs neither the region engine's shapely, nor
``choose``, nor the figures' matplotlib.  ``from gough_design import check``
and ``gough_design.check`` work as if the names were imported here.
"""

from __future__ import annotations

import sys
import types
from typing import TYPE_CHECKING, Any

# First, before NumPy and friends load: importing _interrupt makes Ctrl-C during
# the command line's start-up exit 130 quietly (only when this process is the
# command line; see its docstring).
from . import _interrupt  # noqa: F401  (isort keeps it first)
from ._version import __version__

if TYPE_CHECKING:
    from .choose import Choice, choose
    from .constraints import JointAngle, LegLength, LegVelocity
    from .demo import demo_problem
    from .errors import GoughDesignError, OutputError, ProblemError, UnsupportedError
    from .evaluate import check
    from .figures.levels import levels_figure
    from .figures.region import figure as region_figure
    from .figures.workspace import workspace_figure
    from .load import load_problem, parse_problem
    from .problem import Box, DesignPlane, Joint, Planes, Problem, Robot, Segment
    from .region import Region, correct_region
    from .report import feature_maps, pareto_figure, robot_figure, write_choice
    from .tightest import tightest

__all__ = [
    "Box",
    "Choice",
    "DesignPlane",
    "GoughDesignError",
    "Joint",
    "JointAngle",
    "LegLength",
    "LegVelocity",
    "OutputError",
    "Planes",
    "Problem",
    "ProblemError",
    "Region",
    "Robot",
    "Segment",
    "UnsupportedError",
    "__version__",
    "check",
    "choose",
    "correct_region",
    "demo_problem",
    "feature_maps",
    "levels_figure",
    "load_problem",
    "pareto_figure",
    "parse_problem",
    "region_figure",
    "robot_figure",
    "tightest",
    "workspace_figure",
    "write_choice",
]

#: Each public name's home: (module, name there).
_HOME: dict[str, tuple[str, str]] = {
    **{n: ("problem", n) for n in ("Box", "DesignPlane", "Joint", "Planes", "Problem")},
    **{n: ("problem", n) for n in ("Robot", "Segment")},
    **{n: ("errors", n) for n in ("GoughDesignError", "OutputError", "ProblemError")},
    "UnsupportedError": ("errors", "UnsupportedError"),
    **{n: ("constraints", n) for n in ("JointAngle", "LegLength", "LegVelocity")},
    "Choice": ("choose", "Choice"),
    "choose": ("choose", "choose"),
    "tightest": ("tightest", "tightest"),
    "check": ("evaluate", "check"),
    "correct_region": ("region", "correct_region"),
    "Region": ("region", "Region"),
    "demo_problem": ("demo", "demo_problem"),
    "load_problem": ("load", "load_problem"),
    "parse_problem": ("load", "parse_problem"),
    "region_figure": ("figures.region", "figure"),
    "levels_figure": ("figures.levels", "levels_figure"),
    "workspace_figure": ("figures.workspace", "workspace_figure"),
    **{n: ("report", n) for n in ("feature_maps", "pareto_figure", "robot_figure")},
    "write_choice": ("report", "write_choice"),
}

#: Public functions named like their module: the package's attribute stays the function.
_SHADOWED = frozenset(n for n, (module, _) in _HOME.items() if n == module)


def __getattr__(name: str) -> Any:
    """A public name, imported from its module at its first use."""
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    home, attribute = _HOME[name]
    # Each import is written out (not computed) so tests/test_imports.py sees it;
    # ``from .m import f`` (not ``from . import m``) for the shadowed names, whose
    # package attribute is never the module.
    module: Any
    if home == "problem":
        from . import problem as module
    elif home == "errors":
        from . import errors as module
    elif home == "constraints":
        from . import constraints as module
    elif home == "choose":
        from .choose import Choice, choose

        module = types.SimpleNamespace(Choice=Choice, choose=choose)
    elif home == "tightest":
        from .tightest import tightest

        module = types.SimpleNamespace(tightest=tightest)
    elif home == "evaluate":
        from . import evaluate as module
    elif home == "region":
        from . import region as module
    elif home == "demo":
        from . import demo as module
    elif home == "load":
        from . import load as module
    elif home == "figures.region":
        from .figures import region as module
    elif home == "figures.levels":
        from .figures import levels as module
    elif home == "figures.workspace":
        from .figures import workspace as module
    else:
        from . import report as module
    found = getattr(module, attribute)
    globals()[name] = found
    return found


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """The package's module type: importing ``gough_design.choose`` or
    ``gough_design.tightest`` binds the module to the package's attribute of the
    same name (the import system does); these attributes name the functions."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _SHADOWED and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        # Pickled by name, as cloudpickle pickles a plain module (it dispatches on
        # the exact type, so this subclass needs saying): dask's client.run returns
        # the package from a worker's __import__.
        import importlib

        return importlib.import_module, (self.__name__,)


sys.modules[__name__].__class__ = _Package
