//! Approximate values computed from the block itself, so that no photo needs
//! `approx`: the chapter allows values "computed from the control points".
//!
//! Photos are resected from the points of known (or already intersected)
//! coordinates they measure — DLT with ≥ 6 non-coplanar points, Grunert's
//! P3P with ≥ 3 (a fourth choosing among its solutions), the planar
//! homography with ≥ 4, the 2D similarity of a near-vertical photo — and
//! refined by a single-photo adjustment, and kept only where it fits its
//! points; tie points seen by two oriented photos are intersected; and the
//! two alternate until nothing more can be oriented. Photos that see too
//! little control are oriented through a model: relative orientation of
//! the best-connected pair, then photo by photo along and across the strips
//! (each next photo resected from the model's intersected points, or
//! rotated by its relative orientation to an oriented neighbour and placed
//! by ≥ 2 model points, or along its base by one), adjusted as a block of
//! its own whenever it drifts, and the whole model brought onto the control
//! it intersects, wherever that is, by a 3D similarity.

use super::{adjust, AdjustError, AdjustmentSettings};
use crate::{
    Camera, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, OrientationState, Photo, PointRole,
};
use colinear_geometry::estimate::{
    centre_from_rotation, dlt, homography_resection, intersect_n_rays, p3p, p3p_resection, relative_orientation,
    similarity_3d, vertical_photo_similarity, RayObservation,
};
use colinear_geometry::{project_with_matrix, InteriorOrientation, Matrix3, RotationMatrix, Vector2, Vector3};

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

/// The point where the rays (camera, orientation, photo coordinates in
/// that camera) meet, from two or more of them; `None` where they do not.
fn intersect_rays(
    rays: impl Iterator<Item = (InteriorOrientation, ExteriorOrientation, Vector2<f64>)>,
) -> Option<Vector3> {
    let rays: Vec<_> = rays.collect();
    if rays.len() < 2 {
        return None;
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
    intersect_n_rays(&inputs).ok()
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
            // Only an orientation that fits its points is built on: one bad
            // photo would carry its error into every point it intersects.
            if let Some((e, m)) = resect_approximately(&io, &pts, &xy).filter(|(e, _)| acceptable(&io, e, &pts, &xy)) {
                eo[pi] = Some(e);
                method[pi] = Some(m);
                progress = true;
            }
        }
        for (qi, obs) in ctx.per_point.iter().enumerate() {
            if xyz[qi].is_some() {
                continue;
            }
            let rays = obs.iter().filter_map(|&oi| {
                let pi = block.observation_links()[oi].0;
                Some((io_of(pi)?, eo[pi]?, ctx.xy[oi]?))
            });
            if let Some(x) = intersect_rays(rays) {
                xyz[qi] = Some(x);
                progress = true;
            }
        }
        if !progress {
            break;
        }
    }
}

/// A resected photo is accepted when the RMS of its reprojection errors
/// over the points it was resected from is below this fraction of c
/// (5e-3: 0.5 mm at c = 100 mm, an angle of about 0.3°). A wrong P3P branch
/// or a DLT of near-flat ground misses by far more; a right solution in a
/// model that drifts slowly along a chain of photos by far less.
const ACCEPT_RMS_OVER_C: f64 = 2e-2;

/// The fewest points two photos share for their relative orientation (the
/// 8-point essential matrix).
const RELATIVE_ORIENTATION_POINTS: usize = 8;

/// A photo whose fit to the model's points has an RMS above this fraction
/// of c (1.5e-4: 15 µm at c = 100 mm, five times a good measurement's
/// sigma) shows the model drifting: the model is adjusted before it grows
/// further ([`adjust_model`]).
const DRIFT_RMS_OVER_C: f64 = 1.5e-4;

/// The model is adjusted again only once it has grown by at least
/// 1/`ADJUST_GROWTH` of its size at the last adjustment, so that the
/// adjustments' sizes grow geometrically and their total stays a small
/// multiple of the last one.
const ADJUST_GROWTH: usize = 4;

/// The iterations of a model's adjustment while it grows: it starts from
/// orientations that fit to a fraction of a millimetre, where Gauss–Newton
/// gains little after three.
const MODEL_ITERATIONS: usize = 4;

/// How many of the best-connected pairs are tried as a model's seed.
const SEED_PAIRS_TRIED: usize = 5;

/// RMS of the reprojection errors `|xy − x(R, C, X)|` (photo units);
/// infinite when a point is behind the photo.
fn reprojection_rms(
    io: &InteriorOrientation,
    eo: &ExteriorOrientation,
    points: &[Vector3],
    xy: &[Vector2<f64>],
) -> f64 {
    let n = points.len().min(xy.len());
    if n == 0 {
        return f64::INFINITY;
    }
    let r = eo.object_from_photo.as_matrix();
    let sum: f64 = points[..n]
        .iter()
        .zip(xy)
        .map(|(x, q)| {
            project_with_matrix(io, r, &eo.centre_in_object, x)
                .map(|p| (p - q).norm_squared())
                .unwrap_or(f64::INFINITY)
        })
        .sum();
    (sum / n as f64).sqrt()
}

/// Is the orientation's fit to its points good enough to build on
/// ([`ACCEPT_RMS_OVER_C`])?
fn acceptable(io: &InteriorOrientation, eo: &ExteriorOrientation, points: &[Vector3], xy: &[Vector2<f64>]) -> bool {
    reprojection_rms(io, eo, points, xy) < ACCEPT_RMS_OVER_C * io.c
}

/// Single-photo resection by Gauss–Newton, IO and points fixed: the
/// collinearity equations linearised in the centre and in the local update
/// of the rotation `R ⊕ δ = Exp(δ) R` (the adjustment's own parameters and
/// derivatives, [`colinear_geometry::project`]); a step is halved (at most
/// 8 times) until vᵀv decreases; at most 20 iterations, stopping once vᵀv
/// changes by less than 1e-12 relatively. Needs ≥ 3 points; `None` where
/// the normal equations are singular or a point falls behind the photo.
fn refine_pose(
    io: &InteriorOrientation,
    points: &[Vector3],
    xy: &[Vector2<f64>],
    eo: &ExteriorOrientation,
) -> Option<ExteriorOrientation> {
    use colinear_geometry::{project, ProjectionJacobians, RotationParameterisation};
    use nalgebra::{SMatrix, SVector};
    let n = points.len().min(xy.len());
    if n < 3 {
        return None;
    }
    let cost = |rot: &RotationMatrix, c: &Vector3| -> Option<f64> {
        let mut sum = 0.0;
        for (x, q) in points[..n].iter().zip(xy) {
            sum += (q - project(io, rot, c, x, None).ok()?).norm_squared();
        }
        Some(sum)
    };
    let (mut rot, mut centre) = (eo.object_from_photo, eo.centre_in_object);
    let mut f = cost(&rot, &centre)?;
    for _ in 0..20 {
        let mut normal = SMatrix::<f64, 6, 6>::zeros();
        let mut rhs = SVector::<f64, 6>::zeros();
        for (x, q) in points[..n].iter().zip(xy) {
            let mut j = ProjectionJacobians::<3>::default();
            let p = project(io, &rot, &centre, x, Some(&mut j)).ok()?;
            let mut a = SMatrix::<f64, 2, 6>::zeros();
            a.fixed_view_mut::<2, 3>(0, 0).copy_from(&j.d_xy_d_centre);
            a.fixed_view_mut::<2, 3>(0, 3).copy_from(&j.d_xy_d_rotation);
            normal += a.transpose() * a;
            rhs += a.transpose() * (q - p);
        }
        let step = normal.cholesky()?.solve(&rhs);
        let mut scale = 1.0;
        let mut improved = None;
        for _ in 0..8 {
            let d = step * scale;
            let c = centre + Vector3::new(d[0], d[1], d[2]);
            let r = rot.plus(&Vector3::new(d[3], d[4], d[5]));
            if let Some(g) = cost(&r, &c).filter(|g| *g <= f) {
                improved = Some((r, c, g));
                break;
            }
            scale *= 0.5;
        }
        let Some((r, c, g)) = improved else { break };
        let change = f - g;
        (rot, centre, f) = (r, c, g);
        if change <= 1e-12 * f.max(f64::MIN_POSITIVE) {
            break;
        }
    }
    Some(ExteriorOrientation {
        centre_in_object: centre,
        object_from_photo: RotationMatrix::new(*rot.as_matrix()).ok()?,
    })
}

/// The centre of a photo of known rotation `r` on the line from its
/// neighbour's centre `c_nb` along the base direction `base` (both from the
/// relative orientation of the pair), `C = c_nb + s·base`, scaled by n ≥ 1
/// points of known coordinates: each `Xᵢ − C` should lie along its ray
/// `uᵢ = R (x'ᵢ, y'ᵢ, −c)ᵀ / |…|`, so s minimises
/// `Σ |(I − uᵢuᵢᵀ)(Xᵢ − c_nb − s·base)|²`:
/// `s = Σ baseᵀPᵢ(Xᵢ − c_nb) / Σ baseᵀPᵢ base`, `Pᵢ = I − uᵢuᵢᵀ`. The
/// transfer of scale through a point seen in three photos, the only way on
/// when the photo sees fewer than two model points. `None` unless s > 0.
fn centre_along_base(
    io: &InteriorOrientation,
    r: &Matrix3,
    c_nb: &Vector3,
    base: &Vector3,
    points: &[Vector3],
    xy: &[Vector2<f64>],
) -> Option<Vector3> {
    let (mut num, mut den) = (0.0, 0.0);
    for (x, q) in points.iter().zip(xy) {
        let u = (r * Vector3::new(q.x - io.x0, q.y - io.y0, -io.c)).try_normalize(f64::MIN_POSITIVE)?;
        let p = Matrix3::identity() - u * u.transpose();
        num += base.dot(&(p * (x - c_nb)));
        den += base.dot(&(p * base));
    }
    let s = num / den;
    (s.is_finite() && s > 0.0).then(|| c_nb + base * s)
}

/// The observations two photos share, as (observation in a, observation in b).
fn shared_observations(ctx: &Context<'_>, pa: usize, pb: usize) -> Vec<(usize, usize)> {
    let links = ctx.block.observation_links();
    ctx.per_photo[pa]
        .iter()
        .filter_map(|&oa| {
            let q = links[oa].1;
            let ob = ctx.per_point[q].iter().copied().find(|&ob| links[ob].0 == pb)?;
            Some((oa, ob))
        })
        .collect()
}

/// Relative orientation of photo `pb` with respect to photo `pa`
/// ([`relative_orientation`]): R_b in a's photo frame and the unit base.
fn relative_pair(ctx: &Context<'_>, pa: usize, pb: usize) -> Option<(Matrix3, Vector3)> {
    let shared = shared_observations(ctx, pa, pb);
    let (mut xa, mut xb) = (Vec::with_capacity(shared.len()), Vec::with_capacity(shared.len()));
    for (oa, ob) in shared {
        if let (Some(a), Some(b)) = (ctx.xy[oa], ctx.xy[ob]) {
            xa.push(a);
            xb.push(b);
        }
    }
    relative_orientation(&ctx.io[pa]?, &xa, &ctx.io[pb]?, &xb).ok()
}

/// A model: photos oriented and points intersected in one frame of its own.
/// Its datum: photo `datum.0` held, and component `datum.2` of photo
/// `datum.1`'s centre held (the model's scale).
struct Model {
    eo: Vec<Option<ExteriorOrientation>>,
    xyz: Vec<Option<Vector3>>,
    datum: (usize, usize, usize),
}

/// Adjusts the model as an image block of its own (the crate's [`adjust`],
/// IO fixed): its oriented photos, every point two of them see as a tie
/// point (from the model's coordinates where it has them, else intersected
/// by the adjustment), the datum held. This removes the drift of a model
/// chained photo by photo, and makes the linear relative orientation of a
/// seed pair rigorous (the essential matrix is poor over nearly flat
/// ground: a plane is its degenerate case). On convergence the model takes
/// the adjusted orientations and points (points fewer than two of its
/// photos see are dropped) and true is returned; else it is unchanged.
/// At most `max_iterations`: a model adjusted before needs few, and one
/// that reached that limit with a lower vᵀPv is taken too.
fn adjust_model(ctx: &Context<'_>, model: &mut Model, max_iterations: usize) -> bool {
    match adjusted_model(ctx, model, max_iterations) {
        Some((eo, xyz)) => {
            model.eo = eo;
            model.xyz = xyz;
            true
        }
        None => false,
    }
}

/// The adjusted orientations and points of [`adjust_model`].
fn adjusted_model(ctx: &Context<'_>, model: &Model, max_iterations: usize) -> Option<ModelFrame> {
    use crate::{CameraId, ObservationPrecision, PhotoId, PointId};
    let links = ctx.block.observation_links();
    let (pa, pb, held) = model.datum;
    let mut b = ImageBlock::new();
    let mut cameras: Vec<&CameraId> = Vec::new();
    for (p, e) in model.eo.iter().enumerate() {
        let Some(e) = *e else { continue };
        let camera = &ctx.block.photos()[p].camera;
        if !cameras.contains(&camera) {
            b.add_camera(Camera::calibrated(camera.clone(), ctx.io[p]?)).ok()?;
            cameras.push(camera);
        }
        b.add_photo(Photo {
            id: PhotoId(format!("{p}")),
            camera: camera.clone(),
            orientation: Some(if p == pa {
                OrientationState::Known(e)
            } else {
                OrientationState::Approximate(e)
            }),
            fixed: if p == pb {
                vec![["X0", "Y0", "Z0"][held].to_string()]
            } else {
                Vec::new()
            },
            prior: None,
        })
        .ok()?;
    }
    for (q, obs) in ctx.per_point.iter().enumerate() {
        let seen: Vec<(usize, Vector2<f64>)> = obs
            .iter()
            .filter_map(|&oi| {
                let p = links[oi].0;
                model.eo[p]?;
                Some((p, ctx.xy[oi]?))
            })
            .collect();
        if seen.len() < 2 {
            continue;
        }
        let id = PointId(format!("{q}"));
        b.add_point(ObjectPoint {
            id: id.clone(),
            point_in_object: model.xyz[q],
            role: PointRole::Tie,
            sigma: None,
        })
        .ok()?;
        for (p, xy) in seen {
            b.add_observation(ImageObservation {
                photo: PhotoId(format!("{p}")),
                point: id.clone(),
                xy_in_photo: xy,
                precision: ObservationPrecision::Sigma(1.0),
            })
            .ok()?;
        }
    }
    let settings = AdjustmentSettings {
        options: colinear_lsq::Options {
            compute_covariance: false,
            max_iterations,
            ..Default::default()
        },
        ..Default::default()
    };
    let a = adjust(&b, &settings).ok().filter(|a| {
        a.converged()
            || (a.summary.termination == colinear_lsq::Termination::MaxIterations
                && a.summary.vtpv < a.summary.initial_vtpv)
    })?;
    let mut eo = model.eo.clone();
    for r in &a.photos {
        let p: usize = r.id.0.parse().ok()?;
        *eo.get_mut(p)? = Some(ExteriorOrientation {
            centre_in_object: r.centre_in_object,
            object_from_photo: RotationMatrix::new(settings.rotation.matrix(&r.rotation).ok()?).ok()?,
        });
    }
    let mut xyz = vec![None; model.xyz.len()];
    for r in &a.points {
        let q: usize = r.id.0.parse().ok()?;
        *xyz.get_mut(q)? = Some(r.point_in_object);
    }
    Some((eo, xyz))
}

/// A model's orientations and points.
type ModelFrame = (Vec<Option<ExteriorOrientation>>, Vec<Option<Vector3>>);

impl Model {
    /// Intersects point `q` from its oriented photos (≥ 2 rays); true when
    /// it was not known before and is now.
    fn intersect(&mut self, ctx: &Context<'_>, q: usize) -> bool {
        let links = ctx.block.observation_links();
        let rays = ctx.per_point[q].iter().filter_map(|&oi| {
            let pi = links[oi].0;
            Some((ctx.io[pi]?, self.eo[pi]?, ctx.xy[oi]?))
        });
        match intersect_rays(rays) {
            Some(x) => {
                let new = self.xyz[q].is_none();
                self.xyz[q] = Some(x);
                new
            }
            None => false,
        }
    }

    /// The points of photo `pi` the model knows, and their photo coordinates.
    /// With `shared_with`, only the points that photo also sees.
    fn known_points(
        &self,
        ctx: &Context<'_>,
        pi: usize,
        shared_with: Option<usize>,
    ) -> (Vec<Vector3>, Vec<Vector2<f64>>) {
        let links = ctx.block.observation_links();
        let (mut pts, mut xy) = (Vec::new(), Vec::new());
        for &oi in &ctx.per_photo[pi] {
            let q = links[oi].1;
            if shared_with.is_some_and(|nb| !ctx.per_point[q].iter().any(|&o| links[o].0 == nb)) {
                continue;
            }
            if let (Some(x), Some(q)) = (self.xyz[q], ctx.xy[oi]) {
                pts.push(x);
                xy.push(q);
            }
        }
        (pts, xy)
    }

    /// Orients photo `pi` in the model from the points it knows: resection
    /// (P3P with ≥ 4 points, the plane homography with ≥ 4, the DLT with
    /// ≥ 6) and the relative orientation to the oriented photo it shares
    /// most points with, whose rotation then needs only ≥ 2 known points
    /// for the centre ([`centre_from_rotation`]). The candidates are ranked
    /// by their reprojection error, the best refined ([`refine_pose`]) and
    /// taken if it fits ([`acceptable`]).
    ///
    /// Where branches of the model that grew apart meet, the points a photo
    /// sees disagree by more than any one orientation fits; the photo is
    /// then oriented from the points it shares with that neighbour alone
    /// (locally consistent), and the adjustment reconciles the branches.
    fn orient(&self, ctx: &Context<'_>, pi: usize) -> Option<ExteriorOrientation> {
        let nb = self.best_oriented_neighbour(ctx, pi);
        self.orient_from(ctx, pi, nb, None)
            .or_else(|| nb.and_then(|nb| self.orient_from(ctx, pi, Some(nb), Some(nb))))
    }

    fn orient_from(
        &self,
        ctx: &Context<'_>,
        pi: usize,
        nb: Option<usize>,
        shared_with: Option<usize>,
    ) -> Option<ExteriorOrientation> {
        let io = ctx.io[pi]?;
        let (pts, xy) = self.known_points(ctx, pi, shared_with);
        if pts.len() < if nb.is_some() { 1 } else { 2 } {
            return None;
        }
        let mut candidates: Vec<(Matrix3, Vector3)> = Vec::new();
        if pts.len() >= 4 {
            candidates.extend(p3p_resection(&io, &pts, &xy).ok());
            candidates.extend(homography_resection(&pts, &xy, &io).ok());
        }
        if pts.len() >= 6 {
            candidates.extend(dlt(&pts, &xy).ok().map(|d| (d.object_from_photo, d.centre)));
        }
        if let Some(nb) = nb {
            if let (Some(e), Some((r_rel, base))) = (self.eo[nb], relative_pair(ctx, nb, pi)) {
                let r_nb = e.object_from_photo.as_matrix();
                let r = r_nb * r_rel;
                if let Ok(c) = centre_from_rotation(&io, &r, &pts, &xy) {
                    candidates.push((r, c));
                }
                if let Some(c) = centre_along_base(&io, &r, &e.centre_in_object, &(r_nb * base), &pts, &xy) {
                    candidates.push((r, c));
                }
            }
        }
        let mut ranked: Vec<(f64, ExteriorOrientation)> = candidates
            .into_iter()
            .filter_map(|(r, c)| {
                let e = ExteriorOrientation {
                    centre_in_object: c,
                    object_from_photo: RotationMatrix::new(r).ok()?,
                };
                let rms = reprojection_rms(&io, &e, &pts, &xy);
                rms.is_finite().then_some((rms, e))
            })
            .collect();
        ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
        ranked.into_iter().take(2).find_map(|(_, e)| {
            let e = if pts.len() >= 3 {
                refine_pose(&io, &pts, &xy, &e)?
            } else {
                e
            };
            acceptable(&io, &e, &pts, &xy).then_some(e)
        })
    }

    /// The oriented photo sharing the most points with `pi` (at least
    /// [`RELATIVE_ORIENTATION_POINTS`]).
    fn best_oriented_neighbour(&self, ctx: &Context<'_>, pi: usize) -> Option<usize> {
        let links = ctx.block.observation_links();
        let mut counts: Vec<(usize, usize)> = Vec::new();
        for &oi in &ctx.per_photo[pi] {
            for &oj in &ctx.per_point[links[oi].1] {
                let pj = links[oj].0;
                if pj == pi || self.eo[pj].is_none() {
                    continue;
                }
                match counts.iter_mut().find(|(p, _)| *p == pj) {
                    Some((_, k)) => *k += 1,
                    None => counts.push((pj, 1)),
                }
            }
        }
        counts
            .into_iter()
            .filter(|&(_, k)| k >= RELATIVE_ORIENTATION_POINTS)
            .max_by_key(|&(p, k)| (k, std::cmp::Reverse(p)))
            .map(|(p, _)| p)
    }
}

/// The pairs of photos still free (not oriented) sharing the most points
/// (≥ [`RELATIVE_ORIENTATION_POINTS`]), best first, at most `keep`.
fn seed_pairs(ctx: &Context<'_>, free: &[bool], keep: usize) -> Vec<(usize, usize)> {
    let links = ctx.block.observation_links();
    let mut best: Vec<(usize, usize, usize)> = Vec::new();
    let mut counts: Vec<(usize, usize)> = Vec::new();
    for pa in (0..free.len()).filter(|&p| free[p]) {
        counts.clear();
        for &oa in &ctx.per_photo[pa] {
            for &ob in &ctx.per_point[links[oa].1] {
                let pb = links[ob].0;
                if pb <= pa || !free[pb] {
                    continue;
                }
                match counts.iter_mut().find(|(p, _)| *p == pb) {
                    Some((_, k)) => *k += 1,
                    None => counts.push((pb, 1)),
                }
            }
        }
        for &(pb, k) in &counts {
            if k >= RELATIVE_ORIENTATION_POINTS {
                best.push((k, pa, pb));
            }
        }
        best.sort_by(|a, b| b.0.cmp(&a.0).then((a.1, a.2).cmp(&(b.1, b.2))));
        best.truncate(keep);
    }
    best.into_iter().map(|(_, a, b)| (a, b)).collect()
}

/// A model of the free photos: relative orientation of a seed pair, then
/// photo by photo, always the free photo that sees the most model points
/// next ([`Model::orient`]), each new photo's points intersected (and
/// those known intersected again with the new ray). A photo that cannot be
/// oriented yet is tried again once it sees more model points; every photo
/// is oriented once and queued once per point it gains, so the growth is
/// bounded by the observations.
///
/// Chained photo by photo, the model drifts (its branches disagree where
/// they meet): when a photo fits the model worse than
/// [`DRIFT_RMS_OVER_C`], or cannot be oriented, the model is adjusted
/// ([`adjust_model`]) if it grew by 1/[`ADJUST_GROWTH`] since its last
/// adjustment, and the photo and those that failed since are tried again;
/// once the queue is empty, the photos that failed get one last try after
/// an adjustment. The adjustments' sizes grow geometrically, so there are
/// O(log n) of them.
fn chain_model(ctx: &Context<'_>, free: &[bool]) -> Option<Model> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = free.len();
    let links = ctx.block.observation_links();
    let mut seeded = None;
    for (pa, pb) in seed_pairs(ctx, free, SEED_PAIRS_TRIED) {
        let Some((r2, base)) = relative_pair(ctx, pa, pb) else {
            continue;
        };
        let mut model = Model {
            eo: vec![None; n],
            xyz: vec![None; ctx.block.points().len()],
            datum: (pa, pb, base.iamax()),
        };
        model.eo[pa] = Some(ExteriorOrientation {
            centre_in_object: Vector3::zeros(),
            object_from_photo: RotationMatrix::identity(),
        });
        let Ok(rb) = RotationMatrix::new(r2) else { continue };
        model.eo[pb] = Some(ExteriorOrientation {
            centre_in_object: base,
            object_from_photo: rb,
        });
        if !adjust_model(ctx, &mut model, colinear_lsq::Options::default().max_iterations) {
            continue;
        }
        let fits = [pa, pb].iter().all(|&p| {
            let (pts, xy) = model.known_points(ctx, p, None);
            pts.len() >= RELATIVE_ORIENTATION_POINTS
                && ctx.io[p].is_some_and(|io| model.eo[p].is_some_and(|e| acceptable(&io, &e, &pts, &xy)))
        });
        if fits {
            seeded = Some(model);
            break;
        }
    }
    let mut model = seeded?;
    let mut known = vec![0usize; n];
    let mut queue = BinaryHeap::new();
    let gain = |model: &Model, q: usize, known: &mut Vec<usize>, queue: &mut BinaryHeap<(usize, Reverse<usize>)>| {
        for &oi in &ctx.per_point[q] {
            let pi = links[oi].0;
            if free[pi] && model.eo[pi].is_none() {
                known[pi] += 1;
                queue.push((known[pi], Reverse(pi)));
            }
        }
    };
    for q in 0..model.xyz.len() {
        if model.xyz[q].is_some() {
            gain(&model, q, &mut known, &mut queue);
        }
    }
    // Photos in the model, and how many it had when last adjusted.
    let mut size = 2;
    let mut adjusted_at = 2;
    let mut failed: Vec<usize> = Vec::new();
    loop {
        let Some((k, Reverse(pi))) = queue.pop() else {
            // Photos that failed get one more try in the adjusted model.
            if failed.is_empty() || size == adjusted_at {
                break;
            }
            adjust_model(ctx, &mut model, MODEL_ITERATIONS);
            adjusted_at = size;
            for p in failed.drain(..) {
                queue.push((known[p], Reverse(p)));
            }
            continue;
        };
        if model.eo[pi].is_some() || k != known[pi] {
            continue;
        }
        let oriented = model.orient(ctx, pi);
        let drifted = match (oriented, ctx.io[pi]) {
            (Some(e), Some(io)) => {
                let (pts, xy) = model.known_points(ctx, pi, None);
                reprojection_rms(&io, &e, &pts, &xy) > DRIFT_RMS_OVER_C * io.c
            }
            _ => true,
        };
        if drifted && size >= adjusted_at + (adjusted_at / ADJUST_GROWTH).max(1) {
            // Adjust the model so far, then orient this photo (and those
            // that failed before) in the adjusted model.
            adjust_model(ctx, &mut model, MODEL_ITERATIONS);
            adjusted_at = size;
            for p in failed.drain(..).chain([pi]) {
                queue.push((known[p], Reverse(p)));
            }
            continue;
        }
        let Some(e) = oriented else {
            failed.push(pi);
            continue;
        };
        model.eo[pi] = Some(e);
        size += 1;
        for &oi in &ctx.per_photo[pi] {
            let q = links[oi].1;
            if model.intersect(ctx, q) {
                gain(&model, q, &mut known, &mut queue);
            }
        }
    }
    Some(model)
}

/// Brings a model onto the object frame by the 3D similarity through the
/// points known in both (control anywhere in the model, and points already
/// intersected in the object frame): the photos' orientations and the
/// model's points in object coordinates, or None with fewer than 3 such
/// points (or all on a line).
fn place_model(model: &Model, xyz_object: &[Option<Vector3>]) -> Option<Model> {
    let (mut from, mut to) = (Vec::new(), Vec::new());
    for (m, x) in model.xyz.iter().zip(xyz_object) {
        if let (Some(m), Some(x)) = (m, x) {
            from.push(*m);
            to.push(*x);
        }
    }
    let (s, r, t) = similarity_3d(&from, &to).ok()?;
    let eo = model
        .eo
        .iter()
        .map(|e| {
            let e = e.as_ref()?;
            Some(ExteriorOrientation {
                centre_in_object: r * e.centre_in_object * s + t,
                object_from_photo: RotationMatrix::new(r * e.object_from_photo.as_matrix()).ok()?,
            })
        })
        .collect();
    let xyz = model.xyz.iter().map(|m| m.map(|m| r * m * s + t)).collect();
    Some(Model {
        eo,
        xyz,
        datum: model.datum,
    })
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
    // B: photos left over are oriented through models: relative
    // orientation of the best pair, chained photo by photo in the model
    // frame, brought onto the control (and what is already oriented) by a
    // 3D similarity through every point known in both. A block in several
    // parts takes one model per part; each round orients at least one
    // photo or ends the loop.
    for _ in 0..n_photos {
        let free: Vec<bool> = (0..n_photos)
            .map(|pi| eo[pi].is_none() && !per_photo[pi].is_empty())
            .collect();
        if !free.iter().any(|&f| f) {
            break;
        }
        let Some(placed) = chain_model(&ctx, &free).and_then(|m| place_model(&m, &xyz)) else {
            break;
        };
        let mut progress = false;
        for pi in 0..n_photos {
            if let (true, Some(e)) = (free[pi], placed.eo[pi]) {
                eo[pi] = Some(e);
                method[pi] = Some(ApproximationMethod::RelativeOrientation);
                progress = true;
            }
        }
        for (q, x) in placed.xyz.iter().enumerate() {
            if xyz[q].is_none() && block.points()[q].role != PointRole::Check {
                xyz[q] = *x;
            }
        }
        if !progress {
            break;
        }
        grow(&ctx, &mut eo, &mut method, &mut xyz, 6);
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
