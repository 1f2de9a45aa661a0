//! Every analytic derivative of the projection against Richardson central
//! differences through each parameter's update rule, at hundreds of random
//! near-vertical, oblique, distorted and 1e6 m configurations.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

mod common;

use colinear_geometry::numdiff::jacobian;
use colinear_geometry::rotation::convert;
use colinear_geometry::{
    project, BrownDistortion, InteriorOrientation, Pok, ProjectionJacobians, Rotation, RotationMatrix,
    RotationParameterisation, UnitQuaternion, Vector3,
};
use common::{assert_jacobian, assert_jacobian_above, config, Config};
use nalgebra::{SVector, Vector2};
use proptest::prelude::*;

fn xy<const N: usize, R: RotationParameterisation<N>>(
    cfg: &Config,
    io: &InteriorOrientation,
    r: &R,
    centre: &Vector3,
    point: &Vector3,
) -> Vector2<f64> {
    let _ = cfg;
    project(io, r, centre, point, None).unwrap()
}

/// Checks all five Jacobian blocks for one rotation parameterisation.
fn check_all<const N: usize, R: RotationParameterisation<N>>(cfg: &Config, rot: R, rot_step: f64) {
    let mut jac = ProjectionJacobians::<N>::default();
    let value = project(&cfg.io, &rot, &cfg.centre, &cfg.point, Some(&mut jac)).unwrap();
    assert_eq!(
        value,
        xy(cfg, &cfg.io, &rot, &cfg.centre, &cfg.point),
        "value with and without Jacobians"
    );

    let n_rot = jacobian(
        |d: &SVector<f64, N>| xy(cfg, &cfg.io, &rot.plus(d), &cfg.centre, &cfg.point),
        rot_step,
    );
    assert_jacobian("d_xy_d_rotation", &jac.d_xy_d_rotation, &n_rot);

    let n_centre = jacobian(
        |d: &SVector<f64, 3>| xy(cfg, &cfg.io, &rot, &(cfg.centre + d), &cfg.point),
        1e-2,
    );
    assert_jacobian("d_xy_d_centre", &jac.d_xy_d_centre, &n_centre);

    let n_point = jacobian(
        |d: &SVector<f64, 3>| xy(cfg, &cfg.io, &rot, &cfg.centre, &(cfg.point + d)),
        1e-2,
    );
    assert_jacobian("d_xy_d_point", &jac.d_xy_d_point, &n_point);

    let n_io = jacobian(
        |d: &SVector<f64, 3>| {
            let mut io = cfg.io;
            io.c += d[0];
            io.x0 += d[1];
            io.y0 += d[2];
            xy(cfg, &io, &rot, &cfg.centre, &cfg.point)
        },
        1e-3,
    );
    assert_jacobian("d_xy_d_io", &jac.d_xy_d_io, &n_io);

    // Distortion coefficients differ by orders of magnitude: differentiate in
    // scaled units s (k = k0 + s · scale), then unscale the columns. The
    // scales make one unit of s move the point by ~0.01 photo units at its
    // radius r, so that rounding of xy stays ~1e-12 relative.
    let r = (value - Vector2::new(cfg.io.x0, cfg.io.y0)).norm().max(1.0);
    // b1, b2 and the aspect scale the point itself (power 1), by 0.1
    // photo units: the Newton inversion of the measured frame stops within
    // 1e-12, which a step moving the point by 1e-3 would read as 1e-9 in a
    // second-order entry (b2's effect on y).
    let scale = [3, 5, 7, 2, 2, 1, 1, 1].map(|n| 1e-2 / r.powi(n));
    let scale: [f64; 8] = std::array::from_fn(|i| if i < 5 { scale[i] } else { 10.0 * scale[i] });
    let mut n_dist = jacobian(
        |s: &SVector<f64, 8>| {
            let mut a = cfg.io.distortion.to_array();
            for i in 0..8 {
                a[i] += s[i] * scale[i];
            }
            let mut io = cfg.io;
            io.distortion = BrownDistortion::from_array(a);
            xy(cfg, &io, &rot, &cfg.centre, &cfg.point)
        },
        1e-1,
    );
    for i in 0..8 {
        let col = n_dist.column(i) / scale[i];
        n_dist.set_column(i, &col);
    }
    // Within ~0.2 mm of the principal point every column is below 1e-2
    // and the unscaled k2, k3 columns are rounding (~1e-13): entries are
    // compared absolutely below 1e-6 photo units per unit coefficient.
    assert_jacobian_above("d_xy_d_distortion", &jac.d_xy_d_distortion, &n_dist, 1e-6);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn opk_jacobians_match_numeric(cfg in config()) {
        check_all(&cfg, cfg.opk, 1e-4);
    }

    #[test]
    fn pok_jacobians_match_numeric(cfg in config()) {
        let pok: Pok = convert(&cfg.opk).unwrap();
        check_all(&cfg, pok, 1e-4);
    }

    #[test]
    fn quaternion_jacobians_match_numeric(cfg in config()) {
        let q: UnitQuaternion = convert(&cfg.opk).unwrap();
        check_all(&cfg, q, 1e-4);
    }

    #[test]
    fn local_rotation_jacobians_match_numeric(cfg in config()) {
        let r = RotationMatrix::new(cfg.opk.matrix()).unwrap();
        check_all(&cfg, r, 1e-4);
    }

    /// The quaternion Jacobian has the scale of q in its null space: the
    /// four columns are rank 3, `J · q = 0`.
    #[test]
    fn quaternion_jacobian_annihilates_q(cfg in config()) {
        let q: UnitQuaternion = convert(&cfg.opk).unwrap();
        let mut jac = ProjectionJacobians::<4>::default();
        project(&cfg.io, &q, &cfg.centre, &cfg.point, Some(&mut jac)).unwrap();
        let along = jac.d_xy_d_rotation * q.params();
        prop_assert!(along.norm() < 1e-9 * jac.d_xy_d_rotation.norm(), "J q = {along}");
    }
}
