//! The project reader: a good file, and bad ones whose errors must name the
//! file, the line and the id.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use colinear_formats::project::parse_project;
use colinear_formats::{read_project, FormatError, Outputs};
use colinear_geometry::{AngleUnit, GeometryError, RotationKind};
use colinear_photogrammetry::{PhotoId, PhotogrammetryError, Treatment};
use std::path::{Path, PathBuf};

const GOOD: &str = r#"
[project]
angle_unit = "gon"
rotation = "opk"

[[camera]]
id = "rmk"
c = 152.916

[[photo]]
id = 101
camera = "rmk"
known = { X0 = 1.0, Y0 = 2.0, Z0 = 1500.0, omega = 0.0, phi = 0.0, kappa = 100.0 }

[[point]]
id = "A"
X = 1.0
Y = 2.0
Z = 3.0
"#;

fn toml_path() -> &'static Path {
    Path::new("test.toml")
}

fn err(text: &str) -> FormatError {
    parse_project(text, toml_path()).unwrap_err()
}

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/projection/project.toml")
}

#[test]
fn reads_a_good_project() {
    let p = parse_project(GOOD, toml_path()).unwrap();
    assert_eq!(p.settings.angle_unit, AngleUnit::Gon);
    assert_eq!(p.settings.rotation, RotationKind::Opk);
    let photo = p.block.photo(&PhotoId("101".into())).unwrap();
    let r = photo.orientation.unwrap().orientation().object_from_photo;
    // kappa = 100 gon: photo x along object Y.
    assert!((r.as_matrix()[(1, 0)] - 1.0).abs() < 1e-15);
}

#[test]
fn reads_the_bundled_example_with_its_csv() {
    let p = read_project(&example()).unwrap();
    assert_eq!(p.block.photos().len(), 2);
    assert_eq!(p.block.points().len(), 5);
}

#[test]
fn json_of_the_same_structure_is_accepted() {
    let json = r#"{"project": {"angle_unit": "deg"}, "camera": [{"id": "k", "c": 35.0}],
        "photo": [{"id": "1", "camera": "k", "known": {"X0": 0, "Y0": 0, "Z0": 10, "omega": 0, "phi": 0, "kappa": 90}}]}"#;
    let p = parse_project(json, Path::new("p.json")).unwrap();
    assert_eq!(p.block.cameras().len(), 1);
}

#[test]
fn syntax_error_names_file_and_line() {
    let e = err("[project]\nangle_unit = \"deg\"\n[[camera]]\nid = \"k\"\nc = 15x\n");
    match e {
        FormatError::Syntax { at, .. } => {
            assert_eq!(at.path, toml_path());
            assert_eq!(at.line, Some(5));
        }
        other => panic!("{other:?}"),
    }
    let msg = err("[[camera]]\nid = \"k\"\nc = 15x\n").to_string();
    assert!(msg.starts_with("test.toml:3:"), "{msg}");
}

#[test]
fn unknown_field_is_a_syntax_error_with_line() {
    let e = err("[[camera]]\nid = \"k\"\nc = 15.0\nfocal = 3\n");
    assert!(
        matches!(e, FormatError::Syntax { ref at, ref message } if at.line == Some(4) && message.contains("focal")),
        "{e:?}"
    );
}

#[test]
fn unknown_camera_names_photo_and_line() {
    let text = GOOD.replace("camera = \"rmk\"", "camera = \"wild\"");
    match err(&text) {
        FormatError::Block { at, source } => {
            let PhotogrammetryError::UnknownCamera { photo, camera } = *source else {
                panic!("{source:?}")
            };
            assert_eq!(at.line, Some(10));
            assert_eq!(photo.as_str(), "101");
            assert_eq!(camera.as_str(), "wild");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn duplicate_ids_are_errors() {
    let text = format!("{GOOD}\n[[point]]\nid = \"A\"\nX = 0.0\nY = 0.0\nZ = 0.0\n");
    match err(&text) {
        FormatError::Block { at, source } => {
            let PhotogrammetryError::DuplicatePoint(id) = *source else {
                panic!("{source:?}")
            };
            assert_eq!(id.as_str(), "A");
            assert_eq!(at.line, Some(21));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_values_name_entry_and_field() {
    let cases = [
        (GOOD.replace("c = 152.916", "c = -152.916"), "camera"),
        (GOOD.replace("kappa = 100.0 }", "kappa = nan }"), "photo"),
        (GOOD.replace("omega = 0.0, ", ""), "photo"),
        (GOOD.replace("Z = 3.0", "Z = inf"), "point"),
        (GOOD.replace("Z = 3.0", ""), "point"),
        (GOOD.replace("Z = 3.0", "Z = 3.0\nrole = \"ground\""), "point"),
        (GOOD.replace("Z = 3.0", "Z = 3.0\nsigma = [0.1, -1, 0.1]"), "point"),
        (
            GOOD.replace("id = \"rmk\"", "id = \"rmk\"\nestimate = [\"f\"]"),
            "camera",
        ),
    ];
    for (text, what) in cases {
        let e = err(&text);
        let msg = e.to_string();
        assert!(msg.starts_with("test.toml:"), "{msg}");
        assert!(msg.contains(what), "{what}: {msg}");
        assert!(
            matches!(e, FormatError::InvalidValue { .. } | FormatError::Geometry { .. }),
            "{e:?}"
        );
    }
}

#[test]
fn bad_units_and_rotations_are_errors() {
    let e = err(&GOOD.replace("angle_unit = \"gon\"", "angle_unit = \"mil\""));
    assert!(matches!(
        e,
        FormatError::Geometry {
            source: GeometryError::UnknownAngleUnit(_),
            ..
        }
    ));
    let e = err(&GOOD.replace("rotation = \"opk\"", "rotation = \"ypr\""));
    assert!(matches!(
        e,
        FormatError::Geometry {
            source: GeometryError::UnknownRotationKind(_),
            ..
        }
    ));
}

#[test]
fn unknown_extension_and_missing_file() {
    assert!(matches!(
        parse_project(GOOD, Path::new("p.yaml")),
        Err(FormatError::UnknownFileType(_))
    ));
    let e = read_project(Path::new("/nonexistent/p.toml")).unwrap_err();
    assert!(matches!(e, FormatError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/p.toml"));
}

#[test]
fn bad_points_csv_names_its_line() {
    use colinear_formats::points_csv::parse_points_csv;
    let e = parse_points_csv("id,X,Y,Z\nA,1,2,3\nB,1,zwei,3\n", Path::new("pts.csv")).unwrap_err();
    assert_eq!(e.to_string(), "pts.csv:3: point B: Y \"zwei\" is not a finite number");
    let e = parse_points_csv("name,E,N,H\n", Path::new("pts.csv")).unwrap_err();
    assert!(e.to_string().starts_with("pts.csv:1:"));
    let e = parse_points_csv("id,X,Y,Z\nA,1,2\n", Path::new("pts.csv")).unwrap_err();
    assert!(e.to_string().starts_with("pts.csv:2:"), "{e}");
    let e = parse_points_csv("id,X,Y,Z\nA,1,2,NaN\n", Path::new("pts.csv")).unwrap_err();
    assert!(e.to_string().contains("not a finite number"));
}

#[test]
fn atomic_write_replaces_whole_files_only() {
    let dir = std::env::temp_dir().join(format!("colinear-atomic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let target = dir.join("out.csv");
    Outputs::default().write_text(&target, "first\n").unwrap();
    Outputs::default().write_text(&target, "second\n").unwrap();
    assert!(std::fs::read_to_string(&target)
        .unwrap()
        .starts_with("second\n# written by colinear"));
    // A failed write (directory missing) leaves no temporary file behind.
    assert!(Outputs::default().write(&dir.join("missing/out.csv"), b"x").is_err());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn observations_inline_and_with_covariance() {
    let text = format!(
        "{GOOD}\n[[observation]]\nphoto = 101\npoint = \"A\"\nx = 1.0\ny = 2.0\ncov = [0.0001, 0.00002, 0.0002]\n\n[[observation]]\nphoto = 101\npoint = \"A\"\nx = 1.0\ny = 2.0\n"
    );
    // The second one measures the same point twice in the same photo.
    let e = err(&text);
    assert!(e.to_string().contains("measured twice"), "{e}");
    let bad_cov = format!(
        "{GOOD}\n[[observation]]\nphoto = 101\npoint = \"A\"\nx = 1.0\ny = 2.0\ncov = [0.0001, 0.001, 0.0002]\n"
    );
    assert!(err(&bad_cov).to_string().contains("not a positive definite covariance"));
    let ok = format!(
        "{GOOD}\n[[observation]]\nphoto = 101\npoint = \"A\"\nx = 1.0\ny = 2.0\ncov = [0.0001, 0.00002, 0.0002]\n"
    );
    let p = parse_project(&ok, toml_path()).unwrap();
    assert!(matches!(
        p.block.observations()[0].precision,
        colinear_photogrammetry::ObservationPrecision::Covariance(_)
    ));
}

#[test]
fn camera_and_photo_adjustment_fields() {
    let text = GOOD
        .replace("c = 152.916", "c = 152.916\nestimate = [\"x0\", \"y0\"]\nsigma = { c = 0.01 }")
        .replace("kappa = 100.0 }", "kappa = 100.0 }\ngnss = { X0 = 1.0, Y0 = 2.0, Z0 = 1500.0, sigma = [0.05, 0.05, 0.1] }\nimu = { omega = 0.0, phi = 0.0, kappa = 100.0, sigma = [0.01, 0.01, 0.02] }\nfixed = [\"Z0\"]");
    let p = parse_project(&text, toml_path()).unwrap();
    use colinear_photogrammetry::Treatment;
    let cam = &p.block.cameras()[0];
    assert_eq!(cam.treatment[0], Treatment::Observed { sigma: 0.01 });
    assert_eq!(cam.treatment[1], Treatment::Free);
    let ph = &p.block.photos()[0];
    assert_eq!(ph.fixed, vec!["Z0".to_string()]);
    let prior = ph.prior.unwrap();
    assert!((prior.angles.unwrap().1.axis_sigmas()[2] - AngleUnit::Gon.to_rad(0.02)).abs() < 1e-15);
    assert_eq!(prior.centre.unwrap().1.axis_sigmas().z, 0.1);
    let bad = GOOD.replace(
        "kappa = 100.0 }",
        "kappa = 100.0 }\ngnss = { X0 = 1.0, Y0 = 2.0, Z0 = 1500.0, sigma = [0.05, 0.1] }",
    );
    assert!(err(&bad).to_string().contains("gnss.sigma"));
    let bad = GOOD.replace("kappa = 100.0 }", "kappa = 100.0 }\nfixed = [\"Q0\"]");
    assert!(err(&bad).to_string().contains("fixed"));
}

#[test]
fn esri_grid_reads_and_refuses_bad_headers() {
    use colinear_formats::esri_grid::parse_esri_grid;
    let p = Path::new("dtm.asc");
    let g = parse_esri_grid(
        "ncols 3\nnrows 2\nxllcorner 100\nyllcorner 200\ncellsize 10\nNODATA_value -9999\n1 2 3\n4 5 -9999\n",
        p,
    )
    .unwrap();
    assert_eq!((g.ncols, g.nrows), (3, 2));
    // Cell centres: row 0 (north) at y = 215, row 1 at 205.
    assert!((g.height(105.0, 215.0).unwrap() - 1.0).abs() < 1e-12);
    assert!((g.height(110.0, 210.0).unwrap() - 3.0).abs() < 1e-12);
    assert!(g.height(125.0, 205.0).is_none(), "next to no-data");
    let e = parse_esri_grid(
        "ncols 100000\nnrows 100000\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n",
        p,
    )
    .unwrap_err();
    assert!(e.to_string().contains("do not fit the file"), "{e}");
    let e = parse_esri_grid("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n3\n", p).unwrap_err();
    assert!(e.to_string().contains("3 values, the header announces 4"), "{e}");
    let e = parse_esri_grid("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n3 x\n", p).unwrap_err();
    assert!(e.to_string().starts_with("dtm.asc:7:"), "{e}");
    assert!(parse_esri_grid("", p).is_err());
}

#[test]
fn project_json_round_trips_the_example() {
    use colinear_formats::project_json::project_json;
    let p = read_project(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/aerial/project.toml")).unwrap();
    let j = project_json(&p.block, &p.settings).unwrap();
    let back = parse_project(&serde_json::to_string(&j).unwrap(), Path::new("back.json")).unwrap();
    assert_eq!(back.settings, p.settings);
    assert_eq!(back.block.observations(), p.block.observations());
    assert_eq!(back.block.points(), p.block.points());
    assert_eq!(back.block.cameras(), p.block.cameras());
}

/// #15 item 3: both writers wrote a gimbal-locked orientation without its
/// angles (`unwrap_or_default`). It is an error naming the photo.
#[test]
fn writers_refuse_an_orientation_they_cannot_write() {
    use colinear_formats::project_json::project_json;
    use colinear_formats::project_writer::project_texts;
    use colinear_formats::ProjectSettings;
    use colinear_geometry::{AngleUnit, Matrix3, RotationKind, RotationMatrix, Vector3};
    use colinear_photogrammetry::{
        Camera, CameraId, ExteriorOrientation, ImageBlock, OrientationState, Photo, PhotoId,
    };
    let mut b = ImageBlock::new();
    b.add_camera(Camera::calibrated(
        CameraId("k".into()),
        colinear_geometry::InteriorOrientation::new(100.0, 0.0, 0.0).unwrap(),
    ))
    .unwrap();
    // R_y(90°): phi at 90°, where omega and kappa are not separable.
    let r = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0);
    b.add_photo(Photo {
        id: PhotoId("7".into()),
        camera: CameraId("k".into()),
        orientation: Some(OrientationState::Known(ExteriorOrientation {
            centre_in_object: Vector3::new(0.0, 0.0, 100.0),
            object_from_photo: RotationMatrix::new(r).unwrap(),
        })),
        fixed: vec![],
        prior: None,
    })
    .unwrap();
    let settings = ProjectSettings {
        angle_unit: AngleUnit::Deg,
        rotation: RotationKind::Opk,
        photo_sigma: None,
        residual_frame: colinear_photogrammetry::adjust::ResidualFrame::Measured,
        crs: None,
    };
    let e = project_texts(&b, &settings, "o.csv", "").unwrap_err().to_string();
    assert!(e.starts_with("photo 7: gimbal lock"), "{e}");
    let e = project_json(&b, &settings).unwrap_err().to_string();
    assert!(e.starts_with("photo 7: gimbal lock"), "{e}");
    let quaternion = ProjectSettings {
        rotation: RotationKind::Quaternion,
        ..settings
    };
    assert!(project_texts(&b, &quaternion, "o.csv", "").is_ok());
}

/// A fresh directory holding testdata's OpenCV calibration `calib.yml`.
fn camera_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata/cameras/calib.yml");
    std::fs::copy(&data, dir.join("calib.yml")).unwrap();
    dir
}

/// The project in `dir` of one camera (the `[[camera]]` lines after its
/// id) and one photo of it, read.
fn project_with_camera(dir: &Path, camera: &str) -> Result<colinear_formats::Project, String> {
    let text = format!("[project]\n\n[[camera]]\nid = \"k\"\n{camera}\n\n[[photo]]\nid = \"1\"\ncamera = \"k\"\n");
    std::fs::write(dir.join("p.toml"), text).unwrap();
    read_project(&dir.join("p.toml")).map_err(|e| e.to_string())
}

/// #16 item 6: `[[camera]] file = "calib.yml"`, an OpenCV calibration
/// converted to the photogrammetric camera over its image size.
#[test]
fn a_camera_can_be_an_opencv_calibration_file() {
    let dir = camera_dir("colinear-camera-file");
    let project = |camera: &str| project_with_camera(&dir, camera);
    let p = project("file = \"calib.yml\"\npixel_size = 0.004").unwrap();
    let io = *p.block.cameras()[0].interior().unwrap();
    assert!((io.c - 24.0).abs() < 1e-4 && (io.x0 - 0.012).abs() < 1e-4, "{io:?}");
    assert!(io.distortion.k1 > 0.0);
    for (camera, want) in [
        ("file = \"calib.yml\"", "pixel_size is needed"),
        ("file = \"calib.yml\"\npixel_size = 0.004\nc = 24.0", "c and file"),
        (
            "file = \"calib.yml\"\npixel_size = 0.004\nfile_tolerance_px = 0.001",
            "more than file_tolerance_px",
        ),
        ("file = \"missing.yml\"\npixel_size = 0.004", "missing.yml"),
        ("x0 = 0.1", "c is missing"),
        ("c = 24.0\npixel_size = 0.004", "pixel_size goes with file"),
    ] {
        let e = project(camera).unwrap_err();
        assert!(e.contains(want), "{camera}: {e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// #16 item 2: `model = "opencv"`, OpenCV's camera adjusted as it is, its
/// values in pixels or from a calibration file taken unconverted.
#[test]
fn a_camera_can_be_an_opencv_camera() {
    let dir = camera_dir("colinear-opencv-model");
    let project = |camera: &str| project_with_camera(&dir, camera);
    let p = project(
        "model = \"opencv\"\nfx = 1500.0\nfy = 1490.0\ncx = 639.5\ncy = 479.5\nk1 = -0.2\ns3 = 1e-4\nestimate = [\"fx\", \"k1\"]\nsigma = { cy = 0.5 }",
    )
    .unwrap();
    let cam = &p.block.cameras()[0];
    assert_eq!(cam.model.kind(), colinear_geometry::CameraModelKind::OpenCv);
    let v = cam.values();
    assert_eq!(
        (v[0], v[1], v[2], v[3], v[5], v[15]),
        (1500.0, 1490.0, 639.5, 479.5, -0.2, 1e-4)
    );
    assert_eq!(cam.treatment_of("fx"), Some(Treatment::Free));
    assert_eq!(cam.treatment_of("cy"), Some(Treatment::Observed { sigma: 0.5 }));
    assert_eq!(cam.treatment_of("fy"), Some(Treatment::Fixed));
    // A calibration file is taken as it is: OpenCV's own values.
    let p = project("model = \"opencv\"\nfile = \"calib.yml\"").unwrap();
    let colinear_geometry::CameraModel::OpenCv(c) = p.block.cameras()[0].model else {
        panic!("not an opencv camera");
    };
    let record = colinear_formats::camera_files::read_opencv_storage(&dir.join("calib.yml")).unwrap();
    assert_eq!(c, record.camera);
    let p = project("model = \"opencv\"\nfx = 1500.0\nfy = 1500.0\ncx = 640.0\ncy = 480.0\nestimate = [\"fx\"]\nfix_aspect_ratio = true")
        .unwrap();
    assert_eq!(
        p.block.cameras()[0].treatment_of("fy"),
        Some(Treatment::Tied { leader: 0 })
    );
    // COLMAP's models are named subsets: SIMPLE_RADIAL's f is fx = fy
    // (an unknown f ties them), its k is k1.
    let p = project("model = \"colmap:SIMPLE_RADIAL\"\nf = 1500.0\ncx = 640.0\ncy = 480.0\nk = -0.1\nestimate = [\"f\", \"cx\", \"k\"]")
        .unwrap();
    let cam = &p.block.cameras()[0];
    let v = cam.values();
    assert_eq!((v[0], v[1], v[2], v[3], v[5]), (1500.0, 1500.0, 640.0, 480.0, -0.1));
    assert_eq!(cam.treatment_of("fx"), Some(Treatment::Free));
    assert_eq!(cam.treatment_of("fy"), Some(Treatment::Tied { leader: 0 }));
    assert_eq!(cam.treatment_of("k1"), Some(Treatment::Free));
    assert_eq!(cam.treatment_of("cy"), Some(Treatment::Fixed));
    let p = project("model = \"colmap:OPENCV\"\nfx = 1500.0\nfy = 1490.0\ncx = 640.0\ncy = 480.0\np2 = 1e-4\nestimate = [\"fy\", \"p2\"]").unwrap();
    assert_eq!(p.block.cameras()[0].treatment_of("fy"), Some(Treatment::Free));
    for (camera, want) in [
        ("c = 24.0\nestimate = [\"c\"]\nfix_aspect_ratio = true", "fix_aspect_ratio is an opencv camera's"),
        ("model = \"opencv\"\nfx = 1500.0\nfy = 1500.0\ncx = 640.0\ncy = 480.0\nfix_aspect_ratio = true", "needs fx among the unknowns"),
        ("model = \"opencv\"\nfx = 1500.0\nfy = 1500.0\ncx = 640.0\ncy = 480.0\nestimate = [\"fx\", \"fy\"]\nfix_aspect_ratio = true", "fy follows fx"),
        (
            "model = \"opencv\"\nfx = 1500.0\nfy = 1500.0\ncx = 640.0",
            "cy is missing",
        ),
        (
            "model = \"opencv\"\nfx = 1500.0\nfy = 1500.0\ncx = 640.0\ncy = 480.0\nc = 24.0",
            "c is not a parameter of the opencv camera",
        ),
        ("c = 24.0\nfx = 1500.0", "fx is a parameter of the opencv camera"),
        (
            "model = \"opencv\"\nfx = 1500.0\nfy = 1500.0\ncx = 640.0\ncy = 480.0\nestimate = [\"c\"]",
            "not a parameter of the opencv camera",
        ),
        (
            "model = \"opencv\"\nfx = -1.0\nfy = 1500.0\ncx = 640.0\ncy = 480.0",
            "fx",
        ),
        ("model = \"opencv\"\nfile = \"calib.yml\"\nfx = 1.0", "fx and file"),
        (
            "model = \"fisheye\"\nc = 24.0",
            "\"fisheye\" is not photogrammetric, opencv or colmap:NAME",
        ),
        ("model = \"colmap:FISHEYE\"\nf = 1.0", "colmap:FISHEYE is not one of colmap:SIMPLE_PINHOLE"),
        ("model = \"colmap:SIMPLE_RADIAL\"\nf = 1500.0\ncx = 1.0\ncy = 1.0\np1 = 0.1", "p1 is not a parameter of colmap:SIMPLE_RADIAL (f, cx, cy, k)"),
        ("model = \"colmap:SIMPLE_PINHOLE\"\nf = 1500.0\ncx = 1.0\ncy = 1.0\nestimate = [\"fy\"]", "fy is not a parameter of colmap:SIMPLE_PINHOLE"),
        ("model = \"colmap:RADIAL\"\ncx = 1.0\ncy = 1.0", "f is missing"),
        ("model = \"opencv\"\nf = 1500.0", "f is a COLMAP model's parameter"),
    ] {
        let e = project(camera).unwrap_err();
        assert!(e.contains(want), "{camera}: {e}");
        assert!(e.contains("camera k"), "{camera}: {e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A full covariance of a control point, a GNSS centre or IMU angles:
/// `cov`, the upper triangle; a bad one is named with its field.
#[test]
fn full_covariances_are_read_and_bad_ones_named() {
    let text = GOOD
        .replace("Z = 3.0", "Z = 3.0\ncov = [4e-4, 1e-4, 0.0, 9e-4, -2e-4, 1.6e-3]")
        .replace(
            "known = { X0 = 1.0, Y0 = 2.0, Z0 = 1500.0, omega = 0.0, phi = 0.0, kappa = 100.0 }",
            "approx = { X0 = 1.0, Y0 = 2.0, Z0 = 1500.0, omega = 0.0, phi = 0.0, kappa = 100.0 }\n\
             gnss = { X0 = 1.0, Y0 = 2.0, Z0 = 1500.0, cov = [0.01, 0.002, 0.0, 0.01, 0.0, 0.04] }\n\
             imu = { omega = 0.0, phi = 0.0, kappa = 100.0, cov = [1e-4, 0.0, 0.0, 1e-4, 0.0, 4e-4] }",
        );
    let p = parse_project(&text, toml_path()).unwrap();
    let s = p.block.points()[0].sigma.unwrap();
    assert!(!s.is_diagonal());
    assert_eq!(s.matrix()[(1, 2)], -2e-4);
    assert!((s.axis_sigmas().z - 0.04).abs() < 1e-15);
    let prior = p.block.photos()[0].prior.unwrap();
    assert_eq!(prior.centre.unwrap().1.matrix()[(0, 1)], 0.002);
    // IMU in gon², carried to rad².
    let imu = prior.angles.unwrap().1.axis_sigmas();
    assert!((imu.z - AngleUnit::Gon.to_rad(0.02)).abs() < 1e-15, "{imu}");
    let bad = [
        (
            "cov = [4e-4, 1e-4, 0.0, 9e-4, -2e-4, 1.6e-3]",
            "cov = [1.0, 2.0, 0.0, 1.0, 0.0, 1.0]",
            "cov",
        ),
        (
            "cov = [4e-4, 1e-4, 0.0, 9e-4, -2e-4, 1.6e-3]",
            "cov = [1.0, 0.0, 1.0]",
            "cov",
        ),
        (
            "cov = [4e-4, 1e-4, 0.0, 9e-4, -2e-4, 1.6e-3]",
            "cov = [4e-4, 0.0, 0.0, 9e-4, 0.0, 1.6e-3]\nsigma = [0.1, 0.1, 0.1]",
            "and sigma are both given",
        ),
        (
            "cov = [0.01, 0.002, 0.0, 0.01, 0.0, 0.04]",
            "cov = [0.01, 0.02, 0.0, 0.01, 0.0, 0.04]",
            "gnss.cov",
        ),
        (
            "cov = [1e-4, 0.0, 0.0, 1e-4, 0.0, 4e-4]",
            "cov = [1e-4, 0.0]",
            "imu.cov",
        ),
    ];
    for (from, to, what) in bad {
        let msg = err(&text.replacen(from, to, 1)).to_string();
        assert!(msg.starts_with("test.toml:") && msg.contains(what), "{what}: {msg}");
    }
    // A check point takes no precision.
    let msg = err(&text.replace("Z = 3.0\n", "Z = 3.0\nrole = \"check\"\n")).to_string();
    assert!(msg.contains("cov") && msg.contains("control points only"), "{msg}");
}

/// `crs` is read as given; an empty one is named.
#[test]
fn the_crs_is_read_and_an_empty_one_named() {
    let p = parse_project(
        &GOOD.replace("rotation = \"opk\"", "rotation = \"opk\"\ncrs = \"EPSG:32632\""),
        toml_path(),
    )
    .unwrap();
    assert_eq!(p.settings.crs.as_deref(), Some("EPSG:32632"));
    let msg = err(&GOOD.replace("rotation = \"opk\"", "rotation = \"opk\"\ncrs = \" \"")).to_string();
    assert!(msg.contains("crs") && msg.contains("empty"), "{msg}");
}
