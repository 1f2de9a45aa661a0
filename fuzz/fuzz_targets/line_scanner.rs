#![no_main]
//! A line scanner project (its camera's CCD lines and pixels), a trajectory
//! and a line observation table on arbitrary text: an error or a value,
//! never a panic or an allocation sized by the text (#29: `pixels =
//! 4611686018427387904` panicked with "capacity overflow").
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let path = std::path::Path::new("/nonexistent/fuzz.toml");
        let _ = colinear_formats::project::parse_any_project(text, path);
        let settings = colinear_formats::ProjectSettings {
            angle_unit: colinear_geometry::AngleUnit::Deg,
            rotation: colinear_geometry::RotationKind::Opk,
            photo_sigma: None,
            residual_frame: colinear_photogrammetry::adjust::ResidualFrame::Measured,
            crs: None,
        };
        let _ = colinear_formats::line_scanner_csv::parse_trajectory_csv(text, path, &settings);
        let _ = colinear_formats::line_scanner_csv::parse_line_observations_csv(text, path);
    }
});
