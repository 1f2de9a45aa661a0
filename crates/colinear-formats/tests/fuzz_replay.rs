//! Replays the fuzzers' seeds and every finding kept in
//! `fuzz/regressions/<target>/` through the same entry points as the fuzz
//! targets (`fuzz/fuzz_targets/`): CI runs what fuzzing found, for good.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

fn inputs(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz");
    let mut out = Vec::new();
    for dir in ["seeds", "regressions"] {
        let Ok(rd) = std::fs::read_dir(root.join(dir).join(target)) else {
            continue;
        };
        for e in rd.flatten() {
            out.push((e.path(), std::fs::read(e.path()).unwrap()));
        }
    }
    out
}

#[test]
fn project_readers_never_panic_on_replayed_inputs() {
    for target in ["project_toml", "project_json"] {
        let ext = if target == "project_toml" { "toml" } else { "json" };
        for (_, data) in inputs(target) {
            if let Ok(text) = std::str::from_utf8(&data) {
                let _ = colinear_formats::project::parse_project(text, Path::new(&format!("/nonexistent/fuzz.{ext}")));
            }
        }
    }
}

/// #29: a line scanner camera's `pixels` (4611686018427387904 panicked with
/// "capacity overflow", 1e9 asked for 16 GB) and the trajectory and line
/// observation readers.
#[test]
fn line_scanner_readers_never_panic_or_allocate_by_the_text() {
    let settings = colinear_formats::ProjectSettings {
        angle_unit: colinear_geometry::AngleUnit::Deg,
        rotation: colinear_geometry::RotationKind::Opk,
        photo_sigma: None,
        residual_frame: colinear_photogrammetry::adjust::ResidualFrame::Measured,
        crs: None,
    };
    let mut refused = 0;
    for (path, data) in inputs("line_scanner") {
        let Ok(text) = std::str::from_utf8(&data) else { continue };
        let p = Path::new("/nonexistent/fuzz.toml");
        let started = std::time::Instant::now();
        if let Err(e) = colinear_formats::project::parse_any_project(text, p) {
            if e.to_string().contains("at most 1,000,000 pixels") {
                refused += 1;
            }
        }
        let _ = colinear_formats::line_scanner_csv::parse_trajectory_csv(text, p, &settings);
        let _ = colinear_formats::line_scanner_csv::parse_line_observations_csv(text, p);
        assert!(started.elapsed().as_secs() < 5, "{}", path.display());
    }
    assert!(refused >= 2, "the two pixel findings are refused by name");
}

#[test]
fn csv_and_grid_readers_never_panic_on_replayed_inputs() {
    for (_, data) in inputs("csv_inputs") {
        if let Ok(text) = std::str::from_utf8(&data) {
            let _ = colinear_formats::points_csv::parse_points_csv(text, Path::new("f.csv"));
            let _ = colinear_formats::observations_csv::parse_observations_csv(text, Path::new("f.csv"));
        }
    }
    for (_, data) in inputs("esri_grid") {
        if let Ok(text) = std::str::from_utf8(&data) {
            if let Ok(g) = colinear_formats::esri_grid::parse_esri_grid(text, Path::new("f.asc")) {
                let _ = g.height(g.x_ll, g.y_ll);
            }
        }
    }
}

#[test]
fn adjustment_never_panics_on_replayed_inputs() {
    let mut adjusted = 0;
    for (path, data) in inputs("adjust") {
        let Ok(text) = std::str::from_utf8(&data) else { continue };
        let Ok(p) = colinear_formats::project::parse_project(text, Path::new("/nonexistent/fuzz.toml")) else {
            continue;
        };
        let Ok(rotation) = p.settings.rotation.try_into() else {
            continue;
        };
        let settings = colinear_photogrammetry::adjust::AdjustmentSettings {
            rotation,
            photo_sigma: p.settings.photo_sigma,
            options: colinear_lsq::Options {
                max_iterations: 10,
                ..Default::default()
            },
            ..Default::default()
        };
        if let Ok(a) = colinear_photogrammetry::adjust::adjust(&p.block, &settings) {
            if a.converged() {
                assert!(a.summary.vtpv.is_finite(), "{}", path.display());
            }
            adjusted += 1;
        }
    }
    assert!(adjusted >= 1, "the seed pair adjusts");
}

#[test]
fn bal_reader_and_adjustment_never_panic_on_replayed_inputs() {
    use colinear_lsq::LinearSolver;
    use colinear_photogrammetry::bal::{adjust_bal, bal_options, BehindCamera};
    let cases = inputs("bal");
    assert!(cases.len() >= 3, "the bal seeds are missing");
    for (path, data) in cases {
        let Ok(p) = colinear_formats::bal::parse_bal_bytes(data.clone(), &path) else {
            continue;
        };
        if p.cameras.len() > 8 || p.points.len() > 64 || p.observations.len() > 256 {
            continue;
        }
        for solver in [
            LinearSolver::DenseSchur,
            LinearSolver::SparseSchur,
            LinearSolver::Iterative,
        ] {
            for behind in [BehindCamera::Keep, BehindCamera::Drop] {
                if let Ok(sol) = adjust_bal(&p.cameras, &p.points, &p.observations, behind, &bal_options(5, solver)) {
                    assert!(sol.summary.vtpv.is_finite(), "{}", path.display());
                }
            }
        }
    }
}
