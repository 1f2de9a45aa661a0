//! The chapter's warning before solving: a flat object field seen squarely
//! cannot give the interior orientation. Over points on a plane, with every
//! optical axis along its normal, a change of c is taken up by the heights
//! of the projection centres and a shift of x0, y0 by the tilts: the
//! Jacobian is rank-deficient whatever the approximations, while the
//! factorisation finds it only when they happen to be exact.
//!
//! The test depends on the geometry only: the points each camera's photos
//! measure (those of given coordinates where there are four or more, else
//! the tie points as intersected from the approximations too), their spread off a fitted plane against the distance
//! of the projection centres from it, and the angle of the optical axes to
//! its normal. A convergent network over a flat target (the planar
//! calibration sheet) is not flat in this sense: its axes are tilted.

use super::check::Finding;
use super::AdjustedRotation;
use super::Built;
use crate::{ImageBlock, Treatment};
use colinear_geometry::Vector3;

/// Points off their plane by at most this fraction of the distance from
/// which they are seen (1.5 m of relief at 1,500 m) are a flat field.
pub const FLAT_RELIEF: f64 = 1e-3;

/// Optical axes within this angle of the plane's normal (radians, 10°)
/// see it squarely.
pub const SQUARE_AXIS: f64 = 0.1745;

/// One finding per camera whose c, x0 or y0 is free and whose photos see
/// a flat field squarely.
pub(crate) fn flat_field_findings(block: &ImageBlock, built: &Built, kind: AdjustedRotation) -> Vec<Finding> {
    let mut out = Vec::new();
    let free = |c: &crate::Camera| {
        c.treatment[c.model.kind().focal_and_principal_point()]
            .iter()
            .any(|t| matches!(t, Treatment::Free))
    };
    if !block.cameras().iter().any(free) {
        return out;
    }
    // Photos per camera and points per photo, each formed once: the work
    // is linear in the observations however many cameras there are.
    let mut photos_of: Vec<Vec<usize>> = vec![Vec::new(); block.cameras().len()];
    for (p, ph) in block.photos().iter().enumerate() {
        if let (Some(c), Some(_)) = (block.camera_index(&ph.camera), built.photo_blocks[p]) {
            photos_of[c].push(p);
        }
    }
    let mut points_of: Vec<Vec<usize>> = vec![Vec::new(); block.photos().len()];
    for &(p, q) in block.observation_links() {
        points_of[p].push(q);
    }
    let mut seen = vec![false; block.points().len()];
    for (ci, cam) in block.cameras().iter().enumerate() {
        let photos = &photos_of[ci];
        if !free(cam) || photos.is_empty() {
            continue;
        }
        let mut list: Vec<usize> = photos.iter().flat_map(|&p| points_of[p].iter().copied()).collect();
        list.retain(|&q| !std::mem::replace(&mut seen[q], true));
        for &q in &list {
            seen[q] = false;
        }
        // Points of given coordinates where there are four or more: tie
        // points intersected from approximate orientations are wavy by
        // the approximations' errors (metres from GNSS-grade ones), which
        // is no relief.
        let value = |q: usize| built.point_blocks[q].map(|b| built.problem.values(b));
        let of = |given: bool| -> Vec<Vector3> {
            list.iter()
                .filter(|&&q| !given || block.points()[q].point_in_object.is_some())
                .filter_map(|&q| value(q))
                .map(|v| Vector3::new(v[0], v[1], v[2]))
                .collect()
        };
        let given = of(true);
        let points = if given.len() >= 4 { given } else { of(false) };
        if points.len() < 3 {
            continue;
        }
        let Some((centroid, normal, relief)) = plane(&points) else {
            continue;
        };
        let mut distance = 0.0f64;
        let mut tilt = 0.0f64;
        for &p in photos {
            let Some(b) = built.photo_blocks[p] else { continue };
            let v = built.problem.values(b);
            let centre = Vector3::new(v[0], v[1], v[2]);
            // The values were formed from a rotation matrix: they form one.
            let Ok(r) = kind.matrix(&v[3..]) else { continue };
            let axis = r * Vector3::new(0.0, 0.0, -1.0);
            distance = distance.max((centre - centroid).dot(&normal).abs());
            tilt = tilt.max(axis.dot(&normal).abs().clamp(0.0, 1.0).acos());
        }
        if distance > 0.0 && relief <= FLAT_RELIEF * distance && tilt <= SQUARE_AXIS {
            out.push(Finding::FlatObjectField {
                camera: cam.id.clone(),
                relief,
                distance,
                tilt,
            });
        }
    }
    out
}

/// The least-squares plane of `points`: its centroid, unit normal and the
/// rms distance of the points from it.
fn plane(points: &[Vector3]) -> Option<(Vector3, Vector3, f64)> {
    let m = points.iter().sum::<Vector3>() / points.len() as f64;
    let mut c = colinear_geometry::Matrix3::zeros();
    for p in points {
        c += (p - m) * (p - m).transpose();
    }
    let eig = colinear_geometry::linalg::symmetric_eigen(c)?;
    let (k, &lo) = eig.eigenvalues.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))?;
    let normal = eig.eigenvectors.column(k).into_owned();
    Some((m, normal, (lo.max(0.0) / points.len() as f64).sqrt()))
}
