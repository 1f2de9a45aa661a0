#![no_main]
//! The CSV readers (points, observations) on arbitrary text.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let p = std::path::Path::new("fuzz.csv");
        let _ = colinear_formats::points_csv::parse_points_csv(text, p);
        let _ = colinear_formats::observations_csv::parse_observations_csv(text, p);
    }
});
