//! Rotations of photo space into object space.
//!
//! Convention (see `docs/conventions.md`, the one authority): every rotation
//! here stands for the matrix **R that maps photo-space vectors into object
//! space**, `X − X0 = m · R · (x − x0, y − y0, −c)ᵀ`. Its transpose maps object
//! into photo space (`(Nx, Ny, D) = Rᵀ (X − X0)`). The elementary rotations are
//! the right-handed ones:
//!
//! ```text
//! R_x(w) = [[1, 0, 0], [0, cos w, −sin w], [0, sin w, cos w]]
//! R_y(p) = [[cos p, 0, sin p], [0, 1, 0], [−sin p, 0, cos p]]
//! R_z(k) = [[cos k, −sin k, 0], [sin k, cos k, 0], [0, 0, 1]]
//! ```
//!
//! Wolf/ASPRS' M is Rᵀ for the same three angles; BAL's rotation is Rᵀ; the
//! OpenCV/COLMAP `cam_from_world` rotation is `diag(1, −1, −1) · Rᵀ` (camera
//! z forward, y down).

mod angle_axis;
mod matrix;
mod opk;
mod pok;
mod quaternion;

pub use angle_axis::{right_jacobian, right_jacobian_inverse, AngleAxis};
pub use matrix::RotationMatrix;
pub use opk::Opk;
pub use pok::Pok;
pub use quaternion::UnitQuaternion;

use crate::GeometryError;
use nalgebra::SVector;

/// 3×3 matrix of f64.
pub type Matrix3 = nalgebra::Matrix3<f64>;
/// 3-vector of f64.
pub type Vector3 = nalgebra::Vector3<f64>;

/// Below this |cos| of the middle Cardan angle the outer two angles are
/// reported as not separable. At 1e-9 the outer angles would carry errors of
/// ~1e-7 rad from rounding alone, larger than any photogrammetric precision.
pub const GIMBAL_LOCK_COS: f64 = 1e-9;

/// The skew-symmetric matrix `[v]×` with `[v]× u = v × u`.
pub fn skew(v: &Vector3) -> Matrix3 {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The rotation nearest to `m` (polar decomposition by SVD, det = +1): a
/// DLT's estimate made a rotation, a product of rotations re-orthonormalised
/// after rounding. None where the SVD fails (a non-finite m).
pub fn nearest_rotation(m: &Matrix3) -> Option<Matrix3> {
    let svd = crate::linalg::svd(*m)?;
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut d = Matrix3::identity();
    if (u * vt).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    Some(u * d * vt)
}

/// Orthogonality error `max |m mᵀ − I|` below which a product of rotations
/// is taken as it is: re-orthonormalising it moves its rotation vector by
/// about this much (rad), far below any photogrammetric precision, and the
/// SVD it saves dominated the line scanner's residuals.
pub const ORTHONORMAL_AS_IS: f64 = 1e-12;

/// The rotation vector (object axes, radians) of the left rotation that
/// takes the attitude `from` to `to`: `Log(to · fromᵀ)`, the product
/// re-orthonormalised first where rounding took it further than
/// [`ORTHONORMAL_AS_IS`] from a rotation.
pub fn rotation_vector_between(from: &Matrix3, to: &Matrix3) -> Result<Vector3, GeometryError> {
    let m = to * from.transpose();
    let error = (m * m.transpose() - Matrix3::identity()).abs().max();
    if error < ORTHONORMAL_AS_IS && m.determinant() > 0.0 {
        return Ok(AngleAxis::try_from_matrix(&m)?.vector);
    }
    let r = nearest_rotation(&m).ok_or(GeometryError::NonFinite {
        what: "rotation matrix entry",
        value: m.iter().copied().find(|v| !v.is_finite()).unwrap_or(f64::NAN),
    })?;
    Ok(AngleAxis::try_from_matrix(&r)?.vector)
}

/// `R_x(w)`, right-handed rotation about the x axis.
pub fn rot_x(w: f64) -> Matrix3 {
    let (s, c) = w.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// `R_y(p)`, right-handed rotation about the y axis.
pub fn rot_y(p: f64) -> Matrix3 {
    let (s, c) = p.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// `R_z(k)`, right-handed rotation about the z axis.
pub fn rot_z(k: f64) -> Matrix3 {
    let (s, c) = k.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// A way of writing the rotation R (photo space → object space).
///
/// Conversions between any two parameterisations go through the matrix:
/// [`convert`].
pub trait Rotation: Sized + Copy {
    /// The rotation matrix R (photo → object).
    fn matrix(&self) -> Matrix3;

    /// The parameters of a rotation matrix. Fails where the parameterisation
    /// is singular (gimbal lock) or the matrix is not a rotation.
    fn try_from_matrix(r: &Matrix3) -> Result<Self, GeometryError>;
}

/// A rotation whose N parameters are unknowns of an adjustment: the update
/// rule `θ ⊕ δ` and the derivatives `∂R/∂δᵢ` at δ = 0 that go with it.
pub trait RotationParameterisation<const N: usize>: Rotation {
    /// `∂R/∂δᵢ` at δ = 0 of `self.plus(δ).matrix()`, for i = 0..N.
    fn d_matrix_d_params(&self) -> [Matrix3; N];

    /// The update rule θ ⊕ δ (additive for angles and the chapter's
    /// quaternion, multiplicative `Exp(δ) R` for [`RotationMatrix`]).
    fn plus(&self, delta: &SVector<f64, N>) -> Self;

    /// The parameters as a vector (radians for angles).
    fn params(&self) -> SVector<f64, N>;
}

/// Converts between parameterisations through the rotation matrix.
///
/// ```
/// use colinear_geometry::rotation::{convert, Opk, UnitQuaternion, Rotation};
/// let opk = Opk::new(0.1, -0.2, 1.3);
/// let q: UnitQuaternion = convert(&opk).unwrap();
/// let back: Opk = convert(&q).unwrap();
/// assert!((back.kappa - 1.3).abs() < 1e-12);
/// ```
pub fn convert<A: Rotation, B: Rotation>(a: &A) -> Result<B, GeometryError> {
    B::try_from_matrix(&a.matrix())
}

/// Checks that `r` is a rotation (orthonormal to 1e-9, det = +1).
pub fn check_rotation(r: &Matrix3) -> Result<(), GeometryError> {
    if r.iter().any(|v| !v.is_finite()) {
        return Err(GeometryError::NonFinite {
            what: "rotation matrix",
            value: f64::NAN,
        });
    }
    let err = (r * r.transpose() - Matrix3::identity()).abs().max();
    let det = r.determinant();
    if err > 1e-9 || (det - 1.0).abs() > 1e-9 {
        return Err(GeometryError::NotARotation {
            orthogonality_error: err,
            det,
        });
    }
    Ok(())
}

fn check_finite(what: &'static str, values: &[f64]) -> Result<(), GeometryError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(GeometryError::NonFinite { what, value }),
        None => Ok(()),
    }
}

/// The parameterisations accepted at colinear's edges (files, CLI, Python).
///
/// | kind | parameters | matrix |
/// |---|---|---|
/// | `opk` | omega, phi, kappa | `R_x(omega) R_y(phi) R_z(kappa)` |
/// | `pok` | phi, omega, kappa | `R_y(phi) R_x(omega) R_z(kappa)` |
/// | `quaternion` | q0, q1, q2, q3 | the chapter's `R(q)` ([`UnitQuaternion`]) |
/// | `angle_axis` | vx, vy, vz | `exp([v]×)` ([`AngleAxis`]) |
///
/// Angles are in the given [`AngleUnit`](crate::AngleUnit); quaternions have none.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum RotationKind {
    /// omega-phi-kappa.
    #[default]
    Opk,
    /// phi-omega-kappa.
    Pok,
    /// The chapter's unit quaternion.
    Quaternion,
    /// Rotation vector (Rodrigues).
    AngleAxis,
}

impl RotationKind {
    /// Number of parameters (3, or 4 for the quaternion).
    pub fn len(self) -> usize {
        match self {
            RotationKind::Quaternion => 4,
            _ => 3,
        }
    }

    /// Always false; a parameterisation has parameters.
    pub fn is_empty(self) -> bool {
        false
    }

    /// Names of the parameters in order, as used in project files.
    pub fn param_names(self) -> &'static [&'static str] {
        match self {
            RotationKind::Opk => &["omega", "phi", "kappa"],
            RotationKind::Pok => &["phi", "omega", "kappa"],
            RotationKind::Quaternion => &["q0", "q1", "q2", "q3"],
            RotationKind::AngleAxis => &["vx", "vy", "vz"],
        }
    }

    /// `opk`, `pok`, `quaternion` or `angle_axis`.
    pub fn name(self) -> &'static str {
        match self {
            RotationKind::Opk => "opk",
            RotationKind::Pok => "pok",
            RotationKind::Quaternion => "quaternion",
            RotationKind::AngleAxis => "angle_axis",
        }
    }

    /// The matrix R of parameters in this kind (angles in `unit`).
    pub fn matrix_from_params(self, params: &[f64], unit: crate::AngleUnit) -> Result<Matrix3, GeometryError> {
        if params.len() != self.len() {
            return Err(GeometryError::WrongParameterCount {
                kind: self.name(),
                expected: self.len(),
                got: params.len(),
            });
        }
        // Angles beyond the documented range (a million radians) carry no
        // orientation, and a quaternion component beyond it overflows its
        // norm: refused, not turned into NaN.
        for &v in params {
            crate::limits::within("rotation parameter", v, crate::limits::MAX_ROTATION_PARAMETER)?;
        }
        let a = |i: usize| unit.to_rad(params[i]);
        Ok(match self {
            RotationKind::Opk => Opk::try_new(a(0), a(1), a(2))?.matrix(),
            RotationKind::Pok => Pok::try_new(a(0), a(1), a(2))?.matrix(),
            RotationKind::Quaternion => UnitQuaternion::new(params[0], params[1], params[2], params[3])?.matrix(),
            RotationKind::AngleAxis => AngleAxis::try_from_vector(Vector3::new(a(0), a(1), a(2)))?.matrix(),
        })
    }

    /// The parameters in this kind of a rotation matrix (angles in `unit`).
    pub fn params_from_matrix(self, r: &Matrix3, unit: crate::AngleUnit) -> Result<Vec<f64>, GeometryError> {
        let u = |v: f64| unit.from_rad(v);
        Ok(match self {
            RotationKind::Opk => {
                let o = Opk::try_from_matrix(r)?;
                vec![u(o.omega), u(o.phi), u(o.kappa)]
            }
            RotationKind::Pok => {
                let p = Pok::try_from_matrix(r)?;
                vec![u(p.phi), u(p.omega), u(p.kappa)]
            }
            RotationKind::Quaternion => UnitQuaternion::try_from_matrix(r)?.as_array().to_vec(),
            RotationKind::AngleAxis => AngleAxis::try_from_matrix(r)?.vector.iter().map(|&v| u(v)).collect(),
        })
    }
}

impl std::fmt::Display for RotationKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for RotationKind {
    type Err = GeometryError;
    /// Accepts exactly `opk`, `pok`, `quaternion` and `angle_axis` (the
    /// names the files and the results write), nothing else.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "opk" => Ok(RotationKind::Opk),
            "pok" => Ok(RotationKind::Pok),
            "quaternion" => Ok(RotationKind::Quaternion),
            "angle_axis" => Ok(RotationKind::AngleAxis),
            _ => Err(GeometryError::UnknownRotationKind(s.to_string())),
        }
    }
}
