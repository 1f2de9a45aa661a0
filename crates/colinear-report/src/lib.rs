//! # colinear-report
//!
//! The self-contained HTML report of an adjustment, rendered from the typed
//! results (colinear-results, `docs/results.md`) so that `colinear report
//! RESULTS.json` reproduces it from saved results: inline CSS and SVG, no
//! scripts, no external references, printable to PDF from a browser. The
//! markup is written with maud, which escapes every value by construction.
//!
//! Sections: verdict and counts; sigma0 with its χ² test; iterations; a plan
//! view of the block (projection centres, measured footprints, control,
//! check and tie points, error ellipses, scale bar); residual vectors per
//! photo; tables of exterior and interior orientation and object points
//! with standard deviations; the correlations of interior with exterior
//! orientation as a heat map; data snooping; check points; every finding.
#![cfg_attr(test, allow(clippy::unwrap_used))]

mod svg;

use colinear_results::{CameraModel, CovarianceScale, Matrix, Real, ResidualFrame, Results, Role, Severity, Verdict};
use maud::{html, Markup, PreEscaped, DOCTYPE};
use svg::{arrow, ellipse, nice, px, scale_bar, Frame};

/// The name a value of the model is written under (its serde name), so that
/// the report says what the file says.
fn label<T: serde::Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        _ => String::new(),
    }
}

fn fmt(v: Real, decimals: usize) -> String {
    match v.finite() {
        Some(x) => format!("{x:.decimals$}"),
        None => "–".into(),
    }
}

/// Three significant digits, as standard deviations are shown.
fn fmt_std(v: Option<Real>) -> String {
    match v.and_then(Real::finite) {
        Some(x) if x > 0.0 => {
            let d = (2 - x.log10().floor() as i32).clamp(0, 9) as usize;
            format!("{x:.d$}")
        }
        Some(_) => "0".into(),
        None => "–".into(),
    }
}

const CSS: &str = "body{font-family:'DejaVu Sans',Arial,sans-serif;font-size:13px;color:#222;max-width:1100px;margin:1.5em auto;padding:0 1em}\
h1{font-size:22px;border-bottom:2px solid #335;padding-bottom:4px}h2{font-size:17px;color:#335;margin-top:1.8em;border-bottom:1px solid #ccd}\
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccd;padding:2px 6px;text-align:right;font-variant-numeric:tabular-nums}\
th{background:#eef}td.l,th.l{text-align:left}.ok{color:#174;font-weight:bold}.bad{color:#b11;font-weight:bold}.warn{color:#a60}\
.grid{display:flex;flex-wrap:wrap;gap:12px}.photo{border:1px solid #ccd;padding:4px}.small{font-size:10px;fill:#333}\
svg{background:#fbfbfe}.tie{fill:#555}.control{fill:#c22}.check{fill:#22c}.centre{fill:#282}.foot{fill:none;stroke:#9ab;stroke-width:0.8}\
.ell{fill:none;stroke:#c50;stroke-width:0.9}.ellc{fill:none;stroke:#282;stroke-width:0.9}.res{stroke:#248;stroke-width:1;fill:none}\
.flag{stroke:#d00;stroke-width:1.6;fill:none}.track{fill:none;stroke-width:1.4}.band{fill:none;stroke-width:0.7;stroke-dasharray:2 2}.axis{stroke:#999;stroke-width:0.6}.frame{fill:none;stroke:#99a}.bar{stroke:#000;stroke-width:1.2;fill:none}\
@media print{h2{page-break-after:avoid}.photo{page-break-inside:avoid}}";

/// The report of an adjustment's results; `title` names the project.
pub fn html_report(r: &Results, title: &str) -> String {
    let markup = html! {
        (DOCTYPE)
        html xmlns="http://www.w3.org/1999/xhtml" lang="en" {
            head {
                (PreEscaped("<meta charset=\"utf-8\"/>"))
                title { "colinear: " (title) }
                style { (PreEscaped(CSS)) }
            }
            body {
                h1 { "Adjustment report: " (title) }
                p.small { (r.schema) " · angles in " (label(&r.angle_unit)) " · rotation " (label(&r.rotation)) }
                (summary(r))
                (iterations(r))
                (subset_note(r))
                @if r.converged {
                    (plan_view(r))
                    (orientation_tables(r))
                    (heat_map(r))
                    (residual_plots(r))
                    (snooping(r))
                    (points_table(r))
                } @else {
                    p.bad { "The iteration did not converge (" (label(&r.termination)) "): no estimates are reported." }
                }
                (findings(r))
            }
        }
    };
    let mut h = markup.into_string();
    h.push('\n');
    h
}

fn summary(r: &Results) -> Markup {
    let c = &r.check;
    let class = if c.verdict == Verdict::Controllable {
        "l ok"
    } else {
        "l warn"
    };
    html! {
        h2 { "Verdict and statistics" }
        table {
            tr { th.l { "verdict" } td #verdict class=(class) { (label(&c.verdict).replace('_', " ")) } }
            tr { th.l { "observations n" } td #equations { (c.equations) } }
            tr { th.l { "unknowns u" } td #unknowns { (c.unknowns) } }
            tr { th.l { "conditions" } td #conditions { (c.conditions) } }
            tr { th.l { "redundancy r" } td #redundancy { (c.redundancy) } }
            tr { th.l { "sigma0 (a priori 1)" } td #sigma0 { (fmt(r.sigma0.unwrap_or(Real(f64::NAN)), 6)) } }
            tr { th.l { "vᵀPv" } td #vtpv { (fmt(r.vtpv, 4)) } }
            @if let Some(t) = &r.chi2_test {
                tr {
                    th.l { "χ² test (α = " (t.alpha.get()) ")" }
                    td #chi2 class=(if t.passed { "ok" } else { "bad" }) {
                        (fmt(t.statistic, 3)) " in [" (fmt(t.lower, 3)) ", " (fmt(t.upper, 3)) "]: "
                        (if t.passed { "passed" } else { "rejected" })
                    }
                }
            }
            tr {
                th.l { "covariances" }
                td.l {
                    (match r.covariance_scale {
                        CovarianceScale::APosteriori => "σ0²·Qxx (a posteriori)",
                        CovarianceScale::APriori => "Qxx (a priori; r = 0)",
                    })
                }
            }
            tr {
                th.l { "datum" }
                td.l #datum { (r.datum.describe()) " (the standard deviations refer to it)" }
            }
            @if let Some(f) = &r.frame {
                tr {
                    th.l { "coordinates" }
                    td.l #frame {
                        (f.crs) " (" (f.name) "); adjusted in the topocentric frame at "
                        (format!("{:.6}° N {:.6}° E {:.1} m", f.latitude.get(), f.longitude.get(), f.height.get()))
                    }
                }
            }
        }
    }
}

fn iterations(r: &Results) -> Markup {
    html! {
        h2 { "Iterations" }
        table {
            tr { th { "#" } th { "vᵀPv" } th { "largest correction |dx|/(|x|+1)" } th { "λ" } th.l { "step" } }
            @for it in &r.history {
                tr {
                    td { (it.iteration) }
                    td { (fmt(it.vtpv, 6)) }
                    td { (format!("{:.3e}", it.max_correction.get())) }
                    td { (format!("{:.1e}", it.lambda.get())) }
                    td.l { (if it.accepted { "accepted" } else { "rejected" }) }
                }
            }
        }
        p { "termination: " (label(&r.termination)) }
    }
}

/// A large block's results keep a subset here and the full tables beside:
/// say which and where.
fn subset_note(r: &Results) -> Markup {
    let (Some(sub), Some(tables)) = (&r.subset, &r.tables) else {
        return html! {};
    };
    let part = |s: &colinear_results::Shown, what: &str| format!("{} of {} {what} ({})", s.shown, s.of, s.chosen);
    html! {
        h2 { "What this report shows" }
        p #subset {
            "A large block: this report draws " (part(&sub.photos, "photos")) ", " (part(&sub.points, "points"))
            " and " (part(&sub.observations, "observations"))
            ". Every photo, point and observation, with its standard deviations, residuals, redundancy numbers and w, is in the tables "
            code { (tables.photos) } ", " code { (tables.points) } " and " code { (tables.observations) }
            " beside the results (Parquet: " code { "pandas.read_parquet" } ", " code { "polars.read_parquet" } ")."
        }
    }
}

/// The horizontal 2×2 of a covariance: (σxx, σxy, σyy).
fn cov2(m: &Matrix) -> Option<(f64, f64, f64)> {
    let at = |i: usize, j: usize| m.get(i).and_then(|row| row.get(j)).and_then(|v| v.finite());
    Some((at(0, 0)?, at(0, 1)?, at(1, 1)?))
}

/// X0, Y0 of a photo.
fn centre(p: &colinear_results::Photo) -> Option<(f64, f64)> {
    Some((p.values.get("X0")?.finite()?, p.values.get("Y0")?.finite()?))
}

fn plan_view(r: &Results) -> Markup {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for p in r.photos.values() {
        if let Some((x, y)) = centre(p) {
            xs.push(x);
            ys.push(y);
        }
        for c in p.footprint.iter().flatten() {
            if let (Some(x), Some(y)) = (c[0].finite(), c[1].finite()) {
                xs.push(x);
                ys.push(y);
            }
        }
    }
    for p in r.points.values() {
        if let (Some(x), Some(y)) = (p.x.finite(), p.y.finite()) {
            xs.push(x);
            ys.push(y);
        }
    }
    // A line scanner's strips: the fixes' X0, Y0.
    let tracks: Vec<(&String, Vec<(f64, f64)>)> = r
        .strips
        .iter()
        .map(|(id, s)| {
            let pts = s
                .fixes
                .iter()
                .filter_map(|f| Some((f.values.get("X0")?.finite()?, f.values.get("Y0")?.finite()?)))
                .collect();
            (id, pts)
        })
        .collect();
    for (_, t) in &tracks {
        for &(x, y) in t {
            xs.push(x);
            ys.push(y);
        }
    }
    let centres: Vec<(f64, f64)> = r
        .photo_centres
        .iter()
        .flatten()
        .filter_map(|c| Some((c[0].finite()?, c[1].finite()?)))
        .collect();
    for &(x, y) in &centres {
        xs.push(x);
        ys.push(y);
    }
    let fold = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)))
    };
    let ((x0, x1), (y0, y1)) = (fold(&xs), fold(&ys));
    if !x0.is_finite() {
        return html! {};
    }
    let frame = Frame::new(x0, x1, y0, y1, 1000.0, 30.0);
    // Exaggerate ellipses so that the largest semi-axis is ~2 % of the view.
    let largest = r
        .points
        .values()
        .filter_map(|p| cov2(&p.covariance))
        .chain(r.photos.values().filter_map(|p| cov2(&p.covariance)))
        .map(|c| svg::ellipse_axes(c.0, c.1, c.2).0)
        .fold(0.0f64, f64::max);
    let factor = if largest > 0.0 {
        nice(0.02 * (x1 - x0).max(y1 - y0) / largest)
    } else {
        1.0
    };
    // Each photo's footprint and label in a colour of its own, so that the
    // outlines of overlapping photos can be told apart; none is the red,
    // green or orange of the points, centres and ellipses.
    const PALETTE: [&str; 6] = ["#1f77b4", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22"];
    let colour = |i: usize| PALETTE[i % PALETTE.len()];
    let outline = |p: &colinear_results::Photo| -> String {
        p.footprint
            .iter()
            .flatten()
            .filter_map(|c| Some(frame.map(c[0].finite()?, c[1].finite()?)))
            .map(|(a, b)| format!("{a:.1},{b:.1}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let bar = nice(0.2 * (x1 - x0).max(1e-9));
    // A large block's tie points are a sample: dots, no ellipses.
    let sampled = !centres.is_empty() || many_points(r);
    let (w, h) = (format!("{:.0}", frame.width), format!("{:.0}", frame.height));
    html! {
        h2 { "Plan view" }
        svg xmlns="http://www.w3.org/2000/svg" width=(w) height=(h) viewBox=(format!("0 0 {w} {h}")) {
            // A large block: every projection centre as a dot under the photos shown.
            @for &(x, y) in &centres {
                @let (cx, cy) = frame.map(x, y);
                circle.centre cx=(px(cx)) cy=(px(cy)) r="1.2" {}
            }
            @for (i, p) in r.photos.values().enumerate() {
                @let pts = outline(p);
                @if !pts.is_empty() {
                    polygon.foot style=(format!("stroke:{}", colour(i))) points=(pts) {}
                }
            }
            @for p in r.points.values() {
                @if let (Some(x), Some(y)) = (p.x.finite(), p.y.finite()) {
                    @let (cx, cy) = frame.map(x, y);
                    @match p.role {
                        Role::Control => { path.control d=(format!("M{cx:.1},{:.1} l4,7 h-8 z", cy - 4.5)) {} }
                        Role::Check => { rect.check x=(px(cx - 3.0)) y=(px(cy - 3.0)) width="6" height="6" {} }
                        Role::Tie => { circle.tie cx=(px(cx)) cy=(px(cy)) r="1.6" {} }
                    }
                    @if !(sampled && p.role == Role::Tie) {
                        @if let Some(c) = cov2(&p.covariance) {
                            (ellipse(&frame, x, y, c, factor, "ell"))
                        }
                    }
                }
            }
            @for (i, (id, p)) in r.photos.iter().enumerate() {
                @if let Some((x, y)) = centre(p) {
                    @let (cx, cy) = frame.map(x, y);
                    circle.centre cx=(px(cx)) cy=(px(cy)) r="3.5" {}
                    text.small style=(format!("fill:{}", colour(i))) x=(px(cx + 5.0)) y=(px(cy - 5.0)) { (id) }
                    @if let Some(c) = cov2(&p.covariance) {
                        (ellipse(&frame, x, y, c, factor, "ellc"))
                    }
                }
            }
            @for (i, (id, t)) in tracks.iter().enumerate() {
                @let pts: Vec<String> = t.iter().map(|&(x, y)| { let (a, b) = frame.map(x, y); format!("{a:.1},{b:.1}") }).collect();
                polyline.track style=(format!("stroke:{}", colour(i))) points=(pts.join(" ")) {}
                @if let Some(&(x, y)) = t.first() {
                    @let (cx, cy) = frame.map(x, y);
                    text.small style=(format!("fill:{}", colour(i))) x=(px(cx + 5.0)) y=(px(cy - 5.0)) { "strip " (id) }
                }
            }
            (scale_bar(&frame, bar, &format!("{bar} (object units)")))
        }
        p.small {
            "Projection centres (green dots, labelled), control (red triangles), check (blue squares) and tie points (grey dots); 1σ error ellipses of the points in orange and of the projection centres in green, exaggerated ×"
            (factor)
            "; outlines: the measured part of each photo's footprint at the mean point height, in the colour of the photo's label."
            @if !tracks.is_empty() {
                " Strips: the line scanner's track through its orientation fixes, labelled at its start."
            }
            @if !centres.is_empty() {
                " All " (centres.len()) " projection centres are dots; the " (r.photos.len()) " photos shown are labelled, with their footprints."
            }
            @if many_points(r) {
                " The " (r.points.len()) " points are many: tie points are dots without ellipses."
            }
        }
    }
}

/// A line scanner's fixes: the corrections' plot and the table.
fn fix_tables(r: &Results) -> Markup {
    let angle = label(&r.angle_unit);
    let names = ["X0", "Y0", "Z0", "about_X", "about_Y", "about_Z"];
    html! {
        h2 { "Orientation fixes" }
        p.small { "Per fix: adjusted minus approximate (the GNSS/IMU records) — the centre [m] and the attitude as a small rotation about the object axes [" (angle) "] — with standard deviations." }
        @for (id, s) in &r.strips {
            (correction_plot(id, s, &angle))
            table {
                tr {
                    th.l { "strip " (id) } th { "time [s]" }
                    @for n in &names[..3] { th { "d" (n) } th { "σ" } }
                    @for n in &names[3..] { th { (n) } th { "σ" } }
                }
                @for f in &s.fixes {
                    tr {
                        td.l {} td { (fmt(f.time, 3)) }
                        @for (i, n) in names.iter().enumerate() {
                            td { (fmt(f.correction.get(*n).copied().unwrap_or(Real(f64::NAN)), if i < 3 { 4 } else { 6 })) }
                            td { (fmt_std(f.std.as_ref().and_then(|m| m.get(*n).copied()))) }
                        }
                    }
                }
            }
        }
    }
}

/// The attitude corrections of a strip's fixes against time, with their
/// ±1σ band: where an IMU drifts, the line shows it.
fn correction_plot(id: &str, s: &colinear_results::Strip, angle: &str) -> Markup {
    const AXES: [(&str, &str); 3] = [("about_X", "#d62728"), ("about_Y", "#2ca02c"), ("about_Z", "#1f77b4")];
    let t: Vec<f64> = s.fixes.iter().map(|f| f.time.get()).collect();
    let value = |f: &colinear_results::Fix, n: &str| f.correction.get(n).and_then(|v| v.finite());
    let sd = |f: &colinear_results::Fix, n: &str| f.std.as_ref().and_then(|m| m.get(n)).and_then(|v| v.finite());
    let mut lo = 0.0f64;
    let mut hi = 0.0f64;
    for f in &s.fixes {
        for (n, _) in AXES {
            let v = value(f, n).unwrap_or(0.0);
            let e = sd(f, n).unwrap_or(0.0);
            lo = lo.min(v - e);
            hi = hi.max(v + e);
        }
    }
    let (Some(&t0), Some(&t1)) = (t.first(), t.last()) else {
        return html! {};
    };
    if !(hi > lo && t1 > t0) {
        return html! {};
    }
    let (w, h, m) = (900.0, 180.0, 40.0);
    let x = |v: f64| m + (v - t0) / (t1 - t0) * (w - 2.0 * m);
    let y = |v: f64| h - m * 0.5 - (v - lo) / (hi - lo) * (h - m);
    let line = |n: &str, off: f64| -> String {
        s.fixes
            .iter()
            .filter_map(|f| {
                Some(format!(
                    "{:.1},{:.1}",
                    x(f.time.get()),
                    y(value(f, n)? + off * sd(f, n).unwrap_or(0.0))
                ))
            })
            .collect::<Vec<_>>()
            .join(" ")
    };
    html! {
        svg xmlns="http://www.w3.org/2000/svg" width=(w) height=(h) viewBox=(format!("0 0 {w} {h}")) {
            line.axis x1=(px(m)) x2=(px(w - m)) y1=(px(y(0.0))) y2=(px(y(0.0))) {}
            @for (n, c) in AXES {
                polyline.track style=(format!("stroke:{c}")) points=(line(n, 0.0)) {}
                polyline.band style=(format!("stroke:{c}")) points=(line(n, 1.0)) {}
                polyline.band style=(format!("stroke:{c}")) points=(line(n, -1.0)) {}
            }
            text.small x=(px(m)) y="12" { "strip " (id) ": attitude correction [" (angle) "], " (format!("{lo:.2e}")) " … " (format!("{hi:.2e}")) " against time " (format!("{t0:.1}")) " … " (format!("{t1:.1}")) " s; about X red, Y green, Z blue; dotted ±1σ" }
        }
    }
}

fn orientation_tables(r: &Results) -> Markup {
    if r.photos.is_empty() && !r.strips.is_empty() {
        return fix_tables(r);
    }
    let angle = if r.rotation == colinear_results::Rotation::Quaternion {
        "-".to_string()
    } else {
        label(&r.angle_unit)
    };
    html! {
        h2 { "Exterior orientation" }
        table {
            tr {
                th.l { "photo" }
                @for (i, n) in r.photo_parameters.iter().enumerate() {
                    th { (n) " [" (if i < 3 { "m" } else { angle.as_str() }) "]" }
                    th { "σ" }
                }
            }
            @for (id, p) in &r.photos {
                tr {
                    td.l { (id) }
                    @for (i, n) in r.photo_parameters.iter().enumerate() {
                        td { (fmt(p.values.get(n).copied().unwrap_or(Real(f64::NAN)), if i < 3 { 4 } else { 6 })) }
                        td { (fmt_std(p.std.get(n).copied())) }
                    }
                }
            }
        }
        @if !r.cameras.is_empty() {
            h2 { "Interior orientation" }
            table {
                tr { th.l { "camera" } th.l { "parameter" } th { "value" } th { "σ" } th.l { "estimated" } }
                @for (id, c) in &r.cameras {
                    @let required = match c.model { CameraModel::Photogrammetric => 3, CameraModel::Opencv => 4 };
                    @for (i, n) in c.parameters.iter().enumerate() {
                        @let e = c.estimated.contains(n);
                        @let v = c.values.get(n).copied().unwrap_or(Real(f64::NAN));
                        // c, x0, y0 (fx, fy, cx, cy) always; a distortion
                        // term where it is estimated or not zero.
                        @if e || i < required || v.get() != 0.0 {
                            tr {
                                td.l { (id) }
                                td.l { (n) }
                                td { (v.finite().map(|v| format!("{v:.6e}")).unwrap_or_default()) }
                                td { (fmt_std(c.std.get(n).copied().flatten())) }
                                // Not an unknown of its own but with a
                                // standard deviation: tied to another
                                // (fy to fx with a fixed aspect ratio).
                                td.l { (match (e, c.std.get(n).copied().flatten()) {
                                    (true, _) => "yes",
                                    (false, Some(_)) => "tied",
                                    (false, None) => "fixed",
                                }) }
                            }
                        }
                    }
                }
            }
        }
    }
}

fn heat_map(r: &Results) -> Markup {
    html! {
        @for (id, c) in &r.cameras {
            @if let Some(corr) = &c.correlation_with_photos {
                h2 { "Correlations of camera " (id) " with the exterior orientations" }
                table {
                    tr {
                        th.l { "photo" }
                        th.l {}
                        @for n in &r.photo_parameters { th { (n) } }
                    }
                    @for (photo, m) in corr {
                        @for (i, p) in c.estimated.iter().enumerate() {
                            tr {
                                td.l { @if i == 0 { (photo) } }
                                td.l { (p) }
                                @for j in 0..r.photo_parameters.len() {
                                    @let v = m.get(i).and_then(|row| row.get(j)).and_then(|v| v.finite()).unwrap_or(0.0);
                                    @let (hue, a) = (if v >= 0.0 { 0 } else { 220 }, v.abs().min(1.0));
                                    td style=(format!("background:hsla({hue},80%,50%,{a:.2})")) { (format!("{v:.2}")) }
                                }
                            }
                        }
                    }
                }
                p.small { "Red: positive, blue: negative." }
            }
        }
    }
}

fn residual_plots(r: &Results) -> Markup {
    // A line scanner's residuals are along and across lines, not over a
    // photo's format: its table of the worst is in the snooping section.
    if r.photos.is_empty() {
        return html! {};
    }
    let obs = &r.observations;
    let vmax = obs
        .iter()
        .filter_map(|o| Some(o.vx.finite()?.hypot(o.vy.finite()?)))
        .fold(0.0f64, f64::max);
    // Panels in the order photos first appear; only photos the results
    // hold (a large block's subset keeps the worst observations of others).
    let mut by_photo: Vec<(&str, Vec<&colinear_results::Observation>)> = Vec::new();
    let mut slot: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    for o in obs {
        if !r.photos.contains_key(&o.photo) {
            continue;
        }
        let k = *slot.entry(o.photo.as_str()).or_insert_with(|| {
            by_photo.push((o.photo.as_str(), Vec::new()));
            by_photo.len() - 1
        });
        by_photo[k].1.push(o);
    }
    let extent = obs.iter().fold(0.0f64, |e, o| {
        e.max(o.x.finite().unwrap_or(0.0).abs())
            .max(o.y.finite().unwrap_or(0.0).abs())
    });
    let factor = if vmax > 0.0 { nice(0.12 * extent / vmax) } else { 1.0 };
    let ext = extent.max(1e-9) * 1.05;
    let frame = Frame::new(-ext, ext, -ext, ext, 240.0, 8.0);
    let (w, h) = (format!("{:.0}", frame.width), format!("{:.0}", frame.height));
    let (ax, ay) = frame.map(-ext, ext);
    let (bx, by) = frame.map(ext, -ext);
    html! {
        h2 { "Residuals per photo" }
        p.small {
            (match r.residual_frame {
                ResidualFrame::Measured => "Residual vectors v = computed − measured",
                ResidualFrame::Corrected => "Residual vectors v = ideal projection − measurement corrected for distortion",
            })
            ", exaggerated ×" (factor) " (photo units; the same scale in every photo); red: flagged by data snooping."
        }
        div.grid {
            @for (id, list) in &by_photo {
                div.photo {
                    div { "photo " (id) " (" (list.len()) " points)" }
                    svg xmlns="http://www.w3.org/2000/svg" width=(w) height=(h) viewBox=(format!("0 0 {w} {h}")) {
                        rect.frame x=(px(ax)) y=(px(ay)) width=(px(bx - ax)) height=(px(by - ay)) {}
                        @for o in list {
                            @if let (Some(x), Some(y), Some(vx), Some(vy)) = (o.x.finite(), o.y.finite(), o.vx.finite(), o.vy.finite()) {
                                @let (cx, cy) = frame.map(x, y);
                                circle.tie cx=(px(cx)) cy=(px(cy)) r="1" {}
                                (arrow(cx, cy, vx * factor * frame.scale(), -vy * factor * frame.scale(), if o.flagged { "flag" } else { "res" }))
                            }
                        }
                    }
                }
            }
        }
    }
}

fn snooping(r: &Results) -> Markup {
    let worst = |o: &colinear_results::Observation| {
        o.w.iter()
            .flatten()
            .filter_map(|v| v.finite())
            .fold(0.0f64, |a, b| a.max(b.abs()))
    };
    let mut w: Vec<(f64, &colinear_results::Observation)> = r.observations.iter().map(|o| (worst(o), o)).collect();
    w.sort_by(|a, b| b.0.total_cmp(&a.0));
    // The total from the results (a large block's subset holds only the worst).
    let flagged = r.snooping.flagged;
    html! {
        h2 { "Data snooping" }
        p {
            "Baarda's w-test per coordinate, α = " (r.snooping.alpha.get()) ", critical |w| = " (fmt(r.snooping.critical_w, 2)) ": "
            span #flagged class=(if flagged > 0 { "bad" } else { "ok" }) { (flagged) " observation(s) flagged" }
            "."
        }
        table {
            tr {
                @if r.strips.is_empty() {
                    th.l { "photo" }
                } @else {
                    th.l { "strip" } th.l { "line" } th { "time [s]" }
                }
                th.l { "point" } th { "vx [photo units]" } th { "vy [photo units]" }
                th { "r_x" } th { "r_y" } th { "w_x" } th { "w_y" } th.l {}
            }
            @for (_, o) in w.iter().take(15) {
                tr {
                    td.l { (o.photo) }
                    @if !r.strips.is_empty() {
                        td.l { (o.line.as_deref().unwrap_or("")) }
                        td { (o.time.map(|t| fmt(t, 4)).unwrap_or_default()) }
                    }
                    td.l { (o.point) }
                    td { (fmt(o.vx, 4)) }
                    td { (fmt(o.vy, 4)) }
                    td { (fmt(o.redundancy[0], 3)) }
                    td { (fmt(o.redundancy[1], 3)) }
                    td { (fmt(o.w[0].unwrap_or(Real(f64::NAN)), 2)) }
                    td { (fmt(o.w[1].unwrap_or(Real(f64::NAN)), 2)) }
                    td.l { @if o.flagged { span.bad { "suspect" } } }
                }
            }
        }
    }
}

/// Above this many points inline results (a line scanner's, which has no
/// tables layout) are drawn and listed as a large block's subset is: tie
/// points as dots without ellipses, and only control and check points in
/// the table (the results file holds every one).
const REPORT_ALL_POINTS: usize = 2000;

fn many_points(r: &Results) -> bool {
    r.subset.is_none() && r.points.len() > REPORT_ALL_POINTS
}

fn points_table(r: &Results) -> Markup {
    // A large block lists its control and check points (the ties are in
    // the points table beside).
    let subset = r.subset.is_some() || many_points(r);
    html! {
        @if let Some(rmse) = &r.check_rmse {
            h2 { "Check points" }
            p #check_rmse {
                "RMSE of adjusted minus known coordinates: X " (fmt(rmse.x, 4)) " m, Y " (fmt(rmse.y, 4)) " m, Z " (fmt(rmse.z, 4)) " m."
            }
            table {
                tr { th.l { "point" } th { "dX [m]" } th { "dY [m]" } th { "dZ [m]" } }
                @for (id, p) in &r.points {
                    @if let Some(d) = &p.check_difference {
                        tr { td.l { (id) } td { (fmt(d.x, 4)) } td { (fmt(d.y, 4)) } td { (fmt(d.z, 4)) } }
                    }
                }
            }
        }
        h2 { (if subset { "Control and check points" } else { "Object points" }) }
        table {
            tr {
                th.l { "point" } th.l { "role" } th { "X [m]" } th { "Y [m]" } th { "Z [m]" }
                th { "σX" } th { "σY" } th { "σZ" } th { "rays" }
            }
            @for (id, p) in &r.points {
                @if !(subset && p.role == Role::Tie) {
                    tr {
                        td.l { (id) }
                        td.l { (label(&p.role)) }
                        td { (fmt(p.x, 4)) }
                        td { (fmt(p.y, 4)) }
                        td { (fmt(p.z, 4)) }
                        td { (fmt_std(Some(p.std.x))) }
                        td { (fmt_std(Some(p.std.y))) }
                        td { (fmt_std(Some(p.std.z))) }
                        td { (p.rays) }
                    }
                }
            }
        }
    }
}

fn findings(r: &Results) -> Markup {
    let list = &r.check.findings;
    html! {
        h2 { "Findings of the check" }
        @if list.is_empty() {
            p { "None." }
        } @else {
            ul {
                @for f in list {
                    li class=(if f.severity == Severity::Error { "bad" } else { "warn" }) {
                        (label(&f.severity)) ": " (f.message)
                    }
                }
            }
        }
    }
}
