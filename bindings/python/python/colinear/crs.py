"""Coordinate reference systems, through PROJ (pyproj).

A project whose ``[project] crs`` names a CRS (``"EPSG:32632"``,
``"EPSG:4979"``, a WKT or PROJJSON string: whatever ``pyproj.CRS`` reads)
gives its object coordinates in that CRS. The core adjusts it in the
topocentric east-north-up frame at the block's centre and carries the
results back (docs/formats.md, "Coordinate reference systems"); the
transformations it needs are these, PROJ's own:

- the CRS to its geodetic CRS in 3D (same datum, no datum shift; heights
  are ellipsoidal), PROJ's best operation only, never a ballpark one;
- geodetic to geocentric (``cart``) to topocentric (``topocentric``) on the
  CRS's ellipsoid.

Axis order is PROJ's ``always_xy``: easting or longitude first. Importing
``colinear`` registers them with the core; pyproj itself is imported on the
first CRS project (``pip install pyproj``).
"""

from __future__ import annotations

import threading
from typing import Any, Dict, List, Sequence, Tuple

from . import _native

__all__ = ["local_frame", "local_from_crs", "crs_from_local"]


def _pyproj() -> Any:
    try:
        import pyproj
    except ImportError as e:  # pragma: no cover - pyproj is a test dependency
        raise ImportError("a project with crs needs pyproj, which carries PROJ: pip install pyproj") from e
    return pyproj


# pyproj's transformers belong to the thread that made them (PROJ's
# context is per thread; another thread's use can crash): one cache per thread.
_frames = threading.local()


def local_frame(crs: str, origin: Tuple[float, float, float]) -> Tuple[Any, Any, str, Tuple[float, float, float]]:
    """The transformers of the frame at ``origin`` (a point of ``crs``):
    (crs → geodetic 3D, geodetic 3D → topocentric, PROJ's name of the CRS,
    the origin's latitude, longitude in degrees and ellipsoidal height).
    Cached per thread."""
    cache: Dict[Tuple[str, Tuple[float, float, float]], Any] = _frames.__dict__.setdefault("cache", {})
    key = (crs, origin)
    if key not in cache:
        if len(cache) >= 32:
            cache.clear()
        cache[key] = _local_frame(crs, origin)
    return cache[key]  # type: ignore[no-any-return]


def _local_frame(crs: str, origin: Tuple[float, float, float]) -> Tuple[Any, Any, str, Tuple[float, float, float]]:
    pyproj = _pyproj()
    c = pyproj.CRS.from_user_input(crs)
    source = c.to_3d()
    geodetic = c.geodetic_crs
    if geodetic is None:
        raise ValueError(f"{crs} has no geodetic datum (an engineering CRS?): it cannot be placed on the earth")
    to_geodetic = pyproj.Transformer.from_crs(
        source, geodetic.to_3d(), always_xy=True, only_best=True, allow_ballpark=False
    )
    lon, lat, h = to_geodetic.transform(*origin, errcheck=True)
    e = c.ellipsoid
    ellps = f"+a={e.semi_major_metre!r} +b={e.semi_minor_metre!r}"
    topocentric = pyproj.Transformer.from_pipeline(
        "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
        f"+step +proj=cart {ellps} "
        f"+step +proj=topocentric +lon_0={lon!r} +lat_0={lat!r} +h_0={h!r} {ellps}"
    )
    return to_geodetic, topocentric, c.name, (lat, lon, h)


def _point(origin: Sequence[float]) -> Tuple[float, float, float]:
    x, y, z = (float(v) for v in origin)
    return (x, y, z)


def _columns(points: Sequence[float]) -> Tuple[Any, Any, Any]:
    import numpy as np

    p = np.asarray(points, dtype=float).reshape(-1, 3)
    return p[:, 0].copy(), p[:, 1].copy(), p[:, 2].copy()


def _flat(x: Any, y: Any, z: Any) -> List[float]:
    import numpy as np

    return [float(v) for v in np.column_stack([x, y, z]).ravel()]


def local_from_crs(crs: str, origin: Sequence[float], points: Sequence[float]) -> List[float]:
    """Points of ``crs`` (flat x, y, z, ...) in the topocentric frame at
    ``origin``: x east, y north, z up, metres."""
    to_geodetic, topocentric, _, _ = local_frame(crs, _point(origin))
    # A point PROJ cannot transform comes back as inf: the core names it.
    lon, lat, h = to_geodetic.transform(*_columns(points))
    return _flat(*topocentric.transform(lon, lat, h))


def crs_from_local(crs: str, origin: Sequence[float], points: Sequence[float]) -> List[float]:
    """The inverse of :func:`local_from_crs`."""
    to_geodetic, topocentric, _, _ = local_frame(crs, _point(origin))
    lon, lat, h = topocentric.transform(*_columns(points), direction="INVERSE")
    return _flat(*to_geodetic.transform(lon, lat, h, direction="INVERSE"))


class _Transformations:
    """What the core calls (colinear_formats::crs::Proj)."""

    def local_from_crs(self, crs: str, origin: List[float], points: List[float]) -> List[float]:
        return local_from_crs(crs, origin, points)

    def crs_from_local(self, crs: str, origin: List[float], points: List[float]) -> List[float]:
        return crs_from_local(crs, origin, points)

    def describe(self, crs: str, origin: List[float]) -> Tuple[str, List[float], bool]:
        _, _, name, at = local_frame(crs, _point(origin))
        return name, list(at), bool(_pyproj().CRS.from_user_input(crs).is_geographic)


_native.register_transformations(_Transformations())
