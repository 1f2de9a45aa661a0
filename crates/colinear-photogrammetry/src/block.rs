//! The image block: cameras, photos, object points and image observations.

use crate::{CameraId, PhotoId, PhotogrammetryError, PointId, Sigma3};
use colinear_geometry::{CameraModel, InteriorOrientation, RotationMatrix, Vector2, Vector3};
use nalgebra::Matrix2;
/// The block's id maps: foldhash (randomly seeded, several times faster
/// than SipHash on short ids) — reading a million observations is mostly
/// these lookups.
type HashMap<K, V> = std::collections::HashMap<K, V, foldhash::fast::RandomState>;
type HashSet<K> = std::collections::HashSet<K, foldhash::fast::RandomState>;

/// How a parameter enters an adjustment.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Treatment {
    /// Held at its given value.
    #[default]
    Fixed,
    /// An unknown, its given value only a starting value.
    Free,
    /// An unknown observed with a prior: its given value with this sigma
    /// (same unit as the value; radians for angles).
    Observed {
        /// A-priori standard deviation.
        sigma: f64,
    },
    /// No unknown of its own: it moves with parameter `leader` (an index
    /// into the same camera's parameters), keeping the ratio of their
    /// given values (an OpenCV camera's fy with fx,
    /// `fix_aspect_ratio = true`).
    Tied {
        /// The parameter it follows.
        leader: usize,
    },
}

impl Treatment {
    /// Is it an unknown?
    pub fn is_unknown(self) -> bool {
        matches!(self, Treatment::Free | Treatment::Observed { .. })
    }
}

/// Names of the photogrammetric camera's parameters, in the order of
/// [`Camera::treatment`] for that model.
pub const CAMERA_PARAMETERS: [&str; 11] = colinear_geometry::PHOTOGRAMMETRIC_PARAMETERS;

/// A camera: the interior orientation shared by its photos, in one of the
/// descriptions of [`CameraModel`].
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Its id.
    pub id: CameraId,
    /// Its model and values: photo units (normally mm) for the
    /// photogrammetric camera, pixels for the OpenCV camera.
    pub model: CameraModel,
    /// Per parameter, in the order of the model's
    /// [`parameter_names`](CameraModel::parameter_names): fixed, free or
    /// observed.
    pub treatment: Vec<Treatment>,
}

impl Camera {
    /// A calibrated (fully fixed) photogrammetric camera.
    pub fn calibrated(id: CameraId, io: InteriorOrientation) -> Self {
        Self::fixed(id, io.into())
    }

    /// A camera of any model, every parameter fixed.
    pub fn fixed(id: CameraId, model: CameraModel) -> Self {
        Camera {
            id,
            treatment: vec![Treatment::Fixed; model.parameter_names().len()],
            model,
        }
    }

    /// The parameter values in the order of the model's parameter names.
    pub fn values(&self) -> Vec<f64> {
        self.model.values()
    }

    /// The parameter names of its model.
    pub fn parameter_names(&self) -> &'static [&'static str] {
        self.model.parameter_names()
    }

    /// The photogrammetric interior orientation, if that is its model.
    pub fn interior(&self) -> Option<&InteriorOrientation> {
        self.model.interior()
    }

    /// The treatment of the parameter `name` (`None`: not one of the model's).
    pub fn treatment_of(&self, name: &str) -> Option<Treatment> {
        let i = self.parameter_names().iter().position(|n| *n == name)?;
        self.treatment.get(i).copied()
    }
}

/// Exterior orientation of a photo: projection centre `centre_in_object`
/// (X0, Y0, Z0) and rotation R (photo space → object space).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExteriorOrientation {
    /// Projection centre in object coordinates.
    pub centre_in_object: Vector3,
    /// R, photo → object.
    pub object_from_photo: RotationMatrix,
}

/// How much of a photo's exterior orientation is known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OrientationState {
    /// Known: every component held fixed.
    Known(ExteriorOrientation),
    /// Approximate: starting values of the unknowns.
    Approximate(ExteriorOrientation),
}

impl OrientationState {
    /// The orientation, known or approximate.
    pub fn orientation(&self) -> &ExteriorOrientation {
        match self {
            OrientationState::Known(e) | OrientationState::Approximate(e) => e,
        }
    }
}

/// A prior observation of exterior orientation (GNSS/IMU): values and sigmas.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationPrior {
    /// Observed projection centre and its precision (object units).
    pub centre: Option<(Vector3, Sigma3)>,
    /// Observed rotation (the adjustment's parameterisation, radians) and
    /// its precision (radians); three angles (opk or pok).
    pub angles: Option<([f64; 3], Sigma3)>,
}

/// A photo taken with a camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Photo {
    /// Its id.
    pub id: PhotoId,
    /// The camera it was taken with.
    pub camera: CameraId,
    /// Its exterior orientation, known or approximate, if given.
    pub orientation: Option<OrientationState>,
    /// Components held fixed although the orientation is approximate:
    /// X0, Y0, Z0, then the three (or four) rotation parameters.
    pub fixed: Vec<String>,
    /// Prior observations of the orientation.
    pub prior: Option<OrientationPrior>,
}

impl Photo {
    /// A photo of known orientation.
    pub fn known(id: PhotoId, camera: CameraId, eo: ExteriorOrientation) -> Self {
        Photo {
            id,
            camera,
            orientation: Some(OrientationState::Known(eo)),
            fixed: Vec::new(),
            prior: None,
        }
    }
}

/// What an object point's known coordinates mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointRole {
    /// Coordinates known and used as control (fixed, or weighted by `sigma`).
    Control,
    /// Coordinates known, adjusted as a tie point and compared afterwards.
    Check,
    /// Coordinates unknown (or approximate only).
    Tie,
}

impl PointRole {
    /// `control`, `check` or `tie`.
    pub fn name(self) -> &'static str {
        match self {
            PointRole::Control => "control",
            PointRole::Check => "check",
            PointRole::Tie => "tie",
        }
    }
}

/// An object point.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectPoint {
    /// Its id.
    pub id: PointId,
    /// Object coordinates (X, Y, Z): known for control and check points,
    /// approximate (or absent) for tie points.
    pub point_in_object: Option<Vector3>,
    /// Its role.
    pub role: PointRole,
    /// The precision of weighted control; None: fixed control.
    pub sigma: Option<Sigma3>,
}

/// The precision of an image observation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ObservationPrecision {
    /// The project's default photo sigma.
    #[default]
    Default,
    /// The same sigma for x and y (photo units).
    Sigma(f64),
    /// A full 2×2 covariance (photo units²).
    Covariance(Matrix2<f64>),
}

/// A measured photo point.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageObservation {
    /// The photo.
    pub photo: PhotoId,
    /// The object point.
    pub point: PointId,
    /// Measured photo coordinates (photo units, y up).
    pub xy_in_photo: Vector2<f64>,
    /// Its precision.
    pub precision: ObservationPrecision,
}

/// An image block: cameras, photos, object points and observations, looked
/// up by id.
#[derive(Debug, Clone, Default)]
pub struct ImageBlock {
    cameras: Vec<Camera>,
    photos: Vec<Photo>,
    points: Vec<ObjectPoint>,
    observations: Vec<ImageObservation>,
    camera_index: HashMap<CameraId, usize>,
    photo_index: HashMap<PhotoId, usize>,
    point_index: HashMap<PointId, usize>,
    /// (photo index, point index) of every observation: duplicates refused.
    observation_index: HashSet<(usize, usize)>,
    /// (photo index, point index) of each observation, resolved once when
    /// it is added: the adjustment then never hashes an id again.
    observation_links: Vec<(usize, usize)>,
}

impl ImageBlock {
    /// An empty block.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a camera; its id must be new.
    pub fn add_camera(&mut self, camera: Camera) -> Result<(), PhotogrammetryError> {
        if self.camera_index.contains_key(&camera.id) {
            return Err(PhotogrammetryError::DuplicateCamera(camera.id));
        }
        let expected = camera.parameter_names().len();
        if camera.treatment.len() != expected {
            return Err(PhotogrammetryError::CameraTreatments {
                expected,
                got: camera.treatment.len(),
                camera: camera.id,
            });
        }
        self.camera_index.insert(camera.id.clone(), self.cameras.len());
        self.cameras.push(camera);
        Ok(())
    }

    /// Adds a photo; its id must be new and its camera known.
    pub fn add_photo(&mut self, photo: Photo) -> Result<(), PhotogrammetryError> {
        if self.photo_index.contains_key(&photo.id) {
            return Err(PhotogrammetryError::DuplicatePhoto(photo.id));
        }
        if !self.camera_index.contains_key(&photo.camera) {
            return Err(PhotogrammetryError::UnknownCamera {
                photo: photo.id,
                camera: photo.camera,
            });
        }
        self.photo_index.insert(photo.id.clone(), self.photos.len());
        self.photos.push(photo);
        Ok(())
    }

    /// Adds an object point; its id must be new.
    pub fn add_point(&mut self, point: ObjectPoint) -> Result<(), PhotogrammetryError> {
        if self.point_index.contains_key(&point.id) {
            return Err(PhotogrammetryError::DuplicatePoint(point.id));
        }
        self.point_index.insert(point.id.clone(), self.points.len());
        self.points.push(point);
        Ok(())
    }

    /// Adds an observation; photo and point must exist, and the pair must be new.
    pub fn add_observation(&mut self, obs: ImageObservation) -> Result<(), PhotogrammetryError> {
        let link = (self.photo_index(&obs.photo), self.point_index(&obs.point));
        self.add_located_observation(link, obs)
    }

    /// [`add_observation`](Self::add_observation) with the photo's and the
    /// point's indices already looked up (`photo_index_of`,
    /// `point_index_of`; `None` where unknown) — so that a reader can look
    /// them up on many threads and add serially. The indices are checked
    /// against the ids.
    pub fn add_located_observation(
        &mut self,
        (photo, point): (Option<usize>, Option<usize>),
        obs: ImageObservation,
    ) -> Result<(), PhotogrammetryError> {
        let photo = photo.filter(|&i| self.photos.get(i).is_some_and(|p| p.id == obs.photo));
        let Some(photo) = photo else {
            return Err(PhotogrammetryError::UnknownPhoto {
                photo: obs.photo,
                point: obs.point,
            });
        };
        let point = point.filter(|&i| self.points.get(i).is_some_and(|p| p.id == obs.point));
        let Some(point) = point else {
            return Err(PhotogrammetryError::UnknownPoint {
                photo: obs.photo,
                point: obs.point,
            });
        };
        let key = (photo, point);
        if !self.observation_index.insert(key) {
            return Err(PhotogrammetryError::DuplicateObservation {
                photo: obs.photo,
                point: obs.point,
            });
        }
        self.observations.push(obs);
        self.observation_links.push(key);
        Ok(())
    }

    /// Room for `n` more observations (a reader that knows its row count).
    pub fn reserve_observations(&mut self, n: usize) {
        self.observations.reserve(n);
        self.observation_links.reserve(n);
        self.observation_index.reserve(n);
    }

    /// Cameras in input order.
    pub fn cameras(&self) -> &[Camera] {
        &self.cameras
    }
    /// Photos in input order.
    pub fn photos(&self) -> &[Photo] {
        &self.photos
    }
    /// Object points in input order.
    pub fn points(&self) -> &[ObjectPoint] {
        &self.points
    }
    /// Observations in input order.
    pub fn observations(&self) -> &[ImageObservation] {
        &self.observations
    }
    /// (photo index, point index) of each observation, in the order of
    /// [`observations`](Self::observations).
    pub fn observation_links(&self) -> &[(usize, usize)] {
        &self.observation_links
    }
    /// Index of a camera in [`cameras`](Self::cameras).
    pub fn camera_index(&self, id: &CameraId) -> Option<usize> {
        self.camera_index.get(id).copied()
    }
    /// Index of a photo in [`photos`](Self::photos).
    pub fn photo_index(&self, id: &PhotoId) -> Option<usize> {
        self.photo_index.get(id).copied()
    }
    /// Index of a point in [`points`](Self::points).
    pub fn point_index(&self, id: &PointId) -> Option<usize> {
        self.point_index.get(id).copied()
    }
    /// Index of the photo with id `id` (no [`PhotoId`] built).
    pub fn photo_index_of(&self, id: &str) -> Option<usize> {
        self.photo_index.get(id).copied()
    }
    /// Index of the point with id `id` (no [`PointId`] built).
    pub fn point_index_of(&self, id: &str) -> Option<usize> {
        self.point_index.get(id).copied()
    }
    /// The camera of an id.
    pub fn camera(&self, id: &CameraId) -> Option<&Camera> {
        self.camera_index(id).map(|i| &self.cameras[i])
    }
    /// The photo of an id.
    pub fn photo(&self, id: &PhotoId) -> Option<&Photo> {
        self.photo_index(id).map(|i| &self.photos[i])
    }
    /// The object point of an id.
    pub fn point(&self, id: &PointId) -> Option<&ObjectPoint> {
        self.point_index(id).map(|i| &self.points[i])
    }
    /// The block with the approximate orientations dropped (known ones
    /// kept), and the ids of the photos that had one.
    pub fn without_approximations(&self) -> (ImageBlock, Vec<PhotoId>) {
        let mut b = self.clone();
        let mut dropped = Vec::new();
        for p in &mut b.photos {
            if matches!(p.orientation, Some(OrientationState::Approximate(_))) {
                p.orientation = None;
                dropped.push(p.id.clone());
            }
        }
        (b, dropped)
    }
}
