"""The interface of a constraint kind, and the registry the package fills.

A constraint kind is one class in one module of :mod:`gough_design.constraints`:
a frozen dataclass (the constraint itself, its values checked in
``__post_init__`` with :mod:`gough_design.values`) subclassing
:class:`Constraint` and decorated with :func:`register`.  The package finds
every module it holds, so adding a kind is adding one module; ``load``,
``check``, ``region``, ``plot``, ``verify``, ``pave`` and ``tightest`` find it
through :func:`gough_design.constraints.find` (a kind by its module's name,
imported at its first use) and :data:`gough_design.constraints.KINDS` (all).

A kind implements what it can; every part has a default:

* the file: :attr:`Constraint.kind`, :attr:`Constraint.keys`,
  :meth:`Constraint.from_table` (the only abstract method), which robots it
  applies to (:attr:`Constraint.robots`, :meth:`Constraint.check_problem`);
* the exact engine: :meth:`~Constraint.carriers` and
  :meth:`~Constraint.pinches` (the region's curves), :meth:`~Constraint.feasible`
  and :meth:`~Constraint.report` (the pointwise verdict and the ``check``
  record).  A kind without them is refused by the exact engine with a one-line
  message (:meth:`~Constraint.exact_limit`);
* the certified engine: :meth:`~Constraint.certified_rows` (its quantities and
  target rows, through the :class:`Rows` builder ``certify.models.build``
  passes), :meth:`~Constraint.verify_floor`, :meth:`~Constraint.limits` and
  :meth:`~Constraint.derived` (the verdict of each quantity), or the whole
  record (:meth:`~Constraint.verify_record`, from an :class:`Enclosures`
  view), and :meth:`~Constraint.refine_paving` for a test ``pave``'s main
  pass cannot express;
* the fast paths (the region's filter on long workspaces, ``check``'s worst
  pieces, ``choose``'s and ``tightest``'s numpy passes):
  :meth:`~Constraint.fast_tests`, the kind's tests in the shapes of
  :mod:`gough_design.constraints.fast`; a kind without them is evaluated
  on every piece;
* ``tightest``: :attr:`~Constraint.tight_sides`, :meth:`~Constraint.with_bound`,
  :meth:`~Constraint.remainder`;
* presentation: :meth:`~Constraint.label` (plots), :meth:`~Constraint.row`
  (the ``check`` table) and :meth:`~Constraint.bounds_record` (the bounds as
  ``check`` and ``verify`` both report them).
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple, Protocol, Self, TypeVar

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from ..answers import verdict
from ..errors import ProblemError, UnsupportedError
from ..problem import RobotKind
from ..vocabulary import Side, Verdict

if TYPE_CHECKING:
    from ..answers import CheckRecord, Pose
    from ..problem import Problem
    from ..spans import Carrier, Pinches
    from .fast import FastTest, Pieces

__all__ = ["REGISTRY", "Constraint", "Enclosures", "Limit", "Rows", "register"]


#: Every registered kind by its ``kind`` string.  Partial until the package has
#: imported all its modules (:func:`complete_registry`; reading
#: ``gough_design.constraints.KINDS`` does it).
REGISTRY: dict[str, type[Constraint]] = {}


def _nothing() -> None:
    """The default of :func:`complete_registry`."""


#: Import every kind's module, so that :data:`REGISTRY` holds them all (the package
#: ``gough_design.constraints`` sets it: this module cannot import the package).
complete_registry: Callable[[], None] = _nothing

_K = TypeVar("_K", bound="type[Constraint]")


def register(cls: _K) -> _K:
    """Class decorator: make ``cls`` the kind of its ``kind`` string.

    Raises
    ------
    TypeError
        Another class already has that ``kind``.
    """
    other = REGISTRY.get(cls.kind)
    if other is not None and other is not cls:
        raise TypeError(f"two constraint kinds {cls.kind!r}: {other.__name__}, {cls.__name__}")
    REGISTRY[cls.kind] = cls
    return cls


class Limit(NamedTuple):
    """One bounded quantity of a ``verify`` record and its bound.

    ``side`` is ``"max"`` (the quantity must be at most ``bound``) or
    ``"min"`` (at least ``bound``).
    """

    name: str
    side: Side
    bound: float

    def holds(self, lo: float, hi: float) -> bool | None:
        """Whether a value enclosed in ``[lo, hi]`` meets the bound: true, false or
        ``None`` (undecided: the bound lies in the enclosure).

        Examples
        --------
        >>> Limit("max_speed", "max", 1.0).holds(0.5, 0.9), Limit("m", "min", 1.0).holds(0.5, 2)
        (True, None)
        """
        if self.side == Side.MAX:
            return True if hi <= self.bound else (False if lo > self.bound else None)
        return True if lo >= self.bound else (False if hi < self.bound else None)


class BoundRow(NamedTuple):
    """One bound of a ``check`` record, as a designer reads it (``choose``'s report).

    ``ratio`` is the worst value over the bound, <= 1 when met (for a
    minimum: the bound over the value); ``leg`` (from 1) and ``pose`` say
    where the worst occurs, ``detail`` anything else (``velocity 2``).
    """

    quantity: str
    worst: float | None
    bound: float | None
    ratio: float
    leg: int | None = None
    pose: Any = None
    detail: str = ""


class Rows(Protocol):
    """What ``certify.models.build`` passes to :meth:`Constraint.certified_rows`.

    A target row is one function the certified engine maximises (see
    :mod:`gough_design.certify.models`): a *family* (``"speed"``,
    ``"twist"``, ``"length"``, ``"cos_base"``, ``"cos_platform"``,
    ``"s_stroke"``, ``"s_speed"``, ``"s_twist"``), a leg, a piece, a sign
    and thresholds; a *quantity* is the worst value the rows of one name
    report.  Most kinds need :meth:`quantity` and :meth:`each_pose` only.
    """

    #: The legs (from 0) whose rows are built.
    legs: Sequence[int]
    #: The robot's number of legs (a kind coupling legs pairs them among all).
    robot_legs: int
    #: Rows for ``pave`` (thresholds are the bounds, only bounded sides) or ``verify``.
    for_pave: bool
    #: Sliding robots: the rail direction of each leg; Gough robots: ``None``.
    rails: Array | None
    #: The key of the constraint in messages, ``constraint[j]``.
    where: str
    #: Number of pieces of the workspace (segments then boxes).
    piece_count: int
    #: The ``motion`` of a row whose velocity is its segment's path velocity.
    PATH: int

    def quantity(self, name: str, transform: str, share: float = 1.0) -> int:
        """A new reported quantity of this constraint: ``transform`` maps the
        maximum of its rows' objective onto the value (``"max"``, ``"min"``: the
        rows maximise ``-f``, ``"angle"``: ``arccos(-max)`` in degrees); with an
        explicit ``eps``, ``verify`` encloses it to ``share * eps``."""
        ...

    def each_pose(
        self, q: int, family: str, sign: float, thr: tuple[float, float], **extra: Any
    ) -> None:
        """One row per leg and piece for quantity ``q`` (``extra``: more columns, e.g. ``axis``)."""
        ...

    def add(self, n: int, **cols: Any) -> None:
        """``n`` rows, each column one value or an array of ``n`` (the raw form)."""
        ...

    def __len__(self) -> int:
        """The number of rows so far."""
        ...

    def family(self, name: str) -> int:
        """The index of a family, for a ``family`` column given as an array."""
        ...

    def path_velocity(self, piece: int, along_path: bool) -> Array | None:
        """The path velocity of a piece (with ``along_path``), or ``None``."""
        ...

    def path_twist(self, piece: int, along_path: bool) -> tuple[Array, Array] | None:
        """The path twist ``(v, omega_deg_s)`` of a piece (with ``along_path``), or ``None``."""
        ...

    def never_exceeds(self, V: Array, bound: float, rail: Array | None) -> bool:
        """Whether the joint speed of the translation ``V`` is at most ``bound`` everywhere."""
        ...

    def resting_piece(self) -> int:
        """The first segment with a speed (where a leg at rest is reported)."""
        ...

    def cos_enclosure(self, degrees: float) -> tuple[float, float]:
        """A rigorous enclosure ``(lo, hi)`` of the cosine of an angle in degrees."""
        ...


class Enclosures(Protocol):
    """What ``verify`` passes to :meth:`Constraint.verify_record`: one constraint's enclosures.

    Each quantity the constraint's rows report (:meth:`Rows.quantity`) is
    enclosed by the branch and bound; the values are the reported ones
    (``transform`` applied), rounded outward.
    """

    #: The constraint's reported quantities, in the order they were added.
    names: Sequence[str]

    def value(self, name: str) -> tuple[float, float]:
        """The enclosure ``(lo, hi)`` of a quantity."""
        ...

    def witness_value(self, name: str) -> tuple[float, float]:
        """The enclosure of the quantity's value at its witness pose."""
        ...

    def record(self, name: str) -> dict[str, Any]:
        """The quantity's JSON record: ``lower``, ``upper``, ``width``, ``unbounded``,
        ``converged``, ``witness`` (``leg``, ``pose``, angles, ``value``)."""
        ...

    def enclosure(self, lo: float, hi: float) -> dict[str, Any]:
        """``lower``, ``upper``, ``width``, ``unbounded`` of an interval (``None`` for infinite)."""
        ...

    def divided(self, name: str, divisor: float) -> tuple[float, float]:
        """A quantity's enclosure divided by ``divisor`` (> 0), rounded outward."""
        ...


def _either(names: Sequence[str]) -> str:
    quoted = [f'"{n}"' for n in names]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


class Constraint(abc.ABC):
    """A constraint kind: one class, the constraint's values and everything done with them.

    Subclasses are frozen dataclasses; ``kind`` and ``keys`` are class
    attributes.  Methods not overridden raise the one-line error of an
    engine that cannot handle the kind (see :meth:`exact_limit`).
    """

    #: The ``kind`` string of the file's ``[[constraint]]`` table.
    kind: ClassVar[str]
    #: The keys its table may have, ``"kind"`` included.
    keys: ClassVar[frozenset[str]]
    #: The robot kinds it is defined for.
    robots: ClassVar[frozenset[RobotKind]] = frozenset({RobotKind.GOUGH})
    #: Whether the certified contours draw the kind's region: it defines :meth:`slack`
    #: and its :meth:`certified_rows` for ``pave`` are ``f <= t`` at every pose (or it is
    #: a stroke).  ``certify.contour`` reads it; a new kind needs no edit there.
    contour: ClassVar[bool] = False
    #: The robot kinds on which the contour engine's subdivision draws it (with
    #: :attr:`contour`); a :attr:`closed_form` kind may be on any robot of :attr:`robots`.
    contour_robots: ClassVar[frozenset[RobotKind]] = frozenset({RobotKind.GOUGH})
    #: Whether the kind draws its own certified region (:meth:`closed_region`) instead
    #: of the contour engine's subdivision; such a kind may be on any robot of :attr:`robots`.
    closed_form: ClassVar[bool] = False
    #: Whether ``choose`` draws a :attr:`closed_form` kind's region (else it checks the
    #: kind at each node, as the kinds no region draws): false where the region is too
    #: slow at ``choose``'s tolerance (``conditioning``).
    drawn_in_choose: ClassVar[bool] = True
    #: The order :func:`~gough_design.certify.contour.contour_region` draws the
    #: :attr:`closed_form` kinds in (the cheapest first): each later kind is drawn only
    #: where the region so far leaves designs (its ``mask``).
    region_cost: ClassVar[int] = 0
    #: The robot kinds whose exact verdict (:meth:`feasible`) the kind gives.
    exact_robots: ClassVar[frozenset[RobotKind]] = frozenset({RobotKind.GOUGH})
    #: Whether the class overrides :meth:`refine_paving` (set for every subclass):
    #: ``pave`` calls only those, without importing this module.
    refines_paving: ClassVar[bool] = False
    #: Whether the class overrides :meth:`fast_tests` (set for every subclass): the fast
    #: paths take a problem only when every constraint's kind does.
    has_fast_tests: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.refines_paving = cls.refine_paving is not Constraint.refine_paving
        cls.has_fast_tests = cls.fast_tests is not Constraint.fast_tests

    # --- the file ----------------------------------------------------------------

    @classmethod
    @abc.abstractmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Self:
        """The constraint of one ``[[constraint]]`` table.

        Parameters
        ----------
        table : mapping
            The parsed table; its keys are already checked against :attr:`keys`.
        where : str
            Its key in messages, ``constraint[j]``.
        legs : int
            The robot's number of legs.

        Raises
        ------
        ProblemError
            Named after the file's key: check shapes and types with
            :mod:`gough_design.tables`, build with ``tables.build`` (which
            re-keys the dataclass's own value errors).
        """

    def check_problem(self, problem: Problem, where: str) -> None:
        """Refuse a problem the constraint is not defined for (``where``: ``constraint[j]``).

        The default checks the robot's kind against :attr:`robots`; a kind
        adds its own conditions (calling this one).
        """
        robot = problem.robot.kind
        if robot in self.robots:
            return
        if self.robots == frozenset({RobotKind.SLIDING}):
            raise ProblemError(f"{where}.kind", f'"{self.kind}" is only for kind = "sliding"')
        complete_registry()
        fits = [k for k, cls in REGISTRY.items() if robot in cls.robots]
        use = f"; use {_either(fits)}" if fits else ""
        raise ProblemError(
            f"{where}.kind", f"{self.kind!r} is not defined for a {robot.value} robot{use}"
        )

    def rotation_rate(self, problem: Problem) -> tuple[str, str] | None:
        """The rotation rate this constraint checks on ``problem``: (key, what turns), or None.

        See :attr:`gough_design.problem.Problem.rotation_rate`; the default: none.
        """
        return None

    def path_turn(self, problem: Problem) -> tuple[str, str] | None:
        """A rotation rate of the path itself (segments that turn) this constraint checks.

        (key, what turns), or None; a part of :meth:`rotation_rate`.  Such a
        constraint's region is drawn by certified contours, not conics
        (:func:`gough_design.certify.contour.contour_kinds`).
        """
        return None

    def slack(self, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
        """The exact pointwise slack of ``leg`` at designs (N,): positive where violated.

        What the certified contours root-find along their sample lines; a
        kind they draw defines it (``leg_stroke``, ``leg_velocity``).
        """
        raise NotImplementedError(f"{self.kind!r} has no pointwise slack")

    def closed_region(
        self,
        problem: Problem,
        legs: Sequence[int],
        bounds: tuple[float, float, float, float],
        tolerance: float,
        progress: Any = None,
        mask: Any = None,
    ) -> Any:
        """The kind's certified region over ``bounds`` for ``legs`` (a shapely geometry),
        for a kind with :attr:`closed_form`: the contour engine's promise.
        ``progress``: ``progress(share, text)`` or ``None`` (a kind may ignore it).
        ``mask``: a shapely geometry or ``None``; the caller intersects the answer with
        it, so designs farther than ``tolerance`` from it may be judged either way (a
        kind may ignore it)."""
        raise UnsupportedError(f"constraint kind {self.kind!r}: no closed-form region")

    def finest_tolerance(self, problem: Problem) -> float | None:
        """The finest tolerance (plane units) the kind's region is drawn at on
        ``problem``, or ``None`` (any).  A region asked without a tolerance is drawn at
        the coarsest of the default and these; one asked finer is refused by
        :meth:`closed_region` in one line."""
        del problem
        return None

    # --- the exact engine --------------------------------------------------------

    def exact_limit(self, drawing: bool = True) -> tuple[str, str] | None:
        """Why the exact engine cannot take this constraint: (key, reason), or ``None``.

        ``drawing``: for a region (curves needed), else for ``check`` (the
        pointwise worst case only).  The default tells from which methods the
        class overrides.
        """
        cls = type(self)
        if drawing and cls.carriers is Constraint.carriers:
            return "kind", f"{self.kind!r} has no exact region"
        if cls.report is Constraint.report or cls.feasible is Constraint.feasible:
            return "kind", f"{self.kind!r} has no exact worst case"
        return None

    def carriers(self, problem: Problem, legs: Sequence[int]) -> list[list[Carrier]]:
        """Curves containing the boundary of the kind's correct region, per leg.

        Curves of the design plane (3x3 conics) that contain the boundary of
        the kind's correct region for each leg over the whole workspace,
        each with the :class:`~gough_design.spans.Span` of designs where it
        can carry that boundary (``None``: anywhere).  Extra curves are
        harmless (they only split faces); a missing one is a bug.  All legs
        at once: the numpy work is done in one batch.
        """
        raise UnsupportedError(f"constraint kind {self.kind!r}: no exact region")

    def pinches(self, problem: Problem, legs: Sequence[int]) -> list[Pinches]:
        """Pinch points per leg: ``(points (k, 2), separator directions (k, 2))``.

        Where two carriers touch and the verdict changes across a third
        curve through the point, with that curve's direction there (see
        :func:`~gough_design.constraints.cosine.cos_pinches`).  Default: none.
        """
        return [(np.zeros((0, 2)), np.zeros((0, 2))) for _ in legs]

    def feasible(self, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
        """The exact pointwise verdict of leg ``leg`` (from 0) at designs (N,)."""
        raise UnsupportedError(f"constraint kind {self.kind!r}: no exact worst case")

    def report(self, problem: Problem, R1: Array, r1: Array) -> CheckRecord:
        """The ``check`` record at one design, ``R1[leg]``, ``r1[leg]`` (one per leg).

        Ends with :meth:`bounds_record`'s keys.
        """
        raise UnsupportedError(f"constraint kind {self.kind!r}: no exact worst case")

    # --- the certified engine ----------------------------------------------------

    def certified_rows(self, rows: Rows) -> None:
        """Add the constraint's quantities and target rows (see :class:`Rows`).

        For ``verify`` every reported quantity gets its rows; for ``pave``
        (``rows.for_pave``) only the bounded sides, with the bounds as
        thresholds.
        """
        raise UnsupportedError(f"{rows.where}.kind: {self.kind!r} has no certified enclosure")

    def refine_paving(
        self,
        problem: Problem,
        key: int | None,
        boxes: Array,
        classes: NDArray[np.int8],
        eps: float,
        report: Callable[[float, str], None],
        stats: dict[str, Any],
    ) -> tuple[Array, NDArray[np.int8]]:
        """Refine one design plane's paving after ``pave``'s main pass.

        For a kind whose test is not ``f(design, pose) <= threshold`` at
        every pose (its :meth:`certified_rows` add nothing for ``pave``).
        ``boxes`` (n, 4) ``[R1 lo, r1 lo, R1 hi, r1 hi]`` and ``classes``
        (``certify.pave`` ``INNER``, ``BOUNDARY``, ``OUTER``) are the paving of
        plane ``key`` by the other constraints; return the refined pair,
        outer boxes kept outer.  ``report(share, text)``: progress of this
        refinement, share from 0 to 1.  Only overriding kinds are called.
        """
        return boxes, classes

    def certified_record(
        self, problem: Problem, R1: Array, r1: Array, eps: float | None
    ) -> dict[str, Any] | None:
        """The whole ``verify`` record, for a kind whose enclosures are not target rows.

        ``R1``, ``r1``: the design, one per leg; ``eps``: the explicit width,
        if any.  Default ``None``: :meth:`verify_record` makes the record.
        """
        return None

    def verify_floor(self, name: str, problem: Problem, r1: Array, size: float) -> float:
        """Magnitude below which quantity ``name``'s default tolerance is absolute.

        ``size`` is the natural length scale (robot and workspace).  Default:
        a thousandth of it.
        """
        return 1e-3 * size

    def limits(self, reported: Collection[str]) -> list[Limit]:
        """The bounded quantities among those ``reported`` and their bounds (``verify``)."""
        return []

    def derived(self, reported: Collection[str]) -> dict[str, tuple[str, float]]:
        """Quantities ``verify`` derives from another: ``name -> (source, divisor)``.

        The derived enclosure is the source's divided by ``divisor``, rounded
        outward.  Default: none.
        """
        return {}

    def verify_record(self, found: Enclosures) -> dict[str, Any]:
        """The ``verify`` record: the enclosures, the bounds and the verdicts.

        Default: every quantity's record (:meth:`Enclosures.record`), then
        :meth:`bounds_record`, then the :meth:`derived` quantities; each of
        :meth:`limits` gets its own ``verdict``, and the constraint is
        infeasible if any is, else undecided if any is, else feasible
        (``verdict`` and ``ok``: true, false or null).  A kind whose verdict
        is not one bound per quantity (a difference of two, say) overrides it.
        """
        rec: dict[str, Any] = {"kind": self.kind}
        for name in found.names:
            rec[name] = found.record(name)
        ok: dict[str, bool | None] = {}
        for limit in self.limits(found.names):
            ok[limit.name] = limit.holds(*found.value(limit.name))
        rec.update(self.bounds_record())
        for name, (source, divisor) in self.derived(found.names).items():
            rec[name] = found.enclosure(*found.divided(source, divisor))
        for name, v in ok.items():
            if "witness" in rec[name]:
                rec[name]["verdict"] = verdict(v)
        overall = Verdict.all_of(verdict(v) for v in ok.values())
        rec["verdict"] = overall
        rec["ok"] = overall.ok
        return rec

    def bound_rows(self, record: Mapping[str, Any]) -> list[BoundRow]:
        """One :class:`BoundRow` per bound of this kind's ``check`` record.

        Default: one row from the record's ``ratio`` (or ``max_ratio``), the
        kind's name as the quantity; a kind without either must override it.
        """
        for key in ("ratio", "max_ratio"):
            if key in record:
                leg = record.get("leg")
                return [BoundRow(self.label(), None, None, float(record[key]), leg)]
        raise UnsupportedError(f"{self.kind!r}: its check record gives no 'ratio' to its bound")

    def ratio(self, record: Mapping[str, Any]) -> float:
        """The worst ratio to a bound of a ``check`` record (<= 1: every bound met)."""
        return max(row.ratio for row in self.bound_rows(record))

    def bounds_record(self) -> dict[str, Any]:
        """The constraint's bounds as ``check`` and ``verify`` report them (same keys)."""
        return {}

    # --- the fast paths ----------------------------------------------------------

    def fast_tests(self, leg: int, pieces: Pieces) -> list[FastTest]:
        """The constraint on leg ``leg`` (from 0) as tests of closed-form shapes.

        The constraint holds at a design iff every test holds at every point
        of every piece (:mod:`gough_design.constraints.fast`); every quantity
        the kind's ``check`` record reports is one test (a velocity that can
        never exceed its bound too: the fast paths drop what cannot bind).
        ``pieces``: the workspace's pieces as arrays (per-piece axes and path
        velocities come from them).  The engines' verdicts stay the kind's
        own (:meth:`feasible`, :meth:`report`); the tests must give the same.

        Default: none, and :attr:`has_fast_tests` false: no fast path, every
        piece goes to the exact engine and ``choose`` reads :meth:`report`.
        """
        return []

    def spread_bounds(self, problem: Problem) -> Array | None:
        """Per leg (legs,), the bound on the spread of the leg's length over the
        workspace (longest minus shortest) if that is the whole constraint, else
        ``None`` (default).  ``choose`` then judges it from its nodes' exact
        shortest and longest lengths (:mod:`gough_design.pruned`) instead of
        the kind's own verdicts."""
        return None

    # --- tightening (``tightest``) ------------------------------------------------

    #: The bounds ``tightest`` can tighten (``"max"``, ``"min"``), the default first; empty:
    #: ``tightest`` does not handle the kind.
    tight_sides: ClassVar[tuple[str, ...]] = ()
    #: The largest value a tightened bound may take (180 degrees for an angle).
    largest_bound: ClassVar[float] = math.inf

    def default_side(self) -> str:
        """The bound ``tightest`` tightens when none is asked for."""
        return self.tight_sides[0] if self.tight_sides else "max"

    def with_bound(self, side: str, t: float) -> Constraint:
        """The constraint with bound ``side`` set so that a worst value ``g <= t`` is allowed.

        For a minimum, ``g`` is minus the quantity (``tightest`` minimises
        ``g``): the bound is ``-t``.
        """
        raise UnsupportedError(f"tightest does not handle {self.kind!r}")

    def remainder(self, side: str) -> Constraint | None:
        """What stays of the constraint while bound ``side`` is tightened (``None``: nothing)."""
        return None

    # --- presentation ------------------------------------------------------------

    def label(self) -> str:
        """A short legend label, in the problem file's words."""
        return self.kind.replace("_", " ")

    def row(
        self,
        record: Mapping[str, Any],
        number: Callable[[float], str],
        pose: Callable[[Pose | None], str],
    ) -> tuple[str, str, str]:
        """(worst value, leg, pose) of a ``check`` record in words, for the ``check`` table.

        ``number`` and ``pose`` format a number and a pose record.  Default:
        the record's numbers as they are, its ``leg`` and ``pose`` if any.
        """
        numbers = [
            f"{k} {number(v)}" for k, v in record.items() if isinstance(v, float) and k != "ok"
        ]
        return ", ".join(numbers), str(record.get("leg", "")), pose(record.get("pose"))
