//! The rotation parameters an adjustment estimates. The edges accept four
//! kinds ([`RotationKind`]); angle–axis is not one the adjustment offers (a
//! rotation vector has no chapter formula for its Jacobian and is singular
//! at half a turn), so it has no variant here and cannot reach the engine.

use colinear_geometry::{GeometryError, Matrix3, Opk, Pok, Rotation, RotationKind, UnitQuaternion};

/// omega-phi-kappa, phi-omega-kappa or the chapter's unit quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum AdjustedRotation {
    /// omega, phi, kappa.
    #[default]
    Opk,
    /// phi, omega, kappa.
    Pok,
    /// q0 (scalar), q1, q2, q3, with the unit-norm condition.
    Quaternion,
}

impl AdjustedRotation {
    /// The kind at the edges (files, CLI, Python).
    pub fn kind(self) -> RotationKind {
        match self {
            AdjustedRotation::Opk => RotationKind::Opk,
            AdjustedRotation::Pok => RotationKind::Pok,
            AdjustedRotation::Quaternion => RotationKind::Quaternion,
        }
    }

    /// Number of parameters (3, or 4 for the quaternion).
    pub fn len(self) -> usize {
        self.kind().len()
    }

    /// Always false; a parameterisation has parameters.
    pub fn is_empty(self) -> bool {
        false
    }

    /// The parameters' names in order (`omega, phi, kappa`, …).
    pub fn param_names(self) -> &'static [&'static str] {
        self.kind().param_names()
    }

    /// `opk`, `pok` or `quaternion`.
    pub fn name(self) -> &'static str {
        self.kind().name()
    }

    /// The matrix R (`object_from_photo`) of a photo's rotation values
    /// (radians); a quaternion of zero norm is an error.
    pub fn matrix(self, v: &[f64]) -> Result<Matrix3, GeometryError> {
        if v.len() != self.len() {
            return Err(GeometryError::WrongParameterCount {
                kind: self.name(),
                expected: self.len(),
                got: v.len(),
            });
        }
        Ok(match self {
            AdjustedRotation::Opk => Opk::new(v[0], v[1], v[2]).matrix(),
            AdjustedRotation::Pok => Pok::new(v[0], v[1], v[2]).matrix(),
            AdjustedRotation::Quaternion => UnitQuaternion::new(v[0], v[1], v[2], v[3])?.matrix(),
        })
    }

    /// The rotation values of R (radians); gimbal lock is an error for the
    /// angle triplets.
    pub fn values(self, r: &Matrix3) -> Result<Vec<f64>, GeometryError> {
        Ok(match self {
            AdjustedRotation::Opk => {
                let o = Opk::try_from_matrix(r)?;
                vec![o.omega, o.phi, o.kappa]
            }
            AdjustedRotation::Pok => {
                let p = Pok::try_from_matrix(r)?;
                vec![p.phi, p.omega, p.kappa]
            }
            AdjustedRotation::Quaternion => UnitQuaternion::try_from_matrix(r)?.as_array().to_vec(),
        })
    }
}

impl std::fmt::Display for AdjustedRotation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl From<AdjustedRotation> for RotationKind {
    fn from(r: AdjustedRotation) -> RotationKind {
        r.kind()
    }
}

/// Why a rotation kind is not one an adjustment estimates.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NotAdjustable {
    /// Not a rotation kind at all.
    #[error(transparent)]
    Unknown(#[from] GeometryError),
    /// angle_axis: accepted by `colinear project`, not by an adjustment.
    #[error("angle_axis is not a rotation an adjustment estimates: use opk, pok or quaternion (angle_axis serves colinear project)")]
    AngleAxis,
}

impl TryFrom<RotationKind> for AdjustedRotation {
    type Error = NotAdjustable;

    fn try_from(kind: RotationKind) -> Result<Self, NotAdjustable> {
        match kind {
            RotationKind::Opk => Ok(AdjustedRotation::Opk),
            RotationKind::Pok => Ok(AdjustedRotation::Pok),
            RotationKind::Quaternion => Ok(AdjustedRotation::Quaternion),
            RotationKind::AngleAxis => Err(NotAdjustable::AngleAxis),
        }
    }
}

impl std::str::FromStr for AdjustedRotation {
    type Err = NotAdjustable;

    /// `opk`, `pok` or `quaternion`; `angle_axis` is refused by name.
    fn from_str(s: &str) -> Result<Self, NotAdjustable> {
        AdjustedRotation::try_from(s.parse::<RotationKind>()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_and_values_are_inverse_for_every_kind() {
        for kind in [
            AdjustedRotation::Opk,
            AdjustedRotation::Pok,
            AdjustedRotation::Quaternion,
        ] {
            let r = Opk::new(0.1, -0.2, 0.3).matrix();
            let v = kind.values(&r).unwrap();
            assert!((kind.matrix(&v).unwrap() - r).abs().max() < 1e-14, "{kind:?}");
        }
    }

    #[test]
    fn a_zero_quaternion_is_an_error_not_the_identity() {
        assert!(matches!(
            AdjustedRotation::Quaternion.matrix(&[0.0; 4]),
            Err(GeometryError::ZeroQuaternion)
        ));
        assert!(AdjustedRotation::Opk.matrix(&[0.0; 4]).is_err());
    }

    #[test]
    fn angle_axis_is_refused_by_name() {
        let e = "angle_axis".parse::<AdjustedRotation>().unwrap_err();
        assert_eq!(e, NotAdjustable::AngleAxis);
        assert!(e.to_string().contains("opk, pok or quaternion"), "{e}");
        assert!(matches!(
            "ypr".parse::<AdjustedRotation>(),
            Err(NotAdjustable::Unknown(_))
        ));
        assert_eq!("pok".parse::<AdjustedRotation>().unwrap(), AdjustedRotation::Pok);
    }
}
