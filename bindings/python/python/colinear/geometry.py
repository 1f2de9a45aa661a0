"""The collinearity equations, lens distortion and pixel grids, vectorised.

Photo coordinates: origin at the fiducial centre, x right, y up, photo units
(normally mm); ``c > 0``; ``(x0, y0)`` the principal point. The projection is

    (Nx, Ny, D) = R^T (X - X0),   x = x0 - c Nx / D,   y = y0 - c Ny / D

with D < 0 in front of the photo, extended by Brown's distortion in its
correction form (``x_u = x_d + Delta(x_d)``, as PhotoModeler and DBAT).
See docs/conventions.md.
"""

from __future__ import annotations

from typing import Dict, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _native
from ._util import _real, distortion_values, finite_result, guard_panics, interior, pair, positive, rows, shared_doc, vector
from ._types import AngleUnitName, RotationKindName
from .block import Camera
from .errors import InputError
from .rotation import param_count

__all__ = [
    "project",
    "project_jacobians",
    "object_from_photo",
    "distort",
    "undistort",
    "photo_from_pixel",
    "pixel_from_photo",
]

Distortion = Optional[Sequence[float]]


@shared_doc
@guard_panics
def project(
    points_in_object: npt.ArrayLike,
    *,
    camera: Optional[Camera] = None,
    c: Optional[float] = None,
    centre: npt.ArrayLike,
    rotation: npt.ArrayLike,
    rotation_kind: RotationKindName = "opk",
    angle_unit: AngleUnitName = "rad",
    x0: Optional[float] = None,
    y0: Optional[float] = None,
    distortion: Distortion = None,
) -> np.ndarray:
    """Photo coordinates of object points seen from one photo (the
    collinearity equations).

    Parameters
    ----------
    points_in_object : array_like, shape (3,) or (N, 3)
        Object coordinates X, Y, Z.
    centre : array_like, shape (3,)
        The projection centre X0, Y0, Z0.
    rotation : array_like, shape (k,)
        The parameters of R (photo to object).
    {rotation}
    {camera}

    Returns
    -------
    ndarray, shape (2,) or (N, 2)
        Photo coordinates x, y (photo units, y up).

    Raises
    ------
    PointBehindCameraError
        For a point with D >= 0, with ``index`` (its row) and ``depth``.
    """
    pts, single = rows(points_in_object, 3, "points_in_object")
    rot = vector(rotation, param_count(rotation_kind), f"{rotation_kind} rotation")
    xy = finite_result(
        _native.project_points(pts, interior(c, x0, y0, distortion, camera), vector(centre, 3, "centre"), rot, rotation_kind, angle_unit),
        "project",
    )
    return xy[0] if single else xy


@shared_doc
@guard_panics
def project_jacobians(
    points_in_object: npt.ArrayLike,
    *,
    camera: Optional[Camera] = None,
    c: Optional[float] = None,
    centre: npt.ArrayLike,
    rotation: npt.ArrayLike,
    rotation_kind: RotationKindName = "opk",
    angle_unit: AngleUnitName = "rad",
    x0: Optional[float] = None,
    y0: Optional[float] = None,
    distortion: Distortion = None,
) -> Tuple[np.ndarray, Dict[str, np.ndarray]]:
    """Photo coordinates and their Jacobians, from one computation.

    Parameters
    ----------
    points_in_object : array_like, shape (3,) or (N, 3)
        Object coordinates X, Y, Z.
    centre : array_like, shape (3,)
        The projection centre.
    rotation : array_like, shape (k,)
        The parameters of R; ``rotation_kind`` opk, pok or quaternion.
    {rotation}
    {camera}

    Returns
    -------
    xy : ndarray, shape (N, 2)
        Photo coordinates.
    jac : dict of ndarray
        ``d_xy_d_io`` (N, 2, 3: c, x0, y0), ``d_xy_d_distortion`` (N, 2, 8: k1, k2, k3, p1, p2, b1, b2, aspect),
        ``d_xy_d_rotation`` (N, 2, k: per *radian* of the angles, or per
        quaternion component), ``d_xy_d_centre`` (N, 2, 3) and
        ``d_xy_d_point`` (N, 2, 3).
    """
    pts, _ = rows(points_in_object, 3, "points_in_object")
    rot = vector(rotation, param_count(rotation_kind), f"{rotation_kind} rotation")
    xy, d_io, d_dist, d_rot, d_centre, d_point = _native.project_jacobians(
        pts, interior(c, x0, y0, distortion, camera), vector(centre, 3, "centre"), rot, rotation_kind, angle_unit
    )
    return xy, {
        "d_xy_d_io": d_io,
        "d_xy_d_distortion": d_dist,
        "d_xy_d_rotation": d_rot,
        "d_xy_d_centre": d_centre,
        "d_xy_d_point": d_point,
    }


@shared_doc
@guard_panics
def object_from_photo(
    xy_in_photo: npt.ArrayLike,
    z: Union[float, npt.ArrayLike],
    *,
    camera: Optional[Camera] = None,
    c: Optional[float] = None,
    centre: npt.ArrayLike,
    rotation: npt.ArrayLike,
    rotation_kind: RotationKindName = "opk",
    angle_unit: AngleUnitName = "rad",
    x0: Optional[float] = None,
    y0: Optional[float] = None,
    distortion: Distortion = None,
) -> np.ndarray:
    """Object points of photo points at given heights Z (the chapter's
    second form of the collinearity equations).

    Parameters
    ----------
    xy_in_photo : array_like, shape (2,) or (N, 2)
        Photo coordinates.
    z : float or array_like, shape (N,)
        The heights.
    centre : array_like, shape (3,)
        The projection centre.
    rotation : array_like, shape (k,)
        The parameters of R.
    {rotation}
    {camera}

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
        X, Y, Z.

    Raises
    ------
    RayError
        Where a ray is parallel to the plane or meets it behind the photo.
    """
    xy, single = rows(xy_in_photo, 2, "xy_in_photo")
    zz = _heights(z, xy.shape[0])
    rot = vector(rotation, param_count(rotation_kind), f"{rotation_kind} rotation")
    out = finite_result(
        _native.object_from_photo(xy, zz, interior(c, x0, y0, distortion, camera), vector(centre, 3, "centre"), rot, rotation_kind, angle_unit),
        "object_from_photo",
    )
    return out[0] if single else out


def _heights(z: Union[float, npt.ArrayLike], n: int) -> np.ndarray:
    """``z`` (a scalar or one per row) as (n,) finite float64."""
    zz = _real(z, "z").reshape(-1)
    if zz.size not in (1, n):
        raise InputError(f"z must be one height or {n} (one per row), got {zz.size}")
    if not np.isfinite(zz).all():
        raise InputError(f"z[{int(np.argmax(~np.isfinite(zz)))}] is not finite")
    return np.ascontiguousarray(np.broadcast_to(zz, (n,)))


@guard_panics
def undistort(xy_reduced: npt.ArrayLike, distortion: Sequence[float]) -> np.ndarray:
    """Ideal reduced coordinates ``x_d + Delta(x_d)`` of measured ones.

    Parameters
    ----------
    xy_reduced : array_like, shape (2,) or (N, 2)
        Measured photo coordinates reduced to the principal point.
    distortion : sequence of 5 or 8 floats
        k1, k2, k3, p1, p2 and optionally Fraser's b1, b2 and the aspect
        (correction form, photo units; docs/conventions.md).

    Returns
    -------
    ndarray, shape (2,) or (N, 2)
        The ideal reduced coordinates.
    """
    xy, single = rows(xy_reduced, 2, "xy_reduced")
    out = finite_result(_native.undistort(xy, distortion_values(distortion)), "undistort")
    return out[0] if single else out


@guard_panics
def distort(xy_reduced: npt.ArrayLike, distortion: Sequence[float]) -> np.ndarray:
    """Measured (distorted) reduced coordinates of ideal ones: the inverse
    of :func:`undistort`, by Newton's method to 1e-12 photo units.

    Parameters
    ----------
    xy_reduced : array_like, shape (2,) or (N, 2)
        Ideal reduced coordinates.
    distortion : sequence of 5 or 8 floats
        k1, k2, k3, p1, p2[, b1, b2, aspect].

    Returns
    -------
    ndarray, shape (2,) or (N, 2)
        The measured reduced coordinates.

    Raises
    ------
    GeometryError
        Beyond the lens' fold radius, where the correction has no inverse.
    """
    xy, single = rows(xy_reduced, 2, "xy_reduced")
    out = finite_result(_native.distort(xy, distortion_values(distortion)), "distort")
    return out[0] if single else out


def _grid(pixel_size: Union[float, Tuple[float, float]], origin: Tuple[float, float]) -> np.ndarray:
    """``pixel_size``: one size or (sx, sy); ``origin``: (u0, v0)."""
    size = _real(pixel_size, "pixel_size").reshape(-1)
    if size.size == 1:
        sx = sy = positive(size[0], "pixel_size")
    elif size.size == 2:
        sx, sy = positive(size[0], "pixel_size x"), positive(size[1], "pixel_size y")
    else:
        raise InputError(f"pixel_size must be one size or (sx, sy), got {size.size} values")
    u0, v0 = pair(origin, "origin")
    return vector([sx, sy, u0, v0], 4, "pixel grid")


@guard_panics
def photo_from_pixel(
    uv: npt.ArrayLike, *, pixel_size: Union[float, Tuple[float, float]], origin: Tuple[float, float]
) -> np.ndarray:
    """Photo coordinates (y up) of pixel coordinates:
    ``x = (u - u0) * sx``, ``y = (v0 - v) * sy``.

    Parameters
    ----------
    uv : array_like, shape (2,) or (N, 2)
        Pixel coordinates, u right, v down, origin at the top-left corner of
        the top-left pixel (pixel (i, j)'s centre is (i + 0.5, j + 0.5)).
    pixel_size : float or (float, float)
        The pixel's size (sx, sy) in photo units.
    origin : (float, float)
        Where photo (0, 0) lies, in pixels (the image centre
        ``(width/2, height/2)`` for the fiducial centre).

    Returns
    -------
    ndarray, shape (2,) or (N, 2)
        Photo coordinates.
    """
    a, single = rows(uv, 2, "uv")
    out = finite_result(_native.photo_from_pixel(a, _grid(pixel_size, origin)), "photo_from_pixel")
    return out[0] if single else out


@guard_panics
def pixel_from_photo(
    xy: npt.ArrayLike, *, pixel_size: Union[float, Tuple[float, float]], origin: Tuple[float, float]
) -> np.ndarray:
    """Pixel coordinates of photo coordinates, the inverse of
    :func:`photo_from_pixel`.

    Parameters
    ----------
    xy : array_like, shape (2,) or (N, 2)
        Photo coordinates (y up).
    pixel_size : float or (float, float)
        The pixel's size (sx, sy) in photo units.
    origin : (float, float)
        Where photo (0, 0) lies, in pixels.

    Returns
    -------
    ndarray, shape (2,) or (N, 2)
        Pixel coordinates u, v.
    """
    a, single = rows(xy, 2, "xy")
    out = finite_result(_native.pixel_from_photo(a, _grid(pixel_size, origin)), "pixel_from_photo")
    return out[0] if single else out
