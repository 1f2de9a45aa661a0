//! The chapter's printed derivatives as named tests, evaluated with the
//! conventions of `docs/conventions.md` and compared with colinear's
//! analytic Jacobians (which the property tests check numerically). The one
//! printed error, the sign of dx/dphi, is pinned down in its own test.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use colinear_geometry::numdiff::jacobian;
use colinear_geometry::{
    project, InteriorOrientation, Opk, ProjectionJacobians, Rotation, RotationParameterisation, UnitQuaternion, Vector3,
};
use nalgebra::SVector;

struct Case {
    io: InteriorOrientation,
    opk: Opk,
    centre: Vector3,
    point: Vector3,
}

/// The configuration of `../shared/reference/check_seed_derivatives.py`, a
/// near-vertical one and an oblique one.
fn cases() -> Vec<Case> {
    vec![
        Case {
            io: InteriorOrientation::new(152.0, 0.1, -0.2).unwrap(),
            opk: Opk::new(0.05, -0.08, 0.7),
            centre: Vector3::new(1000.0, 2000.0, 1500.0),
            point: Vector3::new(1100.0, 1950.0, 120.0),
        },
        Case {
            io: InteriorOrientation::new(153.2, 0.0, 0.0).unwrap(),
            opk: Opk::new(-0.01, 0.02, 1.79),
            centre: Vector3::new(999_500.0, 112_300.0, 850.0),
            point: Vector3::new(999_650.0, 112_100.0, 140.0),
        },
        Case {
            io: InteriorOrientation::new(7.47, 0.02, -0.05).unwrap(),
            opk: Opk::new(0.9, -0.6, -2.4),
            centre: Vector3::new(2.0, -3.0, 1.5),
            point: Vector3::new(0.3, 0.2, 0.1),
        },
    ]
}

fn close(name: &str, printed: f64, ours: f64) {
    assert!(
        (printed - ours).abs() <= 1e-10 * ours.abs().max(1e-6),
        "{name}: printed {printed:e}, colinear {ours:e}"
    );
}

#[test]
fn chapter_opk_derivatives_match_colinear() {
    for k in cases() {
        let mut j = ProjectionJacobians::<3>::default();
        project(&k.io, &k.opk, &k.centre, &k.point, Some(&mut j)).unwrap();
        let r = k.opk.matrix();
        let (r11, r12, r13) = (r[(0, 0)], r[(0, 1)], r[(0, 2)]);
        let (r21, r22, r23) = (r[(1, 0)], r[(1, 1)], r[(1, 2)]);
        let (r31, r32, r33) = (r[(2, 0)], r[(2, 1)], r[(2, 2)]);
        let d = k.point - k.centre;
        let (dy, dz) = (d.y, d.z);
        let p = r.transpose() * d;
        let (nx, ny, dd) = (p.x, p.y, p.z);
        let c = k.io.c;
        let (ck, sk) = (k.opk.kappa.cos(), k.opk.kappa.sin());
        // omega, with the brackets the OCR lost.
        close(
            "dx/domega",
            -c / dd * ((dy * r33 - dz * r23) * nx / dd - dy * r31 + dz * r21),
            j.d_xy_d_rotation[(0, 0)],
        );
        close(
            "dy/domega",
            -c / dd * ((dy * r33 - dz * r23) * ny / dd - dy * r32 + dz * r22),
            j.d_xy_d_rotation[(1, 0)],
        );
        // phi: dx/dphi with the corrected leading sign (+c/D).
        close(
            "dx/dphi",
            c / dd * ((nx * ck - ny * sk) * nx / dd + dd * ck),
            j.d_xy_d_rotation[(0, 1)],
        );
        close(
            "dy/dphi",
            c / dd * ((nx * ck - ny * sk) * ny / dd - dd * sk),
            j.d_xy_d_rotation[(1, 1)],
        );
        close("dx/dkappa", -c / dd * ny, j.d_xy_d_rotation[(0, 2)]);
        close("dy/dkappa", c / dd * nx, j.d_xy_d_rotation[(1, 2)]);
        close(
            "dx/dX0",
            -c / (dd * dd) * (r13 * nx - r11 * dd),
            j.d_xy_d_centre[(0, 0)],
        );
        close(
            "dy/dX0",
            -c / (dd * dd) * (r13 * ny - r12 * dd),
            j.d_xy_d_centre[(1, 0)],
        );
        close(
            "dx/dY0",
            -c / (dd * dd) * (r23 * nx - r21 * dd),
            j.d_xy_d_centre[(0, 1)],
        );
        close(
            "dy/dY0",
            -c / (dd * dd) * (r23 * ny - r22 * dd),
            j.d_xy_d_centre[(1, 1)],
        );
        close(
            "dx/dZ0",
            -c / (dd * dd) * (r33 * nx - r31 * dd),
            j.d_xy_d_centre[(0, 2)],
        );
        close(
            "dy/dZ0",
            -c / (dd * dd) * (r33 * ny - r32 * dd),
            j.d_xy_d_centre[(1, 2)],
        );
        close("dx/dc", -nx / dd, j.d_xy_d_io[(0, 0)]);
        close("dy/dc", -ny / dd, j.d_xy_d_io[(1, 0)]);
        // dX = −dX0 for the object point (same for Y, Z and y).
        for i in 0..3 {
            close("dx/dX", -j.d_xy_d_centre[(0, i)], j.d_xy_d_point[(0, i)]);
            close("dy/dX", -j.d_xy_d_centre[(1, i)], j.d_xy_d_point[(1, i)]);
        }
    }
}

/// The chapter prints dx/dphi with a leading −c/D; that is wrong (erratum
/// of seed-notes.md): the printed formula disagrees with numerical
/// differentiation by a sign, the corrected one agrees.
#[test]
fn chapter_dx_dphi_printed_sign_is_wrong() {
    for k in cases() {
        let numeric = jacobian(
            |d: &SVector<f64, 3>| project(&k.io, &k.opk.plus(d), &k.centre, &k.point, None).unwrap(),
            1e-4,
        )[(0, 1)];
        let p = k.opk.matrix().transpose() * (k.point - k.centre);
        let (nx, ny, dd, c) = (p.x, p.y, p.z, k.io.c);
        let (ck, sk) = (k.opk.kappa.cos(), k.opk.kappa.sin());
        let bracket = (nx * ck - ny * sk) * nx / dd + dd * ck;
        let printed = -c / dd * bracket;
        let corrected = c / dd * bracket;
        assert!((corrected - numeric).abs() < 1e-8 * numeric.abs().max(1.0));
        assert!(
            (printed - numeric).abs() > 1e-3 * numeric.abs(),
            "printed sign unexpectedly right"
        );
    }
}

/// The chapter's quaternion coefficients k11..k27 (reduced coordinates x, y)
/// equal colinear's Jacobians with respect to X0, Y0, Z0 and q0..q3.
#[test]
fn chapter_quaternion_coefficients_match_colinear() {
    for k in cases() {
        let q: UnitQuaternion = colinear_geometry::rotation::convert(&k.opk).unwrap();
        let mut j = ProjectionJacobians::<4>::default();
        let xy = project(&k.io, &q, &k.centre, &k.point, Some(&mut j)).unwrap();
        let r = q.matrix();
        let (a1, a2, a3) = (r[(0, 0)], r[(0, 1)], r[(0, 2)]);
        let (b1, b2, b3) = (r[(1, 0)], r[(1, 1)], r[(1, 2)]);
        let (c1, c2, c3) = (r[(2, 0)], r[(2, 1)], r[(2, 2)]);
        let (x, y) = (xy.x - k.io.x0, xy.y - k.io.y0);
        let dd = (r.transpose() * (k.point - k.centre)).z;
        let c = k.io.c;
        let [q0, q1, q2, q3] = q.as_array();
        let k1 = [
            (a1 * c + a3 * x) / dd,
            (b1 * c + b3 * x) / dd,
            (c1 * c + c3 * x) / dd,
            2.0 * (-(x * y / c) * q1 + (c + x * x / c) * q2 + y * q3),
            2.0 * ((x * y / c) * q0 + y * q2 - (c + x * x / c) * q3),
            2.0 * (-(c + x * x / c) * q0 - y * q1 - (x * y / c) * q3),
            2.0 * (-y * q0 + (c + x * x / c) * q1 + (x * y / c) * q2),
        ];
        let k2 = [
            (a2 * c + a3 * y) / dd,
            (b2 * c + b3 * y) / dd,
            (c2 * c + c3 * y) / dd,
            2.0 * (-(c + y * y / c) * q1 + (x * y / c) * q2 - x * q3),
            2.0 * ((c + y * y / c) * q0 - x * q2 - (x * y / c) * q3),
            2.0 * (-(x * y / c) * q0 + x * q1 - (c + y * y / c) * q3),
            2.0 * (x * q0 + (x * y / c) * q1 + (c + y * y / c) * q2),
        ];
        for i in 0..3 {
            close(&format!("k1{}", i + 1), k1[i], j.d_xy_d_centre[(0, i)]);
            close(&format!("k2{}", i + 1), k2[i], j.d_xy_d_centre[(1, i)]);
        }
        for i in 0..4 {
            close(&format!("k1{}", i + 4), k1[i + 3], j.d_xy_d_rotation[(0, i)]);
            close(&format!("k2{}", i + 4), k2[i + 3], j.d_xy_d_rotation[(1, i)]);
        }
    }
}
