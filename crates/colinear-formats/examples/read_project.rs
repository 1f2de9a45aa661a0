//! Reads and validates a project, and prints the time it took and what it
//! holds: the measurement behind `bench/reading.sh`.
//!
//! `cargo run --release -p colinear-formats --example read_project -- PROJECT.toml`

fn main() -> std::process::ExitCode {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: read_project PROJECT.toml");
        return std::process::ExitCode::from(2);
    };
    let t = std::time::Instant::now();
    match colinear_formats::read_project(std::path::Path::new(&path)) {
        Ok(p) => {
            let b = &p.block;
            println!(
                "read {} s: {} photos, {} points, {} observations",
                t.elapsed().as_secs_f64(),
                b.photos().len(),
                b.points().len(),
                b.observations().len()
            );
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::ExitCode::from(2)
        }
    }
}
