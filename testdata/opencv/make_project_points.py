"""Writes project_points.json: pixels of camera-frame points by OpenCV's own
cv2.projectPoints (rvec = tvec = 0), for colinear's OpenCV model to
reproduce. Run: python make_project_points.py (needs opencv-python-headless)."""

import json

import cv2
import numpy as np

K = [[1200.0, 0.0, 640.5], [0.0, 1180.0, 480.25], [0.0, 0.0, 1.0]]
# distCoeffs (k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4)
DIST = [-0.21, 0.09, 0.0012, -0.0008, -0.013, 0.02, -0.004, 0.001, 0.0005, -0.0002, 0.0003, 0.0001]
rng = np.random.default_rng(20261218)
points = np.column_stack([rng.uniform(-0.6, 0.6, 40), rng.uniform(-0.45, 0.45, 40), rng.uniform(0.8, 3.0, 40)])
cases = []
for dist in (DIST[:4], DIST[:5], DIST[:8], DIST):
    uv, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), np.array(K), np.array(dist))
    cases.append({"dist_coeffs": dist, "pixels": uv.reshape(-1, 2).tolist()})
json.dump(
    {"source": f"cv2.projectPoints, OpenCV {cv2.__version__}", "camera_matrix": K, "points_in_camera": points.tolist(), "cases": cases},
    open("project_points.json", "w"),
    indent=1,
)
