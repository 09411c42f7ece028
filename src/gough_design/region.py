"""The correct region: curves -> arrangement -> classified faces -> region.

Why an arrangement rather than the seed's chain of booleans
-----------------------------------------------------------
Every constraint's worst case is a continuous function of the design whose
level set lies on known conics (ends of segments, interior critical points,
box edges and faces).  So the boundary of the whole design region lies on the
union of those curves, and the feasibility of the design is constant on each
face of their arrangement.  We draw every curve once (shared conics are
de-duplicated, so consecutive segments and legs on common circles leave no
slivers), node them with the rectangle, and decide each face by the exact
closed-form worst case at one interior point.  The seed's ``Z_n`` regions
(where the critical lambda lies in [0, 1]) are never needed: their edges are
not part of the boundary.  An edge's interior curve is only drawn where its
extreme lies on the edge, and a box face's moved plane only where ``A'``
projects into the face (:func:`_cut`); they run on past those points to
cross the separators there.

The error is in plane units.  Every sampled vertex lies on a true curve and
every chord is within ``CHORD`` (0.3) of the tolerance of it (checked at the
chord's middle parameter); the crossings that noding adds lie on chords, and
corners sharper than 150 degrees are moved onto the exact crossing of their
two curves (or of their curve and the rectangle's side).  Faces are
judged at a point at least twice the tolerance inside them where they have
one, thinner ones at a point clear of every curve (see ``_thin_verdicts``),
and pinch points (where two carriers touch) get a separator.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from functools import partial

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from ._types import Array, Mask
from .conics import CurveSet, distinct, newton_crossings
from .errors import ProblemError
from .problem import Problem
from .progress import Progress
from .progress import part as part_of
from .relevance import at_design, region_of

# Their home is scope.py, which needs no shapely: ``check`` asks require_exact.
from .scope import contour_constraints, require_exact
from .spans import Carrier, Span, span_params

__all__ = [
    "DEFAULT_RELATIVE_TOLERANCE",
    "default_tolerance",
    "raised_default",
    "Region",
    "correct_region",
    "design_curves",
    "feasible",
    "contour_constraints",
    "region_method",
    "region_of_plane",
    "require_exact",
    "resolve_tolerance",
    "sliver_width",
    "working_tolerance",
]


# Up to this many curves a step on average, later steps are drawn in one batch.
_SMALL_STEP = 24

#: Largest distance between a chord and its arc, as a share of the tolerance.
#: Well below 1: a corner where two chords cross at an angle theta lies up to
#: ``CHORD / sin(theta / 2)`` tolerances from the curves' crossing (corners
#: sharper than ``_SHARP_DEG`` are moved onto it), and a face thinner than two
#: chord errors between nearly parallel curves may be judged on the wrong
#: side of one; 0.3 keeps both within the tolerance.
CHORD = 0.3

#: Default tolerance, as a share of the rectangle's diagonal.
DEFAULT_RELATIVE_TOLERANCE = 1e-6
#: Finest tolerance accepted, as a share of the plane's size (see resolve_tolerance).
FINEST_RELATIVE_TOLERANCE = 1e-9
#: Coarsest tolerance the region is drawn at, as a share of the rectangle's short side.
COARSEST_RELATIVE_TOLERANCE = 1e-3


def region_method(problem: Problem) -> str:
    """How a region of ``problem`` is found: ``"conics"``, ``"certified contour"``, or
    ``"conics + certified contour"`` (a mixed problem: the two intersected)."""
    drawn = contour_constraints(problem)
    if not drawn:
        return "conics"
    return (
        "certified contour"
        if len(drawn) == len(problem.constraints)
        else ("conics + certified contour")
    )


def plane_size(problem: Problem) -> float:
    """The plane's size: the larger of its diagonal and its largest coordinate."""
    return max(problem.plane.diagonal, *(abs(b) for b in problem.plane.bounds))


def resolve_tolerance(problem: Problem, tolerance: float | None) -> float:
    """The tolerance in plane units (default: 1e-6 of the diagonal).

    Raises
    ------
    ProblemError
        (a ``ValueError``) for a tolerance that is not a positive number, or
        finer than :data:`FINEST_RELATIVE_TOLERANCE` of the plane's size
        (:func:`plane_size`): in double precision (16 digits) two curves
        that touch cross somewhere within ``sqrt(2.2e-16) ~ 1.5e-8`` of the
        size, and the drawing's vertices grow as one over the square root of
        the tolerance, so finer answers cannot be kept to their promise.
        Any coarser tolerance is honoured (see :func:`working_tolerance`).
    """
    if tolerance is None:
        return default_tolerance(problem)
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
        raise ProblemError("tolerance", f"must be a positive number, got {tolerance!r}")
    finest = FINEST_RELATIVE_TOLERANCE * plane_size(problem)
    if tolerance < finest:
        raise ProblemError(
            "tolerance",
            f"{tolerance:g} is finer than double precision can honour on this plane: "
            f"at least {finest:.3g} ({FINEST_RELATIVE_TOLERANCE:g} of the larger of its "
            "diagonal and its largest coordinate)",
        )
    return float(tolerance)


def default_tolerance(problem: Problem) -> float:
    """The tolerance of a region asked without one: 1e-6 of the diagonal, or the
    coarsest of the constraints' finest tolerances where that is coarser
    (:meth:`~gough_design.constraints.kind.Constraint.finest_tolerance`: the leg
    clearance on boxes of poses).  :func:`raised_default` says why.

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> default_tolerance(demo_problem()) == 1e-6 * demo_problem().plane.diagonal
    True
    """
    raised = _raised(problem)
    base = DEFAULT_RELATIVE_TOLERANCE * problem.plane.diagonal
    return max(base, raised[0]) if raised is not None else base


def _raised(problem: Problem) -> tuple[float, int] | None:
    """The coarsest finest tolerance of the constraints and its constraint (from 1)."""
    floors = [
        (t, j + 1)
        for j, c in enumerate(problem.constraints)
        if (t := c.finest_tolerance(problem)) is not None
    ]
    return max(floors) if floors else None


def raised_default(problem: Problem) -> str | None:
    """A note where :func:`default_tolerance` is coarser than 1e-6 of the diagonal
    (the command line prints it when no ``--tolerance`` was given), else ``None``."""
    raised = _raised(problem)
    base = DEFAULT_RELATIVE_TOLERANCE * problem.plane.diagonal
    if raised is None or raised[0] <= base:
        return None
    t, j = raised
    kind = problem.constraints[j - 1].kind
    return (
        f"drawn at a tolerance of {t:.3g}, the finest constraint {j} ({kind}) takes on this "
        f"workspace (the default, {DEFAULT_RELATIVE_TOLERANCE:g} of the diagonal, is finer); "
        "--tolerance sets it"
    )


def working_tolerance(problem: Problem, tolerance: float) -> float:
    """The tolerance the region is drawn and judged at: at most 1e-3 of the short side.

    A coarse tolerance makes chords, separators and the points where faces
    are judged coarse with it: beyond a small share of the rectangle, chords
    cut across features and corners move onto the wrong crossings; and the
    sliver rule (parts narrower than the tolerance are left out) would drop
    every part of an elongated rectangle whose width is near the tolerance.
    So the cap is 1e-3 of the rectangle's shorter side (but not below 1e-6
    of its diagonal, the default, for rectangles more elongated than 1000 to
    one).  Drawing finer than asked keeps the promise (the boundary within
    ``tolerance``) at little cost.
    """
    x0, y0, x1, y1 = problem.plane.bounds
    diagonal = problem.plane.diagonal
    short = max(min(x1 - x0, y1 - y0), COARSEST_RELATIVE_TOLERANCE * diagonal)
    return min(tolerance, COARSEST_RELATIVE_TOLERANCE * short)


def design_curves(problem: Problem, legs: Iterable[int]) -> list[Array]:
    """Distinct conics whose union holds the boundary of the legs' region."""
    legs = list(legs)
    drawn = contour_constraints(problem)  # no conics: certified contours
    curves = [
        Q
        for j, c in enumerate(problem.constraints)
        if j not in drawn
        for group in c.carriers(problem, legs)
        for Q, _ in group
    ]
    return list(distinct(curves)[0])


def feasible(problem: Problem, legs: Iterable[int], R1: Array, r1: Array) -> NDArray[np.bool_]:
    """Exact pointwise verdict at designs: every constraint, for the given legs.

    Examples
    --------
    >>> import numpy as np
    >>> from gough_design import demo_problem
    >>> feasible(demo_problem(), range(6), np.array([0.1, 1.9]), np.array([0.1, 0.1])).tolist()
    [False, True]
    """
    R1 = np.asarray(R1, float)
    r1 = np.asarray(r1, float)
    ok = np.ones(R1.shape, bool)
    for leg in legs:
        for c in problem.constraints:
            if not ok.any():
                return ok
            ok &= c.feasible(problem, leg, R1, r1)
    return ok


class _Curves:
    """Polylines of a design plane's conics, each conic drawn once and reused.

    All conics of the plane are cut into pieces and drawn coarsely together
    (:class:`~gough_design.conics.CurveSet`); each is drawn finely when a
    step first needs it, near the region of that step.  The region only
    shrinks, so a conic drawn for a larger region still covers a later,
    smaller one; reusing it keeps shared curves bit-identical and leaves no
    slivers.
    """

    def __init__(
        self, groups: Sequence[Sequence[Carrier]], tolerance: float, rectangle: BaseGeometry
    ) -> None:
        self.rectangle = rectangle
        #: How far cut curves run past their span (a separator's half length).
        self.reach = _reach(rectangle, tolerance)
        flat = [carrier for group in groups for carrier in group]
        self.conics, index = distinct([Q for Q, _ in flat])
        bounds = np.cumsum([0] + [len(group) for group in groups])
        self._groups: list[list[int]] = [
            list(dict.fromkeys(int(i) for i in index[a:b] if i >= 0))
            for a, b in zip(bounds[:-1], bounds[1:], strict=True)
        ]
        # Where each conic can carry a boundary: None anywhere, or the spans of
        # its edges, any of which keeps a part.
        self._spans: list[list[Span] | None] = [[] for _ in self.conics]
        for i, (_, span) in zip(index, flat, strict=True):
            if i < 0:
                continue
            spans = self._spans[i]
            if span is None:
                self._spans[i] = None
            elif spans is not None:
                spans.append(span)
        # Every span's rows, conic by conic: the table behind ``_keep``.
        self._rows, self._row_entry, self._row_start, self._row_count = _span_table(self._spans)
        # CurveSet keeps chords within 0.8 of the tolerance it is given.
        self._set = CurveSet(self.conics, rectangle.bounds, tolerance * CHORD / 0.8)
        self._drawn: dict[int, list[Array]] = {}
        #: Whether the steps have few curves each (see ``plane_region``).
        self.small = bool(self._groups) and np.mean([len(g) for g in self._groups]) <= _SMALL_STEP

    def reorder(self, order: Sequence[int]) -> None:
        """Renumber the groups: group ``i`` becomes the old group ``order[i]``."""
        self._groups = [self._groups[i] for i in order]

    def prefetch(self, groups: Iterable[int], region: BaseGeometry) -> None:
        """Draw the conics of several later groups near ``region`` in one batch."""
        new = sorted({i for g in groups for i in self._groups[g] if i not in self._drawn})
        self._draw(new, region)

    def of(self, group: int, region: BaseGeometry) -> list[Array]:
        """Polylines of group ``group``'s conics wherever they cross ``region``."""
        members = self._groups[group]
        self._draw([i for i in members if i not in self._drawn], region)
        return [line for i in members for line in self._drawn[i]]

    def conics_of(self, group: int) -> Array:
        """The distinct conics of group ``group``, (k, 3, 3)."""
        out: Array = self.conics[self._groups[group]]
        return out

    def _draw(self, new: list[int], region: BaseGeometry) -> None:
        if not new:
            return
        within = None if region.equals(self.rectangle) else region
        owner: list[int] = []  # the conic of each polyline of a curve with spans
        flat: list[Array] = []
        for i, lines in zip(new, self._set.polylines(new, within, self._keep), strict=True):
            if self._spans[i] is None:
                self._drawn[i] = lines
            else:
                self._drawn[i] = []
                owner += [i] * len(lines)
                flat += lines
        if flat:
            line, row = self._rows_of(np.array(owner))
            rows = (line, self._rows[row], self._row_entry[row])
            for i, parts in zip(owner, _cut(flat, rows, self.reach), strict=True):
                self._drawn[i] += parts

    def _rows_of(self, conic: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """For items of the given conics: (item, row) for every span row of each item's conic."""
        count = self._row_count[conic]
        item = np.repeat(np.arange(len(conic)), count)
        row = np.repeat(self._row_start[conic], count) + (
            np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        )
        return item, row

    def _keep(self, conic: NDArray[np.intp], P0: Array, P1: Array, deviation: float) -> Mask:
        """Coarse chords of curves with spans that may hold a part :func:`_cut` keeps.

        A chord is dropped when, on every span of its curve, some row's lambda
        stays out of [0, 1] along the whole arc, with room for ``_cut``'s
        reach: lambda is affine along the curve, so along the arc it lies
        within its values at the chord's ends, widened by its slope times the
        reach, plus (for a foot, whose curve may be an arc) its gradient
        times the arc's deviation from the chord.  A cosine's interior curve
        is a pair of lines, drawn exactly.
        """
        keep = np.ones(len(conic), bool)
        item, row = self._rows_of(conic)
        if not item.size:
            return keep
        R = self._rows[row]
        lam0 = span_params(R, P0[item, 0], P0[item, 1])
        lam1 = span_params(R, P1[item, 0], P1[item, 1])
        length = np.hypot(*(P1 - P0)[item].T)
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = np.where(length > 0, np.abs(lam1 - lam0) / length, 0.0)
        d, u, w = R[:, 4:7], R[:, 10:13], R[:, 13:16]
        dd = np.einsum("ij,ij->i", d, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            grad = np.where(
                (R[:, 0] == 0) & (dd > 0),
                np.hypot(np.einsum("ij,ij->i", u, d), np.einsum("ij,ij->i", w, d)) / dd,
                0.0,
            )
        pad = slope * self.reach + grad * deviation
        ok = (np.maximum(lam0, lam1) + pad >= -1e-9) & (np.minimum(lam0, lam1) - pad <= 1 + 1e-9)
        # All rows of an entry (a span) must pass; any entry keeps the chord.
        key = item * (self._row_entry.max() + 1) + self._row_entry[row]
        starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        entry_ok = np.logical_and.reduceat(ok, starts)
        entry_item = item[starts]
        first = np.flatnonzero(np.r_[True, entry_item[1:] != entry_item[:-1]])
        keep[entry_item[first]] = np.logical_or.reduceat(entry_ok, first)
        return keep


def _span_table(
    spans: Sequence[list[Span] | None],
) -> tuple[Array, NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """Rows of every conic's spans, stacked: rows, entry of each row, start and count per conic."""
    rows: list[Array] = []
    entry: list[NDArray[np.intp]] = []
    count = np.zeros(len(spans), np.intp)
    for i, conic_spans in enumerate(spans):
        for e, span in enumerate(conic_spans or []):
            rows.append(span.rows)
            entry.append(np.full(len(span.rows), e, np.intp))
            count[i] += len(span.rows)
    start = np.r_[0, np.cumsum(count)[:-1]].astype(np.intp)
    if not rows:
        return np.zeros((0, 16)), np.zeros(0, np.intp), start, count
    return np.concatenate(rows), np.concatenate(entry), start, count


def _cut(
    lines: Sequence[Array],
    rows: tuple[NDArray[np.intp], Array, NDArray[np.intp]],
    reach: float,
) -> list[list[Array]]:
    """The parts of edge and face curves' polylines where they can carry a boundary.

    ``rows`` are the span rows of the polylines' curves: the polyline of each
    row, the row (see :class:`~gough_design.spans.Span`) and its
    span, numbered within the curve, rows of a polyline in order.  Any span
    keeps a part; a span holds where all its rows do.  A span's lambdas
    are affine in the design along these curves (on a cosine's interior
    curve lambda is the projection of ``A'`` onto the edge along a fixed
    direction; a foot's is affine everywhere), so each chord is cut exactly
    where they leave [0, 1] when the chord is straight, and within the
    tolerance on arcs.  Each kept part runs on by ``reach`` past that point,
    the pinch point, and so crosses the separator there (see
    :class:`~gough_design.spans.Span`).  Returns, per polyline,
    its kept parts.
    """
    if not lines:
        return []
    sizes = np.array([len(line) for line in lines])
    V = np.concatenate(lines)
    vstart = np.r_[0, np.cumsum(sizes)[:-1]]
    cstart = vstart - np.arange(len(lines))  # chord g of line k is vertex g + k
    nchords = int((sizes - 1).sum())
    # One block per row: the vertices of its polyline.
    owner, data, span = rows
    # Each (polyline, span) pair, numbered in order: the blocks of its rows.
    entry = np.cumsum(np.r_[True, (owner[1:] != owner[:-1]) | (span[1:] != span[:-1])]) - 1
    line_of = np.repeat(np.arange(len(lines)), sizes - 1)
    n = sizes[owner]
    elem_block = np.repeat(np.arange(len(owner)), n)
    within = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    vert = vstart[owner][elem_block] + within
    lam = span_params(data[elem_block], V[vert, 0], V[vert, 1], undefined=np.nan)
    chord = within < n[elem_block] - 1  # elements that start a chord
    a = lam[:-1][chord[:-1]]
    b = lam[1:][chord[:-1]]
    undefined = np.isnan(a) | np.isnan(b)
    if undefined.any():
        # lambda is undefined at a vertex where a cosine's interior line pair
        # crosses (A' on the edge's line), yet affine along each line with a
        # finite limit there: the vertex's value comes from the chord's
        # inside, else a part cut by a guess of 0.5 may miss its span (the
        # crossing is at the workspace's scale, the chords at the plane's).
        k = np.flatnonzero(undefined)
        v0 = vert[:-1][chord[:-1]][k]
        rows_k = data[elem_block][:-1][chord[:-1]][k]
        P = V[v0][None] + np.array([1 / 3, 2 / 3])[:, None, None] * (V[v0 + 1] - V[v0])[None]
        l1, l2 = (span_params(rows_k, P[i, :, 0], P[i, :, 1], undefined=np.nan) for i in (0, 1))
        a[k] = np.where(np.isnan(a[k]), 2 * l1 - l2, a[k])
        b[k] = np.where(np.isnan(b[k]), 2 * l2 - l1, b[k])
        # Undefined along the whole chord: kept, as span_params keeps it.
        a = np.where(np.isnan(a), 0.5, a)
        b = np.where(np.isnan(b), 0.5, b)
    dp = b - a
    g = (cstart[owner][elem_block] + within)[:-1][chord[:-1]]  # global chord index
    eid = entry[elem_block][:-1][chord[:-1]]
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = -a / dp, (1 - a) / dp
    flat = dp == 0
    inside = (a >= 0) & (a <= 1)
    lo = np.where(flat, np.where(inside, 0.0, np.inf), np.minimum(ta, tb))
    hi = np.where(flat, np.where(inside, 1.0, -np.inf), np.maximum(ta, tb))
    # All rows of a span: intersect their intervals, per (span, chord).
    key = eid * nchords + g
    ukey, slot = np.unique(key, return_inverse=True)
    LO = np.full(len(ukey), -np.inf)
    HI = np.full(len(ukey), np.inf)
    np.maximum.at(LO, slot, lo)
    np.minimum.at(HI, slot, hi)
    gk = ukey % nchords
    v0 = gk + line_of[gk]
    seg = np.hypot(*(V[v0 + 1] - V[v0]).T)
    with np.errstate(divide="ignore", invalid="ignore"):
        grow = np.where(seg > 0, reach / seg, np.inf)
    LO, HI = np.clip(LO - grow, 0, 1), np.clip(HI + grow, 0, 1)
    hit = LO < HI
    # Any span: the hull of their kept intervals, per chord.
    t0 = np.ones(nchords)
    t1 = np.zeros(nchords)
    np.minimum.at(t0, gk[hit], LO[hit])
    np.maximum.at(t1, gk[hit], HI[hit])
    kept = t0 < t1
    same = line_of[1:] == line_of[:-1]
    joined = same & kept[:-1] & kept[1:] & (t1[:-1] == 1) & (t0[1:] == 0)
    starts = np.flatnonzero(kept & ~np.r_[False, joined])
    ends = np.flatnonzero(kept & ~np.r_[joined, False])
    vs, ve = starts + line_of[starts], ends + line_of[ends]  # first vertex of each chord
    # A part that starts or ends at a vertex keeps that vertex bit for bit:
    # ``V[i] + 1 * (V[i + 1] - V[i])`` may miss ``V[i + 1]`` by an ulp, and a
    # neighbouring polyline of the same curve, which starts there, would not
    # meet it (polygonize then drops both as dangles and merges the faces on
    # either side).
    first = np.where(
        (t0[starts] == 0)[:, None], V[vs], V[vs] + t0[starts, None] * (V[vs + 1] - V[vs])
    )
    last = np.where(
        (t1[ends] == 1)[:, None], V[ve + 1], V[ve] + t1[ends, None] * (V[ve + 1] - V[ve])
    )
    out: list[list[Array]] = [[] for _ in lines]
    for k, i, j, p0, p1 in zip(line_of[starts], vs, ve, first, last, strict=True):
        out[k].append(np.vstack([p0, V[i + 1 : j + 1], p1]))
    return out


def _reach(region: BaseGeometry, tolerance: float) -> float:
    """Half the length of a separator: a thousandth of the diagonal, or 20 tolerances."""
    x0, y0, x1, y1 = region.bounds
    return max(1e-3 * math.hypot(x1 - x0, y1 - y0), 20 * tolerance)


def _separators(
    pinches: tuple[Array, Array], region: BaseGeometry, tolerance: float
) -> list[Array]:
    """Short segments through the pinch points of a constraint's carriers.

    At a pinch point two carriers touch and the verdict changes across a
    third curve through the point (see ``constraints.cosine.cos_pinches``).
    A segment along that curve's tangent, long enough to cross both carriers'
    polylines (which are within the tolerance of the point there), keeps the
    faces on either side apart; everything else is decided by the exact
    classification.  Only pinch points inside the region matter.
    """
    points, directions = pinches
    if not len(points):
        return []
    x0, y0, x1, y1 = region.bounds
    inside = (
        (points[:, 0] >= x0) & (points[:, 0] <= x1) & (points[:, 1] >= y0) & (points[:, 1] <= y1)
    )
    points, directions = points[inside], directions[inside]
    half = _reach(region, tolerance)
    # Those that miss the region are dropped with the curves (see _restrict).
    return list(np.stack([points - half * directions, points + half * directions], axis=1))


def _node(lines: NDArray[np.object_], tolerance: float) -> BaseGeometry:
    """Node line strings: split them at every crossing.

    GEOS's fast iterated noder can fail to converge where many curves meet
    at nearly one point (they do, at the pinch points of the carriers); then
    snap-rounding on a grid far below the tolerance is robust, and moves no
    vertex by more than a thousandth of it.
    """
    merged = shapely.multilinestrings(lines)
    try:
        return shapely.node(merged)
    except shapely.errors.GEOSException:
        return shapely.union_all(shapely.get_parts(merged), grid_size=tolerance * 1e-3)


def _restrict(
    region: BaseGeometry,
    lines: Sequence[Array],
    verdict: Callable[[Array, Array], NDArray[np.bool_]],
    tolerance: float,
    conics: Array | None = None,
) -> BaseGeometry:
    """The part of ``region`` where ``verdict`` holds, its boundary on ``lines``.

    ``lines`` hold every boundary of the verdict's set; the faces they cut
    ``region`` into are kept or dropped by the verdict at an interior point.
    ``conics`` (k, 3, 3), the curves ``lines`` draw, place that point in thin
    faces (see :func:`_clearest_points`).
    """
    shapely.prepare(region)
    if lines:
        coords = np.concatenate(lines)
        index = np.repeat(np.arange(len(lines)), [len(line) for line in lines])
        curves = shapely.linestrings(coords, indices=index)
        # The prepared region first: shapely uses a prepared geometry only as
        # the first argument (the predicate is symmetric).
        curves = curves[shapely.intersects(region, curves)]
    else:
        curves = np.array([], dtype=object)
    if len(curves) == 0:
        faces = np.asarray(shapely.get_parts(region), dtype=object)
    else:
        edges = shapely.get_parts(region.boundary)
        noded = _node(np.concatenate([curves, edges]), tolerance)
        faces = np.asarray(shapely.get_parts(shapely.polygonize([noded])), dtype=object)
    xy = shapely.get_coordinates(shapely.point_on_surface(faces))
    # GEOS may put the "interior" point of a zero-width sliver (between two
    # nearly equal curves) on its edge, outside the region: dropping the face
    # would leave a slit.  A face smaller than a tolerance square is judged
    # at its centroid, and dropped as outside only if both that and GEOS's
    # point are outside the region (a face in a thin hole of the region, a
    # long one on a large rectangle, must not be added back by a later
    # step's verdict).
    tiny = shapely.area(faces) <= tolerance**2
    tiny_in = np.zeros(len(faces), bool)
    if tiny.any():
        if len(curves):
            tiny_in[tiny] = shapely.contains_xy(region, xy[tiny, 0], xy[tiny, 1])
        xy[tiny] = shapely.get_coordinates(shapely.centroid(faces[tiny]))
    # A face's verdict is taken at one point, which is only reliable more than
    # the curves' error (the tolerance) from its edges: a long thin face
    # (between two curves that touch at one end) may be narrower than that
    # where GEOS puts its interior point.  Such faces are judged at the
    # interior point of the face shrunk by twice the tolerance, if any is left.
    points = shapely.points(xy)
    near = ~tiny & (shapely.distance(points, shapely.boundary(faces)) < 3 * tolerance)
    thin = np.zeros(len(faces), bool)
    if near.any():
        index = np.flatnonzero(near)
        core = shapely.buffer(faces[index], -2 * tolerance, quad_segs=1)
        keep = ~shapely.is_empty(core)
        xy[index[keep]] = shapely.get_coordinates(shapely.point_on_surface(core[keep]))
        thin[index[~keep]] = True
    if len(curves):
        # Polygonize also returns the faces between the curves and the outside.
        inside = shapely.contains_xy(region, xy[:, 0], xy[:, 1]) | tiny_in
        faces, xy, thin = faces[inside], xy[inside], thin[inside]
    ok = verdict(xy[:, 0], xy[:, 1])
    if conics is not None and len(conics) and thin.any():
        # Thinner than four tolerances everywhere: any point may lie between
        # a chord and its arc, where the verdict is the other side's.  Such a
        # face can be long (two curves nearly parallel over a large
        # rectangle) and reach far from the true boundary, so a wrong verdict
        # would move the boundary that far (see _thin_verdicts; after the
        # test above, which a point in a corner of the face could fail by
        # the noding's round-off).
        ok[thin] = _thin_verdicts(faces[thin], ok[thin], conics, verdict, tolerance)
    if ok.all():
        # Nothing to cut: the region as it was, without the noded vertices.
        return region
    return _as_multipolygon(faces[ok])


# Candidate points tried per thin face (see _clearest_points), at most.
_CANDIDATES = 256
# Work per chunk of clearance(): conics times points.
_CHUNK = 1 << 18


def clearance(conics: Array, x: Array, y: Array) -> Array:
    """A lower bound on each point's distance to the nearest of the conics, (k,).

    Along a step of length ``d`` from a point, ``q = x^T Q x`` changes by at
    most ``|grad q| d + |H| d^2 / 2`` (``H`` the Hessian, ``2 Q[:2, :2]``, of
    spectral norm ``|H|``); so the curve ``q = 0`` is no nearer than the
    root ``d = 2 |q| / (|grad q| + sqrt(|grad q|^2 + 2 |H| |q|))``.

    Examples
    --------
    >>> import numpy as np
    >>> circle = np.diag([1.0, 1.0, -1.0])[None]  # the unit circle: distances 1 and 2
    >>> clearance(circle, np.array([0.0, 3.0]), np.array([0.0, 0.0])).round(3).tolist()
    [1.0, 1.123]
    """
    out = np.full(len(x), np.inf)
    if not len(conics):
        return out
    H = 2 * np.linalg.norm(conics[:, :2, :2], ord=2, axis=(1, 2))[:, None]
    # Chunks of points: the work is (conics x points).
    step = max(1, _CHUNK // len(conics))
    for k in range(0, len(x), step):
        h = np.stack([x[k : k + step], y[k : k + step], np.ones(len(x[k : k + step]))])
        Qh = np.einsum("nij,jk->nik", conics, h)
        q = np.abs(np.einsum("ik,nik->nk", h, Qh))
        g = 2 * np.hypot(Qh[:, 0], Qh[:, 1])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            d = np.where(q > 0, 2 * q / (g + np.sqrt(g * g + 2 * H * q)), 0.0)
        out[k : k + step] = np.min(np.where(np.isnan(d), 0.0, d), axis=0)
    return out


def _thin_verdicts(
    faces: NDArray[np.object_],
    ok: NDArray[np.bool_],
    conics: Array,
    verdict: Callable[[Array, Array], NDArray[np.bool_]],
    tolerance: float,
) -> NDArray[np.bool_]:
    """Verdicts of thin faces (no point two tolerances inside), ``ok`` as judged so far.

    Candidates: the centres and side midpoints of each face's constrained
    Delaunay triangles (a thin face's triangles span its width, so the
    midpoints of their inner sides run along its middle), at most
    ``_CANDIDATES`` per face.  A candidate farther from every curve than a
    chord can be from its arc (``CHORD``, by :func:`clearance`) has the
    face's verdict: the farthest one decides.  A face with none lies within
    that gap of its curves everywhere; its verdict is the one at most of
    its area (the triangles' centres, weighted by area), so a chord-arc gap
    at one end of a long face does not decide the whole face.
    """
    out = ok.copy()
    tri, face = shapely.get_parts(shapely.constrained_delaunay_triangles(faces), return_index=True)
    if not len(tri):
        return out
    # At most _CANDIDATES / 4 triangles per face, spread over it.
    count = np.bincount(face, minlength=len(faces))
    first = np.r_[0, np.cumsum(count)[:-1]]
    rank = np.arange(len(tri)) - first[face]
    stride = np.maximum(-(-count // (_CANDIDATES // 4)), 1)
    pick = rank % stride[face] == 0
    tri, face = tri[pick], face[pick]
    area = shapely.area(tri) * stride[face]
    corners = shapely.get_coordinates(shapely.get_exterior_ring(tri)).reshape(-1, 4, 2)[:, :3]
    mids = 0.5 * (corners + np.roll(corners, -1, axis=1))
    cand = np.concatenate([corners.mean(axis=1), mids.reshape(-1, 2)])
    owner = np.concatenate([face, np.repeat(face, 3)])
    weight = np.concatenate([area, np.zeros(3 * len(face))])
    inside = shapely.contains_xy(faces[owner], cand[:, 0], cand[:, 1])
    cand, owner, weight = cand[inside], owner[inside], weight[inside]
    if not len(cand):
        return out
    c = clearance(conics, cand[:, 0], cand[:, 1])
    v = verdict(cand[:, 0], cand[:, 1])
    # Area-weighted vote (ties keep the verdict so far) ...
    yes = np.bincount(owner, weights=np.where(v, weight, 0.0), minlength=len(faces))
    no = np.bincount(owner, weights=np.where(v, 0.0, weight), minlength=len(faces))
    out = np.where(yes > no, True, np.where(no > yes, False, out))
    # ... unless a candidate is clear of every chord-arc gap: the clearest.
    order = np.lexsort((c, owner))
    last = np.r_[owner[order][1:] != owner[order][:-1], True]
    best = order[last]
    clear = c[best] > CHORD * tolerance
    out[owner[best[clear]]] = v[best[clear]]
    return out


def _most_restrictive(problem: Problem, legs: Sequence[int]) -> int:
    """Index in ``legs`` of the leg that is correct at fewest of 8 x 8 sample designs."""
    x0, y0, x1, y1 = problem.plane.bounds
    t = (np.arange(8) + 0.5) / 8
    X, Y = np.meshgrid(x0 + (x1 - x0) * t, y0 + (y1 - y0) * t)
    kept = [np.count_nonzero(feasible(problem, [leg], X.ravel(), Y.ravel())) for leg in legs]
    return int(np.argmin(kept))


def plane_region(
    problem: Problem, key: int | None, tolerance: float, promise: float | None = None
) -> BaseGeometry:
    """The correct region of one design plane.

    Starting from the rectangle, each (leg, constraint) in turn cuts the
    current region by its own curves and keeps the faces where it holds; so
    every later step works only inside what is still correct, and its curves
    are drawn only over the region's bounding box.  ``tolerance`` is the one
    drawn at (:func:`working_tolerance`), ``promise`` the one asked for
    (default: the same), which decides what is a sliver (:func:`sliver_width`).
    """
    rectangle = shapely.box(*problem.plane.bounds)
    region: BaseGeometry = rectangle
    legs = list(problem.legs_of(key))
    # Per constraint, every leg's curves and pinch points in one batch.
    carriers = [c.carriers(problem, legs) for c in problem.constraints]
    pinches = [c.pinches(problem, legs) for c in problem.constraints]
    steps = [(k, j) for k in range(len(legs)) for j in range(len(problem.constraints))]
    curves = _Curves([carriers[j][k] for k, j in steps], tolerance, rectangle)
    if curves.small and len(legs) > 1:
        # All later curves are drawn near the region after the first leg:
        # start with the leg that keeps least of the plane (judged on a grid
        # of sample designs; the order changes the work, not the answer).
        first = _most_restrictive(problem, legs)
        order = [s for s, (k, _) in enumerate(steps) if k == first]
        order += [s for s, (k, _) in enumerate(steps) if k != first]
        curves.reorder(order)
        steps = [steps[s] for s in order]
    for step, (k, j) in enumerate(steps):
        c = problem.constraints[j]
        lines = curves.of(step, region)
        lines += _separators(pinches[j][k], region, tolerance)
        verdict = partial(c.feasible, problem, legs[k])
        region = _restrict(region, lines, verdict, tolerance, curves.conics_of(step))
        if region.is_empty:
            return shapely.MultiPolygon()
        if step == 0 and curves.small:
            # Few curves per step: one batch for all the later steps, near
            # the region after the first, costs less than a batch per step.
            curves.prefetch(range(1, len(steps)), region)
    region = _sharpen(region, curves.conics, tolerance, problem.plane.bounds)
    width = sliver_width(problem, tolerance if promise is None else promise)
    return _without_slivers(_clip(region, problem.plane.bounds), max(width, tolerance))


def sliver_width(problem: Problem, tolerance: float) -> float:
    """Parts and holes with no point farther than this from their edge are left out.

    The asked tolerance, but at most a twentieth of the rectangle's shorter
    side (a coarse tolerance on a narrow rectangle would otherwise leave
    nothing).  Every point of such a part lies within the tolerance of its
    boundary, so leaving it out keeps the answer's promise.
    """
    x0, y0, x1, y1 = problem.plane.bounds
    return min(tolerance, 0.05 * min(x1 - x0, y1 - y0))


def _is_sliver(rings: NDArray[np.object_], tolerance: float) -> NDArray[np.bool_]:
    """Polygons with no point farther than the tolerance from their edge.

    A zero-area ring (the two sides of one curve), or a strip between two
    polylines of nearly equal curves, at most twice the tolerance wide.  A
    polygon of that kind has area at most tolerance * perimeter (the band
    within the tolerance of its edge covers it), which screens the others
    out before the exact test: the polygon shrunk by the tolerance is empty.
    """
    rings = np.asarray(rings, dtype=object)
    out = np.asarray(shapely.area(rings) <= tolerance * shapely.length(rings), dtype=bool)
    if out.any():
        k = np.flatnonzero(out)
        out[k] = shapely.is_empty(shapely.buffer(rings[k], -tolerance))
    return out


def _without_slivers(region: BaseGeometry, tolerance: float) -> BaseGeometry:
    """The region without parts or holes thinner than the tolerance (see :func:`_is_sliver`).

    Such a part lies within the tolerance of the true boundary (or of
    nothing, when the true set there is a curve), so dropping it (or filling
    such a hole) keeps the answer's promise, and leaves a valid geometry
    with no zero-area parts.
    """
    if region.is_empty:
        return region
    parts = np.asarray(shapely.get_parts(region), dtype=object)
    shells = shapely.polygons(shapely.get_exterior_ring(parts))
    keep = ~_is_sliver(shells, tolerance)
    out = []
    for part in parts[keep]:
        holes = np.asarray(part.interiors, dtype=object)
        if len(holes):
            filled = shapely.polygons(holes)
            thin = _is_sliver(filled, tolerance)
            if thin.any():
                part = shapely.Polygon(part.exterior, list(holes[~thin]))
        out.append(part)
    if (
        len(out) == len(parts)
        and keep.all()
        and all(len(a.interiors) == len(b.interiors) for a, b in zip(out, parts, strict=True))
    ):
        return region
    if not out:
        return shapely.MultiPolygon()
    merged = shapely.MultiPolygon(out) if len(out) > 1 else out[0]
    if not merged.is_valid:
        merged = shapely.make_valid(merged)
        merged = _as_multipolygon(
            [g for g in shapely.get_parts(merged) if g.geom_type == "Polygon"]
        )
    return merged


def _clip(region: BaseGeometry, bounds: tuple[float, float, float, float]) -> BaseGeometry:
    """The region inside the rectangle ``bounds``.

    Round-off in noding (seen with sub-normal bounds, where GEOS's overlay
    gets it wrong too) can leave a face poking out of the rectangle by the
    curves' margin; clipping by the box is exact.
    """
    x0, y0, x1, y1 = region.bounds
    X0, Y0, X1, Y1 = bounds
    if region.is_empty or (x0 >= X0 and y0 >= Y0 and x1 <= X1 and y1 <= Y1):
        return region
    return _as_multipolygon(shapely.get_parts(shapely.clip_by_rect(region, X0, Y0, X1, Y1)))


# A corner sharper than this (angle between the two edges, degrees) is moved
# onto the exact crossing of its two curves: two chords within CHORD of their
# arcs cross up to CHORD / sin(theta / 2) tolerances from the arcs' crossing,
# 0.31 tolerances at 150 degrees.
_SHARP_DEG = 150.0


def _side_crossings(Q: Array, V: Array, axis: NDArray[np.intp], at: Array) -> Array:
    """Crossings of conics ``Q[k]`` with the lines ``x[axis[k]] = at[k]`` nearest ``V[k]``.

    The conic restricted to the line is a quadratic in the other coordinate;
    its roots are taken in the cancellation-free form, and the one nearer to
    the corner is returned (NaN where the line misses the conic).
    """
    other = 1 - axis
    rows = np.arange(len(V))
    h = np.zeros((len(V), 3))
    h[rows, axis] = at
    h[:, 2] = 1.0
    e = np.zeros((len(V), 3))
    e[rows, other] = 1.0
    # q(t) = a t^2 + 2 b t + c along h + t e.
    a = np.einsum("ki,kij,kj->k", e, Q, e)
    b = np.einsum("ki,kij,kj->k", e, Q, h)
    c = np.einsum("ki,kij,kj->k", h, Q, h)
    with np.errstate(all="ignore"):
        disc = np.sqrt(b * b - a * c)
        big = -(b + np.copysign(disc, b))
        t1 = np.where(big != 0, c / big, np.nan)
        t2 = np.where(a != 0, big / a, np.nan)
        t0 = V[rows, other]
        t = np.where(np.abs(t1 - t0) <= np.abs(t2 - t0), t1, np.where(np.isnan(t2), t1, t2))
        t = np.where(np.isnan(t1), t2, t)
    out = np.empty_like(V)
    out[rows, axis] = at
    out[rows, other] = t
    out[~np.isfinite(out).all(axis=1)] = np.nan
    return out


def _sharpen(
    region: BaseGeometry,
    conics: Array,
    tolerance: float,
    bounds: tuple[float, float, float, float],
) -> BaseGeometry:
    """Move sharp corners of the region onto the exact crossing of their curves.

    Where two curves cross at an angle theta, their polylines (each within
    ``CHORD`` tolerances of its curve) cross up to ``CHORD / sin(theta / 2)``
    tolerances away from the true crossing, along the wedge: at a sharp tip
    that is further than the tolerance from the true boundary.  Such a corner
    lies on two curves (within a few chord errors); Newton's method on their
    two equations finds the true crossing, and the corner moves there.  A
    corner on a side of the rectangle (``bounds``), where one edge runs
    along the side, lies on one curve and that side: it moves to the exact
    crossing of the curve with the side.  No corner moves out of the
    rectangle, and one on a side stays on it.
    """
    if region.is_empty or not len(conics):
        return region
    xy = shapely.get_coordinates(region)
    rings = shapely.get_rings(shapely.get_parts(region))
    sizes = shapely.get_num_coordinates(rings)
    start = np.r_[0, np.cumsum(sizes)[:-1]]
    X0, Y0, X1, Y1 = bounds
    edge = 1e-9 * max(X1 - X0, Y1 - Y0)

    def side(p: Array) -> NDArray[np.intp]:
        """Bit mask of the rectangle's sides each point lies on."""
        mask: NDArray[np.intp] = (
            (np.abs(p[:, 0] - X0) <= edge) * 1
            + (np.abs(p[:, 0] - X1) <= edge) * 2
            + (np.abs(p[:, 1] - Y0) <= edge) * 4
            + (np.abs(p[:, 1] - Y1) <= edge) * 8
        )
        return mask

    sharp_idx: list[int] = []
    prev_idx: list[int] = []
    next_idx: list[int] = []
    sharp_cos: list[float] = []
    for s0, n in zip(start, sizes, strict=True):
        ring = xy[s0 : s0 + n - 1]  # the last point repeats the first
        if len(ring) < 3:
            continue
        a = np.roll(ring, 1, axis=0) - ring
        b = np.roll(ring, -1, axis=0) - ring
        cos = np.einsum("ij,ij->i", a, b) / np.maximum(
            np.hypot(*a.T) * np.hypot(*b.T), np.finfo(float).tiny
        )
        at = np.flatnonzero(cos > math.cos(math.radians(_SHARP_DEG)))
        sharp_idx += (s0 + at).tolist()
        sharp_cos += cos[at].tolist()
        prev_idx += (s0 + (at - 1) % (n - 1)).tolist()
        next_idx += (s0 + (at + 1) % (n - 1)).tolist()
    if not sharp_idx:
        return region
    idx = np.array(sharp_idx)
    V = xy[idx]
    prev, after = xy[np.array(prev_idx)], xy[np.array(next_idx)]

    def distance(P: Array) -> Array:
        """First-order distance of points (k, 2) to every conic, (k, n)."""
        h = np.concatenate([P, np.ones((len(P), 1))], axis=1)
        q = np.einsum("ki,nij,kj->kn", h, conics, h)
        g = 2 * np.einsum("nij,kj->kni", conics[:, :2, :], h)
        # Where a conic's gradient vanishes off the curve (a centre) the distance
        # overflows to infinity: that conic is not near, as it should be.
        with np.errstate(over="ignore"):
            out: Array = np.abs(q) / np.maximum(
                np.hypot(g[..., 0], g[..., 1]), np.finfo(float).tiny
            )
        return out

    # Each of the corner's two edges lies on one curve: the one nearest to
    # both the corner and the edge's middle.  (The two curves nearest to the
    # corner alone may be others: on a rectangle much larger than the
    # workspace many curves pass within a few tolerances of it, and their
    # crossing is another corner.)
    d0 = distance(V)
    fit_a = np.maximum(d0, distance(0.5 * (V + prev)))
    fit_b = np.maximum(d0, distance(0.5 * (V + after)))
    rows = np.arange(len(V))
    # Two chords within CHORD tolerances of their arcs cross within
    # CHORD / sin(theta / 2) tolerances of the arcs' crossing (theta the
    # corner's angle): a corner is moved no farther than twice that.
    half = np.arccos(np.clip(np.array(sharp_cos), -1.0, 1.0)) / 2
    limit = np.minimum(50.0, 2 * CHORD / np.maximum(np.sin(half), 1e-3)) * tolerance
    near = 3 * tolerance
    target = np.full_like(V, np.nan)
    on = side(V)
    # A corner on one side, one edge along it: the other edge's curve meets the side.
    along_a = (side(prev) & on) != 0
    along_b = (side(after) & on) != 0
    one_side = (on != 0) & (along_a != along_b) & np.isin(on, (1, 2, 4, 8))
    if one_side.any():
        k = np.flatnonzero(one_side)
        fit = np.where(along_a[k, None], fit_b[k], fit_a[k])
        best = np.argmin(fit, axis=1)
        ok = fit[np.arange(len(k)), best] <= near
        k, best = k[ok], best[ok]
        axis = np.where(np.isin(on[k], (1, 2)), 0, 1).astype(np.intp)
        line = np.select([on[k] == 1, on[k] == 2, on[k] == 4], [X0, X1, Y0], Y1).astype(float)
        target[k] = _side_crossings(conics[best], V[k], axis, line)
    if len(conics) >= 2:
        ia = np.argmin(fit_a, axis=1)
        fit_b[rows, ia] = np.inf
        ib = np.argmin(fit_b, axis=1)
        # On two curves (within a few chord errors): Newton for their crossing.
        on_two = ~one_side & (fit_a[rows, ia] <= near) & (fit_b[rows, ib] <= near)
        k = np.flatnonzero(on_two)
        target[k] = newton_crossings(conics[ia[k]], conics[ib[k]], V[k], steps=12)
    moved = xy.copy()
    close = np.hypot(*(target - V).T) < limit  # False where NaN
    # No corner leaves the rectangle, and one on its side stays on it (a
    # corner there may be where a curve meets the side, not two curves).
    x = np.where(np.isfinite(target), target, 0.0)
    close &= (x[:, 0] >= X0) & (x[:, 0] <= X1) & (x[:, 1] >= Y0) & (x[:, 1] <= Y1)
    close &= (side(x) & on) == on
    moved[idx[close]] = target[close]
    # Keep rings closed: a ring's last point is its first.
    for s0, n in zip(start, sizes, strict=True):
        moved[s0 + n - 1] = moved[s0]
    out = shapely.set_coordinates(shapely.from_wkb(shapely.to_wkb(region)), moved)
    if out.is_valid:
        return out
    # A move that makes a part invalid (a corner pulled across a nearby edge,
    # or onto another corner) is undone, the other moves kept: GEOS names a
    # point where the part is invalid, and the moved corners nearest to it
    # go back, a few at a time.
    parts = np.asarray(shapely.get_parts(region), dtype=object)
    count = shapely.get_num_coordinates(parts)
    first = np.r_[0, np.cumsum(count)[:-1]]
    was = np.zeros(len(xy), bool)
    was[idx[close]] = True
    out_parts = []
    for part, a, c in zip(parts, first, count, strict=True):
        coords, changed = moved[a : a + c].copy(), was[a : a + c].copy()
        new = part
        for _ in range(_REPAIRS):
            if not changed.any():
                new = part
                break
            new = shapely.set_coordinates(shapely.from_wkb(shapely.to_wkb(part)), coords)
            reason = shapely.is_valid_reason(new)
            if reason == "Valid Geometry":
                break
            where = _reason_point(reason)
            k = np.flatnonzero(changed)
            if where is None:
                coords[k], changed[k] = xy[a : a + c][k], False
                continue
            gap = np.minimum(
                np.hypot(*(coords[k] - where).T), np.hypot(*(xy[a : a + c][k] - where).T)
            )
            back = k[np.argsort(gap)[: max(1, len(k) // 8)]]
            coords[back], changed[back] = xy[a : a + c][back], False
            # Rings closed: a ring's last point is its first.
            ring = shapely.get_rings(part)
            ends = np.cumsum(shapely.get_num_coordinates(ring))
            coords[ends - 1] = coords[np.r_[0, ends[:-1]]]
        else:
            new = part
        out_parts.append(new if new.is_valid else part)
    mixed = out_parts[0] if len(out_parts) == 1 else _as_multipolygon(out_parts)
    return mixed if mixed.is_valid else region


# Rounds of undoing corner moves that leave a part invalid (see _sharpen).
_REPAIRS = 24


def _reason_point(reason: str) -> Array | None:
    """The point in a GEOS validity reason (``"Self-intersection[x y]"``), if any."""
    if "[" not in reason or "]" not in reason:
        return None
    try:
        x, y = (float(v) for v in reason[reason.index("[") + 1 : reason.index("]")].split()[:2])
    except ValueError:
        return None
    return np.array([x, y])


def _as_multipolygon(faces: Iterable[BaseGeometry]) -> BaseGeometry:
    """The union of faces that tile part of the plane, as a Polygon or MultiPolygon.

    Faces of zero area (polygonize returns them along a double line, drawn
    as two coinciding branches, where the correct set is that line alone)
    add nothing and would overlap: they are dropped.
    """
    faces = np.asarray(list(faces), dtype=object)
    faces = faces[shapely.area(faces) > 0] if len(faces) else faces
    if not len(faces):
        return shapely.MultiPolygon()
    try:
        merged = shapely.coverage_union_all(faces)
    except shapely.errors.GEOSException:
        # Faces that are not a clean coverage (round-off in noding): the
        # general union is slower and does not need one.
        merged = shapely.union_all(faces)
    if merged.geom_type == "Polygon":
        return merged
    return shapely.MultiPolygon(list(shapely.get_parts(merged)))


# Boundary pieces shorter than this share of the diagonal are corners, not edges.
_CUT_LENGTH = 1e-6
# How far outside the rectangle the region is probed, as a share of the diagonal.
_CUT_PROBE = 1e-4


def _cut_edges(
    problem: Problem, regions: Mapping[int | None, BaseGeometry]
) -> dict[int | None, tuple[str, ...]]:
    """The rectangle's edges that cut each region (:func:`gough_design.edges.cut_edges`).

    Here, next to :class:`Region` (whose ``cuts`` it computes), since it
    needs :func:`feasible`.
    """
    x0, y0, x1, y1 = problem.plane.bounds
    diagonal = problem.plane.diagonal
    step = _CUT_PROBE * diagonal
    # Each edge on its own (a boundary part running round a corner is two parts),
    # with the way out of the rectangle across it.
    sides = (
        (f"R1 = {x0:g}", ((x0, y0), (x0, y1)), (-step, 0.0)),
        (f"R1 = {x1:g}", ((x1, y0), (x1, y1)), (step, 0.0)),
        (f"r1 = {y0:g}", ((x0, y0), (x1, y0)), (0.0, -step)),
        (f"r1 = {y1:g}", ((x0, y1), (x1, y1)), (0.0, step)),
    )
    out: dict[int | None, tuple[str, ...]] = {}
    for key, region in regions.items():
        if region.is_empty:
            continue
        legs = problem.legs_of(key)
        edges: list[str] = []
        for name, ends, (dx, dy) in sides:
            edge = shapely.LineString(ends)
            shared = shapely.intersection(region.boundary, edge.buffer(1e-9 * diagonal))
            parts = [
                g
                for g in shapely.get_parts(shapely.line_merge(shapely.intersection(shared, edge)))
                if g.geom_type == "LineString" and g.length > _CUT_LENGTH * diagonal
            ]
            if not parts:
                # Fall back on the buffered overlap (noding may split it finely).
                parts = [
                    g
                    for g in shapely.get_parts(shared)
                    if g.geom_type in ("LineString", "Polygon")
                    and g.length > 2 * _CUT_LENGTH * diagonal
                ]
            for g in parts:
                mid = (
                    g.interpolate(0.5, normalized=True)
                    if g.geom_type == "LineString"
                    else g.centroid
                )
                qx, qy = mid.x + dx, mid.y + dy
                # A long workspace: the probe's worst pieces only (the same verdict).
                R1, r1 = np.full(problem.robot.legs, qx), np.full(problem.robot.legs, qy)
                seen = at_design(problem, R1, r1)
                if feasible(seen, legs, np.array([qx]), np.array([qy]))[0]:
                    edges.append(name)
                    break
        if edges:
            out[key] = tuple(edges)
    return out


class Region(Mapping[int | None, BaseGeometry]):
    """The answer of :func:`correct_region`: a read-only mapping plane -> region, with its facts.

    As a mapping it is what ``correct_region`` always returned: ``None`` (a
    shared plane) or the leg number (from 1) -> shapely Polygon or
    MultiPolygon, in the problem's plane order; ``region[None]``, ``keys()``,
    ``items()``, ``len`` and ``==`` with a dict work as on a dict.  It also
    carries what the answer was computed with, so that writers (GeoJSON, the
    command line) need not work it out again:

    Attributes
    ----------
    problem : Problem
        The problem the regions answer.
    tolerance : float
        The tolerance asked, resolved once (:func:`resolve_tolerance`: the
        default is 1e-6 of the rectangle's diagonal), in plane units.
    working_tolerance : float
        The tolerance the region was drawn and judged at
        (:func:`working_tolerance`): ``tolerance`` unless that is coarser
        than 1e-3 of the rectangle's short side.
    method : str
        ``"conics"``, ``"certified contour"`` or ``"conics + certified
        contour"`` (:func:`region_method`).
    cuts : dict
        Plane -> the design rectangle's edges (``"R1 = 2"``) that cut its
        region, for the planes the rectangle rather than the constraints cuts
        (:func:`~gough_design.edges.cut_edges`); computed on first use, once.

    Examples
    --------
    >>> from gough_design import correct_region, demo_problem
    >>> region = correct_region(demo_problem())
    >>> list(region), region.method, region.tolerance == 1e-6 * demo_problem().plane.diagonal
    ([None], 'conics', True)
    >>> region.cuts
    {None: ('R1 = 0', 'R1 = 2', 'r1 = 0', 'r1 = 2')}
    """

    def __init__(
        self,
        planes: Mapping[int | None, BaseGeometry],
        problem: Problem,
        *,
        tolerance: float,
        working_tolerance: float | None = None,
        method: str | None = None,
    ) -> None:
        self._planes: dict[int | None, BaseGeometry] = dict(planes)
        self.problem = problem
        self.tolerance = float(tolerance)
        self.working_tolerance = (
            self.tolerance if working_tolerance is None else float(working_tolerance)
        )
        self.method = region_method(problem) if method is None else method
        self._cuts: dict[int | None, tuple[str, ...]] | None = None

    def __getitem__(self, key: int | None) -> BaseGeometry:
        return self._planes[key]

    def __iter__(self) -> Iterator[int | None]:
        return iter(self._planes)

    def __len__(self) -> int:
        return len(self._planes)

    def __repr__(self) -> str:
        planes = ", ".join(f"{k!r}: <{g.geom_type}>" for k, g in self._planes.items())
        return f"Region({{{planes}}}, tolerance={self.tolerance!r}, method={self.method!r})"

    @property
    def cuts(self) -> dict[int | None, tuple[str, ...]]:
        """Plane -> the rectangle's edges that cut its region (planes not cut left out)."""
        if self._cuts is None:
            self._cuts = _cut_edges(self.problem, self)
        return dict(self._cuts)


def correct_region(
    problem: Problem, tolerance: float | None = None, progress: Progress | None = None
) -> Region:
    """The correct region of every design plane.

    Parameters
    ----------
    problem : Problem
    tolerance : float, optional
        Largest distance, in plane units, between the answer's boundary and
        the true boundary; default 1e-6 of the rectangle's diagonal.
    progress : callable, optional
        ``progress(share, text)``, ``share`` from 0 to 1, on long workspaces
        (more than 40 pieces), e.g. :class:`~gough_design.progress.ProgressBar`.

    Returns
    -------
    Region
        A mapping: ``None`` -> region for a shared plane, or leg number (from
        1) -> region for per-leg planes; each a shapely Polygon or
        MultiPolygon (empty MultiPolygon when no design is correct).  It
        carries the tolerance, the method and the rectangle's cuts
        (:class:`Region`).

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> region = correct_region(demo_problem())[None]
    >>> region.geom_type, len(region.geoms), round(region.area, 3)
    ('MultiPolygon', 2, 0.634)

    An impossible task gives an empty region:

    >>> import dataclasses
    >>> from gough_design import LegLength
    >>> p = dataclasses.replace(demo_problem(), constraints=(LegLength(max=0.01),))
    >>> correct_region(p)[None].is_empty
    True
    """
    require_exact(problem)
    asked = resolve_tolerance(problem, tolerance)
    keys = problem.plane_keys
    out: dict[int | None, BaseGeometry] = {}
    for n, key in enumerate(keys):
        label = "" if key is None else f"leg {key}"
        report = None if progress is None else part_of(progress, n, len(keys), label)
        out[key] = region_of_plane(problem, key, asked, report)
    if progress is not None:
        progress(1.0, "done")
    return Region(
        out,
        problem,
        tolerance=asked,
        working_tolerance=working_tolerance(problem, asked),
        method=region_method(problem),
    )


def region_of_plane(
    problem: Problem, key: int | None, tolerance: float | None, progress: Progress | None = None
) -> BaseGeometry:
    """The correct region of one design plane, with :func:`correct_region`'s promise.

    The tolerance is checked (:func:`resolve_tolerance`), drawn at
    :func:`working_tolerance`, and long workspaces run on the pieces that
    can bind (``relevance.region_of``).
    """
    asked = resolve_tolerance(problem, tolerance)
    tol = working_tolerance(problem, asked)
    drawn = contour_constraints(problem)
    if drawn:
        # Conics for the conic kinds, certified contours for the others, intersected.
        from .certify.contour import mixed_region

        def conic(p: Problem, report: Progress | None) -> BaseGeometry:
            return region_of(p, key, tol, partial(plane_region, promise=asked), report)

        return mixed_region(problem, key, tol, drawn, conic, progress)
    return region_of(problem, key, tol, partial(plane_region, promise=asked), progress)
