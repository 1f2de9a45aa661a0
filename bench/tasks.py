"""Throughput of colinear's resection and intersection against OpenCV on the
same points in the same run (run by hand; not a test).

    python -m pip install opencv-python-headless numpy && pip install .
    python bench/tasks.py

Resection: 10-50 control points per photo with 5 um noise; colinear.resect
(approximations computed, rigorous adjustment with full statistics) against
cv2.solvePnP (SOLVEPNP_ITERATIVE and SOLVEPNP_SQPNP). Intersection: points
in 2-6 photos; colinear.intersect (closed form / n-ray start, least squares,
covariance) against cv2.triangulatePoints (linear, two views, batched).
Prints per-call times, accuracy and the time ratios.
"""

from __future__ import annotations

import time

import numpy as np

import colinear

try:
    import cv2
except ImportError:  # pragma: no cover
    raise SystemExit("needs opencv-python-headless: python -m pip install opencv-python-headless")

C = 152.0
FLIP = np.diag([1.0, -1.0, -1.0])


def timed(fn, repeat):
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(repeat):
            out = fn()
        best = min(best, (time.perf_counter() - t) / repeat)
    return best, out


def resection(rng, n):
    opk = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-3, 3)])
    centre = np.array([rng.uniform(-100, 100), rng.uniform(-100, 100), 1500.0])
    pts = np.column_stack([rng.uniform(-700, 700, n), rng.uniform(-700, 700, n), rng.uniform(-50, 50, n)])
    xy = colinear.project(pts, c=C, centre=centre, rotation=opk) + rng.normal(0, 0.005, (n, 2))
    return pts, xy, opk, centre


def bench_resection(rng):
    k = np.array([[C, 0, 0], [0, C, 0], [0, 0, 1.0]])
    print("resection (per photo)            n   colinear   cv2 ITERATIVE   cv2 SQPNP   ratio vs SQPNP  centre error (m): colinear / SQPNP")
    for n in (10, 20, 50):
        pts, xy, opk, centre = resection(rng, n)
        img = np.column_stack([xy[:, 0], -xy[:, 1]]).astype(np.float64)
        t_col, r = timed(lambda: colinear.resect(pts, xy, c=C), 200)
        t_it, (_, rv, tv) = timed(lambda: cv2.solvePnP(pts, img, k, None, flags=cv2.SOLVEPNP_ITERATIVE), 200)
        t_sq, (_, rv2, tv2) = timed(lambda: cv2.solvePnP(pts, img, k, None, flags=cv2.SOLVEPNP_SQPNP), 200)
        rc, _ = cv2.Rodrigues(rv2)
        c_sq = -rc.T @ tv2.ravel()
        e_col = np.linalg.norm(r.centre - centre)
        e_sq = np.linalg.norm(c_sq - centre)
        print(f"                                 {n:3d}  {t_col * 1e6:8.1f} us  {t_it * 1e6:8.1f} us  {t_sq * 1e6:8.1f} us   {t_col / t_sq:6.2f}x        {e_col:.3f} / {e_sq:.3f}")


def bench_intersection(rng):
    centres = np.array([[0.0, 0.0, 1500.0], [900.0, 20.0, 1510.0]])
    rots = np.array([[0.01, 0.02, 0.1], [-0.02, 0.01, 0.05]])
    n = 2000
    x = np.column_stack([rng.uniform(200, 700, n), rng.uniform(-300, 300, n), rng.uniform(-30, 30, n)])
    xy = [colinear.project(x, c=C, centre=cc, rotation=rr) + rng.normal(0, 0.005, (n, 2)) for cc, rr in zip(centres, rots)]
    k = np.array([[C, 0, 0], [0, C, 0], [0, 0, 1.0]])
    proj = []
    for cc, rr in zip(centres, rots):
        r = colinear.rotation_matrix(rr)
        rcv = FLIP @ r.T
        proj.append(k @ np.column_stack([rcv, -rcv @ cc]))
    img = [np.vstack([q[:, 0], -q[:, 1]]) for q in xy]
    t_cv, hom = timed(lambda: cv2.triangulatePoints(proj[0], proj[1], img[0], img[1]), 5)
    x_cv = (hom[:3] / hom[3]).T
    sub = 300
    t_col, res = timed(lambda: [colinear.intersect(np.array([xy[0][i], xy[1][i]]), centres, rots, c=C) for i in range(sub)], 1)
    x_col = np.array([r.point for r in res])
    e_col = np.sqrt(np.mean(np.sum((x_col - x[:sub]) ** 2, axis=1)))
    e_cv = np.sqrt(np.mean(np.sum((x_cv[:sub] - x[:sub]) ** 2, axis=1)))
    print(f"intersection (per point, 2 rays)  colinear {t_col / sub * 1e6:8.2f} us (least squares + covariance)   "
          f"cv2.triangulatePoints {t_cv / n * 1e6:6.2f} us (linear, batched)   ratio {t_col / sub / (t_cv / n):6.1f}x   "
          f"RMS error colinear {e_col:.4f} m / cv2 {e_cv:.4f} m")


if __name__ == "__main__":
    rng = np.random.default_rng(7)
    print(f"colinear {colinear.__version__}, OpenCV {cv2.__version__}")
    bench_resection(rng)
    bench_intersection(rng)
