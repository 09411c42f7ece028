"""Argument types shared by the command-line subcommands (``argparse`` ``type=``)."""

from __future__ import annotations

import argparse
import math

from .errors import ProblemError

# The limits come from .values at the call: the command line's --help and --version,
# which build the parser with these types, import no NumPy.

__all__ = ["numbers", "positive_number"]


def positive_number(text: str) -> float:
    """A finite number > 0.

    Examples
    --------
    >>> positive_number("1e-3")
    0.001
    >>> positive_number("0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be a positive number, got '0'
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    from .values import require_positive

    # The files' check; no magnitude limit: a tolerance of 1e308 means "as coarse as allowed".
    try:
        return require_positive(value, "", f"must be a positive number, got {text!r}", limit=False)
    except ProblemError:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}") from None


def numbers(text: str) -> list[float]:
    """``"0.5"`` or ``"0.5,0.6,..."``: one value or one per leg.

    Examples
    --------
    >>> numbers("0.5,1")
    [0.5, 1.0]
    >>> numbers("1e200")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: number too large (magnitude above 1e100) in '1e200'
    """
    from .values import MAX_MAGNITUDE

    values = []
    for item in text.split(","):
        try:
            value = float(item)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected a number or comma-separated numbers, got {text!r}"
            ) from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"NaN or infinite number in {text!r}")
        if abs(value) > MAX_MAGNITUDE:
            raise argparse.ArgumentTypeError(
                f"number too large (magnitude above 1e100) in {text!r}"
            )
        values.append(value)
    return values
