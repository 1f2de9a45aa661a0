//! The `colinear` binary: see the library's [`colinear_cli::run`].

/// mimalloc instead of the system allocator: a large block allocates
/// millions of small buffers (ids, rows, per-thread scratch), where glibc's
/// malloc and its page faults cost a tenth of the run (bench/block.sh).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(colinear_cli::run(std::env::args().collect()))
}
