//! Conversion between the two descriptions of a camera (#16 item 3):
//! colinear's photogrammetric interior orientation (c, x0, y0 and Brown's
//! correction of the measured point, mm, y up) and OpenCV's (fx, fy, cx, cy,
//! skew and forward distortion of the ideal point, pixels, v down), over an
//! image format whose photo origin is the image centre.
//!
//! **Exact** where a pure relabelling exists: no lens distortion (OpenCV's
//! k, p, s terms; colinear's k, p). Then `c = fy·ps`, `x0 = (cx + ½ −
//! w/2)·ps`, `y0 = (h/2 − cy − ½)·ps`, and fx ≠ fy and the skew are
//! Fraser's `b1 = fy/fx − 1`, `b2 = skew/fx` (ps the pixel size, w × h the
//! format; the ½ is OpenCV's pixel-centre origin against colinear's corner
//! origin, docs/conventions.md). colinear's aspect goes to fx as b1 does.
//!
//! **Otherwise a least-squares fit** of the target model to the source
//! camera's rays through a grid of pixels covering the format (Gauss–Newton
//! on c, x0, y0, k1, k2, k3, p1, p2, b1, b2; or on f = fx = fy (fx, fy and
//! skew where the camera has b1, b2 or an aspect), cx, cy, k1, k2, p1, p2,
//! k3), reporting the largest and the RMS difference **in pixels** between
//! where the two cameras image the same rays, over the grid.

use colinear_geometry::opencv::OpenCvCamera;
use colinear_geometry::{BrownDistortion, GeometryError, InteriorOrientation, Vector2, Vector3};
use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// The image format shared by both descriptions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageFormat {
    /// Width in pixels.
    pub width: f64,
    /// Height in pixels.
    pub height: f64,
    /// Pixel size in photo units (mm), square pixels.
    pub pixel_size: f64,
}

/// A converted camera and how well it reproduces the source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Converted<T> {
    /// The camera in the target description.
    pub camera: T,
    /// A pure relabelling (the residuals are rounding).
    pub exact: bool,
    /// Largest image distance between the two cameras' pixels of one ray,
    /// over the grid (pixels).
    pub max_residual_px: f64,
    /// Their RMS (pixels).
    pub rms_residual_px: f64,
}

/// Why a conversion failed.
#[derive(Debug, Error)]
pub enum ConvertError {
    /// The format is not a positive width, height and pixel size.
    #[error("image format {width} x {height} px of {pixel_size} mm: every value must be finite and > 0")]
    Format {
        /// Width.
        width: f64,
        /// Height.
        height: f64,
        /// Pixel size.
        pixel_size: f64,
    },
    /// A camera's geometry failed on the grid (its distortion not invertible
    /// inside the format, a pole of the rational model).
    #[error("{0}")]
    Geometry(#[from] GeometryError),
    /// The fit's normal equations are singular: the grid does not determine
    /// the target camera (a degenerate format).
    #[error("the least-squares fit of the camera is singular: the image format does not determine it")]
    Singular,
    /// The fit did not settle.
    #[error("the least-squares fit of the camera did not converge in {0} iterations")]
    NotConverged(usize),
}

/// Grid points per side over the format.
const GRID: usize = 25;
/// Gauss–Newton iterations at most.
const MAX_ITERATIONS: usize = 50;

impl ImageFormat {
    fn check(&self) -> Result<(), ConvertError> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if ok(self.width) && ok(self.height) && ok(self.pixel_size) {
            Ok(())
        } else {
            Err(ConvertError::Format {
                width: self.width,
                height: self.height,
                pixel_size: self.pixel_size,
            })
        }
    }

    /// Pixel centres (OpenCV's convention) of a grid covering the format.
    fn grid(&self) -> Vec<Vector2<f64>> {
        let at = |i: usize, n: f64| (n - 1.0) * i as f64 / (GRID - 1) as f64;
        (0..GRID)
            .flat_map(|i| (0..GRID).map(move |j| (i, j)))
            .map(|(i, j)| Vector2::new(at(i, self.width), at(j, self.height)))
            .collect()
    }

    /// Photo coordinates (mm, y up, origin at the image centre) of an
    /// OpenCV pixel (origin at the centre of the top-left pixel).
    pub fn photo(&self, uv: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            (uv.x + 0.5 - 0.5 * self.width) * self.pixel_size,
            (0.5 * self.height - uv.y - 0.5) * self.pixel_size,
        )
    }
}

/// The ideal normalised ray `(x', y')` (OpenCV frame: X/Z, Y/Z) of a
/// measured photo point through a photogrammetric camera.
fn ray_of_photogrammetric(io: &InteriorOrientation, xy: &Vector2<f64>) -> Vector2<f64> {
    let xu = io.distortion.undistort(&(xy - Vector2::new(io.x0, io.y0)));
    // x_u = −c Nx/D with photo space (x', −y', −1): x_u = c x', y_u = −c y'.
    Vector2::new(xu.x / io.c, -xu.y / io.c)
}

/// The OpenCV pixel at which a photogrammetric camera images the ray.
fn pixel_of_photogrammetric(
    io: &InteriorOrientation,
    f: &ImageFormat,
    ray: &Vector2<f64>,
) -> Result<Vector2<f64>, GeometryError> {
    let xu = Vector2::new(io.c * ray.x, -io.c * ray.y);
    let xy = io.distortion.distort(&xu)? + Vector2::new(io.x0, io.y0);
    Ok(Vector2::new(
        xy.x / f.pixel_size + 0.5 * f.width - 0.5,
        0.5 * f.height - xy.y / f.pixel_size - 0.5,
    ))
}

/// Largest and RMS distance between the pixels two cameras give the rays.
fn spread(
    pairs: impl Iterator<Item = Result<(Vector2<f64>, Vector2<f64>), GeometryError>>,
) -> Result<(f64, f64), GeometryError> {
    let (mut max, mut sum, mut n) = (0.0f64, 0.0, 0usize);
    for p in pairs {
        let (a, b) = p?;
        let d = (a - b).norm();
        max = max.max(d);
        sum += d * d;
        n += 1;
    }
    Ok((max, (sum / n.max(1) as f64).sqrt()))
}

/// Gauss–Newton on `theta` for the residuals and Jacobian that `eval`
/// stacks, with step halving where a step raises the sum of squares; done
/// when a step changes it by less than 1e-13 of itself (the fit of one
/// model to another leaves a residual, so the steps shrink only linearly).
fn gauss_newton(
    theta: &mut DVector<f64>,
    eval: impl Fn(&DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>), GeometryError>,
) -> Result<(), ConvertError> {
    let (mut r, mut j) = eval(theta)?;
    let mut cost = r.norm_squared();
    for _ in 0..MAX_ITERATIONS {
        let n = j.transpose() * &j;
        let g = j.transpose() * &r;
        // Columns scaled to unit norm: the unknowns differ by many orders.
        let scale = DVector::from_iterator(n.nrows(), (0..n.nrows()).map(|i| n[(i, i)].sqrt().max(1e-300)));
        let ns = DMatrix::from_fn(n.nrows(), n.ncols(), |a, b| n[(a, b)] / (scale[a] * scale[b]));
        let gs = DVector::from_iterator(g.len(), (0..g.len()).map(|a| g[a] / scale[a]));
        let Some(chol) = nalgebra::Cholesky::new(ns) else {
            return Err(ConvertError::Singular);
        };
        let step = DVector::from_iterator(g.len(), chol.solve(&gs).iter().zip(scale.iter()).map(|(s, c)| -s / c));
        let mut t = 1.0;
        let accepted = loop {
            let trial = &*theta + &step * t;
            if let Ok((rt, jt)) = eval(&trial) {
                let c = rt.norm_squared();
                if c <= cost {
                    break Some((trial, rt, jt, c));
                }
            }
            t *= 0.5;
            if t < 1e-6 {
                break None;
            }
        };
        let Some((trial, rt, jt, c)) = accepted else {
            // No step lowers the cost: the minimum, to rounding.
            return Ok(());
        };
        let change = cost - c;
        *theta = trial;
        (r, j, cost) = (rt, jt, c);
        if change <= 1e-13 * cost.max(1e-300) || cost == 0.0 {
            return Ok(());
        }
    }
    Err(ConvertError::NotConverged(MAX_ITERATIONS))
}

/// The OpenCV pinhole (fx, fy, cx, cy, skew) that images as the
/// photogrammetric camera does without Brown's terms: with its b1, b2 and
/// aspect, `x_u = (1 + b1)(1 + aspect) x_d + b2 y_d`, `y_u = y_d` against
/// OpenCV's `u − cx = fx x' + skew y'`, `v − cy = fy y'`:
/// `fy = c/ps`, `fx = fy / ((1 + b1)(1 + aspect))`, `skew = b2 fx`.
fn relabelled_opencv(io: &InteriorOrientation, f: &ImageFormat) -> Result<OpenCvCamera, ConvertError> {
    let ps = f.pixel_size;
    let d = &io.distortion;
    let fy = io.c / ps;
    let fx = fy / ((1.0 + d.b1) * (1.0 + d.aspect));
    let mut cam = OpenCvCamera::pinhole(
        fx,
        fy,
        io.x0 / ps + 0.5 * f.width - 0.5,
        0.5 * f.height - io.y0 / ps - 0.5,
    )?;
    cam.skew = d.b2 * fx;
    Ok(OpenCvCamera::from_values(&cam.values())?)
}

/// OpenCV's description of a photogrammetric camera: exact without Brown's
/// terms (b1, b2 and the aspect are fx ≠ fy and skew, see
/// [`relabelled_opencv`]), else cx, cy, k1, k2, p1, p2, k3 fitted with
/// f = fx = fy, or with fx, fy and skew where the camera has b1, b2 or an
/// aspect.
pub fn opencv_from_photogrammetric(
    io: &InteriorOrientation,
    f: &ImageFormat,
) -> Result<Converted<OpenCvCamera>, ConvertError> {
    f.check()?;
    let relabelled = relabelled_opencv(io, f)?;
    let grid = f.grid();
    let rays: Vec<Vector2<f64>> = grid.iter().map(|uv| ray_of_photogrammetric(io, &f.photo(uv))).collect();
    let d = &io.distortion;
    let exact = [d.k1, d.k2, d.k3, d.p1, d.p2].iter().all(|&v| v == 0.0);
    let affine = d.b1 != 0.0 || d.b2 != 0.0 || d.aspect != 0.0;
    let camera = if exact {
        relabelled
    } else {
        // θ = (fx, [fy, skew,] cx, cy, k1, k2, p1, p2, k3): columns of
        // OPENCV_PARAMETERS; fy = fx and skew = 0 without affinity.
        let columns: &[usize] = if affine {
            &[0, 1, 4, 2, 3, 5, 6, 11, 12, 7]
        } else {
            &[0, 2, 3, 5, 6, 11, 12, 7]
        };
        let build = |t: &DVector<f64>| {
            let mut v = relabelled.values();
            for (k, &c) in columns.iter().enumerate() {
                v[c] = t[k];
            }
            if !affine {
                v[1] = t[0];
            }
            OpenCvCamera::from_values(&v)
        };
        let start = relabelled.values();
        let mut theta = DVector::from_iterator(
            columns.len(),
            columns.iter().map(|&c| if c >= 5 { 0.0 } else { start[c] }),
        );
        gauss_newton(&mut theta, |t| {
            let cam = build(t)?;
            let mut r = DVector::zeros(2 * rays.len());
            let mut j = DMatrix::zeros(2 * rays.len(), columns.len());
            for (i, (ray, uv)) in rays.iter().zip(&grid).enumerate() {
                let (p, jac) = cam.project(&Vector3::new(ray.x, ray.y, 1.0))?;
                for row in 0..2 {
                    r[2 * i + row] = p[row] - uv[row];
                    for (k, &c) in columns.iter().enumerate() {
                        j[(2 * i + row, k)] = jac.d_uv_d_params[(row, c)];
                    }
                    if !affine {
                        j[(2 * i + row, 0)] += jac.d_uv_d_params[(row, 1)];
                    }
                }
            }
            Ok((r, j))
        })?;
        build(&theta)?
    };
    let (max, rms) = spread(rays.iter().zip(&grid).map(|(ray, uv)| {
        let (p, _) = camera.project(&Vector3::new(ray.x, ray.y, 1.0))?;
        Ok((p, *uv))
    }))?;
    Ok(Converted {
        camera,
        exact,
        max_residual_px: max,
        rms_residual_px: rms,
    })
}

/// The distortion-free photogrammetric camera of an OpenCV camera's
/// pinhole over the format: `c = fy·ps`, `(x0, y0)` the photo coordinates of
/// `(cx, cy)`, `b1 = fy/fx − 1` and `b2 = skew/fx` (the inverse of
/// [`relabelled_opencv`], the aspect zero). The exact relabelling where
/// the OpenCV camera has no distortion.
pub fn relabelled_photogrammetric(cv: &OpenCvCamera, f: &ImageFormat) -> Result<InteriorOrientation, ConvertError> {
    f.check()?;
    let pp = f.photo(&Vector2::new(cv.cx, cv.cy));
    let affinity = BrownDistortion {
        b1: cv.fy / cv.fx - 1.0,
        b2: cv.skew / cv.fx,
        ..BrownDistortion::none()
    };
    Ok(InteriorOrientation::with_distortion(
        cv.fy * f.pixel_size,
        pp.x,
        pp.y,
        affinity,
    )?)
}

/// colinear's photogrammetric description of an OpenCV camera: exact for a
/// distortion-free camera (fx ≠ fy and skew are b1 and b2, see
/// [`relabelled_photogrammetric`]), else c, x0, y0, k1, k2, k3, p1, p2, b1,
/// b2 fitted (k4..k6 and s1..s4 have no photogrammetric parameter: they
/// show in the residual).
pub fn photogrammetric_from_opencv(
    cv: &OpenCvCamera,
    f: &ImageFormat,
) -> Result<Converted<InteriorOrientation>, ConvertError> {
    f.check()?;
    let relabelled = relabelled_photogrammetric(cv, f)?;
    let grid = f.grid();
    let rays: Vec<Vector2<f64>> = grid
        .iter()
        .map(|uv| cv.undistort(&cv.normalised(uv)))
        .collect::<Result<_, _>>()?;
    let v = cv.values();
    let exact = v[5..].iter().all(|&d| d == 0.0);
    let io = if exact {
        relabelled
    } else {
        let measured: Vec<Vector2<f64>> = grid.iter().map(|uv| f.photo(uv)).collect();
        // θ = (c, x0, y0, k1, k2, k3, p1, p2, b1, b2), the aspect zero.
        const N: usize = 10;
        let build = |t: &DVector<f64>| {
            let mut d = [0.0; 8];
            d[..7].copy_from_slice(&t.as_slice()[3..N]);
            InteriorOrientation::with_distortion(t[0], t[1], t[2], BrownDistortion::from_array(d))
        };
        let r = &relabelled;
        let mut theta = DVector::from_vec(vec![
            r.c,
            r.x0,
            r.y0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            r.distortion.b1,
            r.distortion.b2,
        ]);
        // Residual in the corrected frame: x_d + Δ(x_d) − (c x', −c y'),
        // x_d the measured point reduced to the principal point.
        gauss_newton(&mut theta, |t| {
            let io = build(t)?;
            let mut r = DVector::zeros(2 * rays.len());
            let mut j = DMatrix::zeros(2 * rays.len(), N);
            for (i, (ray, xy)) in rays.iter().zip(&measured).enumerate() {
                let xd = xy - Vector2::new(io.x0, io.y0);
                let corr = io.distortion.correction(&xd);
                let ideal = Vector2::new(io.c * ray.x, -io.c * ray.y);
                let res = xd + corr.delta - ideal;
                let jd = corr.d_undistorted_d_distorted;
                for row in 0..2 {
                    r[2 * i + row] = res[row];
                    j[(2 * i + row, 0)] = -[ray.x, -ray.y][row];
                    j[(2 * i + row, 1)] = -jd[(row, 0)];
                    j[(2 * i + row, 2)] = -jd[(row, 1)];
                    for k in 0..N - 3 {
                        j[(2 * i + row, 3 + k)] = corr.d_undistorted_d_params[(row, k)];
                    }
                }
            }
            Ok((r, j))
        })?;
        build(&theta)?
    };
    let (max, rms) = spread(
        rays.iter()
            .zip(&grid)
            .map(|(ray, uv)| Ok((pixel_of_photogrammetric(&io, f, ray)?, *uv))),
    )?;
    Ok(Converted {
        camera: io,
        exact,
        max_residual_px: max,
        rms_residual_px: rms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const FORMAT: ImageFormat = ImageFormat {
        width: 4000.0,
        height: 3000.0,
        pixel_size: 0.004,
    };

    #[test]
    fn a_pinhole_is_relabelled_exactly_both_ways() {
        let io = InteriorOrientation::new(24.0, 0.012, -0.031).unwrap();
        let cv = opencv_from_photogrammetric(&io, &FORMAT).unwrap();
        assert!(cv.exact && cv.max_residual_px < 1e-9, "{cv:?}");
        assert_eq!(cv.camera.fx, 6000.0);
        assert!((cv.camera.cx - (2000.0 + 3.0 - 0.5)).abs() < 1e-9);
        assert!((cv.camera.cy - (1500.0 + 7.75 - 0.5)).abs() < 1e-9);
        let back = photogrammetric_from_opencv(&cv.camera, &FORMAT).unwrap();
        assert!(back.exact && back.max_residual_px < 1e-9);
        assert!((back.camera.c - io.c).abs() < 1e-12);
        assert!((back.camera.x0 - io.x0).abs() < 1e-12 && (back.camera.y0 - io.y0).abs() < 1e-12);
    }

    #[test]
    fn a_distorted_camera_is_fitted_and_its_residual_is_what_the_cameras_differ_by() {
        let io = InteriorOrientation::with_distortion(
            24.0,
            0.012,
            -0.031,
            BrownDistortion::brown([2.0e-4, -3.0e-7, 0.0, 1.0e-5, -2.0e-5]),
        )
        .unwrap();
        let cv = opencv_from_photogrammetric(&io, &FORMAT).unwrap();
        assert!(!cv.exact);
        // Forward and correction forms differ: small but not zero.
        assert!(cv.max_residual_px > 1e-6 && cv.max_residual_px < 0.5, "{cv:?}");
        // The residual is the image distance at points off the grid too.
        for (u, v) in [(123.4, 2871.2), (3999.0, 0.0), (2500.5, 1700.25)] {
            let uv = Vector2::new(u, v);
            let ray = ray_of_photogrammetric(&io, &FORMAT.photo(&uv));
            let (p, _) = cv.camera.project(&Vector3::new(ray.x, ray.y, 1.0)).unwrap();
            assert!((p - uv).norm() <= 1.5 * cv.max_residual_px + 1e-9, "({u}, {v})");
        }
        // And back: the photogrammetric fit of that OpenCV camera is the
        // original camera to the same order.
        let back = photogrammetric_from_opencv(&cv.camera, &FORMAT).unwrap();
        assert!(!back.exact && back.max_residual_px < 0.5);
        assert!((back.camera.c - io.c).abs() < 1e-3, "{:?}", back.camera);
    }

    /// fx ≠ fy and skew are Fraser's b1 and b2: a pinhole with both is
    /// relabelled exactly, both ways, and so is the aspect.
    #[test]
    fn fx_fy_and_skew_are_b1_and_b2_exactly() {
        let mut cv = OpenCvCamera::pinhole(6000.0, 6060.0, 1999.5, 1499.5).unwrap();
        cv.skew = 1.5;
        let pg = photogrammetric_from_opencv(&cv, &FORMAT).unwrap();
        assert!(pg.exact && pg.max_residual_px < 1e-9, "{pg:?}");
        let d = pg.camera.distortion;
        assert!(
            (d.b1 - 0.01).abs() < 1e-15 && (d.b2 - 1.5 / 6000.0).abs() < 1e-15,
            "{d:?}"
        );
        assert!((pg.camera.c - 6060.0 * 0.004).abs() < 1e-12);
        let back = opencv_from_photogrammetric(&pg.camera, &FORMAT).unwrap();
        assert!(back.exact && back.max_residual_px < 1e-9, "{back:?}");
        for (a, b) in back.camera.values().iter().zip(cv.values()) {
            assert!((a - b).abs() < 1e-9 * b.abs().max(1.0), "{a} {b}");
        }
        let aspect = InteriorOrientation::with_distortion(
            24.0,
            0.0,
            0.0,
            BrownDistortion {
                aspect: 4e-4,
                ..BrownDistortion::none()
            },
        )
        .unwrap();
        let cv = opencv_from_photogrammetric(&aspect, &FORMAT).unwrap();
        assert!(cv.exact && cv.max_residual_px < 1e-9, "{cv:?}");
        assert!((cv.camera.fy / cv.camera.fx - 1.0004).abs() < 1e-12);
    }

    /// With the lens and the affinity, the fit takes fx, fy and skew and
    /// leaves the residual of forward against correction form only.
    #[test]
    fn an_affine_distorted_camera_is_fitted_with_fx_fy_and_skew() {
        let io = InteriorOrientation::with_distortion(
            24.0,
            0.012,
            -0.031,
            BrownDistortion {
                b1: 5e-4,
                b2: -2e-4,
                ..BrownDistortion::brown([2.0e-4, -3.0e-7, 0.0, 1.0e-5, -2.0e-5])
            },
        )
        .unwrap();
        let cv = opencv_from_photogrammetric(&io, &FORMAT).unwrap();
        assert!(!cv.exact && cv.max_residual_px < 0.5, "{cv:?}");
        assert!(cv.camera.fx != cv.camera.fy && cv.camera.skew != 0.0);
        let back = photogrammetric_from_opencv(&cv.camera, &FORMAT).unwrap();
        assert!(back.max_residual_px < 0.5, "{back:?}");
        let d = back.camera.distortion;
        assert!((d.b1 - 5e-4).abs() < 2e-5 && (d.b2 + 2e-4).abs() < 2e-5, "{d:?}");
    }

    #[test]
    fn what_the_photogrammetric_model_cannot_express_shows_in_the_residual() {
        // The thin prism (s1 r² added to x, s3 r² to y) has no
        // photogrammetric term.
        let mut v = OpenCvCamera::pinhole(6000.0, 6000.0, 1999.5, 1499.5).unwrap().values();
        v[13] = 2e-2;
        v[15] = -2e-2;
        let cv = OpenCvCamera::from_values(&v).unwrap();
        let pg = photogrammetric_from_opencv(&cv, &FORMAT).unwrap();
        assert!(!pg.exact);
        assert!(pg.max_residual_px > 0.1, "{pg:?}");
    }

    #[test]
    fn a_bad_format_is_an_error() {
        let io = InteriorOrientation::new(24.0, 0.0, 0.0).unwrap();
        let f = ImageFormat {
            pixel_size: 0.0,
            ..FORMAT
        };
        assert!(matches!(
            opencv_from_photogrammetric(&io, &f),
            Err(ConvertError::Format { .. })
        ));
    }
}
