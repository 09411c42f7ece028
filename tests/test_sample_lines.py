"""The roots on a graph box's sample lines guessed from their neighbours, against closed forms.

``contour._predicted_roots`` solves a few lines of each box from the box's sides
and tries the others at their neighbours' interpolation first.  The truth here:
slacks whose zero set is a known curve, ``c = phi(t)`` (the graph's coordinate
``c`` against the other one ``t``), so each line's root is ``phi(t)`` clamped to
the box (the whole line feasible or infeasible where the curve leaves it).  Every
root must be within the accuracy asked of that, as ``_roots``' are, with fewer
slack points.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray

from gough_design.certify.contour import ContourStats, _predicted_roots, _roots

Phi = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (t, box) -> the curve's c


def lines(
    boxes: int, per_box: int, width: float = 1.0
) -> tuple[NDArray[np.int64], np.ndarray, np.ndarray, np.ndarray]:
    """``per_box`` lines a box, equally spaced in ``t`` over box ``k``'s ``[k width, (k +
    1) width]`` (both sides), each across ``c`` from 0 to 1: owner, a, b, t."""
    owner = np.repeat(np.arange(boxes, dtype=np.int64), per_box)
    t = width * (owner + np.tile(np.linspace(0.0, 1.0, per_box), boxes))
    return owner, np.zeros(len(owner)), np.ones(len(owner)), t


def slack_of(phi: Phi, axis: int, increasing: bool) -> Callable[..., np.ndarray]:
    """A slack monotone along ``axis`` whose zero set is ``c = phi(t)``: ``c - phi``
    (increasing in c) or ``phi - c``; c is R1 for axis 0, r1 for axis 1."""

    def slack(R1: np.ndarray, r1: np.ndarray, owner: NDArray[np.int64]) -> np.ndarray:
        c, t = (R1, r1) if axis == 0 else (r1, R1)
        v = c - phi(t, owner)
        return v if increasing else -v

    return slack


def truth(phi: Phi, owner: NDArray[np.int64], a: np.ndarray, b: np.ndarray, t: np.ndarray):  # type: ignore[no-untyped-def]
    """The end of the feasible part of each line: the curve, clamped to the line."""
    return np.clip(phi(t, owner), a, b)


def run(  # type: ignore[no-untyped-def]
    phi: Phi,
    per_box: int,
    boxes: int,
    axis: int,
    increasing: bool,
    step: int,
    acc: float,
    width: float = 1.0,
):
    owner, a, b, t = lines(boxes, per_box, width)
    ax = np.full(len(owner), axis, np.int64)
    inc = np.full(len(owner), increasing)
    slack = slack_of(phi, axis, increasing)
    guessed, solved = ContourStats(), ContourStats()
    got = _predicted_roots(slack, owner, a, b, t, ax, inc, acc, guessed, step)
    plain = _roots(slack, owner, a, b, t, ax, inc, acc, solved)
    return got, plain, truth(phi, owner, a, b, t), guessed, solved


def smooth(t: np.ndarray, box: np.ndarray) -> np.ndarray:
    return 0.5 + 0.3 * np.sin(3.0 * t) + 0.05 * t * t


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("increasing", [True, False])
@pytest.mark.parametrize("step", [2, 4, 8, 16])
def test_smooth_curves(axis: int, increasing: bool, step: int) -> None:
    # Boxes 1e-4 wide in t, 13 lines each: the curve bends by ~1e-11 between lines
    # (as the sample lines of a region are spaced: chords within the tolerance).
    acc = 1e-9
    got, plain, want, guessed, solved = run(smooth, 13, 20, axis, increasing, step, acc, 1e-4)
    assert np.all(np.abs(got - want) <= acc)
    assert np.all(np.abs(plain - want) <= acc)
    # Every guess holds: the lines guessed take two slack points each, the others
    # what _roots takes a line (here the same on every line).
    assert guessed.extra.get("guesses_missed", 0) == 0
    k = np.arange(13)
    coarse = int(np.sum((k % step == 0) | (k == 12)))
    per_line = solved.slack_points / (20 * 13)
    assert per_line > 2
    assert guessed.slack_points == 20 * (coarse * per_line + 2 * (13 - coarse))


def test_curves_leaving_the_box_and_kinks() -> None:
    # Curves that leave the box through its sides (clamped roots next to guessed
    # lines), a kink (the interpolation misses there) and a step (the same).
    def phi(t: np.ndarray, box: np.ndarray) -> np.ndarray:
        out = np.where(box == 0, 1.6 * t - 0.3, 0.5 + 0.8 * np.abs(t - 0.37))
        out = np.where(box == 2, np.where(t < 0.52, 0.2, 0.7), out)
        return np.where(box == 3, 0.5 + 0.2 * np.sin(40.0 * t), out)

    acc = 1e-9
    for per_box in (2, 3, 9, 25):
        got, _, want, guessed, _ = run(phi, per_box, 4, 0, True, 8, acc)
        assert np.all(np.abs(got - want) <= acc)
    assert guessed.extra.get("guesses_missed", 0) > 0  # the kinks and steps were missed


def test_a_guess_is_kept_only_where_the_slack_brackets_it() -> None:
    # A slack whose sign is wrong near the curve on some lines (an adversary to the
    # interpolation: its root is not where the neighbours say): the roots still follow
    # the slack's own sign changes.
    def phi(t: np.ndarray, box: np.ndarray) -> np.ndarray:
        return 0.5 + 0.1 * t + np.where(np.isclose(t % 0.25, 0.125), 3e-9, 0.0)

    acc = 1e-9
    got, _, want, _, _ = run(phi, 9, 3, 0, True, 4, acc)
    assert np.all(np.abs(got - want) <= acc)


@given(
    amp=st.floats(0.0, 0.6),
    freq=st.floats(0.0, 20.0),
    shift=st.floats(-1.0, 1.0),
    per_box=st.integers(1, 30),
    step=st.sampled_from([2, 4, 8, 16, 32]),
    increasing=st.booleans(),
    acc=st.sampled_from([1e-12, 1e-9, 1e-6]),
    width=st.sampled_from([1.0, 1e-2, 1e-4]),
)
def test_random_curves(
    amp: float,
    freq: float,
    shift: float,
    per_box: int,
    step: int,
    increasing: bool,
    acc: float,
    width: float,
) -> None:
    def phi(t: np.ndarray, box: np.ndarray) -> np.ndarray:
        return 0.5 + shift * (t - 0.5) + amp * np.sin(freq * t + box)

    got, plain, want, _, _ = run(phi, per_box, 3, 1, increasing, step, acc, width)
    assert np.all(np.abs(got - want) <= acc)
    assert np.all(np.abs(plain - want) <= acc)
    owner, a, b, t = lines(3, per_box, width)
    ax = np.ones(len(owner), np.int64)
    inc = np.full(len(owner), increasing)
    near = _roots(slack_of(phi, 1, increasing), owner, a, b, t, ax, inc, acc, ContourStats(), True)
    assert np.all(np.abs(near - want) <= acc)


@pytest.mark.parametrize("width", [1.0, 1e-3])
def test_the_local_secant(width: float) -> None:
    # _roots' local estimate (the secant of the last pair about the estimate) against
    # Illinois' from the bracket's ends: the same roots to the accuracy, in fewer slack
    # points on a curved slack (its first secant from the ends is far off).
    def phi(t: np.ndarray, box: np.ndarray) -> np.ndarray:
        return 0.5 + 0.3 * np.sin(3.0 * t / width)

    def slack(R1: np.ndarray, r1: np.ndarray, owner: NDArray[np.int64]) -> np.ndarray:
        return np.exp(6.0 * R1) - np.exp(6.0 * phi(r1, owner))  # curved along the line

    owner, a, b, t = lines(4, 25, width)
    ax = np.zeros(len(owner), np.int64)
    inc = np.ones(len(owner), bool)
    want = truth(phi, owner, a, b, t)
    acc = 1e-10
    plain, near = ContourStats(), ContourStats()
    r0 = _roots(slack, owner, a, b, t, ax, inc, acc, plain)
    r1 = _roots(slack, owner, a, b, t, ax, inc, acc, near, True)
    assert np.all(np.abs(r0 - want) <= acc) and np.all(np.abs(r1 - want) <= acc)
    assert near.slack_points < plain.slack_points
