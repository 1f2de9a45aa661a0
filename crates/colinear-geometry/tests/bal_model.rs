//! The BAL camera model's Jacobians against Richardson differences.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

mod common;

use colinear_geometry::bal::{bal_project, BalJacobians};
use colinear_geometry::numdiff::jacobian;
use colinear_geometry::Vector3;
use common::assert_jacobian;
use nalgebra::{SMatrix, SVector};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn bal_jacobians_match_numeric(
        w in prop::array::uniform3(-1.5..1.5f64),
        small in prop::bool::ANY,
        t in prop::array::uniform3(-2.0..2.0f64),
        f in 300.0..1500.0f64,
        k1 in -0.3..0.3f64,
        k2 in -0.1..0.1f64,
        x in -1.0..1.0f64, y in -1.0..1.0f64, depth in 3.0..20.0f64,
    ) {
        // A rotation vector of any size (a tiny one tests the series), a point in front (P.z < 0).
        let w = if small { [w[0] * 1e-6, w[1] * 1e-6, w[2] * 1e-6] } else { w };
        let cam = [w[0], w[1], w[2], t[0], t[1], t[2], f, k1, k2];
        let r = colinear_geometry::AngleAxis::from_vector(Vector3::from(w));
        use colinear_geometry::Rotation;
        let p_cam = Vector3::new(x * depth * 0.3, y * depth * 0.3, -depth);
        let point = r.matrix().transpose() * (p_cam - Vector3::new(t[0], t[1], t[2]));
        let mut j = BalJacobians { d_uv_d_camera: SMatrix::zeros(), d_uv_d_point: SMatrix::zeros() };
        let (uv, behind) = bal_project(&cam, &point, Some(&mut j)).unwrap();
        prop_assert!(!behind);
        prop_assert!(uv.norm().is_finite());
        let n_cam = jacobian(|d: &SVector<f64, 9>| {
            let mut c = cam;
            for i in 0..9 { c[i] += d[i]; }
            bal_project(&c, &point, None).unwrap().0
        }, 1e-4);
        // f's column is linear in f: a larger step keeps rounding small.
        assert_jacobian("d_uv_d_camera", &j.d_uv_d_camera, &n_cam);
        let n_pt = jacobian(|d: &SVector<f64, 3>| bal_project(&cam, &(point + d), None).unwrap().0, 1e-3);
        assert_jacobian("d_uv_d_point", &j.d_uv_d_point, &n_pt);
    }
}

#[test]
fn bal_model_matches_the_documented_formula() {
    // No rotation, no translation: p = −(X/Z, Y/Z), u = f (1 + k1 r² + k2 r⁴) p.
    let cam = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 500.0, 0.1, 0.01];
    let (uv, behind) = bal_project(&cam, &Vector3::new(1.0, 2.0, -10.0), None).unwrap();
    let p = (0.1, 0.2);
    let r2: f64 = 0.05;
    let d = 1.0 + 0.1 * r2 + 0.01 * r2 * r2;
    assert!((uv.x - 500.0 * d * p.0).abs() < 1e-12 && (uv.y - 500.0 * d * p.1).abs() < 1e-12);
    assert!(!behind);
    let (_, behind) = bal_project(&cam, &Vector3::new(1.0, 2.0, 10.0), None).unwrap();
    assert!(behind, "P.z > 0 is behind a camera looking down −z");
}
