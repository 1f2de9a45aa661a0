//! A COLMAP sparse model as colinear's image block, and back (#17 item 1).
//!
//! Conventions, converted explicitly:
//!
//! - COLMAP's image pose is `cam_from_world`: `x_cam = R_cw X + t`, camera
//!   frame x right, y down, z forward (OpenCV's). colinear's photo space
//!   is `diag(1, −1, −1)` of it, so `object_from_photo = R_cwᵀ diag(1, −1,
//!   −1)` and the projection centre `X0 = −R_cwᵀ t`. `R_cw` is the rotation
//!   of COLMAP's quaternion (w, x, y, z), Hamilton's.
//! - COLMAP's pixels put the centre of the top-left pixel at (0.5, 0.5),
//!   OpenCV's (and colinear's OpenCV camera) at (0, 0): 2D points and the
//!   principal point move by half a pixel.
//! - COLMAP's camera models are the subsets of OpenCV's camera they are
//!   ([`ColmapCamera::opencv`]).
//!
//! Photos are named by the image NAME, cameras by CAMERA_ID, points by
//! POINT3D_ID; the 3D points are tie points whose coordinates are the
//! approximations. A 2D point without a 3D point is no observation.

use crate::colmap_model::{ColmapCamera, ColmapImage, ColmapModel, ColmapPoint, COLMAP_CAMERA_MODELS};
use crate::{FormatError, Location};
use colinear_geometry::opencv::{OpenCvCamera, OPENCV_PARAMETERS};
use colinear_geometry::{CameraModel, GeometryError, Matrix3, RotationMatrix, Vector2, Vector3};
use colinear_photogrammetry::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision,
    OrientationState, Photo, PhotoId, PointId, PointRole, Treatment,
};
use std::collections::HashMap;
use std::path::Path;

/// `diag(1, −1, −1)`: OpenCV's camera frame from colinear's photo space (and back).
fn flip() -> Matrix3 {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// The rotation of a quaternion (w, x, y, z) of any finite, non-zero norm,
/// normalised (Hamilton's convention, as Eigen's and COLMAP's). It is
/// scaled by its largest component first, so that no square overflows (a
/// norm of 1e200 read as the identity) or underflows.
pub fn rotation_of_quaternion(q: [f64; 4]) -> Result<Matrix3, GeometryError> {
    let m = q.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if q.iter().any(|v| !v.is_finite()) || m == 0.0 {
        return Err(GeometryError::ZeroQuaternion);
    }
    let q = q.map(|v| v / m);
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let [w, x, y, z] = q.map(|v| v / n);
    Ok(Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    ))
}

/// The unit quaternion (w, x, y, z), w ≥ 0, of a rotation matrix
/// (Shepperd's method: from the largest of the four squares, so that no
/// division is by a small number).
pub fn quaternion_of_rotation(r: &Matrix3) -> [f64; 4] {
    let t = r.trace();
    let diag = [r[(0, 0)], r[(1, 1)], r[(2, 2)]];
    let q = if t >= diag[0].max(diag[1]).max(diag[2]) {
        let s = 2.0 * (1.0 + t).sqrt();
        [
            0.25 * s,
            (r[(2, 1)] - r[(1, 2)]) / s,
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(1, 0)] - r[(0, 1)]) / s,
        ]
    } else if diag[0] >= diag[1] && diag[0] >= diag[2] {
        let s = 2.0 * (1.0 + diag[0] - diag[1] - diag[2]).sqrt();
        [
            (r[(2, 1)] - r[(1, 2)]) / s,
            0.25 * s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
        ]
    } else if diag[1] >= diag[2] {
        let s = 2.0 * (1.0 - diag[0] + diag[1] - diag[2]).sqrt();
        [
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            0.25 * s,
            (r[(1, 2)] + r[(2, 1)]) / s,
        ]
    } else {
        let s = 2.0 * (1.0 - diag[0] - diag[1] + diag[2]).sqrt();
        [
            (r[(1, 0)] - r[(0, 1)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
            (r[(1, 2)] + r[(2, 1)]) / s,
            0.25 * s,
        ]
    };
    if q[0] < 0.0 {
        q.map(|v| -v)
    } else {
        q
    }
}

/// colinear's exterior orientation of a COLMAP pose.
pub fn orientation_of_pose(rotation: [f64; 4], translation: [f64; 3]) -> Result<ExteriorOrientation, GeometryError> {
    let r_cw = rotation_of_quaternion(rotation)?;
    let t = Vector3::from(translation);
    Ok(ExteriorOrientation {
        centre_in_object: -(r_cw.transpose() * t),
        object_from_photo: RotationMatrix::new(r_cw.transpose() * flip())?,
    })
}

/// COLMAP's pose (quaternion w, x, y, z with w ≥ 0, translation) of an
/// exterior orientation.
pub fn pose_of_orientation(eo: &ExteriorOrientation) -> ([f64; 4], [f64; 3]) {
    let r_cw = flip() * eo.object_from_photo.as_matrix().transpose();
    let t = -(r_cw * eo.centre_in_object);
    (quaternion_of_rotation(&r_cw), [t.x, t.y, t.z])
}

/// The parameter names of a COLMAP model (`f`: fx = fy, `k`: k1).
pub fn colmap_parameter_names(model: &str) -> Option<&'static [&'static str]> {
    COLMAP_CAMERA_MODELS.iter().find(|m| m.1 == model).map(|m| m.2)
}

impl ColmapCamera {
    /// OpenCV's camera this is: `f` as fx = fy, `k` as k1, the principal
    /// point half a pixel less (COLMAP's pixel centres are at +0.5).
    pub fn opencv(&self) -> Result<OpenCvCamera, GeometryError> {
        let names = colmap_parameter_names(&self.model).unwrap_or(&[]);
        let mut v = [0.0; 17];
        for (name, value) in names.iter().zip(&self.params) {
            let targets: &[&str] = match *name {
                "f" => &["fx", "fy"],
                "k" => &["k1"],
                _ => std::slice::from_ref(name),
            };
            for t in targets {
                if let Some(i) = OPENCV_PARAMETERS.iter().position(|o| o == t) {
                    v[i] = *value;
                }
            }
        }
        v[2] -= 0.5;
        v[3] -= 0.5;
        OpenCvCamera::from_values(&v)
    }

    /// Its parameters set from an OpenCV camera, by name (`f` from fx,
    /// `k` from k1, the principal point half a pixel more): the inverse
    /// of [`opencv`](Self::opencv) on the terms the model has.
    pub fn set_from_opencv(&mut self, cam: &OpenCvCamera) {
        let v = cam.values();
        let value = |n: &str| OPENCV_PARAMETERS.iter().position(|o| *o == n).map_or(0.0, |i| v[i]);
        let names = colmap_parameter_names(&self.model).unwrap_or(&[]);
        self.params = names
            .iter()
            .map(|n| match *n {
                "f" => cam.fx,
                "k" => value("k1"),
                "cx" => cam.cx + 0.5,
                "cy" => cam.cy + 0.5,
                n => value(n),
            })
            .collect();
    }
}

/// How an imported model without control is held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Datum {
    /// The gauge COLMAP's bundle adjustment fixes, seven degrees of
    /// freedom: the first image's pose, and the scale by the centre
    /// coordinate along which the next image apart from it lies farthest
    /// (COLMAP fixes one component of that image's cam_from_world
    /// translation instead: the same optimum and Σv², the poses in another
    /// scale about the first camera, the standard deviations of another
    /// datum).
    Colmap,
    /// Nothing fixed: the control the user adds holds it.
    None,
}

/// What an import gives.
#[derive(Debug, Clone)]
pub struct Import {
    /// The block.
    pub block: ImageBlock,
    /// With [`Datum::Colmap`]: the photo held fixed, the photo and the
    /// component that fix the scale.
    pub datum: Option<(PhotoId, PhotoId, &'static str)>,
    /// Rigs with more than one sensor, (RIG_ID, NUM_SENSORS): their images
    /// are photos of their own, the rig's constraint not kept.
    pub rigs_not_kept: Vec<(u32, u32)>,
    /// 2D points without a 3D point, left out.
    pub untracked: usize,
    /// Second 2D points of one 3D point in one image, left out (the first
    /// is the observation).
    pub duplicates: usize,
}

/// The place of an entry of the model: its directory (a model-wide
/// inconsistency has no one line).
fn model_dir(dir: &Path) -> Location {
    Location {
        path: dir.to_path_buf(),
        line: None,
    }
}

fn invalid(dir: &Path, entry: &'static str, id: impl ToString, field: &str, problem: String) -> FormatError {
    FormatError::InvalidValue {
        at: model_dir(dir),
        entry,
        id: id.to_string(),
        field: field.to_string(),
        problem,
    }
}

/// The block of a COLMAP model read from `dir`: its cameras as OpenCV
/// cameras (the focal length and the distortion terms of the COLMAP model
/// unknowns where `estimate_cameras`, as COLMAP's bundle adjustment
/// refines them; the principal point fixed), its images as photos with
/// their poses as approximations, its 3D points as tie points, and an
/// observation per tracked 2D point (observation sigma: the project's).
pub fn block_of_colmap(
    model: &ColmapModel,
    dir: &Path,
    datum: Datum,
    estimate_cameras: bool,
) -> Result<Import, FormatError> {
    let block_error = |source| FormatError::Block {
        at: model_dir(dir),
        source: Box::new(source),
    };
    let mut block = ImageBlock::new();
    for c in &model.cameras {
        let cam = c.opencv().map_err(|source| FormatError::Geometry {
            at: model_dir(dir),
            entry: "camera",
            id: c.id.to_string(),
            source,
        })?;
        let names = colmap_parameter_names(&c.model).unwrap_or(&[]);
        let treatment = OPENCV_PARAMETERS
            .iter()
            .map(|n| {
                let in_model = names.contains(n) || (*n == "k1" && names.contains(&"k"));
                let single_f = names.contains(&"f");
                match *n {
                    _ if !estimate_cameras => Treatment::Fixed,
                    "fx" => Treatment::Free,
                    "fy" if single_f => Treatment::Tied { leader: 0 },
                    "fy" => Treatment::Free,
                    "cx" | "cy" => Treatment::Fixed,
                    _ if in_model => Treatment::Free,
                    _ => Treatment::Fixed,
                }
            })
            .collect();
        block
            .add_camera(Camera {
                id: CameraId(c.id.to_string()),
                model: CameraModel::OpenCv(cam),
                treatment,
            })
            .map_err(block_error)?;
    }
    let mut images: Vec<&ColmapImage> = model.images.iter().collect();
    images.sort_by_key(|i| i.id);
    let mut orientations = Vec::with_capacity(images.len());
    for im in &images {
        if !model.cameras.iter().any(|c| c.id == im.camera) {
            return Err(invalid(
                dir,
                "image",
                &im.name,
                "CAMERA_ID",
                format!("{} names no camera", im.camera),
            ));
        }
        let eo = orientation_of_pose(im.rotation, im.translation).map_err(|source| FormatError::Geometry {
            at: model_dir(dir),
            entry: "image",
            id: im.name.clone(),
            source,
        })?;
        orientations.push(eo);
    }
    let mut datum_used = None;
    let scale_axis = |a: &ExteriorOrientation, b: &ExteriorOrientation| {
        let d = b.centre_in_object - a.centre_in_object;
        let axis = d.iamax();
        ["X0", "Y0", "Z0"][axis]
    };
    // The scale's image: the first apart from the first image (a zero
    // baseline fixes no scale).
    let reach = orientations.first().map_or(1.0, |e| 1.0 + e.centre_in_object.norm());
    let scale_image = (1..orientations.len())
        .find(|&k| (orientations[k].centre_in_object - orientations[0].centre_in_object).norm() > 1e-9 * reach);
    for (k, (im, eo)) in images.iter().zip(&orientations).enumerate() {
        let mut photo = Photo {
            id: PhotoId(im.name.clone()),
            camera: CameraId(im.camera.to_string()),
            orientation: Some(OrientationState::Approximate(*eo)),
            fixed: Vec::new(),
            prior: None,
        };
        if datum == Datum::Colmap && images.len() >= 2 {
            if k == 0 {
                photo.orientation = Some(OrientationState::Known(*eo));
            } else if Some(k) == scale_image {
                let axis = scale_axis(&orientations[0], eo);
                photo.fixed = vec![axis.to_string()];
                datum_used = Some((PhotoId(images[0].name.clone()), PhotoId(im.name.clone()), axis));
            }
        }
        block.add_photo(photo).map_err(block_error)?;
    }
    let points: HashMap<u64, &ColmapPoint> = model.points.iter().map(|p| (p.id, p)).collect();
    let mut sorted: Vec<&ColmapPoint> = model.points.iter().collect();
    sorted.sort_by_key(|p| p.id);
    for p in sorted {
        block
            .add_point(ObjectPoint {
                id: PointId(p.id.to_string()),
                point_in_object: Some(Vector3::from(p.xyz)),
                role: PointRole::Tie,
                sigma: None,
            })
            .map_err(block_error)?;
    }
    let mut untracked = 0;
    let mut duplicates = 0;
    for im in &images {
        let mut seen = std::collections::HashSet::new();
        for (xy, point) in &im.points2d {
            let Some(point) = point else {
                untracked += 1;
                continue;
            };
            // A track may hold two 2D points of one image (merged tracks):
            // one observation of a point per photo, the first.
            if !seen.insert(*point) {
                duplicates += 1;
                continue;
            }
            if !points.contains_key(point) {
                return Err(invalid(
                    dir,
                    "image",
                    &im.name,
                    "POINT3D_ID",
                    format!("{point} of a 2D point names no 3D point"),
                ));
            }
            block
                .add_observation(ImageObservation {
                    photo: PhotoId(im.name.clone()),
                    point: PointId(point.to_string()),
                    xy_in_photo: Vector2::new(xy[0] - 0.5, xy[1] - 0.5),
                    precision: ObservationPrecision::Default,
                })
                .map_err(block_error)?;
        }
    }
    Ok(Import {
        block,
        datum: datum_used,
        rigs_not_kept: model.rig_sensors.iter().copied().filter(|r| r.1 > 1).collect(),
        untracked,
        duplicates,
    })
}

/// Why adjusted values cannot be written into a COLMAP model.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The adjustment did not converge: its results hold no values.
    #[error("the adjustment did not converge: its results hold no adjusted values")]
    NotConverged,
    /// The results are in a CRS, a COLMAP model in a Cartesian frame.
    #[error("the results are in {0} (a project with crs): a COLMAP model's frame is Cartesian, and grid coordinates or degrees in it would be wrong; adjust the imported project without crs to export")]
    Crs(String),
    /// The results' Parquet tables could not be read.
    #[error("{0}")]
    Tables(Box<crate::FormatError>),
    /// An image of the model that the results do not have.
    #[error("image {0} is not a photo of the results (are they of this model's import?)")]
    MissingPhoto(String),
    /// A camera of the model that the results do not have, or not as an
    /// OpenCV camera.
    #[error("camera {0} is not an opencv camera of the results")]
    MissingCamera(String),
    /// The results' photos lack a value the pose needs.
    #[error("photo {photo}: the results have no finite {name}")]
    MissingValue {
        /// The photo.
        photo: String,
        /// The value's name.
        name: String,
    },
    /// An adjusted camera value the model's camera type has no parameter
    /// for (k1 in a SIMPLE_PINHOLE, fy ≠ fx in a SIMPLE_RADIAL): writing it
    /// would drop it.
    #[error(
        "camera {camera}: a {model} camera cannot hold the adjusted {parameter} = {value} (it would be dropped); \
         export into a model whose camera type has it (OPENCV, FULL_OPENCV), or keep {parameter} fixed"
    )]
    CameraCannotHold {
        /// The camera's id.
        camera: String,
        /// Its COLMAP type.
        model: String,
        /// The parameter lost.
        parameter: &'static str,
        /// Its adjusted value.
        value: f64,
    },
    /// A value of the results that does not make an orientation or camera.
    #[error("{what} {id}: {source}")]
    Geometry {
        /// `photo` or `camera`.
        what: &'static str,
        /// Its id.
        id: String,
        /// Why.
        source: GeometryError,
    },
}

/// Writes adjusted values into the COLMAP model they came from: each
/// image's pose from its photo, each camera's parameters from its (OpenCV)
/// camera, each 3D point's coordinates and its ERROR (the mean length of
/// its observations' residuals, pixels); the rest of the model (image
/// sizes, colours, the 2D points without 3D points) as it was. Results
/// whose photos, points and observations are in Parquet tables are read
/// from the tables beside `results_path`. Returns the ids of the 3D points
/// the results do not have (kept where they were: a tie point the
/// adjustment left out).
pub fn apply_results(
    model: &mut ColmapModel,
    results: &colinear_results::Results,
    results_path: &Path,
) -> Result<Vec<u64>, ExportError> {
    if !results.converged {
        return Err(ExportError::NotConverged);
    }
    if let Some(f) = &results.frame {
        return Err(ExportError::Crs(f.crs.clone()));
    }
    let adjusted = match &results.tables {
        None => Adjusted::inline(results),
        Some(t) => Adjusted::from_tables(results, t, results_path).map_err(|e| ExportError::Tables(Box::new(e)))?,
    };
    let kind: colinear_geometry::RotationKind = match results.rotation {
        colinear_results::Rotation::Opk => colinear_geometry::RotationKind::Opk,
        colinear_results::Rotation::Pok => colinear_geometry::RotationKind::Pok,
        colinear_results::Rotation::Quaternion => colinear_geometry::RotationKind::Quaternion,
    };
    let unit = match results.angle_unit {
        colinear_results::AngleUnit::Rad => colinear_geometry::AngleUnit::Rad,
        colinear_results::AngleUnit::Deg => colinear_geometry::AngleUnit::Deg,
        colinear_results::AngleUnit::Gon => colinear_geometry::AngleUnit::Gon,
    };
    for im in &mut model.images {
        let photo = adjusted
            .photos
            .get(&im.name)
            .ok_or_else(|| ExportError::MissingPhoto(im.name.clone()))?;
        let geometry = |source| ExportError::Geometry {
            what: "photo",
            id: im.name.clone(),
            source,
        };
        let names = &results.photo_parameters;
        if names.len() != 3 + kind.len() {
            return Err(ExportError::MissingValue {
                photo: im.name.clone(),
                name: format!("{} photo parameters", 3 + kind.len()),
            });
        }
        let mut v = Vec::with_capacity(names.len());
        for (n, x) in names.iter().zip(photo) {
            if !x.is_finite() {
                return Err(ExportError::MissingValue {
                    photo: im.name.clone(),
                    name: n.clone(),
                });
            }
            v.push(*x);
        }
        let r = kind.matrix_from_params(&v[3..], unit).map_err(geometry)?;
        let eo = ExteriorOrientation {
            centre_in_object: Vector3::new(v[0], v[1], v[2]),
            object_from_photo: RotationMatrix::new(r).map_err(geometry)?,
        };
        (im.rotation, im.translation) = pose_of_orientation(&eo);
    }
    for c in &mut model.cameras {
        let id = c.id.to_string();
        let adjusted = results
            .cameras
            .get(&id)
            .filter(|a| a.model == colinear_results::CameraModel::Opencv)
            .ok_or_else(|| ExportError::MissingCamera(id.clone()))?;
        let v: Vec<f64> = OPENCV_PARAMETERS
            .iter()
            .map(|n| adjusted.values.get(*n).map_or(f64::NAN, |v| v.get()))
            .collect();
        let cam = CameraModel::from_values(colinear_geometry::CameraModelKind::OpenCv, &v).map_err(|source| {
            ExportError::Geometry {
                what: "camera",
                id: id.clone(),
                source,
            }
        })?;
        if let CameraModel::OpenCv(cam) = cam {
            c.set_from_opencv(&cam);
            // What the camera type holds, read back: any adjusted value it
            // does not give back is refused, never dropped.
            let back = c.opencv().map_err(|source| ExportError::Geometry {
                what: "camera",
                id: id.clone(),
                source,
            })?;
            let (want, got) = (cam.values(), back.values());
            let scale = cam.fx.abs().max(1.0);
            for (k, name) in OPENCV_PARAMETERS.iter().enumerate() {
                let tolerance = if k < 4 { 1e-9 * scale } else { 1e-12 };
                if (want[k] - got[k]).abs() > tolerance {
                    return Err(ExportError::CameraCannotHold {
                        camera: id.clone(),
                        model: c.model.clone(),
                        parameter: name,
                        value: want[k],
                    });
                }
            }
        }
    }
    let mut kept = Vec::new();
    for p in &mut model.points {
        let id = p.id.to_string();
        match adjusted.points.get(&id) {
            Some(a) => {
                p.xyz = *a;
                p.error = adjusted.reprojection.get(&id).map_or(-1.0, |(s, n)| s / *n as f64);
            }
            None => kept.push(p.id),
        }
    }
    Ok(kept)
}

/// What an export writes, from inline results or their tables: each
/// photo's values in `photo_parameters` order (NaN where missing), each
/// point's coordinates, and per point the sum and count of its residuals'
/// lengths (COLMAP's ERROR is their mean, pixels).
struct Adjusted {
    photos: HashMap<String, Vec<f64>>,
    points: HashMap<String, [f64; 3]>,
    reprojection: HashMap<String, (f64, usize)>,
}

impl Adjusted {
    fn inline(results: &colinear_results::Results) -> Self {
        let names = &results.photo_parameters;
        let photos = results
            .photos
            .iter()
            .map(|(id, p)| {
                let v = names
                    .iter()
                    .map(|n| p.values.get(n).and_then(|v| v.finite()).unwrap_or(f64::NAN))
                    .collect();
                (id.clone(), v)
            })
            .collect();
        let points = results
            .points
            .iter()
            .map(|(id, a)| (id.clone(), [a.x.get(), a.y.get(), a.z.get()]))
            .collect();
        let mut a = Adjusted {
            photos,
            points,
            reprojection: HashMap::new(),
        };
        for o in &results.observations {
            if let (Some(vx), Some(vy)) = (o.vx.finite(), o.vy.finite()) {
                a.add_residual(&o.point, vx, vy);
            }
        }
        a
    }

    fn from_tables(
        results: &colinear_results::Results,
        tables: &colinear_results::Tables,
        results_path: &Path,
    ) -> Result<Self, crate::FormatError> {
        use crate::results_tables::for_each_row;
        let path = |f: &str| results_path.with_file_name(f);
        let mut a = Adjusted {
            photos: HashMap::new(),
            points: HashMap::new(),
            reprojection: HashMap::new(),
        };
        let mut columns = vec!["id"];
        columns.extend(results.photo_parameters.iter().map(String::as_str));
        for_each_row(&path(&tables.photos), &columns, |row| {
            a.photos
                .insert(row[0].text().to_string(), row[1..].iter().map(|v| v.real()).collect());
            Ok(())
        })?;
        for_each_row(&path(&tables.points), &["id", "X", "Y", "Z"], |row| {
            a.points
                .insert(row[0].text().to_string(), [row[1].real(), row[2].real(), row[3].real()]);
            Ok(())
        })?;
        for_each_row(&path(&tables.observations), &["point", "vx", "vy"], |row| {
            let (vx, vy) = (row[1].real(), row[2].real());
            if vx.is_finite() && vy.is_finite() {
                a.add_residual(row[0].text(), vx, vy);
            }
            Ok(())
        })?;
        Ok(a)
    }

    fn add_residual(&mut self, point: &str, vx: f64, vy: f64) {
        let e = self.reprojection.entry(point.to_string()).or_default();
        e.0 += vx.hypot(vy);
        e.1 += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternions_and_matrices_round_trip() {
        for q in [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.5, -0.5, 0.5, 0.5],
            [
                0.896_846_731_012_670_9,
                -0.324_401_787_638_987_2,
                -0.300_714_850_395_711_9,
                0.0,
            ],
            [0.1, 0.7, -0.6, 0.37],
        ] {
            let n = q.iter().map(|v: &f64| v * v).sum::<f64>().sqrt();
            let q = q.map(|v| v / n);
            let back = quaternion_of_rotation(&rotation_of_quaternion(q).unwrap());
            let s = if q[0] < 0.0 { -1.0 } else { 1.0 };
            for k in 0..4 {
                assert!((back[k] - s * q[k]).abs() < 1e-15, "{q:?} {back:?}");
            }
        }
    }

    /// #29: a quaternion of norm 1e200 (its squares overflow) is the same
    /// rotation as its unit quaternion, never the identity; zero, NaN and
    /// ∞ are refused.
    #[test]
    fn quaternions_of_any_norm_give_their_rotation() {
        let q = [0.1, 0.7, -0.6, 0.37];
        let unit = rotation_of_quaternion(q).unwrap();
        for scale in [1e-300, 1e-160, 1.0, 1e154, 1e200, 1e300] {
            let r = rotation_of_quaternion(q.map(|v| v * scale)).unwrap();
            assert!((r - unit).abs().max() < 1e-15, "scale {scale}: {r}");
        }
        for bad in [[0.0; 4], [f64::NAN, 0.0, 0.0, 1.0], [f64::INFINITY, 0.0, 0.0, 0.0]] {
            assert!(rotation_of_quaternion(bad).is_err(), "{bad:?}");
        }
    }

    /// A point in front of a COLMAP camera is in front of colinear's photo
    /// (negative photo-space depth) and projects to the same pixel.
    #[test]
    fn a_colmap_pose_is_the_same_camera_in_colinear_s_convention() {
        let (q, t) = ([0.9, 0.1, -0.3, 0.2], [0.4, -1.2, 5.0]);
        let x = Vector3::new(0.3, -0.2, 1.0);
        let r_cw = rotation_of_quaternion(q).unwrap();
        let cam = r_cw * x + Vector3::from(t);
        assert!(cam.z > 0.0);
        let eo = orientation_of_pose(q, t).unwrap();
        let p = eo.object_from_photo.as_matrix().transpose() * (x - eo.centre_in_object);
        assert!((p - flip() * cam).norm() < 1e-14, "{p} {cam}");
        let (q2, t2) = pose_of_orientation(&eo);
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        for k in 0..4 {
            assert!((q2[k] - q[k] / n).abs() < 1e-14);
        }
        for k in 0..3 {
            assert!((t2[k] - t[k]).abs() < 1e-14);
        }
    }

    #[test]
    fn colmap_cameras_are_opencv_subsets_both_ways() {
        let cam = ColmapCamera {
            id: 3,
            model: "SIMPLE_RADIAL".into(),
            width: 1024,
            height: 768,
            params: vec![1280.0, 512.0, 384.0, 0.05],
        };
        let cv = cam.opencv().unwrap();
        assert_eq!(
            (cv.fx, cv.fy, cv.cx, cv.cy, cv.k[0]),
            (1280.0, 1280.0, 511.5, 383.5, 0.05)
        );
        let mut back = cam.clone();
        back.params.clear();
        back.set_from_opencv(&cv);
        assert_eq!(back, cam);
    }
}
