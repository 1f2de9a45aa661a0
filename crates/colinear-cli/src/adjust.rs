//! `colinear adjust` and `colinear check`.

use crate::{exit, summary, Failure, Solver};
use colinear_formats::results::{check_model, results_model, Layout};
use colinear_formats::results_tables::{table_paths, write_result_tables};
use colinear_formats::{read_any_project, recording, AnyProject, InputKind, Outputs, Project};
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
    /// Replace existing files colinear did not write.
    pub force: bool,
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

/// The most unknowns `--full-covariance` is offered for: u² entries, 25 M
/// doubles at this bound (200 MB in memory, several times that as JSON).
pub const FULL_COVARIANCE_MAX_UNKNOWNS: usize = 5_000;

/// `--full-covariance` given for a block it can be computed for, or refused
/// by name before any work (#29: a large block's run exited 0 without it).
/// It needs the dense reduced solve, which `--solver auto` then takes.
fn full_covariance_solver(project: &Project, args: &AdjustArgs) -> Result<LinearSolver, Failure> {
    let chosen = LinearSolver::from(args.solver);
    if !args.full_covariance {
        return Ok(chosen);
    }
    let b = &project.block;
    let unknowns = 6 * b.photos().len() + 3 * b.points().len();
    if unknowns > FULL_COVARIANCE_MAX_UNKNOWNS {
        return Err(Failure::input(format!(
            "{}: --full-covariance is offered up to {FULL_COVARIANCE_MAX_UNKNOWNS} unknowns, and this block has about \
             {unknowns} ({} photos, {} points): its u² entries would not fit a results file; every photo's and \
             point's covariance is in the results without it",
            args.project.display(),
            b.photos().len(),
            b.points().len()
        )));
    }
    match chosen {
        LinearSolver::Auto | LinearSolver::DenseSchur => Ok(LinearSolver::DenseSchur),
        LinearSolver::DenseNormal => Ok(LinearSolver::DenseNormal),
        other => Err(Failure::input(format!(
            "--full-covariance needs a dense solve (--solver auto, dense-schur or dense-normal), not {}",
            other.name()
        ))),
    }
}

fn settings(project: &Project, args: &AdjustArgs) -> Result<AdjustmentSettings, Failure> {
    let linear_solver = full_covariance_solver(project, args)?;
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
            linear_solver,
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

/// `colinear report RESULTS.json`: the HTML report from saved results.
pub fn report(results: PathBuf, output: Option<PathBuf>, force: bool) -> Result<(), Failure> {
    let (text, inputs) = recording(|| colinear_formats::read_input_text(&results, InputKind::Results));
    let text = text.map_err(Failure::input)?;
    let json = colinear_results::Results::from_json(&text).map_err(|e| match e {
        colinear_results::ReadError::Json(e) if !text.trim_start().starts_with('{') => Failure::input(format!(
            "{}: not a colinear results file (it is not JSON; `colinear adjust` writes NAME.results.json): {e}",
            results.display()
        )),
        colinear_results::ReadError::Json(e) => Failure::input(format!("{}:{}: {e}", results.display(), e.line())),
        colinear_results::ReadError::Schema { found: None } => Failure::input(format!(
            "{}: not a colinear results file (no schema {})",
            results.display(),
            colinear_results::SCHEMA
        )),
        e => Failure::input(format!("{}: {e}", results.display())),
    })?;
    let out = output.unwrap_or_else(|| default_report(&results));
    let outputs = Outputs::new(inputs, force);
    let title = results
        .file_name()
        .map(|n| n.to_string_lossy().replace(".results.json", ".toml"))
        .unwrap_or_default();
    outputs
        .write(&out, colinear_report::html_report(&json, &title).as_bytes())
        .map_err(Failure::input)?;
    outln!("report written to {}", out.display());
    Ok(())
}

/// Where `--report` asks for the HTML report (beside the project by
/// default), or `None` without one.
pub(crate) fn report_path(args: &AdjustArgs) -> Option<PathBuf> {
    args.report
        .clone()
        .map(|p| p.unwrap_or_else(|| with_suffix(&args.project, "report.html")))
}

/// Writes the HTML report of `results` where `--report` asks; its path, if
/// written.
pub(crate) fn write_report(
    args: &AdjustArgs,
    results: &colinear_results::Results,
    outputs: &Outputs,
) -> Result<Option<PathBuf>, Failure> {
    let Some(path) = report_path(args) else {
        return Ok(None);
    };
    let title = args
        .project
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    outputs
        .write(&path, colinear_report::html_report(results, &title).as_bytes())
        .map_err(Failure::input)?;
    Ok(Some(path))
}

/// The outputs of an `adjust` run that read `inputs`: the results file,
/// the report and (`parquet`) the tables, each claimed before any work.
pub(crate) fn claim_outputs(
    args: &AdjustArgs,
    inputs: Vec<colinear_formats::InputFile>,
    parquet: bool,
) -> Result<(Outputs, PathBuf), Failure> {
    let mut outputs = Outputs::new(inputs, args.force);
    // And whatever else the command read before (calibrate's marks).
    outputs.add_inputs(colinear_formats::recorded());
    let out = args.output.clone().unwrap_or_else(|| default_output(&args.project));
    outputs.claim(&out).map_err(Failure::input)?;
    if let Some(report) = report_path(args) {
        outputs.claim(&report).map_err(Failure::input)?;
    }
    if parquet {
        for p in table_paths(&out) {
            outputs.claim(&p).map_err(Failure::input)?;
        }
    }
    Ok((outputs, out))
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
    // Progress on long runs, only where a person watches (stderr a terminal).
    let watched = crate::progress::wanted(args.quiet || args.json);
    if watched {
        errln!("reading {} …", args.project.display());
    }
    let (project, inputs) = recording(|| {
        if watched {
            let bar = crate::progress::phases(started);
            read_any_project(&args.project, &|f| (bar.0)("reading", f))
        } else {
            read_any_project(&args.project, &|_| ())
        }
    });
    let project = match project.map_err(Failure::input)? {
        AnyProject::Frames(p) => *p,
        AnyProject::LineScanner(p) => {
            crate::line_scanner::adjust(p, &args, started, inputs)?;
            return Ok(None);
        }
    };
    let parquet = match args.tables {
        crate::Tables::Inline => false,
        crate::Tables::Parquet => true,
        crate::Tables::Auto => project.block.observations().len() > INLINE_LIMIT,
    };
    // Refused before the work, not after it.
    let (outputs, out) = if args.show_config {
        (Outputs::default(), PathBuf::new())
    } else {
        claim_outputs(&args, inputs, parquet)?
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
    let paths = table_paths(&out);
    let tables = parquet && adjustment.converged();
    let layout = if tables { Layout::Tables(&paths) } else { Layout::Inline };
    // The tables are written while the JSON is formed; the JSON, which
    // names them, is written once they are.
    let (written, (json, text)) = rayon::join(
        || {
            let t = std::time::Instant::now();
            let r = if tables {
                write_result_tables(&out, &adjustment, project.settings.angle_unit, &outputs).map(|_| ())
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
    outputs.write(&out, text.as_bytes()).map_err(Failure::input)?;
    let write_s = t_write.elapsed().as_secs_f64();
    let report_path = write_report(&args, &json, &outputs)?;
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
