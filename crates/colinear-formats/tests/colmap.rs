//! #17 item 1: COLMAP's sparse model in and out, held to pycolmap's own
//! numbers (`testdata/colmap`, written by pycolmap 4.2.1 with
//! `testdata/colmap/make_colmap_model.py`).
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use colinear_formats::colmap_block::{apply_results, block_of_colmap, pose_of_orientation, Datum};
use colinear_formats::colmap_model::{read_colmap_model, write_colmap_text};
use colinear_formats::project::{Project, ProjectSettings};
use colinear_formats::results::{results_model, Layout};
use colinear_geometry::{AngleUnit, Matrix3, RotationKind, Vector3};
use colinear_photogrammetry::adjust::{adjust, Adjustment, AdjustmentSettings, ResidualFrame};
use colinear_photogrammetry::{ImageBlock, OrientationState, PhotoId};
use colinear_results::Results;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn data(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../testdata/colmap")
        .join(p)
}

fn reference() -> Value {
    serde_json::from_str(&std::fs::read_to_string(data("reference.json")).unwrap()).unwrap()
}

/// The block adjusted with 0.5 px observations, and its results as
/// `colinear adjust` writes them (the project beside the model).
/// The imported block as the project `dir/project.toml` (0.5 px).
fn project_of(block: &ImageBlock, dir: &Path) -> Project {
    Project {
        path: dir.join("project.toml"),
        settings: ProjectSettings {
            angle_unit: AngleUnit::Rad,
            rotation: RotationKind::Opk,
            photo_sigma: Some(0.5),
            residual_frame: ResidualFrame::Measured,
            crs: None,
        },
        block: block.clone(),
        frame: None,
    }
}

fn adjusted(block: &ImageBlock, dir: &Path) -> (Adjustment, Results) {
    let a = adjust(
        block,
        &AdjustmentSettings {
            photo_sigma: Some(0.5),
            ..AdjustmentSettings::default()
        },
    )
    .unwrap();
    let results = results_model(&project_of(block, dir), &a, Layout::Inline);
    (a, results)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn the_text_and_binary_models_are_the_same_model() {
    let text = read_colmap_model(&data("text")).unwrap();
    let bin = read_colmap_model(&data("bin")).unwrap();
    assert_eq!(text, bin);
    assert_eq!((text.cameras.len(), text.images.len(), text.points.len()), (2, 8, 60));
    assert_eq!(text.rig_sensors, vec![(1, 1), (2, 1)]);
}

/// Every pose, centre and pixel as pycolmap computes them: the conventions
/// (cam_from_world, the half pixel, the camera subsets) converted right.
#[test]
fn the_imported_block_is_pycolmap_s_reconstruction_in_colinear_s_conventions() {
    let model = read_colmap_model(&data("text")).unwrap();
    let import = block_of_colmap(&model, &data("text"), Datum::None, true).unwrap();
    let b = &import.block;
    let r = reference();
    assert_eq!(import.untracked, 8 * 3);
    let mut checked = 0;
    for im in r["images"].as_array().unwrap() {
        let name = im["name"].as_str().unwrap();
        let photo = b.photo(&PhotoId(name.into())).unwrap();
        let eo = *photo.orientation.as_ref().unwrap().orientation();
        let c = &im["projection_center"];
        let centre = Vector3::new(f(&c[0]), f(&c[1]), f(&c[2]));
        assert!((eo.centre_in_object - centre).norm() < 1e-12, "{name}");
        let m = &im["cam_from_world"];
        let r_cw = Matrix3::from_fn(|i, j| f(&m[i][j]));
        let flip = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
        assert!(
            (eo.object_from_photo.as_matrix() - r_cw.transpose() * flip).norm() < 1e-12,
            "{name}"
        );
        let camera = b.camera(&photo.camera).unwrap();
        for p in im["projected"].as_array().unwrap() {
            let x = &r["points3D"][p["point3D_id"].as_u64().unwrap().to_string()];
            let x = Vector3::new(f(&x[0]), f(&x[1]), f(&x[2]));
            let in_photo = eo.object_from_photo.as_matrix().transpose() * (x - eo.centre_in_object);
            let uv = camera.model.project_photo_space(&in_photo).unwrap();
            let (u, v) = (f(&p["xy"][0]), f(&p["xy"][1]));
            // COLMAP's pixel is OpenCV's plus half a pixel.
            assert!(
                (uv.x + 0.5 - u).abs() < 1e-9 && (uv.y + 0.5 - v).abs() < 1e-9,
                "{name}: {uv} {u} {v}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 480);
}

/// Read, written, read again: every number the same.
#[test]
fn a_model_written_reads_back_exactly() {
    let model = read_colmap_model(&data("bin")).unwrap();
    let dir = std::env::temp_dir().join(format!("colinear-colmap-{}", std::process::id()));
    write_colmap_text(&model, &dir, &colinear_formats::Outputs::default()).unwrap();
    let back = read_colmap_model(&dir).unwrap();
    assert_eq!(back, model);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The imported model adjusts as a free network held by COLMAP's seven degrees of freedom
/// (the first image fixed, the scale by one coordinate of the second);
/// the adjusted values go back into the model, and its reprojection error
/// is the adjustment's.
#[test]
fn the_model_adjusts_as_a_free_network_and_goes_back_adjusted() {
    let dir = data("text");
    let mut model = read_colmap_model(&dir).unwrap();
    let import = block_of_colmap(&model, &dir, Datum::Colmap, true).unwrap();
    let (fixed, scale, axis) = import.datum.clone().unwrap();
    let first = import.block.photo(&fixed).unwrap();
    assert!(matches!(first.orientation, Some(OrientationState::Known(_))));
    assert_eq!(import.block.photo(&scale).unwrap().fixed, vec![axis.to_string()]);
    let (a, results) = adjusted(&import.block, &dir);
    assert!(a.converged());
    // 480 observations of 0.5 px noise: σ0 near 1.
    let s0 = a.summary.sigma0.unwrap();
    assert!((s0 - 1.0).abs() < 0.15, "σ0 {s0}");
    let kept = apply_results(&mut model, &results, Path::new("unused.json")).unwrap();
    assert!(kept.is_empty());
    for im in &model.images {
        let p = a.photos.iter().find(|p| p.id.0 == im.name).unwrap();
        let eo = colinear_photogrammetry::ExteriorOrientation {
            centre_in_object: p.centre_in_object,
            object_from_photo: colinear_geometry::RotationMatrix::new(
                colinear_photogrammetry::adjust::AdjustedRotation::Opk
                    .matrix(&p.rotation)
                    .unwrap(),
            )
            .unwrap(),
        };
        let (q, t) = pose_of_orientation(&eo);
        for k in 0..4 {
            assert!((q[k] - im.rotation[k]).abs() < 1e-9, "{}", im.name);
        }
        for k in 0..3 {
            assert!((t[k] - im.translation[k]).abs() < 1e-9, "{}", im.name);
        }
    }
    // The first image did not move; the camera's focal length did.
    let original = read_colmap_model(&dir).unwrap();
    let i0 = original.images.iter().position(|i| i.name == fixed.0).unwrap();
    assert!((0..3).all(|k| (original.images[i0].translation[k] - model.images[i0].translation[k]).abs() < 1e-12));
    assert_ne!(original.cameras[0].params[0], model.cameras[0].params[0]);
    assert_eq!(original.cameras[0].params.len(), model.cameras[0].params.len());
}

/// What the review found: a second 2D point of one 3D point in one image
/// is left out and counted; results missing a pose value are refused by
/// name, not written as NaN; a directory holding a binary model is not
/// written text beside it (COLMAP would read the binary one).
#[test]
fn duplicates_missing_values_and_a_binary_model_beside_are_handled() {
    let dir = data("text");
    let mut model = read_colmap_model(&dir).unwrap();
    let first = model.images[0]
        .points2d
        .iter()
        .find(|p| p.1.is_some())
        .copied()
        .unwrap();
    model.images[0].points2d.push(first);
    let import = block_of_colmap(&model, &dir, Datum::Colmap, true).unwrap();
    assert_eq!(import.duplicates, 1);
    let (_, mut results) = adjusted(&import.block, &dir);
    let name = model.images[2].name.clone();
    results.photos.get_mut(&name).unwrap().values.shift_remove("kappa");
    let e = apply_results(&mut model, &results, Path::new("unused.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains(&name) && e.contains("kappa"), "{e}");
    let out = std::env::temp_dir().join(format!("colinear-colmap-bin-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("cameras.bin"), b"").unwrap();
    let e = write_colmap_text(&model, &out, &colinear_formats::Outputs::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("binary COLMAP model"), "{e}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// A large block's results keep their photos, points and observations in
/// Parquet tables (above 20,000 observations by default): the export reads
/// them, and writes the same model as from inline results.
#[test]
fn results_in_tables_export_as_inline_results_do() {
    use colinear_formats::results_tables::{table_paths, write_result_tables};
    let dir = data("text");
    let model = read_colmap_model(&dir).unwrap();
    let import = block_of_colmap(&model, &dir, Datum::Colmap, true).unwrap();
    let (a, inline) = adjusted(&import.block, &dir);
    let out = std::env::temp_dir().join(format!("colinear-colmap-tables-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let results_path = out.join("p.results.json");
    let paths = table_paths(&results_path);
    write_result_tables(&results_path, &a, AngleUnit::Rad, &colinear_formats::Outputs::default()).unwrap();
    let mut tabled = results_model(&project_of(&import.block, &dir), &a, Layout::Tables(&paths));
    assert!(tabled.tables.is_some());
    // The JSON's subset is not what the export reads.
    tabled.photos.clear();
    tabled.points.clear();
    tabled.observations.clear();
    let (mut from_inline, mut from_tables) = (model.clone(), model.clone());
    apply_results(&mut from_inline, &inline, Path::new("unused.json")).unwrap();
    apply_results(&mut from_tables, &tabled, &results_path).unwrap();
    for (x, y) in from_inline.images.iter().zip(&from_tables.images) {
        assert_eq!((x.rotation, x.translation), (y.rotation, y.translation), "{}", x.name);
    }
    for (x, y) in from_inline.points.iter().zip(&from_tables.points) {
        assert_eq!(x.xyz, y.xyz, "{}", x.id);
        assert!((x.error - y.error).abs() < 1e-12, "{}", x.id);
    }
    assert_eq!(from_inline.cameras[0].params, from_tables.cameras[0].params);
    // A table that is not there is named.
    std::fs::remove_file(&paths[1]).unwrap();
    let e = apply_results(&mut model.clone(), &tabled, &results_path)
        .unwrap_err()
        .to_string();
    assert!(e.contains(&paths[1].display().to_string()), "{e}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// Results in a CRS do not go into a COLMAP model: its frame is Cartesian.
#[test]
fn results_in_a_crs_are_not_exported() {
    let dir = data("text");
    let mut model = read_colmap_model(&dir).unwrap();
    let import = block_of_colmap(&model, &dir, Datum::Colmap, true).unwrap();
    let (_, mut results) = adjusted(&import.block, &dir);
    results.frame = Some(colinear_results::Frame {
        crs: "EPSG:32632".into(),
        name: "WGS 84 / UTM zone 32N".into(),
        origin: colinear_results::Xyz {
            x: colinear_results::Real(5e5),
            y: colinear_results::Real(5.3e6),
            z: colinear_results::Real(0.0),
        },
        latitude: colinear_results::Real(47.8),
        longitude: colinear_results::Real(9.0),
        height: colinear_results::Real(0.0),
    });
    let e = apply_results(&mut model, &results, Path::new("unused.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("EPSG:32632") && e.contains("Cartesian"), "{e}");
}
