//! Approximate values computed from the block itself, so that no photo needs
//! `approx`: the chapter allows values "computed from the control points".
//!
//! Photos are resected from the points of known (or already intersected)
//! coordinates they measure — DLT with ≥ 6 non-coplanar points, Grunert's
//! P3P with ≥ 3 (a fourth choosing among its solutions), the planar
//! homography with ≥ 4, the 2D similarity of a near-vertical photo — and
//! refined by a single-photo adjustment; tie points seen by two oriented
//! photos are intersected; and the two alternate until nothing more can be
//! oriented. Photos that see too little control are oriented through a
//! model: relative orientation of the best pair (essential matrix), grown by
//! the same alternation, brought onto the control by a 3D similarity.

use super::{adjust, AdjustError, AdjustmentSettings};
use crate::{
    Camera, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, OrientationState, Photo, PointRole,
};
use colinear_geometry::estimate::{
    dlt, homography_resection, intersect_n_rays, p3p, p3p_resection, relative_orientation, similarity_3d,
    vertical_photo_similarity, RayObservation,
};
use colinear_geometry::{InteriorOrientation, Matrix3, RotationMatrix, Vector2, Vector3};

/// How a photo's approximate orientation was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ApproximationMethod {
    /// Given in the input.
    Given,
    /// DLT from ≥ 6 non-coplanar points.
    Dlt,
    /// Grunert's three-point resection, the fourth point choosing.
    P3p,
    /// Plane-to-photo homography from ≥ 4 points.
    Homography,
    /// 2D similarity of a near-vertical photo.
    VerticalSimilarity,
    /// Relative orientation of a pair, grown into a model and brought onto
    /// the control by a 3D similarity.
    RelativeOrientation,
}

/// The block's observations indexed by photo and by point.
struct Context<'a> {
    block: &'a ImageBlock,
    per_photo: &'a [Vec<usize>],
    per_point: &'a [Vec<usize>],
    /// Per photo: the camera the approximations take
    /// ([`CameraModel::approximation_interior`](colinear_geometry::CameraModel::approximation_interior)).
    io: &'a [Option<InteriorOrientation>],
    /// Per observation: its coordinates in that camera (`None`: the lens
    /// cannot be inverted there).
    xy: &'a [Option<Vector2<f64>>],
}

/// Alternates resection of unoriented photos (from ≥ `min_points` points of
/// known coordinates) and intersection of points seen by two oriented
/// photos until neither makes progress.
fn grow(
    ctx: &Context<'_>,
    eo: &mut [Option<ExteriorOrientation>],
    method: &mut [Option<ApproximationMethod>],
    xyz: &mut [Option<Vector3>],
    min_points: usize,
) {
    let block = ctx.block;
    let io_of = |pi: usize| ctx.io[pi];
    loop {
        let mut progress = false;
        for pi in 0..eo.len() {
            if eo[pi].is_some() || ctx.per_photo[pi].is_empty() {
                continue;
            }
            let Some(io) = io_of(pi) else { continue };
            let (mut pts, mut xy) = (Vec::new(), Vec::new());
            for &oi in &ctx.per_photo[pi] {
                if let (Some(x), Some(q)) = (xyz[block.observation_links()[oi].1], ctx.xy[oi]) {
                    pts.push(x);
                    xy.push(q);
                }
            }
            if pts.len() < min_points.max(3) {
                continue;
            }
            if let Some((e, m)) = resect_approximately(&io, &pts, &xy) {
                eo[pi] = Some(e);
                method[pi] = Some(m);
                progress = true;
            }
        }
        for (qi, obs) in ctx.per_point.iter().enumerate() {
            if xyz[qi].is_some() {
                continue;
            }
            let rays: Vec<(InteriorOrientation, ExteriorOrientation, Vector2<f64>)> = obs
                .iter()
                .filter_map(|&oi| {
                    let pi = block.observation_links()[oi].0;
                    Some((io_of(pi)?, eo[pi]?, ctx.xy[oi]?))
                })
                .collect();
            if rays.len() < 2 {
                continue;
            }
            let inputs: Vec<RayObservation<'_>> = rays
                .iter()
                .map(|(io, e, xy)| RayObservation {
                    io,
                    object_from_photo: e.object_from_photo.as_matrix(),
                    centre: e.centre_in_object,
                    xy: *xy,
                })
                .collect();
            if let Ok(x) = intersect_n_rays(&inputs) {
                xyz[qi] = Some(x);
                progress = true;
            }
        }
        if !progress {
            break;
        }
    }
}

/// Orientations of every photo the model reaches, in the object frame.
fn model_approximations(ctx: &Context<'_>) -> Option<Vec<Option<ExteriorOrientation>>> {
    let block = ctx.block;
    let n = block.photos().len();
    // The seed: the pair sharing the most points (≥ 8).
    let mut common = std::collections::HashMap::<(usize, usize), Vec<(usize, usize)>>::new();
    for obs in ctx.per_point {
        let photos: Vec<(usize, usize)> = obs.iter().map(|&oi| (block.observation_links()[oi].0, oi)).collect();
        for (i, &(pa, oa)) in photos.iter().enumerate() {
            for &(pb, ob) in &photos[i + 1..] {
                let key = if pa < pb { (pa, pb) } else { (pb, pa) };
                let pair = if pa < pb { (oa, ob) } else { (ob, oa) };
                common.entry(key).or_default().push(pair);
            }
        }
    }
    let ((pa, pb), pairs) = common
        .into_iter()
        .filter(|(_, v)| v.len() >= 8)
        .max_by_key(|(k, v)| (v.len(), std::cmp::Reverse(*k)))?;
    let (ioa, iob) = (ctx.io[pa]?, ctx.io[pb]?);
    let xa: Vec<Vector2<f64>> = pairs.iter().map(|&(oa, _)| ctx.xy[oa]).collect::<Option<_>>()?;
    let xb: Vec<Vector2<f64>> = pairs.iter().map(|&(_, ob)| ctx.xy[ob]).collect::<Option<_>>()?;
    let (r2, base) = relative_orientation(&ioa, &xa, &iob, &xb).ok()?;
    let mut eo: Vec<Option<ExteriorOrientation>> = vec![None; n];
    eo[pa] = Some(ExteriorOrientation {
        centre_in_object: Vector3::zeros(),
        object_from_photo: RotationMatrix::identity(),
    });
    eo[pb] = Some(ExteriorOrientation {
        centre_in_object: base,
        object_from_photo: RotationMatrix::new(r2).ok()?,
    });
    let mut method = vec![None; n];
    let mut xyz: Vec<Option<Vector3>> = vec![None; block.points().len()];
    grow(ctx, &mut eo, &mut method, &mut xyz, 6);
    // The similarity onto the control points the model reached.
    let (mut from, mut to) = (Vec::new(), Vec::new());
    for (qi, p) in block.points().iter().enumerate() {
        if let (PointRole::Control, Some(x), Some(m)) = (p.role, p.point_in_object, xyz[qi]) {
            from.push(m);
            to.push(x);
        }
    }
    let (s, r, t) = similarity_3d(&from, &to).ok()?;
    Some(
        eo.into_iter()
            .map(|e| {
                let e = e?;
                let rot = RotationMatrix::new(r * e.object_from_photo.as_matrix()).ok()?;
                Some(ExteriorOrientation {
                    centre_in_object: r * e.centre_in_object * s + t,
                    object_from_photo: rot,
                })
            })
            .collect(),
    )
}

/// The approximate exterior orientation of one photo from points of known
/// coordinates, refined by a single-photo adjustment when that converges.
pub fn resect_approximately(
    io: &InteriorOrientation,
    points: &[Vector3],
    xy: &[Vector2<f64>],
) -> Option<(ExteriorOrientation, ApproximationMethod)> {
    let mut candidates: Vec<(Matrix3, Vector3, ApproximationMethod)> = Vec::new();
    if let Ok(d) = dlt(points, xy) {
        candidates.push((d.object_from_photo, d.centre, ApproximationMethod::Dlt));
    }
    if points.len() == 3 {
        // Three points admit up to four exact solutions and nothing in the
        // data chooses: take the one nearest the near-vertical similarity
        // (the chapter's aerial case), else the first in front.
        let reference = vertical_photo_similarity(points, xy, io).ok();
        let mut sols = p3p(io, &[points[0], points[1], points[2]], &[xy[0], xy[1], xy[2]]);
        if let Some((rr, _)) = reference {
            let angle = |r: &Matrix3| (rr.transpose() * r).trace();
            sols.sort_by(|a, b| angle(&b.0).total_cmp(&angle(&a.0)));
        }
        if let Some((r, c)) = sols.first() {
            candidates.push((*r, *c, ApproximationMethod::P3p));
        }
    } else if let Ok((r, c)) = p3p_resection(io, points, xy) {
        candidates.push((r, c, ApproximationMethod::P3p));
    }
    if let Ok((r, c)) = homography_resection(points, xy, io) {
        candidates.push((r, c, ApproximationMethod::Homography));
    }
    if let Ok((r, c)) = vertical_photo_similarity(points, xy, io) {
        candidates.push((r, c, ApproximationMethod::VerticalSimilarity));
    }
    let mut fallback = None;
    for (r, c, method) in candidates {
        let Ok(rot) = RotationMatrix::new(r) else { continue };
        let eo = ExteriorOrientation {
            centre_in_object: c,
            object_from_photo: rot,
        };
        if points.len() >= 3 {
            if let Some(refined) = refine(io, points, xy, &eo) {
                return Some((refined, method));
            }
        }
        fallback.get_or_insert((eo, method));
    }
    fallback
}

/// Single-photo resection by the adjustment (IO fixed, points fixed).
fn refine(
    io: &InteriorOrientation,
    points: &[Vector3],
    xy: &[Vector2<f64>],
    eo: &ExteriorOrientation,
) -> Option<ExteriorOrientation> {
    let mut b = ImageBlock::new();
    let cam = crate::CameraId("c".into());
    let photo = crate::PhotoId("p".into());
    b.add_camera(Camera::calibrated(cam.clone(), *io)).ok()?;
    b.add_photo(Photo {
        id: photo.clone(),
        camera: cam,
        orientation: Some(OrientationState::Approximate(*eo)),
        fixed: Vec::new(),
        prior: None,
    })
    .ok()?;
    for (i, (x, q)) in points.iter().zip(xy).enumerate() {
        let id = crate::PointId(format!("{i}"));
        b.add_point(ObjectPoint {
            id: id.clone(),
            point_in_object: Some(*x),
            role: PointRole::Control,
            sigma: None,
        })
        .ok()?;
        b.add_observation(ImageObservation {
            photo: photo.clone(),
            point: id,
            xy_in_photo: *q,
            precision: crate::ObservationPrecision::Sigma(1.0),
        })
        .ok()?;
    }
    let settings = AdjustmentSettings {
        options: colinear_lsq::Options {
            compute_covariance: false,
            ..Default::default()
        },
        ..Default::default()
    };
    let a = adjust(&b, &settings).ok()?;
    if !a.converged() {
        return None;
    }
    let p = a.photos.first()?;
    let r = settings.rotation.matrix(&p.rotation).ok()?;
    Some(ExteriorOrientation {
        centre_in_object: p.centre_in_object,
        object_from_photo: RotationMatrix::new(r).ok()?,
    })
}

/// A copy of the block with every measured photo given an approximate
/// orientation, and the method used per photo (block order; None for photos
/// without measurements).
pub fn complete_approximations(
    block: &ImageBlock,
) -> Result<(ImageBlock, Vec<Option<ApproximationMethod>>), AdjustError> {
    let n_photos = block.photos().len();
    let mut eo: Vec<Option<ExteriorOrientation>> = block
        .photos()
        .iter()
        .map(|p| p.orientation.map(|o| *o.orientation()))
        .collect();
    let mut method: Vec<Option<ApproximationMethod>> =
        eo.iter().map(|e| e.map(|_| ApproximationMethod::Given)).collect();
    // Coordinates usable for resection: control points, tie points with
    // given approximations, and (as they come) intersected tie points.
    // Check points are not used: they stay an independent check.
    let mut xyz: Vec<Option<Vector3>> = block
        .points()
        .iter()
        .map(|p| {
            if p.role == PointRole::Check {
                None
            } else {
                p.point_in_object
            }
        })
        .collect();
    let mut per_photo: Vec<Vec<usize>> = vec![Vec::new(); n_photos];
    let mut per_point: Vec<Vec<usize>> = vec![Vec::new(); block.points().len()];
    for (oi, &(p, q)) in block.observation_links().iter().enumerate() {
        per_photo[p].push(oi);
        per_point[q].push(oi);
    }
    let io: Vec<Option<InteriorOrientation>> = block
        .photos()
        .iter()
        .map(|p| block.camera(&p.camera).map(|c| c.model.approximation_interior()))
        .collect();
    let xy: Vec<Option<Vector2<f64>>> = block
        .observations()
        .iter()
        .zip(block.observation_links())
        .map(|(o, &(p, _))| {
            let cam = block.camera(&block.photos()[p].camera)?;
            cam.model.ideal_photo_coordinates(&o.xy_in_photo).ok()
        })
        .collect();
    let ctx = Context {
        block,
        per_photo: &per_photo,
        per_point: &per_point,
        io: &io,
        xy: &xy,
    };
    // A: resection from ≥ 6 known points (DLT or homography: reliable at
    // any attitude), alternating with intersection.
    grow(&ctx, &mut eo, &mut method, &mut xyz, 6);
    // B: photos left over are oriented through a model: relative
    // orientation of the best pair, grown by resection and intersection in
    // the model frame, brought onto the control by a 3D similarity.
    if (0..n_photos).any(|pi| eo[pi].is_none() && !per_photo[pi].is_empty()) {
        if let Some(model) = model_approximations(&ctx) {
            for pi in 0..n_photos {
                if eo[pi].is_none() {
                    if let Some(e) = model[pi] {
                        eo[pi] = Some(e);
                        method[pi] = Some(ApproximationMethod::RelativeOrientation);
                    }
                }
            }
            grow(&ctx, &mut eo, &mut method, &mut xyz, 6);
        }
    }
    // C: whatever is left, from ≥ 3 points (the similarity of a
    // near-vertical photo included).
    grow(&ctx, &mut eo, &mut method, &mut xyz, 3);
    let mut out = ImageBlock::new();
    let err = AdjustError::Block;
    for c in block.cameras() {
        out.add_camera(c.clone()).map_err(err)?;
    }
    for (pi, p) in block.photos().iter().enumerate() {
        let mut p = p.clone();
        if p.orientation.is_none() {
            match eo[pi] {
                Some(e) => p.orientation = Some(OrientationState::Approximate(e)),
                None if !per_photo[pi].is_empty() => return Err(AdjustError::NoApproximation { photo: p.id.clone() }),
                None => {}
            }
        }
        out.add_photo(p).map_err(err)?;
    }
    for p in block.points() {
        out.add_point(p.clone()).map_err(err)?;
    }
    for o in block.observations() {
        out.add_observation(o.clone()).map_err(err)?;
    }
    Ok((out, method))
}
