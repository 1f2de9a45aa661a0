//! Space resection: the exterior orientation of one photo from ≥ 3 control
//! points, or with interior orientation (c, x0, y0) from ≥ 5 (chapter §6).

use super::TaskError;
use crate::adjust::approximate::{resect_approximately, ApproximationMethod};
use crate::adjust::AdjustedRotation;
use crate::adjust::{adjust, Adjustment, AdjustmentSettings};
use crate::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision,
    OrientationState, Photo, PhotoId, PointId, PointRole, Treatment,
};
use colinear_geometry::estimate::{dlt, EstimateError};
use colinear_geometry::{CameraModel, InteriorOrientation, RotationMatrix, Vector2, Vector3};

/// What varies between resections.
#[derive(Debug, Clone)]
pub struct ResectionOptions {
    /// Estimate the focal length and principal point too (c, x0, y0, or
    /// an OpenCV camera's fx, fy, cx, cy; ≥ 5 non-coplanar points) [false].
    pub estimate_io: bool,
    /// Approximate orientation (e.g. GNSS/IMU or flight plan); computed when None.
    pub approx: Option<ExteriorOrientation>,
    /// Sigma of the photo coordinates (the camera's units: photo units, or
    /// pixels for an OpenCV camera) [0.005].
    pub sigma: f64,
    /// A sigma per point, in the order of the points, where they differ
    /// (a CSV's sigma column) [none: `sigma` for all].
    pub point_sigmas: Option<Vec<f64>>,
    /// Rotation parameterisation of the result [opk].
    pub rotation: AdjustedRotation,
    /// The photo's id in messages [`photo`]: the caller's, so that a
    /// reason names it ("photo 101 …", not "photo photo …").
    pub photo: Option<String>,
}

impl Default for ResectionOptions {
    fn default() -> Self {
        ResectionOptions {
            estimate_io: false,
            approx: None,
            sigma: 0.005,
            point_sigmas: None,
            rotation: AdjustedRotation::Opk,
            photo: None,
        }
    }
}

/// A resected photo.
pub struct Resection {
    /// The adjusted exterior orientation.
    pub eo: ExteriorOrientation,
    /// The camera (its focal length and principal point adjusted if
    /// estimated).
    pub camera: CameraModel,
    /// How the approximation was found.
    pub method: ApproximationMethod,
    /// With exactly three points and no approximation given: the other
    /// exact solutions (P3P has up to four, and nothing in the data chooses
    /// between them). The one returned is the nearest to a near-vertical
    /// photo (the chapter's aerial case); give an approximation or a fourth
    /// point to choose otherwise. Empty when the solution is unique.
    pub alternatives: Vec<ExteriorOrientation>,
    /// The full adjustment: counts, verdict, sigma0, covariances, residuals.
    pub adjustment: Adjustment,
    /// An approximation was given, led to no solution or a poor one, and
    /// colinear's own gave a better one (`method` says which).
    pub given_replaced: bool,
}

/// A solution from a given approximation whose σ0 exceeds this is
/// suspect: the photo is resected from colinear's own approximation too,
/// and the better solution (lower vᵀPv, converged) is kept.
pub const SUSPECT_SIGMA0: f64 = 3.0;

/// Resects one photo from control points and their measured coordinates
/// (photo coordinates of the photogrammetric camera, pixels of the OpenCV
/// camera). Approximations: the given ones, else DLT / homography /
/// vertical similarity on the camera's photogrammetric equivalent
/// ([`CameraModel::ideal_photo_coordinates`]); then the rigorous
/// adjustment in the camera's own model. The DLT's c, x0, y0 start a
/// photogrammetric camera's interior; an OpenCV camera starts from its
/// given values.
///
/// A given approximation that is poor (a rough flight plan, angles in
/// another unit) is replaced, as the README promises: where it leads to
/// no solution, one that did not converge, or σ0 above [`SUSPECT_SIGMA0`],
/// the photo is resected from colinear's own approximation as well, and
/// that solution is kept when it converged to a lower vᵀPv
/// ([`Resection::given_replaced`]).
pub fn resect(
    camera: &CameraModel,
    points: &[Vector3],
    xy: &[Vector2<f64>],
    options: &ResectionOptions,
) -> Result<Resection, TaskError> {
    let given = resect_from(camera, points, xy, options);
    if options.approx.is_none() {
        return given;
    }
    let vtpv = match &given {
        // The input itself is wrong: no approximation helps.
        Err(TaskError::BadValue { .. } | TaskError::LengthMismatch { .. } | TaskError::TooFewPoints { .. }) => {
            return given
        }
        Ok(r) if r.adjustment.converged() && r.adjustment.summary.sigma0.is_none_or(|s| s <= SUSPECT_SIGMA0) => {
            return given
        }
        Ok(r) => r.adjustment.summary.vtpv,
        Err(_) => f64::INFINITY,
    };
    let own_options = ResectionOptions {
        approx: None,
        ..options.clone()
    };
    match resect_from(camera, points, xy, &own_options) {
        Ok(mut own) if own.adjustment.converged() && own.adjustment.summary.vtpv < vtpv => {
            own.given_replaced = true;
            Ok(own)
        }
        _ => given,
    }
}

/// [`resect`] from the approximation `options` give, or colinear's own.
fn resect_from(
    camera: &CameraModel,
    points: &[Vector3],
    xy: &[Vector2<f64>],
    options: &ResectionOptions,
) -> Result<Resection, TaskError> {
    let needed = if options.estimate_io { 5 } else { 3 };
    super::check_control(points, xy, options.sigma, needed)?;
    if let Some(s) = &options.point_sigmas {
        if s.len() != points.len() {
            return Err(TaskError::LengthMismatch {
                points: points.len(),
                photo_points: s.len(),
            });
        }
        for (i, &v) in s.iter().enumerate() {
            colinear_geometry::limits::sigma("sigma", v).map_err(|source| TaskError::BadValue {
                item: "point",
                index: i,
                source,
            })?;
        }
    }
    if options.estimate_io
        && colinear_geometry::estimate::flatness(points)
            .map_err(TaskError::NoApproximation)?
            .0
            < 1e-3
    {
        return Err(TaskError::CoplanarControl);
    }
    let io = &camera.approximation_interior();
    let ideal: Vec<Vector2<f64>> = xy
        .iter()
        .enumerate()
        .map(|(i, q)| {
            camera.ideal_photo_coordinates(q).map_err(|source| TaskError::BadValue {
                item: "point",
                index: i,
                source,
            })
        })
        .collect::<Result<_, _>>()?;
    let xy_ideal = &ideal[..];
    let (approx, method, start_io) = match options.approx {
        Some(a) => (a, ApproximationMethod::Given, *camera),
        None if options.estimate_io && points.len() >= 6 => {
            // The DLT also gives c, x0, y0 to start from.
            let d = dlt(points, xy_ideal).map_err(TaskError::NoApproximation)?;
            let rot = RotationMatrix::new(d.object_from_photo)
                .map_err(|_| TaskError::NoApproximation(EstimateError::Degenerate("DLT rotation")))?;
            let start = match camera {
                CameraModel::Photogrammetric(io) => CameraModel::Photogrammetric(InteriorOrientation {
                    c: d.c.abs(),
                    x0: d.x0,
                    y0: d.y0,
                    distortion: io.distortion,
                }),
                CameraModel::OpenCv(_) => *camera,
            };
            (
                ExteriorOrientation {
                    centre_in_object: d.centre,
                    object_from_photo: rot,
                },
                ApproximationMethod::Dlt,
                start,
            )
        }
        None => {
            let (e, m) = resect_approximately(io, points, xy_ideal).ok_or(TaskError::NoApproximation(
                EstimateError::Degenerate("no method applies"),
            ))?;
            (e, m, *camera)
        }
    };
    let mut treatment = vec![Treatment::Fixed; camera.parameter_names().len()];
    if options.estimate_io {
        for t in &mut treatment[camera.kind().focal_and_principal_point()] {
            *t = Treatment::Free;
        }
    }
    let mut b = ImageBlock::new();
    let cam = CameraId("camera".into());
    let photo = PhotoId(options.photo.clone().unwrap_or_else(|| "photo".into()));
    let internal = TaskError::Block;
    b.add_camera(Camera {
        id: cam.clone(),
        model: start_io,
        treatment,
    })
    .map_err(internal)?;
    b.add_photo(Photo {
        id: photo.clone(),
        camera: cam,
        orientation: Some(OrientationState::Approximate(approx)),
        fixed: Vec::new(),
        prior: None,
    })
    .map_err(internal)?;
    for (i, (x, q)) in points.iter().zip(xy).enumerate() {
        let id = PointId(format!("{i}"));
        b.add_point(ObjectPoint {
            id: id.clone(),
            point_in_object: Some(*x),
            role: PointRole::Control,
            sigma: None,
        })
        .map_err(internal)?;
        b.add_observation(ImageObservation {
            photo: photo.clone(),
            point: id,
            xy_in_photo: *q,
            precision: ObservationPrecision::Sigma(options.point_sigmas.as_ref().map_or(options.sigma, |s| s[i])),
        })
        .map_err(internal)?;
    }
    let settings = AdjustmentSettings {
        rotation: options.rotation,
        ..AdjustmentSettings::default()
    };
    let a = adjust(&b, &settings)?;
    let p = a
        .photos
        .first()
        .ok_or(TaskError::Internal("the adjustment returned no photo"))?;
    let r = options.rotation.matrix(&p.rotation)?;
    let eo = ExteriorOrientation {
        centre_in_object: p.centre_in_object,
        object_from_photo: RotationMatrix::new(r)?,
    };
    let v = &a
        .cameras
        .first()
        .ok_or(TaskError::Internal("the adjustment returned no camera"))?
        .values;
    let adjusted = CameraModel::from_values(camera.kind(), v)?;
    let alternatives = if points.len() == 3 && options.approx.is_none() {
        other_p3p_solutions(io, points, xy_ideal, &eo)
    } else {
        Vec::new()
    };
    Ok(Resection {
        eo,
        camera: adjusted,
        method,
        alternatives,
        adjustment: a,
        given_replaced: false,
    })
}

/// The exact solutions of three points other than `chosen` (centres
/// apart by more than 1e-6 of the distance to the points), of the
/// photogrammetric camera `io` and its photo coordinates `xy`.
pub fn other_p3p_solutions(
    io: &InteriorOrientation,
    points: &[Vector3],
    xy: &[Vector2<f64>],
    chosen: &ExteriorOrientation,
) -> Vec<ExteriorOrientation> {
    let sols = colinear_geometry::estimate::p3p(io, &[points[0], points[1], points[2]], &[xy[0], xy[1], xy[2]]);
    let mean = points.iter().sum::<Vector3>() / points.len() as f64;
    let reach = (chosen.centre_in_object - mean).norm().max(1.0);
    let mut out: Vec<ExteriorOrientation> = Vec::new();
    for (r, c) in sols {
        let far = |e: &ExteriorOrientation| (e.centre_in_object - c).norm() > 1e-6 * reach;
        if far(chosen) && out.iter().all(far) {
            if let Ok(object_from_photo) = RotationMatrix::new(r) {
                out.push(ExteriorOrientation {
                    centre_in_object: c,
                    object_from_photo,
                });
            }
        }
    }
    out
}
