//! #15 item 4: the project writer is the inverse of the reader. Over
//! generated projects (every rotation kind and angle unit; cameras with
//! fixed, free and observed parameters; photos known, approximate or
//! without orientation, with `fixed` components and GNSS/IMU priors; control,
//! check and tie points; observations with a sigma, a covariance or neither;
//! ids with commas, quotes and non-ASCII letters), what is read back equals
//! what was written: exactly, but for rotations, which pass through the
//! project's parameters and unit (1e-13).
#![allow(clippy::unwrap_used)]

use colinear_formats::project_writer::project_texts;
use colinear_formats::{read_project, ProjectSettings};
use colinear_geometry::{
    AngleUnit, BrownDistortion, CameraModel, InteriorOrientation, OpenCvCamera, Rotation, RotationKind, RotationMatrix,
    Vector2, Vector3,
};
use colinear_photogrammetry::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision,
    OrientationPrior, OrientationState, Photo, PhotoId, PointId, PointRole, Sigma3, Treatment,
};
use proptest::prelude::*;

/// A small deterministic generator driven by proptest's seed.
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn real(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn chance(&mut self, p: f64) -> bool {
        self.real(0.0, 1.0) < p
    }
    /// An id with the characters files make hard: comma, quote, hash,
    /// space inside, non-ASCII.
    fn id(&mut self, prefix: &str, i: usize) -> String {
        const ODD: [&str; 8] = ["", ",", "\"", " x", "#", "é", "'", "-1"];
        format!("{prefix}{i}{}", ODD[self.below(ODD.len() as u64) as usize])
    }
}

fn project(seed: u64) -> (ImageBlock, ProjectSettings) {
    let mut g = Gen(seed | 1);
    let rotation = [RotationKind::Opk, RotationKind::Pok, RotationKind::Quaternion][g.below(3) as usize];
    let angle_unit = [AngleUnit::Rad, AngleUnit::Deg, AngleUnit::Gon][g.below(3) as usize];
    let settings = ProjectSettings {
        angle_unit,
        rotation,
        photo_sigma: g.chance(0.5).then(|| g.real(0.001, 0.01)),
        residual_frame: if g.chance(0.5) {
            colinear_photogrammetry::adjust::ResidualFrame::Corrected
        } else {
            colinear_photogrammetry::adjust::ResidualFrame::Measured
        },
        crs: g.chance(0.3).then(|| "EPSG:32632".to_string()),
    };
    let mut b = ImageBlock::new();
    let cameras: Vec<CameraId> = (0..1 + g.below(3) as usize).map(|i| CameraId(g.id("cam", i))).collect();
    for id in &cameras {
        let model: CameraModel = if g.chance(0.3) {
            let mut v = [0.0; 17];
            v[0] = g.real(500.0, 5000.0);
            v[1] = v[0] * g.real(0.99, 1.01);
            v[2] = g.real(300.0, 2000.0);
            v[3] = g.real(300.0, 2000.0);
            if g.chance(0.5) {
                v[5] = g.real(-0.3, 0.3);
                v[11] = g.real(-1e-3, 1e-3);
                v[15] = g.real(-1e-3, 1e-3);
            }
            OpenCvCamera::from_values(&v).unwrap().into()
        } else {
            let mut io = InteriorOrientation::new(g.real(20.0, 200.0), g.real(-0.1, 0.1), g.real(-0.1, 0.1)).unwrap();
            if g.chance(0.5) {
                io.distortion = BrownDistortion {
                    k1: g.real(-1e-5, 1e-5),
                    k2: 0.0,
                    k3: 0.0,
                    p1: g.real(-1e-6, 1e-6),
                    p2: 0.0,
                    b1: g.real(-1e-3, 1e-3),
                    b2: 0.0,
                    aspect: if g.chance(0.5) { g.real(-1e-3, 1e-3) } else { 0.0 },
                };
            }
            io.into()
        };
        let mut treatment = vec![Treatment::Fixed; model.parameter_names().len()];
        for t in &mut treatment {
            *t = match g.below(4) {
                0 => Treatment::Free,
                1 => Treatment::Observed {
                    sigma: g.real(1e-4, 1e-2),
                },
                _ => Treatment::Fixed,
            };
        }
        if model.kind() == colinear_geometry::CameraModelKind::OpenCv && treatment[0].is_unknown() && g.chance(0.5) {
            treatment[1] = Treatment::Tied { leader: 0 };
        }
        b.add_camera(Camera {
            id: id.clone(),
            model,
            treatment,
        })
        .unwrap();
    }
    let names: Vec<&str> = ["X0", "Y0", "Z0"]
        .into_iter()
        .chain(rotation.param_names().iter().copied())
        .collect();
    let photos: Vec<PhotoId> = (0..1 + g.below(4) as usize).map(|i| PhotoId(g.id("ph", i))).collect();
    for id in &photos {
        let eo = ExteriorOrientation {
            centre_in_object: Vector3::new(g.real(-1e5, 1e5), g.real(-1e5, 1e5), g.real(100.0, 3000.0)),
            object_from_photo: RotationMatrix::new(
                colinear_geometry::Opk::new(g.real(-0.3, 0.3), g.real(-1.2, 1.2), g.real(-3.1, 3.1)).matrix(),
            )
            .unwrap(),
        };
        let orientation = match g.below(3) {
            0 => Some(OrientationState::Known(eo)),
            1 => Some(OrientationState::Approximate(eo)),
            _ => None,
        };
        let fixed: Vec<String> = if matches!(orientation, Some(OrientationState::Approximate(_))) {
            names.iter().filter(|_| g.chance(0.25)).map(|n| n.to_string()).collect()
        } else {
            Vec::new()
        };
        let centre = g.chance(0.5).then(|| {
            (
                Vector3::new(g.real(-1e5, 1e5), g.real(-1e5, 1e5), g.real(100.0, 3000.0)),
                precision(&mut g, 0.01, 1.0),
            )
        });
        let angles = (rotation != RotationKind::Quaternion && g.chance(0.5)).then(|| {
            (
                [g.real(-0.3, 0.3), g.real(-1.2, 1.2), g.real(-3.1, 3.1)],
                precision(&mut g, 1e-4, 1e-2),
            )
        });
        b.add_photo(Photo {
            id: id.clone(),
            camera: cameras[g.below(cameras.len() as u64) as usize].clone(),
            orientation,
            fixed,
            prior: (centre.is_some() || angles.is_some()).then_some(OrientationPrior { centre, angles }),
        })
        .unwrap();
    }
    let points: Vec<PointId> = (0..1 + g.below(6) as usize).map(|i| PointId(g.id("pt", i))).collect();
    for id in &points {
        let role = [PointRole::Control, PointRole::Check, PointRole::Tie][g.below(3) as usize];
        let xyz = Vector3::new(g.real(-1e5, 1e5), g.real(-1e5, 1e5), g.real(-100.0, 500.0));
        b.add_point(ObjectPoint {
            id: id.clone(),
            point_in_object: (role != PointRole::Tie || g.chance(0.5)).then_some(xyz),
            role,
            sigma: (role == PointRole::Control && g.chance(0.5)).then(|| precision(&mut g, 0.01, 0.1)),
        })
        .unwrap();
    }
    for ph in &photos {
        for pt in &points {
            if !g.chance(0.6) {
                continue;
            }
            let precision = match g.below(3) {
                0 => ObservationPrecision::Sigma(g.real(0.001, 0.01)),
                1 => {
                    let (a, c) = (g.real(1e-6, 1e-5), g.real(1e-6, 1e-5));
                    let bxy = g.real(-0.5, 0.5) * (a * c).sqrt();
                    ObservationPrecision::Covariance(nalgebra::Matrix2::new(a, bxy, bxy, c))
                }
                _ => ObservationPrecision::Default,
            };
            b.add_observation(ImageObservation {
                photo: ph.clone(),
                point: pt.clone(),
                xy_in_photo: Vector2::new(g.real(-100.0, 100.0), g.real(-100.0, 100.0)),
                precision,
            })
            .unwrap();
        }
    }
    (b, settings)
}

fn same_orientation(a: &Option<OrientationState>, b: &Option<OrientationState>) -> bool {
    let close = |x: &ExteriorOrientation, y: &ExteriorOrientation| {
        x.centre_in_object == y.centre_in_object
            && (x.object_from_photo.as_matrix() - y.object_from_photo.as_matrix())
                .abs()
                .max()
                < 1e-13
    };
    match (a, b) {
        (None, None) => true,
        (Some(OrientationState::Known(x)), Some(OrientationState::Known(y)))
        | (Some(OrientationState::Approximate(x)), Some(OrientationState::Approximate(y))) => close(x, y),
        _ => false,
    }
}

fn round_trip(seed: u64) {
    let (block, settings) = project(seed);
    let (toml, csv) = project_texts(&block, &settings, "observations.csv", "generated").unwrap();
    let dir = std::env::temp_dir().join(format!("colinear-round-trip-{}-{seed}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("project.toml"), &toml).unwrap();
    std::fs::write(dir.join("observations.csv"), &csv).unwrap();
    let back = read_project(&dir.join("project.toml")).unwrap_or_else(|e| panic!("{e}\n{toml}\n{csv}"));
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(back.settings, settings, "{toml}");
    assert_eq!(back.block.cameras(), block.cameras(), "{toml}");
    assert_eq!(back.block.points(), block.points(), "{toml}");
    assert_eq!(back.block.observations(), block.observations(), "{csv}");
    assert_eq!(back.block.photos().len(), block.photos().len());
    for (p, q) in block.photos().iter().zip(back.block.photos()) {
        assert_eq!((&p.id, &p.camera, &p.fixed), (&q.id, &q.camera, &q.fixed), "{toml}");
        assert!(
            same_orientation(&p.orientation, &q.orientation),
            "photo {}: {toml}",
            p.id
        );
        let parts = |o: &Option<OrientationPrior>| o.map_or((None, None), |o| (o.centre, o.angles));
        let ((pc, pa), (qc, qa)) = (parts(&p.prior), parts(&q.prior));
        assert_eq!(pc, qc, "{toml}");
        match (pa, qa) {
            (None, None) => {}
            (Some((a, s)), Some((b, t))) => {
                for k in 0..3 {
                    assert!((a[k] - b[k]).abs() <= 1e-15 * a[k].abs().max(1.0), "{toml}");
                }
                let (s, t) = (s.matrix(), t.matrix());
                assert!((s - t).amax() <= 1e-15 * s.amax(), "{toml}");
            }
            other => panic!("photo {}: IMU prior {other:?}\n{toml}", p.id),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]
    #[test]
    fn the_writer_is_the_inverse_of_the_reader(seed in any::<u64>()) {
        round_trip(seed);
    }
}

/// Per-axis sigmas in [lo, hi], or (half the time) a full covariance of
/// such sigmas with correlations up to 0.5.
fn precision(g: &mut Gen, lo: f64, hi: f64) -> Sigma3 {
    let s = Vector3::new(g.real(lo, hi), g.real(lo, hi), g.real(lo, hi));
    if g.chance(0.5) {
        return Sigma3::axes(s);
    }
    let r = [g.real(-0.5, 0.5), g.real(-0.5, 0.5), g.real(-0.5, 0.5)];
    let rho = nalgebra::Matrix3::new(1.0, r[0], r[1], r[0], 1.0, r[2], r[1], r[2], 1.0);
    let d = nalgebra::Matrix3::from_diagonal(&s);
    Sigma3::covariance(d * rho * d).unwrap_or(Sigma3::axes(s))
}
