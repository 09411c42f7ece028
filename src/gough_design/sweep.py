"""Sweeps: one correct region per point of a grid over numbers of the problem file.

A problem file with ``[[sweep]]`` tables (:mod:`gough_design.sweep_settings`)
names numbers of the file and the values each takes; the grid is their
product.  Grid point ``k``'s problem is the file with those values written in,
loaded and validated as any file (:meth:`Sweep.problem`), so its *slice* is
exactly what ``region`` answers on that file.

The engine (:func:`run_sweep`) computes the slices on a dask.distributed
client (or, without one, in this process), streams each finished slice to
``DIR/slices/<k>.json`` (written atomically, so a slice file is whole or
absent), and then assembles the answers from those files, one at a time
(:func:`assemble`): memory stays bounded whatever the grid size.  A run
stopped midway resumes (``resume=True``) with the grid points that have no
slice file.  A worker lost mid-run costs only its tasks: the scheduler runs
them again, and since a slice is a file named by its grid point, a task that
ran twice still gives one slice.

The best node of a slice is the centre of the region's largest inscribed
circle (shapely's ``maximum_inscribed_circle``, found to a thousandth of a
percent of the rectangle's diagonal); its ``margin`` is that centre's exact
distance to the region's boundary, the margin ``choose`` gives a node.  The
best design of the sweep is the grid point and node of the largest margin
(per-leg planes: a grid point's margin is the smallest over its planes).

dask is imported only by :func:`run_sweep`'s caller (the ``sweep`` command),
never by this module: no other command pays for it.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
import os
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import shapely
from shapely.geometry.base import BaseGeometry

from .errors import ArgumentError, GoughDesignError, OutputError, ProblemError
from .io.atomic import atomic_file, ensure_directory, write_json
from .load import parse_problem, read_toml
from .problem import Problem
from .sweep_settings import Axis, grid_size, grid_values, parse_sweeps, write_values

if TYPE_CHECKING:
    from .progress import Progress

__all__ = [
    "Summary",
    "Sweep",
    "assemble",
    "batch_size",
    "best_node",
    "compute_batch",
    "compute_slice",
    "read_slice",
    "read_sweep",
    "run_sweep",
    "singular_design",
    "singular_warning",
    "slice_of",
    "validate",
    "write_slice",
]

#: The precision of the largest inscribed circle's centre, as a share of the diagonal.
CIRCLE_PRECISION = 1e-5


@dataclass(frozen=True, eq=False)
class Sweep:
    """A problem document and its sweep axes.

    Attributes
    ----------
    data : mapping
        The parsed TOML document (with its ``[[sweep]]`` tables).
    base : str
        The folder ``[[trajectory]]`` files are relative to: the problem
        file's, as an absolute path (:func:`read_sweep`), so that a worker
        started in another folder reads the same files.
    axes : tuple of Axis
    text : str
        The file's text (its digest names the sweep in ``DIR/sweep.json``).
    """

    data: Mapping[str, Any]
    base: str
    axes: tuple[Axis, ...]
    text: str = field(default="", repr=False)

    @property
    def size(self) -> int:
        """The number of grid points."""
        return grid_size(self.axes)

    def values(self, index: int) -> tuple[float | int, ...]:
        """The swept values of grid point ``index``."""
        return grid_values(self.axes, index)

    def problem(self, index: int, memo: dict[Any, Any] | None = None) -> Problem:
        """Grid point ``index``'s problem: the file with its values written in, validated.

        ``memo``: a dict kept across calls, in which the moves of the
        tables no axis changes are read once (:func:`~gough_design.load.parse_problem`).

        Raises
        ------
        ProblemError
            Named by the file's key, prefixed with the grid point and its values.
        """
        values = self.values(index)
        try:
            return parse_problem(write_values(self.data, self.axes, values), self.base, memo=memo)
        except ProblemError as exc:
            raise ProblemError(exc.key, f"{exc.message} (at {self.describe(index)})") from None

    def describe(self, index: int) -> str:
        """``"grid point 3: robot.base_pairs.half_spacing_deg = 20"``."""
        pairs = ", ".join(
            f"{a.key} = {v}" for a, v in zip(self.axes, self.values(index), strict=True)
        )
        return f"grid point {index}: {pairs}"

    def digest(self, tolerance: float | None) -> str:
        """What names this sweep in ``DIR/sweep.json``: what it computes (the file's text,
        its trajectory files' bytes and the tolerance), not where the files are nor how
        their paths were spelled."""
        h = hashlib.sha256(self.text.encode("utf-8"))
        h.update(repr(tolerance).encode())
        for t in self.data.get("trajectory", []):
            with contextlib.suppress(OSError, TypeError, KeyError):
                with open(Path(self.base, t["file"]), "rb") as f:
                    h.update(f"\0file {os.fstat(f.fileno()).st_size}\0".encode())
                    for block in iter(lambda: f.read(1 << 20), b""):
                        h.update(block)
        return h.hexdigest()


def read_sweep(path: str | Path, raw: bytes | None = None) -> Sweep:
    """Read a problem file with ``[[sweep]]`` tables; its problem is validated as written.

    ``raw``: the file's bytes, already read (standard input: ``path`` is then
    its name in messages, and trajectory files are relative to the working
    directory).  The folder trajectory files are relative to is made
    absolute here, once: the grid points' problems are loaded by workers
    that may run in another folder.

    Raises
    ------
    ProblemError
        The file is bad (as for any command), or it has no ``[[sweep]]`` table.
    """
    from .load import load_problem, read_problem  # the file's own errors, as every command's

    if raw is None:
        path = Path(path)
        load_problem(path)
        text = path.read_text(encoding="utf-8")
        base = path.parent.resolve()
    else:
        base = Path.cwd()
        read_problem(raw, str(path), base=base)
        text = raw.decode("utf-8")
    data = read_toml(text)
    axes = parse_sweeps(data)
    if not axes:
        raise ProblemError(
            "sweep", 'no [[sweep]] table; add one, e.g. key = "constraint.1.max", values = [...]'
        )
    return Sweep(data, str(base), axes, text)


#: Grids of up to this many points have every grid point's problem loaded before a run
#: starts (a fraction of a percent of the sweep's CPU: bench/bench_sweep_validate.py).
FULL_VALIDATION = 100_000


def validate(sweep: Sweep, *, limit: int | None = None, progress: Progress | None = None) -> None:
    """Load the problem of every grid point, before anything is written or any cluster starts.

    The moves of the tables no axis changes (``[[segment]]`` lists,
    ``[[trajectory]]`` files) are read once (a ``memo``,
    :meth:`Sweep.problem`): what is left is the tables a grid point changes.  A grid
    of more than ``limit`` points (default :data:`FULL_VALIDATION`) loads
    instead every value of every axis (the others at their first value), the
    grid's last point, and every combination of the values of axes in one
    table (``constraint.2.min`` with ``constraint.2.max``: where ``min`` >
    ``max`` is caught); a refusal that only values of two tables cause
    together is then found when its grid point runs.  ``progress(share,
    text)`` is told every 256 grid points.
    """
    limit = FULL_VALIDATION if limit is None else limit
    memo: dict[Any, Any] = {}
    if sweep.size <= limit:
        for index in range(sweep.size):
            sweep.problem(index, memo)
            if progress is not None and index % 256 == 255:
                progress((index + 1) / sweep.size, f"loaded {index + 1}/{sweep.size} grid points")
        return
    strides = [
        math.prod(len(a.values) for a in sweep.axes[j + 1 :]) for j in range(len(sweep.axes))
    ]
    seen: set[int] = set()

    def check(index: int) -> None:
        if index not in seen:
            seen.add(index)
            sweep.problem(index, memo)

    for j, axis in enumerate(sweep.axes):
        for k in range(len(axis.values)):
            check(k * strides[j])  # the other axes at their first value
    check(sweep.size - 1)
    groups: dict[tuple[str | int, ...], list[int]] = {}
    for j, axis in enumerate(sweep.axes):
        groups.setdefault(_table_of(axis.path), []).append(j)
    for members in groups.values():
        if len(members) < 2:
            continue
        counts = [len(sweep.axes[j].values) for j in members]
        if math.prod(counts) > limit:
            continue  # (a table of several long axes: its combinations found as they run)
        for ks in itertools.product(*(range(n) for n in counts)):
            check(sum(k * strides[j] for k, j in zip(ks, members, strict=True)))


def _table_of(path: tuple[str | int, ...]) -> tuple[str | int, ...]:
    """The table a swept number is in: ``("constraint", 1)``, ``("robot",)``, ``("plane",)``."""
    for n, step in enumerate(path):
        if isinstance(step, int):
            return path[: n + 1]
    return path[:1]


# --- one slice ---------------------------------------------------------------------------


def best_node(region: BaseGeometry, diagonal: float) -> tuple[float, float, float] | None:
    """``(R1, r1, margin)``: the centre of the largest inscribed circle, its distance to the
    boundary; ``None`` for an empty region.

    Examples
    --------
    >>> import shapely
    >>> R1, r1, margin = best_node(shapely.box(0, 0, 2, 2).difference(shapely.box(0, 0, 1, 1)), 3)
    >>> round(R1, 3), round(r1, 3), round(margin, 3)
    (1.414, 1.414, 0.586)
    """
    if region.is_empty or region.area == 0:
        return None
    circle = shapely.maximum_inscribed_circle(region, CIRCLE_PRECISION * diagonal)
    x, y = shapely.get_coordinates(circle)[0]
    margin = float(shapely.distance(shapely.Point(x, y), region.boundary))
    if not shapely.contains_xy(region, x, y):  # a degenerate sliver: no interior point found
        return None
    return float(x), float(y), margin


def slice_of(problem: Problem, tolerance: float | None) -> list[dict[str, Any]]:
    """The records of one grid point: one per design plane (its region as WKB, its best node)."""
    from .region import correct_region

    regions = correct_region(problem, tolerance)
    diagonal = problem.plane.diagonal
    rows: list[dict[str, Any]] = []
    for key, region in regions.items():
        node = best_node(region, diagonal)
        rows.append(
            {
                "leg": key,
                "area": float(region.area),
                "empty": bool(region.is_empty),
                "R1": None if node is None else node[0],
                "r1": None if node is None else node[1],
                "margin": None if node is None else node[2],
                "wkb": shapely.to_wkb(region, hex=True),
            }
        )
    return rows


def compute_slice(
    data: Mapping[str, Any],
    base: str,
    axes: tuple[Axis, ...],
    index: int,
    tolerance: float | None,
) -> dict[str, Any]:
    """Grid point ``index``'s slice record, as written to ``DIR/slices/<index>.json``.

    This is the task a worker runs.  Bad input is returned (``"error"``), not
    raised: the message then reaches the command whole, whatever pickling
    does to exception types.
    """
    sweep = Sweep(data, base, axes)
    started = time.perf_counter()
    try:
        rows = slice_of(sweep.problem(index), tolerance)
    except GoughDesignError as exc:
        return {"index": index, "error": str(exc)}
    return {
        "index": index,
        "values": list(sweep.values(index)),
        "planes": rows,
        "seconds": time.perf_counter() - started,
    }


#: A worker's parsed documents, by the digest of their text: a worker parses a sweep's file
#: once, whatever the number of its tasks (the last few sweeps' documents are kept).
_DOCUMENTS: dict[str, dict[str, Any]] = {}


def _document(text: str, is_json: bool = False) -> dict[str, Any]:
    """The parsed document of ``text`` (TOML, or JSON), parsed once per process."""
    key = hashlib.sha256(text.encode("utf-8")).hexdigest() + ("j" if is_json else "t")
    data = _DOCUMENTS.get(key)
    if data is None:
        data = json.loads(text) if is_json else read_toml(text)
        if len(_DOCUMENTS) >= 4:
            _DOCUMENTS.pop(next(iter(_DOCUMENTS)))
        _DOCUMENTS[key] = data
    return data


#: A file's text up to this many characters travels with each task; a longer one is
#: parsed by a task of its own, whose result (on a worker) the batches depend on.
INLINE_TEXT = 1 << 16


def _batch_on_worker(
    document: str | dict[str, Any],
    is_json: bool,
    base: str,
    axes: tuple[Axis, ...],
    indices: list[int],
    tolerance: float | None,
) -> list[dict[str, Any]]:
    """:func:`compute_batch` on ``document``: the file's text (parsed once per worker), or
    the parsed document (the result of the task that parsed a long file)."""
    data = _document(document, is_json) if isinstance(document, str) else document
    return compute_batch(data, base, axes, indices, tolerance)


def compute_batch(
    data: Mapping[str, Any],
    base: str,
    axes: tuple[Axis, ...],
    indices: list[int],
    tolerance: float | None,
) -> list[dict[str, Any]]:
    """The slice records of a batch of grid points, in order (the task a worker runs).

    A grid point is some tens of milliseconds of work, as much as a dask
    task's own cost (scheduling, the task's arguments, its result sent back):
    a task of several grid points pays that cost once.  The batch stops at
    the first bad grid point, whose record (``"error"``) is the last.
    """
    out: list[dict[str, Any]] = []
    for index in indices:
        record = compute_slice(data, base, axes, index, tolerance)
        out.append(record)
        if "error" in record:
            break
    return out


#: The most grid points in one task: a lost worker costs at most this many (times its
#: tasks in flight), and the progress bar moves at least every this many.
MAX_BATCH = 32


def batch_size(remaining: int, threads: int) -> int:
    """Grid points for the next task: the ``remaining`` points not yet given to a task,
    shared among twice the worker ``threads``, at most :data:`MAX_BATCH`.

    The batches shrink as the run goes (guided self-scheduling): the first
    ones are large (a task's cost paid once for many grid points), the last
    ones a grid point or two, so the workers finish together.

    Examples
    --------
    >>> batch_size(100, 2), batch_size(75, 2), batch_size(3, 2), batch_size(10**7, 2)
    (25, 19, 1, 32)
    """
    return max(1, min(MAX_BATCH, math.ceil(remaining / (2 * max(1, threads)))))


# --- the run -----------------------------------------------------------------------------


@dataclass
class Summary:
    """What a run did: grid points in all, computed now, found done, and the seconds taken."""

    size: int
    computed: int
    reused: int
    seconds: float
    best: dict[str, Any] = field(default_factory=dict)  #: ``best.json``'s content


def slice_path(directory: Path, index: int) -> Path:
    """``DIR/slices/<index>.json``."""
    return directory / "slices" / f"{index}.json"


def write_slice(directory: Path, record: Mapping[str, Any]) -> None:
    """Write a slice record to its file: a temporary file renamed over it, not fsync'ed.

    The rename keeps the file whole or absent if this process dies; an
    fsync per slice (a sizeable share of a small sweep's time on a busy
    disk) is left out, since a slice that a power cut empties is found empty by
    :func:`missing` and computed again on resuming (``resume=True``).  The answers built
    from the slices are written with fsync (:func:`assemble`).
    """
    path = slice_path(directory, int(record["index"]))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(record, allow_nan=False), encoding="utf-8")
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None


def _manifest(sweep: Sweep, tolerance: float | None) -> dict[str, Any]:
    return {
        "sweep": sweep.digest(tolerance),
        "size": sweep.size,
        "axes": [{"key": a.key, "values": list(a.values)} for a in sweep.axes],
        "tolerance": tolerance,
    }


#: The answers assembled from a sweep's slices (a run that starts afresh removes them first,
#: so that DIR never holds the answers of one sweep beside the slices of another).
ANSWERS = ("slices.csv", "slices.parquet", "best.json", "sweep.png", "sweep.svg")


def prepare(directory: Path, sweep: Sweep, tolerance: float | None, resume: bool) -> int:
    """Create ``DIR/slices``; check (``resume``) or start afresh ``DIR/sweep.json``.

    Starting afresh removes the slices and answers of an earlier sweep in
    ``DIR``; returns how many slices were removed.

    Raises
    ------
    ArgumentError
        ``field`` ``"resume"``: ``resume`` on a directory holding another
        sweep's slices.
    """
    manifest = _manifest(sweep, tolerance)
    path = directory / "sweep.json"
    slices = directory / "slices"
    if resume and slices.is_dir() and any(slices.glob("*.json")):
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = None
        if not isinstance(old, dict) or old.get("sweep") != manifest["sweep"]:
            raise ArgumentError(
                "resume",
                f"{directory} holds the slices of another sweep (another problem file, "
                "trajectory file, sweep or tolerance); start afresh (resume=False)",
            )
    ensure_directory(directory / "slices")
    removed = 0
    if not resume:
        for name in ANSWERS:
            with contextlib.suppress(FileNotFoundError):
                (directory / name).unlink()
        for old_slice in (directory / "slices").glob("*.json"):
            old_slice.unlink()
            removed += 1
    write_json(manifest, path)
    return removed


def _done(path: Path) -> bool:
    try:
        return path.stat().st_size > 0
    except OSError:
        return False


def missing(directory: Path, size: int) -> Iterator[int]:
    """The grid points without a slice file (or with an empty one), in order.

    One look-up per grid point as the run asks for the next one: no set of
    the grid's size is built (a grid may have 10^7 points).
    """
    return (k for k in range(size) if not _done(slice_path(directory, k)))


def _count_done(directory: Path, size: int) -> int:
    """How many grid points have a (non-empty) slice file, the directory read as a stream."""
    count = 0
    with os.scandir(directory / "slices") as entries:
        for entry in entries:
            stem, dot, ext = entry.name.partition(".")
            if ext == "json" and stem.isdigit() and int(stem) < size and _done(Path(entry.path)):
                count += 1
    return count


def run_sweep(
    sweep: Sweep,
    directory: str | Path,
    *,
    tolerance: float | None = None,
    client: Any = None,
    resume: bool = False,
    progress: Progress | None = None,
    on_slice: Callable[[int], None] | None = None,
    window: int | None = None,
    figure: bool = True,
    validated: bool = False,
    note: Callable[[str], None] | None = None,
) -> Summary:
    """Compute every missing slice into ``DIR/slices``, then :func:`assemble` the answers.

    Parameters
    ----------
    sweep : Sweep
    directory : path
        Created if missing.
    tolerance : float, optional
        As ``region``'s.
    client : distributed.Client, optional
        Where the tasks run; ``None``: one after the other in this process.
    resume : bool
        Keep the slices already in ``DIR`` (they must be this sweep's) and
        compute only the missing ones; else start afresh.
    progress : callable, optional
        ``progress(share, text)`` as each slice is written.
    on_slice : callable, optional
        ``on_slice(count)`` after the count-th slice of this run is written (tests).
    window : int, optional
        The most tasks in flight at once (memory bound: a task is at most
        :data:`MAX_BATCH` grid points); default four per worker thread, at
        least 8.
    figure : bool
        Draw ``sweep.png`` and ``sweep.svg`` (a second or more: tests leave them out).
    validated : bool
        :func:`validate` was called on ``sweep`` already (the command line
        does, before it starts a cluster); else it is called here, before
        ``DIR`` is touched.
    note : callable, optional
        ``note(text)``: what the run discards (the slices of an earlier sweep).

    Nothing is written in ``DIR`` before every grid point's problem has
    loaded (:func:`validate`); a run that starts afresh then removes what
    ``DIR`` holds of an earlier sweep.  Should a grid point be refused
    mid-run all the same (a grid beyond :data:`FULL_VALIDATION` points), the
    run's slices and ``sweep.json`` are removed (``DIR`` itself if the run
    created it).

    Raises
    ------
    ProblemError
        A grid point's problem is bad input (the message names it).
    ArgumentError
        ``field`` ``"resume"``: ``resume`` on a directory holding another
        sweep's slices.
    """
    directory = Path(directory)
    started = time.perf_counter()
    if not validated:
        validate(sweep)
    fresh = not directory.exists()
    removed = prepare(directory, sweep, tolerance, resume)
    if removed and note is not None:
        note(f"removed the {removed} slices of an earlier sweep in {directory}")
    todo = missing(directory, sweep.size)  # a generator: nothing of the grid's size is held
    reused = _count_done(directory, sweep.size)
    say = progress or (lambda share, text: None)
    done = 0

    def written(record: dict[str, Any]) -> None:
        nonlocal done
        if "error" in record:
            raise ProblemError("", record["error"])
        write_slice(directory, record)
        done += 1
        say((reused + done) / sweep.size, f"{reused + done}/{sweep.size} grid points")
        if on_slice is not None:
            on_slice(done)

    try:
        if client is None:
            for index in todo:
                written(compute_slice(sweep.data, sweep.base, sweep.axes, index, tolerance))
        else:
            _run_distributed(client, sweep, todo, sweep.size - reused, tolerance, written, window)
    except ProblemError:  # this sweep cannot finish: none of its files is worth keeping
        _remove_run(directory, fresh)
        raise
    best = assemble(directory, sweep, figure=figure)
    return Summary(sweep.size, done, reused, time.perf_counter() - started, best)


def _remove_run(directory: Path, fresh: bool) -> None:
    """Remove a refused run's slices and ``sweep.json`` (and ``DIR``, had the run created it)."""
    for done in (directory / "slices").glob("*.json"):
        with contextlib.suppress(OSError):
            done.unlink()
    for path in (directory / "slices", directory / "sweep.json", directory):
        if path == directory and not fresh:
            break
        with contextlib.suppress(OSError):  # only if empty: nothing but this run's files goes
            path.rmdir() if path.is_dir() else path.unlink()


def _run_distributed(
    client: Any,
    sweep: Sweep,
    todo: Iterator[int],
    count: int,
    tolerance: float | None,
    written: Callable[[dict[str, Any]], None],
    window: int | None,
) -> None:
    """Submit the ``count`` grid points of ``todo`` in batches (:func:`batch_size`), a window
    of tasks at a time; write each batch's slices as it comes, one by one.

    At most ``window`` tasks are in flight, so the scheduler's and this
    process's memory do not grow with the grid.  A task whose worker is lost
    is the scheduler's to run again (up to ``distributed.scheduler.
    allowed-failures`` times); one that still fails ends the run with one line
    (an ``OSError``: a resource failure, exit status 1).
    """
    from distributed import as_completed

    threads = sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values())
    if window is None:
        window = max(8, 4 * threads)
    remaining = count  # grid points not yet in a task
    # Each task carries the file's text, which a worker parses once (_document): no task
    # depends on another's result, so none waits for a worker holding it (a dependency
    # draws tasks to the worker holding it: measured, one worker did twice the other's
    # work), and a lost worker takes nothing but its own tasks with it.  A long file is
    # parsed by one task instead, so that its text is not in every task in flight; were
    # every worker holding its result lost, the scheduler would run that task again.  (A
    # document built in memory, with no text, travels as JSON.)
    text, is_json = (sweep.text, False) if sweep.text else (json.dumps(sweep.data), True)
    document: Any = text
    if len(text) > INLINE_TEXT:
        document = client.submit(_document, text, is_json, pure=False)
    batch_of: dict[str, list[int]] = {}

    started = 0  # tasks submitted

    def take() -> list[int]:
        nonlocal remaining, started
        # One grid point in each worker thread's first task: the progress bar moves after
        # one grid point's time, not after a first batch's (some 5-30 points).
        size = 1 if started < threads else batch_size(remaining, threads)
        batch = _take(todo, size)
        remaining -= len(batch)
        started += 1
        return batch

    def submit(batch: list[int]) -> Any:
        # pure=False: each batch one task (dask reruns it after a crash, not us)
        future = client.submit(
            _batch_on_worker,
            document,
            is_json,
            sweep.base,
            sweep.axes,
            batch,
            tolerance,
            pure=False,
        )
        batch_of[future.key] = batch
        return future

    first = []
    for _ in range(window):
        batch = take()
        if not batch:
            break
        first.append(submit(batch))
    pending = as_completed(first)  # type: ignore[no-untyped-call]
    try:
        for future in pending:
            batch = batch_of.pop(future.key)
            try:
                results = future.result()
            except Exception as exc:  # KilledWorker, a lost scheduler, ...
                where = sweep.describe(batch[0])
                if len(batch) > 1:
                    where += f" (and the {len(batch) - 1} other grid points of its task)"
                raise OSError(
                    f"the cluster could not compute {where}: {type(exc).__name__}: {exc}"
                ) from None
            future.release()
            for record in results:
                written(record)
            batch = take()
            if batch:
                pending.add(submit(batch))  # type: ignore[no-untyped-call]
    finally:
        if pending.futures:
            client.cancel(list(pending.futures))
        if document is not text:
            document.release()


def _take(items: Iterator[int], n: int) -> list[int]:
    out = []
    for _ in range(n):
        try:
            out.append(next(items))
        except StopIteration:
            break
    return out


# --- the answers -------------------------------------------------------------------------


def read_slice(directory: Path, index: int) -> dict[str, Any]:
    """Slice ``index``'s record from its file.

    Raises
    ------
    ProblemError
        The file is missing or not a slice (naming it).
    """
    path = slice_path(directory, index)
    try:
        record: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ProblemError(str(path), f"cannot read: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise ProblemError(str(path), f"not a slice file: {exc}") from None
    if record.get("index") != index or "planes" not in record:
        raise ProblemError(str(path), f"not the slice of grid point {index}")
    return record


def records(directory: Path, size: int) -> Iterator[dict[str, Any]]:
    """Every slice record, in grid order, one file at a time."""
    for index in range(size):
        yield read_slice(directory, index)


def _cell(x: Any) -> str:
    if x is None:
        return ""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return repr(x)
    return str(x)


#: The columns of ``slices.csv`` after the swept keys.
COLUMNS = ("leg", "area", "empty", "R1", "r1", "margin")


def assemble(directory: Path, sweep: Sweep, *, figure: bool = True) -> dict[str, Any]:
    """Write ``slices.csv``, ``slices.parquet``, ``best.json`` and ``sweep.png`` from the slices.

    The slices are read one at a time (the figure reads only the few it
    draws); the tables are streamed to their files.  Returns ``best.json``'s
    content (its ``index`` is ``None`` if every region is empty).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    keys = [a.key for a in sweep.axes]
    # a shared plane has no leg: no column of empty cells
    columns = COLUMNS if sweep.problem(0).plane_keys != (None,) else COLUMNS[1:]
    header = ["index", *keys, *columns]
    integer = [all(type(v) is int for v in a.values) for a in sweep.axes]  # kept integers
    schema = pa.schema(
        [pa.field("index", pa.int64())]
        + [
            pa.field(k, pa.int64() if whole else pa.float64())
            for k, whole in zip(keys, integer, strict=True)
        ]
        + ([pa.field("leg", pa.int64())] if columns is COLUMNS else [])
        + [
            pa.field("area", pa.float64()),
            pa.field("empty", pa.bool_()),
            pa.field("R1", pa.float64()),
            pa.field("r1", pa.float64()),
            pa.field("margin", pa.float64()),
            pa.field("geometry", pa.binary()),
        ],
        metadata={b"geo": json.dumps(_geo_metadata()).encode()},
    )
    best: tuple[float, int, list[dict[str, Any]]] | None = None
    singular: list[int] = []  # grid points of a larger margin whose design is singular
    group = 1024
    with (
        atomic_file(directory / "slices.csv") as csv_file,
        atomic_file(directory / "slices.parquet") as parquet_file,
        contextlib.ExitStack() as stack,
    ):
        csv_file.write((",".join(header) + "\n").encode())
        writer = pq.ParquetWriter(parquet_file, schema)
        # closed here whatever happens, while its file is open: left to the garbage collector
        # after an error, it would write to the closed file (a traceback after the one line)
        stack.callback(writer.close)
        rows: dict[str, list[Any]] = {name: [] for name in schema.names}
        for record in records(directory, sweep.size):
            k = int(record["index"])
            planes = record["planes"]
            for plane in planes:
                cells = [k, *record["values"], *(plane[c] for c in columns)]
                csv_file.write((",".join(_cell(c) for c in cells) + "\n").encode())
                for name, value in zip(header, cells, strict=True):
                    rows[name].append(value)
                rows["geometry"].append(bytes.fromhex(plane["wkb"]))
            node_margins = [p["margin"] for p in planes]
            if all(m is not None for m in node_margins):
                margin = min(node_margins)
                if best is None or margin > best[0]:
                    # only a grid point that would be the best is tested: a few, not all
                    if singular_design(sweep.problem(k), planes):
                        singular.append(k)
                    else:
                        best = (margin, k, planes)
            if len(rows["index"]) >= group:
                writer.write_table(pa.table(rows, schema=schema))
                rows = {name: [] for name in schema.names}
        if rows["index"]:
            writer.write_table(pa.table(rows, schema=schema))
    answer = _best(sweep, best, singular)
    write_json(answer, directory / "best.json")
    if figure:
        from .figures.save import save_figure
        from .figures.sweep import sweep_figure

        figure_ = sweep_figure(sweep, lambda k: read_slice(directory, k), answer)
        save_figure(figure_, directory / "sweep.png")
        save_figure(figure_, directory / "sweep.svg")  # the vector copy, for print
    return answer


def _geo_metadata() -> dict[str, Any]:
    """GeoParquet 1.0's ``geo`` metadata: one WKB column of the design plane, no CRS."""
    return {
        "version": "1.0.0",
        "primary_column": "geometry",
        "columns": {
            "geometry": {
                "encoding": "WKB",
                "geometry_types": ["Polygon", "MultiPolygon"],
                # planar (R1, r1) coordinates, not longitudes and latitudes
                "crs": None,
            }
        },
    }


def singular_design(problem: Problem, planes: list[dict[str, Any]]) -> bool:
    """Whether a slice's best design is a singular robot, by the test ``choose`` and
    ``tightest`` apply (:mod:`gough_design.singular`): ``J`` losing rank at a sampled
    workspace pose, or (shared plane) a design within the margin of ``R1 = 0`` or ``r1 = 0``.

    An architecturally singular robot (base and platform pairs of one half-spacing, whose
    ``J`` is singular at every pose) is found by the first.
    """
    import numpy as np

    from .singular import singular_at_poses, structurally_singular

    legs = problem.robot.legs
    R1 = np.zeros((1, legs))
    r1 = np.zeros((1, legs))
    for plane in planes:
        where = slice(None) if plane["leg"] is None else plane["leg"] - 1
        R1[0, where], r1[0, where] = plane["R1"], plane["r1"]
    if [p["leg"] for p in planes] == [None] and bool(
        structurally_singular(problem, R1[:, 0], r1[:, 0])[0]
    ):
        return True
    from .choose_settings import ChooseSettings

    settings = problem.choose if isinstance(problem.choose, ChooseSettings) else None
    return bool(singular_at_poses(problem, R1, r1, settings)[0])


def singular_warning(sweep: Sweep, best: Mapping[str, Any]) -> str | None:
    """The warning naming the grid points ``best.json`` passed over as singular, if any.

    At most five are named with their values (the rest counted).
    """
    passed = list(best.get("singular") or [])
    if not passed:
        return None
    named = "; ".join(sweep.describe(k) for k in passed[:5])
    more = f" and {len(passed) - 5} more" if len(passed) > 5 else ""
    s = "s" if len(passed) > 1 else ""
    return (
        f"{named}{more}: the design of largest margin is a singular robot (its Jacobian "
        f"loses rank at a workspace pose), passed over for the best grid point{s}"
    )


def _best(
    sweep: Sweep,
    best: tuple[float, int, list[dict[str, Any]]] | None,
    singular: list[int] | None = None,
) -> dict[str, Any]:
    """``best.json``: the grid point and design of the largest margin among those whose
    design is regular, with its check record (``singular``: the grid points of a larger
    margin passed over, their design a singular robot)."""
    from .evaluate import check

    passed = {"singular": list(singular)} if singular else {}
    if best is None:
        note = (
            "every grid point's best design is a singular robot (its Jacobian loses rank "
            "at a workspace pose)"
            if singular
            else "no grid point has a design meeting every constraint on every plane"
        )
        return {"index": None, "note": note, **passed}
    margin, index, planes = best
    problem = sweep.problem(index)
    shared = [p["leg"] for p in planes] == [None]
    if shared:
        R1: float | list[float] = planes[0]["R1"]
        r1: float | list[float] = planes[0]["r1"]
        design: Any = {"R1": R1, "r1": r1}
    else:
        R1 = [p["R1"] for p in planes]
        r1 = [p["r1"] for p in planes]
        design = [{"leg": p["leg"], "R1": p["R1"], "r1": p["r1"]} for p in planes]
    return {
        "index": index,
        "values": {a.key: v for a, v in zip(sweep.axes, sweep.values(index), strict=True)},
        "design": design,
        "margin": margin,
        "area": sum(p["area"] for p in planes),
        "check": check(problem, R1, r1),
        **passed,
    }
