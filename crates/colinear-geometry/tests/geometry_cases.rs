//! Round trips and the named singular cases of projection, distortion,
//! pixel grid and object-from-photo.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

mod common;

use colinear_geometry::{
    object_from_photo_at_z, photo_ray, project, project_with_matrix, AngleUnit, BrownDistortion, GeometryError,
    InteriorOrientation, Opk, PixelGrid, Rotation, Vector2, Vector3,
};
use common::config;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// Projection followed by object-from-photo at the true Z returns the point.
    #[test]
    fn object_from_photo_at_true_z_returns_the_point(cfg in config()) {
        let r = cfg.opk.matrix();
        let xy = project(&cfg.io, &cfg.opk, &cfg.centre, &cfg.point, None).unwrap();
        let back = object_from_photo_at_z(&cfg.io, &r, &cfg.centre, &xy, cfg.point.z);
        // Rays nearly parallel to the plane Z = const are correctly refused.
        prop_assume!(!matches!(back, Err(GeometryError::RayParallelToPlane { .. })));
        let back = back.unwrap();
        let dist = (cfg.point - cfg.centre).norm();
        prop_assert!((back - cfg.point).norm() < 1e-9 * dist.max(1.0) / (cfg.point - cfg.centre).normalize().z.abs().max(1e-3));
        // The ray passes through the point.
        let ray = photo_ray(&cfg.io, &r, &cfg.centre, &xy);
        let t = (cfg.point - ray.origin).dot(&ray.direction);
        prop_assert!(t > 0.0);
        prop_assert!((ray.at(t) - cfg.point).norm() < 1e-9 * dist);
    }

    #[test]
    fn distort_inverts_undistort(
        x in -25.0..25.0f64,
        y in -25.0..25.0f64,
        k1 in -5e-5..5e-5f64,
        p1 in -2e-5..2e-5f64,
        affine in -2e-3..2e-3f64,
    ) {
        let d = BrownDistortion {
            k1,
            k2: 1e-8,
            k3: -1e-12,
            p1,
            p2: -p1 * 0.5,
            b1: affine,
            b2: -0.5 * affine,
            aspect: 0.7 * affine,
        };
        let xu = Vector2::new(x, y);
        let xd = d.distort(&xu).unwrap();
        prop_assert!((d.undistort(&xd) - xu).norm() <= 1e-12 * (1.0 + xu.norm()));
    }

    #[test]
    fn pixel_and_photo_round_trip(u in 0.0..6000.0f64, v in 0.0..4000.0f64, ps in 0.001..0.02f64) {
        let g = PixelGrid::centred(6000.0, 4000.0, ps).unwrap();
        let uv = Vector2::new(u, v);
        prop_assert!((g.pixel_from_photo(&g.photo_from_pixel(&uv)) - uv).norm() < 1e-9);
    }
}

#[test]
fn project_rejects_point_behind_camera() {
    let io = InteriorOrientation::new(100.0, 0.0, 0.0).unwrap();
    let centre = Vector3::new(0.0, 0.0, 1000.0);
    let vertical = Opk::new(0.0, 0.0, 0.0);
    // Above a camera looking down: behind it.
    let above = Vector3::new(10.0, 0.0, 1500.0);
    assert!(
        matches!(project(&io, &vertical, &centre, &above, None), Err(GeometryError::PointBehindCamera { depth }) if depth > 0.0)
    );
    // In the principal plane (D = 0): no image.
    let level = Vector3::new(10.0, 0.0, 1000.0);
    assert!(matches!(
        project_with_matrix(&io, &vertical.matrix(), &centre, &level),
        Err(GeometryError::PointBehindCamera { .. })
    ));
    // NaN coordinates never become a number.
    let nan = Vector3::new(f64::NAN, 0.0, 0.0);
    assert!(project(&io, &vertical, &centre, &nan, None).is_err());
}

#[test]
fn vertical_photo_projects_by_the_scale() {
    // c = 150 mm at 1500 m: scale 1:10000, x = X / 10 (mm per m).
    let io = InteriorOrientation::new(150.0, 0.0, 0.0).unwrap();
    let xy = project(
        &io,
        &Opk::new(0.0, 0.0, 0.0),
        &Vector3::new(0.0, 0.0, 1500.0),
        &Vector3::new(300.0, -200.0, 0.0),
        None,
    )
    .unwrap();
    assert!((xy - Vector2::new(30.0, -20.0)).norm() < 1e-12);
    // kappa = 90°: the photo x axis points along object Y.
    let xy = project(
        &io,
        &Opk::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        &Vector3::new(0.0, 0.0, 1500.0),
        &Vector3::new(0.0, 300.0, 0.0),
        None,
    )
    .unwrap();
    assert!((xy - Vector2::new(30.0, 0.0)).norm() < 1e-12);
}

#[test]
fn object_from_photo_rejects_parallel_and_backward_rays() {
    let io = InteriorOrientation::new(100.0, 0.0, 0.0).unwrap();
    let centre = Vector3::new(0.0, 0.0, 100.0);
    // Horizontal camera (omega = 90°) looking along +Y; principal ray parallel to Z planes.
    let r = Opk::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0).matrix();
    assert!(matches!(
        object_from_photo_at_z(&io, &r, &centre, &Vector2::new(0.0, 0.0), 0.0),
        Err(GeometryError::RayParallelToPlane { .. })
    ));
    // Vertical camera looking down cannot see the plane above it.
    let down = Opk::new(0.0, 0.0, 0.0).matrix();
    assert!(matches!(
        object_from_photo_at_z(&io, &down, &centre, &Vector2::new(1.0, 2.0), 200.0),
        Err(GeometryError::IntersectionBehindCamera { .. })
    ));
    assert!(matches!(
        object_from_photo_at_z(&io, &down, &centre, &Vector2::new(1.0, 2.0), f64::INFINITY),
        Err(GeometryError::NonFinite { .. })
    ));
}

#[test]
fn interior_orientation_rejects_bad_values() {
    assert!(matches!(
        InteriorOrientation::new(0.0, 0.0, 0.0),
        Err(GeometryError::InvalidPrincipalDistance { .. })
    ));
    assert!(matches!(
        InteriorOrientation::new(-150.0, 0.0, 0.0),
        Err(GeometryError::InvalidPrincipalDistance { .. })
    ));
    assert!(matches!(
        InteriorOrientation::new(f64::NAN, 0.0, 0.0),
        Err(GeometryError::InvalidPrincipalDistance { .. })
    ));
    assert!(matches!(
        InteriorOrientation::new(150.0, f64::INFINITY, 0.0),
        Err(GeometryError::NonFinite { .. })
    ));
    let bad = BrownDistortion {
        k1: f64::NAN,
        ..BrownDistortion::none()
    };
    assert!(matches!(
        InteriorOrientation::with_distortion(150.0, 0.0, 0.0, bad),
        Err(GeometryError::NonFinite { .. })
    ));
    for bad in [
        BrownDistortion {
            aspect: -1.0,
            ..BrownDistortion::none()
        },
        BrownDistortion {
            b1: 0.6,
            ..BrownDistortion::none()
        },
        BrownDistortion {
            b2: f64::INFINITY,
            ..BrownDistortion::none()
        },
    ] {
        assert!(
            matches!(
                InteriorOrientation::with_distortion(150.0, 0.0, 0.0, bad),
                Err(GeometryError::OutOfRange { .. } | GeometryError::NonFinite { .. })
            ),
            "{bad:?}"
        );
    }
    assert!(matches!(
        PixelGrid::centred(100.0, 100.0, 0.0),
        Err(GeometryError::InvalidPixelSize { .. })
    ));
}

#[test]
fn distortion_beyond_the_fold_radius_is_an_error() {
    // k1 < 0: x_u = x_d (1 + k1 r²) peaks at r = 1/sqrt(−3 k1) ≈ 57.7 mm
    // (x_u ≈ 38.5 mm); larger ideal radii have no distorted preimage.
    let d = BrownDistortion {
        k1: -1e-4,
        ..BrownDistortion::none()
    };
    assert!(matches!(
        d.distort(&Vector2::new(45.0, 0.0)),
        Err(GeometryError::DistortionNotInvertible { .. })
    ));
    assert!(d.distort(&Vector2::new(30.0, 0.0)).is_ok());
}

/// The principal point is its own image under any distortion: `distort`
/// refused it (the "correction smaller than the point" test compared 0 < 0),
/// and with it every projection of a point on the optical axis.
#[test]
fn the_principal_point_is_its_own_distorted_image() {
    let d = BrownDistortion {
        k1: 2e-4,
        k2: -3e-7,
        p1: 1e-5,
        p2: -2e-5,
        ..BrownDistortion::none()
    };
    assert_eq!(d.distort(&Vector2::new(0.0, 0.0)).unwrap(), Vector2::new(0.0, 0.0));
    assert_eq!(d.distort(&Vector2::new(0.0, -0.0)).unwrap().norm(), 0.0);
    // A point on the optical axis images at the principal point.
    let io = colinear_geometry::InteriorOrientation::with_distortion(150.0, 0.01, -0.02, d).unwrap();
    let (xy, _) = colinear_geometry::photo_from_photo_space(&io, &nalgebra::Vector3::new(0.0, 0.0, -900.0)).unwrap();
    assert_eq!(xy, Vector2::new(0.01, -0.02));
}

#[test]
fn pixel_grid_centre_and_corner_convention() {
    // 4000 × 3000 px of 5 µm: the image centre is photo (0, 0), the top-left
    // corner is (−10, +7.5) mm, and pixel (0, 0)'s centre is half a pixel in.
    let g = PixelGrid::centred(4000.0, 3000.0, 0.005).unwrap();
    assert_eq!(
        g.photo_from_pixel(&Vector2::new(2000.0, 1500.0)),
        Vector2::new(0.0, 0.0)
    );
    assert_eq!(g.photo_from_pixel(&Vector2::new(0.0, 0.0)), Vector2::new(-10.0, 7.5));
    let c = g.photo_from_pixel(&Vector2::new(0.5, 0.5));
    assert!((c - Vector2::new(-9.9975, 7.4975)).norm() < 1e-12);
}

#[test]
fn angle_units_convert_at_the_edges() {
    assert!((AngleUnit::Deg.to_rad(180.0) - std::f64::consts::PI).abs() < 1e-15);
    assert!((AngleUnit::Gon.from_rad(std::f64::consts::PI) - 200.0).abs() < 1e-12);
    assert_eq!(AngleUnit::Rad.to_rad(0.25), 0.25);
    assert_eq!("gon".parse::<AngleUnit>().unwrap(), AngleUnit::Gon);
    // #19: one spelling per unit, everywhere; the rest is refused.
    for other in ["GON", " degrees ", "degree", "°", "rad ", "grad", "gons", "mil", ""] {
        assert!(
            matches!(other.parse::<AngleUnit>(), Err(GeometryError::UnknownAngleUnit(s)) if s == other),
            "{other:?}"
        );
    }
    for other in ["quat", "OPK", "rodrigues", "omega-phi-kappa"] {
        assert!(other.parse::<colinear_geometry::RotationKind>().is_err(), "{other:?}");
    }
}

/// docs/conventions.md: BAL's camera (P = R_bal X + t, p = −P/P.z, x = f p)
/// is the photo frame, R_bal = Rᵀ, t = −Rᵀ X0, f = c; OpenCV's camera
/// (z forward, y down) has R_cv = diag(1, −1, −1) Rᵀ and image y = −photo y.
#[test]
fn bal_and_opencv_conventions_relate_as_documented() {
    let io = InteriorOrientation::new(50.0, 0.0, 0.0).unwrap();
    let opk = Opk::new(0.2, -0.3, 1.1);
    let centre = Vector3::new(10.0, -4.0, 30.0);
    let r = opk.matrix();
    let target = centre + r * Vector3::new(3.0, -2.0, -50.0) * 0.4;
    let xy = project(&io, &opk, &centre, &target, None).unwrap();

    let r_bal = r.transpose();
    let t_bal = -(r_bal * centre);
    let p = r_bal * target + t_bal;
    let bal = Vector2::new(-p.x / p.z, -p.y / p.z) * io.c;
    assert!((bal - xy).norm() < 1e-12);

    let flip = colinear_geometry::Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let r_cv = flip * r.transpose();
    let p = r_cv * (target - centre);
    assert!(p.z > 0.0, "OpenCV: in front means z > 0");
    let cv = Vector2::new(p.x / p.z, p.y / p.z) * io.c;
    assert!((cv - Vector2::new(xy.x, -xy.y)).norm() < 1e-12);
}
