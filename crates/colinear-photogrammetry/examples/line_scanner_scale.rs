//! Times the line scanner adjustment of a large simulated flight (run by
//! hand: `cargo run --release -p colinear-photogrammetry --example line_scanner_scale -- STRIPS SECONDS`).
use colinear_lsq::Options;
use colinear_photogrammetry::line_scanner::adjust_line_scanner;
use colinear_photogrammetry::line_scanner::synthetic::{line_scanner_flight, LineScannerConfig};

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let cfg = LineScannerConfig {
        strips: args.first().copied().unwrap_or(6.0) as usize,
        seconds: args.get(1).copied().unwrap_or(120.0),
        ..LineScannerConfig::default()
    };
    let t = std::time::Instant::now();
    let (block, _) = match line_scanner_flight(&cfg, 1) {
        Ok(b) => b,
        Err(e) => return eprintln!("{e}"),
    };
    let fixes: usize = block.strips.iter().map(|s| s.trajectory.fixes().len()).sum();
    println!(
        "{} strips, {} fixes, {} points, {} observations: simulated in {:.2} s",
        cfg.strips,
        fixes,
        block.points.len(),
        block.observations.len(),
        t.elapsed().as_secs_f64()
    );
    let t = std::time::Instant::now();
    match adjust_line_scanner(&block, &Options::default()) {
        Ok(a) => println!(
            "adjusted in {:.2} s: σ0 {:?}, {} iterations, solver {:?}",
            t.elapsed().as_secs_f64(),
            a.summary.sigma0,
            a.summary.iterations.len(),
            a.summary.linear_solver
        ),
        Err(e) => eprintln!("{e}"),
    }
}
