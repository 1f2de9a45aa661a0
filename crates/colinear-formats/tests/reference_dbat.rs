//! The reference projects of `testdata/reference/cases` (PhotoModeler and DBAT
//! results on real blocks, Börlin & Grussenmeyer 2016), reproduced to the
//! tolerances each case publishes. Tie points start from colinear's own
//! intersection, not from the approximations in the files.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use colinear_geometry::{AngleUnit, Opk, Rotation, RotationMatrix, Vector2, Vector3};
use colinear_photogrammetry::adjust::{adjust, Adjustment, AdjustmentSettings};
use colinear_photogrammetry::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision,
    OrientationState, Photo, PhotoId, PointId, PointRole, Treatment, CAMERA_PARAMETERS,
};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn case(name: &str) -> Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../testdata/reference/cases")
        .join(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (testdata/reference, see its SOURCES.md)", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

fn id(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The case's Wolf omega, phi, kappa (deg) and XL, YL, ZL as an orientation.
fn eo(v: &Value) -> ExteriorOrientation {
    let d = AngleUnit::Deg;
    let r = Opk::new(
        d.to_rad(f(&v["omega_deg"])),
        d.to_rad(f(&v["phi_deg"])),
        d.to_rad(f(&v["kappa_deg"])),
    )
    .matrix();
    ExteriorOrientation {
        centre_in_object: Vector3::new(f(&v["XL"]), f(&v["YL"]), f(&v["ZL"])),
        object_from_photo: RotationMatrix::new(r).unwrap(),
    }
}

fn block_of(c: &Value) -> ImageBlock {
    let cam = &c["camera"];
    let mut b = ImageBlock::new();
    let mut treatment = [Treatment::Fixed; CAMERA_PARAMETERS.len()];
    let mut io =
        colinear_geometry::InteriorOrientation::new(f(&cam["c_mm"]), f(&cam["x0_mm"]), f(&cam["y0_mm"])).unwrap();
    if let Some(est) = cam.get("estimate").and_then(|e| e.as_array()) {
        for e in est {
            let k = ["c", "x0", "y0"]
                .iter()
                .position(|n| *n == e.as_str().unwrap())
                .unwrap();
            treatment[k] = Treatment::Free;
        }
        if let Some(c0) = cam.get("approx_c_mm") {
            io.c = f(c0);
        }
    }
    // x_mm, y_mm are already corrected for distortion: the camera has none.
    b.add_camera(Camera {
        id: CameraId("cam".into()),
        model: io.into(),
        treatment: treatment.to_vec(),
    })
    .unwrap();
    for im in c["images"].as_array().unwrap() {
        let orientation = match im.get("fixed_eo") {
            Some(k) => OrientationState::Known(eo(k)),
            None => OrientationState::Approximate(eo(&im["approx"])),
        };
        b.add_photo(Photo {
            id: PhotoId(id(&im["id"])),
            camera: CameraId("cam".into()),
            orientation: Some(orientation),
            fixed: Vec::new(),
            prior: None,
        })
        .unwrap();
    }
    for p in c["points"].as_array().unwrap() {
        let xyz = || Some(Vector3::new(f(&p["X"]), f(&p["Y"]), f(&p["Z"])));
        let (role, coords, sigma) = match p["type"].as_str().unwrap() {
            "control_fixed" => (PointRole::Control, xyz(), None),
            "control_weighted" => {
                let s = p["sigma"].as_array().unwrap();
                (
                    PointRole::Control,
                    xyz(),
                    Some(Vector3::new(f(&s[0]), f(&s[1]), f(&s[2]))),
                )
            }
            "tie" | "control_fixed_not_used" => (PointRole::Tie, None, None),
            other => panic!("point type {other}"),
        };
        b.add_point(ObjectPoint {
            id: PointId(id(&p["id"])),
            point_in_object: coords,
            role,
            sigma: sigma.map(colinear_photogrammetry::Sigma3::axes),
        })
        .unwrap();
    }
    let ps = f(&cam["pixel_size_mm"]);
    for o in c["observations"].as_array().unwrap() {
        let sigma = o.get("sigma_mm").map(f).unwrap_or_else(|| f(&o["sigma_px"]) * ps);
        b.add_observation(ImageObservation {
            photo: PhotoId(id(&o["image"])),
            point: PointId(id(&o["point"])),
            xy_in_photo: Vector2::new(f(&o["x_mm"]), f(&o["y_mm"])),
            precision: ObservationPrecision::Sigma(sigma),
        })
        .unwrap();
    }
    b
}

fn run(c: &Value) -> Adjustment {
    let b = block_of(c);
    let a = adjust(&b, &AdjustmentSettings::default()).unwrap_or_else(|e| panic!("{}: {e}", c["name"]));
    assert!(a.converged(), "{}: {:?}", c["name"], a.summary.termination);
    a
}

/// Compares exterior orientations with the reference `which` (dbat, …).
fn compare_images(c: &Value, a: &Adjustment, which: &str, tol: &Value) {
    let d = AngleUnit::Deg;
    let angle_tol = tol["angle_deg"].as_f64().unwrap();
    let pos_tol = tol["position_m"].as_f64().unwrap();
    let std_tol = tol.get("std_rel").and_then(|v| v.as_f64());
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for e in c["expected"]["images"].as_array().unwrap() {
        let Some(r) = e.get(which) else { continue };
        let photo = a.photos.iter().find(|p| p.id.as_str() == id(&e["id"])).unwrap();
        let got = Opk::new(photo.rotation[0], photo.rotation[1], photo.rotation[2]);
        let want = eo(r);
        let diff = got.matrix().transpose() * want.object_from_photo.as_matrix();
        let angle = d.from_rad(colinear_geometry::AngleAxis::try_from_matrix(&diff).unwrap().angle());
        let pos = (photo.centre_in_object - want.centre_in_object).abs().max();
        worst.0 = worst.0.max(angle);
        worst.1 = worst.1.max(pos);
        assert!(
            angle < angle_tol,
            "{} photo {}: angles differ by {angle:e} deg from {which}",
            c["name"],
            photo.id
        );
        assert!(
            pos < pos_tol,
            "{} photo {}: centre differs by {pos:e} m from {which}",
            c["name"],
            photo.id
        );
        if let (Some(t), Some(s)) = (std_tol, r.get("std")) {
            let std = photo.std();
            let pairs = [
                (std[0], f(&s["XL"])),
                (std[1], f(&s["YL"])),
                (std[2], f(&s["ZL"])),
                (d.from_rad(std[3]), f(&s["omega_deg"])),
                (d.from_rad(std[4]), f(&s["phi_deg"])),
                (d.from_rad(std[5]), f(&s["kappa_deg"])),
            ];
            for (got, want) in pairs {
                // References print few digits: allow the rounding of the last one.
                let decimals = format!("{want}").split('.').nth(1).map_or(0, |d| d.len()) as i32;
                let rounding = 0.5 * 10f64.powi(-decimals) * (1.0 + 1e-9);
                let rel = (got - want).abs() / want.abs();
                worst.2 = worst.2.max(rel);
                assert!(
                    rel < t || (got - want).abs() <= rounding,
                    "{} photo {}: std {got} vs {which} {want}",
                    c["name"],
                    photo.id
                );
            }
        }
    }
    eprintln!(
        "{} vs {which}: max angle diff {:.2e} deg, max centre diff {:.2e} m, max std rel diff {:.2e}",
        c["name"], worst.0, worst.1, worst.2
    );
}

fn compare_points(c: &Value, a: &Adjustment, which: &str, tol_m: f64) {
    let mut worst = 0.0f64;
    for e in c["expected"]["points"].as_array().unwrap() {
        let Some(r) = e.get(which) else { continue };
        if r.get("X").is_none() {
            continue;
        }
        let p = a.points.iter().find(|p| p.id.as_str() == id(&e["id"])).unwrap();
        let want = Vector3::new(f(&r["X"]), f(&r["Y"]), f(&r["Z"]));
        let d = (p.point_in_object - want).abs().max();
        worst = worst.max(d);
        assert!(
            d < tol_m,
            "{} point {}: differs by {d:e} m from {which}",
            c["name"],
            p.id
        );
    }
    eprintln!("{} vs {which}: max point diff {worst:.2e} m", c["name"]);
}

fn compare_statistics(c: &Value, a: &Adjustment, key: &str, rel: f64) {
    let s = &c["expected"]["statistics"];
    assert_eq!(
        a.summary.redundancy,
        s["redundancy"].as_i64().unwrap(),
        "{} redundancy",
        c["name"]
    );
    let want = f(&s[key]);
    let got = a.summary.sigma0.unwrap();
    assert!(
        (got - want).abs() <= rel * want,
        "{}: sigma0 {got} vs {key} {want}",
        c["name"]
    );
    eprintln!(
        "{}: sigma0 {got:.6} ({key} {want}), r = {}",
        c["name"], a.summary.redundancy
    );
}

#[test]
fn sxb_s1_fixed_control_matches_dbat() {
    let c = case("dbat_sxb_s1_fixed_cp.json");
    let a = run(&c);
    assert_eq!(
        a.summary.unknowns as i64,
        c["expected"]["statistics"]["n_unknowns"].as_i64().unwrap()
    );
    compare_statistics(&c, &a, "sigma0_dbat", f(&c["tolerances"]["vs_dbat"]["sigma0_rel"]));
    compare_images(&c, &a, "dbat", &c["tolerances"]["vs_dbat"]);
}

#[test]
fn sxb_s2_weighted_control_matches_dbat_and_photomodeler() {
    let c = case("dbat_sxb_s2_weighted_cp.json");
    let a = run(&c);
    assert_eq!(
        a.summary.unknowns as i64,
        c["expected"]["statistics"]["n_unknowns"].as_i64().unwrap()
    );
    compare_statistics(&c, &a, "sigma0_dbat", f(&c["tolerances"]["vs_dbat"]["sigma0_rel"]));
    compare_images(&c, &a, "dbat", &c["tolerances"]["vs_dbat"]);
    compare_images(&c, &a, "photomodeler", &c["tolerances"]["vs_photomodeler"]);
    compare_points(
        &c,
        &a,
        "photomodeler",
        f(&c["tolerances"]["vs_photomodeler"]["cp_m"]).max(1e-5),
    );
}

#[test]
fn sxb_s3_weighted_control_and_tie_matches_dbat() {
    let c = case("dbat_sxb_s3_weighted_cp_tie.json");
    let a = run(&c);
    compare_statistics(&c, &a, "sigma0_dbat", f(&c["tolerances"]["vs_dbat"]["sigma0_rel"]));
    compare_images(&c, &a, "dbat", &c["tolerances"]["vs_dbat"]);
    compare_points(
        &c,
        &a,
        "photomodeler",
        f(&c["tolerances"]["vs_photomodeler"]["point_m"]),
    );
}

#[test]
fn sxb_s4_smartpoints_matches_dbat() {
    let c = case("dbat_sxb_s4_smartpoints.json");
    let a = run(&c);
    assert_eq!(
        a.summary.unknowns as i64,
        c["expected"]["statistics"]["n_unknowns"].as_i64().unwrap()
    );
    compare_statistics(&c, &a, "sigma0_dbat", f(&c["tolerances"]["vs_dbat"]["sigma0_rel"]));
    compare_images(&c, &a, "dbat", &c["tolerances"]["vs_dbat"]);
    compare_points(&c, &a, "this_reproduction", f(&c["tolerances"]["vs_dbat"]["point_m"]));
}

#[test]
fn cam_c1_fixed_control_matches_dbat() {
    let c = case("dbat_cam_c1_fixed_cp.json");
    let a = run(&c);
    assert_eq!(
        a.summary.unknowns as i64,
        c["expected"]["statistics"]["n_unknowns"].as_i64().unwrap()
    );
    compare_statistics(&c, &a, "sigma0_dbat", f(&c["tolerances"]["vs_dbat"]["sigma0_rel"]));
    compare_images(&c, &a, "dbat", &c["tolerances"]["vs_dbat"]);
    compare_points(
        &c,
        &a,
        "photomodeler",
        f(&c["tolerances"]["vs_photomodeler"]["point_m"]),
    );
}

#[test]
fn cam_c2_weighted_control_matches_dbat() {
    let c = case("dbat_cam_c2_weighted_cp.json");
    let a = run(&c);
    compare_statistics(&c, &a, "sigma0_dbat", f(&c["tolerances"]["vs_dbat"]["sigma0_rel"]));
    compare_images(&c, &a, "dbat", &c["tolerances"]["vs_dbat"]);
    compare_points(
        &c,
        &a,
        "photomodeler",
        f(&c["tolerances"]["vs_photomodeler"]["point_m"]),
    );
}

#[test]
fn cam_c1_space_intersection_matches_photomodeler() {
    let c = case("dbat_cam_c1_space_intersection.json");
    let a = run(&c);
    compare_statistics(&c, &a, "sigma0_this_reproduction", 1e-4);
    compare_points(
        &c,
        &a,
        "photomodeler",
        f(&c["tolerances"]["vs_photomodeler"]["point_m"]),
    );
}

#[test]
fn cam_c1_resections_with_common_io_recover_the_calibration() {
    let c = case("dbat_cam_c1_resection_common_io.json");
    let a = run(&c);
    let t = &c["tolerances"]["vs_this_reproduction"];
    compare_statistics(&c, &a, "sigma0_this_reproduction", f(&t["sigma0_rel"]));
    compare_images(&c, &a, "this_reproduction", t);
    let cam = &a.cameras[0];
    let io = &c["expected"]["interior_orientation"];
    let cal = &io["published_pm_calibration"];
    let tc = &c["tolerances"]["vs_published_calibration"];
    for (k, name) in ["c_mm", "x0_mm", "y0_mm"].iter().enumerate() {
        assert!(
            (cam.values[k] - f(&io["this_reproduction"][name])).abs() < f(&t[name]),
            "{name}: {}",
            cam.values[k]
        );
        assert!(
            (cam.values[k] - f(&cal[name])).abs() < f(&tc[name]),
            "{name} vs calibration: {}",
            cam.values[k]
        );
        let std = cam.covariance[(k, k)].sqrt();
        let want = f(&io["this_reproduction"]["std"][k]);
        assert!((std - want).abs() < 0.01 * want, "{name} std {std} vs {want}");
    }
}

/// The same projects with every `approx` removed: colinear computes its own
/// approximations (resection from control, intersection, alternating) and
/// must arrive at the same solution.
#[test]
fn every_reference_case_converges_without_approximations() {
    for name in [
        "dbat_sxb_s1_fixed_cp.json",
        "dbat_sxb_s2_weighted_cp.json",
        "dbat_sxb_s3_weighted_cp_tie.json",
        "dbat_sxb_s4_smartpoints.json",
        "dbat_cam_c1_fixed_cp.json",
        "dbat_cam_c2_weighted_cp.json",
        "dbat_cam_c1_resection_common_io.json",
    ] {
        let c = case(name);
        let with = run(&c);
        let given = block_of(&c);
        let mut bare = ImageBlock::new();
        for cam in given.cameras() {
            bare.add_camera(cam.clone()).unwrap();
        }
        for p in given.photos() {
            let mut p = p.clone();
            if matches!(p.orientation, Some(OrientationState::Approximate(_))) {
                p.orientation = None;
            }
            bare.add_photo(p).unwrap();
        }
        for p in given.points() {
            bare.add_point(p.clone()).unwrap();
        }
        for o in given.observations() {
            bare.add_observation(o.clone()).unwrap();
        }
        let without = adjust(&bare, &AdjustmentSettings::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(without.converged(), "{name}");
        assert!(
            (without.summary.sigma0.unwrap() - with.summary.sigma0.unwrap()).abs() < 1e-9,
            "{name}"
        );
        for (a, b) in without.photos.iter().zip(&with.photos) {
            // Both stop at the convergence tolerance: a few µm on metre-level sigmas.
            assert!(
                (a.centre_in_object - b.centre_in_object).norm() < 1e-5,
                "{name} photo {}: {} vs {}",
                a.id,
                a.centre_in_object,
                b.centre_in_object
            );
        }
        eprintln!(
            "{name}: converged without approximations, sigma0 {:.6}",
            without.summary.sigma0.unwrap()
        );
    }
}

/// The cases as project files in the repository
/// (`testdata/reference/projects/NAME/`), so that a user runs them with
/// `colinear adjust`: each is the conversion above written by colinear's own
/// writer (UPDATE_SNAPSHOTS=1 rewrites them), and read back it adjusts to
/// the same sigma0 and orientations as the block it came from, which the
/// tests above hold to the published results.
#[test]
fn shipped_project_files_are_the_cases_and_adjust_to_the_same_result() {
    use colinear_formats::project_writer::project_texts;
    use colinear_formats::{read_project, ProjectSettings};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata/reference/projects");
    let update = std::env::var_os("UPDATE_SNAPSHOTS").is_some();
    for name in [
        "dbat_sxb_s1_fixed_cp",
        "dbat_sxb_s2_weighted_cp",
        "dbat_sxb_s3_weighted_cp_tie",
        "dbat_sxb_s4_smartpoints",
        "dbat_cam_c1_fixed_cp",
        "dbat_cam_c2_weighted_cp",
        "dbat_cam_c1_space_intersection",
        "dbat_cam_c1_resection_common_io",
    ] {
        let c = case(&format!("{name}.json"));
        let block = block_of(&c);
        let settings = ProjectSettings {
            angle_unit: AngleUnit::Deg,
            rotation: colinear_geometry::RotationKind::Opk,
            photo_sigma: None,
            residual_frame: colinear_photogrammetry::adjust::ResidualFrame::Measured,
            crs: None,
        };
        let comment = format!(
            "{name}: {}\nConverted from testdata/reference/cases/{name}.json (see testdata/SOURCES.md);\n\
             the published results are in that file's `expected`.",
            c["title"].as_str().unwrap_or("a DBAT/PhotoModeler reference case")
        );
        let (toml, csv) = project_texts(&block, &settings, "observations.csv", &comment).unwrap();
        let dir = root.join(name);
        if update {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(dir.join("project.toml"), &toml).unwrap();
            std::fs::write(dir.join("observations.csv"), &csv).unwrap();
        }
        for (file, want) in [("project.toml", &toml), ("observations.csv", &csv)] {
            let got = std::fs::read_to_string(dir.join(file)).unwrap_or_default();
            assert!(
                &got == want,
                "{name}/{file} differs from the conversion (UPDATE_SNAPSHOTS=1 to rewrite)"
            );
        }
        let from_file = adjust(
            &read_project(&dir.join("project.toml")).unwrap().block,
            &AdjustmentSettings::default(),
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        let direct = adjust(&block, &AdjustmentSettings::default()).unwrap();
        assert!(from_file.converged(), "{name}");
        let (a, b) = (from_file.summary.sigma0.unwrap(), direct.summary.sigma0.unwrap());
        assert!(
            (a - b).abs() <= 1e-9 * b,
            "{name}: sigma0 {a} from the file, {b} from the case"
        );
        for (p, q) in from_file.photos.iter().zip(&direct.photos) {
            assert!(
                (p.centre_in_object - q.centre_in_object).norm() < 1e-6,
                "{name} photo {}",
                p.id
            );
        }
        for (p, q) in from_file.points.iter().zip(&direct.points) {
            assert!(
                (p.point_in_object - q.point_in_object).norm() < 1e-6,
                "{name} point {}",
                p.id
            );
        }
    }
}

/// The block of a cam case from the *raw* pixels (`u_px`, `v_px`) with
/// PhotoModeler's lens distortion held fixed, instead of the coordinates the
/// case has already corrected.
fn raw_block_of(c: &Value) -> ImageBlock {
    let corrected = block_of(c);
    let cam = &c["camera"];
    let (ps, xp, yp) = (
        f(&cam["pixel_size_mm"]),
        f(&cam["xp_mm_from_topleft"]),
        f(&cam["yp_mm_from_topleft"]),
    );
    let mut b = ImageBlock::new();
    let mut camera = corrected.cameras()[0].clone();
    let mut io = *camera.interior().unwrap();
    io.distortion = colinear_geometry::BrownDistortion::brown([
        f(&cam["K1"]),
        f(&cam["K2"]),
        f(&cam["K3"]),
        f(&cam["P1"]),
        f(&cam["P2"]),
    ]);
    camera.model = io.into();
    b.add_camera(camera).unwrap();
    for p in corrected.photos() {
        b.add_photo(p.clone()).unwrap();
    }
    for p in corrected.points() {
        b.add_point(p.clone()).unwrap();
    }
    for (o, raw) in corrected
        .observations()
        .iter()
        .zip(c["observations"].as_array().unwrap())
    {
        let mut o = o.clone();
        // PhotoModeler's image frame: x = u·ps − xp, y = yp − v·ps (y up).
        o.xy_in_photo = Vector2::new(f(&raw["u_px"]) * ps - xp, yp - f(&raw["v_px"]) * ps);
        b.add_observation(o).unwrap();
    }
    b
}

/// #16 item 1: DBAT and PhotoModeler form the residual on the corrected
/// coordinates. From the raw pixels with their lens distortion fixed,
/// `residual_frame = corrected` is the same adjustment as the case's own
/// pre-corrected coordinates (σ0 to 2e-8: those are rounded to 1e-9 mm) and
/// matches DBAT; the measured
/// frame is a different (rigorous) adjustment, and says so in σ0.
#[test]
fn the_corrected_residual_frame_reproduces_dbat_from_raw_pixels() {
    use colinear_photogrammetry::adjust::ResidualFrame;
    for name in ["dbat_cam_c1_fixed_cp.json", "dbat_cam_c2_weighted_cp.json"] {
        let c = case(name);
        let reference = run(&c);
        let raw = raw_block_of(&c);
        let corrected = adjust(
            &raw,
            &AdjustmentSettings {
                residual_frame: ResidualFrame::Corrected,
                ..AdjustmentSettings::default()
            },
        )
        .unwrap();
        let (s_ref, s_cor) = (reference.summary.sigma0.unwrap(), corrected.summary.sigma0.unwrap());
        assert!(
            (s_cor - s_ref).abs() <= 2e-8 * s_ref,
            "{name}: corrected {s_cor} against {s_ref}"
        );
        compare_statistics(
            &c,
            &corrected,
            "sigma0_dbat",
            f(&c["tolerances"]["vs_dbat"]["sigma0_rel"]),
        );
        compare_images(&c, &corrected, "dbat", &c["tolerances"]["vs_dbat"]);
        let measured = adjust(&raw, &AdjustmentSettings::default()).unwrap();
        let s_meas = measured.summary.sigma0.unwrap();
        assert!(
            (s_meas - s_ref).abs() > 1e-7 * s_ref,
            "{name}: the frames differ with distortion"
        );
        eprintln!(
            "{name}: sigma0 corrected frame {s_cor:.7}, measured frame {s_meas:.7}, DBAT {}",
            c["expected"]["statistics"]["sigma0_dbat"]
        );
    }
}

/// One of DBAT's self-calibration reports of its cam network
/// (`testdata/reference/dbat_reports`, backward lens model `model`).
struct DbatReport {
    path: PathBuf,
    text: String,
}

impl DbatReport {
    fn read(model: u32) -> Self {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!(
            "../../testdata/reference/dbat_reports/camcal-dbatreport-model{model}.txt"
        ));
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (testdata/reference, see its SOURCES.md)", path.display()));
        DbatReport { path, text }
    }

    /// The first number after `label` on its line (`Sigma0:`, `Redundancy`).
    fn number(&self, label: &str) -> f64 {
        self.text
            .lines()
            .find_map(|l| l.trim().strip_prefix(label))
            .and_then(|rest| rest.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{}: no {label}", self.path.display()))
    }

    /// The value and deviation of the camera parameter headed `label`
    /// (`Camera Constant`, `px - principal point x`, `K1 - radial
    /// distortion 1`, ...): the `Value:` and `Deviation:` lines under it.
    fn parameter(&self, label: &str) -> (f64, f64) {
        let lines: Vec<&str> = self.text.lines().map(str::trim).collect();
        let start = lines.iter().position(|l| l.starts_with("Cameras:")).unwrap_or(0);
        let at = (start..lines.len())
            .find(|&i| lines[i].starts_with(label))
            .unwrap_or_else(|| panic!("{}: no {label}", self.path.display()));
        let field = |name: &str| -> f64 {
            lines[at + 1..at + 3]
                .iter()
                .find_map(|l| l.strip_prefix(name))
                .and_then(|rest| rest.split_whitespace().next())
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("{}: {label} has no {name}", self.path.display()))
        };
        (field("Value:"), field("Deviation:"))
    }
}

/// The cam network from the raw pixels in DBAT's millimetres (its pixel is
/// square, of its format height over the image height, 5.43764 mm /
/// 1704 px, not PhotoModeler's 0.0031924 mm), σ 0.1 px, with the camera
/// parameters `estimate` unknown; and (xp, yp), PhotoModeler's principal
/// point from the top-left corner, which the block's photo coordinates are
/// reduced to.
fn dbat_self_calibration_block(estimate: &[&str]) -> (ImageBlock, f64, f64) {
    use colinear_photogrammetry::ObservationPrecision;
    let c = case("dbat_cam_c1_fixed_cp.json");
    let raw = raw_block_of(&c);
    let cam = &c["camera"];
    let (ps, xp, yp) = (
        f(&cam["pixel_size_mm"]),
        f(&cam["xp_mm_from_topleft"]),
        f(&cam["yp_mm_from_topleft"]),
    );
    let dbat_ps = 5.43764 / 1704.0;
    let mut b = ImageBlock::new();
    let mut camera = raw.cameras()[0].clone();
    camera.treatment = CAMERA_PARAMETERS
        .iter()
        .map(|n| {
            if estimate.contains(n) {
                Treatment::Free
            } else {
                Treatment::Fixed
            }
        })
        .collect();
    b.add_camera(camera).unwrap();
    for p in raw.photos() {
        b.add_photo(p.clone()).unwrap();
    }
    for p in raw.points() {
        b.add_point(p.clone()).unwrap();
    }
    for o in raw.observations() {
        let mut o = o.clone();
        // Back to pixels, then to DBAT's millimetres (sigma 0.1 px).
        let (u, v) = ((o.xy_in_photo.x + xp) / ps, (yp - o.xy_in_photo.y) / ps);
        o.xy_in_photo = Vector2::new(u * dbat_ps - xp, yp - v * dbat_ps);
        o.precision = ObservationPrecision::Sigma(0.1 * dbat_ps);
        b.add_observation(o).unwrap();
    }
    (b, xp, yp)
}

/// Asserts that the adjusted camera reproduces a DBAT report: σ0 to the
/// digits it prints, the redundancy, and each parameter within 0.05 of
/// its deviation, with the deviation to 1 %. DBAT's px, py are from the
/// top-left corner, y down; colinear's x0, y0 from (xp, yp), y up.
fn assert_reproduces(a: &Adjustment, report: &DbatReport, xp: f64, yp: f64, labels: &[(&str, &str)]) {
    let name = report.path.file_name().unwrap().to_string_lossy().to_string();
    assert_eq!(a.summary.redundancy as f64, report.number("Redundancy"), "{name}");
    let s0 = a.summary.sigma0.unwrap();
    let published = report.number("Sigma0:");
    eprintln!("{name}: σ0 {s0:.7} against DBAT's {published}");
    // Printed to 6 significant digits: within half a unit of the last.
    let half_unit = 0.5 * 10f64.powf(published.abs().log10().floor() - 5.0);
    assert!(
        (s0 - published).abs() <= half_unit,
        "{name}: σ0 {s0} against DBAT's {published}"
    );
    let cam = &a.cameras[0];
    for (name_here, label) in labels {
        let i = CAMERA_PARAMETERS.iter().position(|n| n == name_here).unwrap();
        let (mut value, deviation) = report.parameter(label);
        value = match *name_here {
            "x0" => value - xp,
            "y0" => yp - value,
            _ => value,
        };
        let sd = cam.covariance[(i, i)].sqrt();
        assert!(
            (cam.values[i] - value).abs() < 0.05 * deviation,
            "{name} {name_here}: {} against DBAT's {value}",
            cam.values[i]
        );
        assert!(
            (sd / deviation - 1.0).abs() < 0.01,
            "{name} {name_here}: σ {sd} against DBAT's {deviation}"
        );
    }
}

/// The adjustment in the corrected frame, as DBAT forms its residuals.
fn corrected_frame(b: &ImageBlock) -> Adjustment {
    adjust(
        b,
        &AdjustmentSettings {
            residual_frame: colinear_photogrammetry::adjust::ResidualFrame::Corrected,
            ..AdjustmentSettings::default()
        },
    )
    .unwrap()
}

/// DBAT's report headings of the photogrammetric camera's parameters.
const DBAT_LABELS: [(&str, &str); 9] = [
    ("c", "Camera Constant"),
    ("x0", "px - principal point x"),
    ("y0", "py - principal point y"),
    ("k1", "K1 - radial distortion 1"),
    ("k2", "K2 - radial distortion 2"),
    ("k3", "K3 - radial distortion 3"),
    ("p1", "P1 - decentering distortion 1"),
    ("p2", "P2 - decentering distortion 2"),
    ("aspect", "as - off-unit aspect parameter"),
];

/// #16: DBAT's self-calibration of the cam network
/// (`camcal-dbatreport-model1.txt`, PhotoModeler's lens model, backward
/// model 1: c, px, py, K1..K3, P1, P2 estimated, 4 fixed control,
/// r = 3726). DBAT forms the residual on the corrected coordinates:
/// `residual_frame = corrected` from the raw pixels reproduces its σ0
/// 1.68901 and every parameter. With PhotoModeler's pixel (0.0031924 mm)
/// instead of DBAT's the focal length scales by their ratio (3σ) and σ0
/// stays. The measured frame, the rigorous one, gives σ0 1.62587: the
/// other optimum the issue found.
#[test]
fn the_corrected_frame_reproduces_dbat_s_self_calibration() {
    use colinear_photogrammetry::adjust::ResidualFrame;
    let (b, xp, yp) = dbat_self_calibration_block(&CAMERA_PARAMETERS[..8]);
    let settings = |frame| AdjustmentSettings {
        residual_frame: frame,
        ..AdjustmentSettings::default()
    };
    let a = adjust(&b, &settings(ResidualFrame::Corrected)).unwrap();
    assert_eq!(a.summary.redundancy, 3726);
    assert_reproduces(&a, &DbatReport::read(1), xp, yp, &DBAT_LABELS[..8]);
    let m = adjust(&b, &settings(ResidualFrame::Measured)).unwrap();
    let s0 = m.summary.sigma0.unwrap();
    assert!((s0 - 1.62587).abs() < 1e-4, "measured frame σ0 {s0}");
}

/// #16 item 1: DBAT's backward model 3 (`camcal-dbatreport-model3.txt`):
/// the aspect scales the reduced x before the lens correction, as
/// colinear's `aspect` does; c, px, py, as, K1..K3, P1, P2 estimated,
/// r = 3725, σ0 1.6148. Its model 5 applies the aspect to x before the
/// principal point is subtracted, `(1 + as) x − px`: the same camera with
/// px scaled by `1 + as`, so the same σ0 and every other value
/// (`camcal-dbatreport-model5.txt`).
#[test]
fn the_aspect_reproduces_dbat_s_model_3_and_model_5() {
    let mut estimate = CAMERA_PARAMETERS[..8].to_vec();
    estimate.push("aspect");
    let (b, xp, yp) = dbat_self_calibration_block(&estimate);
    let a = corrected_frame(&b);
    assert_reproduces(&a, &DbatReport::read(3), xp, yp, &DBAT_LABELS);
    let five = DbatReport::read(5);
    assert_eq!(five.number("Sigma0:"), DbatReport::read(3).number("Sigma0:"));
    let cam = &a.cameras[0];
    let (px5, _) = five.parameter("px - principal point x");
    let px = (cam.values[1] + xp) * (1.0 + cam.values[10]);
    assert!((px - px5).abs() < 5e-6, "model 5's px {px5} against (1 + as) px = {px}");
    let (as5, _) = five.parameter("as - off-unit aspect parameter");
    assert!((cam.values[10] - as5).abs() < 0.05 * 2.08e-5, "{}", cam.values[10]);
}

/// #16 item 4: Fraser's b1 and DBAT's aspect both stretch x; estimated
/// together on the cam network they correlate at −0.999, and the findings
/// say so by their names. (b1 alone gives σ0 1.61219: DBAT's model 4, the
/// affinity applied after the lens correction, is another camera, σ0
/// 1.61247.)
#[test]
fn b1_and_the_aspect_together_are_named_as_hardly_separable() {
    let mut estimate = CAMERA_PARAMETERS[..8].to_vec();
    estimate.extend(["b1", "aspect"]);
    let (b, _, _) = dbat_self_calibration_block(&estimate);
    let a = corrected_frame(&b);
    let said: Vec<String> = a.check.findings.iter().map(|f| f.to_string()).collect();
    assert!(
        said.iter()
            .any(|f| f.starts_with("camera cam b1 and aspect correlate at -0.99")),
        "{said:#?}"
    );
}
