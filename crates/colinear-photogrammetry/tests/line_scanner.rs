//! Line scanner triangulation (#18): the adjustment recovers the truth of
//! a simulated three-line flight, its statistics hold by Monte Carlo, and
//! control corrects a drifting IMU.
#![allow(clippy::unwrap_used)]

use colinear_geometry::rotation::rotation_vector_between;
use colinear_lsq::Options;
use colinear_lsq::Verdict;
use colinear_photogrammetry::adjust::Finding;
use colinear_photogrammetry::line_scanner::synthetic::{line_scanner_flight, LineScannerConfig};
use colinear_photogrammetry::line_scanner::{adjust_line_scanner, LineScannerAdjustment};
use colinear_photogrammetry::PointRole;

fn attitude_error(a: &colinear_geometry::Matrix3, b: &colinear_geometry::Matrix3) -> f64 {
    rotation_vector_between(b, a).unwrap().norm()
}

#[test]
fn a_noise_free_flight_adjusts_to_its_truth() {
    let cfg = LineScannerConfig {
        noise: 0.0,
        ..LineScannerConfig::default()
    };
    let (block, truth) = line_scanner_flight(&cfg, 1).unwrap();
    assert!(
        block.observations.len() > 300,
        "{} observations",
        block.observations.len()
    );
    // Tie points seen in all three lines of a strip, and across strips.
    let mut lines_of = std::collections::HashMap::<_, std::collections::BTreeSet<(usize, usize)>>::new();
    for o in &block.observations {
        lines_of.entry(o.point.clone()).or_default().insert((o.strip, o.line));
    }
    assert!(
        lines_of.values().any(|s| s.len() >= 6),
        "a point in three lines of both strips"
    );
    let a = adjust_line_scanner(&block, &Options::default()).unwrap();
    assert!(a.summary.sigma0.unwrap() < 1e-6, "σ0 {:?}", a.summary.sigma0);
    let truth_of: std::collections::HashMap<_, _> = block
        .points
        .iter()
        .zip(&truth.points)
        .map(|(p, t)| (p.id.clone(), *t))
        .collect();
    for p in &a.points {
        let e = (p.point_in_object - truth_of[&p.id]).norm();
        assert!(e < 1e-4, "point {}: {e} m", p.id);
    }
    for (fs, ts) in a.fixes.iter().zip(&truth.fixes) {
        for (f, t) in fs.iter().zip(ts) {
            assert!((f.centre_in_object - t.centre_in_object).norm() < 1e-4);
            assert!(attitude_error(f.object_from_sensor.as_matrix(), t.object_from_sensor.as_matrix()) < 1e-8);
        }
    }
    // The counts: 2 equations per observation, 3 + 3 per fix's priors,
    // 7 unknowns and 1 condition per fix, 3 per point (control weighted).
    let s = &a.summary;
    let fixes: usize = block.strips.iter().map(|s| s.trajectory.fixes().len()).sum();
    let control = block.points.iter().filter(|p| p.role == PointRole::Control).count();
    assert_eq!(s.observations, 2 * block.observations.len() + 6 * fixes + 3 * control);
    assert_eq!(s.unknowns, 7 * fixes + 3 * a.points.len());
    assert_eq!(s.conditions, fixes);
}

/// Over `runs` flights: the mean σ0², the share of the points' coordinate
/// errors inside their 95 % intervals (and how many), and the mean χ² of
/// the fixes' centre and attitude errors in their covariances (3 expected).
/// Over `runs` flights: mean σ0², the points' 95 % coverage and its count,
/// the fixes' mean χ² (centre, attitude), Baarda's w (mean w², the share
/// of observations flagged) and the number of w.
fn monte_carlo(runs: u64) -> (f64, f64, usize, [f64; 2], [f64; 2], usize) {
    let cfg = LineScannerConfig::default();
    let (mut s2, mut inside, mut total) = (0.0, 0usize, 0usize);
    let (mut w2, mut flagged, mut ws, mut observations) = (0.0, 0usize, 0usize, 0usize);
    let (mut chi2, mut fixes) = ([0.0f64; 2], 0usize);
    for seed in 0..runs {
        let (block, truth) = line_scanner_flight(&cfg, 100 + seed).unwrap();
        let a: LineScannerAdjustment = adjust_line_scanner(&block, &Options::default()).unwrap();
        let s0 = a.summary.sigma0.unwrap();
        s2 += s0 * s0;
        observations += a.observations.len();
        for o in &a.observations {
            flagged += o.flagged as usize;
            for w in o.standardized.iter().flatten() {
                w2 += w * w;
                ws += 1;
            }
        }
        for (fs, ts) in a.fixes.iter().zip(&truth.fixes) {
            for (f, t) in fs.iter().zip(ts) {
                let c = f.covariance.unwrap();
                // The true attitude as a left increment of the adjusted one.
                let da = rotation_vector_between(f.object_from_sensor.as_matrix(), t.object_from_sensor.as_matrix())
                    .unwrap();
                let dc = t.centre_in_object - f.centre_in_object;
                let cc = c.fixed_view::<3, 3>(0, 0).into_owned();
                let ca = c.fixed_view::<3, 3>(3, 3).into_owned();
                chi2[0] += (dc.transpose() * cc.try_inverse().unwrap() * dc)[0];
                chi2[1] += (da.transpose() * ca.try_inverse().unwrap() * da)[0];
                fixes += 1;
            }
        }
        let truth_of: std::collections::HashMap<_, _> = block
            .points
            .iter()
            .zip(&truth.points)
            .map(|(p, t)| (p.id.clone(), *t))
            .collect();
        for p in a.points.iter().filter(|p| p.role != PointRole::Control) {
            let e = p.point_in_object - truth_of[&p.id];
            for k in 0..3 {
                total += 1;
                if e[k].abs() < 1.96 * p.covariance.unwrap()[(k, k)].sqrt() {
                    inside += 1;
                }
            }
        }
    }
    let f = fixes as f64;
    (
        s2 / runs as f64,
        inside as f64 / total as f64,
        total,
        [chi2[0] / f, chi2[1] / f],
        [w2 / ws as f64, flagged as f64 / observations as f64],
        ws,
    )
}

/// σ0² averages 1 and the points' 95 % intervals hold 95 % of their errors.
#[test]
fn monte_carlo_sigma0_and_coverage() {
    // Over 12 flights (r ≈ 2,600 each) σ0² has a standard error of about
    // 0.008, and the coverage of ~36,000 coordinates about 0.001.
    let (mean_s2, coverage, n, chi2, w, ws) = monte_carlo(12);
    assert!((mean_s2 - 1.0).abs() < 0.03, "mean σ0² {mean_s2}");
    assert!((coverage - 0.95).abs() < 0.006, "coverage {coverage} of {n}");
    // The fixes' covariances: ~740 fixes, a χ² of mean 3 ± 0.09.
    assert!(
        (chi2[0] - 3.0).abs() < 0.35 && (chi2[1] - 3.0).abs() < 0.35,
        "fix χ² {chi2:?}"
    );
    // Baarda's w is N(0, 1) for each coordinate: E w² = 1 (~68,000 values,
    // correlated in pairs: a standard error under 0.01), and at α = 0.001
    // per coordinate about 0.2 % of observations are flagged (of ~34,000:
    // 68 ± 8).
    assert!((w[0] - 1.0).abs() < 0.04, "mean w² {} of {ws}", w[0]);
    assert!((0.001..0.0035).contains(&w[1]), "flagged {} of {}", w[1], ws / 2);
}

/// IMU attitudes drifting by 2.4 mrad over the strip (7 m on the ground),
/// with loose IMU and GNSS priors (5 mrad, 2 m): the control brings the
/// trajectory back, which the priors alone do not.
#[test]
fn control_corrects_a_drifting_imu() {
    let cfg = LineScannerConfig {
        imu_sigma: 5e-5,
        imu_drift: 4e-5,
        imu_prior_sigma: Some(5e-3),
        gnss_prior_sigma: Some(2.0),
        ..LineScannerConfig::default()
    };
    let (block, truth) = line_scanner_flight(&cfg, 7).unwrap();
    let a = adjust_line_scanner(&block, &Options::default()).unwrap();
    // Without the control (its points as tie points), only the loose
    // priors hold the datum.
    let mut free = block.clone();
    for p in &mut free.points {
        if p.role == PointRole::Control {
            p.role = PointRole::Tie;
            p.point_in_object = None;
            p.sigma = None;
        }
    }
    let without = adjust_line_scanner(&free, &Options::default()).unwrap();
    let trend = |a: &LineScannerAdjustment| {
        // The mean error vector over the strip's last third, where the drift is largest.
        let mut m = colinear_geometry::Vector3::zeros();
        let mut n = 0;
        for (fs, ts) in a.fixes.iter().zip(&truth.fixes) {
            for (f, t) in fs.iter().zip(ts).skip(2 * fs.len() / 3) {
                m += rotation_vector_between(t.object_from_sensor.as_matrix(), f.object_from_sensor.as_matrix())
                    .unwrap();
                n += 1;
            }
        }
        m / n as f64
    };
    // The drift's systematic part: IMU 2 mrad there; the control takes it
    // out far better than the loose priors alone.
    let (with, without) = (trend(&a).norm(), trend(&without).norm());
    assert!(
        with < 1e-4 && with < 0.5 * without,
        "drift left: {with} rad with control, {without} without"
    );
    // Below 1: the loose priors' residuals are far inside their sigmas.
    let s0 = a.summary.sigma0.unwrap();
    assert!(s0 > 0.7 && s0 < 1.1, "σ0 {s0}");
    // Per fix: the attitude's error in its own standard deviations, and
    // the RMS of the errors before (IMU) and after.
    let (mut before, mut after, mut worst, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for (si, (fs, ts)) in a.fixes.iter().zip(&truth.fixes).enumerate() {
        for (k, (f, t)) in fs.iter().zip(ts).enumerate() {
            let imu = block.strips[si].imu[k].unwrap().0;
            before += attitude_error(imu.as_matrix(), t.object_from_sensor.as_matrix()).powi(2);
            let e = attitude_error(f.object_from_sensor.as_matrix(), t.object_from_sensor.as_matrix());
            after += e * e;
            let s = f.std().unwrap();
            worst = worst.max(e / (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]).sqrt());
            n += 1;
        }
    }
    let (before, after) = ((before / n as f64).sqrt(), (after / n as f64).sqrt());
    assert!(
        before > 1e-3 && after < before / 2.5,
        "RMS: IMU {before} rad, adjusted {after} rad"
    );
    assert!(worst < 4.0, "an attitude error of {worst} σ");
}

/// A tie point seen once, and two points with one id, are refused by name.
#[test]
fn undetermined_and_duplicate_points_are_named() {
    use colinear_photogrammetry::line_scanner::LineScannerAdjustError;
    let (block, _) = line_scanner_flight(&LineScannerConfig::default(), 3).unwrap();
    let mut once = block.clone();
    let tie = once.points.iter().position(|p| p.role == PointRole::Tie).unwrap();
    let id = once.points[tie].id.clone();
    let mut kept = false;
    once.observations.retain(|o| {
        if o.point != id {
            return true;
        }
        let keep = !kept;
        kept = true;
        keep
    });
    let e = adjust_line_scanner(&once, &Options::default()).unwrap_err();
    let LineScannerAdjustError::NotSolvable(report) = &e else {
        panic!("{e}")
    };
    assert!(
        report
            .findings
            .iter()
            .any(|f| matches!(f, Finding::PointOnFewerThanTwoRays { point, rays: 1 } if *point == id)),
        "{e}"
    );
    assert!(
        e.to_string().contains(&format!("point {id} is seen by 1 image line")),
        "{e}"
    );
    let mut twice = block.clone();
    twice.points.push(twice.points[0].clone());
    let e = adjust_line_scanner(&twice, &Options::default()).unwrap_err();
    assert!(matches!(e, LineScannerAdjustError::DuplicatePoint(_)), "{e}");
}

/// The check counts as the adjustment does, and names a fix that nothing
/// reaches (no observation in its window, no prior) before solving.
#[test]
fn check_counts_and_names_unreached_fixes() {
    use colinear_photogrammetry::line_scanner::{check_line_scanner, LineScannerAdjustError};
    let (block, _) = line_scanner_flight(&LineScannerConfig::default(), 4).unwrap();
    let report = check_line_scanner(&block);
    assert_eq!(report.verdict, Verdict::Controllable, "{:?}", report.findings);
    let a = adjust_line_scanner(&block, &Options::default()).unwrap();
    assert_eq!(
        (report.equations, report.unknowns, report.conditions, report.redundancy),
        (
            a.summary.observations,
            a.summary.unknowns,
            a.summary.conditions,
            a.summary.redundancy
        )
    );
    assert_eq!(a.check, report);
    // The strip's last fix without priors, and no observation near it.
    let mut bare = block.clone();
    let s = &mut bare.strips[0];
    let last = s.trajectory.fixes().len() - 1;
    let t_last = s.trajectory.fixes()[last].time;
    s.gnss[last] = None;
    s.imu[last] = None;
    let spacing = t_last - s.trajectory.fixes()[last - 1].time;
    bare.observations
        .retain(|o| o.strip != 0 || o.time < t_last - 2.0 * spacing);
    let report = check_line_scanner(&bare);
    assert_eq!(report.verdict, Verdict::NotSolvable);
    assert!(
        report.findings.contains(&Finding::FixUndetermined {
            strip: bare.strips[0].id.clone(),
            fix: last,
            time: t_last,
            part: "centre and attitude",
        }),
        "{:?}",
        report.findings
    );
    let e = adjust_line_scanner(&bare, &Options::default()).unwrap_err();
    assert!(matches!(e, LineScannerAdjustError::NotSolvable(_)), "{e}");
    assert!(e.to_string().contains(&format!("fix {last}")), "{e}");

    // A gap in the observations with GNSS priors only: the attitudes of
    // the fixes whose two neighbouring intervals hold no observation are
    // undetermined (the centres are held by GNSS), and the check names
    // exactly those; IMU priors only: their centres.
    for (keep_gnss, part) in [(true, "attitude"), (false, "centre")] {
        let mut gap = block.clone();
        let s = &mut gap.strips[0];
        for k in 0..s.gnss.len() {
            if keep_gnss {
                s.imu[k] = None;
            } else {
                s.gnss[k] = None;
            }
        }
        let times: Vec<f64> = s.trajectory.fixes().iter().map(|f| f.time).collect();
        let (lo, hi) = (times[8], times[14]);
        gap.observations.retain(|o| o.strip != 0 || o.time < lo || o.time > hi);
        let report = check_line_scanner(&gap);
        let named: Vec<usize> = report
            .findings
            .iter()
            .filter_map(|f| match f {
                Finding::FixUndetermined { fix, part: p, .. } if *p == part => Some(*fix),
                _ => None,
            })
            .collect();
        // Centres: the Lagrange window of an interval reaches one fix
        // further on each side than SLERP's two.
        let expected: Vec<usize> = if part == "attitude" {
            (9..=13).collect()
        } else {
            (10..=12).collect()
        };
        assert_eq!(named, expected, "{part}: {:?}", report.findings);
        assert_eq!(report.verdict, Verdict::NotSolvable);
    }
}

/// A defect the check's counting cannot see: one straight strip with GNSS
/// centres on a line, no IMU and no control leave the roll of the whole
/// block about that line free. The engine finds it, and the error names
/// the fixes and points it moves, not the engine's block numbers.
#[test]
fn a_datum_defect_beyond_counting_is_named_by_fix_and_point() {
    use colinear_photogrammetry::line_scanner::{check_line_scanner, LineScannerAdjustError};
    let cfg = LineScannerConfig {
        strips: 1,
        control_every: 0,
        ..LineScannerConfig::default()
    };
    let (mut block, _) = line_scanner_flight(&cfg, 5).unwrap();
    let s = &mut block.strips[0];
    let (a, b) = (s.gnss[0].unwrap().0, s.gnss[s.gnss.len() - 1].unwrap().0);
    let d = (b - a).normalize();
    // The nearest point on the line a–b: GNSS and the approximations.
    let on_line = |x: colinear_geometry::Vector3| a + d * (x - a).dot(&d);
    let mut fixes = s.trajectory.fixes().to_vec();
    for (k, f) in fixes.iter_mut().enumerate() {
        s.imu[k] = None;
        s.gnss[k] = s.gnss[k].map(|(x, sigma)| (on_line(x), sigma));
        f.centre_in_object = on_line(f.centre_in_object);
    }
    s.trajectory = colinear_geometry::line_scanner::Trajectory::new(fixes).unwrap();
    // Counting finds nothing wrong: every fix is reached.
    assert_eq!(check_line_scanner(&block).verdict, Verdict::Controllable);
    let e = adjust_line_scanner(&block, &Options::default()).unwrap_err();
    let LineScannerAdjustError::RankDefect { directions } = &e else {
        panic!("{e:?}")
    };
    // One direction: every fix's attitude (and the points) turn together.
    assert_eq!(directions.len(), 1, "{e}");
    let text = e.to_string();
    assert!(
        text.contains("strip S1, fix ")
            && text.contains("attitude")
            && text.contains("more")
            && !text.contains("BlockId"),
        "{text}"
    );
}
