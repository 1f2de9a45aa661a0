"""Mirror of crates/colinear-geometry/tests/rotation_laws.rs."""

import numpy as np
import pytest

import colinear
from colinear import GimbalLockError, InputError


def r_x(w):
    c, s = np.cos(w), np.sin(w)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def r_y(p):
    c, s = np.cos(p), np.sin(p)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def r_z(k):
    c, s = np.cos(k), np.sin(k)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def random_opk(rng, n):
    return np.column_stack([rng.uniform(-3.1, 3.1, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-3.1, 3.1, n)])


def test_opk_is_rx_ry_rz():
    w, p, k = 0.1, -0.2, 0.7
    np.testing.assert_allclose(colinear.rotation_matrix([w, p, k]), r_x(w) @ r_y(p) @ r_z(k), atol=1e-15)


def test_pok_is_ry_rx_rz():
    p, w, k = 0.3, -0.1, 2.0
    np.testing.assert_allclose(colinear.rotation_matrix([p, w, k], "pok"), r_y(p) @ r_x(w) @ r_z(k), atol=1e-15)


def test_quaternion_matrix_is_the_chapters():
    q = np.array([0.9, 0.05, -0.04, 0.3])
    q = q / np.linalg.norm(q)
    q0, q1, q2, q3 = q
    r = colinear.rotation_matrix(q, "quaternion")
    assert r[0, 1] == pytest.approx(2 * (q1 * q2 + q0 * q3), abs=1e-15)
    assert r[2, 0] == pytest.approx(2 * (q1 * q3 + q0 * q2), abs=1e-15)


@pytest.mark.parametrize("kind", ["opk", "pok", "quaternion", "angle_axis"])
@pytest.mark.parametrize("unit", ["rad", "deg", "gon"])
def test_laws_and_round_trips(rng, kind, unit):
    mats = colinear.rotation_matrix(random_opk(rng, 500))
    if kind == "pok":  # omega = +-90 deg is pok's singularity
        mats = mats[np.abs(mats[:, 1, 2]) < 0.999999]
    params = colinear.rotation_params(mats, kind, unit)
    back = colinear.rotation_matrix(params, kind, unit)
    np.testing.assert_allclose(back, mats, atol=1e-12)
    eye = np.einsum("nij,nkj->nik", back, back)
    np.testing.assert_allclose(eye, np.broadcast_to(np.eye(3), eye.shape), atol=1e-13)
    np.testing.assert_allclose(np.linalg.det(back), 1.0, atol=1e-13)


def test_convert_between_kinds_and_units():
    opk_gon = np.array([10.0, -20.0, 100.0])
    q = colinear.convert_rotation(opk_gon, "opk", "quaternion", unit="gon")
    assert q.shape == (4,)
    back = colinear.convert_rotation(q, "quaternion", "opk", unit="gon")
    np.testing.assert_allclose(back, opk_gon, atol=1e-12)
    deg = colinear.convert_rotation(opk_gon, "opk", "opk", unit="gon", to_unit="deg")
    np.testing.assert_allclose(deg, opk_gon * 0.9, atol=1e-12)


def test_units():
    np.testing.assert_allclose(colinear.to_rad([180.0, 200.0], "deg"), [np.pi, np.pi * 200 / 180])
    assert colinear.from_rad(np.pi, "gon") == pytest.approx(200.0)
    with pytest.raises(InputError):
        colinear.to_rad(1.0, "mil")


def test_opk_at_phi_90_deg_reports_gimbal_lock():
    r = colinear.rotation_matrix([[0.3, np.pi / 2, 0.2], [0.1, 0.2, 0.3]])
    with pytest.raises(GimbalLockError) as e:
        colinear.rotation_params(r, "opk")
    assert e.value.index == 0
    colinear.rotation_params(r, "quaternion")  # quaternions have no singularity


def test_bad_shapes_and_values_are_input_errors():
    with pytest.raises(InputError):
        colinear.rotation_matrix([1.0, 2.0])
    with pytest.raises(InputError):
        colinear.rotation_matrix([0, 0, 0, 0], "quaternion")
    with pytest.raises(InputError):
        colinear.rotation_matrix([0, 0, 0], "ypr")
    with pytest.raises(InputError):
        colinear.rotation_params(np.eye(3) * 2)
    with pytest.raises(InputError) as e:
        colinear.rotation_matrix([[0, 0, 0], [np.nan, 0, 0]])
    assert e.value.index == 1
    assert isinstance(e.value, ValueError)


def test_layouts_and_dtypes():
    p = np.asfortranarray(np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]))
    expect = colinear.rotation_matrix(np.ascontiguousarray(p))
    np.testing.assert_array_equal(colinear.rotation_matrix(p), expect)
    np.testing.assert_array_equal(colinear.rotation_matrix(p[:, :].tolist()), expect)
    assert colinear.rotation_matrix(np.zeros((2, 3), dtype=np.int32)).dtype == np.float64
    assert colinear.rotation_matrix(np.zeros((0, 3))).shape == (0, 3, 3)
