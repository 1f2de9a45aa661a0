//! One law-checking harness run for every rotation parameterisation (as
//! Sophus does): orthonormality, det = +1, round trips through the matrix,
//! conversions between every pair, composition, and ∂R/∂δ through the
//! update rule.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

mod common;

use colinear_geometry::numdiff::{jacobian, max_relative_error};
use colinear_geometry::rotation::{convert, nearest_rotation, rot_x, rot_y, rot_z, rotation_vector_between, Matrix3};
use colinear_geometry::{
    AngleAxis, GeometryError, Opk, Pok, Rotation, RotationMatrix, RotationParameterisation, UnitQuaternion, Vector3,
};
use nalgebra::{SMatrix, SVector};
use proptest::prelude::*;

fn assert_is_rotation(r: &Matrix3) {
    let err = (r * r.transpose() - Matrix3::identity()).abs().max();
    assert!(err < 1e-13, "R Rᵀ − I = {err:e}");
    assert!((r.determinant() - 1.0).abs() < 1e-13, "det = {}", r.determinant());
}

fn assert_same_matrix(a: &Matrix3, b: &Matrix3, tol: f64) {
    let err = (a - b).abs().max();
    assert!(err < tol, "matrices differ by {err:e}:\n{a}\n{b}");
}

/// All four laws for one parameterisation A, from a matrix r.
fn laws<A: Rotation + std::fmt::Debug>(r: &Matrix3) {
    let a = A::try_from_matrix(r).unwrap();
    assert_is_rotation(&a.matrix());
    assert_same_matrix(&a.matrix(), r, 1e-12);
    // To every other parameterisation and back.
    let via_opk: A = convert(&convert::<A, Opk>(&a).unwrap()).unwrap();
    let via_pok: A = convert(&convert::<A, Pok>(&a).unwrap()).unwrap();
    let via_q: A = convert(&convert::<A, UnitQuaternion>(&a).unwrap()).unwrap();
    let via_aa: A = convert(&convert::<A, AngleAxis>(&a).unwrap()).unwrap();
    let via_m: A = convert(&convert::<A, RotationMatrix>(&a).unwrap()).unwrap();
    for b in [via_opk, via_pok, via_q, via_aa, via_m] {
        assert_same_matrix(&b.matrix(), r, 1e-12);
    }
}

/// ∂R/∂δᵢ of the update rule against numeric differences, entrywise.
fn derivative_law<const N: usize, A: RotationParameterisation<N>>(a: &A) {
    let analytic = a.d_matrix_d_params();
    let numeric: SMatrix<f64, 9, N> = jacobian(
        |d: &SVector<f64, N>| SVector::<f64, 9>::from_column_slice(a.plus(d).matrix().as_slice()),
        1e-3,
    );
    for i in 0..N {
        let col = SVector::<f64, 9>::from_column_slice(analytic[i].as_slice());
        let num = numeric.column(i).into_owned();
        let err = max_relative_error(&col, &num, 1e-3);
        assert!(err < 1e-8, "∂R/∂δ{i}: error {err:e}");
    }
}

fn random_matrix() -> impl Strategy<Value = Matrix3> {
    (-3.2..3.2f64, -1.55..1.55f64, -3.2..3.2f64).prop_map(|(w, p, k)| Opk::new(w, p, k).matrix())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn opk_laws(r in random_matrix()) { laws::<Opk>(&r); derivative_law(&Opk::try_from_matrix(&r).unwrap()); }

    #[test]
    fn pok_laws(r in random_matrix()) {
        // Pok is singular where omega = ±90°: skip those draws (named test below).
        prop_assume!(r[(1, 2)].abs() < 0.999_999);
        laws::<Pok>(&r);
        derivative_law(&Pok::try_from_matrix(&r).unwrap());
    }

    #[test]
    fn quaternion_laws(r in random_matrix()) {
        laws::<UnitQuaternion>(&r);
        let q = UnitQuaternion::try_from_matrix(&r).unwrap();
        derivative_law(&q);
        let [q0, q1, q2, q3] = q.as_array();
        prop_assert!(q0 >= 0.0);
        prop_assert!(((q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn angle_axis_laws(r in random_matrix()) {
        laws::<AngleAxis>(&r);
        let aa = AngleAxis::try_from_matrix(&r).unwrap();
        prop_assert!(aa.angle() <= std::f64::consts::PI + 1e-12);
    }

    #[test]
    fn local_rotation_laws(r in random_matrix()) {
        laws::<RotationMatrix>(&r);
        derivative_law(&RotationMatrix::new(r).unwrap());
    }

    #[test]
    fn quaternion_product_composes_matrices(a in random_matrix(), b in random_matrix()) {
        let qa = UnitQuaternion::try_from_matrix(&a).unwrap();
        let qb = UnitQuaternion::try_from_matrix(&b).unwrap();
        assert_same_matrix(&(qa * qb).matrix(), &(a * b), 1e-13);
        assert_same_matrix(&qa.conjugate().matrix(), &a.transpose(), 1e-14);
    }

    /// `rotation_vector_between` takes a product that is a rotation to
    /// rounding as it is: the same vector as re-orthonormalising it first
    /// (the SVD path), for any two attitudes; and a product rounding took
    /// further from a rotation still goes through the SVD.
    #[test]
    fn rotation_vector_between_as_is_matches_the_re_orthonormalised(a in random_matrix(), b in random_matrix(), e in -1e-7..1e-7f64) {
        let svd_path = |m: &Matrix3| AngleAxis::try_from_matrix(&nearest_rotation(m).unwrap()).unwrap().vector;
        let d = rotation_vector_between(&a, &b).unwrap();
        prop_assume!(d.norm() < std::f64::consts::PI - 1e-6); // the sign of an axis at π is either
        prop_assert!((d - svd_path(&(b * a.transpose()))).amax() < 1e-12, "{d}");
        // b (I + S), S symmetric: not a rotation, and its nearest is b.
        prop_assume!(e.abs() > 1e-11);
        let mut s = Matrix3::identity();
        s[(0, 1)] = e;
        s[(1, 0)] = e;
        let off = b * s;
        let d_off = rotation_vector_between(&a, &off).unwrap();
        prop_assert!((d_off - svd_path(&(off * a.transpose()))).amax() == 0.0);
        prop_assert!((d_off - d).amax() < 1e-12, "{d_off} vs {d}");
    }

    #[test]
    fn opk_angles_round_trip(w in -3.1..3.1f64, p in -1.5..1.5f64, k in -3.1..3.1f64) {
        let back = Opk::try_from_matrix(&Opk::new(w, p, k).matrix()).unwrap();
        prop_assert!((back.omega - w).abs() < 1e-12 && (back.phi - p).abs() < 1e-12 && (back.kappa - k).abs() < 1e-12);
    }

    #[test]
    fn pok_angles_round_trip(p in -3.1..3.1f64, w in -1.5..1.5f64, k in -3.1..3.1f64) {
        let back = Pok::try_from_matrix(&Pok::new(p, w, k).matrix()).unwrap();
        prop_assert!((back.omega - w).abs() < 1e-12 && (back.phi - p).abs() < 1e-12 && (back.kappa - k).abs() < 1e-12);
    }

    #[test]
    fn angle_axis_round_trip(x in -1.0..1.0f64, y in -1.0..1.0f64, z in -1.0..1.0f64, t in 0.0..3.1f64) {
        let axis = Vector3::new(x, y, z);
        prop_assume!(axis.norm() > 1e-3);
        let v = axis.normalize() * t;
        let back = AngleAxis::try_from_matrix(&AngleAxis::from_vector(v).matrix()).unwrap();
        prop_assert!((back.vector - v).norm() < 1e-11, "{} vs {}", back.vector, v);
    }
}

#[test]
fn opk_matrix_entries_match_the_chapter() {
    let (w, p, k) = (0.1, -0.2, 0.7);
    let r = Opk::new(w, p, k).matrix();
    assert_same_matrix(&r, &(rot_x(w) * rot_y(p) * rot_z(k)), 1e-15);
    assert!((r[(0, 0)] - p.cos() * k.cos()).abs() < 1e-15);
    assert!((r[(0, 2)] - p.sin()).abs() < 1e-15);
    assert!((r[(1, 2)] + w.sin() * p.cos()).abs() < 1e-15);
    assert!((r[(2, 2)] - w.cos() * p.cos()).abs() < 1e-15);
}

#[test]
fn pok_matrix_is_ry_rx_rz() {
    let (p, w, k) = (0.3, -0.1, 2.0);
    assert_same_matrix(&Pok::new(p, w, k).matrix(), &(rot_y(p) * rot_x(w) * rot_z(k)), 1e-15);
}

#[test]
fn quaternion_matrix_is_the_chapters() {
    let q = UnitQuaternion::new(0.9, 0.05, -0.04, 0.3).unwrap();
    let [q0, q1, q2, q3] = q.as_array();
    let r = q.matrix();
    assert!((r[(0, 1)] - 2.0 * (q1 * q2 + q0 * q3)).abs() < 1e-15);
    assert!((r[(2, 0)] - 2.0 * (q1 * q3 + q0 * q2)).abs() < 1e-15);
    assert!((r[(1, 1)] - (q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3)).abs() < 1e-15);
    assert_is_rotation(&r);
}

#[test]
fn wolf_m_is_r_transposed_for_the_same_angles() {
    // Wolf: M = R3(kappa) R2(phi) R1(omega), with R1, R2, R3 the passive
    // (coordinate-axis) rotations, i.e. the transposes of ours.
    let (w, p, k) = (0.2, 0.1, -1.2);
    let m = rot_z(k).transpose() * rot_y(p).transpose() * rot_x(w).transpose();
    assert_same_matrix(&m, &Opk::new(w, p, k).matrix().transpose(), 1e-15);
}

#[test]
fn opk_at_phi_90_deg_reports_gimbal_lock() {
    let r = Opk::new(0.3, std::f64::consts::FRAC_PI_2, 0.2).matrix();
    assert!(matches!(
        Opk::try_from_matrix(&r),
        Err(GeometryError::GimbalLock {
            parameterisation: "opk",
            ..
        })
    ));
    assert!(Opk::new(0.3, std::f64::consts::FRAC_PI_2, 0.2).is_near_gimbal_lock(1e-9));
    // Other parameterisations have no trouble there.
    assert!(UnitQuaternion::try_from_matrix(&r).is_ok());
    assert!(Pok::try_from_matrix(&r).is_ok());
}

#[test]
fn pok_at_omega_90_deg_reports_gimbal_lock() {
    let r = Pok::new(0.3, -std::f64::consts::FRAC_PI_2, 0.2).matrix();
    assert!(matches!(
        Pok::try_from_matrix(&r),
        Err(GeometryError::GimbalLock {
            parameterisation: "pok",
            ..
        })
    ));
}

#[test]
fn opk_near_gimbal_lock_keeps_phi_accurate() {
    let phi = std::f64::consts::FRAC_PI_2 - 1e-6;
    let back = Opk::try_from_matrix(&Opk::new(0.1, phi, 0.2).matrix()).unwrap();
    assert!((back.phi - phi).abs() < 1e-14);
}

#[test]
fn zero_quaternion_is_an_error() {
    assert_eq!(
        UnitQuaternion::new(0.0, 0.0, 0.0, 0.0),
        Err(GeometryError::ZeroQuaternion)
    );
    assert!(matches!(
        UnitQuaternion::new(f64::NAN, 0.0, 0.0, 1.0),
        Err(GeometryError::NonFinite { .. })
    ));
}

#[test]
fn non_rotation_matrix_is_rejected() {
    let m = Matrix3::identity() * 2.0;
    assert!(matches!(
        Opk::try_from_matrix(&m),
        Err(GeometryError::NotARotation { .. })
    ));
    let reflection = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
    assert!(matches!(
        RotationMatrix::new(reflection),
        Err(GeometryError::NotARotation { .. })
    ));
    let nan = Matrix3::from_element(f64::NAN);
    assert!(matches!(
        UnitQuaternion::try_from_matrix(&nan),
        Err(GeometryError::NonFinite { .. })
    ));
}

#[test]
fn angle_axis_small_angle_branch_is_continuous() {
    // Either side of the Taylor switch at 1e-4 rad the matrices agree to rounding.
    let axis = Vector3::new(0.3, -0.5, 0.81).normalize();
    for t in [0.0, 1e-12, 1e-8, 0.99e-4, 1.01e-4, 1e-3] {
        let r = AngleAxis::from_vector(axis * t).matrix();
        let exact = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), t);
        assert_same_matrix(&r, exact.matrix(), 4e-16 + 1e-15 * t);
        let back = AngleAxis::try_from_matrix(&r).unwrap();
        assert!((back.vector - axis * t).norm() < 1e-15 + 1e-12 * t, "t = {t}");
    }
}

#[test]
fn angle_axis_near_pi_recovers_axis() {
    let axis = Vector3::new(0.2, 0.9, -0.4).normalize();
    for t in [
        std::f64::consts::PI,
        std::f64::consts::PI - 1e-7,
        std::f64::consts::PI - 0.3,
    ] {
        let r = AngleAxis::from_vector(axis * t).matrix();
        let back = AngleAxis::try_from_matrix(&r).unwrap();
        assert_same_matrix(&back.matrix(), &r, 1e-13);
    }
}

#[test]
fn identity_converts_to_zero_everything() {
    let i = Matrix3::identity();
    let opk = Opk::try_from_matrix(&i).unwrap();
    assert_eq!((opk.omega, opk.phi, opk.kappa), (0.0, 0.0, 0.0));
    assert_eq!(UnitQuaternion::try_from_matrix(&i).unwrap(), UnitQuaternion::identity());
    assert_eq!(AngleAxis::try_from_matrix(&i).unwrap().vector, Vector3::zeros());
}

#[test]
fn rotation_kinds_convert_with_units() {
    use colinear_geometry::{AngleUnit, RotationKind};
    let r = RotationKind::Opk
        .matrix_from_params(&[10.0, -20.0, 100.0], AngleUnit::Gon)
        .unwrap();
    let opk = Opk::new(
        AngleUnit::Gon.to_rad(10.0),
        AngleUnit::Gon.to_rad(-20.0),
        AngleUnit::Gon.to_rad(100.0),
    );
    assert_same_matrix(&r, &opk.matrix(), 1e-15);
    for kind in [
        RotationKind::Opk,
        RotationKind::Pok,
        RotationKind::Quaternion,
        RotationKind::AngleAxis,
    ] {
        for unit in [AngleUnit::Rad, AngleUnit::Deg, AngleUnit::Gon] {
            let p = kind.params_from_matrix(&r, unit).unwrap();
            assert_eq!(p.len(), kind.len());
            assert_same_matrix(&kind.matrix_from_params(&p, unit).unwrap(), &r, 1e-13);
            assert_eq!(kind.name().parse::<RotationKind>().unwrap(), kind);
        }
    }
    assert!(matches!(
        RotationKind::Opk.matrix_from_params(&[1.0, 2.0], AngleUnit::Rad),
        Err(GeometryError::WrongParameterCount {
            expected: 3,
            got: 2,
            ..
        })
    ));
    assert!(matches!(
        "ypr".parse::<RotationKind>(),
        Err(GeometryError::UnknownRotationKind(_))
    ));
}
