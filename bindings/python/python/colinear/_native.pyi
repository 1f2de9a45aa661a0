"""Type stubs of the compiled core (checked against it by mypy stubtest)."""

from typing import Any, Dict, List, Optional, Tuple, final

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
    "resect_photo",
    "intersect_point",
    "monoplot_points",
    "intersect_many",
    "resect_many",
    "Project",
    "example_names",
    "write_example",
    "report_html",
    "opencv_project",
    "opencv_from_camera",
    "camera_from_opencv",
    "read_camera_file",
    "import_colmap_model",
    "calibrate",
    "results_checked",
    "RESULTS_SCHEMA",
    "write_output",
    "run_cli",
    "register_transformations",
]

__version__: str
RESULTS_SCHEMA: str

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
def resect_photo(
    points: np.ndarray, xy: np.ndarray, camera_values: np.ndarray, sigma: float, estimate_io: bool, kind: str, unit: str
) -> Dict[str, Any]: ...
def intersect_point(
    xy: np.ndarray,
    centres: np.ndarray,
    rotations: np.ndarray,
    kind: str,
    unit: str,
    io: np.ndarray,
    sigma: float,
    closed_form: bool,
) -> Dict[str, Any]: ...
def monoplot_points(
    xy: np.ndarray,
    centre: np.ndarray,
    rotation: np.ndarray,
    kind: str,
    unit: str,
    io: np.ndarray,
    sigma: float,
    z: Optional[np.ndarray] = None,
    dtm: Optional[np.ndarray] = None,
    dtm_origin: Optional[Tuple[float, float]] = None,
    dtm_cell: Optional[float] = None,
    dtm_sigma: float = 0.0,
) -> Tuple[np.ndarray, np.ndarray]: ...
def intersect_many(
    xy: np.ndarray,
    photo_index: np.ndarray,
    point_index: np.ndarray,
    centres: np.ndarray,
    rotations: np.ndarray,
    kind: str,
    unit: str,
    io: np.ndarray,
    sigma: float,
) -> Dict[str, Any]: ...
def resect_many(
    points: np.ndarray,
    xy: np.ndarray,
    photo_index: np.ndarray,
    io: np.ndarray,
    sigma: float,
    unit: str,
) -> Dict[str, Any]: ...
@final
class Project:
    @staticmethod
    def load(path: str) -> Project: ...
    @staticmethod
    def from_tables(tables: Dict[str, Any]) -> Project: ...
    def tables(self) -> Dict[str, Any]: ...
    def counts(self) -> Tuple[int, int, int, int]: ...
    def sources(self) -> List[str]: ...
    @property
    def angle_unit(self) -> str: ...
    @property
    def kind(self) -> str: ...
    def check(self) -> Dict[str, Any]: ...
    def adjust(self, max_iterations: int = 50, solver: str = "auto", full_covariance: bool = False) -> Dict[str, Any]: ...

def example_names() -> List[Tuple[str, str]]: ...
def write_example(name: str, directory: str, force: bool = False) -> str: ...
def report_html(results: Dict[str, Any], title: str) -> str: ...
def opencv_project(camera: np.ndarray, points: np.ndarray) -> np.ndarray: ...
def opencv_from_camera(io: np.ndarray, fmt: Tuple[float, float, float]) -> Tuple[List[float], bool, float, float]: ...
def camera_from_opencv(camera: np.ndarray, fmt: Tuple[float, float, float]) -> Tuple[List[float], bool, float, float]: ...
def read_camera_file(path: str) -> List[Tuple[str, List[float], float, float]]: ...
def import_colmap_model(
    model: str,
    output: str,
    sigma: float,
    datum: str,
    estimate_cameras: bool,
    control: Optional[str] = None,
    marks: Optional[str] = None,
    crs: Optional[str] = None,
    force: bool = False,
) -> Tuple[str, str, List[Tuple[str, float]], List[str], List[Tuple[int, int]], int, int]: ...
def calibrate(
    target_ids: List[str],
    target: np.ndarray,
    photos: List[str],
    points: List[str],
    uv: np.ndarray,
    sigma: Optional[np.ndarray],
    estimate: List[str],
    fix_aspect_ratio: bool,
    start: Optional[np.ndarray],
    default_sigma: float,
    photogrammetric: Optional[Tuple[float, float, float]],
) -> Tuple[
    Dict[str, Any], List[float], List[float], List[float], float, List[Tuple[str, Tuple[float, float, float], Tuple[float, float, float]]], float
]: ...
def results_checked(results: Any) -> Dict[str, Any]: ...
def write_output(path: str, text: str, inputs: List[str], force: bool) -> None: ...
def run_cli(argv: List[str]) -> int: ...
def register_transformations(transformations: Any) -> bool: ...
