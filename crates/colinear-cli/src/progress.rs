//! Progress of a long run on a terminal (stderr only, and only when it is a
//! terminal: a pipe or a log file gets nothing): the reading of the project,
//! every iteration with vᵀPv, the largest correction and the time, and a bar
//! for the statistics phase.

use colinear_lsq::{Iteration, PhaseProgress, Progress};
use std::io::{IsTerminal, Write};
use std::sync::Arc;
use std::time::Instant;

/// Does a person watch stderr?
pub fn wanted(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal()
}

/// The iteration lines.
pub fn iterations(start: Instant) -> Progress {
    Progress(Arc::new(move |it: &Iteration| {
        errln!(
            "iteration {:>3}  vTPv {:>16.6}  largest correction {:>10.3e}  {:>7.2} s{}",
            it.iteration,
            it.vtpv,
            it.max_correction,
            start.elapsed().as_secs_f64(),
            if it.accepted { "" } else { "  (not applied)" }
        );
    }))
}

/// A bar for a long phase, redrawn in place: `statistics [#####-----] 50 %  1.2 s`.
pub fn phases(start: Instant) -> PhaseProgress {
    PhaseProgress(Arc::new(move |name: &str, fraction: f64| {
        let done = (fraction.clamp(0.0, 1.0) * 20.0).round() as usize;
        let mut err = std::io::stderr().lock();
        let _ = write!(
            err,
            "\r{name:<11} [{}{}] {:>3.0} %  {:>7.2} s",
            "#".repeat(done),
            "-".repeat(20 - done),
            100.0 * fraction.clamp(0.0, 1.0),
            start.elapsed().as_secs_f64()
        );
        if fraction >= 1.0 {
            let _ = writeln!(err);
        }
        let _ = err.flush();
    }))
}
