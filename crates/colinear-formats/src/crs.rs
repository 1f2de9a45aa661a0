//! Coordinate reference systems. A project whose `[project] crs` names a
//! CRS gives its object coordinates (control, check points, approximate
//! centres, GNSS) in that CRS. The adjustment runs in the topocentric
//! east-north-up frame at the block's centre, a Cartesian frame in which
//! collinearity holds, and its results go back into the CRS, covariances
//! with them (docs/formats.md, "Coordinate reference systems").
//!
//! The transformations are PROJ's, not formulas of colinear's: a [`Proj`]
//! implementation does them. The Python package registers one built on
//! pyproj ([`register_proj`]); the `colinear` binary built with cargo
//! carries none and says so ([`CrsError::NoProj`]).
//!
//! What colinear derives from PROJ's transformations:
//! - the Jacobian `J = ∂crs/∂local` at each point, by central differences
//!   of 1 m: truncation ~(h/R)² ≈ 3e-14 and rounding ~1e-9 m / 2h ≈ 5e-10,
//!   relative (a 1-cm step rounds to 5e-8);
//! - covariances carried as `J Σ Jᵀ` one way and `J⁻¹ Σ J⁻ᵀ` the other;
//! - a rotation given relative to the CRS's axes (easting, northing, up at
//!   the photo; for a geographic CRS east, north, up) becomes relative to
//!   the local frame by `R_local_from_crs`: the nearest rotation (polar
//!   decomposition) to `J⁻¹` with its columns normalised.

use crate::Project;
use colinear_geometry::{AngleUnit, RotationKind, RotationMatrix, Vector3};
use colinear_photogrammetry::adjust::Adjustment;
use colinear_photogrammetry::{
    ExteriorOrientation, ImageBlock, OrientationPrior, OrientationState, PhotoId, PointRole, Sigma3,
};
use nalgebra::{DMatrix, Matrix3};
use std::sync::OnceLock;
use thiserror::Error;

/// The PROJ transformations between a CRS and the topocentric frame at an
/// origin. Points are `[x, y, z]` in the CRS's axis order as PROJ's
/// `always_xy` gives it (easting or longitude first); the topocentric
/// frame is x east, y north, z up, in metres, at the origin's ellipsoidal
/// point (PROJ's `topocentric` conversion of the CRS's own datum).
pub trait Proj: Send + Sync {
    /// `points` of `crs` in the topocentric frame at `origin` (a point of `crs`).
    fn local_from_crs(&self, crs: &str, origin: [f64; 3], points: &[[f64; 3]]) -> Result<Vec<[f64; 3]>, String>;
    /// The inverse of [`Proj::local_from_crs`].
    fn crs_from_local(&self, crs: &str, origin: [f64; 3], points: &[[f64; 3]]) -> Result<Vec<[f64; 3]>, String>;
    /// What PROJ says of `crs` and of the origin.
    fn describe(&self, crs: &str, origin: [f64; 3]) -> Result<CrsDescription, String>;
}

/// What PROJ says of a CRS and of a point of it ([`Proj::describe`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CrsDescription {
    /// PROJ's name of the CRS.
    pub name: String,
    /// The point's geodetic latitude, longitude (degrees) and ellipsoidal
    /// height (metres).
    pub geodetic: [f64; 3],
    /// Whether its horizontal axes are angles (a geographic CRS: longitude
    /// and latitude in degrees).
    pub geographic: bool,
}

/// The largest standard deviation (metres) a control point's or a GNSS
/// centre's sigma may have once carried into the local frame: beyond it
/// the value was almost surely given in the wrong unit (metres read as
/// degrees of a geographic CRS: 0.02° is 2.2 km).
pub const MAX_CARRIED_SIGMA: f64 = 1000.0;

static PROJ: OnceLock<Box<dyn Proj>> = OnceLock::new();

/// Makes `proj` the transformations every CRS project uses; false if one
/// was registered already (it stays).
pub fn register_proj(proj: Box<dyn Proj>) -> bool {
    PROJ.set(proj).is_ok()
}

fn proj(crs: &str) -> Result<&'static dyn Proj, CrsError> {
    PROJ.get()
        .map(|p| p.as_ref())
        .ok_or_else(|| CrsError::NoProj { crs: crs.to_string() })
}

/// What went wrong carrying coordinates between a CRS and the local frame.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CrsError {
    /// No PROJ is registered.
    #[error(
        "crs = {crs:?}: this colinear has no PROJ; the Python package's `colinear` command and API carry it (pip install colinear pyproj)"
    )]
    NoProj {
        /// The CRS the project names.
        crs: String,
    },
    /// PROJ refused or failed.
    #[error("crs = {crs:?}: PROJ: {message}")]
    Proj {
        /// The CRS.
        crs: String,
        /// PROJ's (pyproj's) message.
        message: String,
    },
    /// PROJ returned a non-finite coordinate, or one that does not
    /// transform back to the point.
    #[error("crs = {crs:?}: PROJ cannot place {what} (outside the CRS's domain?)")]
    NotFinite {
        /// The CRS.
        crs: String,
        /// The point or photo, by id.
        what: String,
    },
    /// Nothing in the project has coordinates to place the frame at.
    #[error("crs = {crs:?}: no point or photo has coordinates, so there is nowhere to place the local frame")]
    NoCoordinates {
        /// The CRS.
        crs: String,
    },
    /// A photo holds components fixed, which are axes of the CRS.
    #[error("photo {photo}: fixed components ({fixed}) are components in the CRS's axes, which the local frame does not have; fix the whole orientation (known) or none")]
    FixedComponents {
        /// The photo.
        photo: PhotoId,
        /// Its fixed components.
        fixed: String,
    },
    /// A rotation could not be carried between the frames.
    #[error("photo {photo}: its rotation cannot be carried between the CRS's axes and the local frame: {message}")]
    Rotation {
        /// The photo.
        photo: PhotoId,
        /// Why.
        message: String,
    },
    /// A covariance carried into the other frame is not positive definite.
    #[error("{what}: its covariance is not positive definite in the other frame")]
    Covariance {
        /// The point or photo (`point A`, `photo 12 (GNSS)`, `photo 12 (IMU)`).
        what: String,
    },
    /// A sigma that is metres in the local frame beyond [`MAX_CARRIED_SIGMA`].
    #[error("{what}: its sigma is {sigma:.0} m in the local frame: sigmas are in the CRS's units ({crs}: {units})")]
    Sigma {
        /// The point or photo.
        what: String,
        /// The largest standard deviation in the local frame (m).
        sigma: f64,
        /// The CRS.
        crs: String,
        /// Its horizontal units, in words.
        units: &'static str,
    },
    /// Georeferencing (a similarity) on control in a geographic CRS.
    #[error("crs = {crs:?} is geographic: a similarity onto longitudes and latitudes is no similarity; give the control in a projected CRS (its UTM zone) or a geocentric one")]
    GeographicSimilarity {
        /// The CRS.
        crs: String,
    },
}

/// The local frame a CRS project was adjusted in.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalFrame {
    /// The CRS as the project names it.
    pub crs: String,
    /// PROJ's name for it.
    pub name: String,
    /// The frame's origin, in the CRS.
    pub origin_in_crs: Vector3,
    /// The origin's geodetic latitude, longitude (degrees) and ellipsoidal
    /// height (metres).
    pub geodetic: [f64; 3],
    /// Whether the CRS's horizontal axes are degrees.
    pub geographic: bool,
}

impl LocalFrame {
    fn origin(&self) -> [f64; 3] {
        self.origin_in_crs.into()
    }

    fn err(&self, message: String) -> CrsError {
        CrsError::Proj {
            crs: self.crs.clone(),
            message,
        }
    }

    fn finite(&self, out: Vec<[f64; 3]>, n: usize, what: &dyn Fn(usize) -> String) -> Result<Vec<Vector3>, CrsError> {
        if out.len() != n {
            return Err(self.err(format!("{} coordinates returned for {n}", out.len())));
        }
        out.into_iter()
            .enumerate()
            .map(|(i, p)| {
                let v = Vector3::from(p);
                if v.iter().all(|x| x.is_finite()) {
                    Ok(v)
                } else {
                    Err(CrsError::NotFinite {
                        crs: self.crs.clone(),
                        what: what(i),
                    })
                }
            })
            .collect()
    }

    /// CRS coordinates in the local frame.
    pub fn local(
        &self,
        proj: &dyn Proj,
        points: &[Vector3],
        what: &dyn Fn(usize) -> String,
    ) -> Result<Vec<Vector3>, CrsError> {
        let local = self.transform(proj, points, what, true)?;
        // Outside its domain a projection may wrap (a northing of 1e12
        // comes out finite): what does not come back is refused.
        let back = self.crs(proj, &local, what)?;
        for (i, (b, x)) in back.iter().zip(points).enumerate() {
            if (b - x).amax() > 1e-6 * (1.0 + x.amax()) {
                return Err(CrsError::NotFinite {
                    crs: self.crs.clone(),
                    what: what(i),
                });
            }
        }
        Ok(local)
    }

    /// Local coordinates in the CRS.
    pub fn crs(
        &self,
        proj: &dyn Proj,
        points: &[Vector3],
        what: &dyn Fn(usize) -> String,
    ) -> Result<Vec<Vector3>, CrsError> {
        self.transform(proj, points, what, false)
    }

    /// PROJ's transformation into the local frame (`into_local`) or out of
    /// it, its output checked finite.
    fn transform(
        &self,
        proj: &dyn Proj,
        points: &[Vector3],
        what: &dyn Fn(usize) -> String,
        into_local: bool,
    ) -> Result<Vec<Vector3>, CrsError> {
        let p: Vec<[f64; 3]> = points.iter().map(|v| (*v).into()).collect();
        let out = if into_local {
            proj.local_from_crs(&self.crs, self.origin(), &p)
        } else {
            proj.crs_from_local(&self.crs, self.origin(), &p)
        }
        .map_err(|m| self.err(m))?;
        self.finite(out, points.len(), what)
    }

    /// `J = ∂crs/∂local` at each local point: central differences of
    /// [`STEP`] metres, all in one call to PROJ.
    pub fn jacobians(
        &self,
        proj: &dyn Proj,
        local: &[Vector3],
        what: &dyn Fn(usize) -> String,
    ) -> Result<Vec<Matrix3<f64>>, CrsError> {
        let mut probes = Vec::with_capacity(6 * local.len());
        for p in local {
            for k in 0..3 {
                let mut d = Vector3::zeros();
                d[k] = STEP;
                probes.push(p + d);
                probes.push(p - d);
            }
        }
        let out = self.crs(proj, &probes, &|i| what(i / 6))?;
        Ok(out
            .chunks(6)
            .map(|c| {
                Matrix3::from_columns(&[
                    (c[0] - c[1]) / (2.0 * STEP),
                    (c[2] - c[3]) / (2.0 * STEP),
                    (c[4] - c[5]) / (2.0 * STEP),
                ])
            })
            .collect())
    }
}

/// The difference step of [`LocalFrame::jacobians`], metres.
pub const STEP: f64 = 1.0;

/// `R_local_from_crs` from `J = ∂crs/∂local`: the rotation nearest to
/// `J⁻¹` with its columns (the CRS's axis directions in the local frame)
/// normalised. None where `J` is singular.
pub fn local_from_crs_axes(j: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let inv = j.try_inverse()?;
    let mut cols = inv;
    for mut c in cols.column_iter_mut() {
        let n = c.norm();
        if n.is_nan() || n <= 0.0 {
            return None;
        }
        c /= n;
    }
    // Mirrored axes have no rotation.
    if cols.determinant() <= 0.0 {
        return None;
    }
    colinear_geometry::rotation::nearest_rotation(&cols)
}

/// Refuses a geographic `crs` (by the registered PROJ, at a point of it)
/// for what needs Cartesian coordinates: a similarity onto control.
pub fn refuse_geographic(crs: &str, at: Vector3) -> Result<(), CrsError> {
    let d = proj(crs)?.describe(crs, at.into()).map_err(|message| CrsError::Proj {
        crs: crs.to_string(),
        message,
    })?;
    if d.geographic {
        return Err(CrsError::GeographicSimilarity { crs: crs.to_string() });
    }
    Ok(())
}

/// The project in the local frame of its CRS (`frame` set), through the
/// registered PROJ; None when it names no CRS or is in its frame already.
pub fn local_project(project: &Project) -> Result<Option<Project>, CrsError> {
    match &project.settings.crs {
        Some(crs) if project.frame.is_none() => local_project_with(project, proj(crs)?),
        _ => Ok(None),
    }
}

/// [`local_project`] through `proj`.
pub fn local_project_with(project: &Project, proj: &dyn Proj) -> Result<Option<Project>, CrsError> {
    let Some(crs) = project.settings.crs.clone() else {
        return Ok(None);
    };
    if project.frame.is_some() {
        return Ok(None);
    }
    let block = &project.block;
    let origin = frame_origin(block).ok_or_else(|| CrsError::NoCoordinates { crs: crs.clone() })?;
    let d = proj.describe(&crs, origin.into()).map_err(|message| CrsError::Proj {
        crs: crs.clone(),
        message,
    })?;
    let frame = LocalFrame {
        crs,
        name: d.name,
        origin_in_crs: origin,
        geodetic: d.geodetic,
        geographic: d.geographic,
    };

    // Every coordinate in one call, then the Jacobians where a sigma or a
    // rotation needs one (not at tie points' approximations) in another.
    let mut coords: Vec<Vector3> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    let mut needs: Vec<bool> = Vec::new();
    for p in block.points() {
        if let Some(x) = p.point_in_object {
            coords.push(x);
            names.push(format!("point {}", p.id));
            needs.push(p.sigma.is_some());
        }
    }
    for ph in block.photos() {
        if let Some(o) = ph.orientation {
            coords.push(o.orientation().centre_in_object);
            names.push(format!("photo {}", ph.id));
            needs.push(true);
        }
        if let Some((c, _)) = ph.prior.and_then(|p| p.centre) {
            coords.push(c);
            names.push(format!("photo {} (GNSS)", ph.id));
            needs.push(true);
        }
    }
    let local = frame.local(proj, &coords, &|i| names[i].clone())?;
    let wanted: Vec<usize> = (0..local.len()).filter(|&i| needs[i]).collect();
    let probes: Vec<Vector3> = wanted.iter().map(|&i| local[i]).collect();
    let mut jac: Vec<Option<Matrix3<f64>>> = vec![None; local.len()];
    for (i, j) in wanted
        .iter()
        .zip(frame.jacobians(proj, &probes, &|k| names[wanted[k]].clone())?)
    {
        jac[*i] = Some(j);
    }
    let missing = || frame.err("a coordinate without its Jacobian".into());
    let mut at = local.iter().zip(&jac).zip(&names);

    let kind = project.settings.rotation;
    let mut out = ImageBlock::new();
    for c in block.cameras() {
        out.add_camera(c.clone()).map_err(|e| frame.err(e.to_string()))?;
    }
    let mut points = Vec::with_capacity(block.points().len());
    for p in block.points() {
        let mut q = p.clone();
        if p.point_in_object.is_some() {
            let ((x, j), what) = at
                .next()
                .ok_or_else(|| frame.err("fewer coordinates than asked".into()))?;
            q.point_in_object = Some(*x);
            if let Some(s) = p.sigma {
                q.sigma = Some(carried(&frame, &s, &j.ok_or_else(missing)?, what)?);
            }
        }
        points.push(q);
    }
    for ph in block.photos() {
        let mut q = ph.clone();
        if !ph.fixed.is_empty() {
            return Err(CrsError::FixedComponents {
                photo: ph.id.clone(),
                fixed: ph.fixed.join(" "),
            });
        }
        // The frame turns between points |Δ|/R apart (1.6e-5 rad per 100
        // m): IMU angles turn at the GNSS centre, observed to centimetres,
        // else at the approximate centre.
        let mut here: Option<Matrix3<f64>> = None;
        if let Some(o) = ph.orientation {
            let ((x, j), _) = at
                .next()
                .ok_or_else(|| frame.err("fewer coordinates than asked".into()))?;
            let j = j.ok_or_else(missing)?;
            here = Some(j);
            let r = turned(&j, o.orientation().object_from_photo.as_matrix(), &ph.id, true)?;
            let eo = ExteriorOrientation {
                centre_in_object: *x,
                object_from_photo: r,
            };
            q.orientation = Some(match o {
                OrientationState::Known(_) => OrientationState::Known(eo),
                OrientationState::Approximate(_) => OrientationState::Approximate(eo),
            });
        }
        if let Some(prior) = ph.prior {
            let mut pr = OrientationPrior {
                centre: None,
                angles: None,
            };
            if let Some((_, s)) = prior.centre {
                let ((x, j), what) = at
                    .next()
                    .ok_or_else(|| frame.err("fewer coordinates than asked".into()))?;
                let j = j.ok_or_else(missing)?;
                here = Some(j);
                pr.centre = Some((*x, carried(&frame, &s, &j, what)?));
            }
            if let Some((a, s)) = prior.angles {
                let j = here.ok_or_else(|| CrsError::Rotation {
                    photo: ph.id.clone(),
                    message: "IMU angles without a centre to turn them at".into(),
                })?;
                pr.angles = Some(turned_angles(&j, kind, a, &s, &ph.id, true)?);
            }
            q.prior = Some(pr);
        }
        out.add_photo(q).map_err(|e| frame.err(e.to_string()))?;
    }
    for p in points {
        out.add_point(p).map_err(|e| frame.err(e.to_string()))?;
    }
    out.reserve_observations(block.observations().len());
    for o in block.observations() {
        out.add_observation(o.clone()).map_err(|e| frame.err(e.to_string()))?;
    }
    Ok(Some(Project {
        path: project.path.clone(),
        settings: project.settings.clone(),
        block: out,
        frame: Some(frame),
    }))
}

/// The origin of the local frame: the centroid of the control and check
/// points, else of the photo centres, else of any coordinates.
fn frame_origin(block: &ImageBlock) -> Option<Vector3> {
    let mean = |v: Vec<Vector3>| (!v.is_empty()).then(|| v.iter().sum::<Vector3>() / v.len() as f64);
    let known = block
        .points()
        .iter()
        .filter(|p| p.role != PointRole::Tie)
        .filter_map(|p| p.point_in_object)
        .collect();
    let centres = block
        .photos()
        .iter()
        .filter_map(|p| {
            p.orientation
                .map(|o| o.orientation().centre_in_object)
                .or(p.prior.and_then(|q| q.centre).map(|c| c.0))
        })
        .collect();
    let any = block.points().iter().filter_map(|p| p.point_in_object).collect();
    mean(known).or_else(|| mean(centres)).or_else(|| mean(any))
}

/// A CRS covariance in the local frame: `J⁻¹ Σ J⁻ᵀ`, refused above
/// [`MAX_CARRIED_SIGMA`].
fn carried(frame: &LocalFrame, s: &Sigma3, j: &Matrix3<f64>, what: &str) -> Result<Sigma3, CrsError> {
    let bad = || CrsError::Covariance { what: what.to_string() };
    let inv = j.try_inverse().ok_or_else(bad)?;
    let local = Sigma3::covariance(inv * s.matrix() * inv.transpose()).ok_or_else(bad)?;
    let sigma = local.axis_sigmas().amax();
    if sigma > MAX_CARRIED_SIGMA {
        return Err(CrsError::Sigma {
            what: what.to_string(),
            sigma,
            crs: frame.crs.clone(),
            units: if frame.geographic {
                "X and Y in degrees, Z in metres"
            } else {
                "its axes' units"
            },
        });
    }
    Ok(local)
}

/// A rotation `object_from_photo` relative to the CRS's axes turned into
/// the local frame (`into_local`), or back.
fn turned(
    j: &Matrix3<f64>,
    object_from_photo: &Matrix3<f64>,
    photo: &PhotoId,
    into_local: bool,
) -> Result<RotationMatrix, CrsError> {
    let bad = |message: String| CrsError::Rotation {
        photo: photo.clone(),
        message,
    };
    let lc = local_from_crs_axes(j).ok_or_else(|| bad("the CRS's axes are singular there".into()))?;
    let r = if into_local { lc } else { lc.transpose() } * object_from_photo;
    RotationMatrix::new(r).map_err(|e| bad(e.to_string()))
}

/// Rotation parameters (radians) turned between the frames, with the
/// Jacobian of that map: angles are wrapped, and a quaternion keeps the
/// sign of the unperturbed one, so that the differences are continuous.
fn turned_params(
    j: &Matrix3<f64>,
    kind: RotationKind,
    params: &[f64],
    photo: &PhotoId,
    into_local: bool,
) -> Result<(Vec<f64>, DMatrix<f64>), CrsError> {
    let bad = |message: String| CrsError::Rotation {
        photo: photo.clone(),
        message,
    };
    let map = |p: &[f64]| -> Result<Vec<f64>, CrsError> {
        let r = kind
            .matrix_from_params(p, AngleUnit::Rad)
            .map_err(|e| bad(e.to_string()))?;
        let t = turned(j, &r, photo, into_local)?;
        kind.params_from_matrix(t.as_matrix(), AngleUnit::Rad)
            .map_err(|e| bad(e.to_string()))
    };
    let base = map(params)?;
    let align = |mut v: Vec<f64>| -> Vec<f64> {
        if kind == RotationKind::Quaternion {
            if v.iter().zip(&base).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
                v.iter_mut().for_each(|x| *x = -*x);
            }
        } else {
            for (x, b) in v.iter_mut().zip(&base) {
                *x = b + (*x - b + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
            }
        }
        v
    };
    let n = params.len();
    let h = 1e-7;
    let mut a = DMatrix::zeros(n, n);
    for k in 0..n {
        let (mut up, mut down) = (params.to_vec(), params.to_vec());
        up[k] += h;
        down[k] -= h;
        let (u, d) = (align(map(&up)?), align(map(&down)?));
        for i in 0..n {
            a[(i, k)] = (u[i] - d[i]) / (2.0 * h);
        }
    }
    Ok((base, a))
}

/// IMU angles and their covariance turned between the frames.
fn turned_angles(
    j: &Matrix3<f64>,
    kind: RotationKind,
    angles: [f64; 3],
    s: &Sigma3,
    photo: &PhotoId,
    into_local: bool,
) -> Result<([f64; 3], Sigma3), CrsError> {
    let (v, a) = turned_params(j, kind, &angles, photo, into_local)?;
    let a3 = Matrix3::from_fn(|i, k| a[(i, k)]);
    let s = Sigma3::covariance(a3 * s.matrix() * a3.transpose()).ok_or_else(|| CrsError::Covariance {
        what: format!("photo {photo} (IMU)"),
    })?;
    Ok(([v[0], v[1], v[2]], s))
}

/// The adjustment's photos and points carried back into the CRS of the
/// (local) project it adjusted: coordinates, rotations relative to the
/// CRS's axes, covariances, check differences and their RMSE. Cameras and
/// image residuals do not depend on the frame. The full covariance
/// (`full_covariance`) stays in the local frame. Nothing to do without a
/// frame.
pub fn adjustment_in_crs(project: &Project, a: &mut Adjustment) -> Result<(), CrsError> {
    match &project.frame {
        Some(frame) => adjustment_in_crs_with(project, a, proj(&frame.crs)?),
        None => Ok(()),
    }
}

/// [`adjustment_in_crs`] through `proj`.
pub fn adjustment_in_crs_with(project: &Project, a: &mut Adjustment, proj: &dyn Proj) -> Result<(), CrsError> {
    let Some(frame) = &project.frame else {
        return Ok(());
    };
    let block = &project.block;
    let mut local: Vec<Vector3> = a.photos.iter().map(|p| p.centre_in_object).collect();
    let mut names: Vec<String> = a.photos.iter().map(|p| format!("photo {}", p.id)).collect();
    local.extend(a.points.iter().map(|p| p.point_in_object));
    names.extend(a.points.iter().map(|p| format!("point {}", p.id)));
    // The known coordinates of check points, for their differences.
    let known: Vec<(usize, Vector3)> = a
        .points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.check_difference.is_some())
        .filter_map(|(i, p)| block.point(&p.id).and_then(|q| q.point_in_object).map(|x| (i, x)))
        .collect();
    local.extend(known.iter().map(|(_, x)| *x));
    names.extend(known.iter().map(|(i, _)| format!("point {}", a.points[*i].id)));
    let what = |i: usize| names[i].clone();
    let crs = frame.crs(proj, &local, &what)?;
    let n = a.photos.len() + a.points.len();
    let jac = frame.jacobians(proj, &local[..n], &what)?;

    let kind = a.rotation.kind();
    for (i, p) in a.photos.iter_mut().enumerate() {
        let j = &jac[i];
        let (rotation, ra) = turned_params(j, kind, &p.rotation, &p.id, false)?;
        let m = p.covariance.nrows();
        let mut t = DMatrix::zeros(m, m);
        t.view_mut((0, 0), (3, 3)).copy_from(j);
        t.view_mut((3, 3), (m - 3, m - 3)).copy_from(&ra);
        p.covariance = &t * &p.covariance * t.transpose();
        p.centre_in_object = crs[i];
        p.rotation = rotation;
    }
    let np = a.photos.len();
    for (i, p) in a.points.iter_mut().enumerate() {
        let j = jac[np + i];
        let c = p.covariance.fixed_view::<3, 3>(0, 0).into_owned();
        let c = j * c * j.transpose();
        p.covariance = DMatrix::from_column_slice(3, 3, c.as_slice());
        p.point_in_object = crs[np + i];
    }
    for (k, (i, _)) in known.iter().enumerate() {
        let given = crs[n + k];
        let p = &mut a.points[*i];
        p.check_difference = Some(p.point_in_object - given);
    }
    a.check_rmse = colinear_photogrammetry::adjust::check_rmse(&a.points);
    Ok(())
}
