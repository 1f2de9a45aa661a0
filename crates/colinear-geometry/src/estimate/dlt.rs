//! The direct linear transformation (DLT) and its decomposition into
//! interior and exterior orientation; the planar homography for coplanar
//! control with known interior orientation.
//!
//! In colinear's conventions the photo point is `(u, v, w) = K Rᵀ (X − X0)`
//! with `K = [[−c, 0, x0], [0, −c, y0], [0, 0, 1]]` and `(x, y) = (u/w, v/w)`,
//! so the 3×4 DLT matrix is `P = K Rᵀ [I | −X0]` (Hartley & Zisserman §7.1;
//! the sign of c follows from photo z pointing back to the centre).

use super::EstimateError;
use crate::{InteriorOrientation, Matrix3, Vector2, Vector3};
use nalgebra::{DMatrix, Matrix4, SMatrix};

/// What the DLT determines: c, x0, y0 (skew and aspect ignored), R and X0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DltResult {
    /// Principal distance (mean of the two focal scales).
    pub c: f64,
    /// Principal point x.
    pub x0: f64,
    /// Principal point y.
    pub y0: f64,
    /// R (photo → object), orthonormal.
    pub object_from_photo: Matrix3,
    /// Projection centre.
    pub centre: Vector3,
}

/// Similarity normalisation (Hartley): centroid to the origin, mean
/// distance to sqrt(dim).
fn normalise3(points: &[Vector3]) -> Matrix4<f64> {
    let m = points.iter().sum::<Vector3>() / points.len() as f64;
    let d = points.iter().map(|p| (p - m).norm()).sum::<f64>() / points.len() as f64;
    let s = if d > 0.0 { 3f64.sqrt() / d } else { 1.0 };
    Matrix4::new(
        s,
        0.0,
        0.0,
        -s * m.x,
        0.0,
        s,
        0.0,
        -s * m.y,
        0.0,
        0.0,
        s,
        -s * m.z,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

fn normalise2(points: &[Vector2<f64>]) -> Matrix3 {
    let m = points.iter().sum::<Vector2<f64>>() / points.len() as f64;
    let d = points.iter().map(|p| (p - m).norm()).sum::<f64>() / points.len() as f64;
    let s = if d > 0.0 { 2f64.sqrt() / d } else { 1.0 };
    Matrix3::new(s, 0.0, -s * m.x, 0.0, s, -s * m.y, 0.0, 0.0, 1.0)
}

/// How far points are from a plane and from a line: the smallest and the
/// middle principal spread about their centroid, each over the largest
/// (`sqrt(λ₁/λ₃)`, `sqrt(λ₂/λ₃)`). The first is 0 for coplanar points, the
/// second for collinear ones. The one test of coplanar control in colinear
/// (the DLT, the resection with interior unknowns, the rank findings).
pub fn flatness(points: &[Vector3]) -> Result<(f64, f64), EstimateError> {
    let m = points.iter().sum::<Vector3>() / points.len() as f64;
    let mut c = Matrix3::zeros();
    for p in points {
        let d = p - m;
        c += d * d.transpose();
    }
    let eig = crate::linalg::symmetric_eigen(c).ok_or(EstimateError::NotFinite)?;
    let mut ev: Vec<f64> = eig.eigenvalues.iter().map(|v| v.max(0.0)).collect();
    ev.sort_by(f64::total_cmp);
    let max = ev[2].max(f64::MIN_POSITIVE);
    Ok(((ev[0] / max).sqrt(), (ev[1] / max).sqrt()))
}

/// The right singular vector of the smallest singular value, and the ratio
/// of the two smallest singular values (near 1: the solution is not unique).
fn null_vector(a: &DMatrix<f64>) -> Option<(Vec<f64>, f64)> {
    // Work on AᵀA (n × n, n ≤ 12): its eigenvectors are A's right singular vectors.
    let ata = a.transpose() * a;
    let eig = crate::linalg::symmetric_eigen(ata)?;
    let mut idx: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    idx.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let (e0, e1) = (eig.eigenvalues[idx[0]].max(0.0), eig.eigenvalues[idx[1]].max(0.0));
    let ratio = if e1 > 0.0 { (e0 / e1).sqrt() } else { 1.0 };
    Some((eig.eigenvectors.column(idx[0]).iter().copied().collect(), ratio))
}

/// RQ decomposition `M = K Q`, K upper triangular with positive diagonal, Q orthogonal.
fn rq(m: &Matrix3) -> (Matrix3, Matrix3) {
    let j = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let qr = (j * m).transpose().qr();
    let (qt, rt) = (qr.q(), qr.r());
    let mut k = j * rt.transpose() * j;
    let mut q = j * qt.transpose();
    for i in 0..3 {
        if k[(i, i)] < 0.0 {
            for r in 0..3 {
                k[(r, i)] = -k[(r, i)];
            }
            for c in 0..3 {
                q[(i, c)] = -q[(i, c)];
            }
        }
    }
    (k, q)
}

/// Nearest rotation, det = +1 ([`crate::rotation::nearest_rotation`]).
fn nearest_rotation(m: &Matrix3) -> Result<Matrix3, EstimateError> {
    crate::rotation::nearest_rotation(m).ok_or(EstimateError::NotFinite)
}

/// The DLT from n ≥ 6 non-coplanar control points (object coordinates and
/// their measured photo coordinates), decomposed into c, x0, y0, R, X0.
/// Coplanar control (flatness below 1e-3) is refused: use
/// [`homography_resection`].
pub fn dlt(points: &[Vector3], xy: &[Vector2<f64>]) -> Result<DltResult, EstimateError> {
    let n = points.len().min(xy.len());
    if n < 6 {
        return Err(EstimateError::TooFewPoints { got: n, needed: 6 });
    }
    if flatness(&points[..n])?.0 < 1e-3 {
        return Err(EstimateError::Degenerate(
            "control points coplanar: the DLT is undetermined",
        ));
    }
    let t3 = normalise3(&points[..n]);
    let t2 = normalise2(&xy[..n]);
    let mut a = DMatrix::zeros(2 * n, 12);
    for i in 0..n {
        let p = t3 * points[i].push(1.0);
        let q = t2 * xy[i].push(1.0);
        let (x, y) = (q.x / q.z, q.y / q.z);
        for k in 0..4 {
            a[(2 * i, k)] = p[k];
            a[(2 * i, 8 + k)] = -x * p[k];
            a[(2 * i + 1, 4 + k)] = p[k];
            a[(2 * i + 1, 8 + k)] = -y * p[k];
        }
    }
    let (v, _) = null_vector(&a).ok_or(EstimateError::Degenerate("DLT system"))?;
    let pn = SMatrix::<f64, 3, 4>::from_row_slice(&v);
    let t2i = t2
        .try_inverse()
        .ok_or(EstimateError::Degenerate("photo points coincide"))?;
    let mut p = t2i * pn * t3;
    let mut m: Matrix3 = p.fixed_view::<3, 3>(0, 0).into_owned();
    if m.determinant() < 0.0 {
        p = -p;
        m = -m;
    }
    let (k, q) = rq(&m);
    let kk = k / k[(2, 2)];
    let d = Matrix3::from_diagonal(&Vector3::new(-1.0, -1.0, 1.0));
    let r = nearest_rotation(&(q.transpose() * d))?;
    let minv = m
        .try_inverse()
        .ok_or(EstimateError::Degenerate("DLT matrix singular"))?;
    let centre = -(minv * p.column(3));
    let c = 0.5 * (kk[(0, 0)] + kk[(1, 1)]);
    let res = DltResult {
        c,
        x0: kk[(0, 2)],
        y0: kk[(1, 2)],
        object_from_photo: r,
        centre,
    };
    // Every control point must lie in front of the photo.
    for (i, x) in points[..n].iter().enumerate() {
        if (r.transpose() * (x - centre)).z >= 0.0 {
            return Err(EstimateError::BehindPhoto { index: i });
        }
    }
    Ok(res)
}

/// The homography `H` with `(x, y, 1) ~ H (u, v, 1)` from n ≥ 4 point
/// pairs, no three collinear: the normalised DLT (Hartley), both sides
/// moved to their centroid and scaled to a mean distance of √2.
pub(crate) fn plane_homography(from: &[Vector2<f64>], to: &[Vector2<f64>]) -> Result<Matrix3, EstimateError> {
    let n = from.len().min(to.len());
    if n < 4 {
        return Err(EstimateError::TooFewPoints { got: n, needed: 4 });
    }
    let (tu, tx) = (normalise2(&from[..n]), normalise2(&to[..n]));
    let mut a = DMatrix::zeros(2 * n, 9);
    for i in 0..n {
        let p = tu * from[i].push(1.0);
        let q = tx * to[i].push(1.0);
        let (x, y) = (q.x / q.z, q.y / q.z);
        for k in 0..3 {
            a[(2 * i, k)] = p[k];
            a[(2 * i, 6 + k)] = -x * p[k];
            a[(2 * i + 1, 3 + k)] = p[k];
            a[(2 * i + 1, 6 + k)] = -y * p[k];
        }
    }
    let (v, _) = null_vector(&a).ok_or(EstimateError::Degenerate("homography system"))?;
    let hn = Matrix3::from_row_slice(&v);
    Ok(tx
        .try_inverse()
        .ok_or(EstimateError::Degenerate("photo points coincide"))?
        * hn
        * tu)
}

/// Exterior orientation from n ≥ 4 coplanar (or nearly coplanar) control
/// points with known interior orientation, by the plane-to-photo
/// homography `(x', y', 1) ~ K [Rᵀe₁, Rᵀe₂, Rᵀ(m − X0)] (u, v, 1)` with
/// (u, v) coordinates in the best-fitting plane (centroid m, axes e₁, e₂).
pub fn homography_resection(
    points: &[Vector3],
    xy: &[Vector2<f64>],
    io: &InteriorOrientation,
) -> Result<(Matrix3, Vector3), EstimateError> {
    let n = points.len().min(xy.len());
    if n < 4 {
        return Err(EstimateError::TooFewPoints { got: n, needed: 4 });
    }
    if flatness(&points[..n])?.1 < 1e-3 {
        return Err(EstimateError::Degenerate("control points collinear"));
    }
    let m = points[..n].iter().sum::<Vector3>() / n as f64;
    let mut cov = Matrix3::zeros();
    for p in &points[..n] {
        let d = p - m;
        cov += d * d.transpose();
    }
    let eig = crate::linalg::symmetric_eigen(cov).ok_or(EstimateError::NotFinite)?;
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let e1: Vector3 = eig.eigenvectors.column(idx[0]).into_owned();
    let e2: Vector3 = eig.eigenvectors.column(idx[1]).into_owned();
    let e3 = e1.cross(&e2);
    let uv: Vec<Vector2<f64>> = points[..n]
        .iter()
        .map(|p| Vector2::new((p - m).dot(&e1), (p - m).dot(&e2)))
        .collect();
    let red: Vec<Vector2<f64>> = xy[..n].iter().map(|q| io.reduced_ideal_from_photo(q)).collect();
    let h = plane_homography(&uv, &red)?;
    let kinv = Matrix3::from_diagonal(&Vector3::new(-1.0 / io.c, -1.0 / io.c, 1.0));
    let mut g = kinv * h;
    let lambda = 2.0 / (g.column(0).norm() + g.column(1).norm());
    g *= lambda;
    // In front: the depth of the plane's centroid, t_z, must be negative.
    if g[(2, 2)] > 0.0 {
        g = -g;
    }
    let a1: Vector3 = g.column(0).into_owned();
    let a2: Vector3 = g.column(1).into_owned();
    let t: Vector3 = g.column(2).into_owned();
    let rt_e = nearest_rotation(&Matrix3::from_columns(&[a1, a2, a1.cross(&a2)]))?;
    let e = Matrix3::from_columns(&[e1, e2, e3]);
    let r = e * rt_e.transpose();
    let centre = m - r * t;
    Ok((r, centre))
}
