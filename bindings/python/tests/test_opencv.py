"""#16: OpenCV's camera model from Python reproduces OpenCV's own
projectPoints (testdata/opencv/project_points.json), and converts to and
from the photogrammetric Camera: exactly where a relabelling exists, else
with the residual in pixels."""

import json
import pickle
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
    # fx != fy has no photogrammetric parameter yet: it shows, it is not hidden.
    aspect = colinear.OpenCvCamera(6000.0, 6060.0, 1999.5, 1499.5).convert(FORMAT)
    assert not aspect.exact and aspect.max_residual_px > 3.0
    assert pickle.loads(pickle.dumps(aspect)).camera == aspect.camera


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
