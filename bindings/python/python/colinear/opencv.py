"""OpenCV's camera model, and conversion between it and colinear's
photogrammetric :class:`~colinear.Camera` (docs/conventions.md, "The OpenCV
camera model").

OpenCV's camera frame is x right, y down, z forward; pixels have their origin
at the centre of the top-left pixel, v down. Distortion acts forward on the
ideal normalised point::

    x' = X/Z, y' = Y/Z, r² = x'² + y'²
    x'' = x' (1 + k1 r² + k2 r⁴ + k3 r⁶)/(1 + k4 r² + k5 r⁴ + k6 r⁶) + 2 p1 x'y' + p2 (r² + 2x'²) + s1 r² + s2 r⁴
    y'' = y' (same ratio) + p1 (r² + 2y'²) + 2 p2 x'y' + s3 r² + s4 r⁴
    u = fx x'' + skew y'' + cx,  v = fy y'' + cy
"""

from __future__ import annotations

from dataclasses import astuple, dataclass
from typing import TYPE_CHECKING, Any, Generic, List, Mapping, NamedTuple, Optional, Sequence, TypeVar, Union

import numpy as np
import numpy.typing as npt

from . import _native
from ._util import guard_panics, rows
from .block import _CAMERA_PARAMETERS, Camera, _photogrammetric
from .errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from .block import Result

__all__ = ["OpenCvCamera", "ImageFormat", "Conversion", "CameraRecord", "read_cameras", "Calibration", "calibrate"]

T = TypeVar("T")


@dataclass(frozen=True)
class ImageFormat:
    """An image format: ``width`` and ``height`` in pixels and the square
    ``pixel_size`` in photo units (mm); the photo origin is the image centre.
    """

    width: float
    height: float
    pixel_size: float


@dataclass(frozen=True)
class Conversion(Generic[T]):
    """A camera converted to the other description.

    Attributes
    ----------
    camera : Camera or OpenCvCamera
        The camera in the target description.
    exact : bool
        A pure relabelling (no distortion, fx = fy, no skew).
    max_residual_px, rms_residual_px : float
        Largest and RMS distance, in pixels, between where the source and the
        converted camera image the same ray, over a 25 x 25 grid covering the
        format (0 to rounding when exact; otherwise the fit's quality).
    """

    camera: T
    exact: bool
    max_residual_px: float
    rms_residual_px: float


@dataclass(frozen=True)
class OpenCvCamera:
    """OpenCV's camera: ``fx``, ``fy``, ``cx``, ``cy`` and ``skew`` in pixels,
    rational radial ``k1..k6``, tangential ``p1, p2``, thin prism ``s1..s4``.
    Validated when made (fx, fy > 0, every value finite)."""

    fx: float
    fy: float
    cx: float
    cy: float
    skew: float = 0.0
    k1: float = 0.0
    k2: float = 0.0
    k3: float = 0.0
    k4: float = 0.0
    k5: float = 0.0
    k6: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    s1: float = 0.0
    s2: float = 0.0
    s3: float = 0.0
    s4: float = 0.0

    def __post_init__(self) -> None:
        guard_panics(_native.opencv_project)(self._values(), np.zeros((0, 3)))

    def _values(self) -> np.ndarray:
        # A field that is no number is the documented InputError (#29:
        # OpenCvCamera('abc', ...) raised numpy's ValueError).
        try:
            return np.ascontiguousarray(astuple(self), dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise InputError(f"OpenCvCamera: every field is a number (fx, fy, cx, cy, ...): {e}") from None

    @classmethod
    def from_opencv(cls, camera_matrix: npt.ArrayLike, dist_coeffs: Sequence[float]) -> "OpenCvCamera":
        """From OpenCV's 3 x 3 camera matrix and ``distCoeffs`` (4, 5, 8, 12
        or 14 values in OpenCV's order k1, k2, p1, p2, k3, k4, k5, k6,
        s1..s4, tau_x, tau_y; the tilted-sensor tau must be 0)."""
        k = np.asarray(camera_matrix, dtype=np.float64)
        d = [float(v) for v in np.asarray(dist_coeffs, dtype=np.float64).reshape(-1)]
        if k.shape != (3, 3):
            raise InputError(f"camera_matrix must be 3 x 3, got shape {k.shape}")
        if (k[1, 0], k[2, 0], k[2, 1], k[2, 2]) != (0.0, 0.0, 0.0, 1.0):
            raise InputError(f"camera_matrix must be [[fx, skew, cx], [0, fy, cy], [0, 0, 1]], got {k.tolist()}")
        if len(d) not in (4, 5, 8, 12, 14):
            raise InputError(f"dist_coeffs takes 4, 5, 8, 12 or 14 values, got {len(d)}")
        if len(d) == 14 and (d[12], d[13]) != (0.0, 0.0):
            raise InputError(f"the tilted-sensor coefficients tau_x, tau_y = {d[12]}, {d[13]} are not represented (give them as 0)")
        d = (d + [0.0] * (12 - len(d)))[:12]
        return cls(k[0, 0], k[1, 1], k[0, 2], k[1, 2], k[0, 1], d[0], d[1], d[4], d[5], d[6], d[7], d[2], d[3], d[8], d[9], d[10], d[11])

    @property
    def camera_matrix(self) -> np.ndarray:
        """OpenCV's 3 x 3 camera matrix K."""
        return np.array([[self.fx, self.skew, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist_coeffs(self) -> np.ndarray:
        """OpenCV's ``distCoeffs`` (12 values, its order)."""
        return np.array([self.k1, self.k2, self.p1, self.p2, self.k3, self.k4, self.k5, self.k6, self.s1, self.s2, self.s3, self.s4])

    @guard_panics
    def project(self, points_in_camera: npt.ArrayLike) -> np.ndarray:
        """Pixels of points of the OpenCV camera frame.

        Parameters
        ----------
        points_in_camera : array_like, shape (3,) or (N, 3)
            X right, Y down, Z forward (> 0).

        Returns
        -------
        ndarray, shape (2,) or (N, 2)
            u, v in OpenCV's pixels.
        """
        p, single = rows(points_in_camera, 3, "points_in_camera")
        uv: np.ndarray = _native.opencv_project(self._values(), p)
        return uv[0] if single else uv

    @guard_panics
    def convert(self, image: ImageFormat, *, id: Optional[str] = None) -> "Conversion[Camera]":
        """colinear's photogrammetric camera of this one over ``image``:
        exact for a distortion-free camera (fx != fy and skew become
        Fraser's b1 = fy/fx - 1 and b2 = skew/fx), else c, x0, y0, k1, k2,
        k3, p1, p2, b1, b2 fitted (what the photogrammetric camera cannot
        express, k4..k6 and s1..s4, shows in the residual).

        Parameters
        ----------
        image : ImageFormat
            The format both describe.
        id : str, optional
            The id of the new Camera (default ``"camera"``).

        Returns
        -------
        Conversion
            ``camera`` (a :class:`~colinear.Camera`), ``exact`` and the
            residuals in pixels.
        """
        v, exact, mx, rms = _native.camera_from_opencv(self._values(), (image.width, image.height, image.pixel_size))
        return Conversion(_photogrammetric(id or "camera", v), exact, mx, rms)


@guard_panics
def opencv_of(camera: Camera, image: ImageFormat) -> Conversion[OpenCvCamera]:
    """OpenCV's description of a photogrammetric camera over ``image``
    (:meth:`colinear.Camera.convert`)."""
    if camera.c is None or camera.opencv is not None:
        raise InputError(f"camera {camera.id}: an OpenCV camera already (its opencv= is the description)")
    io = np.ascontiguousarray([getattr(camera, k) for k in _CAMERA_PARAMETERS], dtype=np.float64)
    v, exact, mx, rms = _native.opencv_from_camera(io, (image.width, image.height, image.pixel_size))
    return Conversion(OpenCvCamera(*v), exact, mx, rms)


class CameraRecord(NamedTuple):
    """A camera read from a file: its ``id``, the ``camera`` and the image
    size ``width`` x ``height`` in pixels."""

    id: str
    camera: OpenCvCamera
    width: float
    height: float


@guard_panics
def read_cameras(path: str) -> List[CameraRecord]:
    """The cameras of a file users have.

    Parameters
    ----------
    path : str
        An OpenCV calibration as ``cv2.FileStorage`` writes it (.yml, .yaml
        or .json: ``camera_matrix``, ``distortion_coefficients``,
        ``image_width``, ``image_height``) or COLMAP's ``cameras.txt``
        (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV;
        its principal point moved by COLMAP's half pixel).

    Returns
    -------
    list of CameraRecord
        In the file's order; ``ImageFormat(r.width, r.height, pixel_size)``
        converts one with :meth:`OpenCvCamera.convert`.
    """
    return [CameraRecord(i, OpenCvCamera(*v), w, h) for i, v, w, h in _native.read_camera_file(str(path))]


OPENCV_DEFAULT_ESTIMATE = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")
PHOTOGRAMMETRIC_DEFAULT_ESTIMATE = ("c", "x0", "y0", "k1", "k2", "k3", "p1", "p2")


@dataclass(frozen=True)
class Calibration:
    """A planar-target calibration (:func:`calibrate`): the adjustment's
    ``result``, the ``camera`` and Zhang's ``start`` in the model estimated
    (an :class:`OpenCvCamera`, or a photogrammetric :class:`~colinear.Camera`),
    and OpenCV's terms — ``opencv`` (the camera itself, or the photogrammetric
    one converted, with ``opencv_residual_px``), per view (``view_ids``)
    ``rvecs`` and ``tvecs`` ((n, 3) arrays: ``x_cv = R(rvec) X + tvec``, X in
    the target's frame) and ``rms_px``, OpenCV's RMS reprojection error in
    pixels."""

    result: "Result"
    camera: Union[OpenCvCamera, Camera]
    start: Union[OpenCvCamera, Camera]
    opencv: OpenCvCamera
    opencv_residual_px: float
    view_ids: List[str]
    rvecs: np.ndarray
    tvecs: np.ndarray
    rms_px: float


@guard_panics
def calibrate(
    target: Any,
    marks: Any,
    *,
    estimate: Optional[Sequence[str]] = None,
    fix_aspect_ratio: bool = False,
    start: Optional[OpenCvCamera] = None,
    sigma: float = 1.0,
    photogrammetric: Optional[ImageFormat] = None,
) -> Calibration:
    """Calibrates an OpenCV camera from views of a planar target, as
    ``cv2.calibrateCamera`` does: Zhang's closed form starts the camera,
    the rigorous bundle (target fixed, views and camera unknown) gives it
    with the adjustment's statistics (``docs/tasks.md``).

    Parameters
    ----------
    target : mapping id -> (X, Y, Z), or (n, 3) array-like
        The target's points, on a plane (ids ``"0".."n-1"`` for an array).
    marks : mapping, DataFrame, rows or ndarray
        ``photo, point, x, y[, sigma]`` as a :class:`~colinear.Block` takes
        observations: pixels with OpenCV's origin (the centre of the
        top-left pixel), u right, v down.
    estimate : sequence of str, optional
        The unknowns among fx, fy, cx, cy, skew, k1..k6, p1, p2, s1..s4;
        default what ``cv2.calibrateCamera`` estimates: fx, fy, cx, cy, k1,
        k2, p1, p2, k3 (without fy with ``fix_aspect_ratio``). With
        ``photogrammetric``: among c, x0, y0, k1, k2, k3, p1, p2, default all.
    fix_aspect_ratio : bool, default False
        fy moves with fx (OpenCV's ``CALIB_FIX_ASPECT_RATIO``).
    start : OpenCvCamera, optional
        The start camera (``CALIB_USE_INTRINSIC_GUESS``); default Zhang's.
    sigma : float, default 1.0
        The sigma of marks that give none, pixels.
    photogrammetric : ImageFormat, optional
        Estimate the photogrammetric camera (c, x0, y0, k1..p2 in photo
        units) over this format instead of OpenCV's: the marks become photo
        coordinates (origin at the image centre, y up).

    Returns
    -------
    Calibration

    Raises
    ------
    InputError
        A target off its plane, a mark of an unknown point, a bad name.
    NotSolvableError
        Too few views or marks for the unknowns.
    """
    from .block import Result, _observations

    start_values = None if start is None else _start_values(start)
    if isinstance(target, Mapping):
        ids = [str(k) for k in target]
        xyz = rows(np.asarray(list(target.values()), dtype=np.float64).reshape(-1, 3), 3, "target")[0]
    else:
        xyz = rows(target, 3, "target")[0]
        ids = [str(i) for i in range(len(xyz))]
    obs = _observations(marks)
    if any("cov" in o for o in obs):
        raise InputError("marks: a covariance is not taken by calibrate; give sigma")
    uv = np.ascontiguousarray([[o["x"], o["y"]] for o in obs], dtype=np.float64).reshape(-1, 2)
    sig = None
    if any("sigma" in o for o in obs):
        sig = np.ascontiguousarray([o.get("sigma", sigma) for o in obs], dtype=np.float64)
    defaults = OPENCV_DEFAULT_ESTIMATE if photogrammetric is None else PHOTOGRAMMETRIC_DEFAULT_ESTIMATE
    names = list(estimate) if estimate is not None else [n for n in defaults if not (fix_aspect_ratio and n == "fy")]
    fmt = None if photogrammetric is None else (float(photogrammetric.width), float(photogrammetric.height), float(photogrammetric.pixel_size))
    model, camera, first, opencv, residual, views, rms = _native.calibrate(
        ids,
        xyz,
        [o["photo"] for o in obs],
        [o["point"] for o in obs],
        uv,
        sig,
        [str(n) for n in names],
        bool(fix_aspect_ratio),
        start_values,
        float(sigma),
        fmt,
    )

    def of(v: List[float]) -> Union[OpenCvCamera, Camera]:
        if photogrammetric is None:
            return OpenCvCamera(*v)
        return _photogrammetric("calibrated", v)

    return Calibration(
        result=Result._of_model(model, name="calibration"),
        camera=of(camera),
        start=of(first),
        opencv=OpenCvCamera(*opencv),
        opencv_residual_px=float(residual),
        view_ids=[v[0] for v in views],
        rvecs=np.array([v[1] for v in views], dtype=np.float64).reshape(-1, 3),
        tvecs=np.array([v[2] for v in views], dtype=np.float64).reshape(-1, 3),
        rms_px=float(rms),
    )


def _start_values(start: Any) -> np.ndarray:
    """The values of calibrate's start camera, which must be an
    OpenCvCamera (#29: another value raised AttributeError)."""
    if not isinstance(start, OpenCvCamera):
        raise InputError(f"start must be an OpenCvCamera, not {type(start).__name__}")
    return start._values()
