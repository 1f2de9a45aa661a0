//! The documented range of inputs (docs/reliability.md). Finite is not
//! enough: 1e308 is finite, and a coordinate of that size overflows the
//! first product it enters, so that a task would iterate on infinities or
//! report a "degenerate configuration". Every value entering a task is
//! checked against these bounds before any geometry; beyond them it is an
//! input error naming the value.

use crate::GeometryError;

/// |object coordinate| (object units): beyond any Earth-fixed frame in
/// metres (the Earth's radius is 6.4e6 m) and far beyond any survey.
pub const MAX_OBJECT_COORDINATE: f64 = 1e9;

/// |photo coordinate| and |principal point| (photo units): a million
/// pixels or a kilometre of film.
pub const MAX_PHOTO_COORDINATE: f64 = 1e6;

/// The principal distance c (photo units).
pub const MAX_PRINCIPAL_DISTANCE: f64 = 1e6;

/// The a-priori sigma of a photo coordinate (photo units): below 1e-12
/// its weight 1/σ² overflows the normal equations' range of magnitudes
/// (1e-300 gave infinite covariances), above 1e6 it weighs nothing.
pub const SIGMA_RANGE: (f64, f64) = (1e-12, 1e6);

/// Checks an a-priori sigma against [`SIGMA_RANGE`].
pub fn sigma(what: &'static str, value: f64) -> Result<f64, GeometryError> {
    let (lo, hi) = SIGMA_RANGE;
    if !(value.is_finite() && value > 0.0) {
        return Err(GeometryError::NonFinite { what, value });
    }
    if !(lo..=hi).contains(&value) {
        return Err(GeometryError::OutOfRange {
            what,
            value,
            min: lo,
            max: hi,
        });
    }
    Ok(value)
}

/// |rotation parameter| in its unit: an angle of a million radians (or
/// degrees, or gon) is no orientation, and a quaternion component that
/// large overflows its norm.
pub const MAX_ROTATION_PARAMETER: f64 = 1e6;

/// The largest relative radial or decentring correction at the radius c
/// (a 45° field angle): `|k1 c² + k2 c⁴ + k3 c⁶|` and `(|p1| + |p2|) c`.
/// A wide-angle lens corrects a few per cent there; a long lens, whose
/// format ends far inside c, extrapolates its k2 to some tens. A million is
/// no lens at all, and refuses coefficients that overflow.
pub const MAX_DISTORTION_AT_C: f64 = 1e6;

/// |b1|, |b2| and |aspect| of [`BrownDistortion`](crate::BrownDistortion):
/// a real sensor's affinity is some 1e-4; a half is no camera and keeps
/// `1 + aspect` away from zero, where the correction would fold the format.
pub const MAX_AFFINITY: f64 = 0.5;

/// `value` if it is finite and within `±limit`, else the error naming
/// `what`.
pub fn within(what: &'static str, value: f64, limit: f64) -> Result<f64, GeometryError> {
    if !value.is_finite() {
        return Err(GeometryError::NonFinite { what, value });
    }
    if value.abs() > limit {
        return Err(GeometryError::OutOfRange {
            what,
            value,
            min: -limit,
            max: limit,
        });
    }
    Ok(value)
}

/// Checks every component of an object point.
pub fn object_point(p: &nalgebra::Vector3<f64>) -> Result<(), GeometryError> {
    for &v in p.iter() {
        within("object coordinate", v, MAX_OBJECT_COORDINATE)?;
    }
    Ok(())
}

/// Checks both components of a photo point.
pub fn photo_point(p: &nalgebra::Vector2<f64>) -> Result<(), GeometryError> {
    for &v in p.iter() {
        within("photo coordinate", v, MAX_PHOTO_COORDINATE)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_but_absurd_values_are_out_of_range() {
        assert!(within("x", 6.4e6, MAX_OBJECT_COORDINATE).is_ok());
        assert!(matches!(
            within("x", 1e308, MAX_OBJECT_COORDINATE),
            Err(GeometryError::OutOfRange { value, .. }) if value == 1e308
        ));
        assert!(matches!(
            within("x", f64::NAN, 1.0),
            Err(GeometryError::NonFinite { .. })
        ));
        assert!(object_point(&nalgebra::Vector3::new(0.0, -1e12, 0.0)).is_err());
        assert!(photo_point(&nalgebra::Vector2::new(1e5, -1e5)).is_ok());
    }
}
