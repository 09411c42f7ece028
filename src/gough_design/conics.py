"""Conics of the design plane and their polygonal approximation.

A conic is a symmetric 3x3 matrix ``Q``: the curve ``x^T Q x = 0`` with
``x = (R1, r1, 1)``.  Every boundary of a correct region lies on such curves
(lines are conics with no quadratic part), so this module is the one place
that turns curves into polylines.

How a conic is drawn, whatever its type
---------------------------------------
The rectangle is mapped to a unit disc, ``Q`` is normalised, and the conic is
written in the eigenframe of its quadratic part, ``lambda1`` the eigenvalue of
largest magnitude::

    lambda1 e1^2 + lambda2 e2^2 + 2 g1 e1 + 2 g2 e2 + f = 0

Solving for ``e1`` gives two branches ``e1 = (-g1 -+ sqrt(D(e2))) / lambda1``
with ``D`` a quadratic in ``e2``; they are graphs over ``e2`` with no centre,
no asymptote and no case analysis, so ellipses, parabolas, hyperbolas, line
pairs and near-degenerate mixtures of these are one code path.  The roots are
taken in the cancellation-free form, so a nearly linear conic (``lambda1``
tiny) loses no digits.  Branches meet at the roots of ``D`` (turning points),
where a change of parameter ``e2 = r + h s^2`` removes the square root; each
branch is cut exactly where it crosses the (slightly enlarged) rectangle.

Each piece is then sampled until the deviation between every chord and the
curve at the chord's middle parameter is below the tolerance, all pieces of
all conics at once in numpy arrays.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["conic_key", "evaluate", "polylines", "quadratic_form"]

Array = NDArray[np.float64]

# Share of the rectangle's half-diagonal by which curves run past its edges, so
# that noding against the rectangle always finds a proper crossing.
_MARGIN = 0.01
# Relative size below which a normalised coefficient is taken as zero.
_TINY = 1e-13


def quadratic_form(M: Array, S: Array) -> Array:
    """``M^T S M``, symmetrised: the conic of ``X^T S X`` with ``X = M x``.

    Examples
    --------
    >>> import numpy as np
    >>> M = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 0]])
    >>> quadratic_form(M, np.eye(3))  # R1^2 + r1^2: a point conic
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 0.]])
    """
    Q = M.T @ S @ M
    return np.asarray(0.5 * (Q + Q.T), dtype=float)


def evaluate(Q: Array, R1: Array, r1: Array) -> Array:
    """``x^T Q x`` at design points, vectorised.

    Examples
    --------
    >>> import numpy as np
    >>> Q = np.diag([1.0, 1.0, -1.0])  # the unit circle
    >>> evaluate(Q, np.array([0.0, 1.0]), np.array([0.0, 0.0]))
    array([-1.,  0.])
    """
    return np.asarray(
        Q[0, 0] * R1 * R1
        + 2 * Q[0, 1] * R1 * r1
        + Q[1, 1] * r1 * r1
        + 2 * Q[0, 2] * R1
        + 2 * Q[1, 2] * r1
        + Q[2, 2],
        dtype=float,
    )


def conic_key(Q: Array) -> bytes | None:
    """A hashable key equal for conics equal up to a non-zero factor.

    ``None`` for the zero matrix (no curve).  Conics computed from the same
    data get the same key, so a curve shared by two constraints or by two
    consecutive segments is discretised once.
    """
    scale = float(np.max(np.abs(Q)))
    if scale == 0.0 or not math.isfinite(scale):
        return None
    N = Q / scale
    flat = N[np.triu_indices(3)]
    first = flat[np.flatnonzero(np.abs(flat) > 1e-12)[0]]
    return bytes(np.round(N * math.copysign(1.0, first), 14).tobytes())


@dataclass(frozen=True)
class _Frame:
    """The map between design coordinates and the unit-disc frame."""

    centre: Array
    scale: float
    half: Array  # half sizes of the rectangle, in disc units

    @classmethod
    def of(cls, bounds: Sequence[float]) -> _Frame:
        x0, y0, x1, y1 = bounds
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
        scale = math.hypot(x1 - x0, y1 - y0) / 2
        half = np.array([(x1 - x0) / 2, (y1 - y0) / 2]) / scale
        return cls(centre, scale, half)

    def normalise(self, Q: Array) -> Array:
        T = np.array(
            [[self.scale, 0, self.centre[0]], [0, self.scale, self.centre[1]], [0, 0, 1.0]]
        )
        N = T.T @ Q @ T
        norm = float(np.max(np.abs(N)))
        return N / norm if norm > 0 else N


# A piece is one branch of one conic over one parameter interval.  Columns of
# the piece table (all float arrays of the same length):
#   l1, l2, g1, g2, f  normalised eigenframe coefficients
#   e1x, e1y, e2x, e2y eigenvectors in the disc frame
#   branch            -1 or +1 (see _branch_e1)
#   a, b              the e2 interval
#   mode              0: plain, 1: turning point at a, 2: at b, 3: at both, 4: a line
_PIECE_FIELDS = (
    "l1",
    "l2",
    "g1",
    "g2",
    "f",
    "e1x",
    "e1y",
    "e2x",
    "e2y",
    "branch",
    "a",
    "b",
    "mode",
)


def _roots(A: float, B: float, C: float) -> list[float]:
    """Real roots of ``A t^2 + 2 B t + C``, without cancellation."""
    scale = max(abs(A), abs(B), abs(C))
    if scale == 0:
        return []
    A, B, C = A / scale, B / scale, C / scale
    if abs(A) < _TINY:
        return [] if abs(B) < _TINY else [-C / (2 * B)]
    disc = B * B - A * C
    if disc < 0:
        return [] if disc < -1e-15 else [-B / A]
    q = -(B + math.copysign(math.sqrt(disc), B))
    out = [q / A]
    if q != 0:
        out.append(C / q)
    return out


def _branch_e1(
    l1: Array, l2: Array, g1: Array, g2: Array, f: Array, e2: Array, branch: Array
) -> Array:
    """e1 on a branch: the two roots of ``l1 e1^2 + 2 g1 e1 + c(e2) = 0``.

    Branch -1 is ``-(g1 + s sqrt D) / l1`` (the root far from the axis when
    ``l1`` is small), branch +1 is ``c / -(g1 + s sqrt D)``, with ``s`` the sign
    of ``g1``; both are free of cancellation and continuous in ``e2``.
    """
    c = (l2 * e2 + 2 * g2) * e2 + f
    D = np.maximum(g1 * g1 - l1 * c, 0.0)
    s = np.where(g1 >= 0, 1.0, -1.0)
    q = -(g1 + s * np.sqrt(D))
    with np.errstate(divide="ignore", invalid="ignore"):
        far = q / l1
        near = np.where(q != 0, c / q, -q / l1)
    return np.where(branch < 0, far, near)


def _branch_e1_scalar(
    l1: float, l2: float, g1: float, g2: float, f: float, e2: float, branch: float
) -> float:
    """Scalar twin of :func:`_branch_e1`, for the few points cut-finding needs."""
    c = (l2 * e2 + 2 * g2) * e2 + f
    q = -(g1 + math.copysign(math.sqrt(max(g1 * g1 - l1 * c, 0.0)), g1 if g1 != 0 else 1.0))
    if branch < 0:
        return q / l1
    return c / q if q != 0 else -q / l1


def _pieces(N: Array, half: Array) -> list[tuple[float, ...]]:
    """Cut a normalised conic into branch pieces inside the enlarged rectangle."""
    b0, b1, f = float(N[0, 2]), float(N[1, 2]), float(N[2, 2])
    w, V = np.linalg.eigh(N[:2, :2])
    if abs(w[0]) > abs(w[1]):
        l1, l2 = float(w[0]), float(w[1])
        e1x, e1y, e2x, e2y = float(V[0, 0]), float(V[1, 0]), float(V[0, 1]), float(V[1, 1])
    else:
        l1, l2 = float(w[1]), float(w[0])
        e1x, e1y, e2x, e2y = float(V[0, 1]), float(V[1, 1]), float(V[0, 0]), float(V[1, 0])
    hx, hy = float(half[0]) + _MARGIN, float(half[1]) + _MARGIN
    radius = math.hypot(hx, hy) * 1.001
    if abs(l1) < _TINY:
        # A line 2 b.p + f = 0 (the quadratic part is round-off).
        nb = math.hypot(b0, b1)
        if nb < _TINY:
            return []
        px, py = -f * b0 / (2 * nb * nb), -f * b1 / (2 * nb * nb)
        if math.hypot(px, py) > radius:
            return []
        # A line piece: parameter along (-b1, b0)/|b| from -radius to radius.
        return [(0.0, 0.0, 0.0, 0.0, 0.0, px, py, -b1 / nb, b0 / nb, 0.0, -radius, radius, 4.0)]
    g1, g2 = e1x * b0 + e1y * b1, e2x * b0 + e2y * b1
    if abs(l2) < _TINY * abs(l1):
        l2 = 0.0
    # D(e2) = -l1 l2 e2^2 - 2 l1 g2 e2 + (g1^2 - l1 f)
    dA, dB, dC = -l1 * l2, -l1 * g2, g1 * g1 - l1 * f
    turning = sorted(r for r in _roots(dA, dB, dC) if -radius < r < radius)
    cuts = {-radius, radius, *turning}
    for px, py in _edge_crossings(N, hx, hy):
        cuts.add(px * e2x + py * e2y)
    params = sorted(cuts)
    out: list[tuple[float, ...]] = []
    for lo, hi in zip(params[:-1], params[1:], strict=True):
        if hi - lo < 1e-15:
            continue
        mid = 0.5 * (lo + hi)
        if (dA * mid + 2 * dB) * mid + dC < 0:
            continue  # no real curve over this interval
        mode = (1 if lo in turning else 0) + (2 if hi in turning else 0)
        for branch in (-1.0, 1.0):
            e1m = _branch_e1_scalar(l1, l2, g1, g2, f, mid, branch)
            if abs(e1m * e1x + mid * e2x) <= hx and abs(e1m * e1y + mid * e2y) <= hy:
                out.append((l1, l2, g1, g2, f, e1x, e1y, e2x, e2y, branch, lo, hi, float(mode)))
    return out


def _edge_crossings(N: Array, hx: float, hy: float) -> list[tuple[float, float]]:
    """Points where the conic crosses the enlarged rectangle's edges."""
    a, b, c = float(N[0, 0]), float(N[0, 1]), float(N[1, 1])
    d, e, f = float(N[0, 2]), float(N[1, 2]), float(N[2, 2])
    out = []
    for y in (-hy, hy):  # a x^2 + 2 (b y + d) x + (c y^2 + 2 e y + f) = 0
        out += [(x, y) for x in _roots(a, b * y + d, (c * y + 2 * e) * y + f) if abs(x) <= hx]
    for x in (-hx, hx):
        out += [(x, y) for y in _roots(c, b * x + e, (a * x + 2 * d) * x + f) if abs(y) <= hy]
    return out


def _points(table: dict[str, Array], idx: Array, s: Array) -> Array:
    """Disc-frame points of pieces ``idx`` at parameters ``s`` in [0, 1]."""
    col = {k: v[idx] for k, v in table.items()}
    a, b, mode = col["a"], col["b"], col["mode"]
    # Turning points get e2 = r + h s^2 so that sqrt(D) is smooth in s.
    e2 = np.where(
        mode == 1,
        a + (b - a) * s * s,
        np.where(
            mode == 2,
            b - (b - a) * (1 - s) ** 2,
            np.where(mode == 3, a + (b - a) * (1 - np.cos(np.pi * s)) / 2, a + (b - a) * s),
        ),
    )
    line = mode == 4
    e1 = np.where(
        line,
        1.0,
        _branch_e1(col["l1"], col["l2"], col["g1"], col["g2"], col["f"], e2, col["branch"]),
    )
    # Both branches reach a turning point at e1 = -g1/l1: make them meet exactly.
    with np.errstate(divide="ignore", invalid="ignore"):
        apex = -col["g1"] / col["l1"]
    at_turn = ((mode == 1) | (mode == 3)) & (s == 0) | ((mode == 2) | (mode == 3)) & (s == 1)
    e1 = np.where(at_turn, apex, e1)
    x = e1 * col["e1x"] + e2 * col["e2x"]
    y = e1 * col["e1y"] + e2 * col["e2y"]
    return np.stack([x, y], axis=1)


def _sample(table: dict[str, Array], tol: float) -> tuple[Array, Array]:
    """Refine parameters of every piece until each chord is within ``tol``."""
    n = len(table["a"])
    if n == 0:
        return np.zeros(0, int), np.zeros((0, 2))
    lines = table["mode"] == 4
    start = np.where(lines, 1, 16)
    idx = np.repeat(np.arange(n), start + 1)
    offs = np.arange(len(idx)) - np.repeat(np.cumsum(start + 1) - (start + 1), start + 1)
    s = offs / np.repeat(start, start + 1)
    pts = _points(table, idx, s)
    for _ in range(60):
        same = idx[1:] == idx[:-1]
        i0 = np.flatnonzero(same)
        if i0.size == 0:
            break
        sm = 0.5 * (s[i0] + s[i0 + 1])
        pm = _points(table, idx[i0], sm)
        p0, p1 = pts[i0], pts[i0 + 1]
        dev = _distance_to_chord(pm, p0, p1)
        bad = dev > tol
        if not np.any(bad):
            break
        j = i0[bad]
        # For a smooth arc the deviation falls as the step squared: split
        # into as many parts as that predicts, at least two.
        parts = np.clip(np.ceil(np.sqrt(dev[bad] / tol) * 1.2), 2, 256).astype(int)
        new_idx = np.repeat(idx[j], parts - 1)
        k = np.arange(new_idx.size) - np.repeat(np.cumsum(parts - 1) - (parts - 1), parts - 1)
        frac = (k + 1) / np.repeat(parts, parts - 1)
        new_s = np.repeat(s[j], parts - 1) + frac * np.repeat(s[j + 1] - s[j], parts - 1)
        new_p = _points(table, new_idx, new_s)
        idx = np.concatenate([idx, new_idx])
        s = np.concatenate([s, new_s])
        pts = np.concatenate([pts, new_p])
        order = np.lexsort((s, idx))
        idx, s, pts = idx[order], s[order], pts[order]
    return idx, pts


def _distance_to_chord(p: Array, a: Array, b: Array) -> Array:
    d = b - a
    L2 = np.einsum("ij,ij->i", d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip(np.where(L2 > 0, np.einsum("ij,ij->i", p - a, d) / L2, 0.0), 0.0, 1.0)
    return np.asarray(np.hypot(*(p - a - t[:, None] * d).T), dtype=float)


def polylines(conics: Iterable[Array], bounds: Sequence[float], tol: float) -> list[Array]:
    """Polylines of every conic within ``tol`` of the curve, inside the rectangle.

    The curves run a little past the rectangle's edges (1% of its
    half-diagonal) so that the assembly can node them against it.

    Parameters
    ----------
    conics : iterable of (3, 3) arrays
    bounds : (R1_lo, r1_lo, R1_hi, r1_hi)
    tol : float
        Largest distance, in plane units, between a chord and the curve.

    Returns
    -------
    list of (k, 2) arrays, vertices on the curves.

    Examples
    --------
    >>> import numpy as np
    >>> circle = np.diag([1.0, 1.0, -0.25])       # R1^2 + r1^2 = 0.25
    >>> lines = polylines([circle], (-1, -1, 1, 1), 1e-4)
    >>> pts = np.vstack(lines)
    >>> bool(np.allclose(np.hypot(pts[:, 0], pts[:, 1]), 0.5))
    True
    >>> polylines([np.diag([1.0, 1.0, 1.0])], (-1, -1, 1, 1), 1e-4)  # no real point
    []
    >>> pair = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, 0]])  # R1^2 = r1^2: two lines
    >>> len(polylines([pair], (-1, -1, 1, 1), 1e-4)) >= 2
    True
    """
    frame = _Frame.of(bounds)
    rows: list[tuple[float, ...]] = []
    for Q in conics:
        rows.extend(_pieces(frame.normalise(np.asarray(Q, float)), frame.half))
    if not rows:
        return []
    data = np.array(rows, dtype=float)
    table = {k: data[:, j] for j, k in enumerate(_PIECE_FIELDS)}
    idx, pts = _sample(table, tol / frame.scale * 0.5)
    pts = frame.centre + frame.scale * pts
    cuts = np.flatnonzero(idx[1:] != idx[:-1]) + 1
    return [p for p in np.split(pts, cuts) if len(p) >= 2]
