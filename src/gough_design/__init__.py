"""gough-design: the correct regions of parallel-robot design planes.

The public surface is what ``__all__`` names (docs/api.md shows it at work);
everything else may change.

The figure functions load matplotlib, which the computations never need: they
are imported at their first use (:func:`__getattr__`), so that ``import
gough_design`` and a command such as ``gough-design check`` stay fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

# First, before NumPy and friends load: importing _interrupt makes Ctrl-C during
# the command line's start-up exit 130 quietly (only when this process is the
# command line; see its docstring).
from . import _interrupt  # noqa: F401  (isort keeps it first)
from .choose import Choice, choose
from .constraints import JointAngle, LegLength, LegVelocity
from .demo import demo_problem
from .errors import GoughDesignError, OutputError, ProblemError, UnsupportedError
from .evaluate import check
from .load import load_problem, parse_problem
from .problem import (
    Box,
    DesignPlane,
    Joint,
    Planes,
    Problem,
    Robot,
    Segment,
)
from .region import correct_region

# Imported here, the functions hide their modules of the same name
# (``gough_design.tightest`` is the function; the module stays importable as
# ``from gough_design.tightest import ...``).
from .tightest import tightest

if TYPE_CHECKING:
    from .plotting import figure as region_figure
    from .plotting import levels_figure, workspace_figure
    from .report import feature_maps, pareto_figure, robot_figure, write_choice

from ._version import __version__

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


def __getattr__(name: str) -> Any:
    """The figure functions, imported at their first use (they load matplotlib)."""
    # Each import is written out (not computed) so tests/test_imports.py sees it.
    found: Any
    if name == "region_figure":
        from .plotting import figure as found
    elif name == "levels_figure":
        from .plotting import levels_figure as found
    elif name == "workspace_figure":
        from .plotting import workspace_figure as found
    elif name == "feature_maps":
        from .report import feature_maps as found
    elif name == "pareto_figure":
        from .report import pareto_figure as found
    elif name == "robot_figure":
        from .report import robot_figure as found
    elif name == "write_choice":
        from .report import write_choice as found
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = found
    return found


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
