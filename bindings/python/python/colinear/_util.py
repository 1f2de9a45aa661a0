"""Shape and dtype handling shared by the public functions."""

from __future__ import annotations

import functools
from typing import Any, Callable, Tuple, TypeVar

import numpy as np
import numpy.typing as npt

from .errors import InputError, InternalError

F = TypeVar("F", bound=Callable[..., Any])


def rows(a: npt.ArrayLike, width: int, what: str) -> Tuple[np.ndarray, bool]:
    """``a`` as a C-contiguous float64 (N, width) array, and whether it was one row."""
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1 and arr.shape[0] == width:
        return np.ascontiguousarray(arr.reshape(1, width)), True
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InputError(f"{what} must have shape ({width},) or (N, {width}), got {arr.shape}")
    return np.ascontiguousarray(arr), False


def vector(a: npt.ArrayLike, length: int, what: str) -> np.ndarray:
    """``a`` as a C-contiguous float64 vector of ``length``."""
    arr = np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(-1))
    if arr.shape[0] != length:
        raise InputError(f"{what} must have {length} values, got {arr.shape[0]}")
    return arr


def guard_panics(fn: F) -> F:
    """Turns a panic of the compiled core (pyo3's PanicException, a
    BaseException) into :class:`InternalError`."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except BaseException as e:  # noqa: B902 - PanicException is a BaseException
            if type(e).__name__ == "PanicException":
                raise InternalError(f"internal error in colinear's core: {e}") from e
            raise

    return wrapper  # type: ignore[return-value]
