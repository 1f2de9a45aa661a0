//! The CRS path against an independent model: a spherical earth with
//! geographic coordinates (longitude, latitude in degrees, height), whose
//! formulas are written here and nowhere in colinear. PROJ itself is tested
//! from Python (bindings/python/tests/test_crs.py), where pyproj is.
#![allow(clippy::unwrap_used)]

use colinear_formats::crs::{
    adjustment_in_crs_with, local_project, local_project_with, CrsDescription, CrsError, Proj,
};
use colinear_formats::{Project, ProjectSettings};
use colinear_geometry::{AngleUnit, RotationKind, RotationMatrix, Vector3};
use colinear_photogrammetry::adjust::{adjust, AdjustmentSettings, ResidualFrame};
use colinear_photogrammetry::synthetic::{aerial, AerialConfig};
use colinear_photogrammetry::{ExteriorOrientation, ImageBlock, OrientationPrior, OrientationState, PointRole, Sigma3};
use nalgebra::Matrix3;

const R: f64 = 6_371_000.0;

/// Earth-centred coordinates of (lon°, lat°, h).
fn ecef(p: &Vector3) -> Vector3 {
    let (l, f) = (p.x.to_radians(), p.y.to_radians());
    (R + p.z) * Vector3::new(f.cos() * l.cos(), f.cos() * l.sin(), f.sin())
}

fn geographic(x: &Vector3) -> Vector3 {
    let rho = x.x.hypot(x.y);
    Vector3::new(x.y.atan2(x.x).to_degrees(), x.z.atan2(rho).to_degrees(), x.norm() - R)
}

/// Rows: east, north, up at (lon°, lat°).
fn enu(p: &Vector3) -> Matrix3<f64> {
    let (l, f) = (p.x.to_radians(), p.y.to_radians());
    Matrix3::new(
        -l.sin(),
        l.cos(),
        0.0,
        -f.sin() * l.cos(),
        -f.sin() * l.sin(),
        f.cos(),
        f.cos() * l.cos(),
        f.cos() * l.sin(),
        f.sin(),
    )
}

fn local_of(origin: &Vector3, p: &Vector3) -> Vector3 {
    enu(origin) * (ecef(p) - ecef(origin))
}

fn crs_of(origin: &Vector3, v: &Vector3) -> Vector3 {
    geographic(&(ecef(origin) + enu(origin).transpose() * v))
}

/// ∂(lon°, lat°, h)/∂local, analytically.
fn jacobian(origin: &Vector3, v: &Vector3) -> Matrix3<f64> {
    let x = ecef(&crs_of(origin, v));
    let (r2, rho2) = (x.norm_squared(), x.x * x.x + x.y * x.y);
    let (r, rho) = (r2.sqrt(), rho2.sqrt());
    let d = 180.0 / std::f64::consts::PI;
    let g = Matrix3::new(
        -x.y / rho2 * d,
        x.x / rho2 * d,
        0.0,
        -x.z * x.x / (r2 * rho) * d,
        -x.z * x.y / (r2 * rho) * d,
        rho / r2 * d,
        x.x / r,
        x.y / r,
        x.z / r,
    );
    g * enu(origin).transpose()
}

struct Sphere;

impl Proj for Sphere {
    fn local_from_crs(&self, _: &str, origin: [f64; 3], points: &[[f64; 3]]) -> Result<Vec<[f64; 3]>, String> {
        let o = Vector3::from(origin);
        Ok(points.iter().map(|p| local_of(&o, &Vector3::from(*p)).into()).collect())
    }
    fn crs_from_local(&self, _: &str, origin: [f64; 3], points: &[[f64; 3]]) -> Result<Vec<[f64; 3]>, String> {
        let o = Vector3::from(origin);
        Ok(points.iter().map(|p| crs_of(&o, &Vector3::from(*p)).into()).collect())
    }
    fn describe(&self, crs: &str, origin: [f64; 3]) -> Result<CrsDescription, String> {
        Ok(CrsDescription {
            name: format!("sphere {crs}"),
            geodetic: [origin[1], origin[0], origin[2]],
            geographic: true,
        })
    }
}

/// Metres between two geographic points.
fn metres(a: &Vector3, b: &Vector3) -> f64 {
    (ecef(a) - ecef(b)).norm()
}

/// The truth's frame: a topocentric frame at 11° E, 48° N, 500 m.
fn truth_origin() -> Vector3 {
    Vector3::new(11.0, 48.0, 500.0)
}

/// A photo's true centre and object_from_photo in the CRS.
type TruePhoto = (Vector3, Matrix3<f64>);

/// A synthetic aerial block moved into the sphere's geographic CRS:
/// coordinates by the sphere, rotations relative to east, north, up at
/// each photo. Returns the project and the truth in the CRS (points and
/// object_from_photo).
fn block_in_crs(cfg: &AerialConfig, seed: u64) -> (Project, Vec<Vector3>, Vec<TruePhoto>) {
    let s = aerial(cfg, seed);
    let o = truth_origin();
    let to_crs = |v: &Vector3| crs_of(&o, v);
    // R_crs = R_crs_from_local · R_local with R_crs_from_local = ENU(p) · ENU(o)ᵀ.
    let turn = |c: &Vector3, r: &Matrix3<f64>| enu(&to_crs(c)) * enu(&o).transpose() * r;
    let mut b = ImageBlock::new();
    s.block.cameras().iter().for_each(|c| b.add_camera(c.clone()).unwrap());
    for p in s.block.photos() {
        let mut p = p.clone();
        p.orientation = p.orientation.map(|st| {
            let e = st.orientation();
            OrientationState::Approximate(ExteriorOrientation {
                centre_in_object: to_crs(&e.centre_in_object),
                object_from_photo: RotationMatrix::new(turn(&e.centre_in_object, e.object_from_photo.as_matrix()))
                    .unwrap(),
            })
        });
        b.add_photo(p).unwrap();
    }
    for p in s.block.points() {
        let mut p = p.clone();
        p.point_in_object = p.point_in_object.map(|x| to_crs(&x));
        b.add_point(p).unwrap();
    }
    s.block
        .observations()
        .iter()
        .for_each(|x| b.add_observation(x.clone()).unwrap());
    let points = s.truth.points.iter().map(to_crs).collect();
    let photos = s
        .truth
        .photos
        .iter()
        .map(|e| {
            (
                to_crs(&e.centre_in_object),
                turn(&e.centre_in_object, e.object_from_photo.as_matrix()),
            )
        })
        .collect();
    let project = Project {
        path: "sphere.toml".into(),
        settings: ProjectSettings {
            angle_unit: AngleUnit::Rad,
            rotation: RotationKind::Opk,
            photo_sigma: Some(cfg.sigma),
            residual_frame: ResidualFrame::Measured,
            crs: Some("SPHERE:GEOGRAPHIC".into()),
        },
        block: b,
        frame: None,
    };
    (project, points, photos)
}

fn settings() -> AdjustmentSettings {
    AdjustmentSettings {
        photo_sigma: Some(0.005),
        ..AdjustmentSettings::default()
    }
}

#[test]
fn a_block_in_geographic_coordinates_adjusts_to_its_truth() {
    let cfg = AerialConfig {
        strips: 3,
        photos_per_strip: 6,
        noise: 0.0,
        check_points: true,
        ..AerialConfig::default()
    };
    let (project, truth_points, truth_photos) = block_in_crs(&cfg, 3);
    let local = local_project_with(&project, &Sphere).unwrap().unwrap();
    let frame = local.frame.clone().unwrap();
    assert_eq!(frame.name, "sphere SPHERE:GEOGRAPHIC");
    let mut a = adjust(&local.block, &settings()).unwrap();
    assert!(
        a.summary.sigma0.unwrap() < 1e-6,
        "noise-free: σ0 {:?}",
        a.summary.sigma0
    );
    adjustment_in_crs_with(&local, &mut a, &Sphere).unwrap();
    for (p, t) in a.points.iter().zip(&truth_points) {
        let d = metres(&p.point_in_object, t);
        assert!(d < 1e-5, "point {}: {d} m from the truth", p.id);
    }
    for (p, (c, r)) in a.photos.iter().zip(&truth_photos) {
        assert!(metres(&p.centre_in_object, c) < 1e-5, "photo {}", p.id);
        let back = RotationKind::Opk
            .matrix_from_params(&p.rotation, AngleUnit::Rad)
            .unwrap();
        let d = (back - r).amax();
        assert!(d < 1e-9, "photo {}: rotation differs by {d}", p.id);
    }
    // Check points: their differences are in the CRS (degrees, metres).
    let checks: Vec<_> = a.points.iter().filter(|p| p.role == PointRole::Check).collect();
    assert!(!checks.is_empty());
    for p in checks {
        let d = p.check_difference.unwrap();
        assert!(
            d.x.abs() < 1e-9 && d.y.abs() < 1e-9 && d.z.abs() < 1e-5,
            "point {}: {d}",
            p.id
        );
    }
}

/// A 3-km block on the sphere bends by 0.7 m: taking the geographic
/// coordinates' local tangent plane at each photo instead (rotations not
/// turned) is a different, wrong model, and the adjustment says so.
#[test]
fn rotations_not_turned_into_the_local_frame_do_not_fit() {
    let cfg = AerialConfig {
        noise: 0.0,
        ..AerialConfig::default()
    };
    let (project, _, _) = block_in_crs(&cfg, 5);
    let local = local_project_with(&project, &Sphere).unwrap().unwrap();
    let good = adjust(&local.block, &settings()).unwrap();
    // Control, and known orientations relative to the CRS axes, as if the
    // local frame had them: the origin's axes everywhere.
    let mut b = ImageBlock::new();
    local
        .block
        .cameras()
        .iter()
        .for_each(|c| b.add_camera(c.clone()).unwrap());
    for (p, q) in local.block.photos().iter().zip(project.block.photos()) {
        let mut p = p.clone();
        let e = *p.orientation.unwrap().orientation();
        p.orientation = Some(OrientationState::Known(ExteriorOrientation {
            object_from_photo: q.orientation.unwrap().orientation().object_from_photo,
            ..e
        }));
        b.add_photo(p).unwrap();
    }
    local
        .block
        .points()
        .iter()
        .for_each(|p| b.add_point(p.clone()).unwrap());
    local
        .block
        .observations()
        .iter()
        .for_each(|o| b.add_observation(o.clone()).unwrap());
    let wrong = adjust(&b, &settings()).unwrap();
    assert!(good.summary.sigma0.unwrap() < 1e-6);
    assert!(wrong.summary.sigma0.unwrap() > 10.0, "σ0 {:?}", wrong.summary.sigma0);
}

#[test]
fn jacobians_and_covariances_match_the_sphere() {
    let cfg = AerialConfig {
        noise: 1.0,
        control_sigma: None,
        ..AerialConfig::default()
    };
    let (project, _, _) = block_in_crs(&cfg, 9);
    let local = local_project_with(&project, &Sphere).unwrap().unwrap();
    let frame = local.frame.clone().unwrap();
    let probes = [
        Vector3::zeros(),
        Vector3::new(2500.0, -1800.0, 1500.0),
        Vector3::new(-9e3, 7e3, 40.0),
    ];
    let numeric = frame.jacobians(&Sphere, &probes, &|i| format!("probe {i}")).unwrap();
    for (p, j) in probes.iter().zip(&numeric) {
        let exact = jacobian(&frame.origin_in_crs, p);
        let rel = (j - exact).amax() / exact.amax();
        assert!(rel < 1e-8, "at {p}: relative error {rel}");
    }
    let before = adjust(&local.block, &settings()).unwrap();
    let mut after = adjust(&local.block, &settings()).unwrap();
    adjustment_in_crs_with(&local, &mut after, &Sphere).unwrap();
    for (b, a) in before.points.iter().zip(&after.points) {
        let j = jacobian(&frame.origin_in_crs, &b.point_in_object);
        let cb: Matrix3<f64> = b.covariance.fixed_view::<3, 3>(0, 0).into();
        let ca: Matrix3<f64> = a.covariance.fixed_view::<3, 3>(0, 0).into();
        let expected = j * cb * j.transpose();
        assert!(
            (ca - expected).amax() <= 1e-7 * expected.amax() + 1e-30,
            "point {}",
            b.id
        );
    }
    for (b, a) in before.photos.iter().zip(&after.photos) {
        let j = jacobian(&frame.origin_in_crs, &b.centre_in_object);
        let cb: Matrix3<f64> = b.covariance.fixed_view::<3, 3>(0, 0).into();
        let ca: Matrix3<f64> = a.covariance.fixed_view::<3, 3>(0, 0).into();
        assert!(
            (ca - j * cb * j.transpose()).amax() <= 1e-7 * ca.amax(),
            "photo {}",
            b.id
        );
        // The angles turn by well under a milliradian on 3 km: their
        // standard deviations hardly change, but do change.
        for k in 3..6 {
            let (sb, sa) = (b.covariance[(k, k)].sqrt(), a.covariance[(k, k)].sqrt());
            assert!((sa - sb).abs() < 0.01 * sb, "photo {}: σ {sb} → {sa}", b.id);
        }
    }
}

#[test]
fn weighted_control_and_gnss_in_the_crs_get_full_covariances_locally() {
    let cfg = AerialConfig {
        noise: 0.0,
        ..AerialConfig::default()
    };
    let (mut project, _, truth_photos) = block_in_crs(&cfg, 2);
    // σ of 2 cm east and north, 5 cm up, in degrees and metres.
    let lat = truth_origin().y.to_radians();
    let s = Vector3::new((0.02 / (R * lat.cos())).to_degrees(), (0.02 / R).to_degrees(), 0.05);
    let mut b = ImageBlock::new();
    project
        .block
        .cameras()
        .iter()
        .for_each(|c| b.add_camera(c.clone()).unwrap());
    for (p, (c, r)) in project.block.photos().iter().zip(&truth_photos) {
        let mut p = p.clone();
        let c = *c;
        // IMU angles relative to east, north, up at the photo.
        let a = RotationKind::Opk.params_from_matrix(r, AngleUnit::Rad).unwrap();
        p.prior = Some(OrientationPrior {
            centre: Some((c, Sigma3::axes(s))),
            angles: Some(([a[0], a[1], a[2]], Sigma3::axes(Vector3::new(1e-4, 1e-4, 2e-4)))),
        });
        b.add_photo(p).unwrap();
    }
    for p in project.block.points() {
        let mut p = p.clone();
        if p.role == PointRole::Control {
            p.sigma = Some(Sigma3::axes(s));
        }
        b.add_point(p).unwrap();
    }
    project
        .block
        .observations()
        .iter()
        .for_each(|o| b.add_observation(o.clone()).unwrap());
    project.block = b;
    let local = local_project_with(&project, &Sphere).unwrap().unwrap();
    let frame = local.frame.as_ref().unwrap();
    for p in local.block.points().iter().filter(|p| p.sigma.is_some()) {
        let c = p.sigma.unwrap().matrix();
        let j = jacobian(&frame.origin_in_crs, &p.point_in_object.unwrap());
        let back = j * c * j.transpose();
        let given = Matrix3::from_diagonal(&s.component_mul(&s));
        assert!((back - given).amax() < 1e-8 * given.amax(), "point {}", p.id);
        // 2 cm and 5 cm tilted by the curvature: correlated, and still 2 cm east.
        assert!(!p.sigma.unwrap().is_diagonal());
        assert!(
            (c[(0, 0)].sqrt() - 0.02).abs() < 1e-4,
            "point {}: σE {}",
            p.id,
            c[(0, 0)].sqrt()
        );
    }
    let gnss = local.block.photos()[0].prior.unwrap().centre.unwrap().1;
    assert!(!gnss.is_diagonal());
    let imu = local.block.photos()[0].prior.unwrap().angles.unwrap().1.axis_sigmas();
    assert!((imu - Vector3::new(1e-4, 1e-4, 2e-4)).amax() < 1e-6, "IMU σ {imu}");
    let a = adjust(&local.block, &settings()).unwrap();
    assert!(a.summary.sigma0.unwrap() < 1e-6, "{:?}", a.summary.sigma0);
}

#[test]
fn what_the_local_frame_cannot_hold_is_refused_by_name() {
    let (mut project, _, _) = block_in_crs(&AerialConfig::default(), 1);
    // No PROJ registered in this test binary.
    assert!(matches!(local_project(&project), Err(CrsError::NoProj { .. })));
    let mut b = ImageBlock::new();
    project
        .block
        .cameras()
        .iter()
        .for_each(|c| b.add_camera(c.clone()).unwrap());
    for (i, p) in project.block.photos().iter().enumerate() {
        let mut p = p.clone();
        if i == 2 {
            p.fixed = vec!["Z0".into()];
        }
        b.add_photo(p).unwrap();
    }
    project
        .block
        .points()
        .iter()
        .for_each(|p| b.add_point(p.clone()).unwrap());
    project.block = b;
    let e = local_project_with(&project, &Sphere).unwrap_err();
    assert!(matches!(&e, CrsError::FixedComponents { photo, .. } if photo.0 == project.block.photos()[2].id.0));
    assert!(e.to_string().contains("Z0"), "{e}");
    // Without a CRS nothing changes.
    project.settings.crs = None;
    assert!(local_project_with(&project, &Sphere).unwrap().is_none());
}
