//! Task: photo coordinates of known object points in oriented photos
//! (the collinearity equations applied forward, chapter §1).

use crate::{ImageBlock, PhotoId, PhotogrammetryError, PointId};
use colinear_geometry::collinearity::point_in_photo_space;
use colinear_geometry::{GeometryError, Vector2};

/// One projected point.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectedPoint {
    /// The photo.
    pub photo: PhotoId,
    /// The object point.
    pub point: PointId,
    /// Its photo coordinates (x, y), photo units, y up.
    pub xy_in_photo: Vector2<f64>,
}

/// What [`project_block`] found.
#[derive(Debug, Clone, Default)]
pub struct BlockProjection {
    /// Every (photo, point) pair in front of its photo, photos in input
    /// order, points in input order within each photo.
    pub projected: Vec<ProjectedPoint>,
    /// The pairs left out because the point lies behind the photo.
    pub behind: Vec<(PhotoId, PointId)>,
}

/// Projects every object point with known coordinates into every photo with
/// a known orientation. Points behind a photo are listed, not projected;
/// any other geometric failure is an error naming photo and point.
pub fn project_block(block: &ImageBlock) -> Result<BlockProjection, PhotogrammetryError> {
    let mut out = BlockProjection::default();
    for photo in block.photos() {
        let eo = photo
            .orientation
            .as_ref()
            .map(|o| o.orientation())
            .ok_or_else(|| PhotogrammetryError::PhotoNotOriented(photo.id.clone()))?;
        let camera = block
            .camera(&photo.camera)
            .ok_or_else(|| PhotogrammetryError::UnknownCamera {
                photo: photo.id.clone(),
                camera: photo.camera.clone(),
            })?;
        for point in block.points() {
            let Some(x) = point.point_in_object else { continue };
            let p = point_in_photo_space(eo.object_from_photo.as_matrix(), &eo.centre_in_object, &x);
            match camera.model.project_photo_space(&p) {
                Ok(xy) => out.projected.push(ProjectedPoint {
                    photo: photo.id.clone(),
                    point: point.id.clone(),
                    xy_in_photo: xy,
                }),
                Err(GeometryError::PointBehindCamera { .. }) => out.behind.push((photo.id.clone(), point.id.clone())),
                Err(source) => {
                    return Err(PhotogrammetryError::Geometry {
                        photo: photo.id.clone(),
                        point: point.id.clone(),
                        source,
                    })
                }
            }
        }
    }
    Ok(out)
}
