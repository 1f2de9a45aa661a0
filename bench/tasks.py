"""Throughput of colinear's resection and intersection against OpenCV on the
same points in the same run (run by hand; not a test).

    python -m pip install opencv-python-headless numpy && pip install .
    python bench/tasks.py

Resection: 10-50 control points per photo with 5 um noise; colinear.resect_many
(batch over 2000 photos: approximations computed, fixed-size least squares with
full statistics) and colinear.resect (one call, the general engine) against
cv2.solvePnP (SOLVEPNP_ITERATIVE and SOLVEPNP_SQPNP) called per photo.
Intersection: 100k points in 2 photos; colinear.intersect_many (closed form,
least squares, covariance) against cv2.triangulatePoints (linear, batched).
Prints per-photo / per-point times, accuracy and the time ratios. Build the
extension optimised first: maturin develop --release (in the .venv).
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


def timed(fn, repeat, runs=3):
    """Best time per call over `runs` runs of `repeat` calls (the best is
    the least disturbed by the rest of the machine)."""
    best = float("inf")
    for _ in range(runs):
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
    """Batch resection (colinear.resect_many, 2 threads) against cv2.solvePnP
    called per photo, same photos; per-photo times."""
    k = np.array([[C, 0, 0], [0, C, 0], [0, 0, 1.0]])
    m = 2000
    print("resection (per photo, %d photos)   n   colinear batch   colinear.resect   cv2 ITERATIVE   cv2 SQPNP   batch/SQPNP  batch/ITERATIVE  centre RMS (m): batch / resect / SQPNP" % m)
    for n in (10, 20, 50):
        photos = [resection(rng, n) for _ in range(m)]
        pts = np.vstack([p[0] for p in photos])
        xy = np.vstack([p[1] for p in photos])
        ph = np.repeat(np.arange(m), n)
        t_batch, out = timed(lambda: colinear.resect_many(pts, xy, ph, c=C), 1, runs=7)
        t_batch /= m
        sub = 200
        t_one, ones = timed(lambda: [colinear.resect(p[0], p[1], c=C) for p in photos[:sub]], 1)
        t_one /= sub
        imgs = [np.column_stack([p[1][:, 0], -p[1][:, 1]]).astype(np.float64) for p in photos[:sub]]
        t_it, _ = timed(lambda: [cv2.solvePnP(p[0], q, k, None, flags=cv2.SOLVEPNP_ITERATIVE) for p, q in zip(photos, imgs)], 1)
        t_sq, sq = timed(lambda: [cv2.solvePnP(p[0], q, k, None, flags=cv2.SOLVEPNP_SQPNP) for p, q in zip(photos, imgs)], 1)
        t_it /= sub
        t_sq /= sub
        truth = np.array([p[3] for p in photos])
        c_sq = np.array([-cv2.Rodrigues(rv)[0].T @ tv.ravel() for _, rv, tv in sq])
        rms = lambda e: np.sqrt(np.mean(np.sum(e ** 2, axis=1)))
        e_b = rms(out["centres"][:sub] - truth[:sub])
        e_one = rms(np.array([r.centre for r in ones]) - truth[:sub])
        e_sq = rms(c_sq - truth[:sub])
        print(f"                                 {n:3d}  {t_batch * 1e6:9.2f} us  {t_one * 1e6:12.1f} us  {t_it * 1e6:11.1f} us  {t_sq * 1e6:9.1f} us"
              f"   {t_batch / t_sq:8.2f}x  {t_batch / t_it:10.2f}x       {e_b:.3f} / {e_one:.3f} / {e_sq:.3f}")


def bench_intersection(rng):
    """Batch intersection (colinear.intersect_many: closed form + least
    squares + covariance, 2 threads) against cv2.triangulatePoints (linear,
    batched), same rays; per-point times."""
    centres = np.array([[0.0, 0.0, 1500.0], [900.0, 20.0, 1510.0]])
    rots = np.array([[0.01, 0.02, 0.1], [-0.02, 0.01, 0.05]])
    n = 100000
    x = np.column_stack([rng.uniform(200, 700, n), rng.uniform(-300, 300, n), rng.uniform(-30, 30, n)])
    xy = [colinear.project(x, c=C, centre=cc, rotation=rr) + rng.normal(0, 0.005, (n, 2)) for cc, rr in zip(centres, rots)]
    k = np.array([[C, 0, 0], [0, C, 0], [0, 0, 1.0]])
    proj = []
    for cc, rr in zip(centres, rots):
        r = colinear.rotation_matrix(rr)
        rcv = FLIP @ r.T
        proj.append(k @ np.column_stack([rcv, -rcv @ cc]))
    img = [np.vstack([q[:, 0], -q[:, 1]]) for q in xy]
    t_cv, hom = timed(lambda: cv2.triangulatePoints(proj[0], proj[1], img[0], img[1]), 1, runs=7)
    x_cv = (hom[:3] / hom[3]).T
    obs = np.vstack(xy)
    ph = np.repeat([0, 1], n)
    pt = np.tile(np.arange(n), 2)
    t_col, out = timed(lambda: colinear.intersect_many(obs, ph, pt, centres, rots, c=C), 1, runs=7)
    e_col = np.sqrt(np.mean(np.sum((out["points"] - x) ** 2, axis=1)))
    e_cv = np.sqrt(np.mean(np.sum((x_cv - x) ** 2, axis=1)))
    print(f"intersection (per point, 2 rays, {n} points)  colinear.intersect_many {t_col / n * 1e6:6.3f} us (least squares + covariance)   "
          f"cv2.triangulatePoints {t_cv / n * 1e6:6.3f} us (linear)   ratio {t_col / t_cv:5.2f}x   "
          f"RMS error colinear {e_col:.4f} m / cv2 {e_cv:.4f} m")


def bench_scaling(rng):
    """One resection and one intersection of ever more points (#19: both
    were quadratic): seconds per call, the growth per tenfold size (1 =
    linear: x10 per tenfold n), and cv2.solvePnP on the same points."""
    k = np.array([[C, 0, 0], [0, C, 0], [0, 0, 1.0]])
    print("scaling: one call   n   colinear.resect   (growth)   cv2 SQPNP   resect/SQPNP   colinear.intersect (n rays from n photos)   (growth)")
    last = None
    for n in (1_000, 10_000, 100_000):
        pts, xy, opk, centre = resection(rng, n)
        t_res, _ = timed(lambda: colinear.resect(pts, xy, c=C), 1, runs=2)
        img = np.column_stack([xy[:, 0], -xy[:, 1]])
        t_cv, _ = timed(lambda: cv2.solvePnP(pts, img, k, None, flags=cv2.SOLVEPNP_SQPNP), 1, runs=2)
        x = np.array([0.0, 0.0, 20.0])
        centres = np.column_stack([rng.uniform(-600, 600, n), rng.uniform(-600, 600, n), np.full(n, 1500.0)])
        rots = np.zeros((n, 3))
        rays = np.array([colinear.project(x, c=C, centre=c, rotation=r) for c, r in zip(centres[:2000], rots[:2000])])
        rays = np.resize(rays, (n, 2)) if n > 2000 else rays[:n]
        cen = np.resize(centres[:2000], (n, 3)) if n > 2000 else centres[:n]
        t_int, _ = timed(lambda: colinear.intersect(rays, cen, rots, c=C), 1, runs=2)
        grow = "" if last is None else f"x{t_res / last[0]:.1f}"
        grow_i = "" if last is None else f"x{t_int / last[1]:.1f}"
        print(f"                {n:>7}   {t_res:>12.4f} s   {grow:>7}   {t_cv:>8.4f} s   {t_res / t_cv:>10.2f}   {t_int:>14.4f} s   {grow_i:>7}")
        last = (t_res, t_int)


if __name__ == "__main__":
    rng = np.random.default_rng(7)
    print(f"colinear {colinear.__version__}, OpenCV {cv2.__version__}")
    bench_resection(rng)
    bench_intersection(rng)
    bench_scaling(rng)
