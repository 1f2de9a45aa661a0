//! Zhang's closed form of the camera matrix from views of a plane (Z. Zhang,
//! "A flexible new technique for camera calibration", IEEE PAMI 22(11),
//! 2000, §3.1): each plane-to-pixel homography `H = [h₁ h₂ h₃] ~ K [r₁ r₂ t]`
//! gives two linear constraints on the symmetric `B = K⁻ᵀ K⁻¹`,
//!
//! ```text
//! h₁ᵀ B h₂ = 0,   h₁ᵀ B h₁ − h₂ᵀ B h₂ = 0,
//! ```
//!
//! so three views fix B's six entries up to scale (two with zero skew), and
//! K follows from B in closed form (Zhang's appendix B). Distortion is
//! ignored: this only starts the adjustment.

use super::dlt::plane_homography;
use super::EstimateError;
use crate::{Matrix3, Vector2};
use nalgebra::{DMatrix, SVector};

/// The homography from a plane's coordinates `(u, v)` to the pixels of one
/// view, `(x, y, 1) ~ H (u, v, 1)`: n ≥ 4 pairs, not all on a line.
pub fn plane_to_image_homography(plane: &[Vector2<f64>], pixels: &[Vector2<f64>]) -> Result<Matrix3, EstimateError> {
    super::finite_xy(plane)?;
    super::finite_xy(pixels)?;
    let on_plane: Vec<crate::Vector3> = plane.iter().map(|p| crate::Vector3::new(p.x, p.y, 0.0)).collect();
    if on_plane.len() >= 2 && super::flatness(&on_plane)?.1 < 1e-6 {
        return Err(EstimateError::Degenerate("the view's target points are on a line"));
    }
    let h = plane_homography(plane, pixels)?;
    super::finite(h.iter())?;
    Ok(h)
}

/// `v_ij` of Zhang's (8): `h_iᵀ B h_j = v_ijᵀ b` with
/// `b = (B11, B12, B22, B13, B23, B33)`.
fn v(h: &Matrix3, i: usize, j: usize) -> SVector<f64, 6> {
    let (a, b) = (h.column(i), h.column(j));
    SVector::<f64, 6>::from_column_slice(&[
        a[0] * b[0],
        a[0] * b[1] + a[1] * b[0],
        a[1] * b[1],
        a[2] * b[0] + a[0] * b[2],
        a[2] * b[1] + a[1] * b[2],
        a[2] * b[2],
    ])
}

/// The camera matrix `K = [[fx, skew, cx], [0, fy, cy], [0, 0, 1]]` (the
/// pixels' units) from n homographies of one plane. With `zero_skew` the
/// constraint `B12 = 0` is added and two views suffice; else three. Views
/// whose planes are parallel add no constraint: too few independent ones,
/// or a B that is not positive definite, is `Degenerate`.
pub fn zhang_camera_matrix(homographies: &[Matrix3], zero_skew: bool) -> Result<Matrix3, EstimateError> {
    let needed = if zero_skew { 2 } else { 3 };
    if homographies.len() < needed {
        return Err(EstimateError::TooFewPoints {
            got: homographies.len(),
            needed,
        });
    }
    for h in homographies {
        super::finite(h.iter())?;
    }
    // Conditioning: pixels moved to their scale's centre, in units of the
    // scale (the third column of H carries the image position); K follows
    // as T⁻¹ K' (both upper triangular).
    let scale = homographies
        .iter()
        .map(|h| (h[(0, 2)] / h[(2, 2)]).abs().max((h[(1, 2)] / h[(2, 2)]).abs()))
        .fold(0.0f64, f64::max)
        .max(1.0);
    let t = Matrix3::new(1.0 / scale, 0.0, 0.0, 0.0, 1.0 / scale, 0.0, 0.0, 0.0, 1.0);
    let rows = 2 * homographies.len() + usize::from(zero_skew);
    let mut a = DMatrix::<f64>::zeros(rows, 6);
    for (k, h) in homographies.iter().enumerate() {
        let h = t * h;
        let h = h / h.norm();
        a.row_mut(2 * k).copy_from(&v(&h, 0, 1).transpose());
        a.row_mut(2 * k + 1).copy_from(&(v(&h, 0, 0) - v(&h, 1, 1)).transpose());
    }
    if zero_skew {
        a[(rows - 1, 1)] = 1.0;
    }
    let ata = a.transpose() * &a;
    let eig = crate::linalg::symmetric_eigen(ata).ok_or(EstimateError::NotFinite)?;
    let mut idx: Vec<usize> = (0..6).collect();
    idx.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    // A second (near-)null direction: the views do not fix B.
    let (e0, e1) = (eig.eigenvalues[idx[0]].max(0.0), eig.eigenvalues[idx[1]].max(0.0));
    if e1 <= 1e-12 * eig.eigenvalues[idx[5]].abs() || e0 > 1e-2 * e1 {
        return Err(EstimateError::Degenerate(
            "the views do not fix the camera matrix (planes parallel?)",
        ));
    }
    let mut b: Vec<f64> = eig.eigenvectors.column(idx[0]).iter().copied().collect();
    if b[0] < 0.0 {
        b.iter_mut().for_each(|x| *x = -*x);
    }
    let [b11, b12, b22, b13, b23, b33] = [b[0], b[1], b[2], b[3], b[4], b[5]];
    let d = b11 * b22 - b12 * b12;
    if !(b11 > 0.0 && d > 0.0) {
        return Err(EstimateError::Degenerate("B = K⁻ᵀK⁻¹ not positive definite"));
    }
    let cy = (b12 * b13 - b11 * b23) / d;
    let lambda = b33 - (b13 * b13 + cy * (b12 * b13 - b11 * b23)) / b11;
    if lambda <= 0.0 {
        return Err(EstimateError::Degenerate("B = K⁻ᵀK⁻¹ not positive definite"));
    }
    let fx = (lambda / b11).sqrt();
    let fy = (lambda * b11 / d).sqrt();
    let skew = if zero_skew { 0.0 } else { -b12 * fx * fx * fy / lambda };
    let cx = skew * cy / fy - b13 * fx * fx / lambda;
    let k = Matrix3::new(fx, skew, cx, 0.0, fy, cy, 0.0, 0.0, 1.0);
    let k = t.try_inverse().ok_or(EstimateError::NotFinite)? * k;
    super::finite(k.iter())?;
    Ok(k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Opk, Rotation, Vector3};

    /// Views of the plane Z = 0 by K: the homographies `K [r₁ r₂ t]` with
    /// `R_cv = diag(1, −1, −1) Rᵀ` of colinear's photo-to-object rotation.
    fn views(k: &Matrix3) -> Vec<Matrix3> {
        [
            (0.3, -0.2, 0.1),
            (-0.25, 0.35, 1.2),
            (0.4, 0.3, -0.7),
            (-0.1, -0.45, 2.4),
        ]
        .iter()
        .map(|&(o, p, kappa)| {
            let r = Opk::new(o, p, kappa).matrix();
            let centre = r * Vector3::new(0.05, -0.03, 0.6);
            let r_cv = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)) * r.transpose();
            let t = -r_cv * centre;
            k * Matrix3::from_columns(&[r_cv.column(0).into_owned(), r_cv.column(1).into_owned(), t])
        })
        .collect()
    }

    #[test]
    fn the_camera_matrix_of_exact_homographies_is_recovered() {
        let k = Matrix3::new(1520.0, 0.8, 641.3, 0.0, 1490.0, 478.2, 0.0, 0.0, 1.0);
        let got = zhang_camera_matrix(&views(&k), false).unwrap();
        assert!((got - k).abs().max() < 1e-6, "{got}");
        let k0 = Matrix3::new(1520.0, 0.0, 641.3, 0.0, 1490.0, 478.2, 0.0, 0.0, 1.0);
        let got = zhang_camera_matrix(&views(&k0)[..2], true).unwrap();
        assert!((got - k0).abs().max() < 1e-6, "{got}");
    }

    #[test]
    fn homographies_from_points_give_the_camera_matrix() {
        let k = Matrix3::new(1500.0, 0.0, 639.5, 0.0, 1500.0, 479.5, 0.0, 0.0, 1.0);
        let plane: Vec<Vector2<f64>> = (0..20)
            .map(|i| Vector2::new((i % 5) as f64 * 0.03, (i / 5) as f64 * 0.03))
            .collect();
        let hs: Vec<Matrix3> = views(&k)
            .iter()
            .map(|h| {
                let px: Vec<Vector2<f64>> = plane
                    .iter()
                    .map(|p| {
                        let q = h * p.push(1.0);
                        Vector2::new(q.x / q.z, q.y / q.z)
                    })
                    .collect();
                plane_to_image_homography(&plane, &px).unwrap()
            })
            .collect();
        let got = zhang_camera_matrix(&hs, true).unwrap();
        assert!((got - k).abs().max() < 1e-5, "{got}");
    }

    #[test]
    fn a_view_of_points_on_a_line_has_no_homography() {
        let line: Vec<Vector2<f64>> = (0..6).map(|i| Vector2::new(i as f64 * 0.03, 0.0)).collect();
        let px: Vec<Vector2<f64>> = (0..6).map(|i| Vector2::new(100.0 + 40.0 * i as f64, 200.0)).collect();
        assert!(matches!(
            plane_to_image_homography(&line, &px),
            Err(EstimateError::Degenerate(m)) if m.contains("on a line")
        ));
    }

    #[test]
    fn parallel_views_and_bad_input_are_refused() {
        let k = Matrix3::new(1500.0, 0.0, 639.5, 0.0, 1500.0, 479.5, 0.0, 0.0, 1.0);
        let one = views(&k)[0];
        assert!(matches!(
            zhang_camera_matrix(&[one, one, one], false),
            Err(EstimateError::Degenerate(_))
        ));
        assert!(matches!(
            zhang_camera_matrix(&[one], true),
            Err(EstimateError::TooFewPoints { got: 1, needed: 2 })
        ));
        let mut nan = one;
        nan[(0, 0)] = f64::NAN;
        assert!(matches!(
            zhang_camera_matrix(&[one, nan], true),
            Err(EstimateError::NotFinite)
        ));
    }
}
