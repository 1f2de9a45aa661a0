"""Mirror of crates/colinear-photogrammetry/tests/tasks.rs."""

import numpy as np
import pytest

import colinear

CAM = dict(c=152.0, x0=0.02, y0=-0.01)


def scene(rng, n, relief, opk=(0.03, -0.02, 1.9), centre=(120.0, -80.0, 1650.0)):
    pts = np.column_stack([rng.uniform(-600, 600, n), rng.uniform(-600, 600, n), rng.uniform(-relief, relief, n)])
    xy = colinear.project(pts, centre=centre, rotation=opk, **CAM)
    return pts, xy, np.array(opk), np.array(centre)


def test_resection_from_three_points_is_exact(rng):
    pts, xy, opk, centre = scene(rng, 3, 50.0)
    r = colinear.resect(pts, xy, **CAM)
    assert r.verdict == "solvable_not_controllable"
    assert (r.equations, r.unknowns, r.redundancy) == (6, 6, 0)
    assert r.sigma0 is None
    np.testing.assert_allclose(r.centre, centre, atol=1e-6)
    np.testing.assert_allclose(r.rotation, opk, atol=1e-10)


def test_resection_with_interior_orientation_and_units(rng):
    pts, xy, opk, centre = scene(rng, 10, 300.0)
    r = colinear.resect(pts, xy, c=150.0, estimate_interior=True, angle_unit="deg")
    np.testing.assert_allclose(r.interior, [152.0, 0.02, -0.01], atol=1e-6)
    np.testing.assert_allclose(r.rotation, np.degrees(opk), atol=1e-7)
    assert r.covariance.shape == (6, 6) and r.std.shape == (6,)
    flat = pts.copy()
    flat[:, 2] = 0.0
    with pytest.raises(colinear.NotSolvableError):
        colinear.resect(flat, colinear.project(flat, centre=centre, rotation=opk, **CAM), c=150.0, estimate_interior=True)
    with pytest.raises(colinear.NotSolvableError):
        colinear.resect(pts[:2], xy[:2], **CAM)


def test_single_resection_takes_the_fixed_size_path_with_the_general_answer(rng):
    # omega-phi-kappa without interior orientation runs the fixed-size
    # resection; a quaternion resection the general adjustment. The same
    # photo: same centre, rotation, residuals, sigma0, and the same centre
    # covariance (invariant to the rotation's parameterisation).
    pts, xy, opk, centre = scene(rng, 12, 80.0)
    xy = xy + rng.normal(0, 0.005, xy.shape)
    fast = colinear.resect(pts, xy, angle_unit="gon", **CAM)
    general = colinear.resect(pts, xy, rotation_kind="quaternion", **CAM)
    assert (fast.equations, fast.unknowns, fast.redundancy, fast.verdict) == (24, 6, 18, "controllable")
    assert general.redundancy == fast.redundancy
    np.testing.assert_allclose(fast.centre, general.centre, atol=1e-7)
    r_fast = colinear.rotation_matrix(fast.rotation, "opk", "gon")
    r_general = colinear.rotation_matrix(general.rotation, "quaternion")
    np.testing.assert_allclose(r_fast, r_general, atol=1e-10)
    np.testing.assert_allclose(fast.residuals, general.residuals, atol=1e-9)
    np.testing.assert_allclose(fast.sigma0, general.sigma0, rtol=1e-7)
    np.testing.assert_allclose(fast.covariance[:3, :3], general.covariance[:3, :3], rtol=1e-5)
    np.testing.assert_allclose(fast.interior, [CAM["c"], CAM["x0"], CAM["y0"]])
    assert fast.approximation in ("verticalsimilarity", "p3p")


def test_intersection_two_and_n_rays(rng):
    x = np.array([50.0, 30.0, 10.0])
    centres = np.array([[0.0, 0.0, 1500.0], [900.0, 20.0, 1510.0], [450.0, 700.0, 1490.0]])
    rots = np.array([[0.01, 0.02, 0.1], [-0.02, 0.01, 0.05], [0.0, -0.02, 1.6]])
    xy = np.array([colinear.project(x, centre=c, rotation=r, **CAM) for c, r in zip(centres, rots)])
    i2 = colinear.intersect(xy[:2], centres[:2], rots[:2], **CAM)
    assert i2.redundancy == 1
    np.testing.assert_allclose(i2.point, x, atol=1e-7)
    i3 = colinear.intersect(xy, centres, rots, angle_unit="rad", **CAM)
    assert i3.redundancy == 3 and not i3.glancing and i3.angle > 0.3
    assert i3.covariance.shape == (3, 3)
    with pytest.raises(colinear.NotSolvableError):
        colinear.intersect(xy[:1], centres[:1], rots[:1], **CAM)
    bad = xy.copy()
    bad[1, 1] = np.nan
    with pytest.raises(colinear.InputError, match="ray 1: photo coordinate is not finite"):
        colinear.intersect(bad, centres, rots, **CAM)


def test_monoplot_height_and_terrain():
    centre, opk = np.array([500.0, 400.0, 1500.0]), np.array([0.02, -0.03, 0.7])
    cell, nrows, ncols = 10.0, 100, 120
    xs = (np.arange(ncols) + 0.5) * cell
    ys = (nrows - np.arange(nrows) - 0.5) * cell
    dtm = 100.0 + 0.05 * xs[None, :] - 0.02 * ys[:, None]
    x = np.array([620.0, 330.0, 100.0 + 0.05 * 620.0 - 0.02 * 330.0])
    xy = colinear.project(x, centre=centre, rotation=opk, **CAM)
    pts, cov = colinear.monoplot([xy], centre=centre, rotation=opk, dtm=dtm, dtm_origin=(0.0, 0.0), dtm_cell=cell, **CAM)
    np.testing.assert_allclose(pts[0], x, atol=1e-3)
    pts, cov = colinear.monoplot([xy, xy], centre=centre, rotation=opk, z=x[2], **CAM)
    np.testing.assert_allclose(pts[1], x, atol=1e-8)
    assert cov.shape == (2, 3, 3)
    far = colinear.project([-500.0, 400.0, 100.0], centre=centre, rotation=opk, **CAM)
    with pytest.raises(colinear.GeometryError):
        colinear.monoplot([far], centre=centre, rotation=opk, dtm=dtm, dtm_origin=(0.0, 0.0), dtm_cell=cell, **CAM)


def test_intersect_many_equals_one_by_one(rng):
    centres = np.array([[0.0, 0.0, 1500.0], [900.0, 20.0, 1510.0], [450.0, 700.0, 1490.0]])
    rots = np.array([[0.01, 0.02, 0.1], [-0.02, 0.01, 0.05], [0.0, -0.02, 1.6]])
    pts = np.column_stack([rng.uniform(200, 600, 50), rng.uniform(0, 500, 50), rng.uniform(-20, 20, 50)])
    xy, ph, pt = [], [], []
    for j, (c, r) in enumerate(zip(centres, rots)):
        q = colinear.project(pts, centre=c, rotation=r, **CAM) + rng.normal(0, 0.005, (50, 2))
        xy.append(q)
        ph += [j] * 50
        pt += list(range(50))
    xy = np.vstack(xy)
    out = colinear.intersect_many(xy, ph, pt, centres, rots, **CAM)
    assert out["points"].shape == (50, 3) and out["covariances"].shape == (50, 3, 3)
    one = colinear.intersect(xy[[7, 57, 107]], centres, rots, **CAM)
    np.testing.assert_allclose(out["points"][7], one.point, atol=1e-9)
    assert (out["redundancy"] == 3).all()
    with pytest.raises(colinear.NotSolvableError) as e:
        colinear.intersect_many(xy[:51], ph[:51], pt[:51], centres, rots, **CAM)
    assert e.value.index == 1
    # A non-finite observation is named by its row and point, not taken for a glancing ray.
    bad = xy.copy()
    bad[7, 0] = np.inf
    with pytest.raises(colinear.InputError, match=f"row 7 \\(point {pt[7]}\\)") as e:
        colinear.intersect_many(bad, ph, pt, centres, rots, **CAM)
    assert e.value.index == pt[7] and e.value.row == 7


def test_resect_many_equals_resect_one_by_one(rng):
    pts_all, xy_all, ph = [], [], []
    truths = []
    for j in range(6):
        opk = (rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-3, 3))
        centre = (rng.uniform(-100, 100), rng.uniform(-100, 100), 1500.0)
        pts, xy, _, _ = scene(rng, 10 + 4 * j, 50.0, opk=opk, centre=centre)
        xy = xy + rng.normal(0, 0.005, xy.shape)
        pts_all.append(pts)
        xy_all.append(xy)
        ph += [j] * len(pts)
        truths.append((pts, xy))
    out = colinear.resect_many(np.vstack(pts_all), np.vstack(xy_all), ph, angle_unit="gon", **CAM)
    assert out["centres"].shape == (6, 3) and out["covariances"].shape == (6, 6, 6)
    for j, (pts, xy) in enumerate(truths):
        one = colinear.resect(pts, xy, angle_unit="gon", **CAM)
        np.testing.assert_allclose(out["centres"][j], one.centre, atol=1e-6)
        np.testing.assert_allclose(out["rotations"][j], one.rotation, atol=1e-8)
        np.testing.assert_allclose(out["covariances"][j], one.covariance, rtol=1e-5, atol=1e-14)
        assert out["redundancy"][j] == one.redundancy
        np.testing.assert_allclose(out["sigma0"][j], one.sigma0, rtol=1e-6)
        rows = np.flatnonzero(np.array(ph) == j)
        np.testing.assert_allclose(out["residuals"][rows], one.residuals, atol=1e-8)
    # Redundancy numbers sum to the redundancy per photo; w = v / (σ √r).
    for j in range(6):
        rows = np.flatnonzero(np.array(ph) == j)
        assert abs(out["redundancy_numbers"][rows].sum() - out["redundancy"][j]) < 1e-8
        np.testing.assert_allclose(out["w"][rows], out["residuals"][rows] / (0.005 * np.sqrt(out["redundancy_numbers"][rows])), rtol=1e-12)
    # Rows in any order: the same photos, the per-row results in that order.
    perm = rng.permutation(len(ph))
    shuffled = colinear.resect_many(np.vstack(pts_all)[perm], np.vstack(xy_all)[perm], np.array(ph)[perm], angle_unit="gon", **CAM)
    np.testing.assert_allclose(shuffled["centres"], out["centres"], atol=1e-6)
    for name in ("residuals", "redundancy_numbers", "w"):
        np.testing.assert_allclose(shuffled[name], out[name][perm], atol=1e-9)
    with pytest.raises(colinear.NotSolvableError) as e:
        colinear.resect_many(np.vstack(pts_all)[:12], np.vstack(xy_all)[:12], [0] * 10 + [1] * 2, **CAM)
    assert e.value.index == 1
    # A non-finite value is named by the caller's row and its photo.
    bad = np.vstack(xy_all)
    bad[15, 1] = np.nan
    with pytest.raises(colinear.InputError, match="row 15 \\(photo 1\\)") as e:
        colinear.resect_many(np.vstack(pts_all), bad, ph, **CAM)
    assert e.value.index == 1 and e.value.row == 15


def test_non_finite_input_is_an_input_error_naming_the_row_never_a_hang():
    """#13: resect hung on NaN photo coordinates (every rotation kind but the
    fixed-size omega-phi-kappa path), and project called NaN "behind the
    camera". Run in a subprocess so that a hang fails instead of stalling."""
    import subprocess
    import sys

    code = """
import numpy as np, colinear
g = np.array([[0, 0, 0], [1000, 0, 0], [0, 1000, 0], [1000, 1000, 0], [500, 500, 50], [200, 800, 20.0]])
xy = colinear.project(g, c=152.9, centre=[500, 500, 1500], rotation=[0.01, 0.02, 0.3])
cases = [dict(), dict(estimate_interior=True), dict(rotation_kind="pok"), dict(rotation_kind="quaternion")]
for bad in (np.nan, np.inf):
    for kw in cases:
        for name in ("xy", "points"):
            p, q = g.copy(), xy.copy()
            if name == "xy":
                q[3, 1] = bad
            else:
                p[3, 2] = bad
            try:
                colinear.resect(p, q, c=152.9, **kw)
            except colinear.InputError as e:
                assert "point 3" in str(e), str(e)
            else:
                raise SystemExit(f"{kw} {name}: no error")
    try:
        colinear.resect(g, np.full((6, 2), bad), c=152.9, rotation_kind="pok")
    except colinear.InputError:
        pass
    try:
        colinear.project([bad, 1.0, 2.0], c=152.9, centre=[0, 0, 1500], rotation=[0, 0, 0])
    except colinear.InputError as e:
        assert "not finite" in str(e), str(e)
    else:
        raise SystemExit("project: no error")
print("ok")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stdout + out.stderr
