"""Answers written to files: GeoJSON regions, JSON, figures.

Every regular file is written atomically: the bytes go to a temporary file in
the target's directory, are flushed to disk, then renamed over the target.  A
symbolic link is followed (its target is replaced, the link stays); a device
or a pipe (``-o /dev/null``, a FIFO) is written in place, as a shell
redirection would, since renaming over it would replace the device.  A
failure at any point (a full disk, a permission, Ctrl-C) leaves the old file
as it was and no temporary file behind.  ``OSError`` becomes
:class:`~gough_design.errors.OutputError` with a one-line message naming the
file.
"""

from __future__ import annotations

import contextlib
import errno
import io
import math
import os
import stat
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any, BinaryIO

from .errors import OutputError

if TYPE_CHECKING:
    from pathlib import Path

    from matplotlib.figure import Figure
    from shapely.geometry import Polygon
    from shapely.geometry.base import BaseGeometry

    from .problem import Problem

# shapely and the region engine are imported by the functions that need them:
# ``check`` and ``verify`` write JSON through this module and need neither
# (start-up time, bench/bench_startup.py).

__all__ = [
    "FIGURE_FORMATS",
    "atomic_file",
    "atomic_write_bytes",
    "check_output_path",
    "ensure_directory",
    "figure_format",
    "json_text",
    "region_feature_collection",
    "region_geometry",
    "save_figure",
    "significant",
    "write_json",
]

#: Figure file suffixes and the matplotlib format each one selects.
FIGURE_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}


# --- GeoJSON ---------------------------------------------------------------------


def _ring(coords: Any) -> list[list[float]]:
    # shapely rings are closed already (first point == last point).
    return [[float(x), float(y)] for x, y, *_ in coords]


def _polygon_coordinates(polygon: Polygon) -> list[list[list[float]]]:
    from shapely.geometry.polygon import orient

    # RFC 7946 section 3.1.6: exterior counter-clockwise, holes clockwise.
    polygon = orient(polygon, sign=1.0)
    return [_ring(polygon.exterior.coords)] + [_ring(h.coords) for h in polygon.interiors]


def region_geometry(region: BaseGeometry) -> dict[str, Any]:
    """A region as a GeoJSON geometry: ``Polygon`` or ``MultiPolygon``.

    Non-polygonal parts (points, lines: they have no area) are dropped; an
    empty region is an empty ``MultiPolygon``.

    Examples
    --------
    >>> import shapely
    >>> region_geometry(shapely.box(0, 0, 1, 1))["type"]
    'Polygon'
    >>> region_geometry(shapely.MultiPolygon())
    {'type': 'MultiPolygon', 'coordinates': []}
    """
    from shapely.geometry import Polygon

    if isinstance(region, Polygon) and not region.is_empty:
        return {"type": "Polygon", "coordinates": _polygon_coordinates(region)}
    polygons = _polygons(region)
    return {"type": "MultiPolygon", "coordinates": [_polygon_coordinates(p) for p in polygons]}


def _polygons(geometry: BaseGeometry) -> list[Polygon]:
    """The non-empty polygons of a geometry, collections flattened."""
    import shapely
    from shapely.geometry import MultiPolygon, Polygon

    if isinstance(geometry, Polygon):
        return [] if geometry.is_empty else [geometry]
    if isinstance(geometry, (MultiPolygon, shapely.GeometryCollection)):
        return [p for part in geometry.geoms for p in _polygons(part)]
    return []


def region_feature_collection(
    regions: Mapping[int | None, BaseGeometry],
    problem: Problem,
    *,
    tolerance: float | None = None,
) -> dict[str, Any]:
    """The correct regions as a GeoJSON ``FeatureCollection`` (RFC 7946 structure).

    Parameters
    ----------
    regions : mapping
        What :func:`~gough_design.correct_region` returns (a
        :class:`~gough_design.region.Region`: its ``tolerance`` and ``method``
        are recorded), or any mapping ``None`` (shared plane) or leg number
        (from 1) -> shapely Polygon or MultiPolygon.
    problem : Problem
        The problem the regions answer; its title and rectangle go into the
        properties.
    tolerance : float, optional
        The tolerance the regions were computed with, recorded in plane
        units; ``None``: the ``Region``'s, or for a plain mapping the default.

    Returns
    -------
    dict
        One ``Feature`` per design plane, in the order of ``regions``.
        Coordinates are ``[R1, r1]``; rings are closed, exteriors
        counter-clockwise and holes clockwise.  Properties: ``leg`` (``None``
        for a shared plane, else the leg number), ``area``, ``parts`` (number
        of polygons), ``holes``, ``tolerance``, ``R1`` and ``r1`` (the
        rectangle's ranges), ``title``, ``method`` (``"conics"``, ``"certified
        contour"``, or ``"conics + certified contour"`` for a problem with both
        kinds: the two regions intersected).

    Examples
    --------
    >>> import shapely
    >>> from gough_design import demo_problem
    >>> square = shapely.box(0.0, 0.0, 1.0, 0.5)
    >>> fc = region_feature_collection({None: square}, demo_problem())
    >>> feature = fc["features"][0]
    >>> feature["geometry"]["type"], feature["properties"]["leg"], feature["properties"]["area"]
    ('Polygon', None, 0.5)
    >>> feature["geometry"]["coordinates"][0][0] == feature["geometry"]["coordinates"][0][-1]
    True

    An empty region is an empty MultiPolygon with area 0:

    >>> fc = region_feature_collection({1: shapely.MultiPolygon()}, demo_problem())
    >>> fc["features"][0]["geometry"], fc["features"][0]["properties"]["area"]
    ({'type': 'MultiPolygon', 'coordinates': []}, 0.0)
    """
    from .region import Region, region_method, resolve_tolerance

    if isinstance(regions, Region) and regions.problem is problem and tolerance is None:
        # What correct_region resolved and decided, once.
        tol, method = regions.tolerance, regions.method
    else:
        tol, method = resolve_tolerance(problem, tolerance), region_method(problem)
    features = []
    for key, region in regions.items():
        geometry = region_geometry(region)
        polygons = (
            [geometry["coordinates"]] if geometry["type"] == "Polygon" else geometry["coordinates"]
        )
        properties = {
            "leg": key,
            "area": float(region.area),
            "parts": len(polygons),
            "holes": sum(len(rings) - 1 for rings in polygons),
            "tolerance": tol,
            "R1": list(problem.plane.R1),
            "r1": list(problem.plane.r1),
            "title": problem.title,
            "method": method,
        }
        if problem.units:  # the problem's length unit: area in units^2, radii in units
            properties["units"] = problem.units
        features.append({"type": "Feature", "geometry": geometry, "properties": properties})
    return {"type": "FeatureCollection", "features": features}


# --- files -----------------------------------------------------------------------


def _cannot_write(path: Path, exc: OSError) -> OutputError:
    reason = exc.strerror or str(exc) or type(exc).__name__
    return OutputError(f"{path}: cannot write: {reason}")


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: all of it, or nothing changed.

    The bytes go to a temporary file next to ``path`` (same directory, so the
    final rename cannot cross file systems), are fsync'ed, and the file is
    renamed over ``path``.  On any failure, or an interrupt, the temporary
    file is removed and ``path`` keeps its old content.  A new file gets the
    usual permissions (0o666 less the umask).

    Raises
    ------
    OutputError
        The file cannot be written; the message is one line naming ``path``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     target = pathlib.Path(d, "answer.txt")
    ...     atomic_write_bytes(target, b"42\\n")
    ...     print(target.read_bytes(), sorted(p.name for p in pathlib.Path(d).iterdir()))
    b'42\\n' ['answer.txt']

    A directory that does not exist is an :class:`OutputError`:

    >>> atomic_write_bytes(pathlib.Path("/nonexistent-dir/x.txt"), b"")
    Traceback (most recent call last):
    ...
    gough_design.errors.OutputError: /nonexistent-dir/x.txt: cannot write: No such file or directory
    """
    with atomic_file(path) as f:
        f.write(data)


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike[str]) -> Iterator[BinaryIO]:
    """A binary file to write ``path`` piece by piece, atomically: it appears whole at the end.

    :func:`atomic_write_bytes` for an answer too long to hold in memory (a
    sweep's tables, streamed row by row): the writes go to a temporary file
    next to ``path``, renamed over it when the ``with`` block ends without an
    exception; on an exception (or Ctrl-C) the temporary file is removed and
    ``path`` keeps its old content.  A device or a pipe is written in place.

    Raises
    ------
    OutputError
        The file cannot be written; the message is one line naming ``path``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     target = pathlib.Path(d, "rows.csv")
    ...     with atomic_file(target) as f:
    ...         _ = f.write(b"a,b\\n")
    ...         _ = f.write(b"1,2\\n")
    ...     print(target.read_bytes(), sorted(p.name for p in pathlib.Path(d).iterdir()))
    b'a,b\\n1,2\\n' ['rows.csv']
    """
    from pathlib import Path

    path = Path(path)
    try:
        target = _write_target(path)
        if target is None:  # a device, a pipe: written in place
            with open(path, "wb") as device:
                yield device
            return
        directory = target.parent
        fd, tmp = _create_temporary(directory, target.name)
    except OSError as exc:
        raise _cannot_write(path, exc) from None
    replaced = False
    try:
        with os.fdopen(fd, "wb") as f:
            try:
                yield f
                f.flush()
                os.fsync(f.fileno())
            except OSError as exc:
                raise _cannot_write(path, exc) from None
        os.replace(tmp, target)
        replaced = True
    except OSError as exc:
        if isinstance(exc, OutputError):
            raise
        raise _cannot_write(path, exc) from None
    finally:
        if not replaced:
            with contextlib.suppress(OSError):
                tmp.unlink()
    _fsync_directory(directory)


def _write_target(path: Path) -> Path | None:
    """The regular file a write to ``path`` replaces, or ``None`` to write in place.

    A symbolic link is followed (its target is replaced, the link stays); a
    path that exists and is not a regular file (``/dev/null``, a FIFO, a
    terminal) is written in place: renaming over it would replace the device.
    """
    from pathlib import Path

    target = Path(os.path.realpath(path))
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        return target
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(errno.EISDIR, "is a directory")
    return target if stat.S_ISREG(mode) else None


def _create_temporary(directory: Path, name: str) -> tuple[int, Path]:
    """A new hidden file next to the target: ``(descriptor, path)``."""
    # Keep the temporary's name within the usual 255-byte limit when the
    # target's own name is near it (the rename then reports a name too long).
    name = name.encode("utf-8", "surrogateescape")[:200].decode("utf-8", "ignore")
    while True:
        tmp = directory / f".{name}.{os.urandom(4).hex()}.tmp"
        try:
            # 0o666 lets the umask decide the mode, as for any new file
            # (tempfile.mkstemp would force 0o600).
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), tmp
        except FileExistsError:
            continue


def check_output_path(path: str | os.PathLike[str]) -> None:
    """Fail early, before any long computation, if ``path`` obviously cannot be written.

    Checks that the directory exists and is writable and that ``path`` is not
    a directory.  :func:`atomic_write_bytes` still reports any later failure.

    Raises
    ------
    OutputError

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     check_output_path(f"{d}/region.geojson")
    ...     check_output_path(d)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    gough_design.errors.OutputError: ...: cannot write: is a directory
    """
    from pathlib import Path

    path = Path(path)
    try:
        target = _write_target(path)
        if target is None:  # a device or a pipe: it is written in place
            if not os.access(path, os.W_OK):
                raise OutputError(f"{path}: cannot write: permission denied")
            return
        directory = target.parent
        if not directory.is_dir():
            raise OutputError(f"{path}: cannot write: no directory {str(directory)!r}")
        if not os.access(directory, os.W_OK | os.X_OK):
            raise OutputError(f"{path}: cannot write: permission denied in {str(directory)!r}")
        if len(os.fsencode(target.name)) > _name_max(directory):
            raise OSError(errno.ENAMETOOLONG, os.strerror(errno.ENAMETOOLONG))
    except OutputError:
        raise
    except OSError as exc:
        raise _cannot_write(path, exc) from None


def _name_max(directory: Path) -> int:
    """The longest file name ``directory`` takes, in bytes (255 if unknown)."""
    try:
        return int(os.pathconf(directory, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return 255


def ensure_directory(path: str | os.PathLike[str]) -> Path:
    """Create directory ``path`` (and its parents) unless it exists.

    Raises
    ------
    OutputError
        ``path`` is a file, or cannot be created.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     ensure_directory(pathlib.Path(d, "a", "b")).is_dir()
    True
    """
    from pathlib import Path

    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise OutputError(f"{path}: cannot create directory: {reason}") from None
    return path


def _fsync_directory(directory: Path) -> None:
    """Make the rename itself durable (POSIX); best effort elsewhere."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def significant(x: float, digits: int = 4) -> str:
    """``x`` to about ``digits`` significant digits, without an exponent where it reads
    better: 100046 -> "100046" (``:.4g`` would print "1e+05"), 0.63452 -> "0.6345".

    >>> significant(100046.3), significant(0.634519), significant(0.0), significant(3e-9)
    ('100046', '0.6345', '0', '3e-09')
    """
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    magnitude = math.floor(math.log10(abs(x)))
    if not -4 <= magnitude < 9:
        return f"{x:.{digits}g}"
    return f"{x:.{max(0, digits - 1 - magnitude)}f}"


def json_text(obj: Any) -> str:
    """Strict JSON text (NaN and infinity refused), indented, ending in a newline.

    Raises
    ------
    OutputError
        ``obj`` holds NaN, infinity or a value JSON cannot encode.

    Examples
    --------
    >>> print(json_text({"leg": None, "area": 0.5}), end="")
    {
      "leg": null,
      "area": 0.5
    }
    >>> json_text({"area": float("nan")})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    gough_design.errors.OutputError: cannot encode as JSON: Out of range float values ...
    """
    import json  # at the call: a check printing its table needs none

    try:
        return json.dumps(obj, indent=2, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise OutputError(f"cannot encode as JSON: {exc}") from None


def write_json(obj: Any, path: str | os.PathLike[str]) -> None:
    """Write ``obj`` as strict JSON (UTF-8, indented) to ``path``, atomically.

    The text is encoded before anything touches the disk, so an unencodable
    value leaves no file.

    Raises
    ------
    OutputError
        ``obj`` cannot be encoded, or the file cannot be written.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     target = pathlib.Path(d, "out.json")
    ...     write_json({"feasible": True}, target)
    ...     json.loads(target.read_text())
    {'feasible': True}
    """
    from pathlib import Path

    path = Path(path)
    try:
        text = json_text(obj)
    except OutputError as exc:
        raise OutputError(f"{path}: {exc}") from None
    atomic_write_bytes(path, text.encode("utf-8"))


def figure_format(path: str | os.PathLike[str]) -> str:
    """The matplotlib format a figure path asks for, from its suffix.

    Raises
    ------
    OutputError
        The suffix is not one of ``.png``, ``.svg``, ``.pdf``.

    Examples
    --------
    >>> figure_format("region.SVG")
    'svg'
    >>> figure_format("region.jpg")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    gough_design.errors.OutputError: region.jpg: unknown figure format '.jpg'; use .png, ...
    """
    from pathlib import Path

    suffix = Path(path).suffix.lower()
    if suffix not in FIGURE_FORMATS:
        what = f"unknown figure format {suffix!r}" if suffix else "no figure format suffix"
        raise OutputError(f"{path}: {what}; use .png, .svg or .pdf")
    return FIGURE_FORMATS[suffix]


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> None:
    """Save a matplotlib figure to ``path`` atomically, format from the suffix.

    The figure is rendered in memory first, so a rendering failure leaves no
    file.

    Raises
    ------
    OutputError
        Unknown suffix (see :func:`figure_format`), or the file cannot be
        written.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from matplotlib.figure import Figure
    >>> fig = Figure()
    >>> _ = fig.add_subplot().plot([0, 1], [0, 1])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_figure(fig, pathlib.Path(d, "line.svg"))
    ...     pathlib.Path(d, "line.svg").read_text().count("<svg")
    1
    """
    fmt = figure_format(path)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=fmt)
    atomic_write_bytes(path, buffer.getvalue())
