//! The chapter's warning before solving: a flat object field seen squarely
//! cannot give the interior orientation. Over points on a plane, with every
//! optical axis along its normal, a change of c is taken up by the heights
//! of the projection centres and a shift of x0, y0 by the tilts: the
//! Jacobian is rank-deficient whatever the approximations, while the
//! factorisation finds it only when they happen to be exact.
//!
//! The test depends on the geometry only, not on the quality of the
//! approximations nor on the number of control points:
//! - the relief: with four or more points of given coordinates, their
//!   spread off their plane; with fewer (the chapter's pair has three),
//!   the photo coordinates themselves. Photos of a plane are related by a
//!   homography, and a point off the plane by Δh breaks it by its
//!   parallax `c·B·Δh/d²` (base B, distance d), so each pair of photos
//!   sharing five or more points gives its relief as `δ·d²/(c·B)` from the
//!   RMS misfit δ of its homography; the field's relief is the largest.
//!   Tie points intersected from approximations 1° off are tens of metres
//!   off any plane, which is no relief (#29);
//! - the distance of the projection centres from the plane, and the angle
//!   of the optical axes to its normal, from the approximations (1° or
//!   metres off change neither test).
//!
//! A convergent network over a flat target (the planar calibration sheet)
//! is not flat in this sense: its axes are tilted.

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
        // The plane through the given points where there are three (exact
        // through three), else through all as intersected.
        let given = of(true);
        let enough_given = given.len() >= 4;
        let points = if given.len() >= 3 { given } else { of(false) };
        if points.len() < 3 {
            continue;
        }
        let Some((centroid, normal, plane_relief)) = plane(&points) else {
            continue;
        };
        let centres: Vec<Option<Vector3>> = photos
            .iter()
            .map(|&p| built.photo_blocks[p].map(|b| Vector3::from_column_slice(&built.problem.values(b)[..3])))
            .collect();
        let relief = if enough_given {
            plane_relief
        } else {
            match pair_relief(block, photos, &centres, &centroid, &normal, focal(&cam.model)) {
                Some(r) => r,
                // No pair shares five points: the intersected points'.
                None => match plane(&of(false)) {
                    Some((_, _, r)) => r,
                    None => continue,
                },
            }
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

/// The focal length in the units of the camera's photo coordinates (c, or
/// fx in pixels).
fn focal(model: &colinear_geometry::CameraModel) -> f64 {
    match model {
        colinear_geometry::CameraModel::Photogrammetric(io) => io.c,
        colinear_geometry::CameraModel::OpenCv(cam) => cam.fx,
    }
}

/// The relief the photo coordinates show, without any object coordinates:
/// for every pair of `photos` that share five or more points, the RMS
/// misfit δ of the homography between their coordinates, as relief
/// `δ·d²/(c·B)` (d the pair's distance from the plane, B its base); the
/// largest over the pairs, or `None` where no pair has five points.
fn pair_relief(
    block: &ImageBlock,
    photos: &[usize],
    centres: &[Option<Vector3>],
    centroid: &Vector3,
    normal: &Vector3,
    c: f64,
) -> Option<f64> {
    use colinear_geometry::Vector2;
    use std::collections::HashMap;
    let obs = block.observations();
    let mut xy_of: Vec<HashMap<usize, Vector2<f64>>> = vec![HashMap::new(); photos.len()];
    let index: HashMap<usize, usize> = photos.iter().enumerate().map(|(k, &p)| (p, k)).collect();
    for (o, &(p, q)) in obs.iter().zip(block.observation_links()) {
        if let Some(&k) = index.get(&p) {
            xy_of[k].insert(q, o.xy_in_photo);
        }
    }
    let mut worst: Option<f64> = None;
    // Each photo with its nearest neighbours along the list (the strips'
    // order): a bounded number of pairs however large the block.
    const NEIGHBOURS: usize = 3;
    for a in 0..photos.len() {
        for b in a + 1..(a + 1 + NEIGHBOURS).min(photos.len()) {
            let (Some(ca), Some(cb)) = (centres[a], centres[b]) else {
                continue;
            };
            let shared: Vec<(Vector2<f64>, Vector2<f64>)> = xy_of[a]
                .iter()
                .filter_map(|(q, xa)| xy_of[b].get(q).map(|xb| (*xa, *xb)))
                .collect();
            if shared.len() < 5 {
                continue;
            }
            let (from, to): (Vec<_>, Vec<_>) = shared.into_iter().unzip();
            let Ok(h) = colinear_geometry::estimate::plane_to_image_homography(&from, &to) else {
                continue;
            };
            let misfit = from
                .iter()
                .zip(&to)
                .map(|(f, t)| {
                    let m = h * Vector3::new(f.x, f.y, 1.0);
                    if m.z.abs() < f64::MIN_POSITIVE {
                        return f64::INFINITY;
                    }
                    (Vector2::new(m.x / m.z, m.y / m.z) - t).norm_squared()
                })
                .sum::<f64>();
            let delta = (misfit / from.len() as f64).sqrt();
            let base = (ca - cb).norm();
            let d = 0.5 * ((ca - centroid).dot(normal).abs() + (cb - centroid).dot(normal).abs());
            if !(base > 0.0 && c > 0.0 && delta.is_finite()) {
                continue;
            }
            let relief = delta * d * d / (c * base);
            worst = Some(worst.map_or(relief, |w: f64| w.max(relief)));
        }
    }
    worst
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
