//! The verdict on a line scanner block before solving: the chapter's
//! counts and what cannot be determined.

use super::LineScannerBlock;
use crate::adjust::check::count_points;
use crate::adjust::{CheckReport, Finding};
use colinear_lsq::Verdict;
use std::collections::HashMap;

/// Counts equations and unknowns, as for frames:
/// - n: 2 per observation (x along the line, y across it), 3 per GNSS and
///   3 per IMU prior of a fix, 3 per weighted control point;
/// - u: 7 per fix (X0, Y0, Z0, q0..q3), 3 per point not held fixed;
/// - conditions: 1 per fix (the quaternion's unit norm);
///
/// and finds what no count shows: tie and check points on fewer than two
/// rays, fixes whose centre or attitude nothing reaches (no observation
/// whose interpolation involves it, no GNSS resp. IMU prior), no datum.
/// What the structure cannot show (a fix reached by one observation only)
/// the engine's factorisation finds as a rank defect. Observations that name a strip,
/// line or point the block lacks are the adjustment's errors, not counted.
pub fn check_line_scanner(block: &LineScannerBlock) -> CheckReport {
    let mut findings = Vec::new();
    if block.observations.is_empty() {
        findings.push(Finding::EmptyBlock);
    }
    let index: HashMap<_, usize> = block.points.iter().enumerate().map(|(i, p)| (&p.id, i)).collect();
    let mut rays = vec![0usize; block.points.len()];
    // Per strip, per fix: whether an observation's interpolation window
    // reaches its centre (the Lagrange fixes, 2 to 4) and its attitude (the
    // two fixes SLERP joins).
    let mut centre_reached: Vec<Vec<bool>> = block
        .strips
        .iter()
        .map(|s| vec![false; s.trajectory.fixes().len()])
        .collect();
    let mut attitude_reached = centre_reached.clone();
    let mut equations = 0;
    for o in &block.observations {
        let (Some(&p), Some(strip)) = (index.get(&o.point), block.strips.get(o.strip)) else {
            continue;
        };
        let Ok(pose) = strip.trajectory.pose(o.time) else {
            continue;
        };
        rays[p] += 1;
        equations += 2;
        for &(k, _) in &pose.position_weights {
            centre_reached[o.strip][k] = true;
        }
        for (k, _) in &pose.attitude_jacobians {
            attitude_reached[o.strip][*k] = true;
        }
    }
    let mut unknowns = 0;
    let mut conditions = 0;
    let mut datum = false;
    for (si, s) in block.strips.iter().enumerate() {
        for (k, f) in s.trajectory.fixes().iter().enumerate() {
            unknowns += 7;
            conditions += 1;
            let gnss = s.gnss.get(k).is_some_and(Option::is_some);
            let imu = s.imu.get(k).is_some_and(Option::is_some);
            equations += 3 * (gnss as usize + imu as usize);
            datum |= gnss;
            let part = match (centre_reached[si][k] || gnss, attitude_reached[si][k] || imu) {
                (true, true) => None,
                (false, true) => Some("centre"),
                (true, false) => Some("attitude"),
                (false, false) => Some("centre and attitude"),
            };
            if let Some(part) = part {
                findings.push(Finding::FixUndetermined {
                    strip: s.id.clone(),
                    fix: k,
                    time: f.time,
                    part,
                });
            }
        }
    }
    let points = count_points(&block.points, &rays, &mut findings, |point, rays| {
        Finding::PointOnFewerThanTwoRays { point, rays }
    });
    equations += points.equations;
    unknowns += points.unknowns;
    datum |= points.datum;
    if !datum && !block.observations.is_empty() {
        findings.push(Finding::NoDatum);
    }
    let mut report = CheckReport {
        verdict: Verdict::Controllable,
        equations,
        unknowns,
        conditions,
        redundancy: equations as i64 - unknowns as i64 + conditions as i64,
        findings,
    };
    report.settle();
    report
}
