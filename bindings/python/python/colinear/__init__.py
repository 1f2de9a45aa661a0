"""colinear: photogrammetric adjustment on the collinearity equations.

Conventions (docs/conventions.md): R maps photo-space vectors into object
space; photo coordinates have x right, y up, c > 0; angles are radians
unless a function takes an ``angle_unit`` / ``unit`` (rad, deg, gon).
"""

from __future__ import annotations

from . import crs, errors, examples
from ._types import AdjustedRotationName, AngleUnitName, RotationKindName
from .block import Block, Camera, Frame, Photo, Point, Result
from ._native import __version__
from .errors import (
    ColinearError,
    GeometryError,
    GimbalLockError,
    InputError,
    InternalError,
    NotConvergedError,
    NotSolvableError,
    PointBehindCameraError,
    RayError,
)
from .geometry import (
    distort,
    object_from_photo,
    photo_from_pixel,
    pixel_from_photo,
    project,
    project_jacobians,
    undistort,
)
from .rotation import convert_rotation, from_rad, rotation_matrix, rotation_params, to_rad
from ._results import IntersectionBatch, Monoplot, ResectionBatch, Verdict
from .colmap import ColmapImport, import_colmap
from .opencv import Calibration, CameraRecord, Conversion, ImageFormat, OpenCvCamera, calibrate, read_cameras
from .tasks import Intersection, Resection, intersect, intersect_many, intersect_two_rays, monoplot, resect, resect_many

__all__ = [
    "__version__",
    "crs",
    "errors",
    "examples",
    "AdjustedRotationName",
    "AngleUnitName",
    "RotationKindName",
    "Block",
    "Camera",
    "Photo",
    "Point",
    "Result",
    "Frame",
    "Verdict",
    "OpenCvCamera",
    "ImageFormat",
    "Conversion",
    "CameraRecord",
    "read_cameras",
    "import_colmap",
    "ColmapImport",
    "Calibration",
    "calibrate",
    "ResectionBatch",
    "IntersectionBatch",
    "Monoplot",
    "ColinearError",
    "GeometryError",
    "GimbalLockError",
    "InputError",
    "InternalError",
    "NotConvergedError",
    "NotSolvableError",
    "PointBehindCameraError",
    "RayError",
    "project",
    "project_jacobians",
    "object_from_photo",
    "distort",
    "undistort",
    "photo_from_pixel",
    "pixel_from_photo",
    "rotation_matrix",
    "rotation_params",
    "convert_rotation",
    "to_rad",
    "from_rad",
    "Resection",
    "Intersection",
    "resect",
    "intersect",
    "intersect_two_rays",
    "intersect_many",
    "resect_many",
    "monoplot",
]
