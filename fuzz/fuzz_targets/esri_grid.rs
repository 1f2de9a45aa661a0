#![no_main]
//! The ESRI ASCII grid reader, and height look-ups on what it accepts.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(g) = colinear_formats::esri_grid::parse_esri_grid(text, std::path::Path::new("fuzz.asc")) {
            for (x, y) in [(g.x_ll, g.y_ll), (g.x_ll + g.cell, g.y_ll + g.cell), (f64::NAN, 0.0), (1e300, -1e300)] {
                let _ = g.height(x, y);
            }
        }
    }
});
