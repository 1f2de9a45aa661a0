//! The OpenCV camera in the adjustment: a planar-target calibration, as
//! `cv2.calibrateCamera` is used, from photos without approximations.
#![allow(clippy::unwrap_used)]

use colinear_photogrammetry::adjust::{adjust, AdjustmentSettings};
use colinear_photogrammetry::synthetic::{planar_target, PlanarTargetConfig};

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
