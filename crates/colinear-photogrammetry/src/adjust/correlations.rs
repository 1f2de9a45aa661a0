//! High correlations involving the interior orientation: the findings that
//! say a self-calibration cannot separate what it estimates (c from Z0 in
//! a normal-case block over flat ground, x0 from X0 and phi, …). They are
//! warnings: the adjustment is solvable, its estimates of the two unknowns
//! are poorly determined apart.
//!
//! The correlations within one photo's exterior orientation are left out
//! on purpose: omega with Y0 and phi with X0 are near ±1 in every
//! near-vertical photo (a tilt and a shift of the centre move the image
//! alike), and are no defect of the configuration when the control fixes
//! both.

use super::check::Finding;
use super::result::{correlation, Adjustment};

/// |ρ| above this is a finding.
pub const HIGH_CORRELATION: f64 = 0.95;

/// One finding per pair of camera parameters and per pair of a camera
/// parameter with an exterior-orientation component, with the largest
/// |ρ| over the photos and how many photos exceed the threshold.
pub(crate) fn high_correlations(block: &crate::ImageBlock, a: &Adjustment) -> Vec<Finding> {
    let mut out = Vec::new();
    let eo_names: Vec<&str> = ["X0", "Y0", "Z0"]
        .into_iter()
        .chain(a.rotation.param_names().iter().copied())
        .collect();
    for cam in &a.cameras {
        if !cam.estimated.iter().any(|e| *e) {
            continue;
        }
        let r = correlation(&cam.covariance);
        let names = cam.model.parameter_names();
        let n = names.len();
        for i in 0..n {
            for j in i + 1..n {
                if cam.estimated[i] && cam.estimated[j] && r[(i, j)].abs() > HIGH_CORRELATION {
                    out.push(Finding::HighCorrelation {
                        first: format!("camera {} {}", cam.id, names[i]),
                        second: names[j].to_string(),
                        rho: r[(i, j)],
                        photos: 0,
                    });
                }
            }
        }
        // (camera parameter, EO component) → (largest |ρ| with its photo, count).
        let mut worst: Vec<Option<(f64, usize, usize)>> = vec![None; n * eo_names.len()];
        // The camera's own photos only (the work is linear in the photos
        // however many cameras there are), by their index in the block, as
        // the covariance blocks are kept.
        let Some(ci) = block.camera_index(&cam.id) else {
            continue;
        };
        let own = (0..block.photos().len()).filter(|&pi| block.photos()[pi].camera == cam.id);
        for pi in own {
            let Some(m) = a.camera_photo_correlation(ci, pi) else {
                continue;
            };
            for i in (0..n).filter(|&i| cam.estimated[i]) {
                for j in 0..m.ncols().min(eo_names.len()) {
                    let rho = m[(i, j)];
                    if rho.abs() <= HIGH_CORRELATION {
                        continue;
                    }
                    let w = &mut worst[i * eo_names.len() + j];
                    *w = Some(match *w {
                        Some((best, p, n)) if best.abs() >= rho.abs() => (best, p, n + 1),
                        Some((_, _, n)) => (rho, pi, n + 1),
                        None => (rho, pi, 1),
                    });
                }
            }
        }
        for (k, w) in worst.into_iter().enumerate() {
            if let Some((rho, pi, n)) = w {
                let (i, j) = (k / eo_names.len(), k % eo_names.len());
                out.push(Finding::HighCorrelation {
                    first: format!("camera {} {}", cam.id, names[i]),
                    second: format!("{} of photo {}", eo_names[j], block.photos()[pi].id),
                    rho,
                    photos: n,
                });
            }
        }
    }
    out
}
