//! The image block: cameras, photos and object points.

use crate::{CameraId, PhotoId, PhotogrammetryError, PointId};
use colinear_geometry::{InteriorOrientation, RotationMatrix, Vector3};
use std::collections::HashMap;

/// A camera: the interior orientation shared by its photos.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Its id.
    pub id: CameraId,
    /// c, x0, y0 and distortion (photo units, normally mm).
    pub io: InteriorOrientation,
}

/// Exterior orientation of a photo: projection centre `centre_in_object`
/// (X0, Y0, Z0) and rotation R (photo space → object space).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExteriorOrientation {
    /// Projection centre in object coordinates.
    pub centre_in_object: Vector3,
    /// R, photo → object.
    pub cam_to_object: RotationMatrix,
}

/// A photo taken with a camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Photo {
    /// Its id.
    pub id: PhotoId,
    /// The camera it was taken with.
    pub camera: CameraId,
    /// Its exterior orientation, where known.
    pub orientation: Option<ExteriorOrientation>,
}

/// What an object point's known coordinates mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointRole {
    /// Coordinates known and used as control.
    Control,
    /// Coordinates known, adjusted as a tie point and compared afterwards.
    Check,
    /// Coordinates unknown (or approximate only).
    Tie,
}

/// An object point.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectPoint {
    /// Its id.
    pub id: PointId,
    /// Object coordinates (X, Y, Z), where known.
    pub point_in_object: Option<Vector3>,
    /// Its role.
    pub role: PointRole,
}

/// An image block: cameras, photos and object points, looked up by id.
#[derive(Debug, Clone, Default)]
pub struct ImageBlock {
    cameras: Vec<Camera>,
    photos: Vec<Photo>,
    points: Vec<ObjectPoint>,
    camera_index: HashMap<CameraId, usize>,
    photo_index: HashMap<PhotoId, usize>,
    point_index: HashMap<PointId, usize>,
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
    /// The camera of an id.
    pub fn camera(&self, id: &CameraId) -> Option<&Camera> {
        self.camera_index.get(id).map(|&i| &self.cameras[i])
    }
    /// The photo of an id.
    pub fn photo(&self, id: &PhotoId) -> Option<&Photo> {
        self.photo_index.get(id).map(|&i| &self.photos[i])
    }
    /// The object point of an id.
    pub fn point(&self, id: &PointId) -> Option<&ObjectPoint> {
        self.point_index.get(id).map(|&i| &self.points[i])
    }
}
