#![no_main]
//! The adjustment entry point on arbitrary (small) project files: a
//! result, or an error, never a panic, a hang or a NaN in a converged result.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() > 4096 {
        return;
    }
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(p) = colinear_formats::project::parse_project(text, std::path::Path::new("/nonexistent/fuzz.toml")) else { return };
    if p.block.observations().len() > 200 {
        return;
    }
    let Ok(rotation) = p.settings.rotation.try_into() else { return };
    let settings = colinear_photogrammetry::adjust::AdjustmentSettings {
        rotation,
        photo_sigma: p.settings.photo_sigma,
        options: colinear_lsq::Options { max_iterations: 10, ..Default::default() },
        ..Default::default()
    };
    if let Ok(a) = colinear_photogrammetry::adjust::adjust(&p.block, &settings) {
        if a.converged() {
            assert!(a.summary.vtpv.is_finite());
            for ph in &a.photos {
                assert!(ph.centre_in_object.iter().all(|v| v.is_finite()));
            }
        }
    }
});
