//! Approximate orientation of a near-vertical photo: the 2D similarity of
//! reduced photo coordinates to ground X, Y.

use super::EstimateError;
use crate::{InteriorOrientation, Matrix3, Opk, Rotation, Vector2, Vector3};

/// For a near-vertical photo (omega, phi ≈ 0) of n ≥ 2 ground points: the
/// similarity `X = a x' − b y' + X0, Y = b x' + a y' + Y0` gives kappa =
/// atan2(b, a), the scale s = sqrt(a² + b²) ground units per photo unit, and
/// the flying height `Z0 = mean Z + s·c`. Returns R (omega = phi = 0) and X0.
pub fn vertical_photo_similarity(
    points: &[Vector3],
    xy: &[Vector2<f64>],
    io: &InteriorOrientation,
) -> Result<(Matrix3, Vector3), EstimateError> {
    let n = points.len().min(xy.len());
    if n < 2 {
        return Err(EstimateError::TooFewPoints { got: n, needed: 2 });
    }
    let red: Vec<Vector2<f64>> = xy[..n].iter().map(|q| io.reduced_ideal_from_photo(q)).collect();
    let pm = red.iter().sum::<Vector2<f64>>() / n as f64;
    let gm = points[..n].iter().map(|p| Vector2::new(p.x, p.y)).sum::<Vector2<f64>>() / n as f64;
    let (mut sxx, mut sab, mut sba) = (0.0, 0.0, 0.0);
    for (p, q) in points[..n].iter().zip(&red) {
        let (u, g) = (q - pm, Vector2::new(p.x, p.y) - gm);
        sxx += u.norm_squared();
        sab += u.x * g.x + u.y * g.y;
        sba += u.x * g.y - u.y * g.x;
    }
    if sxx <= 0.0 {
        return Err(EstimateError::Degenerate("photo points coincide"));
    }
    let (a, b) = (sab / sxx, sba / sxx);
    let s = a.hypot(b);
    if s <= 0.0 {
        return Err(EstimateError::Degenerate("ground points coincide"));
    }
    let kappa = b.atan2(a);
    let x0 = gm.x - (a * pm.x - b * pm.y);
    let y0 = gm.y - (b * pm.x + a * pm.y);
    let zm = points[..n].iter().map(|p| p.z).sum::<f64>() / n as f64;
    Ok((Opk::new(0.0, 0.0, kappa).matrix(), Vector3::new(x0, y0, zm + s * io.c)))
}
