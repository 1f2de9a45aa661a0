"""The chapter's tasks on numpy arrays: space resection, space intersection,
monoplotting. Each computes its own approximate values and ends with the
rigorous least-squares solution and its statistics.

Conventions (docs/conventions.md): photo coordinates x right, y up, photo
units (mm); R maps photo space into object space; angles in ``angle_unit``
(rad, deg, gon), covariances of angles in the same unit squared.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _native
from ._util import camera_values, guard_panics, indices, missing, pair, positive, rows, shared_doc, vector
from ._results import IntersectionBatch, Monoplot, ResectionBatch
from ._types import AdjustedRotationName, AngleUnitName, RotationKindName
from .block import Camera
from .errors import InputError
from .geometry import _heights
from .rotation import param_count

__all__ = ["Resection", "Intersection", "ResectionBatch", "IntersectionBatch", "Monoplot", "resect", "intersect", "intersect_many", "monoplot"]




@dataclass(frozen=True)
class Resection:
    """A resected photo.

    ``centre`` (3,), ``rotation`` (k,) in ``angle_unit``; ``covariance``
    (3+k, 3+k) of [X0, Y0, Z0, rotation]; ``interior`` (c, x0, y0, or an
    OpenCV camera's fx, fy, cx, cy) and its ``interior_covariance`` (3, 3 or
    4, 4, zero when not estimated); ``sigma0`` (None
    when r = 0), ``redundancy``, ``equations``, ``unknowns``, ``verdict``
    (the chapter's), ``approximation`` (how it started: dlt, homography,
    verticalsimilarity, given), ``residuals`` (n, 2) computed − measured.
    ``alternatives``: with exactly three points, the other exact solutions
    as (centre, rotation) pairs (P3P has up to four and the data cannot
    choose; the one returned is the nearest to a near-vertical photo):
    empty when the solution is unique. Give a fourth point to decide.
    """

    centre: np.ndarray
    rotation: np.ndarray
    covariance: np.ndarray
    interior: np.ndarray
    interior_covariance: np.ndarray
    sigma0: Optional[float]
    redundancy: int
    equations: int
    unknowns: int
    verdict: str
    approximation: str
    residuals: np.ndarray
    alternatives: Tuple[Tuple[np.ndarray, np.ndarray], ...] = ()

    @property
    def std(self) -> np.ndarray:
        """Standard deviations of [X0, Y0, Z0, rotation]."""
        s: np.ndarray = np.sqrt(np.maximum(np.diag(self.covariance), 0.0))
        return s


@dataclass(frozen=True)
class Intersection:
    """An intersected point: ``point`` (3,), ``covariance`` (3, 3),
    ``sigma0`` (None when r = 0), ``redundancy`` (2n − 3), ``angle`` (largest
    angle between two rays, in ``angle_unit``), ``glancing`` (angle < 3°)."""

    point: np.ndarray
    covariance: np.ndarray
    sigma0: Optional[float]
    redundancy: int
    angle: float
    glancing: bool


@shared_doc
@guard_panics
def resect(
    points_in_object: npt.ArrayLike,
    xy_in_photo: npt.ArrayLike,
    *,
    camera: Optional[Camera] = None,
    c: Optional[float] = None,
    x0: Optional[float] = None,
    y0: Optional[float] = None,
    distortion: Optional[Sequence[float]] = None,
    sigma: float = 0.005,
    estimate_interior: bool = False,
    rotation_kind: AdjustedRotationName = "opk",
    angle_unit: AngleUnitName = "rad",
) -> Resection:
    """Space resection of one photo from control points.

    No approximate values are needed: they come from the vertical-photo
    similarity, P3P, the DLT or a homography, then the rigorous least squares.

    Parameters
    ----------
    points_in_object : array_like, shape (n, 3)
        Control points X, Y, Z; n >= 3 (n >= 5 with ``estimate_interior``).
    xy_in_photo : array_like, shape (n, 2)
        Their measured photo coordinates (photo units, x right, y up), or
        pixels (OpenCV's origin, y down) with an OpenCV ``camera``.
    {camera}
    {sigma}
    estimate_interior : bool, default False
        Estimate c, x0, y0 too (an OpenCV camera's fx, fy, cx, cy, started
        from its values; coplanar control is then not solvable).
    rotation_kind : {{'opk', 'pok', 'quaternion'}}, default 'opk'
        The rotation parameters estimated (angle_axis is not one).
    angle_unit : {{'rad', 'deg', 'gon'}}, default 'rad'
        The unit of every angle in and out.

    Returns
    -------
    Resection
        The orientation, its covariance and the statistics.

    Raises
    ------
    NotSolvableError
        Too few points, or coplanar control with ``estimate_interior``.
    PointBehindCameraError
        A control point ends up behind the photo.
    """
    pts, _ = rows(points_in_object, 3, "points_in_object", finite=False)
    xy, _ = rows(xy_in_photo, 2, "xy_in_photo", finite=False)
    d = _native.resect_photo(pts, xy, camera_values(c, x0, y0, distortion, camera), positive(sigma, "sigma"), bool(estimate_interior), rotation_kind, angle_unit)
    d["alternatives"] = tuple(tuple(a) for a in d.get("alternatives", ()))
    return Resection(**d)


def _rays(xy_in_photo: npt.ArrayLike, centres: npt.ArrayLike, rotations: npt.ArrayLike, rotation_kind: str) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The photo points and their photos' centres and rotations as the core
    takes them (non-finite values are left to it: it names the ray)."""
    xy, _ = rows(xy_in_photo, 2, "xy_in_photo", finite=False)
    cen, _ = rows(centres, 3, "centres", finite=False)
    rot, _ = rows(rotations, param_count(rotation_kind), "rotations", finite=False)
    return xy, cen, rot


@shared_doc
@guard_panics
def intersect(
    xy_in_photo: npt.ArrayLike,
    centres: npt.ArrayLike,
    rotations: npt.ArrayLike,
    *,
    camera: Optional[Camera] = None,
    c: Optional[float] = None,
    x0: Optional[float] = None,
    y0: Optional[float] = None,
    distortion: Optional[Sequence[float]] = None,
    sigma: float = 0.005,
    rotation_kind: RotationKindName = "opk",
    angle_unit: AngleUnitName = "rad",
) -> Intersection:
    """Space intersection of one point from n >= 2 oriented photos of one
    camera.

    The first approximation is the chapter's closed form (n = 2) or the
    linear n-ray solution, then least squares in dX, dY, dZ.

    Parameters
    ----------
    xy_in_photo : array_like, shape (n, 2)
        The point's photo coordinates in each photo.
    centres : array_like, shape (n, 3)
        The photos' projection centres.
    rotations : array_like, shape (n, k)
        The photos' rotation parameters (k = 3, or 4 for quaternions).
    {camera}
    {sigma}
    {rotation}

    Returns
    -------
    Intersection
        The point, its covariance, σ0, r and the largest angle between rays.
    """
    xy, cen, rot = _rays(xy_in_photo, centres, rotations, rotation_kind)
    d = _native.intersect_point(xy, cen, rot, rotation_kind, angle_unit, camera_values(c, x0, y0, distortion, camera), positive(sigma, "sigma"), False)
    return Intersection(**d)


@shared_doc
@guard_panics
def intersect_two_rays(
    xy_in_photo: npt.ArrayLike,
    centres: npt.ArrayLike,
    rotations: npt.ArrayLike,
    *,
    camera: Optional[Camera] = None,
    c: Optional[float] = None,
    x0: Optional[float] = None,
    y0: Optional[float] = None,
    distortion: Optional[Sequence[float]] = None,
    rotation_kind: RotationKindName = "opk",
    angle_unit: AngleUnitName = "rad",
) -> np.ndarray:
    """The chapter's closed-form intersection of one point from exactly two
    oriented photos.

    With ``Kx = (r11 x' + r12 y' - r13 c) / (r31 x' + r32 y' - r33 c)`` and
    ``Ky`` alike for each photo, ``Z = (X02 - Z02 Kx2 + Z01 Kx1 - X01) /
    (Kx1 - Kx2)``, ``X = X01 + (Z - Z01) Kx1``, ``Y`` the mean of
    ``Y0i + (Z - Z0i) Kyi`` (X and Y exchanged where the base runs along Y).
    No least squares and no statistics: :func:`intersect` starts from it.

    Parameters
    ----------
    xy_in_photo : array_like, shape (2, 2)
        The point in each photo.
    centres : array_like, shape (2, 3)
        The two projection centres.
    rotations : array_like, shape (2, k)
        The two rotations.
    {camera}
    {rotation}

    Returns
    -------
    ndarray, shape (3,)
        X, Y, Z.
    """
    xy, cen, rot = _rays(xy_in_photo, centres, rotations, rotation_kind)
    d = _native.intersect_point(xy, cen, rot, rotation_kind, angle_unit, camera_values(c, x0, y0, distortion, camera), 1.0, True)
    point: np.ndarray = d["point"]
    return point


@shared_doc
@guard_panics
def resect_many(
    points_in_object: npt.ArrayLike,
    xy_in_photo: npt.ArrayLike,
    photo_index: npt.ArrayLike,
    *,
    camera: Optional[Camera] = None,
    c: Optional[float] = None,
    x0: Optional[float] = None,
    y0: Optional[float] = None,
    distortion: Optional[Sequence[float]] = None,
    sigma: float = 0.005,
    angle_unit: AngleUnitName = "rad",
) -> ResectionBatch:
    """Resects the exterior orientation of many photos at once, in parallel
    (the GIL is released), interior orientation fixed: the fixed-size path,
    with the same solution and statistics as :func:`resect`.

    Parameters
    ----------
    points_in_object : array_like, shape (m, 3)
        Control points of all photos.
    xy_in_photo : array_like, shape (m, 2)
        Their photo coordinates.
    photo_index : array_like of int, shape (m,)
        The photo of each row, numbering the photos 0..p-1 (at least 3
        points each; any order).
    {camera}
    {sigma}
    angle_unit : {{'rad', 'deg', 'gon'}}, default 'rad'
        The unit of the rotations and their covariances.

    Returns
    -------
    ResectionBatch
        Per photo: ``centres``, ``rotations`` (omega, phi, kappa),
        ``covariances``, ``sigma0`` (masked where r = 0), ``redundancy``,
        ``iterations``; per control row in the order given: ``residuals``,
        ``redundancy_numbers`` and ``w`` (masked where uncontrolled).

    Raises
    ------
    ColinearError
        For a photo that cannot be resected, with its ``index``.
    """
    pts, _ = rows(points_in_object, 3, "points_in_object", finite=False)
    xy, _ = rows(xy_in_photo, 2, "xy_in_photo", finite=False)
    ph = indices(photo_index, "photo_index")
    out = ResectionBatch(_native.resect_many(pts, xy, ph, camera_values(c, x0, y0, distortion, camera), positive(sigma, "sigma"), angle_unit))
    out["sigma0"], out["w"] = missing(out["sigma0"]), missing(out["w"])
    return out


@shared_doc
@guard_panics
def intersect_many(
    xy_in_photo: npt.ArrayLike,
    photo_index: npt.ArrayLike,
    point_index: npt.ArrayLike,
    centres: npt.ArrayLike,
    rotations: npt.ArrayLike,
    *,
    camera: Optional[Camera] = None,
    c: Optional[float] = None,
    x0: Optional[float] = None,
    y0: Optional[float] = None,
    distortion: Optional[Sequence[float]] = None,
    sigma: float = 0.005,
    rotation_kind: RotationKindName = "opk",
    angle_unit: AngleUnitName = "rad",
) -> IntersectionBatch:
    """Intersects many points at once, in parallel (the GIL is released).

    Parameters
    ----------
    xy_in_photo : array_like, shape (m, 2)
        The observations.
    photo_index : array_like of int, shape (m,)
        The photo of each observation, into ``centres`` and ``rotations``.
    point_index : array_like of int, shape (m,)
        The point of each observation, numbering the points 0..n-1.
    centres : array_like, shape (p, 3)
        The photos' projection centres.
    rotations : array_like, shape (p, k)
        The photos' rotations.
    {camera}
    {sigma}
    {rotation}

    Returns
    -------
    IntersectionBatch
        Per point: ``points``, ``covariances``, ``sigma0`` (masked where
        r = 0), ``redundancy``, ``angle``, ``glancing``.

    Raises
    ------
    ColinearError
        For a point that cannot be intersected, with its ``index``.
    """
    xy, cen, rot = _rays(xy_in_photo, centres, rotations, rotation_kind)
    ph = indices(photo_index, "photo_index")
    pt = indices(point_index, "point_index")
    out = IntersectionBatch(
        _native.intersect_many(xy, ph, pt, cen, rot, rotation_kind, angle_unit, camera_values(c, x0, y0, distortion, camera), positive(sigma, "sigma"))
    )
    out["sigma0"] = missing(out["sigma0"])
    return out


@shared_doc
@guard_panics
def monoplot(
    xy_in_photo: npt.ArrayLike,
    *,
    camera: Optional[Camera] = None,
    c: Optional[float] = None,
    centre: npt.ArrayLike,
    rotation: npt.ArrayLike,
    z: Union[float, npt.ArrayLike, None] = None,
    dtm: Optional[npt.ArrayLike] = None,
    dtm_origin: Optional[Tuple[float, float]] = None,
    dtm_cell: Optional[float] = None,
    dtm_sigma: float = 0.0,
    x0: Optional[float] = None,
    y0: Optional[float] = None,
    distortion: Optional[Sequence[float]] = None,
    sigma: float = 0.005,
    rotation_kind: RotationKindName = "opk",
    angle_unit: AngleUnitName = "rad",
) -> Monoplot:
    """Object points of photo points on known heights or on a terrain
    model, iterating between ray and surface.

    Parameters
    ----------
    xy_in_photo : array_like, shape (n, 2)
        The photo points.
    centre : array_like, shape (3,)
        The photo's projection centre.
    rotation : array_like, shape (k,)
        Its rotation parameters.
    z : float or array_like, shape (n,), optional
        Heights of the points. Give one of ``z`` and ``dtm``.
    dtm : array_like, shape (rows, cols), optional
        A grid of heights, rows from the north; NaN where there is no data.
    dtm_origin : (float, float), optional
        X, Y of the grid's lower-left corner.
    dtm_cell : float, optional
        The grid's cell size.
    dtm_sigma : float, default 0
        Standard deviation of the terrain heights.
    {camera}
    {sigma}
    {rotation}

    Returns
    -------
    Monoplot
        ``points`` (n, 3) and ``covariances`` (n, 3, 3), from ``sigma`` and
        ``dtm_sigma``.
    """
    if (z is None) == (dtm is None):
        raise InputError("monoplot needs one of z (heights) and dtm (a terrain model), " + ("not both" if dtm is not None else "got neither"))
    xy, _ = rows(xy_in_photo, 2, "xy_in_photo", finite=False)
    rot = vector(rotation, param_count(rotation_kind), f"{rotation_kind} rotation")
    zz = None if z is None else _heights(z, xy.shape[0])
    grid = origin = cell = None
    if dtm is not None:
        grid = np.ascontiguousarray(np.asarray(dtm, dtype=np.float64))
        if grid.ndim != 2 or min(grid.shape) < 2:
            raise InputError(f"dtm must be a 2-D grid of at least 2 x 2 heights, got shape {grid.shape}")
        if dtm_origin is None or dtm_cell is None:
            raise InputError("a dtm needs dtm_origin (x, y of its lower-left corner) and dtm_cell")
        origin, cell = pair(dtm_origin, "dtm_origin"), positive(dtm_cell, "dtm_cell")
    pts, cov = _native.monoplot_points(
        xy, vector(centre, 3, "centre"), rot, rotation_kind, angle_unit, camera_values(c, x0, y0, distortion, camera),
        positive(sigma, "sigma"), z=zz, dtm=grid, dtm_origin=origin, dtm_cell=cell,
        dtm_sigma=positive(dtm_sigma, "dtm_sigma", zero=True),
    )
    return Monoplot(pts, cov)
