#!/usr/bin/env python3
"""colinear calibrate against cv2.calibrateCamera on the same planar-target
data, in the same run: RMS reprojection error (equal to 1e-6 px), the camera
parameters (their difference over colinear's standard deviation) and the
time, best of REPEAT runs (default 3). Run by hand with OpenCV and numpy:

    python3 -m venv /tmp/cvenv && /tmp/cvenv/bin/pip install opencv-python-headless numpy
    /tmp/cvenv/bin/python bench/calibrate.py            # 12, 25 and 50 views
    /tmp/cvenv/bin/python bench/calibrate.py --write DIR # the data only (testdata/calibration)

The data: a 9 x 6 chessboard of 30 mm squares on Z = 0, seen by a
1280 x 960 camera (fx = fy = 1500 px, k1 = -0.21, k2 = 0.08, p1, p2) from
0.45-0.65 m at 15-40 degrees of tilt, projected by cv2.projectPoints, with
0.2 px of Gaussian noise (seeded). Both programs estimate OpenCV's default
unknowns: fx, fy, cx, cy, k1, k2, p1, p2, k3, from their own closed-form
start.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
K = np.array([[1500.0, 0.0, 639.5], [0.0, 1500.0, 479.5], [0.0, 0.0, 1.0]])
DIST = np.array([-0.21, 0.08, 6e-4, -4e-4, 0.0])
SIZE = (1280, 960)
NAMES = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]


def board(nx: int = 9, ny: int = 6, square: float = 0.03) -> np.ndarray:
    return np.array([[i * square, j * square, 0.0] for j in range(ny) for i in range(nx)])


def views(n: int, seed: int) -> list:
    """rvec, tvec of n views that see the whole board inside the image."""
    import cv2

    rng = np.random.default_rng(seed)
    pts = board()
    centre = pts.mean(axis=0)
    out = []
    while len(out) < n:
        tilt = np.radians(rng.uniform(15, 40))
        az = rng.uniform(0, 2 * np.pi)
        back = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
        c = centre + rng.uniform(-0.02, 0.02, 3) * [1, 1, 0] + back * rng.uniform(0.45, 0.65)
        # OpenCV's camera looks at the board: z forward = -back.
        z = -back
        x = np.array([1.0, 0, 0]) - z * z[0]
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        roll = np.radians(rng.uniform(-20, 20))
        x, y = x * np.cos(roll) + y * np.sin(roll), -x * np.sin(roll) + y * np.cos(roll)
        r = np.vstack([x, y, z])
        t = -r @ c
        rvec, _ = cv2.Rodrigues(r)
        uv, _ = cv2.projectPoints(pts, rvec, t, K, DIST)
        uv = uv.reshape(-1, 2)
        if (uv.min(axis=0) >= 0).all() and (uv[:, 0] <= SIZE[0] - 1).all() and (uv[:, 1] <= SIZE[1] - 1).all():
            out.append((rvec.ravel(), t, uv))
    return out


def write(directory: Path, n: int, seed: int = 1) -> None:
    """target.csv (id,X,Y,Z) and marks.csv (photo,point,x,y) of n views."""
    rng = np.random.default_rng(seed + 1000)
    directory.mkdir(parents=True, exist_ok=True)
    pts = board()
    with open(directory / "target.csv", "w") as f:
        f.write("id,X,Y,Z\n")
        for i, p in enumerate(pts):
            f.write(f"c{i},{float(p[0])!r},{float(p[1])!r},{float(p[2])!r}\n")
    with open(directory / "marks.csv", "w") as f:
        f.write("photo,point,x,y\n")
        for k, (_, _, uv) in enumerate(views(n, seed)):
            noisy = uv + rng.normal(0, 0.2, uv.shape)
            for i, q in enumerate(noisy):
                f.write(f"view{k:02d},c{i},{float(q[0])!r},{float(q[1])!r}\n")


def read_marks(directory: Path):
    pts = {}
    for line in open(directory / "target.csv").read().splitlines()[1:]:
        i, x, y, z = line.split(",")
        pts[i] = (float(x), float(y), float(z))
    per = {}
    for line in open(directory / "marks.csv").read().splitlines()[1:]:
        ph, pt, u, v = line.split(",")
        per.setdefault(ph, ([], []))
        per[ph][0].append(pts[pt])
        per[ph][1].append((float(u), float(v)))
    obj = [np.array(a, dtype=np.float32) for a, _ in per.values()]
    img = [np.array(b, dtype=np.float32) for _, b in per.values()]
    obj64 = [np.array(a) for a, _ in per.values()]
    img64 = [np.array(b) for _, b in per.values()]
    return obj, img, obj64, img64


def best(f, repeat: int):
    t, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        t = min(t, time.perf_counter() - t0)
    return t, out


def main() -> int:
    import cv2

    if len(sys.argv) == 3 and sys.argv[1] == "--write":
        d = Path(sys.argv[2])
        write(d, 12)
        # OpenCV's own calibration of the data, the reference the tests hold.
        obj, img, _, _ = read_marks(d)
        crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-15)
        rms, k, dist, rvecs, tvecs = cv2.calibrateCamera(obj, img, SIZE, None, None, criteria=crit)
        ref = {
            "opencv": cv2.__version__,
            "call": "cv2.calibrateCamera(objectPoints, imagePoints, (1280, 960), None, None, "
                    "criteria=(COUNT + EPS, 200, 1e-15)), float32 inputs",
            "rms_px": rms,
            "camera_matrix": k.tolist(),
            "dist_coeffs": dist.ravel().tolist(),
            "rvecs": [r.ravel().tolist() for r in rvecs],
            "tvecs": [t.ravel().tolist() for t in tvecs],
        }
        # CALIB_FIX_ASPECT_RATIO keeps fx/fy of the given matrix: fx = fy
        # from Zhang's start, as colinear's start.
        k0 = cv2.initCameraMatrix2D(obj, img, SIZE, aspectRatio=1.0)
        rms, k, dist, rvecs, tvecs = cv2.calibrateCamera(
            obj, img, SIZE, k0, None, flags=cv2.CALIB_FIX_ASPECT_RATIO, criteria=crit
        )
        ref["fix_aspect_ratio"] = {
            "call": "the same with cv2.initCameraMatrix2D(..., aspectRatio=1.0) as the camera matrix and "
                    "flags=cv2.CALIB_FIX_ASPECT_RATIO",
            "rms_px": rms,
            "camera_matrix": k.tolist(),
            "dist_coeffs": dist.ravel().tolist(),
        }
        (d / "opencv_calibrate_camera.json").write_text(json.dumps(ref, indent=1) + "\n")
        return 0
    repeat = int(os.environ.get("REPEAT", "3"))
    subprocess.run(["cargo", "build", "-q", "--release", "-p", "colinear-cli"], cwd=ROOT, check=True)
    exe = ROOT / "target" / "release" / "colinear"
    print(f"{'views':>5} {'RMS OpenCV':>14} {'RMS colinear':>14} {'|dRMS| px':>10} {'max |d|/sd':>10} "
          f"{'OpenCV s':>9} {'colinear s':>10} {'ratio':>6}")
    for n in (12, 25, 50):
        with tempfile.TemporaryDirectory() as d:
            d = Path(d)
            write(d, n)
            obj, img, _, _ = read_marks(d)
            # OpenCV's own criteria are loose (30 iterations, eps): tight
            # ones make its optimum the least-squares one both seek.
            crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-15)
            t_cv, (rms_cv, k_cv, d_cv, _, _) = best(
                lambda: cv2.calibrateCamera(obj, img, SIZE, None, None, criteria=crit), repeat
            )
            cmd = [str(exe), "calibrate", "--target", str(d / "target.csv"), "--marks", str(d / "marks.csv"),
                   "--width", str(SIZE[0]), "--height", str(SIZE[1]), "--sigma", "0.2", "--json", "--no-report"]
            t_co, out = best(lambda: subprocess.run(cmd, capture_output=True, text=True, check=True).stdout, repeat)
            co = json.loads(out)
            res = json.loads((d / "calibration.results.json").read_text())
            cam = res["cameras"]["calibrated"]
            k_co = np.array(co["camera_matrix"])
            d_co = np.array(co["dist_coeffs"])
            cv_values = {"fx": k_cv[0, 0], "fy": k_cv[1, 1], "cx": k_cv[0, 2], "cy": k_cv[1, 2],
                         "k1": d_cv.ravel()[0], "k2": d_cv.ravel()[1], "p1": d_cv.ravel()[2],
                         "p2": d_cv.ravel()[3], "k3": d_cv.ravel()[4]}
            z = max(abs(cam[n_] - cv_values[n_]) / cam["std"][n_] for n_ in NAMES)
            print(f"{n:>5} {rms_cv:>14.9f} {co['rms_px']:>14.9f} {abs(rms_cv - co['rms_px']):>10.2e} {z:>10.2e} "
                  f"{t_cv:>9.4f} {t_co:>10.4f} {t_co / t_cv:>6.2f}")
            del k_co, d_co
    print("ratio = colinear calibrate (process, reading, statistics, results, report off) / cv2.calibrateCamera")
    return 0


if __name__ == "__main__":
    sys.exit(main())
