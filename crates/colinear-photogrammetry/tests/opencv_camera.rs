//! The OpenCV camera in the adjustment: a planar-target calibration, as
//! `cv2.calibrateCamera` is used, from photos without approximations.
#![allow(clippy::unwrap_used)]

use colinear_geometry::{AngleAxis, CameraModel, Rotation, Vector3};
use colinear_photogrammetry::adjust::{adjust, AdjustmentSettings};
use colinear_photogrammetry::camera_convert::ImageFormat;
use colinear_photogrammetry::synthetic::{planar_target, PlanarTargetConfig};
use colinear_photogrammetry::tasks::calibrate::{
    calibrate, CalibratedModel, CalibrationSettings, Mark, OPENCV_DEFAULT_ESTIMATE, PHOTOGRAMMETRIC_DEFAULT_ESTIMATE,
};
use colinear_photogrammetry::tasks::TaskError;
use colinear_photogrammetry::PointId;

#[test]
fn a_planar_target_calibrates_an_opencv_camera_within_its_standard_deviations() {
    let cfg = PlanarTargetConfig::default();
    let (s, truth) = planar_target(&cfg, 7).unwrap();
    assert_eq!(s.block.photos().len(), cfg.views);
    let a = adjust(&s.block, &AdjustmentSettings::default()).unwrap();
    let cam = &a.cameras[0];
    let truth = truth.values();
    let names = cam.model.parameter_names();
    let mut estimated = 0;
    for (i, n) in names.iter().enumerate() {
        if !cam.estimated[i] {
            assert_eq!(cam.values[i], truth[i], "{n} is fixed");
            continue;
        }
        estimated += 1;
        let sd = cam.covariance[(i, i)].sqrt();
        let z = (cam.values[i] - truth[i]) / sd;
        assert!(
            sd > 0.0 && z.abs() < 4.0,
            "{n}: {} against {}, σ {sd:e}",
            cam.values[i],
            truth[i]
        );
    }
    assert_eq!(estimated, cfg.estimate.len());
    // The marks' sigma is the noise's: σ0 near 1 (r ≈ 1250).
    let s0 = a.summary.sigma0.unwrap();
    assert!((s0 - 1.0).abs() < 0.1, "σ0 {s0}");
    // The views' orientations are recovered (millimetres at 0.5 m).
    for (p, t) in a.photos.iter().zip(&s.truth.photos) {
        assert!((p.centre_in_object - t.centre_in_object).norm() < 2e-3, "{}", p.id);
    }
}

fn target_and_marks(block: &colinear_photogrammetry::ImageBlock) -> (Vec<(PointId, Vector3)>, Vec<Mark>) {
    let target = block
        .points()
        .iter()
        .map(|p| (p.id.clone(), p.point_in_object.unwrap()))
        .collect();
    let marks = block
        .observations()
        .iter()
        .map(|o| Mark {
            photo: o.photo.clone(),
            point: o.point.clone(),
            uv: o.xy_in_photo,
            sigma: None,
        })
        .collect();
    (target, marks)
}

#[test]
fn calibrate_starts_from_zhang_and_reports_opencv_s_terms() {
    let cfg = PlanarTargetConfig::default();
    let (s, truth) = planar_target(&cfg, 11).unwrap();
    let (target, marks) = target_and_marks(&s.block);
    let settings = CalibrationSettings {
        sigma_px: cfg.sigma_px,
        ..CalibrationSettings::default()
    };
    let c = calibrate(&target, &marks, &settings).unwrap();
    // Zhang's closed form, distortion ignored, is within a few per cent.
    let CameraModel::OpenCv(start) = c.start else {
        panic!("{:?}", c.start)
    };
    assert!((start.fx / truth.fx - 1.0).abs() < 0.05, "{start:?}");
    assert!((start.cx - truth.cx).abs() < 40.0, "{start:?}");
    assert_eq!(c.camera, CameraModel::OpenCv(c.opencv));
    assert_eq!(c.opencv_residual_px, 0.0);
    // The adjusted camera: OpenCV's default unknowns, each within 4 σ.
    let cam = &c.adjustment.cameras[0];
    let names = cam.model.parameter_names();
    let tv = truth.values();
    for (i, n) in names.iter().enumerate() {
        let free = OPENCV_DEFAULT_ESTIMATE.contains(n);
        assert_eq!(cam.estimated[i], free, "{n}");
        if free {
            let z = (cam.values[i] - tv[i]) / cam.covariance[(i, i)].sqrt();
            assert!(z.abs() < 4.0, "{n}: {} against {} (z = {z})", cam.values[i], tv[i]);
        }
    }
    assert_eq!(c.camera.values(), cam.values);
    // RMS over the marks: √2 σ √(r/n) for noise of σ per coordinate.
    let n = marks.len() as f64;
    let expected = cfg.sigma_px * 2f64.sqrt() * ((2.0 * n - c.adjustment.summary.unknowns as f64) / (2.0 * n)).sqrt();
    assert!(
        (c.rms_px / expected - 1.0).abs() < 0.1,
        "rms {} against {expected}",
        c.rms_px
    );
    // rvec, tvec map the target into OpenCV's camera frame: the projected
    // target equals the adjusted observations.
    for v in &c.views {
        let r = AngleAxis::from_vector(v.rvec).matrix();
        for o in c.adjustment.observations.iter().filter(|o| o.photo == v.photo) {
            let x = target.iter().find(|t| t.0 == o.point).unwrap().1;
            let (uv, _) = c.opencv.project(&(r * x + v.tvec)).unwrap();
            assert!((uv - (o.xy_in_photo + o.v)).norm() < 1e-6, "{} {}", v.photo, o.point);
        }
    }
}

#[test]
fn calibrate_names_what_is_wrong() {
    let (s, _) = planar_target(&PlanarTargetConfig::default(), 3).unwrap();
    let (mut target, mut marks) = target_and_marks(&s.block);
    let settings = CalibrationSettings::default();
    let bad = CalibrationSettings {
        estimate: vec!["c".into()],
        ..CalibrationSettings::default()
    };
    assert!(matches!(calibrate(&target, &marks, &bad), Err(TaskError::UnknownParameter { name, .. }) if name == "c"));
    marks[5].point = PointId("nowhere".into());
    let e = calibrate(&target, &marks, &settings).unwrap_err().to_string();
    assert!(e.contains("nowhere") && e.contains("view00"), "{e}");
    let (_, m) = target_and_marks(&s.block);
    marks = m;
    let one: Vec<Mark> = marks.iter().filter(|m| m.photo.as_str() == "view00").cloned().collect();
    assert!(matches!(
        calibrate(&target, &one, &settings),
        Err(TaskError::TooFewViews { got: 1, needed: 2 })
    ));
    target[4].1.z = 0.05;
    assert!(matches!(
        calibrate(&target, &marks, &settings),
        Err(TaskError::TargetNotPlanar { .. })
    ));
    target[4].1.z = f64::NAN;
    assert!(matches!(
        calibrate(&target, &marks, &settings),
        Err(TaskError::BadValue { index: 4, .. })
    ));
}

/// The photogrammetric camera calibrated from the same target: Zhang's
/// pinhole relabelled to c, x0, y0 over the format, the marks in photo
/// coordinates. A lens without distortion is the same camera in both
/// descriptions: c = fx·ps and the principal point where the relabelling
/// puts it, within their σ; with distortion the two models differ (forward
/// against correction form) and the conversion reports its residual.
#[test]
fn calibrate_estimates_the_photogrammetric_camera_too() {
    let mut cfg = PlanarTargetConfig::default();
    cfg.camera.k = [0.0; 6];
    cfg.camera.p = [0.0; 2];
    cfg.estimate = vec!["fx", "fy", "cx", "cy"];
    let (s, truth) = planar_target(&cfg, 5).unwrap();
    let (target, marks) = target_and_marks(&s.block);
    let format = ImageFormat {
        width: 1280.0,
        height: 960.0,
        pixel_size: 0.005,
    };
    let settings = CalibrationSettings {
        model: CalibratedModel::Photogrammetric(format),
        estimate: PHOTOGRAMMETRIC_DEFAULT_ESTIMATE.iter().map(|s| s.to_string()).collect(),
        sigma_px: cfg.sigma_px,
        ..CalibrationSettings::default()
    };
    let c = calibrate(&target, &marks, &settings).unwrap();
    let CameraModel::Photogrammetric(io) = c.camera else {
        panic!("{:?}", c.camera)
    };
    let cam = &c.adjustment.cameras[0];
    let sd = |i: usize| cam.covariance[(i, i)].sqrt();
    assert!((io.c - truth.fx * 0.005).abs() < 4.0 * sd(0), "c {} σ {}", io.c, sd(0));
    let x0 = (truth.cx + 0.5 - 640.0) * 0.005;
    let y0 = (480.0 - truth.cy - 0.5) * 0.005;
    assert!(
        (io.x0 - x0).abs() < 4.0 * sd(1) && (io.y0 - y0).abs() < 4.0 * sd(2),
        "{io:?}"
    );
    // σ0 ≈ 1: the sigmas went to millimetres with the pixel size.
    let s0 = c.adjustment.summary.sigma0.unwrap();
    assert!((s0 - 1.0).abs() < 0.1, "σ0 {s0}");
    // RMS in pixels, as OpenCV's.
    assert!((c.rms_px - cfg.sigma_px * 2f64.sqrt()).abs() < 0.05, "rms {}", c.rms_px);
    // In OpenCV's terms: fitted (the distortion estimated from noise is
    // no forward lens exactly; the fit covers the whole format, beyond the
    // marks), the residual said.
    assert!(
        c.opencv_residual_px > 0.0 && c.opencv_residual_px < 1.0,
        "{}",
        c.opencv_residual_px
    );
    assert!(
        (c.opencv.fx - io.c / 0.005).abs() < 2.0,
        "{} {}",
        c.opencv.fx,
        io.c / 0.005
    );
    // A fixed aspect ratio is an opencv camera's.
    let tied = CalibrationSettings {
        fix_aspect_ratio: true,
        ..settings
    };
    assert!(matches!(calibrate(&target, &marks, &tied), Err(TaskError::AspectRatio)));
}

/// #16 item 4: what the network hardly separates is named by the model's
/// parameter names: skew from a flat target in three views; the radial
/// terms k1, k2, k3 of a convergent network (k2 with k1 and with k3 above
/// 0.95, as DBAT reports K2 with K3 at −97.9 % on its network).
#[test]
fn the_findings_name_the_camera_parameters_a_network_hardly_separates() {
    let cfg = PlanarTargetConfig {
        views: 3,
        estimate: vec!["fx", "fy", "cx", "cy", "skew", "k1", "k2", "k3", "p1", "p2"],
        ..PlanarTargetConfig::default()
    };
    let (s, _) = planar_target(&cfg, 2).unwrap();
    let a = adjust(&s.block, &AdjustmentSettings::default()).unwrap();
    let said: Vec<String> = a.check.findings.iter().map(|f| f.to_string()).collect();
    assert!(
        said.iter()
            .any(|f| f.starts_with("camera phone skew and ") && f.contains("correlate")),
        "{said:#?}"
    );
    // c, x0, y0 and k1, k2, k3 of a convergent network.
    let cfg = colinear_photogrammetry::synthetic::ConvergentConfig {
        io: colinear_geometry::InteriorOrientation::with_distortion(
            100.0,
            0.0,
            0.0,
            colinear_geometry::BrownDistortion::brown([-2e-5, 0.0, 0.0, 0.0, 0.0]),
        )
        .unwrap(),
        estimate: [true, true, true, true, true, true, false, false, false, false, false],
        ..Default::default()
    };
    let s = colinear_photogrammetry::synthetic::convergent(&cfg, 4);
    let a = adjust(&s.block, &AdjustmentSettings::default()).unwrap();
    let said: Vec<String> = a.check.findings.iter().map(|f| f.to_string()).collect();
    assert!(
        said.iter().any(|f| f.contains("camera cam k1 and k2 correlate")),
        "{said:#?}"
    );
    assert!(
        said.iter().any(|f| f.contains("camera cam k2 and k3 correlate")),
        "{said:#?}"
    );
}
