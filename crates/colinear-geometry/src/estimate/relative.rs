//! Relative orientation of a photo pair from the essential matrix, and the
//! 3D similarity (7 parameters) that brings a model onto control.

use super::EstimateError;
use crate::{InteriorOrientation, Matrix3, Vector2, Vector3};
use nalgebra::DMatrix;

/// The ray of a photo point in its photo frame, `(x', y', −c)`.
fn ray(io: &InteriorOrientation, xy: &Vector2<f64>) -> Vector3 {
    let r = io.reduced_ideal_from_photo(xy);
    Vector3::new(r.x, r.y, -io.c)
}

/// Relative orientation of photo 2 with respect to photo 1 (photo 1 at the
/// origin with R = I; base of length 1): R₂ and the base b such that the
/// rays are coplanar, `d₁ᵀ [b]× R₂ d₂ = 0`, from n ≥ 8 corresponding photo
/// points by the normalised linear 8-point solution of the essential matrix
/// `E = [b]× R₂` (Hartley 1997), its projection onto essential matrices, and
/// the one of the four decompositions that puts the points in front of both
/// photos.
pub fn relative_orientation(
    io1: &InteriorOrientation,
    xy1: &[Vector2<f64>],
    io2: &InteriorOrientation,
    xy2: &[Vector2<f64>],
) -> Result<(Matrix3, Vector3), EstimateError> {
    let n = xy1.len().min(xy2.len());
    if n < 8 {
        return Err(EstimateError::TooFewPoints { got: n, needed: 8 });
    }
    // Rays in the photo frame d = (x', y', −c), and on the plane z = 1 of
    // the flipped frame, p = F d / c with F = diag(1, 1, −1): well scaled for
    // the linear solution.
    let d1: Vec<Vector3> = xy1[..n].iter().map(|q| ray(io1, q)).collect();
    let d2: Vec<Vector3> = xy2[..n].iter().map(|q| ray(io2, q)).collect();
    let norm = |d: &Vector3| Vector3::new(d.x / -d.z, d.y / -d.z, 1.0);
    let mut a = DMatrix::zeros(n, 9);
    for i in 0..n {
        let (p, q) = (norm(&d1[i]), norm(&d2[i]));
        for r in 0..3 {
            for c in 0..3 {
                a[(i, 3 * r + c)] = p[r] * q[c];
            }
        }
    }
    let ata = a.transpose() * &a;
    let eig = crate::linalg::symmetric_eigen(ata).ok_or(EstimateError::NotFinite)?;
    let k = (0..9)
        .min_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]))
        .unwrap_or(0);
    let e_norm = Matrix3::from_row_slice(eig.eigenvectors.column(k).as_slice());
    let svd = crate::linalg::svd(e_norm).ok_or(EstimateError::NotFinite)?;
    let (mut u, mut vt) = (
        svd.u.ok_or(EstimateError::Degenerate("essential SVD"))?,
        svd.v_t.ok_or(EstimateError::Degenerate("essential SVD"))?,
    );
    if u.determinant() < 0.0 {
        u = -u;
    }
    if vt.determinant() < 0.0 {
        vt = -vt;
    }
    let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let base: Vector3 = u.column(2).into_owned();
    // In the p frame E' = [b']× R'. Since d = c F p, the photo-frame matrix
    // is F E' F = [−F b']× (F R' F): R₂ = F R' F and b = ∓F b'; both signs
    // and both rotations are tried and cheirality decides.
    let f = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
    let mut best: Option<(usize, Matrix3, Vector3)> = None;
    for r in [u * w * vt, u * w.transpose() * vt] {
        for b in [base, -base] {
            let (r2, b2) = (f * r * f, f * b);
            let count = (0..n).filter(|&i| in_front(&d1[i], &(r2 * d2[i]), &b2)).count();
            if best.as_ref().is_none_or(|(c, _, _)| count > *c) {
                best = Some((count, r2, b2));
            }
        }
    }
    let (count, r2, b2) = best.ok_or(EstimateError::Degenerate("no decomposition"))?;
    if count * 10 < n * 9 {
        return Err(EstimateError::Degenerate(
            "relative orientation: points not in front of both photos",
        ));
    }
    Ok((r2, b2.normalize()))
}

/// Do the rays `d1` from the origin and `d2` (object frame) from `b` meet
/// in front of both?
fn in_front(d1: &Vector3, d2: &Vector3, b: &Vector3) -> bool {
    // Solve s d1 − t d2 ≈ b in least squares.
    let (a11, a12, a22) = (d1.dot(d1), -d1.dot(d2), d2.dot(d2));
    let (r1, r2) = (d1.dot(b), -d2.dot(b));
    let det = a11 * a22 - a12 * a12;
    if det.abs() < 1e-15 * a11 * a22 {
        return false;
    }
    let s = (r1 * a22 - a12 * r2) / det;
    let t = (a11 * r2 - a12 * r1) / det;
    s > 0.0 && t > 0.0
}

/// The 3D similarity `Y ≈ s R X + t` (7 parameters) between n ≥ 3
/// non-collinear corresponding points, by Umeyama's closed form (1991):
/// returns (s, R, t).
pub fn similarity_3d(from: &[Vector3], to: &[Vector3]) -> Result<(f64, Matrix3, Vector3), EstimateError> {
    let n = from.len().min(to.len());
    if n < 3 {
        return Err(EstimateError::TooFewPoints { got: n, needed: 3 });
    }
    let mx = from[..n].iter().sum::<Vector3>() / n as f64;
    let my = to[..n].iter().sum::<Vector3>() / n as f64;
    let mut cov = Matrix3::zeros();
    let mut var = 0.0;
    for i in 0..n {
        let (x, y) = (from[i] - mx, to[i] - my);
        cov += y * x.transpose();
        var += x.norm_squared();
    }
    cov /= n as f64;
    var /= n as f64;
    let svd = crate::linalg::svd(cov).ok_or(EstimateError::NotFinite)?;
    let (u, vt) = (
        svd.u.ok_or(EstimateError::Degenerate("similarity SVD"))?,
        svd.v_t.ok_or(EstimateError::Degenerate("similarity SVD"))?,
    );
    let sv = svd.singular_values;
    if sv[1] < 1e-9 * sv[0].max(f64::MIN_POSITIVE) {
        return Err(EstimateError::Degenerate(
            "points collinear: the similarity is undetermined",
        ));
    }
    let mut d = Matrix3::identity();
    if (u * vt).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = u * d * vt;
    let s = (sv[0] * d[(0, 0)] + sv[1] * d[(1, 1)] + sv[2] * d[(2, 2)]) / var;
    let t = my - r * mx * s;
    Ok((s, r, t))
}
