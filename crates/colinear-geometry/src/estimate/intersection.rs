//! Intersection of photo rays: the chapter's closed form for two photos
//! and the linear least-squares point nearest to n rays.

use crate::{photo_ray, InteriorOrientation, Matrix3, Vector2, Vector3};

/// Why an estimator has no answer.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum EstimateError {
    /// Too few observations for the method (`needed` at least).
    #[error("too few points: {got}, the method needs {needed}")]
    TooFewPoints {
        /// How many observations (points or rays) were given.
        got: usize,
        /// The least number the method works with.
        needed: usize,
    },
    /// The rays are (nearly) parallel: no intersection.
    #[error("rays (nearly) parallel")]
    RaysParallel,
    /// The solution lies behind a photo.
    #[error("solution behind photo {index}")]
    BehindPhoto {
        /// Which ray or photo (input order).
        index: usize,
    },
    /// The points are in a configuration the method cannot use (coplanar
    /// for the DLT, collinear for the homography).
    #[error("degenerate configuration: {0}")]
    Degenerate(&'static str),
    /// A coordinate or an orientation is NaN or infinite, or the numbers
    /// overflow on the way (no decomposition of them exists).
    #[error("input not finite")]
    NotFinite,
}

/// One measured photo point of an oriented photo.
#[derive(Debug, Clone, Copy)]
pub struct RayObservation<'a> {
    /// Interior orientation of the photo.
    pub io: &'a InteriorOrientation,
    /// R (photo → object).
    pub object_from_photo: &'a Matrix3,
    /// Projection centre.
    pub centre: Vector3,
    /// Measured photo coordinates.
    pub xy: Vector2<f64>,
}

/// `(Kx, Ky)`: the ratios `(r11 x' + r12 y' − r13 c) / (r31 x' + r32 y' − r33 c)`
/// and `(r21 x' + …) / (…)` of the object-from-photo equations.
fn ratios(o: &RayObservation<'_>) -> Option<(f64, f64)> {
    let red = o.io.reduced_ideal_from_photo(&o.xy);
    let d = o.object_from_photo * Vector3::new(red.x, red.y, -o.io.c);
    (d.z.abs() > 1e-12 * d.norm()).then(|| (d.x / d.z, d.y / d.z))
}

/// The chapter's first approximation from two photos (§ space intersection):
///
/// ```text
/// Z = (X02 − Z02 Kx2 + Z01 Kx1 − X01) / (Kx1 − Kx2)
/// X = X01 + (Z − Z01) Kx1,     Y = mean of Y0i + (Z − Z0i) Kyi
/// ```
///
/// The formula needs a base along X (`Kx1 ≠ Kx2`); where the base runs
/// along Y the same formula with X and Y exchanged is used (the larger of
/// |Kx1 − Kx2| and |Ky1 − Ky2| decides).
pub fn intersect_two_rays(a: &RayObservation<'_>, b: &RayObservation<'_>) -> Result<Vector3, EstimateError> {
    let (kx1, ky1) = ratios(a).ok_or(EstimateError::RaysParallel)?;
    let (kx2, ky2) = ratios(b).ok_or(EstimateError::RaysParallel)?;
    let (c1, c2) = (a.centre, b.centre);
    let (dx, dy) = (kx1 - kx2, ky1 - ky2);
    let scale = 1.0 + kx1.abs().max(kx2.abs()).max(ky1.abs()).max(ky2.abs());
    if dx.abs().max(dy.abs()) < 1e-9 * scale {
        return Err(EstimateError::RaysParallel);
    }
    let p = if dx.abs() >= dy.abs() {
        let z = (c2.x - c2.z * kx2 + c1.z * kx1 - c1.x) / dx;
        let x = c1.x + (z - c1.z) * kx1;
        let y = 0.5 * ((c1.y + (z - c1.z) * ky1) + (c2.y + (z - c2.z) * ky2));
        Vector3::new(x, y, z)
    } else {
        let z = (c2.y - c2.z * ky2 + c1.z * ky1 - c1.y) / dy;
        let y = c1.y + (z - c1.z) * ky1;
        let x = 0.5 * ((c1.x + (z - c1.z) * kx1) + (c2.x + (z - c2.z) * kx2));
        Vector3::new(x, y, z)
    };
    check_in_front(&p, &[*a, *b])?;
    Ok(p)
}

fn check_in_front(p: &Vector3, rays: &[RayObservation<'_>]) -> Result<(), EstimateError> {
    for (i, r) in rays.iter().enumerate() {
        let ray = photo_ray(r.io, r.object_from_photo, &r.centre, &r.xy);
        if (p - ray.origin).dot(&ray.direction) <= 0.0 {
            return Err(EstimateError::BehindPhoto { index: i });
        }
    }
    Ok(())
}

/// The point nearest (in the least-squares sense of perpendicular
/// distances) to n ≥ 2 rays: `Σ (I − dᵢdᵢᵀ)(X − Cᵢ) = 0`.
pub fn intersect_n_rays(rays: &[RayObservation<'_>]) -> Result<Vector3, EstimateError> {
    if rays.len() < 2 {
        return Err(EstimateError::TooFewPoints {
            got: rays.len(),
            needed: 2,
        });
    }
    let x = nearest_to_lines(
        rays.iter()
            .map(|r| photo_ray(r.io, r.object_from_photo, &r.centre, &r.xy))
            .map(|ray| (ray.origin, ray.direction)),
    )?;
    check_in_front(&x, rays)?;
    Ok(x)
}

/// The projection centre of a photo whose rotation is known, from n ≥ 2
/// points of known coordinates: the centre lies on every ray drawn back
/// from a point, `Xᵢ − t dᵢ` with `dᵢ = R (x'ᵢ, y'ᵢ, −c)ᵀ`, so it is the
/// point nearest to those lines, `Σ (I − dᵢdᵢᵀ)(C − Xᵢ) = 0` (the n-ray
/// intersection's normal equations). Every point must come out in front of
/// the photo.
pub fn centre_from_rotation(
    io: &InteriorOrientation,
    object_from_photo: &Matrix3,
    points: &[Vector3],
    xy: &[Vector2<f64>],
) -> Result<Vector3, EstimateError> {
    let n = points.len().min(xy.len());
    if n < 2 {
        return Err(EstimateError::TooFewPoints { got: n, needed: 2 });
    }
    let directions: Vec<Vector3> = xy[..n]
        .iter()
        .map(|q| photo_ray(io, object_from_photo, &Vector3::zeros(), q).direction)
        .collect();
    let c = nearest_to_lines(points[..n].iter().zip(&directions).map(|(x, d)| (*x, *d)))?;
    for (i, (x, d)) in points[..n].iter().zip(&directions).enumerate() {
        if (x - c).dot(d) <= 0.0 {
            return Err(EstimateError::BehindPhoto { index: i });
        }
    }
    Ok(c)
}

/// The point nearest (least squares of perpendicular distances) to lines
/// given as (point, unit direction): `Σ (I − dᵢdᵢᵀ)(X − Pᵢ) = 0`.
fn nearest_to_lines(lines: impl Iterator<Item = (Vector3, Vector3)>) -> Result<Vector3, EstimateError> {
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for (origin, direction) in lines {
        let p = Matrix3::identity() - direction * direction.transpose();
        a += p;
        b += p * origin;
    }
    let eig = crate::linalg::symmetric_eigen(a).ok_or(EstimateError::NotFinite)?;
    let (min, max) = eig
        .eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    // Eigenvalues of Σ(I − ddᵀ) are ~ n·sin²(angle between rays): below
    // 1e-8 the rays meet at less than ~0.006°.
    if min < 1e-8 * max.max(1.0) {
        return Err(EstimateError::RaysParallel);
    }
    Ok(a.try_inverse().ok_or(EstimateError::RaysParallel)? * b)
}

/// The largest angle (radians) between any two of the rays from their
/// centres to `point`: the intersection angle of the point. Exact, and
/// near-linear: rays from one centre are one direction; the directions are
/// sorted by their angle θ from the mean direction, and since the angle
/// between two is at most θᵢ + θⱼ, pairs are searched from the widest and
/// the search stops once no pair can beat the best found. (Comparing every
/// pair made an intersection of 10,000 rays take a second.)
pub fn intersection_angle(point: &Vector3, centres: &[Vector3]) -> f64 {
    let mut dirs: Vec<Vector3> = centres.iter().filter_map(|c| (point - c).try_normalize(0.0)).collect();
    dirs.sort_by(|a, b| a.iter().map(|v| v.to_bits()).cmp(b.iter().map(|v| v.to_bits())));
    dirs.dedup();
    let Some(mean) = dirs.iter().sum::<Vector3>().try_normalize(0.0) else {
        // Directions that cancel exactly: compare every pair.
        return pairwise_angle(&dirs);
    };
    let mut by_theta: Vec<(f64, Vector3)> = dirs.iter().map(|d| (mean.angle(d), *d)).collect();
    by_theta.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut best = 0.0f64;
    for (i, (ti, di)) in by_theta.iter().enumerate() {
        // Every later pair has both angles at most ti and by_theta[i + 1].
        match by_theta.get(i + 1) {
            Some(next) if ti + next.0 > best => {}
            _ => break,
        }
        for (tj, dj) in &by_theta[i + 1..] {
            if ti + tj <= best {
                break;
            }
            best = best.max(di.angle(dj));
        }
    }
    best
}

/// The largest angle between any two unit vectors, by every pair: the
/// reference the pruned search is tested against.
fn pairwise_angle(dirs: &[Vector3]) -> f64 {
    let mut best = 0.0f64;
    for (i, a) in dirs.iter().enumerate() {
        for b in &dirs[i + 1..] {
            best = best.max(a.angle(b));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pruned search is the exhaustive one, on centres in a cap above
    /// the point, around it, repeated and all but coincident.
    #[test]
    fn the_intersection_angle_equals_the_search_of_every_pair() {
        let mut seed = 7u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let x = Vector3::new(10.0, -20.0, 30.0);
        for case in 0..200 {
            let n = 2 + case % 37;
            let spread = [1.0, 100.0, 2000.0, 1e-6][case % 4];
            let height = if case % 5 == 0 { 0.0 } else { 1500.0 };
            let mut centres: Vec<Vector3> = (0..n)
                .map(|_| x + Vector3::new(spread * rnd(), spread * rnd(), height + spread * rnd()))
                .collect();
            if case % 3 == 0 {
                centres.push(centres[0]);
            }
            let dirs: Vec<Vector3> = centres.iter().map(|c| (x - c).normalize()).collect();
            let want = pairwise_angle(&dirs);
            let got = intersection_angle(&x, &centres);
            assert!((got - want).abs() <= 1e-12, "case {case}: {got} vs {want}");
        }
    }
}
