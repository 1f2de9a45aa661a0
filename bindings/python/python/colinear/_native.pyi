"""Type stubs of the compiled core (checked against it by mypy stubtest)."""

from typing import Tuple

import numpy as np

__all__ = [
    "__version__",
    "_panic_for_test",
    "distort",
    "object_from_photo",
    "photo_from_pixel",
    "pixel_from_photo",
    "project_jacobians",
    "project_points",
    "radians_per_unit",
    "rotation_matrices",
    "rotation_params",
    "undistort",
]

__version__: str

def rotation_matrices(params: np.ndarray, kind: str, unit: str) -> np.ndarray: ...
def rotation_params(matrices: np.ndarray, kind: str, unit: str) -> np.ndarray: ...
def radians_per_unit(unit: str) -> float: ...
def project_points(
    points: np.ndarray, io: np.ndarray, centre_in_object: np.ndarray, rotation: np.ndarray, kind: str, unit: str
) -> np.ndarray: ...
def project_jacobians(
    points: np.ndarray, io: np.ndarray, centre_in_object: np.ndarray, rotation: np.ndarray, kind: str, unit: str
) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]: ...
def object_from_photo(
    xy: np.ndarray,
    z: np.ndarray,
    io: np.ndarray,
    centre_in_object: np.ndarray,
    rotation: np.ndarray,
    kind: str,
    unit: str,
) -> np.ndarray: ...
def undistort(xy: np.ndarray, coeffs: np.ndarray) -> np.ndarray: ...
def distort(xy: np.ndarray, coeffs: np.ndarray) -> np.ndarray: ...
def photo_from_pixel(uv: np.ndarray, g: np.ndarray) -> np.ndarray: ...
def pixel_from_photo(xy: np.ndarray, g: np.ndarray) -> np.ndarray: ...
def _panic_for_test() -> None: ...
