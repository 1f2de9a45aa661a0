//! A camera as its user describes it: the photogrammetric interior
//! orientation (photo coordinates in photo units, y up, distortion as a
//! correction of the measured point) or OpenCV's model (pixels, y down,
//! distortion forward on the ideal point). Both map a point of colinear's
//! photo space to the coordinates the photo's observations are in; the
//! adjustment forms its collinearity residual through this map.

use crate::opencv::{opencv_from_photo_space, OPENCV_PARAMETERS};
use crate::{BrownDistortion, GeometryError, InteriorOrientation, OpenCvCamera};
use nalgebra::{SMatrix, Vector2, Vector3};

/// The names of the photogrammetric camera's parameters in their order.
pub const PHOTOGRAMMETRIC_PARAMETERS: [&str; 11] =
    ["c", "x0", "y0", "k1", "k2", "k3", "p1", "p2", "b1", "b2", "aspect"];

/// Which description a camera has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CameraModelKind {
    /// `c, x0, y0, k1, k2, k3, p1, p2, b1, b2, aspect`; observations in
    /// photo units, y up.
    Photogrammetric,
    /// OpenCV's `fx, fy, cx, cy, skew, k1..k6, p1, p2, s1..s4`; observations
    /// in pixels from the centre of the top-left pixel, y down.
    OpenCv,
}

impl CameraModelKind {
    /// `photogrammetric` or `opencv`, as project files name it.
    pub fn name(self) -> &'static str {
        match self {
            CameraModelKind::Photogrammetric => "photogrammetric",
            CameraModelKind::OpenCv => "opencv",
        }
    }

    /// The indices of the focal length(s) and the principal point among
    /// the parameters: `c, x0, y0` or `fx, fy, cx, cy`.
    pub fn focal_and_principal_point(self) -> std::ops::Range<usize> {
        match self {
            CameraModelKind::Photogrammetric => 0..3,
            CameraModelKind::OpenCv => 0..4,
        }
    }

    /// The parameter names, in the order of [`CameraModel::values`].
    pub fn parameter_names(self) -> &'static [&'static str] {
        match self {
            CameraModelKind::Photogrammetric => &PHOTOGRAMMETRIC_PARAMETERS,
            CameraModelKind::OpenCv => &OPENCV_PARAMETERS,
        }
    }
}

/// A camera: one of the descriptions of [`CameraModelKind`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraModel {
    /// The interior orientation of the chapter.
    Photogrammetric(InteriorOrientation),
    /// OpenCV's camera (see [`crate::opencv`]).
    OpenCv(OpenCvCamera),
}

impl From<InteriorOrientation> for CameraModel {
    fn from(io: InteriorOrientation) -> Self {
        CameraModel::Photogrammetric(io)
    }
}

impl From<OpenCvCamera> for CameraModel {
    fn from(cam: OpenCvCamera) -> Self {
        CameraModel::OpenCv(cam)
    }
}

impl CameraModel {
    /// Its kind.
    pub fn kind(&self) -> CameraModelKind {
        match self {
            CameraModel::Photogrammetric(_) => CameraModelKind::Photogrammetric,
            CameraModel::OpenCv(_) => CameraModelKind::OpenCv,
        }
    }

    /// The photogrammetric interior orientation, if that is the model.
    pub fn interior(&self) -> Option<&InteriorOrientation> {
        match self {
            CameraModel::Photogrammetric(io) => Some(io),
            CameraModel::OpenCv(_) => None,
        }
    }

    /// The parameter names, in the order of [`values`](Self::values).
    pub fn parameter_names(&self) -> &'static [&'static str] {
        self.kind().parameter_names()
    }

    /// The parameter values.
    pub fn values(&self) -> Vec<f64> {
        match self {
            CameraModel::Photogrammetric(io) => {
                let mut v = vec![io.c, io.x0, io.y0];
                v.extend(io.distortion.to_array());
                v
            }
            CameraModel::OpenCv(cam) => cam.values().to_vec(),
        }
    }

    /// The camera of `kind` with these values (in the order of its
    /// parameter names), each checked.
    pub fn from_values(kind: CameraModelKind, v: &[f64]) -> Result<Self, GeometryError> {
        let expected = kind.parameter_names().len();
        if v.len() != expected {
            return Err(GeometryError::WrongParameterCount {
                kind: kind.name(),
                expected,
                got: v.len(),
            });
        }
        Ok(match kind {
            CameraModelKind::Photogrammetric => CameraModel::Photogrammetric(InteriorOrientation::with_distortion(
                v[0],
                v[1],
                v[2],
                BrownDistortion::from_array(std::array::from_fn(|i| v[3 + i])),
            )?),
            CameraModelKind::OpenCv => {
                let mut a = [0.0; 17];
                a.copy_from_slice(v);
                CameraModel::OpenCv(OpenCvCamera::from_values(&a)?)
            }
        })
    }

    /// The observed coordinates of a point of photo space (x right, y up,
    /// z back towards the centre): photo coordinates for the
    /// photogrammetric camera, OpenCV pixels for the OpenCV camera.
    pub fn project_photo_space(&self, p: &Vector3<f64>) -> Result<Vector2<f64>, GeometryError> {
        match self {
            CameraModel::Photogrammetric(io) => {
                crate::collinearity::project_with_matrix(io, &nalgebra::Matrix3::identity(), &Vector3::zeros(), p)
            }
            CameraModel::OpenCv(cam) => Ok(cam.project(&opencv_from_photo_space(p))?.0),
        }
    }

    /// [`project_photo_space`](Self::project_photo_space) with `∂/∂p`, the
    /// lean form for the tasks that hold the camera fixed (intersection):
    /// [`photo_from_photo_space`](crate::photo_from_photo_space) or
    /// [`OpenCvCamera::project_photo_space`]. A point behind the camera
    /// is [`GeometryError::PointBehindCamera`].
    pub fn observed_from_photo_space(
        &self,
        p: &Vector3<f64>,
    ) -> Result<(Vector2<f64>, SMatrix<f64, 2, 3>), GeometryError> {
        match self {
            CameraModel::Photogrammetric(io) => crate::photo_from_photo_space(io, p),
            CameraModel::OpenCv(cam) => cam.project_photo_space(p).map(|(uv, j)| (uv, j.d_uv_d_point)),
        }
    }

    /// The photogrammetric camera that the closed-form approximations
    /// (resection, intersection) take for this one, with
    /// [`ideal_photo_coordinates`](Self::ideal_photo_coordinates): the
    /// photogrammetric camera is its own; the OpenCV camera's is the
    /// distortion-free `c = 1`.
    pub fn approximation_interior(&self) -> InteriorOrientation {
        match self {
            CameraModel::Photogrammetric(io) => *io,
            CameraModel::OpenCv(_) => InteriorOrientation {
                c: 1.0,
                x0: 0.0,
                y0: 0.0,
                distortion: BrownDistortion::none(),
            },
        }
    }

    /// The observation `xy` in the camera of
    /// [`approximation_interior`](Self::approximation_interior), with the
    /// same ray: unchanged for the photogrammetric camera, the undistorted
    /// normalised point with y turned up for the OpenCV camera.
    pub fn ideal_photo_coordinates(&self, xy: &Vector2<f64>) -> Result<Vector2<f64>, GeometryError> {
        match self {
            CameraModel::Photogrammetric(_) => Ok(*xy),
            CameraModel::OpenCv(cam) => {
                let xn = cam.undistort(&cam.normalised(xy))?;
                Ok(Vector2::new(xn.x, -xn.y))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opencv() -> OpenCvCamera {
        OpenCvCamera::from_values(&[
            1200.0, 1195.0, 640.3, 479.1, 0.4, -0.21, 0.09, -0.01, 0.002, 0.0, 0.0, 4e-4, -3e-4, 1e-4, 0.0, -2e-4, 0.0,
        ])
        .unwrap()
    }

    #[test]
    fn values_round_trip_through_each_kind() {
        let io = InteriorOrientation::with_distortion(
            35.0,
            0.01,
            -0.02,
            BrownDistortion::from_array([1e-4, -2e-7, 0.0, 3e-6, 0.0, 2e-4, -1e-4, 3e-4]),
        )
        .unwrap();
        for m in [CameraModel::from(io), CameraModel::from(opencv())] {
            let v = m.values();
            assert_eq!(v.len(), m.parameter_names().len());
            assert_eq!(CameraModel::from_values(m.kind(), &v).unwrap(), m);
        }
        assert!(matches!(
            CameraModel::from_values(CameraModelKind::OpenCv, &[1.0; 8]),
            Err(GeometryError::WrongParameterCount { .. })
        ));
    }

    #[test]
    fn the_ideal_observation_has_the_ray_of_the_pixel() {
        let m = CameraModel::from(opencv());
        let p = Vector3::new(0.3, -0.2, -1.7);
        let uv = m.project_photo_space(&p).unwrap();
        let (io, xy) = (m.approximation_interior(), m.ideal_photo_coordinates(&uv).unwrap());
        let back = io.reduced_ideal_from_photo(&xy);
        // (x', y', −c) is parallel to p.
        let d = Vector3::new(back.x, back.y, -io.c) * (-p.z);
        assert!((d - p).norm() < 1e-10, "{d} {p}");
    }
}
