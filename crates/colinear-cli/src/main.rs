//! The `colinear` binary: see the library's [`colinear_cli::run`].

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(colinear_cli::run(std::env::args().collect()))
}
