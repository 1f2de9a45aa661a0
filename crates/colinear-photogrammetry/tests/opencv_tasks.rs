//! #16: the OpenCV camera in the single-photo tasks: resection (with and
//! without its fx, fy, cx, cy unknown), intersection (the fixed-size path
//! against the general engine) and monoplotting, from pixels with OpenCV's
//! origin and the sigma in pixels.
#![allow(clippy::unwrap_used)]

use colinear_geometry::{CameraModel, OpenCvCamera, Opk, Rotation, RotationMatrix, Vector2, Vector3};
use colinear_photogrammetry::synthetic::Rng;
use colinear_photogrammetry::tasks::{
    intersect, intersect_general, monoplot, resect, resect_exterior_batch, IntersectionRay, MonoplotSurface,
    ResectionInput, ResectionOptions, TaskError,
};
use colinear_photogrammetry::ExteriorOrientation;

/// A 2000 × 1520 px camera with every kind of term OpenCV calibrates.
fn camera() -> OpenCvCamera {
    let mut v = OpenCvCamera::pinhole(2400.0, 2395.0, 1000.5, 760.2).unwrap().values();
    // k1, k2, k3, p1, p2.
    (v[5], v[6], v[7], v[11], v[12]) = (-0.12, 0.05, -0.01, 4e-4, -3e-4);
    OpenCvCamera::from_values(&v).unwrap()
}

fn eo(opk: Opk, c: Vector3) -> ExteriorOrientation {
    ExteriorOrientation {
        centre_in_object: c,
        object_from_photo: RotationMatrix::new(opk.matrix()).unwrap(),
    }
}

/// The photo at 60 m over a field of 24 × 16 m with 10 m of relief.
fn photo() -> ExteriorOrientation {
    eo(Opk::new(0.04, -0.05, 0.4), Vector3::new(1.0, -1.0, 60.0))
}

fn field(n: usize, seed: u64) -> Vec<Vector3> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| Vector3::new(rng.range(-12.0, 12.0), rng.range(-8.0, 8.0), rng.range(0.0, 10.0)))
        .collect()
}

/// The pixels of `points` in `e`, with noise of `sigma` px.
fn pixels(cam: &CameraModel, e: &ExteriorOrientation, points: &[Vector3], sigma: f64, seed: u64) -> Vec<Vector2<f64>> {
    let mut rng = Rng::new(seed);
    let rt = e.object_from_photo.as_matrix().transpose();
    points
        .iter()
        .map(|x| {
            let uv = cam.project_photo_space(&(rt * (x - e.centre_in_object))).unwrap();
            assert!(uv.x > 0.0 && uv.x < 2000.0 && uv.y > 0.0 && uv.y < 1520.0, "{uv}");
            uv + Vector2::new(rng.normal(), rng.normal()) * sigma
        })
        .collect()
}

#[test]
fn an_opencv_camera_is_resected_from_pixels_with_the_sigma_in_pixels() {
    let cam = CameraModel::from(camera());
    let truth = photo();
    let points = field(30, 3);
    let uv = pixels(&cam, &truth, &points, 0.3, 4);
    let opts = ResectionOptions {
        sigma: 0.3,
        ..Default::default()
    };
    let r = resect(&cam, &points, &uv, &opts).unwrap();
    let p = &r.adjustment.photos[0];
    for k in 0..3 {
        let sd = p.covariance[(k, k)].sqrt();
        let z = (r.eo.centre_in_object[k] - truth.centre_in_object[k]) / sd;
        assert!(z.abs() < 4.0, "centre {k}: {z} σ");
    }
    // The residuals are pixels, at the noise: σ0 near 1 (r = 54).
    let s0 = r.adjustment.summary.sigma0.unwrap();
    assert!((0.6..1.5).contains(&s0), "σ0 {s0}");
    let vmax = r.adjustment.observations.iter().map(|o| o.v.norm()).fold(0.0, f64::max);
    assert!(vmax < 5.0 * 0.3, "{vmax} px");
    assert_eq!(r.camera, cam, "the camera is held");
}

#[test]
fn an_opencv_camera_s_focal_lengths_and_principal_point_are_resected_too() {
    let cam = CameraModel::from(camera());
    let truth = photo();
    let points = field(40, 5);
    let uv = pixels(&cam, &truth, &points, 0.3, 6);
    // Started 4 % off in focal length and 10 px off in the principal point.
    let mut start = camera();
    (start.fx, start.fy, start.cx, start.cy) = (2300.0, 2300.0, 990.0, 770.0);
    let opts = ResectionOptions {
        sigma: 0.3,
        estimate_io: true,
        ..Default::default()
    };
    let r = resect(&start.into(), &points, &uv, &opts).unwrap();
    assert_eq!(r.adjustment.summary.unknowns, 10);
    let (got, want) = (r.camera.values(), cam.values());
    let cov = &r.adjustment.cameras[0].covariance;
    for (k, name) in ["fx", "fy", "cx", "cy"].iter().enumerate() {
        let z = (got[k] - want[k]) / cov[(k, k)].sqrt();
        assert!(z.abs() < 4.0, "{name}: {} against {} ({z} σ)", got[k], want[k]);
    }
    // The distortion is held as given.
    assert_eq!(got[5..], want[5..]);
}

#[test]
fn opencv_rays_intersect_alike_on_the_fixed_size_path_and_the_general_engine() {
    let cam = CameraModel::from(camera());
    let photos = [
        eo(Opk::new(0.02, -0.08, 0.1), Vector3::new(-6.0, 0.0, 60.0)),
        eo(Opk::new(-0.03, 0.07, 0.0), Vector3::new(6.0, 1.0, 62.0)),
        eo(Opk::new(0.04, 0.02, -0.1), Vector3::new(0.0, 2.0, 58.0)),
    ];
    for (k, x) in field(12, 8).iter().enumerate() {
        let rays: Vec<IntersectionRay> = photos
            .iter()
            .enumerate()
            .map(|(i, e)| IntersectionRay {
                camera: cam,
                eo: *e,
                xy: pixels(&cam, e, std::slice::from_ref(x), 0.3, (10 * k + i) as u64)[0],
                sigma: 0.3,
            })
            .collect();
        let fast = intersect(&rays).unwrap();
        let general = intersect_general(&rays).unwrap();
        assert!(
            (fast.point_in_object - general.point_in_object).norm() < 1e-7,
            "point {k}"
        );
        assert!((fast.covariance - general.covariance).norm() < 1e-6 * general.covariance.norm());
        let (a, b) = (fast.sigma0.unwrap(), general.sigma0.unwrap());
        assert!((a - b).abs() < 1e-6 * b, "point {k}: σ0 {a} {b}");
        // And the point, within its covariance.
        for c in 0..3 {
            let z = (fast.point_in_object[c] - x[c]) / fast.covariance[(c, c)].sqrt();
            assert!(z.abs() < 5.0, "point {k} axis {c}: {z} σ");
        }
    }
}

#[test]
fn an_opencv_pixel_is_monoplotted_through_its_undistorted_ray() {
    let cam = CameraModel::from(camera());
    let e = photo();
    for x in field(10, 9) {
        let uv = pixels(&cam, &e, &[x], 0.0, 0)[0];
        let m = monoplot(&cam, &e, &uv, &MonoplotSurface::Height(x.z), 0.3, None).unwrap();
        assert!((m.point_in_object - x).norm() < 1e-6, "{} {x}", m.point_in_object);
        // 0.3 px at 2400 px of focal length and ~55 m: about 7 mm.
        let s = m.covariance[(0, 0)].sqrt();
        assert!(s > 1e-3 && s < 3e-2, "{s}");
    }
}

#[test]
fn the_fixed_size_resection_names_the_camera_it_does_not_take() {
    let cam = CameraModel::from(camera());
    let points = field(10, 11);
    let uv = pixels(&cam, &photo(), &points, 0.0, 0);
    let input = ResectionInput {
        camera: &cam,
        points: &points,
        xy: &uv,
    };
    let r = resect_exterior_batch(&[input], 0.3);
    assert!(
        matches!(&r[0], Err(TaskError::PhotogrammetricOnly { model: "opencv", .. })),
        "{:?}",
        r[0].as_ref().err()
    );
}
