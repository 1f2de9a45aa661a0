"""The exception hierarchy of colinear.

Every error colinear raises is a :class:`ColinearError`; a panic inside the
compiled core (a bug) arrives as :class:`InternalError`, never as a crash.
Attributes name what went wrong: ``index`` is the row of the offending item
in a vectorised call (``None`` for a scalar call).
"""

from __future__ import annotations

from typing import Optional

__all__ = [
    "ColinearError",
    "InputError",
    "GeometryError",
    "PointBehindCameraError",
    "GimbalLockError",
    "RayError",
    "NotSolvableError",
    "NotConvergedError",
    "InternalError",
]


class ColinearError(Exception):
    """Base class of every colinear error."""

    index: Optional[int] = None


class InputError(ColinearError, ValueError):
    """An argument is malformed: wrong shape, non-finite value, unknown name."""


class GeometryError(ColinearError):
    """The geometry has no trustworthy answer."""


class PointBehindCameraError(GeometryError):
    """An object point lies behind the photo (photo-space depth D >= 0).

    Attributes: ``index`` (row of the point), ``depth`` (D).
    """

    depth: float = float("nan")


class GimbalLockError(GeometryError):
    """The middle angle of omega-phi-kappa / phi-omega-kappa is at +-90 degrees.

    Attributes: ``index``, ``cos_middle`` (cosine of the middle angle).
    """

    cos_middle: float = float("nan")


class RayError(GeometryError):
    """A photo ray is parallel to the requested plane or meets it behind the photo.

    Attributes: ``index``, ``z`` (the plane's height).
    """

    z: float = float("nan")


class NotSolvableError(ColinearError):
    """The task or block is not solvable: too few observations, coplanar control
    with interior unknowns, a rank defect."""


class NotConvergedError(ColinearError):
    """An iteration did not converge."""


class InternalError(ColinearError):
    """A bug in colinear's compiled core (a Rust panic). Please report it."""
