//! A seeded generator of three-line scanner flights, with their truth.

use super::{LineObservation, LineScannerBlock, Strip};
use crate::synthetic::Rng;
use crate::{ObjectPoint, PointId, PointRole, Sigma3};
use colinear_geometry::line_scanner::{
    project_at, sightings, CcdLine, LineScannerCamera, LineScannerError, OrientationFix, Trajectory,
};
use colinear_geometry::rotation::{AngleAxis, Rotation, RotationMatrix};
use colinear_geometry::Vector3;

/// A flight of parallel strips along +Y.
#[derive(Debug, Clone, PartialEq)]
pub struct LineScannerConfig {
    /// Number of strips.
    pub strips: usize,
    /// Seconds per strip.
    pub seconds: f64,
    /// Seconds between orientation fixes.
    pub fix_spacing: f64,
    /// Ground speed (m/s).
    pub speed: f64,
    /// Flying height above the mean terrain (m).
    pub height: f64,
    /// Side overlap of neighbouring strips (0..1).
    pub side_overlap: f64,
    /// Amplitude of the attitude's wobble about each axis (rad).
    pub wobble: f64,
    /// GNSS noise per axis (m).
    pub gnss_sigma: f64,
    /// The sigma the GNSS priors are given (m); None: `gnss_sigma`.
    pub gnss_prior_sigma: Option<f64>,
    /// IMU noise per axis (rad).
    pub imu_sigma: f64,
    /// IMU drift: a rotation growing by this many rad per second, about
    /// (1, 1, 0.5)/1.5 (not in the noise's sigma).
    pub imu_drift: f64,
    /// The sigma the IMU priors are given (rad); None: `imu_sigma`.
    pub imu_prior_sigma: Option<f64>,
    /// Ground spacing of the points (m).
    pub point_spacing: f64,
    /// Terrain relief amplitude (m).
    pub relief: f64,
    /// Control at every this many points in X and Y (0: none).
    pub control_every: usize,
    /// Sigmas of weighted control (m); None: fixed.
    pub control_sigma: Option<Vector3>,
    /// Focal-plane sigma of the observations (mm).
    pub sigma: f64,
    /// Scale of every noise (1: as the sigmas, 0: none).
    pub noise: f64,
}

impl Default for LineScannerConfig {
    fn default() -> Self {
        LineScannerConfig {
            strips: 2,
            seconds: 60.0,
            fix_spacing: 2.0,
            speed: 60.0,
            height: 3000.0,
            side_overlap: 0.3,
            wobble: 2e-3,
            gnss_sigma: 0.05,
            gnss_prior_sigma: None,
            imu_sigma: 1e-4,
            imu_drift: 0.0,
            imu_prior_sigma: None,
            point_spacing: 150.0,
            relief: 50.0,
            control_every: 8,
            control_sigma: Some(Vector3::new(0.03, 0.03, 0.05)),
            sigma: 0.0065 / 3.0,
            noise: 1.0,
        }
    }
}

/// The true fixes per strip and the true points (block order).
#[derive(Debug, Clone, PartialEq)]
pub struct LineScannerTruth {
    /// Per strip, the true orientation fixes.
    pub fixes: Vec<Vec<OrientationFix>>,
    /// Per point, its true coordinates.
    pub points: Vec<Vector3>,
}

/// The principal distance of [`ads40_like_camera`] (mm).
const ADS40_C: f64 = 62.77;

/// An ADS40-like camera: c = 62.77 mm, 12,000 pixels of 6.5 µm, lines at
/// 28.4° forward, nadir and 14.2° backward.
pub fn ads40_like_camera() -> Result<LineScannerCamera, LineScannerError> {
    let c = ADS40_C;
    let (n, s) = (12_000, 0.0065);
    let x = vec![-s * (n as f64 - 1.0) / 2.0, s];
    LineScannerCamera::new(
        c,
        vec![
            CcdLine::new("forward", c * 28.4f64.to_radians().tan(), x.clone(), n)?,
            CcdLine::new("nadir", 0.0, x.clone(), n)?,
            CcdLine::new("backward", -c * 14.2f64.to_radians().tan(), x, n)?,
        ],
    )
}

impl LineScannerConfig {
    /// The swath (m) of the ADS40-like camera at this height.
    fn swath(&self, c: f64) -> f64 {
        self.height * 12_000.0 * 0.0065 / c
    }

    /// How many grid points the terrain has (before those no line sees are
    /// dropped): a caller bounds the work with it.
    pub fn grid_points(&self) -> f64 {
        let swath = self.swath(ADS40_C);
        let across = (self.strips as f64 - 1.0) * swath * (1.0 - self.side_overlap) + swath;
        (across / self.point_spacing + 1.0) * (self.speed * self.seconds / self.point_spacing + 1.0)
    }
}

/// A seeded flight: true fixes with a smooth wobble; GNSS and IMU
/// observations of them with noise (and IMU drift), which are also the
/// approximations; a terrain of points seen by every line that sees them,
/// control on a coarse grid and check points between; observations with
/// noise in x and across the line (a time error of σ/|dy/dt|).
pub fn line_scanner_flight(
    cfg: &LineScannerConfig,
    seed: u64,
) -> Result<(LineScannerBlock, LineScannerTruth), LineScannerError> {
    let mut rng = Rng::new(seed);
    let camera = ads40_like_camera()?;
    let swath = cfg.swath(camera.c);
    let spacing = swath * (1.0 - cfg.side_overlap);
    let n = (cfg.seconds / cfg.fix_spacing).round() as usize + 1;
    let drift_axis = Vector3::new(1.0, 1.0, 0.5) / 1.5;
    let mut strips = Vec::new();
    let mut truth_fixes = Vec::new();
    for s in 0..cfg.strips {
        let phase = 0.7 * s as f64;
        let mut fixes = Vec::with_capacity(n);
        for k in 0..n {
            let t = k as f64 * cfg.fix_spacing;
            let w = cfg.wobble;
            let wobble = Vector3::new(
                w * (0.21 * t + phase).sin(),
                w * (0.17 * t + 1.0 + phase).cos(),
                0.5 * w * (0.11 * t + phase).sin(),
            );
            fixes.push(OrientationFix {
                time: t,
                centre_in_object: Vector3::new(
                    s as f64 * spacing + 8.0 * (0.05 * t + phase).sin(),
                    cfg.speed * t,
                    cfg.height + 3.0 * (0.08 * t).sin(),
                ),
                object_from_sensor: RotationMatrix::new(AngleAxis::from_vector(wobble).matrix())?,
            });
        }
        let mut gnss = Vec::with_capacity(n);
        let mut imu = Vec::with_capacity(n);
        let mut approx = Vec::with_capacity(n);
        for f in &fixes {
            let noise = Vector3::new(rng.normal(), rng.normal(), rng.normal());
            let c = f.centre_in_object + noise * (cfg.gnss_sigma * cfg.noise);
            let e = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * (cfg.imu_sigma * cfg.noise)
                + drift_axis * (cfg.imu_drift * f.time);
            let r = RotationMatrix::new(AngleAxis::from_vector(e).matrix() * f.object_from_sensor.as_matrix())?;
            gnss.push(Some((
                c,
                Sigma3::axes(Vector3::repeat(cfg.gnss_prior_sigma.unwrap_or(cfg.gnss_sigma))),
            )));
            imu.push(Some((
                r,
                Sigma3::axes(Vector3::repeat(cfg.imu_prior_sigma.unwrap_or(cfg.imu_sigma))),
            )));
            approx.push(OrientationFix {
                time: f.time,
                centre_in_object: c,
                object_from_sensor: r,
            });
        }
        strips.push(Strip {
            id: format!("S{}", s + 1),
            trajectory: Trajectory::new(approx)?,
            gnss,
            imu,
        });
        truth_fixes.push(Trajectory::new(fixes)?);
    }

    let x_range = (-0.5 * swath, (cfg.strips as f64 - 1.0) * spacing + 0.5 * swath);
    let y_range = (0.0, cfg.speed * cfg.seconds);
    let (nx, ny) = (
        ((x_range.1 - x_range.0) / cfg.point_spacing) as usize,
        ((y_range.1 - y_range.0) / cfg.point_spacing) as usize,
    );
    let mut points = Vec::new();
    let mut truth_points = Vec::new();
    let mut observations = Vec::new();
    for i in 0..=nx {
        for j in 0..=ny {
            let x = x_range.0 + i as f64 * cfg.point_spacing;
            let y = y_range.0 + j as f64 * cfg.point_spacing;
            let ground = Vector3::new(x, y, cfg.relief * (x / 1500.0).sin() * (y / 1100.0).cos());
            let id = PointId(format!("P{i:03}_{j:03}"));
            let mut seen = Vec::new();
            for (si, traj) in truth_fixes.iter().enumerate() {
                // Only strips whose swath reaches the point can see it.
                if (x - si as f64 * spacing).abs() > 0.6 * swath {
                    continue;
                }
                for (li, line) in camera.lines.iter().enumerate() {
                    for s in sightings(&camera, line, traj, &ground)? {
                        // Time noise across the line: σ/|dy/dt| of the truth.
                        let h = 1e-3;
                        let (lo, hi) = traj.span();
                        let (a, b) = ((s.time - h).max(lo), (s.time + h).min(hi));
                        let ya = project_at(&camera, traj, a, &ground, false)?.0.y;
                        let yb = project_at(&camera, traj, b, &ground, false)?.0.y;
                        let dy_dt = (yb - ya) / (b - a);
                        let time = (s.time + rng.normal() * cfg.sigma * cfg.noise / dy_dt.abs()).clamp(lo, hi);
                        seen.push(LineObservation {
                            strip: si,
                            line: li,
                            point: id.clone(),
                            time,
                            x: s.xy.x + rng.normal() * cfg.sigma * cfg.noise,
                            sigma: cfg.sigma,
                        });
                    }
                }
            }
            if seen.len() < 2 {
                continue;
            }
            let every = cfg.control_every;
            let role = if every > 0 && i % every == 0 && j % every == 0 {
                PointRole::Control
            } else if every > 0 && i % every == every / 2 && j % every == every / 2 {
                PointRole::Check
            } else {
                PointRole::Tie
            };
            let known = match (role, cfg.control_sigma) {
                (PointRole::Tie, _) => None,
                (PointRole::Control, Some(s)) => {
                    Some(ground + Vector3::new(rng.normal() * s.x, rng.normal() * s.y, rng.normal() * s.z) * cfg.noise)
                }
                _ => Some(ground),
            };
            points.push(ObjectPoint {
                id,
                point_in_object: known,
                role,
                sigma: if role == PointRole::Control {
                    cfg.control_sigma.map(Sigma3::axes)
                } else {
                    None
                },
            });
            truth_points.push(ground);
            observations.extend(seen);
        }
    }
    Ok((
        LineScannerBlock {
            camera,
            strips,
            points,
            observations,
        },
        LineScannerTruth {
            fixes: truth_fixes.iter().map(|t| t.fixes().to_vec()).collect(),
            points: truth_points,
        },
    ))
}
