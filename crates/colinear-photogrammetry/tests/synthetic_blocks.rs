//! The realistic aerial-block generator: deterministic, linear in the
//! photos, every point on two photos or more, the layout it promises.
#![allow(clippy::unwrap_used)]

use colinear_photogrammetry::synthetic::{aerial_block, AerialBlockConfig, Approximations};
use colinear_photogrammetry::{OrientationState, PointRole};

fn cfg(strips: usize, photos: usize) -> AerialBlockConfig {
    AerialBlockConfig {
        strips,
        photos_per_strip: photos,
        ..AerialBlockConfig::default()
    }
}

#[test]
fn the_same_seed_gives_the_same_block() {
    let (a, b) = (aerial_block(&cfg(3, 8), 5), aerial_block(&cfg(3, 8), 5));
    assert_eq!(a.block.observations(), b.block.observations());
    assert_eq!(a.block.points(), b.block.points());
    assert_ne!(aerial_block(&cfg(3, 8), 6).block.observations(), a.block.observations());
}

#[test]
fn counts_grow_with_the_photos_and_every_point_has_two_rays() {
    let small = aerial_block(&cfg(4, 10), 1);
    let large = aerial_block(&cfg(8, 20), 1);
    let per_photo = |s: &colinear_photogrammetry::synthetic::Synthetic| {
        s.block.observations().len() as f64 / s.block.photos().len() as f64
    };
    // Four times the photos: about four times the observations (edges aside).
    let ratio = large.block.observations().len() as f64 / small.block.observations().len() as f64;
    assert!((3.5..5.0).contains(&ratio), "ratio {ratio}");
    // The 1000-photo block has ~136 observations per photo.
    assert!((100.0..200.0).contains(&per_photo(&large)), "{}", per_photo(&large));
    let mut rays = vec![0usize; large.block.points().len()];
    for o in large.block.observations() {
        rays[large.block.point_index(&o.point).unwrap()] += 1;
    }
    assert!(rays.iter().all(|&r| r >= 2));
    let count = |role| large.block.points().iter().filter(|p| p.role == role).count();
    assert!(
        count(PointRole::Control) >= 10 && count(PointRole::Check) >= 4,
        "{} {}",
        count(PointRole::Control),
        count(PointRole::Check)
    );
    assert_eq!(large.truth.points.len(), large.block.points().len());
    // Weighted control carries its sigma; check points their true coordinates.
    for (p, t) in large.block.points().iter().zip(&large.truth.points) {
        match p.role {
            PointRole::Control => assert!(p.sigma.is_some() && (p.point_in_object.unwrap() - t).norm() < 0.5),
            PointRole::Check => assert_eq!(p.point_in_object, Some(*t)),
            PointRole::Tie => assert!(p.point_in_object.is_none()),
        }
    }
}

#[test]
fn approximations_are_gnss_grade_or_absent() {
    let s = aerial_block(&cfg(2, 6), 3);
    for (p, t) in s.block.photos().iter().zip(&s.truth.photos) {
        let Some(OrientationState::Approximate(a)) = p.orientation else {
            panic!("photo {} has no approximation", p.id)
        };
        let d = (a.centre_in_object - t.centre_in_object).norm();
        assert!(d < 4.0, "photo {}: {d} m off", p.id);
    }
    let none = aerial_block(
        &AerialBlockConfig {
            approximations: Approximations::None,
            ..cfg(2, 6)
        },
        3,
    );
    assert!(none.block.photos().iter().all(|p| p.orientation.is_none()));
}

/// #14 item 2: approximations from a rough flight plan (150 m, 6° off) or
/// in the wrong angle unit stopped `adjust` ("point T13: cannot be
/// intersected from the approximate orientations"), while the same block
/// without approximations converges. The block is now adjusted from
/// colinear's own approximations, with a finding that says so.
#[test]
fn poor_given_approximations_are_replaced_not_fatal() {
    use colinear_photogrammetry::adjust::{adjust, AdjustmentSettings, Finding};
    let settings = AdjustmentSettings::default();
    for (centre_sigma, angle_sigma) in [(150.0, 6f64.to_radians()), (50.0, 25f64.to_radians())] {
        let mut c = cfg(3, 8);
        c.approximations = Approximations::Gnss {
            centre_sigma,
            angle_sigma,
        };
        let s = aerial_block(&c, 11);
        let a = adjust(&s.block, &settings).unwrap_or_else(|e| panic!("{centre_sigma} m, {angle_sigma} rad: {e}"));
        assert!(a.converged(), "{:?}", a.summary.termination);
        let replaced = a
            .check
            .findings
            .iter()
            .any(|f| matches!(f, Finding::ApproximationsReplaced { photos: 24, .. }));
        let (own, _) = s.block.without_approximations();
        let b = adjust(&own, &settings).unwrap();
        let (sa, sb) = (a.summary.sigma0.unwrap(), b.summary.sigma0.unwrap());
        assert!((sa - sb).abs() < 1e-6 * sb, "the same minimum: {sa} vs {sb}");
        // 150 m / 6° converges as given; 25° cannot intersect the tie points.
        assert_eq!(replaced, angle_sigma > 0.2, "{centre_sigma} m, {angle_sigma} rad");
    }
    // Good approximations are used as given, without a finding.
    let s = aerial_block(&cfg(3, 8), 11);
    let a = adjust(&s.block, &settings).unwrap();
    assert!(!a
        .check
        .findings
        .iter()
        .any(|f| matches!(f, Finding::ApproximationsReplaced { .. })));
}

/// #14 item 1: blocks that are solvable from scarce control need no
/// approximations: a 5-photo strip with 3 control points and a 2 x 4 block
/// with 4, every other point a tie point, no approximate orientation
/// anywhere. Both converge to sigma0 about 1, as from the true ones.
#[test]
fn scarce_control_needs_no_approximations() {
    use colinear_photogrammetry::adjust::{adjust, AdjustmentSettings};
    use colinear_photogrammetry::ImageBlock;
    for (strips, photos, control) in [(1, 5, 3), (2, 4, 4)] {
        let mut c = cfg(strips, photos);
        c.approximations = Approximations::None;
        c.check_every = 0;
        let s = aerial_block(&c, 21);
        let mut b = ImageBlock::new();
        for cam in s.block.cameras() {
            b.add_camera(cam.clone()).unwrap();
        }
        for p in s.block.photos() {
            b.add_photo(p.clone()).unwrap();
        }
        // The first `control` control points stay; the rest become ties.
        let mut kept = 0;
        for p in s.block.points() {
            let mut p = p.clone();
            if p.role == PointRole::Control {
                if kept < control {
                    kept += 1;
                } else {
                    p.role = PointRole::Tie;
                    p.point_in_object = None;
                    p.sigma = None;
                }
            }
            b.add_point(p).unwrap();
        }
        assert_eq!(kept, control);
        for o in s.block.observations() {
            b.add_observation(o.clone()).unwrap();
        }
        assert!(b.photos().iter().all(|p| p.orientation.is_none()));
        let a = adjust(&b, &AdjustmentSettings::default()).unwrap_or_else(|e| panic!("{strips}x{photos}: {e}"));
        assert!(a.converged(), "{strips}x{photos}");
        let s0 = a.summary.sigma0.unwrap();
        assert!((0.8..1.25).contains(&s0), "{strips}x{photos}: sigma0 {s0}");
    }
}

/// #14 item 1 as the issue wrote it: a 5-photo strip with 3 control
/// points, each seen in exactly two photos (in different pairs), every
/// other point a tie point, no approximations.
#[test]
fn a_strip_with_three_control_points_each_in_two_photos_needs_no_approximations() {
    use colinear_photogrammetry::adjust::{adjust, AdjustmentSettings};
    use colinear_photogrammetry::ImageBlock;
    let mut c = cfg(1, 5);
    c.approximations = Approximations::None;
    c.check_every = 0;
    let s = aerial_block(&c, 33);
    let photos_of = |id: &colinear_photogrammetry::PointId| -> Vec<usize> {
        s.block
            .observations()
            .iter()
            .filter(|o| &o.point == id)
            .filter_map(|o| s.block.photo_index(&o.photo))
            .collect()
    };
    // Three points seen in exactly two photos, from pairs spread along the
    // strip: (0, 1), (2, 3) and (3, 4) where the block has them.
    let mut chosen: Vec<usize> = Vec::new();
    for pair in [[0, 1], [2, 3], [3, 4], [1, 2]] {
        if chosen.len() == 3 {
            break;
        }
        if let Some(i) = (0..s.block.points().len()).find(|&i| {
            let mut p = photos_of(&s.block.points()[i].id);
            p.sort();
            p == pair && !chosen.contains(&i)
        }) {
            chosen.push(i);
        }
    }
    assert_eq!(chosen.len(), 3, "the block has points in two photos");
    let mut b = ImageBlock::new();
    for cam in s.block.cameras() {
        b.add_camera(cam.clone()).unwrap();
    }
    for p in s.block.photos() {
        b.add_photo(p.clone()).unwrap();
    }
    for (i, p) in s.block.points().iter().enumerate() {
        let mut p = p.clone();
        if chosen.contains(&i) {
            p.role = PointRole::Control;
            p.point_in_object = Some(s.truth.points[i]);
            p.sigma = None;
        } else {
            p.role = PointRole::Tie;
            p.point_in_object = None;
            p.sigma = None;
        }
        b.add_point(p).unwrap();
    }
    for o in s.block.observations() {
        b.add_observation(o.clone()).unwrap();
    }
    let a = adjust(&b, &AdjustmentSettings::default()).unwrap_or_else(|e| panic!("{e}"));
    assert!(a.converged());
    let s0 = a.summary.sigma0.unwrap();
    assert!((0.8..1.25).contains(&s0), "sigma0 {s0}");
}
