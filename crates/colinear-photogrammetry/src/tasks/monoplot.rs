//! Monoplotting: the object point of a photo point on a given height or on
//! a terrain model, with its propagated covariance.

use super::TaskError;
use crate::ExteriorOrientation;
use colinear_geometry::numdiff::jacobian;
use colinear_geometry::terrain::GridDtm;
use colinear_geometry::{object_from_photo_at_z, CameraModel, Opk, Rotation, Vector2, Vector3};
use nalgebra::{SMatrix, SVector};

/// Where the ray is cut.
#[derive(Debug, Clone, Copy)]
pub enum MonoplotSurface<'a> {
    /// The plane Z = const (the chapter's second form of the collinearity
    /// equations).
    Height(f64),
    /// A terrain model, with the sigma of its heights.
    Terrain(&'a GridDtm, f64),
}

/// A monoplotted point.
#[derive(Debug, Clone)]
pub struct Monoplot {
    /// The object point.
    pub point_in_object: Vector3,
    /// Its covariance from the photo-point sigma, the orientation's
    /// covariance (if given) and the height's sigma.
    pub covariance: nalgebra::Matrix3<f64>,
    /// Ray–surface iterations (0 for a plane).
    pub iterations: usize,
}

/// Height change (object units) below which the terrain iteration stops.
pub const TERRAIN_TOLERANCE: f64 = 1e-4;
/// Iteration limit of the ray–terrain intersection.
pub const TERRAIN_MAX_ITERATIONS: usize = 100;

/// X, Y on the surface where the ray through `xy` meets it: for a
/// terrain, Z ← dtm(X(Z), Y(Z)) is iterated from the height below the
/// photo's nadir (converging where the terrain is less steep than the ray).
/// The ray is the camera's: an OpenCV pixel is undistorted to the camera
/// c = 1 first ([`CameraModel::ideal_photo_coordinates`]).
fn cut(
    camera: &CameraModel,
    eo: &ExteriorOrientation,
    xy: &Vector2<f64>,
    surface: &MonoplotSurface<'_>,
) -> Result<(Vector3, usize), TaskError> {
    let io = &camera.approximation_interior();
    let xy = &camera.ideal_photo_coordinates(xy)?;
    let r = eo.object_from_photo.as_matrix();
    let c = &eo.centre_in_object;
    let geo = TaskError::Geometry;
    match surface {
        MonoplotSurface::Height(z) => Ok((object_from_photo_at_z(io, r, c, xy, *z).map_err(geo)?, 0)),
        MonoplotSurface::Terrain(dtm, _) => {
            let mut z = dtm.height(c.x, c.y).unwrap_or_else(|| dtm.mean_height());
            let mut last = f64::INFINITY;
            for it in 1..=TERRAIN_MAX_ITERATIONS {
                let p = object_from_photo_at_z(io, r, c, xy, z).map_err(geo)?;
                let h = dtm
                    .height(p.x, p.y)
                    .ok_or(TaskError::OutsideTerrain { x: p.x, y: p.y })?;
                last = (h - z).abs();
                z = h;
                if last < TERRAIN_TOLERANCE {
                    let p = object_from_photo_at_z(io, r, c, xy, z).map_err(geo)?;
                    return Ok((p, it));
                }
            }
            Err(TaskError::MonoplotNotConverged {
                iterations: TERRAIN_MAX_ITERATIONS,
                last_change: last,
            })
        }
    }
}

/// Monoplots one photo point of `camera` (photo coordinates of the
/// photogrammetric camera, pixels of the OpenCV camera). `sigma_xy`: sigma
/// of those coordinates (photo units or pixels);
/// `eo_covariance`: 6×6 covariance of (X0, Y0, Z0, omega, phi, kappa) or None.
///
/// The covariance is propagated linearly, `C = J diag(σ²_xy, C_eo, σ²_Z) Jᵀ`,
/// with J the derivatives of (X, Y, Z) with respect to x, y, the six
/// orientation parameters and the surface height, taken by Richardson
/// differences of the exact intersection (the surface's slope enters
/// through the terrain).
pub fn monoplot(
    camera: &CameraModel,
    eo: &ExteriorOrientation,
    xy: &Vector2<f64>,
    surface: &MonoplotSurface<'_>,
    sigma_xy: f64,
    eo_covariance: Option<&SMatrix<f64, 6, 6>>,
) -> Result<Monoplot, TaskError> {
    colinear_geometry::limits::sigma("sigma", sigma_xy)?;
    if let MonoplotSurface::Terrain(_, s) = surface {
        if !(s.is_finite() && *s >= 0.0) {
            return Err(TaskError::Geometry(colinear_geometry::GeometryError::OutOfRange {
                what: "dtm_sigma",
                value: *s,
                min: 0.0,
                max: f64::INFINITY,
            }));
        }
    }
    let (point, iterations) = cut(camera, eo, xy, surface)?;
    let opk = Opk::try_from_matrix(eo.object_from_photo.as_matrix())?;
    let sigma_z = match surface {
        MonoplotSurface::Height(_) => 0.0,
        MonoplotSurface::Terrain(_, s) => *s,
    };
    // Parameters: x, y, X0, Y0, Z0, omega, phi, kappa, dZ (height offset).
    let eval = |d: &SVector<f64, 9>| -> SVector<f64, 3> {
        let o = Opk::new(opk.omega + d[5], opk.phi + d[6], opk.kappa + d[7]);
        let Ok(rot) = colinear_geometry::RotationMatrix::new(o.matrix()) else {
            return SVector::from([f64::NAN; 3]);
        };
        let e = ExteriorOrientation {
            centre_in_object: eo.centre_in_object + Vector3::new(d[2], d[3], d[4]),
            object_from_photo: rot,
        };
        let q = xy + Vector2::new(d[0], d[1]);
        let p = match surface {
            MonoplotSurface::Height(z) => cut(camera, &e, &q, &MonoplotSurface::Height(z + d[8])).map(|r| r.0),
            MonoplotSurface::Terrain(dtm, _) if d[8] == 0.0 => {
                cut(camera, &e, &q, &MonoplotSurface::Terrain(dtm, 0.0)).map(|r| r.0)
            }
            MonoplotSurface::Terrain(dtm, _) => {
                let shifted = dtm.shifted(d[8]);
                cut(camera, &e, &q, &MonoplotSurface::Terrain(&shifted, 0.0)).map(|r| r.0)
            }
        };
        p.map(|p| SVector::from([p.x, p.y, p.z]))
            .unwrap_or(SVector::from([f64::NAN; 3]))
    };
    let j = jacobian(eval, 1e-4);
    let mut c_in = SMatrix::<f64, 9, 9>::zeros();
    c_in[(0, 0)] = sigma_xy * sigma_xy;
    c_in[(1, 1)] = sigma_xy * sigma_xy;
    if let Some(c) = eo_covariance {
        c_in.fixed_view_mut::<6, 6>(2, 2).copy_from(c);
    }
    c_in[(8, 8)] = sigma_z * sigma_z;
    let cov = j * c_in * j.transpose();
    if cov.iter().any(|v| !v.is_finite()) {
        return Err(TaskError::NotConverged {
            task: "covariance propagation",
            why: "near the edge of the terrain model",
        });
    }
    Ok(Monoplot {
        point_in_object: point,
        covariance: cov,
        iterations,
    })
}

/// Monoplots many photo points of one photo in parallel; `surface(i)` is
/// the surface of point `i` (its height, or the terrain model). Results in
/// input order.
pub fn monoplot_many<'a>(
    camera: &CameraModel,
    eo: &ExteriorOrientation,
    xy: &[Vector2<f64>],
    surface: impl Fn(usize) -> MonoplotSurface<'a> + Sync,
    sigma_xy: f64,
) -> Vec<Result<Monoplot, TaskError>> {
    use rayon::prelude::*;
    xy.par_iter()
        .enumerate()
        .map(|(i, q)| monoplot(camera, eo, q, &surface(i), sigma_xy, None))
        .collect()
}
