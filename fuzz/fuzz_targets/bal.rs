#![no_main]
//! The BAL reader (plain and bzip2) and, on small problems it accepts, the
//! fixed-size bipartite bundle adjustment: a few iterations on whatever the
//! numbers are must end in a result or an error, never a panic or a hang.
use colinear_lsq::LinearSolver;
use colinear_photogrammetry::bal::{adjust_bal, bal_options, BehindCamera};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(p) = colinear_formats::bal::parse_bal_bytes(data.to_vec(), std::path::Path::new("fuzz.bal")) else {
        return;
    };
    if p.cameras.len() > 8 || p.points.len() > 64 || p.observations.len() > 256 {
        return;
    }
    let solver = match data.len() % 3 {
        0 => LinearSolver::DenseSchur,
        1 => LinearSolver::SparseSchur,
        _ => LinearSolver::Iterative,
    };
    let behind = if data.len() % 2 == 0 { BehindCamera::Keep } else { BehindCamera::Drop };
    if let Ok(sol) = adjust_bal(&p.cameras, &p.points, &p.observations, behind, &bal_options(5, solver)) {
        assert!(sol.summary.vtpv.is_finite(), "a result with a non-finite cost");
        assert!(sol.cameras.iter().flatten().chain(sol.points.iter().flatten()).all(|v| v.is_finite()));
    }
});
