//! `colinear adjust` and `colinear check`.

use crate::{exit, summary, Failure, Solver};
use colinear_formats::results::{check_model, results_model, Layout};
use colinear_formats::results_tables::{table_paths, write_result_tables};
use colinear_formats::{read_any_project, write_atomic, AnyProject, Project};
use colinear_lsq::{LinearSolver, Options, Verdict};
use colinear_photogrammetry::adjust::{
    adjust as run_adjustment, check_with_rank, AdjustError, AdjustedRotation, AdjustmentSettings,
};
use std::path::PathBuf;

pub struct AdjustArgs {
    pub project: PathBuf,
    pub output: Option<PathBuf>,
    pub json: bool,
    pub quiet: bool,
    pub max_iterations: usize,
    pub time_limit: Option<f64>,
    pub solver: Solver,
    pub show_config: bool,
    pub full_covariance: bool,
    /// None: no report; Some(None): the default path; Some(Some(p)): p.
    pub report: Option<Option<PathBuf>>,
    /// Print the seconds spent per phase.
    pub timings: bool,
    /// Where the per-entity results go.
    pub tables: crate::Tables,
}

/// Above this many observations `--tables auto` writes Parquet tables.
pub const INLINE_LIMIT: usize = 20_000;

/// The project's rotation as the adjustment estimates it; angle_axis (which
/// `colinear project` takes) is not solvable, as the check used to say.
fn adjusted_rotation(project: &Project, path: &std::path::Path) -> Result<AdjustedRotation, Failure> {
    AdjustedRotation::try_from(project.settings.rotation).map_err(|e| Failure {
        status: exit::NOT_SOLVABLE,
        message: format!("{}: not solvable: {e}", path.display()),
    })
}

fn settings(project: &Project, args: &AdjustArgs) -> Result<AdjustmentSettings, Failure> {
    Ok(AdjustmentSettings {
        rotation: adjusted_rotation(project, &args.project)?,
        photo_sigma: project.settings.photo_sigma,
        residual_frame: project.settings.residual_frame,
        options: Options {
            max_iterations: args.max_iterations,
            time_limit: args
                .time_limit
                .filter(|t| t.is_finite() && *t >= 0.0)
                .map(std::time::Duration::from_secs_f64),
            linear_solver: LinearSolver::from(args.solver),
            ..Options::default()
        },
        full_covariance: args.full_covariance,
        ..AdjustmentSettings::default()
    })
}

/// NAME.toml → NAME.SUFFIX beside it.
pub(crate) fn with_suffix(project: &std::path::Path, suffix: &str) -> PathBuf {
    let stem = project
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "project".into());
    project.with_file_name(format!("{stem}.{suffix}"))
}

/// NAME.toml → NAME.results.json beside it.
pub(crate) fn default_output(project: &std::path::Path) -> PathBuf {
    with_suffix(project, "results.json")
}

/// The report beside saved results: NAME.report.html for
/// NAME.results.json (as `adjust` names it), else RESULTS with `.html`.
fn default_report(results: &std::path::Path) -> PathBuf {
    let name = results
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    match name.strip_suffix(".results.json") {
        Some(stem) => results.with_file_name(format!("{stem}.report.html")),
        None => results.with_extension("html"),
    }
}

/// What the first bytes of a file colinear wrote hold.
const REPORT_MARK: &str = "<title>colinear: ";
const RESULTS_MARK: &str = "\"schema\": \"colinear.results/";

/// A file at a default path (one the user did not name) is replaced only
/// if it is missing or colinear wrote it; anything else is refused, never
/// overwritten silently.
fn replaceable(path: &std::path::Path, mark: &str) -> Result<(), Failure> {
    use std::io::Read;
    let Ok(f) = std::fs::File::open(path) else {
        return Ok(());
    };
    let mut head = Vec::new();
    let _ = f.take(4096).read_to_end(&mut head);
    if String::from_utf8_lossy(&head).contains(mark) {
        return Ok(());
    }
    Err(Failure::input(format!(
        "{}: exists and was not written by colinear; not overwritten (name the output file, or move this one)",
        path.display()
    )))
}

/// `colinear report RESULTS.json`: the HTML report from saved results.
pub fn report(results: PathBuf, output: Option<PathBuf>) -> Result<(), Failure> {
    let text = std::fs::read_to_string(&results).map_err(|e| Failure::input(format!("{}: {e}", results.display())))?;
    let json = colinear_results::Results::from_json(&text).map_err(|e| match e {
        colinear_results::ReadError::Json(e) => Failure::input(format!("{}:{}: {e}", results.display(), e.line())),
        colinear_results::ReadError::Schema { found: None } => Failure::input(format!(
            "{}: not a colinear results file (no schema {})",
            results.display(),
            colinear_results::SCHEMA
        )),
        e => Failure::input(format!("{}: {e}", results.display())),
    })?;
    let out = match output {
        Some(p) => p,
        None => {
            let p = default_report(&results);
            replaceable(&p, REPORT_MARK)?;
            p
        }
    };
    let title = results
        .file_name()
        .map(|n| n.to_string_lossy().replace(".results.json", ".toml"))
        .unwrap_or_default();
    write_atomic(&out, colinear_report::html_report(&json, &title).as_bytes()).map_err(Failure::input)?;
    outln!("report written to {}", out.display());
    Ok(())
}

/// Writes the HTML report of `results` where `--report` asks (beside the
/// project by default); its path, if written.
pub(crate) fn write_report(args: &AdjustArgs, results: &colinear_results::Results) -> Result<Option<PathBuf>, Failure> {
    let Some(path) = args
        .report
        .clone()
        .map(|p| p.unwrap_or_else(|| with_suffix(&args.project, "report.html")))
    else {
        return Ok(None);
    };
    let title = args
        .project
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    write_atomic(&path, colinear_report::html_report(results, &title).as_bytes()).map_err(Failure::input)?;
    Ok(Some(path))
}

/// The engine's part of `--timings`: analysis, linearise, …, statistics.
pub(crate) fn engine_timings(e: &colinear_lsq::Timings) -> String {
    format!(
        "analysis {:.3}, linearise {:.3}, Schur {:.3}, reduced solve {:.3}, back-substitution {:.3}, trials {:.3}, statistics {:.3}",
        e.analysis, e.linearize, e.schur, e.solve, e.back_substitute, e.trial, e.covariance
    )
}

/// The failure of a run that did not converge (its results are written).
pub(crate) fn not_converged(summary: &colinear_lsq::Summary, out: &std::path::Path) -> Failure {
    Failure {
        status: exit::NOT_CONVERGED,
        message: format!(
            "not converged after {} iterations ({}); history in {}",
            summary.iterations.len(),
            summary.termination.name(),
            out.display()
        ),
    }
}

pub(crate) fn first_error(report: &colinear_photogrammetry::adjust::CheckReport) -> String {
    report.errors_in_words()
}

/// The project in the local frame of its `crs` (docs/formats.md), or as
/// read when it names none.
pub fn in_local_frame(project: Project) -> Result<Project, Failure> {
    let local = colinear_formats::crs::local_project(&project)
        .map_err(|e| Failure::input(format!("{}: {e}", project.path.display())))?;
    Ok(local.unwrap_or(project))
}

pub fn check(path: PathBuf, json: bool) -> Result<(), Failure> {
    let project = match read_any_project(&path, &|_| ()).map_err(Failure::input)? {
        AnyProject::Frames(p) => *p,
        AnyProject::LineScanner(p) => return crate::line_scanner::check(&p, json),
    };
    let project = in_local_frame(project)?;
    let st = AdjustmentSettings {
        rotation: adjusted_rotation(&project, &path)?,
        photo_sigma: project.settings.photo_sigma,
        residual_frame: project.settings.residual_frame,
        ..AdjustmentSettings::default()
    };
    let report = check_with_rank(&project.block, &st).map_err(Failure::input)?;
    if json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&check_model(&report)).map_err(|e| Failure::input(format!("check: {e}")))?
        );
    } else {
        out!("{}", summary::check_text(&report));
    }
    if report.verdict == Verdict::NotSolvable {
        return Err(Failure {
            status: exit::NOT_SOLVABLE,
            message: format!("not solvable: {}", first_error(&report)),
        });
    }
    Ok(())
}

pub fn adjust(args: AdjustArgs) -> Result<(), Failure> {
    adjusted(args).map(|_| ())
}

/// [`adjust`], returning the project and its adjustment (`None` with
/// `--show-config`).
pub fn adjusted(args: AdjustArgs) -> Result<Option<(Project, colinear_photogrammetry::adjust::Adjustment)>, Failure> {
    let started = std::time::Instant::now();
    // Refused before the work, not after it.
    if args.output.is_none() && !args.show_config {
        replaceable(&default_output(&args.project), RESULTS_MARK)?;
    }
    if let (Some(None), false) = (&args.report, args.show_config) {
        replaceable(&with_suffix(&args.project, "report.html"), REPORT_MARK)?;
    }
    // Progress on long runs, only where a person watches (stderr a terminal).
    let watched = crate::progress::wanted(args.quiet || args.json);
    if watched {
        errln!("reading {} …", args.project.display());
    }
    let project = if watched {
        let bar = crate::progress::phases(started);
        read_any_project(&args.project, &|f| (bar.0)("reading", f))
    } else {
        read_any_project(&args.project, &|_| ())
    }
    .map_err(Failure::input)?;
    let project = match project {
        AnyProject::Frames(p) => *p,
        AnyProject::LineScanner(p) => {
            crate::line_scanner::adjust(p, &args, started)?;
            return Ok(None);
        }
    };
    let read_s = started.elapsed().as_secs_f64();
    if watched {
        let b = &project.block;
        errln!(
            "read {} photos, {} points, {} observations in {read_s:.2} s",
            b.photos().len(),
            b.points().len(),
            b.observations().len()
        );
    }
    let mut st = settings(&project, &args)?;
    if watched {
        st.options.progress = Some(crate::progress::iterations(started));
        st.options.phase = Some(crate::progress::phases(started));
    }
    if args.show_config {
        outln!("{}", summary::config_text(&project, &st));
        return Ok(None);
    }
    let project = in_local_frame(project)?;
    let mut adjustment = match run_adjustment(&project.block, &st) {
        Ok(a) => a,
        Err(AdjustError::NotSolvable(report)) => {
            if !args.quiet && !args.json {
                out!("{}", summary::check_text(&report));
            }
            return Err(Failure {
                status: exit::NOT_SOLVABLE,
                message: format!("not solvable: {}", first_error(&report)),
            });
        }
        Err(AdjustError::Engine(e)) => {
            return Err(Failure {
                status: exit::NOT_CONVERGED,
                message: e.to_string(),
            })
        }
        Err(e @ AdjustError::NoApproximation { .. }) => {
            return Err(Failure {
                status: exit::NOT_SOLVABLE,
                message: format!("not solvable: {e}"),
            })
        }
        Err(e) => return Err(Failure::input(e)),
    };
    // A run that did not converge has no values to report; where PROJ
    // refuses its last iterate, that is said, not made the failure.
    if let Err(e) = colinear_formats::crs::adjustment_in_crs(&project, &mut adjustment) {
        let e = format!("{}: {e}", project.path.display());
        if adjustment.converged() {
            return Err(Failure::input(e));
        }
        errln!("warning: the last iterate is not carried into the CRS (it stays in the local frame): {e}");
    }
    let t_write = std::time::Instant::now();
    let out = args.output.clone().unwrap_or_else(|| default_output(&args.project));
    let parquet = match args.tables {
        crate::Tables::Inline => false,
        crate::Tables::Parquet => true,
        crate::Tables::Auto => adjustment.observations.len() > INLINE_LIMIT,
    };
    let paths = table_paths(&out);
    let tables = parquet && adjustment.converged();
    let layout = if tables { Layout::Tables(&paths) } else { Layout::Inline };
    // The tables are written while the JSON is formed; the JSON, which
    // names them, is written once they are.
    let (written, (json, text)) = rayon::join(
        || {
            let t = std::time::Instant::now();
            let r = if tables {
                write_result_tables(&out, &adjustment, project.settings.angle_unit).map(|_| ())
            } else {
                Ok(())
            };
            (r, t.elapsed().as_secs_f64())
        },
        || {
            let json = results_model(&project, &adjustment, layout);
            let text = serde_json::to_string_pretty(&json).map(|mut t| {
                t.push('\n');
                t
            });
            (json, text)
        },
    );
    let tables_s = written.1;
    written.0.map_err(Failure::input)?;
    let text = text.map_err(|e| Failure::input(format!("{}: {e}", out.display())))?;
    write_atomic(&out, text.as_bytes()).map_err(Failure::input)?;
    let write_s = t_write.elapsed().as_secs_f64();
    let report_path = write_report(&args, &json)?;
    if args.timings {
        let t = &adjustment.timings;
        let e = &adjustment.summary.timings;
        errln!(
            "TIMINGS   read {read_s:.3} s, check {:.3} s, approximations {:.3} s, build {:.3} s, solve {:.3} s \
             ({}), assemble {:.3} s, results and report {write_s:.3} s (tables {tables_s:.3} s); total {:.3} s",
            t.check,
            t.approximations,
            t.build,
            t.solve,
            engine_timings(e),
            t.assemble,
            started.elapsed().as_secs_f64()
        );
    }
    if args.json {
        out!("{text}");
    } else if !args.quiet {
        out!("{}", summary::adjustment_text(&project, &adjustment));
        outln!("results written to {}", out.display());
        if let Layout::Tables(p) = layout {
            outln!(
                "tables written to {}, {}, {}",
                p[0].display(),
                p[1].display(),
                p[2].display()
            );
        }
        if let Some(rp) = &report_path {
            outln!("report written to {}", rp.display());
        }
    }
    if !adjustment.converged() {
        return Err(not_converged(&adjustment.summary, &out));
    }
    Ok(Some((project, adjustment)))
}
