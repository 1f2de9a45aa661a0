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
