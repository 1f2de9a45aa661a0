//! A free network (a COLMAP model: arbitrary datum) brought onto ground
//! control (#17 item 2): each control point's place in the network (a
//! point of the network of the same id, or the intersection of its marks),
//! the 7-parameter similarity from the network onto the control by
//! Umeyama's closed form, robust to a gross error (the worst point is left
//! out of it while it lies far off the others, and named), then the
//! network's photos and points carried into the control's frame, the
//! control and check points and their marks added, the datum left to the
//! control.

use crate::tasks::{intersect, IntersectionRay, TaskError};
use crate::{
    ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, OrientationState, Photo, PhotogrammetryError,
    PointId, PointRole, Sigma3,
};
use colinear_geometry::estimate::{similarity_3d, EstimateError};
use colinear_geometry::{GeometryError, Matrix3, RotationMatrix, Vector3};
use std::collections::HashMap;

/// A control or check point in the control's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundPoint {
    /// Its id: a point of the network, or one its marks name.
    pub id: PointId,
    /// Its coordinates.
    pub point_in_object: Vector3,
    /// [`PointRole::Control`] or [`PointRole::Check`].
    pub role: PointRole,
    /// Per-axis sigmas of weighted control (None: fixed).
    pub sigma: Option<Vector3>,
}

/// The network on the control.
#[derive(Debug, Clone)]
pub struct Georeferenced {
    /// The block in the control's frame, its datum the control's.
    pub block: ImageBlock,
    /// The similarity `X_control = scale · rotation · X_network + translation`.
    pub scale: f64,
    /// Its rotation.
    pub rotation: Matrix3,
    /// Its translation.
    pub translation: Vector3,
    /// Each control point the similarity rests on and its distance from it.
    pub fit: Vec<(PointId, f64)>,
    /// Control points left out of the similarity, off it by this much:
    /// check points of the block.
    pub left_out: Vec<(PointId, f64)>,
    /// Ground points neither in the network nor marked in two photos.
    pub unplaced: Vec<PointId>,
}

/// Why a network cannot be brought onto its control.
#[derive(Debug, thiserror::Error)]
pub enum GeoreferenceError {
    /// Fewer than three control points are placed in the network.
    #[error("{got} control point(s) placed in the network: the similarity needs 3 not on a line (marked in 2 photos each, or points of the network)")]
    TooFewControl {
        /// Placed control points.
        got: usize,
    },
    /// The control points do not fix a similarity (on a line).
    #[error("the control points give no similarity: {0}")]
    Similarity(EstimateError),
    /// A control point's marks do not intersect.
    #[error("control point {point}: its marks do not intersect: {source}")]
    Intersection {
        /// The point.
        point: PointId,
        /// Why (boxed: a task error is large).
        source: Box<TaskError>,
    },
    /// A mark or point that does not fit the block (an unknown photo, a
    /// second mark of a point in one photo).
    #[error("{0}")]
    Block(#[from] PhotogrammetryError),
    /// The similarity makes no orientation.
    #[error("{0}")]
    Geometry(#[from] GeometryError),
}

/// Where a ground point is in the network: its point of the same id, or
/// its marks intersected in the network's oriented photos (None: neither).
fn placed(free: &ImageBlock, id: &PointId, marks: &[&ImageObservation]) -> Result<Option<Vector3>, GeoreferenceError> {
    if let Some(x) = free.point(id).and_then(|p| p.point_in_object) {
        return Ok(Some(x));
    }
    let rays: Vec<IntersectionRay> = marks
        .iter()
        .filter_map(|m| {
            let photo = free.photo(&m.photo)?;
            let camera = free.camera(&photo.camera)?;
            Some(IntersectionRay {
                camera: camera.model,
                eo: *photo.orientation.as_ref()?.orientation(),
                xy: m.xy_in_photo,
                sigma: 1.0,
            })
        })
        .collect();
    if rays.len() < 2 {
        return Ok(None);
    }
    intersect(&rays)
        .map(|i| Some(i.point_in_object))
        .map_err(|source| GeoreferenceError::Intersection {
            point: id.clone(),
            source: Box::new(source),
        })
}

/// The most control points the gross-error search takes (it fits the
/// similarity n² times a round); beyond, the similarity of all is taken.
pub const MAX_ROBUST: usize = 300;

/// The median of non-empty values.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Brings the free network `free` onto `ground` (control and check
/// points), with `marks` (observations of ground points not in the
/// network; photo coordinates in each camera's units).
///
/// The similarity rests on the control points (check points are only
/// carried along). With six control points or more, the point farthest
/// from the similarity of the others is left out when that distance is
/// more than five times the median of the others' distances from the
/// similarity of theirs (each predicted, none fitted to itself) plus three
/// times its own sigma (the candidate that exceeds this most); again
/// while six remain, at most half of them and up to [`MAX_ROBUST`] points:
/// one gross error does not spoil the similarity, and it is named
/// ([`Georeferenced::left_out`], its distance from the others'
/// similarity), and it becomes a check point of the block: the adjustment
/// rests on the others, and its check difference shows the error.
pub fn georeference(
    free: &ImageBlock,
    ground: &[GroundPoint],
    marks: &[ImageObservation],
) -> Result<Georeferenced, GeoreferenceError> {
    let mut by_point: HashMap<&PointId, Vec<&ImageObservation>> = HashMap::new();
    for m in marks {
        by_point.entry(&m.point).or_default().push(m);
    }
    let mut control = Vec::new();
    let mut unplaced = Vec::new();
    for g in ground {
        match placed(free, &g.id, by_point.get(&g.id).map_or(&[][..], |v| v.as_slice()))? {
            Some(x) if g.role == PointRole::Control => control.push((g, x)),
            Some(_) => {}
            None => unplaced.push(g.id.clone()),
        }
    }
    if control.len() < 3 {
        return Err(GeoreferenceError::TooFewControl { got: control.len() });
    }
    let fit_of = |points: &[(&GroundPoint, Vector3)]| -> Result<_, GeoreferenceError> {
        let network: Vec<Vector3> = points.iter().map(|(_, x)| *x).collect();
        let world: Vec<Vector3> = points.iter().map(|(g, _)| g.point_in_object).collect();
        similarity_3d(&network, &world).map_err(GeoreferenceError::Similarity)
    };
    let off = |(s, r, t): &(f64, Matrix3, Vector3), (g, x): &(&GroundPoint, Vector3)| {
        (*s * (r * x) + t - g.point_in_object).norm()
    };
    // The distance of point i from the similarity of the others (less
    // `skip`), None where they give none (fewer than three, or on a line):
    // a prediction, which a gross error at i does not pull towards itself.
    let predicted = |points: &[(&GroundPoint, Vector3)], skip: Option<usize>, i: usize| -> Option<f64> {
        let rest: Vec<(&GroundPoint, Vector3)> = points
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i && Some(*j) != skip)
            .map(|(_, c)| *c)
            .collect();
        (rest.len() >= 3).then_some(())?;
        fit_of(&rest).ok().map(|f| off(&f, &points[i]))
    };
    let centre = control.iter().map(|(g, _)| g.point_in_object).sum::<Vector3>() / control.len() as f64;
    let extent = control
        .iter()
        .map(|(g, _)| (g.point_in_object - centre).norm())
        .fold(0.0, f64::max);
    let mut left_out = Vec::new();
    // With six points or more (the others' similarities without one more
    // keep a redundancy), at most half of them: the point farthest from
    // the others' similarity, against how far the others lie from each
    // other's.
    let limit = control.len() / 2;
    while (6..=MAX_ROBUST).contains(&control.len()) && left_out.len() < limit {
        // Each candidate k: its distance from the others' similarity, and
        // the median distance of each other point from the similarity of
        // the rest without k (a gross error elsewhere spoils those).
        let mut worst: Option<(usize, f64, f64)> = None;
        for k in 0..control.len() {
            let Some(e) = predicted(&control, None, k) else {
                continue;
            };
            let spreads: Vec<f64> = (0..control.len())
                .filter(|&j| j != k)
                .filter_map(|j| predicted(&control, Some(k), j))
                .collect();
            if spreads.is_empty() {
                continue;
            }
            let own = control[k].0.sigma.map_or(0.0, |s| s.norm());
            let excess = e - (5.0 * median(spreads) + 3.0 * own + 1e-9 * extent);
            if worst.is_none_or(|w| excess > w.2) {
                worst = Some((k, e, excess));
            }
        }
        match worst {
            Some((k, e, excess)) if excess > 0.0 => {
                left_out.push((control[k].0.id.clone(), e));
                control.remove(k);
            }
            _ => break,
        }
    }
    let (s, r, t) = fit_of(&control)?;
    let distances: Vec<f64> = control.iter().map(|c| off(&(s, r, t), c)).collect();
    let fit = control
        .iter()
        .zip(&distances)
        .map(|(c, d)| (c.0.id.clone(), *d))
        .collect();
    let carry = |x: &Vector3| s * (r * x) + t;
    let mut block = ImageBlock::new();
    for c in free.cameras() {
        block.add_camera(c.clone())?;
    }
    for p in free.photos() {
        let orientation = match &p.orientation {
            Some(o) => {
                let e = o.orientation();
                Some(OrientationState::Approximate(ExteriorOrientation {
                    centre_in_object: carry(&e.centre_in_object),
                    object_from_photo: RotationMatrix::new(r * e.object_from_photo.as_matrix())?,
                }))
            }
            None => None,
        };
        // The network's own datum goes: the control holds it now.
        block.add_photo(Photo {
            orientation,
            fixed: Vec::new(),
            ..p.clone()
        })?;
    }
    // The points left out are check points: their error shows, it does
    // not spoil the adjustment.
    let ground: Vec<GroundPoint> = ground
        .iter()
        .map(|g| {
            if left_out.iter().any(|(id, _)| *id == g.id) {
                GroundPoint {
                    role: PointRole::Check,
                    sigma: None,
                    ..g.clone()
                }
            } else {
                g.clone()
            }
        })
        .collect();
    let ground_of: HashMap<&PointId, &GroundPoint> = ground.iter().map(|g| (&g.id, g)).collect();
    for p in free.points() {
        let point = match ground_of.get(&p.id) {
            Some(g) => ObjectPoint {
                id: p.id.clone(),
                point_in_object: Some(g.point_in_object),
                role: g.role,
                sigma: g.sigma.map(Sigma3::axes),
            },
            None => ObjectPoint {
                point_in_object: p.point_in_object.as_ref().map(carry),
                ..p.clone()
            },
        };
        block.add_point(point)?;
    }
    for g in &ground {
        if free.point(&g.id).is_none() && !unplaced.contains(&g.id) {
            block.add_point(ObjectPoint {
                id: g.id.clone(),
                point_in_object: Some(g.point_in_object),
                role: g.role,
                sigma: g.sigma.map(Sigma3::axes),
            })?;
        }
    }
    for o in free.observations() {
        block.add_observation(o.clone())?;
    }
    for m in marks {
        if !unplaced.contains(&m.point) {
            block.add_observation(m.clone())?;
        }
    }
    Ok(Georeferenced {
        block,
        scale: s,
        rotation: r,
        translation: t,
        fit,
        left_out,
        unplaced,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::Rng;
    use colinear_geometry::{Opk, Rotation};

    /// A network of tie points only, and the same points in a world frame
    /// 40 × larger, turned and shifted, with `noise` on the world side.
    fn network(n: usize, noise: f64, seed: u64) -> (ImageBlock, Vec<GroundPoint>) {
        let mut rng = Rng::new(seed);
        let (s, r, t) = (40.0, Opk::new(0.2, -0.1, 0.9).matrix(), Vector3::new(5e5, 4e6, 100.0));
        let mut b = ImageBlock::new();
        let mut ground = Vec::new();
        for i in 0..n {
            let x = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-0.2, 0.2));
            let id = PointId(format!("p{i}"));
            b.add_point(ObjectPoint {
                id: id.clone(),
                point_in_object: Some(x),
                role: PointRole::Tie,
                sigma: None,
            })
            .unwrap();
            let w = s * (r * x) + t + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * noise;
            ground.push(GroundPoint {
                id,
                point_in_object: w,
                role: PointRole::Control,
                sigma: Some(Vector3::repeat(noise.max(1e-3))),
            });
        }
        (b, ground)
    }

    #[test]
    fn good_control_is_never_left_out() {
        for n in [4, 5, 6, 8, 12, 30] {
            for seed in 0..200 {
                for noise in [0.0, 1e-3] {
                    let (b, ground) = network(n, noise, seed);
                    let g = georeference(&b, &ground, &[]).unwrap();
                    assert!(
                        g.left_out.is_empty(),
                        "n {n} seed {seed} noise {noise}: {:?}",
                        g.left_out
                    );
                    assert!((g.scale - 40.0).abs() < 1e-2, "{}", g.scale);
                }
            }
        }
    }

    #[test]
    fn a_gross_error_is_left_out_and_becomes_a_check_point() {
        for n in [6, 9, 20] {
            let (b, mut ground) = network(n, 1e-3, 7);
            ground[2].point_in_object.z += 0.5;
            let g = georeference(&b, &ground, &[]).unwrap();
            assert_eq!(g.left_out.len(), 1, "n {n}: {:?}", g.left_out);
            assert_eq!(g.left_out[0].0, PointId("p2".into()));
            assert!((g.left_out[0].1 - 0.5).abs() < 0.02);
            assert_eq!(g.block.point(&PointId("p2".into())).unwrap().role, PointRole::Check);
            assert!((g.scale - 40.0).abs() < 1e-3);
        }
    }

    /// Three of the four on a line: the others' similarity of the fourth
    /// does not exist, and the import does not fail on it.
    #[test]
    fn a_collinear_subset_does_not_fail_the_similarity() {
        let (b, mut ground) = network(4, 0.0, 3);
        let mut b2 = ImageBlock::new();
        let line = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(2.0, 0.0, 0.0),
        ];
        for (k, p) in b.points().iter().enumerate() {
            let x = if k < 3 { line[k] } else { p.point_in_object.unwrap() };
            b2.add_point(ObjectPoint {
                point_in_object: Some(x),
                ..p.clone()
            })
            .unwrap();
            ground[k].point_in_object = 3.0 * x + Vector3::new(10.0, 20.0, 30.0);
        }
        let (b5, g5) = (b2, ground);
        let g = georeference(&b5, &g5, &[]).unwrap();
        assert!(g.left_out.is_empty() && (g.scale - 3.0).abs() < 1e-9);
        assert!(matches!(
            georeference(&b5, &g5[..2], &[]),
            Err(GeoreferenceError::TooFewControl { got: 2 })
        ));
    }
}
