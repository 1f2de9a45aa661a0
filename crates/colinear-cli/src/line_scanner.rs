//! `colinear check`, `adjust` and `project` on a line scanner project
//! (docs/line-scanner.md).

use crate::adjust::{claim_outputs, engine_timings, first_error, not_converged, write_report, AdjustArgs};
use crate::project::OutputFormat;
use crate::{exit, summary, Failure};
use colinear_formats::line_scanner_results::line_scanner_results_model;
use colinear_formats::{InputFile, LineScannerProject, Outputs};
use colinear_geometry::line_scanner::sightings;
use colinear_lsq::{LinearSolver, Options, Verdict};
use colinear_photogrammetry::line_scanner::{
    adjust_line_scanner, check_line_scanner, LineScannerAdjustError, LineScannerAdjustment,
};
use std::fmt::Write;
use std::path::PathBuf;

pub fn check(project: &LineScannerProject, json: bool) -> Result<(), Failure> {
    let report = check_line_scanner(&project.block);
    if json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&colinear_formats::results::check_model(&report))
                .map_err(|e| Failure::input(format!("check: {e}")))?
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

fn options(args: &AdjustArgs) -> Options {
    Options {
        max_iterations: args.max_iterations,
        time_limit: args
            .time_limit
            .filter(|t| t.is_finite() && *t >= 0.0)
            .map(std::time::Duration::from_secs_f64),
        linear_solver: LinearSolver::from(args.solver),
        ..Options::default()
    }
}

/// `colinear adjust` of a line scanner project: the results (every entity
/// inline; `--tables` and `--full-covariance` are frame options), the
/// report, the summary.
pub fn adjust(
    project: LineScannerProject,
    args: &AdjustArgs,
    started: std::time::Instant,
    inputs: Vec<InputFile>,
) -> Result<(), Failure> {
    let read_s = started.elapsed().as_secs_f64();
    if matches!(args.tables, crate::Tables::Parquet) {
        return Err(Failure::input(format!(
            "{}: --tables parquet is not offered for line scanner projects yet (their results are inline)",
            project.path.display()
        )));
    }
    if args.full_covariance {
        return Err(Failure::input(format!(
            "{}: --full-covariance is not offered for line scanner projects yet",
            project.path.display()
        )));
    }
    if args.show_config {
        let o = options(args);
        outln!(
            "project            {}\nkind               line scanner ({} strips, {} fixes)\nangle_unit         {}\nrotation           {}\nphoto_sigma        {}\nmax_iterations     {}\nlinear_solver      {}",
            project.path.display(),
            project.block.strips.len(),
            project.block.strips.iter().map(|s| s.trajectory.fixes().len()).sum::<usize>(),
            project.settings.angle_unit,
            project.settings.rotation,
            project.settings.photo_sigma.map(|s| s.to_string()).unwrap_or_else(|| "(per observation)".into()),
            o.max_iterations,
            o.linear_solver.name()
        );
        return Ok(());
    }
    // Refused before the work, not after it.
    let (outputs, out) = claim_outputs(args, inputs, false)?;
    let t_solve = std::time::Instant::now();
    let a = match adjust_line_scanner(&project.block, &options(args)) {
        Ok(a) => a,
        Err(LineScannerAdjustError::NotSolvable(report)) => {
            if !args.quiet && !args.json {
                out!("{}", summary::check_text(&report));
            }
            return Err(Failure {
                status: exit::NOT_SOLVABLE,
                message: format!("not solvable: {}", first_error(&report)),
            });
        }
        Err(e @ (LineScannerAdjustError::TiePoint { .. } | LineScannerAdjustError::RankDefect { .. })) => {
            return Err(Failure {
                status: exit::NOT_SOLVABLE,
                message: format!("{}: not solvable: {e}", project.path.display()),
            })
        }
        Err(LineScannerAdjustError::Engine(e)) => {
            return Err(Failure {
                status: exit::NOT_CONVERGED,
                message: format!("{}: {e}", project.path.display()),
            })
        }
        Err(e) => return Err(Failure::input(format!("{}: {e}", project.path.display()))),
    };
    let solve_s = t_solve.elapsed().as_secs_f64();
    let t_write = std::time::Instant::now();
    let json = line_scanner_results_model(&project, &a);
    let mut text = serde_json::to_string_pretty(&json).map_err(|e| Failure::input(format!("results: {e}")))?;
    text.push('\n');
    outputs.write(&out, text.as_bytes()).map_err(Failure::input)?;
    let report_path = write_report(args, &json, &outputs)?;
    if args.timings {
        errln!(
            "TIMINGS   read {read_s:.3} s, check, build and solve {solve_s:.3} s ({}), results and report {:.3} s; total {:.3} s",
            engine_timings(&a.summary.timings),
            t_write.elapsed().as_secs_f64(),
            started.elapsed().as_secs_f64()
        );
    }
    if args.json {
        out!("{text}");
    } else if !args.quiet {
        out!("{}", adjustment_text(&project, &a));
        outln!("results written to {}", out.display());
        if let Some(rp) = &report_path {
            outln!("report written to {}", rp.display());
        }
    }
    if !a.converged() {
        return Err(not_converged(&a.summary, &out));
    }
    Ok(())
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
    }
}

fn largest(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0f64, |m, x| m.max(x.abs()))
}

/// The summary `adjust` prints: check, iterations, σ0, per strip the
/// fixes' corrections and precision, the worst residuals, check points.
pub fn adjustment_text(project: &LineScannerProject, a: &LineScannerAdjustment) -> String {
    let unit = project.settings.angle_unit;
    let mut s = summary::check_text(&a.check);
    if !a.converged() {
        s.push_str(&summary::not_converged_text(&a.summary));
        return s;
    }
    s.push_str(&summary::solution_text(&a.summary, a.chi2.as_ref()));
    let _ = writeln!(
        s,
        "\nSTRIPS  (orientation fixes: RMS and largest correction, largest std; centre [m], attitude about the object axes [{}])",
        unit.name()
    );
    for (strip, fixes) in project.block.strips.iter().zip(&a.fixes) {
        let dc: Vec<f64> = fixes.iter().map(|f| f.centre_correction.norm()).collect();
        let da: Vec<f64> = fixes
            .iter()
            .map(|f| unit.from_rad(f.attitude_correction.norm()))
            .collect();
        let std: Vec<[f64; 6]> = fixes.iter().filter_map(|f| f.std()).collect();
        let _ = writeln!(
            s,
            "  {:<10} {:>5} fixes  centre {:.4} / {:.4}  attitude {:.6} / {:.6}  std centre {:.4} attitude {:.6}",
            strip.id,
            fixes.len(),
            rms(&dc),
            largest(dc.iter().copied()),
            rms(&da),
            largest(da.iter().copied()),
            largest(std.iter().flat_map(|v| v[..3].to_vec())),
            unit.from_rad(largest(std.iter().flat_map(|v| v[3..].to_vec())))
        );
    }
    let (alpha, critical) = a.snooping;
    let mut worst: Vec<(f64, usize)> = a
        .observations
        .iter()
        .enumerate()
        .filter_map(|(i, o)| {
            let w = largest(o.standardized.iter().flatten().copied());
            (w > 0.0).then_some((w, i))
        })
        .collect();
    worst.sort_by(|x, y| y.0.total_cmp(&x.0));
    let _ = writeln!(
        s,
        "\nDATA SNOOPING  (alpha {alpha}, critical |w| {critical:.2}; worst standardised residuals, vx along and vy across the line, photo units)"
    );
    let b = &project.block;
    for &(w, i) in worst.iter().take(5) {
        let (o, r) = (&b.observations[i], &a.observations[i]);
        let _ = writeln!(
            s,
            "  strip {:<6} line {:<9} point {:<10} t {:>10.4} vx {:>10.5} vy {:>10.5}  |w| {:>6.2} {}",
            b.strips[o.strip].id,
            b.camera.lines[o.line].name,
            o.point.as_str(),
            o.time,
            r.v.x,
            r.v.y,
            w,
            if r.flagged { "SUSPECT" } else { "" }
        );
    }
    let _ = writeln!(
        s,
        "  {} observation(s) flagged",
        a.observations.iter().filter(|o| o.flagged).count()
    );
    if let Some(r) = a.check_rmse {
        let _ = writeln!(s, "\nCHECK POINTS  RMSE X {:.4}  Y {:.4}  Z {:.4} [m]", r.x, r.y, r.z);
    }
    s
}

/// `colinear project` of a line scanner project: for every point with
/// coordinates, when and where each line of each strip sees it.
pub fn project(
    project: &LineScannerProject,
    output: Option<PathBuf>,
    format: OutputFormat,
    outputs: &Outputs,
) -> Result<(), Failure> {
    let b = &project.block;
    let mut rows = Vec::new();
    for p in &b.points {
        let Some(x) = p.point_in_object else { continue };
        for s in &b.strips {
            for line in &b.camera.lines {
                let seen = sightings(&b.camera, line, &s.trajectory, &x)
                    .map_err(|e| Failure::input(format!("{}: point {}: {e}", project.path.display(), p.id)))?;
                for v in seen {
                    rows.push((s.id.as_str(), line.name.as_str(), p.id.as_str(), v));
                }
            }
        }
    }
    let text = match format {
        OutputFormat::Csv => {
            let mut t = String::from("strip,line,point,time,x,pixel\n");
            for (s, l, p, v) in &rows {
                let _ = writeln!(t, "{s},{l},{p},{:.9},{:.6},{:.4}", v.time, v.xy.x, v.pixel);
            }
            t
        }
        OutputFormat::Json => {
            let projected: Vec<_> = rows
                .iter()
                .map(|(s, l, p, v)| {
                    serde_json::json!({"strip": s, "line": l, "point": p, "time": v.time, "x": v.xy.x, "pixel": v.pixel})
                })
                .collect();
            let mut t = serde_json::to_string_pretty(&serde_json::json!({ "projected": projected }))
                .map_err(|e| Failure::input(format!("project: {e}")))?;
            t.push('\n');
            t
        }
    };
    crate::emit_output(outputs, output.as_deref(), &text, matches!(format, OutputFormat::Csv))
}
