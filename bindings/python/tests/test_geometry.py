"""Mirror of the Rust collinearity, distortion and pixel tests."""

import threading

import numpy as np
import pytest

import colinear
from colinear import InputError, InternalError, PointBehindCameraError, RayError
from colinear import _native


def photo(rng, distortion=False):
    opk = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-3, 3)])
    cam = dict(
        c=rng.uniform(20, 200),
        x0=rng.uniform(-1, 1),
        y0=rng.uniform(-1, 1),
        centre=np.array([rng.uniform(-1e3, 1e3), rng.uniform(-1e3, 1e3), rng.uniform(500, 3000)]),
        rotation=opk,
        # k1, k2, k3, p1, p2, b1, b2, aspect.
        distortion=(3e-5, -2e-8, 1e-12, 1e-5, -2e-5, 2e-4, -1e-4, 3e-4) if distortion else None,
    )
    r = colinear.rotation_matrix(opk)
    xy = rng.uniform(-20, 20, (50, 2))
    m = rng.uniform(3, 30, 50)
    rays = np.column_stack([xy, np.full(50, -cam["c"])]) @ r.T
    points = cam["centre"] + rays * m[:, None]
    return cam, points


def test_vertical_photo_projects_by_the_scale():
    xy = colinear.project([[300, -200, 0]], c=150, centre=[0, 0, 1500], rotation=[0, 0, 0])
    np.testing.assert_allclose(xy, [[30, -20]], atol=1e-12)
    xy = colinear.project([0, 300, 0], c=150, centre=[0, 0, 1500], rotation=[0, 0, 100], angle_unit="gon")
    np.testing.assert_allclose(xy, [30, 0], atol=1e-12)


@pytest.mark.parametrize("distortion", [False, True])
def test_object_from_photo_at_true_z_returns_the_point(rng, distortion):
    for _ in range(20):
        cam, pts = photo(rng, distortion)
        xy = colinear.project(pts, **cam)
        back = colinear.object_from_photo(xy, pts[:, 2], **cam)
        np.testing.assert_allclose(back, pts, rtol=0, atol=1e-6)


@pytest.mark.parametrize("kind", ["opk", "pok", "quaternion"])
@pytest.mark.parametrize("distortion", [False, True])
def test_jacobians_match_central_differences(rng, kind, distortion):
    cam, pts = photo(rng, distortion)
    cam["rotation"] = colinear.convert_rotation(cam["rotation"], "opk", kind)
    cam["rotation_kind"] = kind
    xy, jac = colinear.project_jacobians(pts, **cam)
    np.testing.assert_array_equal(xy, colinear.project(pts, **cam))

    def numeric(perturb, n, h):
        cols = []
        for i in range(n):
            plus, minus = perturb(i, h), perturb(i, -h)
            cols.append((colinear.project(pts, **plus) - colinear.project(pts, **minus)) / (2 * h))
        return np.stack(cols, axis=-1)

    def rot(i, h):
        c = dict(cam)
        r = np.array(cam["rotation"], dtype=float)
        r[i] += h
        c["rotation"] = r
        return c

    def centre(i, h):
        c = dict(cam)
        v = cam["centre"].copy()
        v[i] += h
        c["centre"] = v
        return c

    def io(i, h):
        c = dict(cam)
        c[["c", "x0", "y0"][i]] += h
        return c

    np.testing.assert_allclose(jac["d_xy_d_rotation"], numeric(rot, len(cam["rotation"]), 1e-6), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(jac["d_xy_d_centre"], numeric(centre, 3, 1e-3), rtol=1e-5, atol=1e-8)
    np.testing.assert_allclose(jac["d_xy_d_point"], -jac["d_xy_d_centre"])
    np.testing.assert_allclose(jac["d_xy_d_io"], numeric(io, 3, 1e-5), rtol=1e-5, atol=1e-8)
    assert jac["d_xy_d_distortion"].shape == (50, 2, 8)
    if distortion:
        # Each coefficient by a step that moves a point ~1e-4 mm at 20 mm.
        steps = [1e-8, 1e-11, 1e-14, 1e-7, 1e-7, 1e-6, 1e-6, 1e-6]

        def lens(i, h):
            c = dict(cam)
            d = list(cam["distortion"])
            d[i] += h * steps[i] / steps[0]
            c["distortion"] = tuple(d)
            return c

        n = numeric(lens, 8, steps[0]) * (steps[0] / np.array(steps))
        np.testing.assert_allclose(jac["d_xy_d_distortion"], n, rtol=1e-5, atol=1e-6 * np.abs(n).max())


def test_project_rejects_point_behind_camera():
    pts = [[0, 0, 0], [10, 0, 1500]]
    with pytest.raises(PointBehindCameraError) as e:
        colinear.project(pts, c=100, centre=[0, 0, 1000], rotation=[0, 0, 0])
    assert e.value.index == 1
    assert e.value.depth > 0
    assert isinstance(e.value, colinear.ColinearError)


def test_object_from_photo_rejects_parallel_and_backward_rays():
    with pytest.raises(RayError):
        colinear.object_from_photo([0, 0], 0.0, c=100, centre=[0, 0, 100], rotation=[np.pi / 2, 0, 0])
    with pytest.raises(RayError):
        colinear.object_from_photo([1, 2], 200.0, c=100, centre=[0, 0, 100], rotation=[0, 0, 0])


def test_distortion_round_trip_and_fold():
    coeffs = (3e-5, 1e-8, -1e-12, 1e-5, -5e-6)
    xu = np.random.default_rng(1).uniform(-25, 25, (100, 2))
    xd = colinear.distort(xu, coeffs)
    np.testing.assert_allclose(colinear.undistort(xd, coeffs), xu, atol=1e-10)
    with pytest.raises(colinear.GeometryError):
        colinear.distort([45.0, 0.0], (-1e-4, 0, 0, 0, 0))


def test_pixel_grid_convention():
    g = dict(pixel_size=0.005, origin=(2000.0, 1500.0))
    np.testing.assert_allclose(colinear.photo_from_pixel([[2000, 1500], [0, 0]], **g), [[0, 0], [-10, 7.5]])
    uv = np.random.default_rng(2).uniform(0, 4000, (10, 2))
    np.testing.assert_allclose(colinear.pixel_from_photo(colinear.photo_from_pixel(uv, **g), **g), uv)
    with pytest.raises(InputError):
        colinear.photo_from_pixel([0, 0], pixel_size=0.0, origin=(0, 0))


def test_bad_arguments_are_input_errors():
    with pytest.raises(InputError):
        colinear.project([[1, 2]], c=100, centre=[0, 0, 1], rotation=[0, 0, 0])
    with pytest.raises(InputError):
        colinear.project([1, 2, 3], c=-100, centre=[0, 0, 1], rotation=[0, 0, 0])
    with pytest.raises(InputError):
        colinear.project([1, 2, 3], c=100, centre=[0, 0, np.inf], rotation=[0, 0, 0])
    with pytest.raises(InputError):
        colinear.project([1, 2, 3], c=100, centre=[0, 0, 1], rotation=[0, 0, 0], distortion=(1, 2))


def test_panic_becomes_internal_error():
    from colinear._util import guard_panics

    with pytest.raises(InternalError):
        guard_panics(_native._panic_for_test)()


def test_projection_releases_the_gil():
    # A large projection runs without the GIL: another thread keeps ticking.
    pts = np.column_stack([np.random.default_rng(3).uniform(-500, 500, (2_000_000, 2)), np.zeros(2_000_000)])
    ticks = []
    done = threading.Event()

    def ticker():
        while not done.is_set():
            ticks.append(1)

    t = threading.Thread(target=ticker)
    t.start()
    try:
        before = len(ticks)
        colinear.project(pts, c=150, centre=[0, 0, 1500], rotation=[0, 0, 0])
        during = len(ticks) - before
    finally:
        done.set()
        t.join()
    assert during > 100
