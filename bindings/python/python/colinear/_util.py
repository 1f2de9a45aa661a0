"""Shape and dtype handling shared by the public functions."""

from __future__ import annotations

import functools
from typing import Any, Callable, Optional, Sequence, Tuple, TypeVar

import numpy as np
import numpy.typing as npt

from .errors import ColinearError, InputError, InternalError

F = TypeVar("F", bound=Callable[..., Any])


def _real(a: npt.ArrayLike, what: str) -> np.ndarray:
    """``a`` as float64; complex input is refused (numpy would drop the
    imaginary part with only a warning), as is anything not numeric."""
    arr = np.asarray(a)
    if np.iscomplexobj(arr):
        raise InputError(f"{what}: complex numbers are not coordinates")
    try:
        return np.asarray(arr, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"{what}: not numbers ({e})") from None


def rows(a: npt.ArrayLike, width: int, what: str, finite: bool = True) -> Tuple[np.ndarray, bool]:
    """``a`` as a C-contiguous float64 (N, width) array of finite numbers,
    and whether it was one row. A NaN or infinity is an InputError naming
    its row: no computation starts on it. ``finite=False`` leaves that to
    the core, whose error also names the photo or point of the row."""
    arr = _real(a, what)
    if arr.ndim == 1 and arr.shape[0] == width:
        arr, single = arr.reshape(1, width), True
    elif arr.ndim != 2 or arr.shape[1] != width:
        raise InputError(f"{what} must have shape ({width},) or (N, {width}), got {arr.shape}")
    else:
        single = False
    bad = ~np.isfinite(arr).all(axis=1) if finite else np.zeros(0, dtype=bool)
    if bad.any():
        i = int(np.argmax(bad))
        err = InputError(f"{what}: row {i} is not finite ({arr[i].tolist()})")
        err.index = i
        raise err
    return np.ascontiguousarray(arr), single


def finite_result(out: np.ndarray, what: str) -> np.ndarray:
    """``out`` if every value is finite; else an InputError naming the first
    row whose result is not (its input lies beyond what the formula holds)."""
    if out.size == 0:
        return out
    flat = out.reshape(out.shape[0], -1) if out.ndim > 1 else out.reshape(-1, 1)
    bad = ~np.isfinite(flat).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        err = InputError(f"{what}: the result of row {i} is not finite: its input is out of range")
        err.index = i
        raise err
    return out


def indices(a: npt.ArrayLike, what: str) -> np.ndarray:
    """``a`` as a C-contiguous int64 vector of whole, non-negative numbers
    (0.5 is refused, not truncated to 0)."""
    arr = np.asarray(a).reshape(-1)
    if arr.dtype.kind == "b" or arr.dtype.kind not in "iuf":
        if arr.size or arr.dtype.kind not in "O":
            raise InputError(f"{what} must be whole numbers, not {arr.dtype}")
    if arr.dtype.kind == "f":
        if not (np.isfinite(arr).all() and (arr == np.round(arr)).all()):
            i = int(np.argmax(~(np.isfinite(arr) & (arr == np.round(arr)))))
            raise InputError(f"{what}[{i}] = {arr[i]} is not a whole number")
    out = np.ascontiguousarray(arr.astype(np.int64))
    if (out < 0).any():
        i = int(np.argmax(out < 0))
        raise InputError(f"{what}[{i}] = {out[i]} is negative")
    return out


def vector(a: npt.ArrayLike, length: int, what: str) -> np.ndarray:
    """``a`` as a C-contiguous float64 vector of ``length``."""
    arr = np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(-1))
    if arr.shape[0] != length:
        raise InputError(f"{what} must have {length} values, got {arr.shape[0]}")
    return arr


def distortion_values(distortion: Any) -> np.ndarray:
    """The 8 correction coefficients (k1, k2, k3, p1, p2, b1, b2, aspect)
    from 5 (Brown's alone) or 8."""
    d = _real(distortion, "distortion").reshape(-1)
    if d.size not in (5, 8):
        raise InputError(f"distortion must be (k1, k2, k3, p1, p2[, b1, b2, aspect]), got {d.size} values")
    return np.ascontiguousarray(np.concatenate([d, np.zeros(8 - d.size)]), dtype=np.float64)


def guard_panics(fn: F) -> F:
    """Turns a panic of the compiled core (pyo3's PanicException, a
    BaseException) into :class:`InternalError`."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except ColinearError:
            raise
        except (TypeError, ValueError, OverflowError, IndexError) as e:
            # An argument the core could not take (None for a unit, -1 for
            # a count, 2**70): an InputError like every other bad input.
            raise InputError(f"{getattr(fn, '__name__', 'call')}: {type(e).__name__}: {e}") from e
        except BaseException as e:  # noqa: B902 - PanicException is a BaseException
            if type(e).__name__ == "PanicException":
                raise InternalError(f"internal error in colinear's core: {e}") from e
            raise

    return wrapper  # type: ignore[return-value]


def scalar(v: Any, what: str) -> float:
    """``v`` as a float: a number, a numpy scalar or a one-element array."""
    arr = _real(v, what)
    if arr.size != 1:
        raise InputError(f"{what} must be one number, got shape {arr.shape}")
    return float(arr.reshape(-1)[0])


def interior(c: Any, x0: Any, y0: Any, distortion: Optional[Sequence[float]], camera: Any = None) -> np.ndarray:
    """(c, x0, y0, k1, k2, k3, p1, p2, b1, b2, aspect) as the core takes it, from a
    :class:`~colinear.Camera` or from the loose ``c, x0, y0, distortion``
    (one of the two: both is an error, as is neither)."""
    if camera is not None:
        loose = [k for k, v in (("c", c), ("x0", x0), ("y0", y0), ("distortion", distortion)) if v is not None]
        if loose:
            raise InputError(f"give camera= or {', '.join(loose)}, not both")
        if not all(hasattr(camera, k) for k in ("c", "x0", "y0", "k1", "k2", "k3", "p1", "p2")):
            raise InputError(f"camera must be a colinear.Camera, not a {type(camera).__name__}")
        if getattr(camera, "opencv", None) is not None:
            raise InputError(
                f"camera {getattr(camera, 'id', '')}: the photo-coordinate functions take the photogrammetric camera; "
                "an OpenCV camera projects with OpenCvCamera.project (or converts with OpenCvCamera.convert)"
            )
        if getattr(camera, "estimate", ()) or getattr(camera, "sigma", {}):
            raise InputError(
                f"camera {getattr(camera, 'id', '')}: estimate and sigma apply to Block adjustments; the tasks use the camera's values"
                " (resect(estimate_interior=True) estimates c, x0, y0)"
            )
        c, x0, y0 = camera.c, camera.x0, camera.y0
        distortion = (camera.k1, camera.k2, camera.k3, camera.p1, camera.p2, camera.b1, camera.b2, camera.aspect)
    if c is None:
        raise InputError("the interior orientation is missing: give camera=colinear.Camera(...) or c=")
    x0 = 0.0 if x0 is None else x0
    y0 = 0.0 if y0 is None else y0
    d = distortion_values(np.zeros(5) if distortion is None else distortion)
    return np.ascontiguousarray([scalar(c, "c"), scalar(x0, "x0"), scalar(y0, "y0"), *d.tolist()], dtype=np.float64)


def camera_values(c: Any, x0: Any, y0: Any, distortion: Optional[Sequence[float]], camera: Any = None) -> np.ndarray:
    """The camera of a task as the core takes it: a photogrammetric
    camera's 11 values (:func:`interior`), or an OpenCV camera's 17 (fx,
    fy, cx, cy, skew, k1..k6, p1, p2, s1..s4; its photo points in pixels)
    from ``camera=Camera(id, opencv=...)``."""
    opencv = getattr(camera, "opencv", None)
    if opencv is None:
        return interior(c, x0, y0, distortion, camera)
    loose = [k for k, v in (("c", c), ("x0", x0), ("y0", y0), ("distortion", distortion)) if v is not None]
    if loose:
        raise InputError(f"give camera= or {', '.join(loose)}, not both")
    if getattr(camera, "estimate", ()) or getattr(camera, "sigma", {}):
        raise InputError(
            f"camera {getattr(camera, 'id', '')}: estimate and sigma apply to Block adjustments; the tasks use the camera's values"
            " (resect(estimate_interior=True) estimates fx, fy, cx, cy)"
        )
    values: np.ndarray = opencv._values()
    return values


def positive(v: Any, what: str, zero: bool = False) -> float:
    """``v`` as a finite float > 0 (>= 0 with ``zero``)."""
    x = scalar(v, what)
    if not (np.isfinite(x) and (x >= 0 if zero else x > 0)):
        raise InputError(f"{what} = {x} must be finite and {'>= 0' if zero else '> 0'}")
    return x


def pair(v: Any, what: str) -> Tuple[float, float]:
    """``v`` as two floats (a tuple, list or array of two)."""
    arr = _real(v, what).reshape(-1)
    if arr.size != 2:
        raise InputError(f"{what} must be two numbers, got {arr.size}")
    return float(arr[0]), float(arr[1])


def missing(a: np.ndarray) -> "np.ma.MaskedArray[Any, Any]":
    """An array in which the core marks an undefined value (σ0 where r = 0,
    Baarda's w of an uncontrolled coordinate) as NaN, as a masked array:
    those entries are masked (and hold 0), never a number."""
    undefined = np.isnan(a)
    return np.ma.MaskedArray(np.where(undefined, 0.0, a), mask=undefined)


#: numpydoc text of the parameters every task and projection shares; a
#: docstring names them as ``{camera}``, ``{rotation}``, ``{sigma}``.
SHARED_PARAMETERS = {
    "camera": """camera : colinear.Camera, optional
        The interior orientation: c, x0, y0, Brown distortion k1, k2, k3,
        p1, p2, Fraser's b1, b2 and the aspect (photo units, mm). Or give the
        loose parameters below. The tasks (resect, intersect, monoplot) also
        take ``Camera(id, opencv=OpenCvCamera(...))``: photo points and
        sigma are then pixels (OpenCV's origin, y down).
    c, x0, y0 : float, optional
        Principal distance (> 0) and principal point, photo units; x0 and y0
        default to 0. Not together with ``camera``.
    distortion : sequence of 5 or 8 floats, optional
        k1, k2, k3, p1, p2[, b1, b2, aspect] (correction form). Not together
        with ``camera``.""",
    "rotation": """rotation_kind : {'opk', 'pok', 'quaternion', 'angle_axis'}, default 'opk'
        The parameters of the rotations R (photo to object).
    angle_unit : {'rad', 'deg', 'gon'}, default 'rad'
        The unit of every angle in and out.""",
    "sigma": """sigma : float, default 0.005
        A-priori standard deviation of a photo coordinate (photo units).""",
}


def shared_doc(fn: F) -> F:
    """Fills the ``{camera}``, ``{rotation}`` and ``{sigma}`` parameter
    sections of ``fn``'s numpydoc docstring."""
    if fn.__doc__:
        fn.__doc__ = fn.__doc__.format(**SHARED_PARAMETERS)
    return fn
