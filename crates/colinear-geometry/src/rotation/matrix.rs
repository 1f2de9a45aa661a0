//! The rotation matrix itself, with the 3-parameter local update used inside
//! the adjustment engine.

use super::{check_rotation, skew, AngleAxis, Matrix3, Rotation, RotationParameterisation, Vector3};
use crate::GeometryError;
use nalgebra::SVector;

/// A rotation matrix R (photo space → object space), checked orthonormal.
///
/// As an adjustment parameter it takes the **local update in object space**
/// `R ⊕ δ = Exp(δ) · R` (δ a rotation vector, radians), free of singularities:
/// `∂R/∂δᵢ = [eᵢ]× R` at δ = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationMatrix(Matrix3);

impl RotationMatrix {
    /// The identity.
    pub fn identity() -> Self {
        RotationMatrix(Matrix3::identity())
    }

    /// Wraps a matrix after checking it is a rotation.
    pub fn new(r: Matrix3) -> Result<Self, GeometryError> {
        check_rotation(&r)?;
        Ok(RotationMatrix(r))
    }

    /// The matrix.
    pub fn as_matrix(&self) -> &Matrix3 {
        &self.0
    }
}

impl Rotation for RotationMatrix {
    fn matrix(&self) -> Matrix3 {
        self.0
    }
    fn try_from_matrix(r: &Matrix3) -> Result<Self, GeometryError> {
        RotationMatrix::new(*r)
    }
}

impl RotationParameterisation<3> for RotationMatrix {
    fn d_matrix_d_params(&self) -> [Matrix3; 3] {
        [
            skew(&Vector3::x()) * self.0,
            skew(&Vector3::y()) * self.0,
            skew(&Vector3::z()) * self.0,
        ]
    }
    fn plus(&self, delta: &SVector<f64, 3>) -> Self {
        RotationMatrix(AngleAxis::from_vector(*delta).matrix() * self.0)
    }
    /// The local parameters are zero at the current rotation.
    fn params(&self) -> SVector<f64, 3> {
        SVector::zeros()
    }
}
