//! Interior orientation and the pixel grid.

use crate::{BrownDistortion, GeometryError};
use nalgebra::Vector2;

/// Interior orientation: principal distance `c` (> 0), principal point
/// `(x0, y0)` and lens distortion, in photo units (normally mm).
///
/// Photo coordinates have their origin at the fiducial centre (the image
/// centre for digital cameras), x right, y up, z towards the projection
/// centre; `(x0, y0, c)` is the projection centre in that frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InteriorOrientation {
    /// Principal distance (camera constant), > 0.
    pub c: f64,
    /// Principal point x.
    pub x0: f64,
    /// Principal point y.
    pub y0: f64,
    /// Lens distortion (correction form).
    pub distortion: BrownDistortion,
}

impl InteriorOrientation {
    /// Without distortion; checks that c is finite and > 0 and x0, y0 finite.
    pub fn new(c: f64, x0: f64, y0: f64) -> Result<Self, GeometryError> {
        Self::with_distortion(c, x0, y0, BrownDistortion::none())
    }

    /// With distortion; checks every value.
    /// c, x0, y0 and the distortion at the radius c must lie within
    /// [`limits`](crate::limits).
    pub fn with_distortion(c: f64, x0: f64, y0: f64, distortion: BrownDistortion) -> Result<Self, GeometryError> {
        use crate::limits::{within, MAX_AFFINITY, MAX_DISTORTION_AT_C, MAX_PHOTO_COORDINATE, MAX_PRINCIPAL_DISTANCE};
        if !(c.is_finite() && c > 0.0) {
            return Err(GeometryError::InvalidPrincipalDistance { c });
        }
        within("principal distance c", c, MAX_PRINCIPAL_DISTANCE)?;
        within("principal point x0", x0, MAX_PHOTO_COORDINATE)?;
        within("principal point y0", y0, MAX_PHOTO_COORDINATE)?;
        if let Some(&value) = distortion.to_array().iter().find(|v| !v.is_finite()) {
            return Err(GeometryError::NonFinite {
                what: "distortion coefficient",
                value,
            });
        }
        let BrownDistortion {
            k1,
            k2,
            k3,
            p1,
            p2,
            b1,
            b2,
            aspect,
        } = distortion;
        within("affinity b1", b1, MAX_AFFINITY)?;
        within("shear b2", b2, MAX_AFFINITY)?;
        within("aspect", aspect, MAX_AFFINITY)?;
        let r2 = c * c;
        let radial = (k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2).abs();
        within("radial distortion at the radius c", radial, MAX_DISTORTION_AT_C)?;
        within(
            "decentring distortion at the radius c",
            (p1.abs() + p2.abs()) * c,
            MAX_DISTORTION_AT_C,
        )?;
        Ok(InteriorOrientation { c, x0, y0, distortion })
    }

    /// Reduced ideal coordinates `(x', y')` of a measured photo point:
    /// subtract the principal point, then apply the distortion correction.
    pub fn reduced_ideal_from_photo(&self, xy_in_photo: &Vector2<f64>) -> Vector2<f64> {
        let xd = xy_in_photo - Vector2::new(self.x0, self.y0);
        self.distortion.undistort(&xd)
    }

    /// The measured photo point of reduced ideal coordinates (inverse of
    /// [`reduced_ideal_from_photo`](Self::reduced_ideal_from_photo)).
    pub fn photo_from_reduced_ideal(&self, reduced: &Vector2<f64>) -> Result<Vector2<f64>, GeometryError> {
        Ok(self.distortion.distort(reduced)? + Vector2::new(self.x0, self.y0))
    }
}

/// The pixel grid of a digital photo and its map to photo coordinates.
///
/// Pixel coordinates (u, v): u along a row to the right, v down the
/// columns, **origin at the top-left corner of the top-left pixel**, so that
/// the centre of pixel (column i, row j) is (i + 0.5, j + 0.5). Photo
/// coordinates: y up, origin at `(u_origin, v_origin)` in pixels:
///
/// ```text
/// x = (u − u_origin) · pixel_size_x,   y = (v_origin − v) · pixel_size_y
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelGrid {
    /// Pixel width in photo units.
    pub pixel_size_x: f64,
    /// Pixel height in photo units.
    pub pixel_size_y: f64,
    /// Where the photo-coordinate origin lies, u in pixels.
    pub u_origin: f64,
    /// Where the photo-coordinate origin lies, v in pixels.
    pub v_origin: f64,
}

impl PixelGrid {
    /// Origin at the image centre `(width/2, height/2)` (the fiducial centre
    /// of a digital camera), square pixels.
    pub fn centred(width_px: f64, height_px: f64, pixel_size: f64) -> Result<Self, GeometryError> {
        Self::new(pixel_size, pixel_size, 0.5 * width_px, 0.5 * height_px)
    }

    /// Any origin and pixel size; checks the sizes are finite and > 0.
    pub fn new(pixel_size_x: f64, pixel_size_y: f64, u_origin: f64, v_origin: f64) -> Result<Self, GeometryError> {
        if !(pixel_size_x.is_finite() && pixel_size_x > 0.0 && pixel_size_y.is_finite() && pixel_size_y > 0.0) {
            return Err(GeometryError::InvalidPixelSize {
                x: pixel_size_x,
                y: pixel_size_y,
            });
        }
        for (what, v) in [("pixel origin u", u_origin), ("pixel origin v", v_origin)] {
            if !v.is_finite() {
                return Err(GeometryError::NonFinite { what, value: v });
            }
        }
        Ok(PixelGrid {
            pixel_size_x,
            pixel_size_y,
            u_origin,
            v_origin,
        })
    }

    /// Photo coordinates (y up) of pixel coordinates (v down).
    pub fn photo_from_pixel(&self, uv: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            (uv.x - self.u_origin) * self.pixel_size_x,
            (self.v_origin - uv.y) * self.pixel_size_y,
        )
    }

    /// Pixel coordinates (v down) of photo coordinates (y up).
    pub fn pixel_from_photo(&self, xy: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            self.u_origin + xy.x / self.pixel_size_x,
            self.v_origin - xy.y / self.pixel_size_y,
        )
    }
}
