//! Issue #29 item 5: aerial image blocks of any size adjust without a single
//! approximate orientation. The approximations come from relative
//! orientation of pairs, chained photo by photo along and across the
//! strips, and a 3D similarity onto whatever control the chained model
//! intersects; the adjustment from them must reach the truth.
#![allow(clippy::unwrap_used)]

use colinear_photogrammetry::adjust::approximate::{complete_approximations, ApproximationMethod};
use colinear_photogrammetry::adjust::{adjust, Adjustment, AdjustmentSettings};
use colinear_photogrammetry::synthetic::{aerial_block, AerialBlockConfig, Approximations, Synthetic};
use colinear_photogrammetry::{ImageBlock, OrientationState, PointRole};

fn no_approximations(strips: usize, photos: usize) -> AerialBlockConfig {
    AerialBlockConfig {
        strips,
        photos_per_strip: photos,
        approximations: Approximations::None,
        ..AerialBlockConfig::default()
    }
}

/// Adjusts the block (which carries no approximation) and checks the
/// outcome against the truth: converged, sigma0 about 1 (the noise is the
/// weights' sigma: within 0.15, or within 4 of sigma0's standard deviation
/// 1/√(2r) where the redundancy r is small), every projection centre within a few of its standard
/// deviations (floored at 5 cm: the control's own sigma), every check point
/// within a few decimetres.
fn adjusts_to_truth(s: &Synthetic, what: &str) -> Adjustment {
    assert!(s.block.photos().iter().all(|p| p.orientation.is_none()), "{what}");
    let a = adjust(&s.block, &AdjustmentSettings::default()).unwrap_or_else(|e| panic!("{what}: {e}"));
    assert!(a.converged(), "{what}: {:?}", a.summary.termination);
    let s0 = a.summary.sigma0.unwrap();
    let allowed = (4.0 / (2.0 * a.summary.redundancy as f64).sqrt()).max(0.15);
    assert!((s0 - 1.0).abs() < allowed, "{what}: sigma0 {s0}, allowed 1 ± {allowed}");
    for (p, t) in a.photos.iter().zip(&s.truth.photos) {
        let std = p.std();
        let err = p.centre_in_object - t.centre_in_object;
        for axis in 0..3 {
            let allowed = 5.0 * std[axis].max(0.05);
            assert!(
                err[axis].abs() < allowed,
                "{what}: photo {} axis {axis}: {} m off, allowed {allowed}",
                p.id,
                err[axis]
            );
        }
    }
    for (p, t) in a.points.iter().zip(&s.truth.points) {
        if p.role == PointRole::Check {
            assert!((p.point_in_object - t).norm() < 0.5, "{what}: check point {}", p.id);
        }
    }
    a
}

#[test]
fn an_8_by_20_block_adjusts_from_nothing_for_several_seeds() {
    for seed in 1..=4 {
        let s = aerial_block(&no_approximations(8, 20), seed);
        adjusts_to_truth(&s, &format!("8x20 seed {seed}"));
    }
}

#[test]
fn a_20_by_50_block_adjusts_from_nothing() {
    let s = aerial_block(&no_approximations(20, 50), 1);
    adjusts_to_truth(&s, "20x50 seed 1");
}

/// Other layouts: more and less overlap, sparse control (edges only, every
/// 8th base), a longer lens, fewer tie points.
#[test]
fn other_layouts_adjust_from_nothing() {
    let layouts = [
        ("65/20 overlap", {
            let mut c = no_approximations(6, 15);
            c.forward_overlap = 0.65;
            c.side_overlap = 0.2;
            c
        }),
        ("60/40 overlap, sparse control", {
            let mut c = no_approximations(5, 18);
            c.side_overlap = 0.4;
            c.edge_control_every = 8;
            c.interior_control_every = 0;
            c
        }),
        ("c 153 mm, sparse ties, fixed control", {
            let mut c = no_approximations(4, 12);
            c.c = 153.0;
            c.tie_spacing = 300.0;
            c.control_sigma = None;
            c
        }),
        ("one long strip", no_approximations(1, 30)),
    ];
    for (what, cfg) in layouts {
        for seed in [7, 8] {
            let s = aerial_block(&cfg, seed);
            adjusts_to_truth(&s, &format!("{what} seed {seed}"));
        }
    }
}

/// The largest block; slow in a debug build (measure it in release:
/// the issue wants the approximations in under 2 s).
#[test]
#[ignore = "slow in debug (run it with --release); passes, but its approximations take about 17 s, not the 2 s of issue #29 item 5"]
fn a_40_by_100_block_adjusts_from_nothing() {
    let s = aerial_block(&no_approximations(40, 100), 1);
    let started = std::time::Instant::now();
    complete_approximations(&s.block).unwrap();
    eprintln!("40x100 approximations: {:.2} s", started.elapsed().as_secs_f64());
    adjusts_to_truth(&s, "40x100 seed 1");
}

/// How many points each pair of consecutive photos and each triple of
/// consecutive photos of a strip share.
fn shared_counts(b: &ImageBlock) -> (Vec<usize>, Vec<usize>) {
    let n = b.photos().len();
    let mut seen = vec![vec![false; n]; b.points().len()];
    for &(p, q) in b.observation_links() {
        seen[q][p] = true;
    }
    let pairs = (0..n - 1)
        .map(|i| seen.iter().filter(|s| s[i] && s[i + 1]).count())
        .collect();
    let triples = (0..n - 2)
        .map(|i| seen.iter().filter(|s| s[i] && s[i + 1] && s[i + 2]).count())
        .collect();
    (pairs, triples)
}

/// The shared repro's layout, built here: a 5-photo strip at 60 % overlap,
/// c = 153 mm at about 1:10 000, few tie points (fewer than six in any
/// three consecutive photos), and 3 control points each seen by exactly two
/// photos, spread along the strip, so that no photo sees three of them.
/// The chained model intersects all three and the similarity takes them.
#[test]
fn a_strip_with_three_control_points_each_in_two_photos_adjusts_from_nothing() {
    // The seeds whose layout is the one wanted (some three consecutive
    // photos share fewer than six points), at least four of them.
    let mut tested = 0;
    for seed in 3..=20 {
        let cfg = AerialBlockConfig {
            strips: 1,
            photos_per_strip: 5,
            c: 153.0,
            tie_spacing: 420.0,
            check_every: 0,
            edge_control_every: 0,
            interior_control_every: 0,
            approximations: Approximations::None,
            ..AerialBlockConfig::default()
        };
        let s = aerial_block(&cfg, seed);
        let (pairs, triples) = shared_counts(&s.block);
        assert!(pairs.iter().all(|&k| k >= 8), "seed {seed}: pairs {pairs:?}");
        if triples.iter().all(|&k| k >= 6) {
            continue;
        }
        tested += 1;
        // Control: one point of each of the pairs (0, 1), (2, 3), (3, 4) seen
        // by exactly those two photos.
        let photos_of = |q: usize| -> Vec<usize> {
            let mut v: Vec<usize> = s
                .block
                .observation_links()
                .iter()
                .filter(|l| l.1 == q)
                .map(|l| l.0)
                .collect();
            v.sort();
            v
        };
        let mut chosen: Vec<usize> = Vec::new();
        for pair in [[0, 1], [2, 3], [3, 4]] {
            if let Some(q) = (0..s.block.points().len()).find(|&q| photos_of(q) == pair) {
                chosen.push(q);
            }
        }
        assert_eq!(chosen.len(), 3, "seed {seed}");
        let mut b = ImageBlock::new();
        s.block.cameras().iter().for_each(|c| b.add_camera(c.clone()).unwrap());
        s.block.photos().iter().for_each(|p| b.add_photo(p.clone()).unwrap());
        for (q, p) in s.block.points().iter().enumerate() {
            let mut p = p.clone();
            let control = chosen.contains(&q);
            p.role = if control { PointRole::Control } else { PointRole::Tie };
            p.point_in_object = control.then_some(s.truth.points[q]);
            p.sigma = None;
            b.add_point(p).unwrap();
        }
        s.block
            .observations()
            .iter()
            .for_each(|o| b.add_observation(o.clone()).unwrap());
        let per_photo_control = (0..5)
            .map(|i| chosen.iter().filter(|&&q| photos_of(q).contains(&i)).count())
            .max();
        assert_eq!(
            per_photo_control,
            Some(2),
            "seed {seed}: no photo sees three control points"
        );
        let (_, methods) = complete_approximations(&b).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert!(methods
            .iter()
            .all(|m| *m == Some(ApproximationMethod::RelativeOrientation)));
        // The same minimum as the adjustment started at the true orientations.
        let mut from_truth = ImageBlock::new();
        b.cameras()
            .iter()
            .for_each(|c| from_truth.add_camera(c.clone()).unwrap());
        for (p, e) in b.photos().iter().zip(&s.truth.photos) {
            let mut p = p.clone();
            p.orientation = Some(OrientationState::Approximate(*e));
            from_truth.add_photo(p).unwrap();
        }
        b.points().iter().for_each(|p| from_truth.add_point(p.clone()).unwrap());
        b.observations()
            .iter()
            .for_each(|o| from_truth.add_observation(o.clone()).unwrap());
        let reference = adjust(&from_truth, &AdjustmentSettings::default()).unwrap();
        let strip = Synthetic {
            block: b,
            truth: s.truth,
        };
        let a = adjusts_to_truth(&strip, &format!("strip seed {seed}"));
        assert_eq!(a.photos.len(), 5);
        let (vtpv, reference_vtpv) = (a.summary.vtpv, reference.summary.vtpv);
        assert!(
            (vtpv - reference_vtpv).abs() < 1e-6 * reference_vtpv,
            "strip seed {seed}: vTPv {vtpv}, from the truth {reference_vtpv}"
        );
    }
    assert!(tested >= 4, "{tested} seeds with the layout");
}
