//! The text printed on stdout: a compact summary in the tradition of the
//! aerial-triangulation programs (sections, aligned columns, units).

use colinear_formats::Project;
use colinear_photogrammetry::adjust::AdjustedRotation;
use colinear_photogrammetry::adjust::{Adjustment, AdjustmentSettings, CheckReport, Finding, Severity};
use std::fmt::Write;

pub fn check_text(r: &CheckReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "VERDICT   {}", r.verdict.name().replace('_', " "));
    let _ = writeln!(
        s,
        "COUNTS    {} equations, {} unknowns, {} conditions, redundancy {}",
        r.equations, r.unknowns, r.conditions, r.redundancy
    );
    // Photos without approximations are normal use (README): one line for
    // them all, not one per photo (#29: 1,000 lines on a large block).
    let missing: Vec<&str> = r
        .findings
        .iter()
        .filter_map(|f| match f {
            Finding::MissingApproximation { photo } => Some(photo.as_str()),
            _ => None,
        })
        .collect();
    if !missing.is_empty() {
        let more = if missing.len() > 3 { ", …" } else { "" };
        let _ = writeln!(
            s,
            "NOTE      {} photo(s) without approximate orientation ({}{more}): computed from the control and the \
             intersected points",
            missing.len(),
            missing[..missing.len().min(3)].join(", ")
        );
    }
    // Any other kind of finding: its first five, then a count.
    let mut shown: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    for f in r
        .findings
        .iter()
        .filter(|f| !matches!(f, Finding::MissingApproximation { .. }))
    {
        let n = shown.entry(f.code()).or_default();
        *n += 1;
        if *n > 5 {
            continue;
        }
        let tag = match f.severity() {
            Severity::Error => "ERROR  ",
            Severity::Warning => "WARNING",
        };
        let _ = writeln!(s, "{tag}   {f}");
    }
    let mut more: Vec<(&str, usize)> = shown.into_iter().filter(|(_, n)| *n > 5).collect();
    more.sort();
    for (code, n) in more {
        let _ = writeln!(
            s,
            "          … and {} more {code} (all in colinear check --json)",
            n - 5
        );
    }
    s
}

pub fn config_text(project: &Project, st: &AdjustmentSettings) -> String {
    let o = &st.options;
    format!(
        "project            {}\nangle_unit         {}\nrotation           {}\nphoto_sigma        {}\nmax_iterations     {}\nfunction_tolerance {:e}\nparameter_tolerance {:e}\ntrust_region       {:e} (initial radius)\nlinear_solver      {}\nsnooping_alpha     {}\ntest_alpha         {}",
        project.path.display(),
        project.settings.angle_unit,
        st.rotation,
        st.photo_sigma.map(|s| s.to_string()).unwrap_or_else(|| "(per observation)".into()),
        o.max_iterations,
        o.function_tolerance,
        o.parameter_tolerance,
        o.initial_trust_region_radius,
        o.linear_solver.name(),
        st.snooping_alpha,
        st.test_alpha
    )
}

pub fn adjustment_text(project: &Project, a: &Adjustment) -> String {
    let unit = project.settings.angle_unit;
    let mut s = check_text(&a.check);
    if !a.converged() {
        s.push_str(&not_converged_text(&a.summary));
        return s;
    }
    s.push_str(&solution_text(&a.summary, a.chi2.as_ref()));
    if let Some(f) = &project.frame {
        let [lat, lon, h] = f.geodetic;
        let _ = writeln!(
            s,
            "FRAME     {} ({}): the coordinates, rotations and std below are in it; adjusted in the topocentric frame at {lat:.6}° N {lon:.6}° E {h:.1} m",
            f.crs, f.name
        );
    }
    // A CRS's coordinates may be degrees: more digits.
    let (w, d) = if project.frame.is_some() { (16, 8) } else { (14, 4) };
    let angle_names: Vec<&str> = a.rotation.param_names().to_vec();
    let _ = writeln!(
        s,
        "\nEXTERIOR ORIENTATION  (X0 Y0 Z0 [{}], {} [{}], std below)",
        if project.frame.is_some() {
            "the CRS's units"
        } else {
            "m"
        },
        angle_names.join(" "),
        if a.rotation == AdjustedRotation::Quaternion {
            "-"
        } else {
            unit.name()
        }
    );
    for p in &a.photos {
        let conv = |v: f64| {
            if a.rotation == AdjustedRotation::Quaternion {
                v
            } else {
                unit.from_rad(v)
            }
        };
        let std = p.std();
        let mut line = format!(
            "  {:<10} {:>w$.d$} {:>w$.d$} {:>10.4}",
            p.id.as_str(),
            p.centre_in_object.x,
            p.centre_in_object.y,
            p.centre_in_object.z
        );
        let mut sline = format!("  {:<10} {:>w$.d$} {:>w$.d$} {:>10.4}", "", std[0], std[1], std[2]);
        for (i, v) in p.rotation.iter().enumerate() {
            line.push_str(&format!(" {:>12.6}", conv(*v)));
            sline.push_str(&format!(" {:>12.6}", conv(std[3 + i])));
        }
        let _ = writeln!(s, "{line}\n{sline}");
    }
    let est: Vec<_> = a.cameras.iter().filter(|c| c.estimated.iter().any(|e| *e)).collect();
    if !est.is_empty() {
        let _ = writeln!(
            s,
            "\nINTERIOR ORIENTATION  (value ± std; photo units, pixels for an opencv camera)"
        );
        for c in est {
            for (i, n) in c.model.parameter_names().iter().enumerate() {
                if c.estimated[i] {
                    let sd = c.covariance[(i, i)].max(0.0).sqrt();
                    let d = decimals_for(sd).unwrap_or(6);
                    let _ = writeln!(
                        s,
                        "  {:<10} {:<4} {:>14.d$} ± {:.d$}",
                        c.id.as_str(),
                        n,
                        c.values[i],
                        sd
                    );
                }
            }
        }
    }
    let mut worst: Vec<_> = a
        .observations
        .iter()
        .filter_map(|o| {
            let w = o.standardized.iter().flatten().fold(0.0f64, |m, w| m.max(w.abs()));
            (w > 0.0).then_some((w, o))
        })
        .collect();
    worst.sort_by(|x, y| y.0.total_cmp(&x.0));
    let _ = writeln!(
        s,
        "\nDATA SNOOPING  (alpha {}, critical |w| {:.2}; worst standardised residuals, vx vy in photo units, pixels for an opencv camera)",
        a.snooping_alpha, a.snooping_critical
    );
    for (w, o) in worst.iter().take(5) {
        let _ = writeln!(
            s,
            "  photo {:<8} point {:<10} vx {:>10.4} vy {:>10.4}  |w| {:>6.2} {}",
            o.photo.as_str(),
            o.point.as_str(),
            o.v.x,
            o.v.y,
            w,
            if o.flagged { "SUSPECT" } else { "" }
        );
    }
    let flagged = a.observations.iter().filter(|o| o.flagged).count();
    let _ = writeln!(s, "  {flagged} observation(s) flagged");
    if let Some(r) = a.check_rmse {
        if project.frame.is_some() {
            let _ = writeln!(
                s,
                "\nCHECK POINTS  RMSE X {:.8}  Y {:.8}  Z {:.4} [the CRS's units]",
                r.x, r.y, r.z
            );
        } else {
            let _ = writeln!(s, "\nCHECK POINTS  RMSE X {:.4}  Y {:.4}  Z {:.4} [m]", r.x, r.y, r.z);
        }
    }
    s
}

/// The iterations, σ0 and the χ² test, as `adjust` prints them.
/// The history of a run that did not converge, and why there is nothing
/// else: its last iterate is no estimate, so no values, standard
/// deviations or tests are printed (#29), as the results file holds none.
pub(crate) fn not_converged_text(sum: &colinear_lsq::Summary) -> String {
    let mut s = iterations_text(sum);
    let _ = writeln!(
        s,
        "\nNOT CONVERGED after {} iterations ({}): no estimates, standard deviations or tests are reported.\n\
         Look at the approximations (colinear check), the datum and the weights, or allow more iterations \
         (--max-iterations).",
        sum.iterations.len(),
        sum.termination.name()
    );
    s
}

/// The iteration table and the termination.
fn iterations_text(sum: &colinear_lsq::Summary) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\nITERATIONS  (vTPv, largest correction |dx|/(|x|+1))");
    let last = sum.iterations.len();
    for it in &sum.iterations {
        let note = match (it.accepted, it.iteration == last && sum.termination.converged()) {
            (true, _) => "",
            // The step that met a tolerance raised vTPv at rounding level.
            (false, true) => "not applied (tolerance met)",
            (false, false) => "rejected (damping raised)",
        };
        // Below 1e-10 a correction is rounding: its digits say nothing.
        let correction = if it.max_correction < 1e-10 {
            "< 1e-10".to_string()
        } else {
            format!("{:.3e}", it.max_correction)
        };
        // A trial whose cost overflowed has no vTPv to print.
        let vtpv = if it.vtpv.is_finite() {
            format!("{:>16.6}", it.vtpv)
        } else {
            format!("{:>16}", "not evaluable")
        };
        let _ = writeln!(s, "  {:>3}  {vtpv}  {correction:>10}  {note}", it.iteration);
    }
    let _ = writeln!(s, "  termination: {}", sum.termination.name());
    s
}

pub(crate) fn solution_text(
    sum: &colinear_lsq::Summary,
    chi2: Option<&colinear_photogrammetry::adjust::Chi2Test>,
) -> String {
    let mut s = iterations_text(sum);
    match sum.sigma0 {
        Some(s0) => {
            let _ = writeln!(
                s,
                "\nSIGMA0    {s0:.6}   (a priori 1; vTPv = {:.6}, r = {})",
                sum.vtpv, sum.redundancy
            );
        }
        None => {
            let _ = writeln!(
                s,
                "\nSIGMA0    not estimable (r = 0): covariances use the a-priori sigmas"
            );
        }
    }
    if let Some(t) = chi2 {
        let _ = writeln!(
            s,
            "CHI2 TEST vTPv = {:.3} in [{:.3}, {:.3}] (alpha {}): {}",
            t.statistic,
            t.lower,
            t.upper,
            t.alpha,
            if t.passed { "passed" } else { "REJECTED" }
        );
    }
    s
}

/// Decimals that show the third significant digit of a standard deviation
/// `s`: the digits a value with that standard deviation supports, and one
/// more (s = 0.0123 → 4 decimals).
pub(crate) fn decimals_for(s: f64) -> Option<usize> {
    (s.is_finite() && s > 0.0).then(|| (2.0 - s.log10().floor()).clamp(0.0, 12.0) as usize)
}
