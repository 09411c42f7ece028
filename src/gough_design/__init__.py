"""gough-design: the correct regions of parallel-robot design planes.

The public surface is what ``__all__`` names; everything else may change.
"""

from __future__ import annotations

# First, before NumPy and friends load: importing _interrupt makes Ctrl-C during
# the command line's start-up exit 130 quietly (only when this process is the
# command line; see its docstring).
from . import _interrupt  # noqa: F401  (isort keeps it first)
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

__version__ = "0.1.0"

__all__ = [
    "Box",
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
    "correct_region",
    "demo_problem",
    "load_problem",
    "parse_problem",
]
