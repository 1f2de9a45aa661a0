//! The lines of a line scanner's focal plane.

use super::LineScannerError;
use crate::{GeometryError, InteriorOrientation};

/// One CCD line: its focal-plane offset y (photo units, y up: forward
/// lines at y > 0 look ahead, backward lines at y < 0 behind) and the x
/// position of its pixels, `x(p) = Σ a_k p^k` (photo units; p the pixel
/// number from 0, the centre of pixel 0 at p = 0). A straight line of
/// pixels of size s centred on the principal point is `[−s (n − 1)/2, s]`;
/// a calibration's per-pixel table is fitted by a polynomial of the
/// degree it needs.
#[derive(Debug, Clone, PartialEq)]
pub struct CcdLine {
    /// Its name (`forward`, `nadir`, `backward`, …).
    pub name: String,
    /// Its y in the focal plane (photo units).
    pub y: f64,
    /// Coefficients a_0, a_1, … of x(p).
    pub x_of_pixel: Vec<f64>,
    /// Its number of pixels.
    pub pixels: usize,
}

/// The most pixels a CCD line may have: far above any sensor built (the
/// ADS100's lines have 20,000), low enough that a file's `pixels` cannot
/// make the checks run for minutes.
pub const MAX_LINE_PIXELS: usize = 1_000_000;

impl CcdLine {
    /// A line, checked: finite values, a polynomial whose derivative keeps
    /// one sign over the pixels (each x is seen by one pixel).
    pub fn new(name: &str, y: f64, x_of_pixel: Vec<f64>, pixels: usize) -> Result<Self, LineScannerError> {
        let bad = |problem| LineScannerError::PixelPolynomial {
            line: name.to_string(),
            problem,
        };
        if !y.is_finite() {
            return Err(bad("its y is not finite"));
        }
        if x_of_pixel.is_empty() || x_of_pixel.iter().any(|a| !a.is_finite()) {
            return Err(bad("x(pixel) needs finite coefficients a0, a1, …"));
        }
        if pixels < 2 {
            return Err(bad("a line needs 2 pixels or more"));
        }
        if pixels > MAX_LINE_PIXELS {
            return Err(bad("a line has at most 1,000,000 pixels (docs/reliability.md)"));
        }
        let line = CcdLine {
            name: name.to_string(),
            y,
            x_of_pixel,
            pixels,
        };
        // The derivative at every pixel and half-pixel keeps its sign.
        let d = (0..2 * pixels - 1).map(|k| line.dx_dpixel(0.5 * k as f64));
        let (rising, falling) = d.fold((true, true), |(r, f), v| (r && v > 0.0, f && v < 0.0));
        if !(rising || falling) {
            return Err(bad("x(pixel) is not monotone over the line's pixels"));
        }
        Ok(line)
    }

    /// x of pixel position p (Horner).
    pub fn x(&self, p: f64) -> f64 {
        self.x_of_pixel.iter().rev().fold(0.0, |acc, a| acc * p + a)
    }

    /// dx/dp.
    pub fn dx_dpixel(&self, p: f64) -> f64 {
        self.x_of_pixel
            .iter()
            .enumerate()
            .skip(1)
            .rev()
            .fold(0.0, |acc, (k, a)| acc * p + k as f64 * a)
    }

    /// The pixel position that sees x, if it is on the line (within half a
    /// pixel of its ends): Newton from the linear guess, at most 50 steps.
    pub fn pixel(&self, x: f64) -> Option<f64> {
        let last = (self.pixels - 1) as f64;
        let (x0, x1) = (self.x(0.0), self.x(last));
        let mut p = (x - x0) / (x1 - x0) * last;
        for _ in 0..50 {
            let step = (self.x(p) - x) / self.dx_dpixel(p);
            p -= step;
            if !p.is_finite() {
                return None;
            }
            if step.abs() < 1e-12 * (1.0 + p.abs()) {
                break;
            }
        }
        ((-0.5..=last + 0.5).contains(&p) && (self.x(p) - x).abs() < 1e-9 * (1.0 + x.abs())).then_some(p)
    }
}

/// A line scanner camera: principal distance c and its lines, all behind
/// one lens (the principal point at x = y = 0 of the focal plane).
#[derive(Debug, Clone, PartialEq)]
pub struct LineScannerCamera {
    /// The principal distance (photo units, > 0).
    pub c: f64,
    /// The lines.
    pub lines: Vec<CcdLine>,
}

impl LineScannerCamera {
    /// A camera, checked: c > 0, at least one line, names unique.
    pub fn new(c: f64, lines: Vec<CcdLine>) -> Result<Self, LineScannerError> {
        if !(c.is_finite() && c > 0.0) {
            return Err(GeometryError::InvalidPrincipalDistance { c }.into());
        }
        if lines.is_empty() {
            return Err(LineScannerError::Lines("it has no lines"));
        }
        for (i, l) in lines.iter().enumerate() {
            if lines[..i].iter().any(|m| m.name == l.name) {
                return Err(LineScannerError::Lines("two lines have one name"));
            }
        }
        Ok(LineScannerCamera { c, lines })
    }

    /// The line named `name`.
    pub fn line(&self, name: &str) -> Option<&CcdLine> {
        self.lines.iter().find(|l| l.name == name)
    }

    /// The frame interior orientation the lines share: c, principal point
    /// at 0 (each line's x(p) carries its offsets), no lens distortion
    /// (x(p) and y carry the calibration).
    pub fn interior(&self) -> Result<InteriorOrientation, GeometryError> {
        InteriorOrientation::new(self.c, 0.0, 0.0)
    }
}
