"""The GeoJSON of the contract: regions (``region``, ``demo``) and pavings (``pave``).

Written: :func:`region_feature_collection` (one ``Feature`` per design plane)
and :meth:`~gough_design.certify.pave.Paving.to_geojson` (one per box).
Read back: :func:`read_regions` (a region file as shapely geometries) and
:func:`read_paving` (a paving's boxes, as ``plot --paving`` draws them).
Coordinates are ``[R1, r1]``; rings are closed, exteriors counter-clockwise
and holes clockwise (RFC 7946 section 3.1.6).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from ..errors import ProblemError

if TYPE_CHECKING:
    from shapely.geometry import Polygon
    from shapely.geometry.base import BaseGeometry

    from ..problem import Problem

# shapely and the region engine are imported by the functions that need them:
# ``check`` and ``verify`` import none of this module's users' geometry.

__all__ = [
    "read_paving",
    "read_regions",
    "region_feature_collection",
    "region_geometry",
]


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
    from ..region import Region, region_method, resolve_tolerance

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


# --- reading -------------------------------------------------------------------------


def _document(path: str) -> Any:
    """The parsed JSON of ``path`` (``OSError``, ``ValueError`` for the reader to word)."""
    import json
    from pathlib import Path

    return json.loads(Path(path).read_text(encoding="utf-8"))


def read_regions(path: str) -> dict[int | None, BaseGeometry]:
    """A region file (written by ``region`` or ``demo``) as shapely geometries.

    Returns
    -------
    dict
        Plane key (``None`` for a shared plane, else the leg number) ->
        ``Polygon`` or ``MultiPolygon``, in the file's order.

    Raises
    ------
    ProblemError
        The file cannot be read, or is not such a ``FeatureCollection``; the
        message is one line naming ``path``.

    Examples
    --------
    >>> import pathlib, tempfile, shapely
    >>> from gough_design import demo_problem
    >>> from gough_design.io.atomic import write_json
    >>> square = shapely.box(0.0, 0.0, 1.0, 0.5)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = str(pathlib.Path(d, "region.geojson"))
    ...     write_json(region_feature_collection({None: square}, demo_problem()), path)
    ...     regions = read_regions(path)
    >>> list(regions), regions[None].equals(square)
    ([None], True)
    """
    from shapely.geometry import shape

    try:
        document = _document(path)
        regions: dict[int | None, BaseGeometry] = {}
        for feature in document["features"]:
            key = feature["properties"]["leg"]
            if key is not None and (isinstance(key, bool) or not isinstance(key, int)):
                raise TypeError(f"leg {key!r} is neither null nor a leg number")
            if key in regions:
                raise ValueError(f"two features for leg {key!r}")
            geometry = feature["geometry"]
            if geometry["type"] not in ("Polygon", "MultiPolygon"):
                raise ValueError(f"a {geometry['type']}, not a Polygon or MultiPolygon")
            regions[key] = shape(geometry)
    except OSError as exc:
        raise ProblemError(path, f"cannot read: {exc.strerror or exc}") from None
    except (ValueError, KeyError, IndexError, TypeError, AttributeError) as exc:
        raise ProblemError(
            path, f"not a region written by 'region' ({type(exc).__name__}: {exc})"
        ) from None
    return regions


def read_paving(path: str, problem: Problem) -> dict[int | None, list[Any]]:
    """The boxes of a paving file (written by ``pave``), per plane key of ``problem``.

    Returns
    -------
    dict
        Plane key -> list of ``((R1_lo, r1_lo, R1_hi, r1_hi), cls)``, what
        ``figures.region.figure(problem, paving=...)`` draws.

    Raises
    ------
    ProblemError
        The file cannot be read, is not a paving, or has a box of a plane the
        problem does not have; one line naming ``path``.
    """
    try:
        features = _document(path)["features"]
        boxes: dict[int | None, list[Any]] = {key: [] for key in problem.plane_keys}
        for feature in features:
            props = feature["properties"]
            ring = feature["geometry"]["coordinates"][0]
            xs = [float(p[0]) for p in ring]
            ys = [float(p[1]) for p in ring]
            key = props["leg"]
            if key not in boxes:
                raise ProblemError(
                    path, f"a box of leg {key!r}, which this problem has no plane for"
                )
            boxes[key].append(((min(xs), min(ys), max(xs), max(ys)), str(props["class"])))
    except OSError as exc:
        raise ProblemError(path, f"cannot read: {exc.strerror or exc}") from None
    except (ValueError, KeyError, IndexError, TypeError) as exc:
        raise ProblemError(
            path, f"not a paving written by 'pave' ({type(exc).__name__}: {exc})"
        ) from None
    return boxes
