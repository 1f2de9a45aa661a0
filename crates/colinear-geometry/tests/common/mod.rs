//! Test kit: random photo configurations and the derivative assertion.
#![allow(dead_code, clippy::unwrap_used)]

use colinear_geometry::numdiff::max_relative_error;
use colinear_geometry::{BrownDistortion, InteriorOrientation, Opk, Rotation, Vector3};
use nalgebra::SMatrix;
use proptest::prelude::*;

/// A photo and an object point in front of it.
#[derive(Debug, Clone)]
pub struct Config {
    pub io: InteriorOrientation,
    pub opk: Opk,
    pub centre: Vector3,
    pub point: Vector3,
}

/// Up to ~1 mm of distortion at 28 mm radius, well inside the fold radius.
fn distortion() -> impl Strategy<Value = BrownDistortion> {
    prop_oneof![
        Just(BrownDistortion::none()),
        (
            -5e-5..5e-5f64,
            -5e-8..5e-8f64,
            -1e-11..1e-11f64,
            -2e-5..2e-5f64,
            -2e-5..2e-5f64
        )
            .prop_map(|(k1, k2, k3, p1, p2)| BrownDistortion::brown([k1, k2, k3, p1, p2])),
        // Fraser's affinity and shear, and the aspect, with Brown's terms.
        (
            -5e-5..5e-5f64,
            -2e-5..2e-5f64,
            -2e-3..2e-3f64,
            -2e-3..2e-3f64,
            -2e-3..2e-3f64
        )
            .prop_map(|(k1, p2, b1, b2, aspect)| BrownDistortion {
                k1,
                p2,
                b1,
                b2,
                aspect,
                ..BrownDistortion::none()
            }),
    ]
}

/// Attitude: near-vertical aerial (|omega|, |phi| < 6°) or oblique and
/// close-range (up to ±70°); kappa anywhere.
fn attitude() -> impl Strategy<Value = Opk> {
    let k = -std::f64::consts::PI..std::f64::consts::PI;
    prop_oneof![
        (-0.1..0.1f64, -0.1..0.1f64, k.clone()).prop_map(|(w, p, k)| Opk::new(w, p, k)),
        (-1.2..1.2f64, -1.2..1.2f64, k).prop_map(|(w, p, k)| Opk::new(w, p, k)),
    ]
}

/// Projection centres near the origin or at 1e6 m (national grids).
fn centre() -> impl Strategy<Value = Vector3> {
    (
        prop_oneof![Just(0.0), Just(1.0e6)],
        -1000.0..1000.0f64,
        -1000.0..1000.0f64,
        200.0..3000.0f64,
    )
        .prop_map(|(off, x, y, z)| Vector3::new(off + x, off * 0.1 + y, z))
}

pub fn config() -> impl Strategy<Value = Config> {
    (
        20.0..200.0f64,
        -1.0..1.0f64,
        -1.0..1.0f64,
        distortion(),
        attitude(),
        centre(),
        -20.0..20.0f64,
        -20.0..20.0f64,
        3.0..30.0f64,
    )
        .prop_map(|(c, x0, y0, dist, opk, centre, x, y, m)| {
            let io = InteriorOrientation::with_distortion(c, x0, y0, dist).unwrap();
            let point = centre + opk.matrix() * Vector3::new(x, y, -c) * m;
            Config { io, opk, centre, point }
        })
}

/// Asserts that an analytic Jacobian matches the numeric one. Entries are
/// compared relative to themselves, with a floor of 1e-4 of the block's
/// largest entry: the Richardson differences are good to ~1e-11 of the
/// largest entry in absolute terms, so smaller entries can only be compared
/// absolutely. The tolerance 1e-6 leaves room for ill-conditioned draws
/// without letting a wrong term (error ≥ 1e-3) pass.
pub fn assert_jacobian<const M: usize, const N: usize>(
    what: &str,
    analytic: &SMatrix<f64, M, N>,
    numeric: &SMatrix<f64, M, N>,
) {
    assert_jacobian_above(what, analytic, numeric, 0.0);
}

/// [`assert_jacobian`] with the floor at least `min_floor`: for a block
/// whose entries may all be rounding-sized (distortion at the principal
/// point), where a floor relative to its largest entry compares noise.
pub fn assert_jacobian_above<const M: usize, const N: usize>(
    what: &str,
    analytic: &SMatrix<f64, M, N>,
    numeric: &SMatrix<f64, M, N>,
    min_floor: f64,
) {
    let floor = (numeric.abs().max().max(1e-300) * 1e-4).max(min_floor);
    let err = max_relative_error(analytic, numeric, floor);
    assert!(
        err < 1e-6,
        "{what}: relative error {err:e}\nanalytic {analytic}\nnumeric {numeric}"
    );
}
