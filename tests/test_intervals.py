"""The interval kernels enclose the exact results: checked against arb (python-flint).

For every operation the exact range over the input intervals is attained at
known points (corners for + - * /, the ends and the interior extrema for sqr,
sqrt, sin, cos); each of those exact values, computed by arb at 200 bits,
must lie inside the kernel's answer.  That is a complete containment test.
Tightness (a few ulps beyond the exact range at most) is checked too, so a
kernel cannot pass by answering the whole line.
"""

from __future__ import annotations

import math

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gough_design.certify.gradient import Gradient, centered
from gough_design.certify.intervals import DEG, Interval, cos, down, sin, sqr, sqrt, up
from gough_design.testing.strategies import examples

flint.ctx.prec = 200
ARB_PI = flint.arb.pi()


def arb(x: float) -> flint.arb:
    return flint.arb(float(x))  # a float is a dyadic number: exact


def inside(value: flint.arb, lo: float, hi: float) -> bool:
    """The arb ball lies in [lo, hi] for certain."""
    return bool(arb(lo) <= value.lower()) and bool(value.upper() <= arb(hi))


def inside_unit(value: flint.arb, lo: float, hi: float) -> bool:
    """As :func:`inside` for a sine or cosine: the ball clipped to [-1, 1] first.

    (cos(1e-82) = 1 - 5e-165: a 200-bit ball around it pokes above 1.)
    """
    low = max(float(value.lower().mid()), -1.0) if value.lower() < -1 else value.lower()
    high = min(float(value.upper().mid()), 1.0) if value.upper() > 1 else value.upper()
    return bool(arb(lo) <= low) and bool(high <= arb(hi))


def ulps_out(exact_lo: flint.arb, exact_hi: flint.arb, lo: float, hi: float) -> float:
    """How far (in units of the value's ulp, at least 2**-1074) the answer overshoots."""

    def gap(a: flint.arb, b: float) -> float:
        d = abs(float((a - arb(b)).mid()))
        scale = max(math.ulp(abs(b)), 5e-324)
        return d / scale

    return max(gap(exact_lo, lo), gap(exact_hi, hi))


finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
small = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False, allow_infinity=False)


def pairs(elements: st.SearchStrategy[float]) -> st.SearchStrategy[tuple[float, float]]:
    return st.tuples(elements, elements).map(lambda p: (min(p), max(p)))


def boxes(elements: st.SearchStrategy[float], n: int = 8) -> st.SearchStrategy[Interval]:
    return st.lists(pairs(elements), min_size=1, max_size=n).map(
        lambda ps: Interval(np.array([p[0] for p in ps]), np.array([p[1] for p in ps]))
    )


def _check(result: Interval, candidates: list[list[flint.arb]], slack_ulps: float = 4) -> None:
    for i, cands in enumerate(candidates):
        lo, hi = float(result.lo[i]), float(result.hi[i])
        for c in cands:
            assert inside(c, lo, hi), (i, c, lo, hi)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            continue  # an overflow: containment is all one can ask
        exact_lo = min(cands, key=lambda c: float(c.mid()))
        exact_hi = max(cands, key=lambda c: float(c.mid()))
        assert ulps_out(exact_lo, exact_hi, lo, hi) <= slack_ulps, (i, lo, hi, exact_lo, exact_hi)


def corners(a: Interval, b: Interval, op) -> list[list[flint.arb]]:  # type: ignore[no-untyped-def]
    return [
        [op(arb(x), arb(y)) for x in (a.lo[i], a.hi[i]) for y in (b.lo[i], b.hi[i])]
        for i in range(a.shape[0])
    ]


@settings(max_examples=examples(200), deadline=None)
@given(boxes(finite, 4), boxes(finite, 4))
def test_add_sub_mul(a: Interval, b: Interval) -> None:
    n = min(a.shape[0], b.shape[0])
    a, b = a[:n], b[:n]
    _check(a + b, corners(a, b, lambda x, y: x + y))
    _check(a - b, corners(a, b, lambda x, y: x - y))
    _check(a * b, corners(a, b, lambda x, y: x * y))


@settings(max_examples=examples(200), deadline=None)
@given(boxes(finite, 4), boxes(finite, 4))
def test_div(a: Interval, b: Interval) -> None:
    n = min(a.shape[0], b.shape[0])
    a, b = a[:n], b[:n]
    q = a / b
    for i in range(n):
        if b.lo[i] <= 0 <= b.hi[i]:
            assert q.lo[i] == -np.inf and q.hi[i] == np.inf
        else:
            _check(q[i : i + 1], corners(a[i : i + 1], b[i : i + 1], lambda x, y: x / y))


@settings(max_examples=examples(200), deadline=None)
@given(boxes(finite), st.floats(min_value=-1e3, max_value=1e3, allow_nan=False))
def test_scalar_operands(a: Interval, c: float) -> None:
    """Floats mixed in are exact values, on either side."""
    for res, op in (
        (a * c, lambda x: x * arb(c)),
        (c * a, lambda x: x * arb(c)),
        (a + c, lambda x: x + arb(c)),
        (c - a, lambda x: arb(c) - x),
    ):
        _check(res, [[op(arb(a.lo[i])), op(arb(a.hi[i]))] for i in range(a.shape[0])])


@settings(max_examples=examples(200), deadline=None)
@given(boxes(finite))
def test_sqr(a: Interval) -> None:
    cands = []
    for i in range(a.shape[0]):
        c = [arb(a.lo[i]) ** 2, arb(a.hi[i]) ** 2]
        if a.lo[i] <= 0 <= a.hi[i]:
            c.append(arb(0.0))
        cands.append(c)
    _check(a.sqr(), cands)
    _check(sqr(a), cands)


@settings(max_examples=examples(200), deadline=None)
@given(boxes(st.floats(min_value=0.0, max_value=1e12, allow_nan=False)))
def test_sqrt(a: Interval) -> None:
    _check(sqrt(a), [[arb(a.lo[i]).sqrt(), arb(a.hi[i]).sqrt()] for i in range(a.shape[0])])


def test_sqrt_domain() -> None:
    """Domain-restricted: the non-negative part only; wholly negative gives [0, 0]."""
    r = Interval(np.array([-4.0, -2.0]), np.array([9.0, -1.0])).sqrt()
    assert r.lo.tolist() == [0.0, 0.0]
    assert r.hi[0] >= 3.0 and r.hi[1] == 0.0


def _trig_candidates(lo: float, hi: float, fn: str) -> list[flint.arb]:
    f = flint.arb.sin if fn == "sin" else flint.arb.cos
    out = [f(arb(lo)), f(arb(hi))]
    # Interior extrema: sin at pi/2 + k pi, cos at k pi.
    offset = 0.5 if fn == "sin" else 0.0
    k0 = math.floor(lo / math.pi - offset) - 1
    k1 = math.ceil(hi / math.pi - offset) + 1
    for k in range(k0, k1 + 1):
        x = (k + offset) * ARB_PI
        if bool(arb(lo) <= x) and bool(x <= arb(hi)):
            out.append(arb(1.0 if k % 2 == 0 else -1.0))  # exactly +-1 there
    return out


@settings(max_examples=examples(300), deadline=None)
@given(boxes(small))
def test_sin_cos(a: Interval) -> None:
    for fn, res in (("sin", sin(a)), ("cos", cos(a))):
        cands = [_trig_candidates(a.lo[i], a.hi[i], fn) for i in range(a.shape[0])]
        for i, c in enumerate(cands):
            if a.hi[i] - a.lo[i] >= 2 * math.pi:
                assert res.lo[i] == -1 and res.hi[i] == 1
                continue
            lo, hi = float(res.lo[i]), float(res.hi[i])
            for v in c:
                assert inside_unit(v, lo, hi), (fn, a.lo[i], a.hi[i], v, lo, hi)
            # tight within the library slack (2**-52) plus rounding
            vmin = min(float(v.mid()) for v in c)
            vmax = max(float(v.mid()) for v in c)
            assert vmin - lo <= 2**-51 and hi - vmax <= 2**-51


@pytest.mark.parametrize("k", range(-6, 7))
def test_trig_at_extrema(k: int) -> None:
    """Intervals ending just before or after an extremum: the extremum is found."""
    for fn, off in (("sin", 0.5), ("cos", 0.0)):
        x = (k + off) * math.pi
        for lo, hi in ((x - 1e-3, x + 1e-3), (x - 1e-3, x - 1e-12), (x + 1e-12, x + 0.5)):
            res = (sin if fn == "sin" else cos)(Interval(np.array([lo]), np.array([hi])))
            for v in _trig_candidates(lo, hi, fn):
                assert inside(v, float(res.lo[0]), float(res.hi[0]))


def test_constants_enclose() -> None:
    assert inside(ARB_PI / 180, float(DEG.lo), float(DEG.hi))


def test_entire_products() -> None:
    """0 * inf counts as 0; the product of the entire line with [0, 0] is [0, 0]."""
    whole = Interval(np.array([-np.inf]), np.array([np.inf]))
    zero = Interval(np.array([0.0]), np.array([0.0]))
    p = whole * zero
    assert p.lo[0] <= 0 <= p.hi[0] and abs(p.lo[0]) < 1e-300 and abs(p.hi[0]) < 1e-300
    q = Interval(np.array([0.0]), np.array([1.0])) * Interval(np.array([2.0]), np.array([np.inf]))
    assert q.lo[0] <= 0 and q.hi[0] == np.inf
    assert not np.isnan((whole * whole).lo).any()


def test_numpy_on_the_left() -> None:
    a = Interval(np.array([1.0, 2.0]), np.array([3.0, 4.0]))
    r = np.array([2.0, -1.0]) * a
    assert isinstance(r, Interval)
    assert r.lo[0] <= 2.0 and r.hi[0] >= 6.0 and r.lo[1] <= -4.0 and r.hi[1] >= -2.0


# --- gradients and the centered form ----------------------------------------------------


def _f(x):  # type: ignore[no-untyped-def]
    """A function of the engine's kind: a rotated leg's cosine with a fixed axis."""
    c, s = cos(x[0]), sin(x[0])
    ab = (1.0 + x[1] * c, 0.5 + x[1] * s, 1.0 + 0.0 * x[0])
    num = ab[0] * 0.6 + ab[1] * 0.8
    return num / sqrt(sqr(ab[0]) + sqr(ab[1]) + sqr(ab[2]))


def _f_float(t: float, r: float) -> float:
    ab = np.array([1 + r * math.cos(t), 0.5 + r * math.sin(t), 1.0])
    return float(ab @ [0.6, 0.8, 0.0] / np.linalg.norm(ab))


@settings(max_examples=examples(100), deadline=None)
@given(
    st.floats(-3, 3),
    st.floats(0, 0.5),
    st.floats(0.2, 2.0),
    st.floats(0, 0.5),
    st.integers(0, 2**31),
)
def test_gradient_encloses_samples(t0: float, tw: float, r0: float, rw: float, seed: int) -> None:
    """Value, gradient and centered form enclose the function and its derivatives."""
    lo = np.array([[t0], [r0]])
    hi = lo + np.array([[tw], [rw]])
    x = Gradient.variables(Interval(lo, hi))
    f = _f(x)
    mid = 0.5 * (lo + hi)
    fm = _f([Interval(mid[0]), Interval(mid[1])])
    cen = centered(f, fm, lo, hi, mid)
    rng = np.random.default_rng(seed)
    for _ in range(30):
        t = rng.uniform(lo[0, 0], hi[0, 0])
        r = rng.uniform(lo[1, 0], hi[1, 0])
        v = _f_float(t, r)
        tol = 1e-12
        assert f.v.lo[0] - tol <= v <= f.v.hi[0] + tol
        assert cen.lo[0] - tol <= v <= cen.hi[0] + tol
        h = 1e-6
        dt = (_f_float(t + h, r) - _f_float(t - h, r)) / (2 * h)
        dr = (_f_float(t, r + h) - _f_float(t, r - h)) / (2 * h)
        # the derivative at an interior point lies in the enclosure over the box
        assert f.d.lo[0, 0] - 1e-6 <= dt <= f.d.hi[0, 0] + 1e-6
        assert f.d.lo[1, 0] - 1e-6 <= dr <= f.d.hi[1, 0] + 1e-6


def test_centered_form_is_second_order() -> None:
    """Halving the box divides the centered form's excess by about four."""
    excess = []
    for w in (0.1, 0.05, 0.025):
        lo = np.array([[0.3], [1.0]])
        hi = lo + w
        f = _f(Gradient.variables(Interval(lo, hi)))
        mid = 0.5 * (lo + hi)
        cen = centered(f, _f([Interval(mid[0]), Interval(mid[1])]), lo, hi, mid)
        ts, rs = np.meshgrid(
            np.linspace(lo[0, 0], hi[0, 0], 41), np.linspace(lo[1, 0], hi[1, 0], 41)
        )
        vals = [_f_float(t, r) for t, r in zip(ts.ravel(), rs.ravel(), strict=True)]
        excess.append((cen.hi[0] - cen.lo[0]) - (max(vals) - min(vals)))
    assert excess[1] < 0.35 * excess[0] and excess[2] < 0.35 * excess[1]


@pytest.mark.parametrize("size", [5, 3000, 200_000])
def test_outward_steps_are_nextafter(size: int) -> None:
    """``up`` and ``down`` step to the neighbouring float exactly as np.nextafter does,
    zeros, infinities, NaN, subnormals and the largest floats included, on arrays small
    (np.nextafter itself) and large (the step on the bits)."""
    special = [0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, -5e-324, 2.2250738585072014e-308]
    special += [-2.2250738585072014e-308, 1.7976931348623157e308, -1.7976931348623157e308]
    rng = np.random.default_rng(size)
    x = rng.standard_normal(size) * 10.0 ** rng.integers(-320, 308, size)
    x[: len(special)] = special[:size]
    with np.errstate(over="ignore"):
        for step, towards in ((up, np.inf), (down, -np.inf)):
            got, want = step(x), np.nextafter(x, towards)
            same = (got.view(np.int64) == want.view(np.int64)) | (np.isnan(got) & np.isnan(want))
            assert same.all(), x[~same][:5]
            assert step(x[3:4].reshape(())) == np.nextafter(x[3], towards)
