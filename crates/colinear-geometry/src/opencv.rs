//! OpenCV's camera model (calib3d, `projectPoints`), the computer-vision
//! description of a camera, as colinear states it:
//!
//! ```text
//! camera frame (OpenCV): x right, y down, z forward;  p = (X, Y, Z), Z > 0
//! x' = X / Z,  y' = Y / Z,  r² = x'² + y'²
//! radial = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)
//! x'' = x' radial + 2 p1 x'y' + p2 (r² + 2x'²) + s1 r² + s2 r⁴
//! y'' = y' radial + p1 (r² + 2y'²) + 2 p2 x'y' + s3 r² + s4 r⁴
//! u = fx x'' + skew y'' + cx,   v = fy y'' + cy        (pixels)
//! ```
//!
//! Distortion acts forward, on the ideal normalised point (colinear's
//! photogrammetric model corrects the measured one instead). Pixel
//! coordinates have OpenCV's origin, the **centre** of the top-left pixel,
//! u right, v down; colinear's [`PixelGrid`](crate::PixelGrid) puts its
//! origin at that pixel's top-left corner, so `u_colinear = u_opencv + 0.5`.
//! OpenCV's `projectPoints` ignores the skew entry of its camera matrix;
//! here `skew` is the (0, 1) entry of K, zero for OpenCV's own cameras.
//!
//! colinear's photo space (x right, y up, z towards the projection centre)
//! is this frame turned half a turn about x: `p_opencv = diag(1, −1, −1)
//! p_photo` ([`opencv_from_photo_space`]); docs/conventions.md gives the
//! relation of the rotations.

use crate::GeometryError;
use nalgebra::{Matrix2, SMatrix, Vector2, Vector3};

/// The names of the parameters in their order.
pub const OPENCV_PARAMETERS: [&str; 17] = [
    "fx", "fy", "cx", "cy", "skew", "k1", "k2", "k3", "k4", "k5", "k6", "p1", "p2", "s1", "s2", "s3", "s4",
];

/// An OpenCV camera: focal lengths and principal point in pixels, skew,
/// the rational radial (k1..k6), tangential (p1, p2) and thin-prism (s1..s4)
/// distortion, as OpenCV orders them in its `distCoeffs` (k1, k2, p1, p2,
/// k3, k4, k5, k6, s1, s2, s3, s4) — see [`OpenCvCamera::from_opencv`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenCvCamera {
    /// Focal length along u, pixels (> 0).
    pub fx: f64,
    /// Focal length along v, pixels (> 0).
    pub fy: f64,
    /// Principal point u, pixels from the centre of the top-left pixel.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
    /// The (0, 1) entry of the camera matrix, pixels.
    pub skew: f64,
    /// Radial numerator k1, k2, k3 and denominator k4, k5, k6.
    pub k: [f64; 6],
    /// Tangential p1, p2.
    pub p: [f64; 2],
    /// Thin prism s1, s2 (u) and s3, s4 (v).
    pub s: [f64; 4],
}

/// The derivatives of a projected pixel.
#[derive(Debug, Clone, Copy)]
pub struct OpenCvJacobians {
    /// `∂(u, v)/∂(X, Y, Z)` of the point in the OpenCV camera frame.
    pub d_uv_d_point: SMatrix<f64, 2, 3>,
    /// `∂(u, v)/∂` the parameters, in the order of [`OPENCV_PARAMETERS`].
    pub d_uv_d_params: SMatrix<f64, 2, 17>,
}

/// A distorted normalised point with `∂(x'', y'')/∂(x', y')` and
/// `∂(x'', y'')/∂(k1..k6, p1, p2, s1..s4)`.
pub type Distorted = (Vector2<f64>, Matrix2<f64>, SMatrix<f64, 2, 12>);

/// A point of colinear's photo space (x right, y up, z back towards the
/// projection centre) in OpenCV's camera frame (x right, y down, z forward).
pub fn opencv_from_photo_space(p: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(p.x, -p.y, -p.z)
}

impl OpenCvCamera {
    /// A pinhole camera without distortion; fx, fy > 0, every value finite.
    pub fn pinhole(fx: f64, fy: f64, cx: f64, cy: f64) -> Result<Self, GeometryError> {
        Self::from_values(&[
            fx, fy, cx, cy, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        ])
    }

    /// From the values in the order of [`OPENCV_PARAMETERS`]; checks that
    /// they are finite and that fx, fy > 0.
    pub fn from_values(v: &[f64; 17]) -> Result<Self, GeometryError> {
        if let Some((i, &value)) = v.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(GeometryError::NonFinite {
                what: OPENCV_PARAMETERS[i],
                value,
            });
        }
        for (what, f) in [("focal length fx", v[0]), ("focal length fy", v[1])] {
            if f <= 0.0 {
                return Err(GeometryError::OutOfRange {
                    what,
                    value: f,
                    min: f64::MIN_POSITIVE,
                    max: f64::MAX,
                });
            }
        }
        Ok(OpenCvCamera {
            fx: v[0],
            fy: v[1],
            cx: v[2],
            cy: v[3],
            skew: v[4],
            k: [v[5], v[6], v[7], v[8], v[9], v[10]],
            p: [v[11], v[12]],
            s: [v[13], v[14], v[15], v[16]],
        })
    }

    /// From OpenCV's camera matrix K (row-major 3×3) and `distCoeffs` of
    /// length 4, 5, 8, 12 or 14 (k1, k2, p1, p2[, k3[, k4, k5, k6[, s1, s2,
    /// s3, s4[, τx, τy]]]]). The tilted-sensor τx, τy must be zero: that
    /// model is not represented.
    pub fn from_opencv(k_matrix: &[f64; 9], dist: &[f64]) -> Result<Self, GeometryError> {
        if ![4, 5, 8, 12, 14].contains(&dist.len()) {
            return Err(GeometryError::DistortionCount(dist.len()));
        }
        if dist.len() == 14 && (dist[12] != 0.0 || dist[13] != 0.0) {
            return Err(GeometryError::OutOfRange {
                what: "tilted-sensor coefficient τx or τy (not represented)",
                value: if dist[12] != 0.0 { dist[12] } else { dist[13] },
                min: 0.0,
                max: 0.0,
            });
        }
        // K = [[fx, skew, cx], [0, fy, cy], [0, 0, 1]]: anything else (a K
        // not normalised, not upper triangular) is refused, not misread.
        for (i, want) in [(3, 0.0), (6, 0.0), (7, 0.0), (8, 1.0)] {
            if k_matrix[i] != want {
                return Err(GeometryError::OutOfRange {
                    what: "camera matrix entry (of [[fx, skew, cx], [0, fy, cy], [0, 0, 1]])",
                    value: k_matrix[i],
                    min: want,
                    max: want,
                });
            }
        }
        let d = |i: usize| dist.get(i).copied().unwrap_or(0.0);
        Self::from_values(&[
            k_matrix[0],
            k_matrix[4],
            k_matrix[2],
            k_matrix[5],
            k_matrix[1],
            d(0),
            d(1),
            d(4),
            d(5),
            d(6),
            d(7),
            d(2),
            d(3),
            d(8),
            d(9),
            d(10),
            d(11),
        ])
    }

    /// OpenCV's camera matrix K, row-major `[[fx, skew, cx], [0, fy, cy],
    /// [0, 0, 1]]`.
    pub fn camera_matrix(&self) -> [f64; 9] {
        [self.fx, self.skew, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]
    }

    /// OpenCV's `distCoeffs` (the inverse of [`from_opencv`](Self::from_opencv)):
    /// 5 (k1, k2, p1, p2, k3) unless k4..k6 or s1..s4 are used, then 12.
    pub fn dist_coeffs(&self) -> Vec<f64> {
        let (k, p, s) = (self.k, self.p, self.s);
        let mut d = vec![k[0], k[1], p[0], p[1], k[2]];
        if k[3..].iter().chain(&s).any(|v| *v != 0.0) {
            d.extend([k[3], k[4], k[5], s[0], s[1], s[2], s[3]]);
        }
        d
    }

    /// The values in the order of [`OPENCV_PARAMETERS`].
    pub fn values(&self) -> [f64; 17] {
        let (k, p, s) = (self.k, self.p, self.s);
        [
            self.fx, self.fy, self.cx, self.cy, self.skew, k[0], k[1], k[2], k[3], k[4], k[5], p[0], p[1], s[0], s[1],
            s[2], s[3],
        ]
    }

    /// The distorted normalised point `(x'', y'')` of the ideal one
    /// `(x', y')`, with `∂(x'', y'')/∂(x', y')` and `∂(x'', y'')/∂(k1..k6,
    /// p1, p2, s1..s4)`. The denominator `1 + k4 r² + k5 r⁴ + k6 r⁶` must not
    /// vanish.
    pub fn distort(&self, xn: &Vector2<f64>) -> Result<Distorted, GeometryError> {
        let [k1, k2, k3, k4, k5, k6] = self.k;
        let [p1, p2] = self.p;
        let [s1, s2, s3, s4] = self.s;
        let (x, y) = (xn.x, xn.y);
        let r2 = x * x + y * y;
        let (r4, r6) = (r2 * r2, r2 * r2 * r2);
        let num = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
        let den = 1.0 + k4 * r2 + k5 * r4 + k6 * r6;
        if den.abs() < 1e-12 || !den.is_finite() {
            return Err(GeometryError::DistortionPole { x, y });
        }
        let radial = num / den;
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) + s1 * r2 + s2 * r4;
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y + s3 * r2 + s4 * r4;
        // d radial / d r², then the chain through r² = x² + y².
        let d_num = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r4;
        let d_den = k4 + 2.0 * k5 * r2 + 3.0 * k6 * r4;
        let d_radial = (d_num * den - num * d_den) / (den * den);
        let (dr2_dx, dr2_dy) = (2.0 * x, 2.0 * y);
        let thin_u = s1 + 2.0 * s2 * r2;
        let thin_v = s3 + 2.0 * s4 * r2;
        let jxx = radial + x * d_radial * dr2_dx + 2.0 * p1 * y + p2 * (dr2_dx + 4.0 * x) + thin_u * dr2_dx;
        let jxy = x * d_radial * dr2_dy + 2.0 * p1 * x + p2 * dr2_dy + thin_u * dr2_dy;
        let jyx = y * d_radial * dr2_dx + p1 * dr2_dx + 2.0 * p2 * y + thin_v * dr2_dx;
        let jyy = radial + y * d_radial * dr2_dy + p1 * (dr2_dy + 4.0 * y) + 2.0 * p2 * x + thin_v * dr2_dy;
        // ∂/∂k1..k3 = (x, y) r^{2i}/den, ∂/∂k4..k6 = −(x, y) radial r^{2i}/den.
        let powers = [r2, r4, r6];
        let mut d_coeffs = SMatrix::<f64, 2, 12>::zeros();
        for (i, &rp) in powers.iter().enumerate() {
            d_coeffs[(0, i)] = x * rp / den;
            d_coeffs[(1, i)] = y * rp / den;
            d_coeffs[(0, 3 + i)] = -x * radial * rp / den;
            d_coeffs[(1, 3 + i)] = -y * radial * rp / den;
        }
        d_coeffs[(0, 6)] = 2.0 * x * y;
        d_coeffs[(1, 6)] = r2 + 2.0 * y * y;
        d_coeffs[(0, 7)] = r2 + 2.0 * x * x;
        d_coeffs[(1, 7)] = 2.0 * x * y;
        d_coeffs[(0, 8)] = r2;
        d_coeffs[(0, 9)] = r4;
        d_coeffs[(1, 10)] = r2;
        d_coeffs[(1, 11)] = r4;
        Ok((Vector2::new(xd, yd), Matrix2::new(jxx, jxy, jyx, jyy), d_coeffs))
    }

    /// The normalised pixel `(x'', y'')` of a pixel: `K⁻¹ (u, v, 1)`.
    pub fn normalised(&self, uv: &Vector2<f64>) -> Vector2<f64> {
        let yd = (uv.y - self.cy) / self.fy;
        Vector2::new((uv.x - self.cx - self.skew * yd) / self.fx, yd)
    }

    /// The ideal normalised point `(x', y')` whose distortion is `xd`: the
    /// inverse of [`distort`](Self::distort), by Newton's method from
    /// `x' = x''` to [`DISTORT_TOLERANCE`](crate::distortion::DISTORT_TOLERANCE)
    /// (normalised units); a root the lens folds over (`det ≤ 0`) or none
    /// within [`DISTORT_MAX_ITERATIONS`](crate::distortion::DISTORT_MAX_ITERATIONS)
    /// is an error.
    pub fn undistort(&self, xd: &Vector2<f64>) -> Result<Vector2<f64>, GeometryError> {
        use crate::distortion::{DISTORT_MAX_ITERATIONS, DISTORT_TOLERANCE};
        let mut x = *xd;
        for _ in 0..DISTORT_MAX_ITERATIONS {
            let (f, j, _) = self.distort(&x)?;
            let r = f - xd;
            if r.norm() <= DISTORT_TOLERANCE * (1.0 + xd.norm()) {
                if j.determinant() > 0.0 {
                    return Ok(x);
                }
                break;
            }
            let Some(step) = j.try_inverse().map(|ji| ji * r) else {
                break;
            };
            x -= step;
        }
        Err(GeometryError::DistortionNotInvertible {
            x: xd.x,
            y: xd.y,
            iterations: DISTORT_MAX_ITERATIONS,
        })
    }

    /// The pixel of a point `p` of colinear's photo space, with its
    /// Jacobians, `∂(u, v)/∂p` in photo space: [`project`](Self::project)
    /// of `diag(1, −1, −1) p`, whose point columns y and z turn sign.
    pub fn project_photo_space(&self, p: &Vector3<f64>) -> Result<(Vector2<f64>, OpenCvJacobians), GeometryError> {
        let (uv, mut j) = self.project(&opencv_from_photo_space(p))?;
        for row in 0..2 {
            j.d_uv_d_point[(row, 1)] = -j.d_uv_d_point[(row, 1)];
            j.d_uv_d_point[(row, 2)] = -j.d_uv_d_point[(row, 2)];
        }
        Ok((uv, j))
    }

    /// The pixel of a point of the OpenCV camera frame (Z > 0: in front),
    /// with its Jacobians.
    pub fn project(&self, p: &Vector3<f64>) -> Result<(Vector2<f64>, OpenCvJacobians), GeometryError> {
        if !(p.z > 0.0 && p.z.is_finite()) {
            return Err(GeometryError::PointBehindCamera { depth: -p.z });
        }
        let iz = 1.0 / p.z;
        let xn = Vector2::new(p.x * iz, p.y * iz);
        let (xd, j_d, j_c) = self.distort(&xn)?;
        let uv = Vector2::new(self.fx * xd.x + self.skew * xd.y + self.cx, self.fy * xd.y + self.cy);
        // ∂(u, v)/∂(x'', y'') = [[fx, skew], [0, fy]]; ∂(x', y')/∂p.
        let k = Matrix2::new(self.fx, self.skew, 0.0, self.fy);
        let d_xn_d_p = SMatrix::<f64, 2, 3>::new(iz, 0.0, -p.x * iz * iz, 0.0, iz, -p.y * iz * iz);
        let d_uv_d_point = k * j_d * d_xn_d_p;
        let mut d_uv_d_params = SMatrix::<f64, 2, 17>::zeros();
        d_uv_d_params[(0, 0)] = xd.x;
        d_uv_d_params[(1, 1)] = xd.y;
        d_uv_d_params[(0, 2)] = 1.0;
        d_uv_d_params[(1, 3)] = 1.0;
        d_uv_d_params[(0, 4)] = xd.y;
        d_uv_d_params.fixed_view_mut::<2, 12>(0, 5).copy_from(&(k * j_c));
        Ok((
            uv,
            OpenCvJacobians {
                d_uv_d_point,
                d_uv_d_params,
            },
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numdiff;

    fn camera() -> OpenCvCamera {
        OpenCvCamera::from_values(&[
            1200.0, 1180.0, 640.5, 480.25, 0.7, -0.21, 0.09, -0.013, 0.02, -0.004, 0.001, 0.0012, -0.0008, 0.0005,
            -0.0002, 0.0003, 0.0001,
        ])
        .unwrap()
    }

    #[test]
    fn undistort_inverts_distort() {
        let c = camera();
        for (x, y) in [(0.0, 0.0), (0.3, -0.2), (-0.45, 0.35), (0.5, 0.4)] {
            let xn = Vector2::new(x, y);
            let (xd, _, _) = c.distort(&xn).unwrap();
            assert!((c.undistort(&xd).unwrap() - xn).norm() < 1e-12, "({x}, {y})");
        }
        let (uv, _) = c.project(&Vector3::new(0.2, 0.1, 1.0)).unwrap();
        let back = c.undistort(&c.normalised(&uv)).unwrap();
        assert!((back - Vector2::new(0.2, 0.1)).norm() < 1e-12);
    }

    #[test]
    fn without_distortion_it_is_the_pinhole() {
        let c = OpenCvCamera::pinhole(1000.0, 1000.0, 320.0, 240.0).unwrap();
        let (uv, _) = c.project(&Vector3::new(0.2, -0.1, 2.0)).unwrap();
        assert!((uv - Vector2::new(320.0 + 100.0, 240.0 - 50.0)).norm() < 1e-12);
    }

    #[test]
    fn the_point_jacobian_matches_numerical_differentiation() {
        let c = camera();
        let p = Vector3::new(0.31, -0.22, 1.7);
        let (_, j) = c.project(&p).unwrap();
        let f = |d: &Vector3<f64>| c.project(&(p + d)).unwrap().0;
        let numeric = numdiff::jacobian(f, 1e-3);
        assert!(numdiff::max_relative_error(&j.d_uv_d_point, &numeric, 1.0) < 1e-8);
    }

    #[test]
    fn the_parameter_jacobian_matches_numerical_differentiation() {
        let c = camera();
        let p = Vector3::new(-0.4, 0.27, 1.3);
        let (_, j) = c.project(&p).unwrap();
        let v = c.values();
        let f = |d: &SMatrix<f64, 17, 1>| {
            let mut w = v;
            for i in 0..17 {
                w[i] += d[i];
            }
            OpenCvCamera::from_values(&w).unwrap().project(&p).unwrap().0
        };
        let numeric = numdiff::jacobian(f, 1e-4);
        assert!(numdiff::max_relative_error(&j.d_uv_d_params, &numeric, 1.0) < 1e-7);
    }

    #[test]
    fn opencv_coefficient_order_is_read_as_opencv_writes_it() {
        // distCoeffs = (k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4)
        let k = [1200.0, 0.7, 640.5, 0.0, 1180.0, 480.25, 0.0, 0.0, 1.0];
        let d = [
            -0.21, 0.09, 0.0012, -0.0008, -0.013, 0.02, -0.004, 0.001, 0.0005, -0.0002, 0.0003, 0.0001,
        ];
        assert_eq!(OpenCvCamera::from_opencv(&k, &d).unwrap(), camera());
        let five = OpenCvCamera::from_opencv(&k, &d[..5]).unwrap();
        assert_eq!(five.k, [-0.21, 0.09, -0.013, 0.0, 0.0, 0.0]);
        assert!(OpenCvCamera::from_opencv(&k, &d[..6]).is_err());
        let mut tilted = [0.0; 14];
        tilted[12] = 0.01;
        assert!(OpenCvCamera::from_opencv(&k, &tilted).is_err());
        // A camera matrix that is not normalised or not upper triangular.
        let mut scaled = k;
        scaled[8] = 2.0;
        assert!(OpenCvCamera::from_opencv(&scaled, &d).is_err());
        let mut lower = k;
        lower[3] = 0.5;
        assert!(OpenCvCamera::from_opencv(&lower, &d).is_err());
    }

    #[test]
    fn behind_the_camera_and_bad_values_are_errors() {
        let c = camera();
        assert!(matches!(
            c.project(&Vector3::new(0.0, 0.0, -1.0)),
            Err(GeometryError::PointBehindCamera { .. })
        ));
        assert!(OpenCvCamera::pinhole(0.0, 1.0, 0.0, 0.0).is_err());
        assert!(OpenCvCamera::pinhole(f64::NAN, 1.0, 0.0, 0.0).is_err());
    }

    #[test]
    fn photo_space_turns_half_a_turn_about_x() {
        // A point straight ahead of the camera: photo z < 0, OpenCV Z > 0.
        let q = opencv_from_photo_space(&Vector3::new(1.0, 2.0, -10.0));
        assert_eq!(q, Vector3::new(1.0, -2.0, 10.0));
    }
}
