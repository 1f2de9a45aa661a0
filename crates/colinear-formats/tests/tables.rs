//! The project's CSV tables (points, photos, observations): what they
//! hold reaches the image block as the TOML entries would, and every bad
//! row is refused with its file, line and id.
#![allow(clippy::unwrap_used, clippy::result_large_err)]

use colinear_formats::{read_project, FormatError};
use colinear_photogrammetry::{OrientationState, PhotoId, PointId, PointRole};
use std::path::PathBuf;

/// A project directory with `project.toml` and the given CSV files.
struct Dir(PathBuf);

impl Dir {
    fn new(name: &str, files: &[(&str, &str)]) -> Dir {
        let d = std::env::temp_dir().join(format!("colinear-tables-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        for (f, text) in files {
            std::fs::write(d.join(f), text).unwrap();
        }
        Dir(d)
    }
    fn project(&self) -> PathBuf {
        self.0.join("project.toml")
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const HEAD: &str = r#"
[project]
angle_unit = "deg"
photos = "photos.csv"
points = "points.csv"
observations = "obs.csv"
photo_sigma = 0.003

[[camera]]
id = "dmc"
c = 100.0
"#;

const PHOTOS: &str = "\
id,camera,X0,Y0,Z0,omega,phi,kappa,sX0,sY0,sZ0,somega,sphi,skappa,fixed,orientation
1,dmc,0,0,1000,0.1,-0.2,90,0.05,0.05,0.1,0.01,0.01,0.02,,
2,dmc,500,0,1000,0,0,90,,,,,,,Z0,
3,dmc,,,,,,,,,,,,,,
4,dmc,1000,0,1000,0,0,90,,,,,,,,known
";

const POINTS: &str = "\
id,X,Y,Z,role,sX,sY,sZ
C1,10,20,30,,0.02,0.02,0.04
C2,11,21,31,control,,,
K1,12,22,32,check,,,
T1,,,,tie,,,
T2,13,23,33,tie,,,
";

const OBS: &str = "photo,point,x,y\n1,C1,0.5,0.25\n";

fn project(files: &[(&str, &str)]) -> Result<colinear_formats::Project, FormatError> {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = Dir::new(&n.to_string(), files);
    read_project(&d.project())
}

#[test]
fn photo_and_point_tables_reach_the_block() {
    let p = project(&[
        ("project.toml", HEAD),
        ("photos.csv", PHOTOS),
        ("points.csv", POINTS),
        ("obs.csv", OBS),
    ])
    .unwrap();
    let b = &p.block;
    assert_eq!((b.photos().len(), b.points().len(), b.observations().len()), (4, 5, 1));
    let p1 = b.photo(&PhotoId("1".into())).unwrap();
    assert!(matches!(p1.orientation, Some(OrientationState::Approximate(_))));
    let prior = p1.prior.unwrap();
    let (c, s) = prior.centre.unwrap();
    assert_eq!((c.z, s.axis_sigmas().z), (1000.0, 0.1));
    let (a, sa) = prior.angles.unwrap();
    let sa = sa.axis_sigmas();
    assert!((a[2] - 90f64.to_radians()).abs() < 1e-15 && (sa[2] - 0.02f64.to_radians()).abs() < 1e-18);
    let p2 = b.photo(&PhotoId("2".into())).unwrap();
    assert_eq!(p2.fixed, vec!["Z0".to_string()]);
    assert!(p2.prior.is_none());
    assert!(b.photo(&PhotoId("3".into())).unwrap().orientation.is_none());
    assert!(matches!(
        b.photo(&PhotoId("4".into())).unwrap().orientation,
        Some(OrientationState::Known(_))
    ));
    let pt = |id: &str| b.point(&PointId(id.into())).unwrap().clone();
    assert_eq!(pt("C1").sigma.unwrap().axis_sigmas().z, 0.04);
    assert_eq!((pt("C2").role, pt("C2").sigma), (PointRole::Control, None));
    assert_eq!(pt("K1").role, PointRole::Check);
    assert_eq!((pt("T1").role, pt("T1").point_in_object), (PointRole::Tie, None));
    assert_eq!(pt("T2").point_in_object.unwrap().x, 13.0);
}

/// (photos.csv, points.csv, expected file:line, expected words)
const BAD: &[(&str, &str, &str, &str)] = &[
    (
        "id,camera\n1,nope\n",
        "id,X,Y,Z\n",
        "photos.csv:2",
        "photo 1: unknown camera nope",
    ),
    (
        "id,camera,X0\n1,dmc,5\n",
        "id,X,Y,Z\n",
        "photos.csv:2",
        "must be given all or none",
    ),
    (
        "id,camera,orientation\n1,dmc,known\n",
        "id,X,Y,Z\n",
        "photos.csv:2",
        "known needs X0, Y0, Z0",
    ),
    (
        "id,camera,orientation\n1,dmc,guess\n",
        "id,X,Y,Z\n",
        "photos.csv:2",
        "\"guess\" is not approx or known",
    ),
    (
        "id,camera,X0,Y0,Z0,omega,phi,kappa,fixed\n1,dmc,0,0,1,0,0,0,Z9\n",
        "id,X,Y,Z\n",
        "photos.csv:2",
        "names \"Z9\"",
    ),
    (
        "id,camera,X0,Y0,Z0,omega,phi,kappa,sX0,sY0,sZ0,orientation\n1,dmc,0,0,1,0,0,0,1,1,1,known\n",
        "id,X,Y,Z\n",
        "photos.csv:2",
        "known orientations take no sigmas",
    ),
    (
        "id,camera,X0,Y0,Z0,omega,phi,kappa,sX0,sY0,sZ0\n1,dmc,0,0,1,0,0,0,1,-1,1\n",
        "id,X,Y,Z\n",
        "photos.csv:2",
        "photo 1: sY0 -1 must be > 0",
    ),
    (
        "id,camera,sX0,sY0,sZ0\n1,dmc,1,1,1\n",
        "id,X,Y,Z\n",
        "photos.csv:2",
        "needs the row's X0, Y0, Z0",
    ),
    (
        "id,camera,Kappa2\n",
        "id,X,Y,Z\n",
        "photos.csv:1",
        "unknown column \"kappa2\"",
    ),
    (
        "id,camera\n1,dmc\n1,dmc\n",
        "id,X,Y,Z\n",
        "photos.csv:3",
        "duplicate photo id 1",
    ),
    (
        "id,camera\n",
        "id,X,Y,Z,role\nA,1,2,3,ctrl\n",
        "points.csv:2",
        "\"ctrl\" is not control, check or tie",
    ),
    (
        "id,camera\n",
        "id,X,Y,Z,role\nA,,,,check\n",
        "points.csv:2",
        "are required for control and check points",
    ),
    (
        "id,camera\n",
        "id,X,Y,Z,role,sX,sY,sZ\nA,1,2,3,tie,1,1,1\n",
        "points.csv:2",
        "apply to control points only",
    ),
    (
        "id,camera\n",
        "id,X,Y,Z,sX,sY,sZ\nA,1,2,3,1,0,1\n",
        "points.csv:2",
        "point A: sY 0 must be > 0",
    ),
    (
        "id,camera\n",
        "id,X,Y,Z,sX\nA,1,2,3,1\n",
        "points.csv:2",
        "must be given all or none",
    ),
    (
        "id,camera\n",
        "id,X,Y,Z\nA,1,2,3\nA,1,2,3\n",
        "points.csv:3",
        "point A is given twice (first at line 2)",
    ),
    (
        "id,camera\n",
        "id,X,Y,Z\nA,1,2,3,4\n",
        "points.csv:2",
        "line 2 has 5 fields, the header 4 (decimal comma?)",
    ),
];

/// Every bad row is named by its file and line, with Unix line ends and
/// with Windows' (CRLF, as a spreadsheet saves them).
#[test]
fn bad_table_rows_are_named() {
    for crlf in [false, true] {
        let ends = |t: &str| if crlf { t.replace('\n', "\r\n") } else { t.to_string() };
        for (photos, points, at, words) in BAD {
            let e = project(&[
                ("project.toml", HEAD),
                ("photos.csv", &ends(photos)),
                ("points.csv", &ends(points)),
                ("obs.csv", &ends("photo,point,x,y\n")),
            ])
            .unwrap_err()
            .to_string();
            assert!(
                e.contains(at) && e.contains(words),
                "CRLF {crlf}: want {at} … {words}, got: {e}"
            );
        }
    }
}

/// A bad row after blank and comment lines is named by its own line, with
/// either line end (the csv crate places a record where the previous one
/// ended: both were reported lines too low).
#[test]
fn bad_rows_after_gaps_name_their_own_line() {
    let obs = "# measured\n# twice\nphoto,point,x,y\n1,T1,0,0\n2,T1,0,0\n\n# a gap\n\n1,T2,0,0,9\n";
    for ends in ["\n", "\r\n"] {
        let e = project(&[
            ("project.toml", HEAD),
            ("photos.csv", PHOTOS),
            ("points.csv", "id,X,Y,Z,role\nT1,,,,tie\nT2,,,,tie\n"),
            ("obs.csv", &obs.replace('\n', ends)),
        ])
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("obs.csv:9") && e.contains("line 9 has 5 fields"),
            "{ends:?}: got {e}"
        );
    }
}

#[test]
fn quaternion_photo_tables_take_q0_to_q3_and_no_angle_priors() {
    let head = HEAD.replace("angle_unit = \"deg\"", "rotation = \"quaternion\"");
    let p = project(&[
        ("project.toml", &head),
        ("photos.csv", "id,camera,X0,Y0,Z0,q0,q1,q2,q3\n1,dmc,0,0,1000,1,0,0,0\n"),
        ("points.csv", "id,X,Y,Z\n"),
        ("obs.csv", "photo,point,x,y\n"),
    ])
    .unwrap();
    assert_eq!(p.block.photos().len(), 1);
    let e = project(&[
        ("project.toml", &head),
        (
            "photos.csv",
            "id,camera,X0,Y0,Z0,q0,q1,q2,q3,sq0,sq1,sq2,sq3\n1,dmc,0,0,1000,1,0,0,0,1,1,1,1\n",
        ),
        ("points.csv", "id,X,Y,Z\n"),
        ("obs.csv", "photo,point,x,y\n"),
    ])
    .unwrap_err()
    .to_string();
    assert!(e.contains("photos.csv:2") && e.contains("use opk or pok"), "{e}");
}

mod round_trip {
    use colinear_formats::project_tables::write_project_tables;
    use colinear_formats::{read_project, ProjectSettings};
    use colinear_geometry::{AngleUnit, RotationKind, Vector3};
    use colinear_photogrammetry::synthetic::{
        aerial_block, convergent, AerialBlockConfig, Approximations, ConvergentConfig,
    };
    use colinear_photogrammetry::{
        ImageBlock, ObservationPrecision, OrientationPrior, OrientationState, PointRole, Treatment,
    };

    /// Every field of `a` read back in `b`: numbers exact, rotation
    /// matrices to 1e-14 (they pass through the angles), IMU angles to 1e-12.
    fn assert_same(a: &ImageBlock, b: &ImageBlock) {
        assert_eq!(a.cameras(), b.cameras());
        assert_eq!(a.photos().len(), b.photos().len());
        for (p, q) in a.photos().iter().zip(b.photos()) {
            assert_eq!((&p.id, &p.camera, &p.fixed), (&q.id, &q.camera, &q.fixed));
            match (p.orientation, q.orientation) {
                (None, None) => {}
                (Some(x), Some(y)) => {
                    assert_eq!(
                        matches!(x, OrientationState::Known(_)),
                        matches!(y, OrientationState::Known(_)),
                        "{}",
                        p.id
                    );
                    let (x, y) = (x.orientation(), y.orientation());
                    assert_eq!(x.centre_in_object, y.centre_in_object, "{}", p.id);
                    let d = (x.object_from_photo.as_matrix() - y.object_from_photo.as_matrix()).amax();
                    assert!(d < 1e-14, "photo {}: rotation differs by {d}", p.id);
                }
                _ => panic!("photo {}: orientation lost", p.id),
            }
            let (pp, qp) = (
                p.prior.unwrap_or(OrientationPrior {
                    centre: None,
                    angles: None,
                }),
                q.prior.unwrap_or(OrientationPrior {
                    centre: None,
                    angles: None,
                }),
            );
            assert_eq!(pp.centre, qp.centre, "{}", p.id);
            match (pp.angles, qp.angles) {
                (None, None) => {}
                (Some((a, s)), Some((b, t))) => {
                    let (s, t) = (s.matrix(), t.matrix());
                    for k in 0..3 {
                        assert!((a[k] - b[k]).abs() < 1e-12);
                    }
                    assert!((s - t).amax() < 1e-15 * s.amax().max(1.0), "{}", p.id);
                }
                _ => panic!("photo {}: IMU prior lost", p.id),
            }
        }
        assert_eq!(a.points(), b.points());
        assert_eq!(a.observations(), b.observations());
    }

    fn round_trip(block: &ImageBlock, settings: &ProjectSettings, name: &str) {
        let dir = std::env::temp_dir().join(format!("colinear-roundtrip-{name}-{}", std::process::id()));
        let path = write_project_tables(
            &dir,
            "block",
            block,
            settings,
            "a comment\nover two lines",
            &colinear_formats::Outputs::new(Vec::new(), true),
        )
        .unwrap();
        let read = read_project(&path).unwrap();
        assert_eq!(&read.settings, settings);
        assert_same(block, &read.block);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn generated_blocks_read_back_as_written() {
        let units = [AngleUnit::Rad, AngleUnit::Deg, AngleUnit::Gon];
        for (seed, unit) in units.iter().enumerate() {
            let cfg = AerialBlockConfig {
                strips: 3,
                photos_per_strip: 6,
                tie_spacing: 400.0,
                approximations: if seed == 1 {
                    Approximations::None
                } else {
                    Approximations::Gnss {
                        centre_sigma: 0.3,
                        angle_sigma: 0.003,
                    }
                },
                gnss_prior: (seed == 2).then(|| Vector3::new(0.05, 0.05, 0.1)),
                estimate: [
                    seed == 0,
                    seed == 0,
                    seed == 0,
                    false,
                    false,
                    false,
                    false,
                    false,
                    false,
                    false,
                    false,
                ],
                ..AerialBlockConfig::default()
            };
            let s = aerial_block(&cfg, seed as u64);
            assert!(s.block.observations().len() > 100);
            let settings = ProjectSettings {
                angle_unit: *unit,
                rotation: RotationKind::Opk,
                photo_sigma: Some(0.003),
                residual_frame: colinear_photogrammetry::adjust::ResidualFrame::Measured,
                crs: None,
            };
            round_trip(&s.block, &settings, &format!("aerial{seed}"));
        }
    }

    #[test]
    fn every_field_reads_back() {
        let mut s = convergent(
            &ConvergentConfig {
                estimate: [true, true, true, true, true, false, false, false, false, false, false],
                ..ConvergentConfig::default()
            },
            3,
        )
        .block;
        // A camera parameter observed, a photo known, one with fixed
        // components, a photo whose IMU prior differs from its approximation,
        // an id with a comma, observations with a covariance and the default.
        let mut b = ImageBlock::new();
        for c in s.cameras() {
            let mut c = c.clone();
            c.treatment[5] = Treatment::Observed { sigma: 1e-9 };
            b.add_camera(c).unwrap();
        }
        for (i, p) in s.photos().iter().enumerate() {
            let mut p = p.clone();
            match i {
                0 => p.orientation = p.orientation.map(|o| OrientationState::Known(*o.orientation())),
                1 => p.fixed = vec!["X0".into(), "kappa".into()],
                2 => {
                    p.prior = Some(OrientationPrior {
                        // A full covariance of the centre, as an RTK solution gives it.
                        centre: Some((
                            Vector3::new(4.0, 0.5, 2.25),
                            colinear_photogrammetry::Sigma3::covariance(nalgebra::Matrix3::new(
                                1e-4, 2e-5, -1e-5, 2e-5, 1e-4, 3e-5, -1e-5, 3e-5, 4e-4,
                            ))
                            .unwrap(),
                        )),
                        angles: Some((
                            [0.1, -0.2, 0.3],
                            colinear_photogrammetry::Sigma3::axes(Vector3::new(1e-3, 1e-3, 2e-3)),
                        )),
                    })
                }
                3 => p.id = colinear_photogrammetry::PhotoId("a,b \"c\"".into()),
                _ => {}
            }
            b.add_photo(p).unwrap();
        }
        let first_control = s
            .points()
            .iter()
            .find(|p| p.role == PointRole::Control)
            .unwrap()
            .id
            .0
            .clone();
        for p in s.points() {
            let mut p = p.clone();
            if p.role == PointRole::Control {
                p.sigma = Some(colinear_photogrammetry::Sigma3::axes(Vector3::new(1e-4, 2e-4, 3e-4)));
            }
            if p.id.0 == first_control {
                // A full covariance: the table cannot hold it, a [[point]] can.
                p.sigma = colinear_photogrammetry::Sigma3::covariance(nalgebra::Matrix3::new(
                    4e-8, 1e-8, 0.0, 1e-8, 4e-8, -2e-8, 0.0, -2e-8, 9e-8,
                ));
            }
            b.add_point(p).unwrap();
        }
        let renamed = &b.photos()[3].id.clone();
        for (k, o) in s.observations().iter().enumerate() {
            let mut o = o.clone();
            if o.photo.0 == "4" {
                o.photo = renamed.clone();
            }
            o.precision = match k % 3 {
                0 => ObservationPrecision::Default,
                1 => ObservationPrecision::Covariance(nalgebra::Matrix2::new(2.5e-7, 1e-8, 1e-8, 3e-7)),
                _ => o.precision,
            };
            b.add_observation(o).unwrap();
        }
        s = b;
        for rotation in [RotationKind::Opk, RotationKind::Pok, RotationKind::Quaternion] {
            let settings = ProjectSettings {
                angle_unit: AngleUnit::Deg,
                rotation,
                photo_sigma: Some(0.0005),
                residual_frame: colinear_photogrammetry::adjust::ResidualFrame::Measured,
                crs: None,
            };
            if rotation == RotationKind::Quaternion {
                // The table has no IMU prior for quaternions: drop it.
                let mut q = ImageBlock::new();
                s.cameras().iter().for_each(|c| q.add_camera(c.clone()).unwrap());
                for p in s.photos() {
                    let mut p = p.clone();
                    if let Some(pr) = &mut p.prior {
                        pr.angles = None;
                    }
                    p.fixed.retain(|f| f != "kappa");
                    q.add_photo(p).unwrap();
                }
                s.points().iter().for_each(|p| q.add_point(p.clone()).unwrap());
                s.observations()
                    .iter()
                    .for_each(|o| q.add_observation(o.clone()).unwrap());
                round_trip(&q, &settings, "quaternion");
            } else {
                round_trip(&s, &settings, rotation.name());
            }
        }
    }
}

/// A large observation table is parsed in parts on several threads: the
/// rows still reach the block in file order, and a bad row far into the
/// file is named by its own line (comments before the header counted),
/// after every row before it — as a serial reader would. With Unix and
/// with Windows line ends.
#[test]
fn large_observation_tables_keep_order_and_line_numbers() {
    large_table_keeps_order_and_line_numbers("\n");
    large_table_keeps_order_and_line_numbers("\r\n");
}

fn large_table_keeps_order_and_line_numbers(ends: &str) {
    let points: String = std::iter::once("id,X,Y,Z,role\n".to_string())
        .chain((0..60_000).map(|i| format!("T{i},,,,tie\n")))
        .collect();
    let mut obs = String::from("# measured by hand\n# second comment\nphoto,point,x,y,sigma\n");
    for i in 0..60_000 {
        let photo = 1 + i % 3;
        obs.push_str(&format!(
            "{photo},T{i},{}.125000000000,-{}.500000000000,\n",
            i % 97,
            i % 89
        ));
    }
    let obs = obs.replace('\n', ends);
    assert!(obs.len() > 2 << 20, "the table must span several parts");
    let p = project(&[
        ("project.toml", HEAD),
        ("photos.csv", PHOTOS),
        ("points.csv", &points),
        ("obs.csv", &obs),
    ])
    .unwrap();
    let o = p.block.observations();
    assert_eq!(o.len(), 60_000);
    for (i, ob) in o.iter().enumerate() {
        assert_eq!(ob.point, PointId(format!("T{i}")), "row {i} out of order");
        assert_eq!(ob.xy_in_photo.x, (i % 97) as f64 + 0.125);
    }
    // Row 50 000 (line 3 + 50 001) with a fifth field; row 55 000 with an
    // unknown point: the first in file order is the error.
    let lines: Vec<&str> = obs.lines().collect();
    // The error of the table with rows replaced (row index, new text).
    let error_with = |rows: &[(usize, &str)]| {
        let mut bad = lines.clone();
        for &(i, text) in rows {
            bad[3 + i] = text;
        }
        let text = bad.join(ends) + ends;
        project(&[
            ("project.toml", HEAD),
            ("photos.csv", PHOTOS),
            ("points.csv", &points),
            ("obs.csv", &text),
        ])
        .unwrap_err()
        .to_string()
    };
    let five = format!("{}9,9", lines[3 + 50_000]);
    let e = error_with(&[(50_000, &five), (55_000, "1,NOPE,0,0,")]);
    let line = 3 + 50_000 + 1;
    assert!(
        e.contains(&format!("obs.csv:{line}")) && e.contains("has 6 fields"),
        "got: {e}"
    );
    let e = error_with(&[(55_000, "1,NOPE,0,0,")]);
    assert!(
        e.contains(&format!("obs.csv:{}", 3 + 55_000 + 1)) && e.contains("NOPE"),
        "got: {e}"
    );
}

/// Observations beyond the documented range (docs/reliability.md) are
/// refused by file, line and id before the normal equations overflow (a
/// sigma of 1e-300 gave "cost not finite" with no name), as are
/// `photo_sigma` and a covariance whose sigmas are out of range.
#[test]
fn observations_beyond_the_limits_are_named() {
    let points = "id,X,Y,Z,role\nT1,,,,tie\n";
    for (obs, words) in [
        ("photo,point,x,y\n1,T1,0,0\n2,T1,1e300,0\n", "obs.csv:3"),
        ("photo,point,x,y,sigma\n1,T1,0,0,1e-300\n", "outside"),
        ("photo,point,x,y,sigma\n1,T1,0,0,1e9\n", "outside"),
        (
            "photo,point,x,y,sxx,sxy,syy\n1,T1,0,0,1e-30,0,1e-6\n",
            "its sigmas are outside",
        ),
    ] {
        let e = project(&[
            ("project.toml", HEAD),
            ("photos.csv", PHOTOS),
            ("points.csv", points),
            ("obs.csv", obs),
        ])
        .unwrap_err()
        .to_string();
        assert!(
            e.contains(words) && e.contains("obs.csv:") && (e.contains("1/T1") || e.contains("2/T1")),
            "{obs}: {e}"
        );
    }
    let head = HEAD.replace("photo_sigma = 0.003", "photo_sigma = 1e-300");
    let e = project(&[
        ("project.toml", &head),
        ("photos.csv", PHOTOS),
        ("points.csv", points),
        ("obs.csv", "photo,point,x,y\n1,T1,0,0\n"),
    ])
    .unwrap_err()
    .to_string();
    assert!(e.contains("photo_sigma") && e.contains("project.toml"), "{e}");
}
