"""What ``choose`` optimises over the nodes: one feature, a weighted sum, a Pareto front.

``--objective`` / ``objective=`` is a string parsed once, at the edge, by
:func:`parse_objective` into one of three :class:`Objective` classes; each
picks its node among the eligible ones (:meth:`Objective.pick`) and says
itself in words (:meth:`Objective.describe`).  Errors are
:class:`~gough_design.errors.ArgumentError` with ``field`` ``"objective"``:
the command line names its option instead.

A new form of objective is a subclass with ``kind``, ``describe`` and
``pick``, and a branch in :func:`parse_objective`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from ..errors import ArgumentError
from .feature import Sense, default_sense

__all__ = [
    "DEFAULT_OBJECTIVE",
    "Objective",
    "ParetoFront",
    "Sense",
    "SingleFeature",
    "WeightedSum",
    "parse_objective",
    "pareto_front",
    "scaled",
]


#: The default objective (``objective=None``): the smallest worst condition number.
DEFAULT_OBJECTIVE = "conditioning"


@dataclass(frozen=True)
class Objective:
    """What to optimise over the nodes (one of the subclasses below).

    ``features`` are the feature names it reads, ``senses`` whether each is
    minimised or maximised, ``weights`` their weights (a single feature: 1;
    a Pareto front: none).
    """

    #: ``"single"``, ``"weighted"`` or ``"pareto"``: the form, for reports.
    kind: ClassVar[str] = ""
    features: tuple[str, ...]
    weights: tuple[float, ...] = ()
    senses: tuple[Sense, ...] = ()

    def describe(self) -> str:
        """The objective in words, for reports."""
        raise NotImplementedError

    def pick(
        self, columns: Mapping[str, Array], eligible: NDArray[np.bool_]
    ) -> tuple[int, NDArray[np.intp] | None]:
        """The objective's node among the eligible ones, and the Pareto front if any."""
        raise NotImplementedError

    def sense_of(self, name: str) -> Sense | None:
        """The sense this objective gives feature ``name`` (``None``: it does not read it)."""
        return dict(zip(self.features, self.senses, strict=False)).get(name)

    @property
    def lower_bounds_suffice(self) -> bool:
        """Whether lower bounds of the conditioning, made exact on demand, give the exact
        choice: the objective does not read the conditioning, or minimises it alone."""
        return "conditioning" not in self.features

    def _refuse_infinite(self, score: Array) -> None:
        if not np.isfinite(score).any():
            raise ArgumentError(
                "objective",
                f"{self.describe()}: infinite at every node above the margin floor (a "
                "singular robot, or fewer than six legs); choose another feature",
            )


@dataclass(frozen=True)
class SingleFeature(Objective):
    """One feature, minimised or maximised; the smallest node index among ties."""

    kind: ClassVar[str] = "single"

    def describe(self) -> str:
        return f"{self.senses[0].value}imise {self.features[0]}"

    def pick(
        self, columns: Mapping[str, Array], eligible: NDArray[np.bool_]
    ) -> tuple[int, NDArray[np.intp] | None]:
        values = columns[self.features[0]]
        score = np.zeros(len(eligible)) + self.weights[0] * (
            -values if self.senses[0] is Sense.MAX else values
        )
        score = np.where(np.isnan(score) | ~eligible, np.inf, score)
        self._refuse_infinite(score)
        return int(np.argmin(score)), None

    @property
    def lower_bounds_suffice(self) -> bool:
        return super().lower_bounds_suffice or self.senses[0] is Sense.MIN


@dataclass(frozen=True)
class WeightedSum(Objective):
    """A weighted sum of features, each scaled to [0, 1] over the nodes (:func:`scaled`,
    maximised ones turned round), minimised."""

    kind: ClassVar[str] = "weighted"

    def describe(self) -> str:
        parts = [f"{w:g}*{f}" for f, w in zip(self.features, self.weights, strict=True)]
        return "minimise the weighted sum " + " + ".join(parts) + " (features scaled to [0, 1])"

    def pick(
        self, columns: Mapping[str, Array], eligible: NDArray[np.bool_]
    ) -> tuple[int, NDArray[np.intp] | None]:
        score = np.zeros(len(eligible))
        for f, w, s in zip(self.features, self.weights, self.senses, strict=True):
            score = score + w * scaled(columns[f], s)
        score = np.where(np.isnan(score) | ~eligible, np.inf, score)
        self._refuse_infinite(score)
        return int(np.argmin(score)), None


@dataclass(frozen=True)
class ParetoFront(Objective):
    """The Pareto front of two features over the eligible nodes; the chosen node is the
    front's node nearest the ideal point in the scaled features (:func:`scaled`)."""

    kind: ClassVar[str] = "pareto"

    def describe(self) -> str:
        return f"Pareto front of {self.features[0]} and {self.features[1]}, node nearest the ideal"

    def pick(
        self, columns: Mapping[str, Array], eligible: NDArray[np.bool_]
    ) -> tuple[int, NDArray[np.intp] | None]:
        a = scaled(columns[self.features[0]], self.senses[0])
        b = scaled(columns[self.features[1]], self.senses[1])
        idx = np.flatnonzero(eligible)
        front = idx[pareto_front(a[idx], b[idx])]
        return int(front[np.argmin(np.hypot(a[front], b[front]))]), front


def parse_objective(text: str) -> Objective:
    """``"conditioning"``, ``"max:margin"``, ``"stroke=1,conditioning=2"``, ``"pareto:A,B"``.

    A feature without ``min:`` or ``max:`` takes its registered sense
    (:data:`~gough_design.choose.feature.FEATURES`: the margin is maximised,
    the others minimised).

    Examples
    --------
    >>> parse_objective("pareto:stroke,margin").features
    ('stroke', 'margin')
    >>> parse_objective("stroke=1,conditioning=0.5").weights
    (1.0, 0.5)
    >>> parse_objective("margin").describe()
    'maximise margin'
    >>> parse_objective("pareto:stroke")
    Traceback (most recent call last):
    ...
    gough_design.errors.ArgumentError: objective: pareto: takes two features, 'pareto:A,B'
    """

    def sense(name: str) -> tuple[str, Sense]:
        if name.startswith(("min:", "max:")):
            return name[4:], Sense(name[:3])
        return name, default_sense(name)

    text = text.strip()
    if text.startswith("pareto:"):
        names = [t.strip() for t in text[len("pareto:") :].split(",")]
        if len(names) != 2 or not all(names):
            raise ArgumentError("objective", "pareto: takes two features, 'pareto:A,B'")
        parsed = [sense(n) for n in names]
        return ParetoFront(tuple(p[0] for p in parsed), (), tuple(p[1] for p in parsed))
    if "=" in text:
        feats, weights, senses = [], [], []
        for item in text.split(","):
            name, _, w = item.partition("=")
            try:
                weight = float(w)
            except ValueError:
                raise ArgumentError("objective", f"weight of {name!r} is not a number") from None
            if not math.isfinite(weight) or weight < 0:
                raise ArgumentError("objective", f"weight of {name!r} must be >= 0")
            f, s = sense(name.strip())
            feats.append(f)
            weights.append(weight)
            senses.append(s)
        return WeightedSum(tuple(feats), tuple(weights), tuple(senses))
    f, s = sense(text)
    return SingleFeature((f,), (1.0,), (s,))


def pareto_front(a: Array, b: Array) -> NDArray[np.intp]:
    """Indices of the nodes no other node beats in both (smaller is better), sorted by a.

    Examples
    --------
    >>> import numpy as np
    >>> pareto_front(np.array([1.0, 2, 3, 2]), np.array([3.0, 1, 2, 3])).tolist()
    [0, 1]
    """
    order = np.lexsort((b, a))
    front = []
    best = math.inf
    for k in order:
        if b[k] < best:
            front.append(k)
            best = b[k]
    return np.array(front, dtype=np.intp)


def scaled(values: Array, sense: Sense) -> Array:
    """``values`` scaled to [0, 1] over their finite entries, 0 the best (infinite stays so).

    Examples
    --------
    >>> import numpy as np
    >>> scaled(np.array([1.0, 3.0, np.inf]), Sense.MAX).tolist()
    [1.0, 0.0, inf]
    """
    v = -values if sense is Sense.MAX else values
    finite = np.isfinite(v)
    if not finite.any():
        return np.zeros_like(v)
    lo, hi = v[finite].min(), v[finite].max()
    out = (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)
    return np.where(finite, out, np.inf)
