//! Angle units. Every angle is in radians inside colinear; units are converted
//! only at the edges (files, CLI, Python), where rad, deg and gon are accepted.

use crate::GeometryError;
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// A unit of plane angle accepted at colinear's edges.
///
/// A full circle is 2π rad = 360 deg = 400 gon.
///
/// ```
/// use colinear_geometry::AngleUnit;
/// assert!((AngleUnit::Gon.to_rad(100.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
/// assert_eq!("deg".parse::<AngleUnit>().unwrap(), AngleUnit::Deg);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum AngleUnit {
    /// Radians (the internal unit).
    #[default]
    Rad,
    /// Degrees, 360 to the circle.
    Deg,
    /// Gon (grad), 400 to the circle, the unit of continental photogrammetry.
    Gon,
}

impl AngleUnit {
    /// Radians per one of this unit.
    pub fn radians_per_unit(self) -> f64 {
        match self {
            AngleUnit::Rad => 1.0,
            AngleUnit::Deg => PI / 180.0,
            AngleUnit::Gon => PI / 200.0,
        }
    }

    /// Converts a value in this unit to radians.
    pub fn to_rad(self, value: f64) -> f64 {
        value * self.radians_per_unit()
    }

    /// Converts a value in radians to this unit.
    pub fn from_rad(self, radians: f64) -> f64 {
        radians / self.radians_per_unit()
    }

    /// The canonical short name: `"rad"`, `"deg"` or `"gon"`.
    pub fn name(self) -> &'static str {
        match self {
            AngleUnit::Rad => "rad",
            AngleUnit::Deg => "deg",
            AngleUnit::Gon => "gon",
        }
    }
}

impl fmt::Display for AngleUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for AngleUnit {
    type Err = GeometryError;

    /// Accepts exactly `rad`, `deg` and `gon`, the names the files and the
    /// results write (docs/conventions.md). Anything else, `degree`, `°`,
    /// `grad` or `rad ` included, is refused: one spelling per unit, the
    /// same everywhere.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "rad" => Ok(AngleUnit::Rad),
            "deg" => Ok(AngleUnit::Deg),
            "gon" => Ok(AngleUnit::Gon),
            _ => Err(GeometryError::UnknownAngleUnit(s.to_string())),
        }
    }
}
