#![no_main]
//! The project reader on arbitrary TOML text: an error or a project, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = colinear_formats::project::parse_project(text, std::path::Path::new("/nonexistent/fuzz.toml"));
    }
});
