"""#16: OpenCV's camera model from Python reproduces OpenCV's own
projectPoints (testdata/opencv/project_points.json), and converts to and
from the photogrammetric Camera: exactly where a relabelling exists, else
with the residual in pixels."""

import json
import pickle
from typing import Tuple
from pathlib import Path

import numpy as np
import pytest

import colinear

DATA = Path(__file__).resolve().parents[3] / "testdata" / "opencv" / "project_points.json"
FORMAT = colinear.ImageFormat(4000, 3000, 0.004)


def test_projection_equals_cv2_project_points() -> None:
    ref = json.loads(DATA.read_text())
    pts = np.array(ref["points_in_camera"])
    for case in ref["cases"]:
        cam = colinear.OpenCvCamera.from_opencv(ref["camera_matrix"], case["dist_coeffs"])
        assert np.abs(cam.project(pts) - np.array(case["pixels"])).max() < 1e-9
        assert np.allclose(cam.camera_matrix, ref["camera_matrix"])
        assert np.allclose(cam.dist_coeffs[: len(case["dist_coeffs"])], case["dist_coeffs"])


def test_a_pinhole_converts_exactly_both_ways() -> None:
    cam = colinear.Camera("k", c=24.0, x0=0.012, y0=-0.031)
    cv = cam.convert(FORMAT)
    assert cv.exact and cv.max_residual_px < 1e-9
    assert cv.camera.fx == cv.camera.fy == 6000.0
    assert cv.camera.cx == pytest.approx(2000 + 0.012 / 0.004 - 0.5)
    assert cv.camera.cy == pytest.approx(1500 + 0.031 / 0.004 - 0.5)
    back = cv.camera.convert(FORMAT, id="k")
    assert back.exact and back.camera.c == pytest.approx(24.0, abs=1e-12)
    assert (back.camera.x0, back.camera.y0) == pytest.approx((0.012, -0.031), abs=1e-12)


def test_a_distorted_camera_is_fitted_with_its_residual_reported() -> None:
    cam = colinear.Camera("k", c=24.0, x0=0.012, y0=-0.031, k1=2e-4, k2=-3e-7, p1=1e-5, p2=-2e-5)
    cv = cam.convert(FORMAT)
    assert not cv.exact and 1e-6 < cv.max_residual_px < 0.1 and cv.rms_residual_px <= cv.max_residual_px
    back = cv.camera.convert(FORMAT, id="k")
    assert abs(back.camera.c - 24.0) < 1e-4 and abs(back.camera.k1 - 2e-4) < 1e-6
    # fx != fy and skew are Fraser's b1 and b2: exact, both ways.
    aspect = colinear.OpenCvCamera(6000.0, 6060.0, 1999.5, 1499.5, skew=1.5).convert(FORMAT)
    assert aspect.exact and aspect.max_residual_px < 1e-9
    assert abs(aspect.camera.b1 - 0.01) < 1e-15 and abs(aspect.camera.b2 - 1.5 / 6000.0) < 1e-15
    again = aspect.camera.convert(FORMAT)
    assert again.exact and abs(again.camera.fx - 6000.0) < 1e-9 and abs(again.camera.skew - 1.5) < 1e-9
    assert pickle.loads(pickle.dumps(aspect)).camera == aspect.camera
    # The thin prism has no photogrammetric term: it shows, it is not hidden.
    prism = colinear.OpenCvCamera(6000.0, 6000.0, 1999.5, 1499.5, s1=2e-2, s3=-2e-2).convert(FORMAT)
    assert not prism.exact and prism.max_residual_px > 0.1


def test_bad_cameras_and_formats_are_input_errors() -> None:
    with pytest.raises(colinear.InputError):
        colinear.OpenCvCamera(0.0, 1.0, 0.0, 0.0)
    with pytest.raises(colinear.InputError, match="dist_coeffs"):
        colinear.OpenCvCamera.from_opencv(np.eye(3), [0.1] * 6)
    with pytest.raises(colinear.InputError, match="image format"):
        colinear.Camera("k", c=24.0).convert(colinear.ImageFormat(4000, 3000, 0.0))
    with pytest.raises(colinear.InputError, match="camera_matrix"):
        colinear.OpenCvCamera.from_opencv([[1000.0, 0, 500], [0, 1000.0, 400], [0, 0, 2.0]], [0.0] * 4)
    # cv2.calibrateCamera with CALIB_TILTED_MODEL returns 14 coefficients.
    cam = colinear.OpenCvCamera.from_opencv(np.eye(3) * [1000.0, 1000.0, 1.0], [0.1] + [0.0] * 13)
    assert cam.k1 == 0.1
    with pytest.raises(colinear.InputError, match="tilted"):
        colinear.OpenCvCamera.from_opencv(np.eye(3), [0.0] * 12 + [0.01, 0.0])
    with pytest.raises(colinear.NotSolvableError, match="singular"):
        colinear.Camera("k", c=24.0, k1=1e-4).convert(colinear.ImageFormat(1, 1, 0.004))
    with pytest.raises(colinear.PointBehindCameraError):
        colinear.OpenCvCamera(1000.0, 1000.0, 0.0, 0.0).project([0.0, 0.0, -1.0])


def test_camera_files_users_have_are_read() -> None:
    cams = DATA.parent.parent / "cameras"
    yml = colinear.read_cameras(str(cams / "calib.yml"))
    js = colinear.read_cameras(str(cams / "calib.json"))
    assert len(yml) == 1 and yml[0].camera == js[0].camera and (yml[0].width, yml[0].height) == (4000, 3000)
    colmap = colinear.read_cameras(str(cams / "cameras.txt"))
    assert [r.id for r in colmap] == ["1", "2", "3", "4"] and colmap[0].camera.cx == 1535.5
    conv = yml[0].camera.convert(colinear.ImageFormat(yml[0].width, yml[0].height, 0.004), id=yml[0].id)
    assert conv.camera.id == "calib" and not conv.exact
    with pytest.raises(colinear.InputError, match="unknown camera file"):
        colinear.read_cameras("x.csv")
    with pytest.raises(colinear.InputError, match="No such file|not found|os error"):
        colinear.read_cameras(str(cams / "missing.yml"))


CALIBRATION = Path(__file__).resolve().parents[3] / "testdata" / "calibration"


def _calibration_block(camera: colinear.Camera) -> colinear.Block:
    """The bundled planar-target calibration (written by bench/calibrate.py
    with OpenCV) as a Block: the target fixed, the views unoriented."""
    target = [line.split(",") for line in (CALIBRATION / "target.csv").read_text().splitlines()[1:]]
    marks = [line.split(",") for line in (CALIBRATION / "marks.csv").read_text().splitlines()[1:]]
    views = sorted({m[0] for m in marks})
    return colinear.Block(
        cameras=[camera],
        photos=[colinear.Photo(v, camera.id) for v in views],
        points=[colinear.Point(i, float(x), float(y), float(z)) for i, x, y, z in target],
        observations=[(m[0], m[1], float(m[2]), float(m[3]), 0.2) for m in marks],
    )


def test_an_opencv_camera_is_adjusted_in_a_block_as_cv2_calibrate_camera_does() -> None:
    ref = json.loads((CALIBRATION / "opencv_calibrate_camera.json").read_text())
    start = colinear.OpenCvCamera(1510.0, 1515.0, 630.0, 474.0)
    names = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]
    r = _calibration_block(colinear.Camera("board", opencv=start, estimate=names)).adjust()
    cam = r.interior["board"]
    assert cam["model"] == "opencv" and cam["parameters"][:4] == ["fx", "fy", "cx", "cy"]
    k, d = ref["camera_matrix"], ref["dist_coeffs"]
    opencv = dict(zip(names, [k[0][0], k[1][1], k[0][2], k[1][2], d[0], d[1], d[2], d[3], d[4]]))
    for n in names:
        assert abs(cam[n] - opencv[n]) < 0.01 * cam["std"][n], n
    # Pixels residuals: OpenCV's RMS over the marks.
    rms = float(np.sqrt((r.residuals**2).sum(axis=1).mean()))
    assert abs(rms - ref["rms_px"]) < 1e-6
    # fix_aspect_ratio: fy follows fx.
    tied = colinear.Camera(
        "board", opencv=colinear.OpenCvCamera(1510.0, 1510.0, 630.0, 474.0), estimate=[n for n in names if n != "fy"], fix_aspect_ratio=True
    )
    cam = _calibration_block(tied).adjust().interior["board"]
    assert cam["fx"] == cam["fy"] and abs(cam["fx"] - ref["fix_aspect_ratio"]["camera_matrix"][0][0]) < 0.01 * cam["std"]["fx"]


def test_an_opencv_camera_is_refused_where_it_cannot_go() -> None:
    cv = colinear.OpenCvCamera(1500.0, 1500.0, 640.0, 480.0)
    with pytest.raises(colinear.InputError, match="c and opencv= are both given"):
        colinear.Camera("k", c=24.0, opencv=cv)
    with pytest.raises(colinear.InputError, match="not a parameter of the opencv camera"):
        colinear.Camera("k", opencv=cv, estimate=["c"])
    with pytest.raises(colinear.InputError, match="fix_aspect_ratio needs fx"):
        colinear.Camera("k", opencv=cv, fix_aspect_ratio=True)
    with pytest.raises(colinear.InputError, match="photo-coordinate functions take the photogrammetric camera"):
        colinear.project(np.zeros((4, 3)) + [0.0, 0.0, -10.0], camera=colinear.Camera("k", opencv=cv), centre=[0, 0, 0], rotation=[0, 0, 0])


def test_calibrate_from_python_reproduces_cv2_calibrate_camera() -> None:
    ref = json.loads((CALIBRATION / "opencv_calibrate_camera.json").read_text())
    target = {i: (float(x), float(y), float(z)) for i, x, y, z in (l.split(",") for l in (CALIBRATION / "target.csv").read_text().splitlines()[1:])}
    marks = [(m[0], m[1], float(m[2]), float(m[3])) for m in (l.split(",") for l in (CALIBRATION / "marks.csv").read_text().splitlines()[1:])]
    c = colinear.calibrate(target, marks, sigma=0.2)
    assert abs(c.rms_px - ref["rms_px"]) < 1e-6
    assert np.allclose(c.camera.camera_matrix, ref["camera_matrix"], rtol=0, atol=0.01)
    assert np.allclose(c.rvecs, ref["rvecs"], atol=1e-5) and np.allclose(c.tvecs, ref["tvecs"], atol=1e-6)
    assert c.view_ids[0] == "view00" and c.result.sigma0 is not None and 0.9 < c.result.sigma0 < 1.1
    assert abs(c.start.fx / 1500.0 - 1.0) < 0.05
    tied = colinear.calibrate(target, marks, sigma=0.2, fix_aspect_ratio=True)
    assert tied.camera.fx == tied.camera.fy
    assert abs(tied.rms_px - ref["fix_aspect_ratio"]["rms_px"]) < 1e-6
    assert c.opencv == c.camera and c.opencv_residual_px == 0.0
    # The photogrammetric camera from the same marks, over a 5 µm pixel.
    p = colinear.calibrate(target, marks, sigma=0.2, photogrammetric=colinear.ImageFormat(1280, 960, 0.005))
    assert isinstance(p.camera, colinear.Camera) and p.camera.c is not None
    assert abs(p.camera.c / 0.005 - ref["camera_matrix"][0][0]) < 3 * p.result.interior["calibrated"]["std"]["c"] / 0.005
    assert abs(p.rms_px - ref["rms_px"]) < 0.01 and 0.0 < p.opencv_residual_px < 1.0
    with pytest.raises(colinear.InputError, match="nowhere"):
        colinear.calibrate(target, [("view00", "nowhere", 1.0, 2.0)] + marks)
    with pytest.raises(colinear.InputError, match="planar target"):
        colinear.calibrate({**target, "c0": (0.0, 0.0, 0.05)}, marks)


def test_the_photogrammetric_aspect_is_opencv_s_fy_over_fx() -> None:
    """The calibration target's marks in mm (5 µm pixels, origin at the
    image centre, y up), adjusted with the photogrammetric camera and its
    ``aspect`` an unknown: the aspect scales the reduced x before the lens
    correction, so it is OpenCV's fy / fx - 1 (3.77e-4 here)."""
    ref = json.loads((CALIBRATION / "opencv_calibrate_camera.json").read_text())
    target = [line.split(",") for line in (CALIBRATION / "target.csv").read_text().splitlines()[1:]]
    marks = [line.split(",") for line in (CALIBRATION / "marks.csv").read_text().splitlines()[1:]]
    ps, w, h = 0.005, 1280, 960

    def mm(u: str, v: str) -> Tuple[float, float]:
        return ((float(u) + 0.5 - w / 2) * ps, (h / 2 - float(v) - 0.5) * ps)

    names = ["c", "x0", "y0", "k1", "k2", "k3", "p1", "p2", "aspect"]
    block = colinear.Block(
        cameras=[colinear.Camera("board", c=7.5, estimate=names)],
        photos=[colinear.Photo(v, "board") for v in sorted({m[0] for m in marks})],
        points=[colinear.Point(i, float(x), float(y), float(z)) for i, x, y, z in target],
        observations=[(m[0], m[1], *mm(m[2], m[3]), 0.2 * ps) for m in marks],
    )
    cam = block.adjust().interior["board"]
    assert cam["parameters"][-3:] == ["b1", "b2", "aspect"] and cam["std"]["b1"] is None
    k = ref["camera_matrix"]
    assert abs(cam["aspect"] - (k[1][1] / k[0][0] - 1)) < 0.1 * cam["std"]["aspect"], cam["aspect"]
    assert abs(cam["c"] - k[1][1] * ps) < 3 * cam["std"]["c"]


def test_the_single_photo_tasks_take_an_opencv_camera_in_pixels() -> None:
    """resect, intersect and monoplot with ``Camera(id, opencv=...)``: the
    photo points and sigma in pixels, fx, fy, cx, cy the interior unknowns."""
    cv = colinear.OpenCvCamera(2400.0, 2395.0, 1000.5, 760.2, k1=-0.12, k2=0.05, p1=4e-4, p2=-3e-4)
    cam = colinear.Camera("phone", opencv=cv)
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-12, 12, 30), rng.uniform(-8, 8, 30), rng.uniform(0, 10, 30)])

    def pixels(centre: np.ndarray, opk: np.ndarray) -> np.ndarray:
        r = colinear.rotation_matrix(opk)
        # Photo space (y up, z back) turned to OpenCV's frame (y down, z forward).
        p = (pts - centre) @ r
        uv: np.ndarray = cv.project(p * [1.0, -1.0, -1.0])
        return uv

    centre, opk = np.array([1.0, -1.0, 60.0]), np.array([0.04, -0.05, 0.1])
    uv = pixels(centre, opk) + rng.normal(0, 0.3, (30, 2))
    r = colinear.resect(pts, uv, camera=cam, sigma=0.3)
    assert np.all(np.abs(r.centre - centre) < 4 * r.std[:3]), (r.centre, r.std)
    assert 0.6 < r.sigma0 < 1.5 and np.abs(r.residuals).max() < 1.5
    assert r.interior.shape == (4,) and r.interior[0] == 2400.0
    # fx, fy, cx, cy unknowns, from a start 4 % and 10 px off.
    start = colinear.Camera("phone", opencv=colinear.OpenCvCamera(2300.0, 2300.0, 990.0, 770.0, k1=-0.12, k2=0.05, p1=4e-4, p2=-3e-4))
    e = colinear.resect(pts, uv, camera=start, sigma=0.3, estimate_interior=True)
    sd = np.sqrt(np.diag(e.interior_covariance))
    assert np.all(np.abs(e.interior - [2400.0, 2395.0, 1000.5, 760.2]) < 4 * sd), (e.interior, sd)
    # Intersection from three photos, and monoplotting on the height.
    photos = [(np.array([-6.0, 0.0, 60.0]), np.array([0.02, -0.08, 0.1])), (np.array([6.0, 1.0, 62.0]), np.array([-0.03, 0.07, 0.0])), (np.array([0.0, 2.0, 58.0]), np.array([0.04, 0.02, -0.1]))]
    xy = np.array([pixels(c, o)[0] for c, o in photos])
    i = colinear.intersect(xy, [c for c, _ in photos], [o for _, o in photos], camera=cam, sigma=0.3)
    assert np.abs(i.point - pts[0]).max() < 1e-6
    m = colinear.monoplot(pixels(centre, opk)[:5], centre=centre, rotation=opk, camera=cam, z=pts[:5, 2], sigma=0.3)
    assert np.abs(m.points - pts[:5]).max() < 1e-6
    with pytest.raises(colinear.InputError, match="takes the photogrammetric camera"):
        colinear.resect_many(pts[:10], uv[:10], np.zeros(10, dtype=int), camera=cam)
