"""Long workspaces in chunks: the region of a workspace is the intersection of its parts'.

A design is correct on a workspace when it is correct on each of its pieces,
so the correct region of a union of segments (and boxes) is the intersection
of the regions of any partition of it.  :func:`region_in_chunks` cuts the
segments into chunks of consecutive moves (the boxes go with the first),
computes each chunk's region with :func:`~gough_design.region.correct_region`
(in this process, or as tasks of a dask.distributed client: ``region
--workers N`` / ``--scheduler ADDRESS``), and intersects them as they come.
At most a few chunks are in flight at once, so a worker holds one chunk and
this process the intersection so far.

What the answer promises: every boundary point lies within the tolerance of
the true boundary of some chunk's region, and on the boundary of the
intersection of the chunks' computed regions; parts and holes thinner than
the tolerance are dropped, as ``region`` drops them.  Where two chunks'
boundaries cross at a small angle, the crossing point may lie farther than
the tolerance from the true corner (by the tolerance over the sine of the
angle), as where two curves of one region cross; the faces there are kept or
dropped by the chunks' polygons, not by a verdict at a sample point.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any

import shapely
from shapely.geometry.base import BaseGeometry

from .problem import Problem
from .progress import Progress
from .region import (  # the region's own finish
    Region,
    _as_multipolygon,
    _clip,
    _without_slivers,
    correct_region,
    region_method,
    require_exact,
    resolve_tolerance,
    sliver_width,
    working_tolerance,
)

__all__ = ["MOVES", "chunk_problems", "region_in_chunks"]

#: Moves per chunk by default: about 2 s of one core each on a random walk.
MOVES = 20_000


def chunk_problems(problem: Problem, moves: int = MOVES) -> Iterator[Problem]:
    """The problem cut into chunks of ``moves`` consecutive segments (boxes in the first).

    Each chunk is the problem with a part of its workspace; it is not
    validated again (the whole was): a chunk of G0 moves alone may have no
    path speed, which ``along_path`` would refuse in a file.

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> [len(p.segments) for p in chunk_problems(demo_problem(), 2)]
    [2, 1]
    """
    if moves < 1:
        raise ValueError("moves must be >= 1")
    segments = problem.segments
    if len(segments) <= moves:
        yield problem
        return
    for start in range(0, len(segments), moves):
        boxes = problem.boxes if start == 0 else ()
        yield problem.on(problem.workspace.part(segments[start : start + moves], boxes))


def _polygonal(geometry: BaseGeometry) -> BaseGeometry:
    """The polygons of an overlay's answer (lines and points where regions touch dropped)."""
    parts = [g for g in shapely.get_parts(geometry) if g.geom_type == "Polygon" and not g.is_empty]
    return _as_multipolygon(parts) if parts else shapely.MultiPolygon()


def _regions_of(part: Problem, tolerance: float | None) -> Region:
    return correct_region(part, tolerance)


def region_in_chunks(
    problem: Problem,
    tolerance: float | None = None,
    *,
    moves: int = MOVES,
    client: Any = None,
    progress: Progress | None = None,
    window: int | None = None,
) -> Region:
    """The correct region of every plane, the workspace computed in chunks of ``moves``.

    Parameters
    ----------
    problem : Problem
    tolerance : float, optional
        As :func:`~gough_design.region.correct_region`'s, for every chunk.
    moves : int
        Segments per chunk.
    client : distributed.Client, optional
        Where the chunks run; ``None``: one after the other in this process.
    window : int, optional
        The most chunks in flight (default: two per worker thread).

    Examples
    --------
    One segment per chunk: the boundaries within the tolerance (2.8e-6) of each other.

    >>> from gough_design import demo_problem
    >>> whole = correct_region(demo_problem())[None]
    >>> chunked = region_in_chunks(demo_problem(), moves=1)[None]
    >>> bool(shapely.hausdorff_distance(whole.boundary, chunked.boundary) < 2.8e-6)
    True
    """
    require_exact(problem)  # here, not on a worker: its error reaches the caller whole
    asked = resolve_tolerance(problem, tolerance)
    keys = problem.plane_keys
    total = -(-max(len(problem.segments), 1) // moves)
    say = progress or (lambda share, text: None)
    acc: dict[int | None, BaseGeometry] = {}
    done = 0

    def fold(regions: Mapping[int | None, BaseGeometry]) -> None:
        nonlocal done
        for key in keys:
            region = regions[key]
            acc[key] = region if key not in acc else _polygonal(acc[key].intersection(region))
        done += 1
        say(done / total, f"{done}/{total} chunks")

    def empty() -> bool:  # once every plane is empty, no chunk can change the answer
        return len(acc) == len(keys) and all(g.is_empty for g in acc.values())

    parts = chunk_problems(problem, moves)
    if client is None:
        for part in parts:
            fold(correct_region(part, tolerance))
            if empty():
                break
    else:
        _run(client, parts, tolerance, fold, empty, window)
    say(1.0, "done")
    width = max(sliver_width(problem, asked), asked)
    return Region(
        {key: _without_slivers(_clip(acc[key], problem.plane.bounds), width) for key in keys},
        problem,
        tolerance=asked,
        working_tolerance=working_tolerance(problem, asked),
        method=region_method(problem),
    )


def _run(
    client: Any,
    parts: Iterator[Problem],
    tolerance: float | None,
    fold: Callable[[Mapping[int | None, BaseGeometry]], None],
    empty: Callable[[], bool],
    window: int | None,
) -> None:
    """The chunks as tasks, a window at a time, folded in as they finish."""
    from distributed import as_completed

    if window is None:
        threads = sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values())
        window = max(2, 2 * threads)

    def submit(part: Problem) -> Any:
        return client.submit(_regions_of, part, tolerance, pure=False)

    first = [submit(p) for _, p in zip(range(window), parts, strict=False)]
    pending = as_completed(first)  # type: ignore[no-untyped-call]
    try:
        for future in pending:
            try:
                regions = future.result()
            except Exception as exc:  # KilledWorker, a lost scheduler, ...
                raise OSError(
                    f"the cluster could not compute a chunk: {type(exc).__name__}: {exc}"
                ) from None
            future.release()
            fold(regions)
            if empty():
                break
            for part in parts:
                pending.add(submit(part))  # type: ignore[no-untyped-call]
                break
    finally:
        if pending.futures:
            client.cancel(list(pending.futures))
