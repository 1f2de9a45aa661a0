//! The line scanner's sensor model: interpolation exact where it must be,
//! every Jacobian against numerical differentiation, and object → image
//! found where the sensor imaged the point, at strip ends and in turns.
#![allow(clippy::unwrap_used)]

use colinear_geometry::line_scanner::{
    project_at, sightings, CcdLine, LineScannerCamera, LineScannerError, OrientationFix, Trajectory,
};
use colinear_geometry::numdiff::{jacobian, max_relative_error};
use colinear_geometry::rotation::{rotation_vector_between, AngleAxis, Rotation, RotationMatrix};
use colinear_geometry::{Matrix3, Vector3};
use nalgebra::{SVector, Vector2};

/// An ADS40-like camera: c = 62.77 mm, 12,000 pixels of 6.5 µm, lines at
/// 28.4° forward, nadir and 14.2° backward; the forward line slightly bent.
fn camera() -> LineScannerCamera {
    let c = 62.77;
    let (n, s) = (12_000, 0.0065);
    let straight = vec![-s * (n as f64 - 1.0) / 2.0, s];
    let bent = vec![-s * (n as f64 - 1.0) / 2.0 + 0.002, s * (1.0 + 1e-5), -2e-10];
    LineScannerCamera::new(
        c,
        vec![
            CcdLine::new("forward", c * 28.4f64.to_radians().tan(), bent, n).unwrap(),
            CcdLine::new("nadir", 0.0, straight.clone(), n).unwrap(),
            CcdLine::new("backward", -c * 14.2f64.to_radians().tan(), straight, n).unwrap(),
        ],
    )
    .unwrap()
}

struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

/// A flight along +Y at 60 m/s, 3,000 m up, with attitude wobble of a few
/// milliradians; `turn` radians of heading change over its `seconds`.
/// Fixes every `spacing` seconds.
fn flight(seconds: f64, spacing: f64, turn: f64) -> Trajectory {
    let n = (seconds / spacing).round() as usize + 1;
    let fixes = (0..n)
        .map(|k| {
            let t = k as f64 * spacing;
            let heading = turn * t / seconds;
            let wobble = Vector3::new(
                3e-3 * (0.9 * t).sin(),
                2e-3 * (1.3 * t + 0.4).cos(),
                1e-3 * (0.5 * t).sin(),
            );
            // Along the heading: the sensor's y axis is the flight direction.
            let r = AngleAxis::from_vector(Vector3::new(0.0, 0.0, -heading)).matrix()
                * AngleAxis::from_vector(wobble).matrix();
            let ground = if turn == 0.0 {
                Vector3::new(15.0 * (0.2 * t).sin(), 60.0 * t, 0.0)
            } else {
                let radius = 60.0 * seconds / turn;
                Vector3::new(radius * (1.0 - heading.cos()), radius * heading.sin(), 0.0)
            };
            OrientationFix {
                time: t,
                centre_in_object: ground + Vector3::new(0.0, 0.0, 3000.0 + 2.0 * (0.3 * t).sin()),
                object_from_sensor: RotationMatrix::new(r).unwrap(),
            }
        })
        .collect();
    Trajectory::new(fixes).unwrap()
}

/// The object point that `line` sees at pixel `pixel` at time `t`, `range`
/// metres along its ray.
fn imaged(cam: &LineScannerCamera, line: &CcdLine, traj: &Trajectory, t: f64, pixel: f64, range: f64) -> Vector3 {
    let pose = traj.pose(t).unwrap();
    let dir = pose.object_from_sensor * Vector3::new(line.x(pixel), line.y, -cam.c);
    pose.centre_in_object + dir.normalize() * range
}

#[test]
fn fixes_are_reproduced_and_cubic_motion_and_steady_turns_are_exact() {
    let cubic = |t: f64| {
        Vector3::new(
            1.0 + 2.0 * t - 0.3 * t * t + 0.05 * t * t * t,
            60.0 * t,
            3000.0 - 0.1 * t * t,
        )
    };
    let d_cubic = |t: f64| Vector3::new(2.0 - 0.6 * t + 0.15 * t * t, 60.0, -0.2 * t);
    let w = Vector3::new(0.01, -0.02, 0.05);
    let r0 = AngleAxis::from_vector(Vector3::new(0.1, 0.2, 0.3)).matrix();
    let at = |t: f64| AngleAxis::from_vector(w * t).matrix() * r0;
    let times = [0.0, 0.7, 1.1, 2.0, 2.4, 3.5, 4.0];
    let traj = Trajectory::new(
        times
            .iter()
            .map(|&t| OrientationFix {
                time: t,
                centre_in_object: cubic(t),
                object_from_sensor: RotationMatrix::new(at(t)).unwrap(),
            })
            .collect(),
    )
    .unwrap();
    for k in 0..=400 {
        let t = 4.0 * k as f64 / 400.0;
        let pose = traj.pose(t).unwrap();
        assert!((pose.centre_in_object - cubic(t)).norm() < 1e-9, "t {t}");
        assert!((pose.velocity - d_cubic(t)).norm() < 1e-9, "t {t}");
        assert!((pose.object_from_sensor - at(t)).amax() < 1e-12, "t {t}");
        assert!((pose.angular_velocity - w).norm() < 1e-12, "t {t}");
    }
    // Two fixes: linear.
    let two = Trajectory::new(traj.fixes()[..2].to_vec()).unwrap();
    let mid = two.pose(0.35).unwrap();
    assert!((mid.centre_in_object - (cubic(0.0) + cubic(0.7)) / 2.0).norm() < 1e-12);
}

#[test]
fn interpolation_jacobians_match_numerical_differentiation() {
    let traj = flight(20.0, 0.5, 0.6);
    let mut rng = Lcg(7);
    for _ in 0..200 {
        let t = rng.range(0.0, 20.0);
        let pose = traj.pose(t).unwrap();
        for &(k, w) in &pose.position_weights {
            let num = jacobian::<3, 3>(
                |d| {
                    let mut f = traj.fixes().to_vec();
                    f[k].centre_in_object += d;
                    Trajectory::new(f).unwrap().pose(t).unwrap().centre_in_object
                },
                1.0,
            );
            let e = max_relative_error(&(Matrix3::identity() * w), &num, 1e-6);
            assert!(e < 1e-7, "t {t} fix {k}: {e}");
        }
        for (k, analytic) in pose.attitude_jacobians {
            // ε = Log(R'(t) R(t)ᵀ) of the fix's increment Exp(δ) R_k.
            let num = jacobian::<3, 3>(
                |d: &SVector<f64, 3>| {
                    let mut f = traj.fixes().to_vec();
                    f[k].object_from_sensor =
                        RotationMatrix::new(AngleAxis::from_vector(*d).matrix() * f[k].object_from_sensor.as_matrix())
                            .unwrap();
                    let moved = Trajectory::new(f).unwrap().pose(t).unwrap().object_from_sensor;
                    rotation_vector_between(&pose.object_from_sensor, &moved).unwrap()
                },
                1e-4,
            );
            assert!(
                max_relative_error(&analytic, &num, 1e-3) < 1e-6,
                "t {t} fix {k}: {analytic} vs {num}"
            );
        }
    }
}

#[test]
fn collinearity_jacobians_match_numerical_differentiation() {
    let cam = camera();
    let traj = flight(20.0, 0.5, 0.6);
    let mut rng = Lcg(11);
    for i in 0..150 {
        let line = &cam.lines[i % 3];
        let t = rng.range(0.2, 19.8);
        let point = imaged(
            &cam,
            line,
            &traj,
            t,
            rng.range(0.0, 11_999.0),
            rng.range(2500.0, 4500.0),
        );
        let (xy, jac) = project_at(&cam, &traj, t, &point, true).unwrap();
        let jac = jac.unwrap();
        assert!((xy.y - line.y).abs() < 1e-9, "the point is on the line's plane at t");
        let num = jacobian::<2, 3>(|d| project_at(&cam, &traj, t, &(point + d), false).unwrap().0, 1e-2);
        assert!(max_relative_error(&jac.d_xy_d_point, &num, 1e-6) < 1e-6, "point");
        for (k, analytic) in &jac.d_xy_d_fix_centre {
            let num = jacobian::<2, 3>(
                |d| {
                    let mut f = traj.fixes().to_vec();
                    f[*k].centre_in_object += d;
                    project_at(&cam, &Trajectory::new(f).unwrap(), t, &point, false)
                        .unwrap()
                        .0
                },
                1e-2,
            );
            assert!(max_relative_error(analytic, &num, 1e-6) < 1e-6, "centre of fix {k}");
        }
        for (k, analytic) in &jac.d_xy_d_fix_attitude {
            let num = jacobian::<2, 3>(
                |d| {
                    let mut f = traj.fixes().to_vec();
                    f[*k].object_from_sensor =
                        RotationMatrix::new(AngleAxis::from_vector(*d).matrix() * f[*k].object_from_sensor.as_matrix())
                            .unwrap();
                    project_at(&cam, &Trajectory::new(f).unwrap(), t, &point, false)
                        .unwrap()
                        .0
                },
                1e-5,
            );
            let e = max_relative_error(analytic, &num, 0.1);
            assert!(e < 1e-6, "attitude of fix {k}: {e}\n{analytic}\n{num}");
        }
        let num_c = jacobian::<2, 1>(
            |d| {
                let mut c = cam.clone();
                c.c += d[0];
                project_at(&c, &traj, t, &point, false).unwrap().0
            },
            1e-3,
        );
        let analytic_c = nalgebra::SMatrix::<f64, 2, 1>::from_column_slice(jac.d_xy_d_c.as_slice());
        assert!(max_relative_error(&analytic_c, &num_c, 1e-6) < 1e-7, "c");
    }
}

/// Object → image: each line finds the time and pixel at which it imaged
/// the point, across the strip, near its ends, and in a 90° turn.
#[test]
fn a_line_sees_a_point_at_the_time_and_pixel_it_imaged_it() {
    let cam = camera();
    for (turn, seed) in [(0.0, 1), (std::f64::consts::FRAC_PI_2, 2)] {
        let traj = flight(20.0, 0.5, turn);
        let mut rng = Lcg(seed);
        let mut times: Vec<f64> = (0..300).map(|_| rng.range(0.0, 20.0)).collect();
        // The strip's ends, exactly and nearly, and exactly at fixes; each
        // end many times over (rounding decides there).
        times.extend([1e-6, 0.001, 19.999, 20.0 - 1e-6, 5.0, 10.5]);
        times.extend(std::iter::repeat_n([0.0, 20.0], 60).flatten());
        for (i, &t) in times.iter().enumerate() {
            let line = &cam.lines[i % 3];
            let pixel = rng.range(0.0, 11_999.0);
            let point = imaged(&cam, line, &traj, t, pixel, rng.range(2800.0, 4000.0));
            let seen = sightings(&cam, line, &traj, &point).unwrap();
            let hit = seen.iter().find(|s| (s.time - t).abs() < 1e-6);
            let hit = hit.unwrap_or_else(|| panic!("turn {turn}: {} at t {t}, pixel {pixel}: {seen:?}", line.name));
            assert!((hit.pixel - pixel).abs() < 1e-5, "pixel {} for {pixel}", hit.pixel);
            assert!((hit.xy - Vector2::new(line.x(pixel), line.y)).norm() < 1e-9);
        }
    }
}

#[test]
fn points_the_lines_do_not_see_are_not_seen() {
    let cam = camera();
    let traj = flight(60.0, 0.5, 0.0);
    let nadir = cam.line("nadir").unwrap();
    // Beyond the strip's end: the nadir line would see it after the last fix.
    let ahead = Vector3::new(0.0, 60.0 * 60.0 + 500.0, 0.0);
    assert!(sightings(&cam, nadir, &traj, &ahead).unwrap().is_empty());
    // Far to the side of the swath (it is ±1,860 m wide at 3,000 m).
    let aside = Vector3::new(4000.0, 600.0, 0.0);
    assert!(sightings(&cam, nadir, &traj, &aside).unwrap().is_empty());
    // Above the sensor.
    let above = Vector3::new(0.0, 600.0, 5000.0);
    assert!(sightings(&cam, nadir, &traj, &above).unwrap().is_empty());
    // A point on the ground is seen by the forward line (1,620 m ahead),
    // then the nadir line, then the backward one (760 m behind).
    let ground = Vector3::new(50.0, 2000.0, 0.0);
    let t = |name: &str| sightings(&cam, cam.line(name).unwrap(), &traj, &ground).unwrap()[0].time;
    assert!(t("forward") < t("nadir") && t("nadir") < t("backward"));
}

#[test]
fn bad_trajectories_and_lines_are_refused_by_what_is_wrong() {
    let traj = flight(4.0, 1.0, 0.0);
    let f = traj.fixes().to_vec();
    assert_eq!(
        Trajectory::new(f[..1].to_vec()).unwrap_err(),
        LineScannerError::TooFewFixes { fixes: 1 }
    );
    let mut back = f.clone();
    back[2].time = back[1].time;
    assert!(matches!(
        Trajectory::new(back).unwrap_err(),
        LineScannerError::FixTime { index: 2, .. }
    ));
    let mut nan = f.clone();
    nan[3].centre_in_object.x = f64::NAN;
    assert!(matches!(
        Trajectory::new(nan).unwrap_err(),
        LineScannerError::FixCentre { index: 3 }
    ));
    let mut flip = f.clone();
    flip[1].object_from_sensor = RotationMatrix::new(
        AngleAxis::from_vector(Vector3::new(0.0, 0.0, 3.0)).matrix() * flip[1].object_from_sensor.as_matrix(),
    )
    .unwrap();
    assert!(matches!(
        Trajectory::new(flip).unwrap_err(),
        LineScannerError::AttitudeStep { index: 0, .. }
    ));
    let e = traj.pose(4.5).unwrap_err();
    assert_eq!(e.to_string(), "time 4.5 is outside the trajectory [0, 4]");
    let bent = CcdLine::new("bad", 0.0, vec![0.0, 1e-3, -1e-6], 1000).unwrap_err();
    assert!(bent.to_string().contains("not monotone"), "{bent}");
    assert!(CcdLine::new("bad", 0.0, vec![], 10).is_err());
    assert!(LineScannerCamera::new(0.0, camera().lines).is_err());
}

/// `pose_in(a, t)`: the interval's own formulas, continuous with `pose` at
/// a fix, with the left-hand velocities there (the search for a point's
/// time reads f' at an interval's right end from them).
#[test]
fn the_pose_of_an_interval_holds_at_its_ends() {
    let traj = flight(20.0, 0.5, 0.6);
    let t = 10.0; // a fix: the end of interval 19, the start of 20
    let (left, right) = (traj.pose_in(19, t).unwrap(), traj.pose(t).unwrap());
    assert!((left.centre_in_object - right.centre_in_object).norm() < 1e-9);
    assert!((left.object_from_sensor - right.object_from_sensor).amax() < 1e-12);
    let h = 1e-5;
    let before = traj.pose(t - h).unwrap();
    let v = (left.centre_in_object - before.centre_in_object) / h;
    assert!((v - left.velocity).norm() < 1e-3, "{v} vs {}", left.velocity);
    assert!((left.angular_velocity - right.angular_velocity).norm() > 0.0);
    assert!(traj.pose_in(19, 10.6).is_err() && traj.pose_in(40, 20.0).is_err());
}
