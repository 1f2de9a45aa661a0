//! # colinear-report
//!
//! The self-contained HTML report of an adjustment, rendered from the
//! results JSON (`docs/results.md`) so that `colinear report RESULTS.json`
//! reproduces it from saved results: inline CSS and SVG, no scripts, no
//! external references, printable to PDF from a browser.
//!
//! Sections: verdict and counts; sigma0 with its χ² test; iterations; a plan
//! view of the block (projection centres, measured footprints, control,
//! check and tie points, error ellipses, scale bar); residual vectors per
//! photo; tables of exterior and interior orientation and object points
//! with standard deviations; the correlations of interior with exterior
//! orientation as a heat map; data snooping; check points; every finding.
#![cfg_attr(test, allow(clippy::unwrap_used))]

mod svg;

use colinear_geometry::RotationKind;
use serde_json::Value;
use std::fmt::Write;
use svg::{arrow, ellipse, nice, scale_bar, Frame};

/// Escapes text for HTML/XML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn f(v: &Value) -> Option<f64> {
    v.as_f64()
}

fn fmt(v: &Value, decimals: usize) -> String {
    match v.as_f64() {
        Some(x) => format!("{x:.decimals$}"),
        None => "–".into(),
    }
}

/// Significant digits for standard deviations.
fn fmt_std(v: &Value) -> String {
    match v.as_f64() {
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
.flag{stroke:#d00;stroke-width:1.6;fill:none}.frame{fill:none;stroke:#99a}.bar{stroke:#000;stroke-width:1.2;fill:none}\
@media print{h2{page-break-after:avoid}.photo{page-break-inside:avoid}}";

/// The report of a results JSON value; `title` names the project.
pub fn html_report(r: &Value, title: &str) -> String {
    let mut h = String::new();
    let unit = r["angle_unit"].as_str().unwrap_or("rad");
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\"><head><meta charset=\"utf-8\"/><title>colinear: {}</title><style>{CSS}</style></head><body>",
        escape(title)
    );
    let _ = write!(h, "<h1>Adjustment report: {}</h1>", escape(title));
    let _ = write!(
        h,
        "<p class=\"small\">{} · angles in {} · rotation {}</p>",
        escape(r["schema"].as_str().unwrap_or("")),
        escape(unit),
        escape(r["rotation"].as_str().unwrap_or(""))
    );
    summary(&mut h, r);
    iterations(&mut h, r);
    subset_note(&mut h, r);
    if r["converged"].as_bool() == Some(true) {
        plan_view(&mut h, r);
        orientation_tables(&mut h, r, unit);
        heat_map(&mut h, r, unit);
        residual_plots(&mut h, r);
        snooping(&mut h, r);
        points_table(&mut h, r);
    } else {
        let _ = write!(
            h,
            "<p class=\"bad\">The iteration did not converge ({}): no estimates are reported.</p>",
            escape(r["termination"].as_str().unwrap_or(""))
        );
    }
    findings(&mut h, r);
    h.push_str("</body></html>\n");
    h
}

fn summary(h: &mut String, r: &Value) {
    let verdict = r["verdict"].as_str().unwrap_or("").replace('_', " ");
    let class = if verdict == "controllable" { "ok" } else { "warn" };
    h.push_str("<h2>Verdict and statistics</h2><table>");
    let _ = write!(
        h,
        "<tr><th class=\"l\">verdict</th><td id=\"verdict\" class=\"l {class}\">{}</td></tr>",
        escape(&verdict)
    );
    for (k, label) in [
        ("equations", "observations n"),
        ("unknowns", "unknowns u"),
        ("conditions", "conditions"),
        ("redundancy", "redundancy r"),
    ] {
        let _ = write!(h, "<tr><th class=\"l\">{label}</th><td id=\"{k}\">{}</td></tr>", r[k]);
    }
    let _ = write!(
        h,
        "<tr><th class=\"l\">sigma0 (a priori 1)</th><td id=\"sigma0\">{}</td></tr>",
        fmt(&r["sigma0"], 6)
    );
    let _ = write!(
        h,
        "<tr><th class=\"l\">vᵀPv</th><td id=\"vtpv\">{}</td></tr>",
        fmt(&r["vtpv"], 4)
    );
    if let Some(t) = r["chi2_test"].as_object() {
        let passed = t["passed"].as_bool().unwrap_or(false);
        let _ = write!(
            h,
            "<tr><th class=\"l\">χ² test (α = {})</th><td id=\"chi2\" class=\"{}\">{} in [{}, {}]: {}</td></tr>",
            t["alpha"],
            if passed { "ok" } else { "bad" },
            fmt(&t["statistic"], 3),
            fmt(&t["lower"], 3),
            fmt(&t["upper"], 3),
            if passed { "passed" } else { "rejected" }
        );
    }
    let _ = write!(
        h,
        "<tr><th class=\"l\">covariances</th><td class=\"l\">{}</td></tr></table>",
        if r["covariance_scale"] == "a_posteriori" {
            "σ0²·Qxx (a posteriori)"
        } else {
            "Qxx (a priori; r = 0)"
        }
    );
}

fn iterations(h: &mut String, r: &Value) {
    h.push_str("<h2>Iterations</h2><table><tr><th>#</th><th>vᵀPv</th><th>largest correction |dx|/(|x|+1)</th><th>λ</th><th class=\"l\">step</th></tr>");
    for it in r["history"].as_array().into_iter().flatten() {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{:.3e}</td><td>{:.1e}</td><td class=\"l\">{}</td></tr>",
            it["iteration"],
            fmt(&it["vtpv"], 6),
            f(&it["max_correction"]).unwrap_or(f64::NAN),
            f(&it["lambda"]).unwrap_or(f64::NAN),
            if it["accepted"].as_bool() == Some(true) {
                "accepted"
            } else {
                "rejected"
            }
        );
    }
    let _ = write!(
        h,
        "</table><p>termination: {}</p>",
        escape(r["termination"].as_str().unwrap_or(""))
    );
}

/// A large block's results keep a subset here and the full tables beside:
/// say which and where.
fn subset_note(h: &mut String, r: &Value) {
    let (Some(sub), Some(tables)) = (r["subset"].as_object(), r["tables"].as_object()) else {
        return;
    };
    let part = |k: &str| {
        format!(
            "{} of {} {k} ({})",
            sub[k]["shown"],
            sub[k]["of"],
            escape(sub[k]["chosen"].as_str().unwrap_or(""))
        )
    };
    let _ = write!(
        h,
        "<h2>What this report shows</h2><p id=\"subset\">A large block: this report draws {}, {} and {}. Every photo, point and observation, with its standard deviations, residuals, redundancy numbers and w, is in the tables <code>{}</code>, <code>{}</code> and <code>{}</code> beside the results (Parquet: <code>pandas.read_parquet</code>, <code>polars.read_parquet</code>).</p>",
        part("photos"),
        part("points"),
        part("observations"),
        escape(tables["photos"].as_str().unwrap_or("")),
        escape(tables["points"].as_str().unwrap_or("")),
        escape(tables["observations"].as_str().unwrap_or(""))
    );
}

fn cov2(m: &Value) -> Option<(f64, f64, f64)> {
    Some((f(&m[0][0])?, f(&m[0][1])?, f(&m[1][1])?))
}

fn plan_view(h: &mut String, r: &Value) {
    let (Some(photos), Some(points)) = (r["photos"].as_object(), r["points"].as_object()) else {
        return;
    };
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for p in photos.values() {
        xs.push(f(&p["X0"]).unwrap_or(0.0));
        ys.push(f(&p["Y0"]).unwrap_or(0.0));
        for c in p["footprint"].as_array().into_iter().flatten() {
            xs.push(f(&c[0]).unwrap_or(0.0));
            ys.push(f(&c[1]).unwrap_or(0.0));
        }
    }
    for p in points.values() {
        xs.push(f(&p["X"]).unwrap_or(0.0));
        ys.push(f(&p["Y"]).unwrap_or(0.0));
    }
    let centres: Vec<(f64, f64)> = r["photo_centres"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|c| Some((f(&c[0])?, f(&c[1])?)))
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
        return;
    }
    let frame = Frame::new(x0, x1, y0, y1, 1000.0, 30.0);
    // Exaggerate ellipses so that the largest semi-axis is ~2 % of the view.
    let largest = points
        .values()
        .filter_map(|p| cov2(&p["covariance"]))
        .chain(photos.values().filter_map(|p| cov2(&p["covariance"])))
        .map(|c| svg::ellipse_axes(c.0, c.1, c.2).0)
        .fold(0.0f64, f64::max);
    let factor = if largest > 0.0 {
        nice(0.02 * (x1 - x0).max(y1 - y0) / largest)
    } else {
        1.0
    };
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{:.0}\" viewBox=\"0 0 {:.0} {:.0}\">",
        frame.width, frame.height, frame.width, frame.height
    );
    // A large block: every projection centre as a dot under the photos shown.
    for &(x, y) in &centres {
        let (cx, cy) = frame.map(x, y);
        let _ = write!(s, "<circle class=\"centre\" cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"1.2\"/>");
    }
    // Each photo's footprint and label in a colour of its own, so that the
    // outlines of overlapping photos can be told apart; none is the red,
    // green or orange of the points, centres and ellipses.
    const PALETTE: [&str; 6] = ["#1f77b4", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22"];
    let colour = |i: usize| PALETTE[i % PALETTE.len()];
    for (i, p) in photos.values().enumerate() {
        let pts: Vec<String> = p["footprint"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|c| Some(frame.map(f(&c[0])?, f(&c[1])?)))
            .map(|(a, b)| format!("{a:.1},{b:.1}"))
            .collect();
        if !pts.is_empty() {
            let _ = write!(
                s,
                "<polygon class=\"foot\" style=\"stroke:{}\" points=\"{}\"/>",
                colour(i),
                pts.join(" ")
            );
        }
    }
    for p in points.values() {
        let (Some(x), Some(y)) = (f(&p["X"]), f(&p["Y"])) else {
            continue;
        };
        let (cx, cy) = frame.map(x, y);
        match p["role"].as_str() {
            Some("control") => {
                let _ = write!(s, "<path class=\"control\" d=\"M{cx:.1},{:.1} l4,7 h-8 z\"/>", cy - 4.5);
            }
            Some("check") => {
                let _ = write!(
                    s,
                    "<rect class=\"check\" x=\"{:.1}\" y=\"{:.1}\" width=\"6\" height=\"6\"/>",
                    cx - 3.0,
                    cy - 3.0
                );
            }
            _ => {
                let _ = write!(s, "<circle class=\"tie\" cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"1.6\"/>");
            }
        }
        // A large block's tie points are a sample: dots, no ellipses.
        let sampled_tie = !centres.is_empty() && p["role"] == "tie";
        if let (false, Some(c)) = (sampled_tie, cov2(&p["covariance"])) {
            ellipse(&mut s, &frame, x, y, c, factor, "ell");
        }
    }
    for (i, (id, p)) in photos.iter().enumerate() {
        let (Some(x), Some(y)) = (f(&p["X0"]), f(&p["Y0"])) else {
            continue;
        };
        let (cx, cy) = frame.map(x, y);
        let _ = write!(s, "<circle class=\"centre\" cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"3.5\"/><text class=\"small\" style=\"fill:{}\" x=\"{:.1}\" y=\"{:.1}\">{}</text>", colour(i), cx + 5.0, cy - 5.0, escape(id));
        if let Some(c) = cov2(&p["covariance"]) {
            ellipse(&mut s, &frame, x, y, c, factor, "ellc");
        }
    }
    let bar = nice(0.2 * (x1 - x0).max(1e-9));
    scale_bar(&mut s, &frame, bar, &format!("{bar} (object units)"));
    s.push_str("</svg>");
    let _ = write!(
        h,
        "<h2>Plan view</h2>{s}<p class=\"small\">Projection centres (green dots, labelled), control (red triangles), check (blue squares) and tie points (grey dots); 1σ error ellipses of the points in orange and of the projection centres in green, exaggerated ×{factor}; outlines: the measured part of each photo's footprint at the mean point height, in the colour of the photo's label.{}</p>",
        if centres.is_empty() {
            String::new()
        } else {
            format!(
                " All {} projection centres are dots; the {} photos shown are labelled, with their footprints.",
                centres.len(),
                photos.len()
            )
        }
    );
}

fn orientation_tables(h: &mut String, r: &Value, unit: &str) {
    let Some(photos) = r["photos"].as_object() else { return };
    let names: Vec<&str> = match r["rotation"].as_str() {
        Some("pok") => vec!["X0", "Y0", "Z0", "phi", "omega", "kappa"],
        Some("quaternion") => vec!["X0", "Y0", "Z0", "q0", "q1", "q2", "q3"],
        _ => vec!["X0", "Y0", "Z0", "omega", "phi", "kappa"],
    };
    let au = if r["rotation"] == "quaternion" {
        "-".to_string()
    } else {
        unit.to_string()
    };
    h.push_str("<h2>Exterior orientation</h2><table><tr><th class=\"l\">photo</th>");
    for (i, n) in names.iter().enumerate() {
        let u = if i < 3 { "m" } else { au.as_str() };
        let _ = write!(h, "<th>{n} [{u}]</th><th>σ</th>");
    }
    h.push_str("</tr>");
    for (id, p) in photos {
        let _ = write!(h, "<tr><td class=\"l\">{}</td>", escape(id));
        for (i, n) in names.iter().enumerate() {
            let _ = write!(
                h,
                "<td>{}</td><td>{}</td>",
                fmt(&p[*n], if i < 3 { 4 } else { 6 }),
                fmt_std(&p["std"][*n])
            );
        }
        h.push_str("</tr>");
    }
    h.push_str("</table>");
    if let Some(cams) = r["cameras"].as_object() {
        h.push_str("<h2>Interior orientation</h2><table><tr><th class=\"l\">camera</th><th class=\"l\">parameter</th><th>value</th><th>σ</th><th class=\"l\">estimated</th></tr>");
        for (id, c) in cams {
            let est: Vec<&str> = c["estimated"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|v| v.as_str())
                .collect();
            for n in ["c", "x0", "y0", "k1", "k2", "k3", "p1", "p2"] {
                let e = est.contains(&n);
                if !e && c[n].as_f64() == Some(0.0) && !["c", "x0", "y0"].contains(&n) {
                    continue;
                }
                let _ = write!(h, "<tr><td class=\"l\">{}</td><td class=\"l\">{n}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>", escape(id), c[n].as_f64().map(|v| format!("{v:.6e}")).unwrap_or_default(), fmt_std(&c["std"][n]), if e { "yes" } else { "fixed" });
            }
        }
        h.push_str("</table>");
    }
}

fn heat_map(h: &mut String, r: &Value, unit: &str) {
    let Some(cams) = r["cameras"].as_object() else { return };
    let _ = unit;
    for (id, c) in cams {
        let Some(corr) = c["correlation_with_photos"].as_object() else {
            continue;
        };
        let est: Vec<&str> = c["estimated"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|v| v.as_str())
            .collect();
        let _ = write!(h, "<h2>Correlations of camera {} with the exterior orientations</h2><table><tr><th class=\"l\">photo</th><th class=\"l\"></th>", escape(id));
        let cols = orientation_names(r);
        for c in &cols {
            let _ = write!(h, "<th>{c}</th>");
        }
        h.push_str("</tr>");
        for (photo, m) in corr {
            for (i, p) in est.iter().enumerate() {
                let _ = write!(
                    h,
                    "<tr><td class=\"l\">{}</td><td class=\"l\">{p}</td>",
                    if i == 0 { escape(photo) } else { String::new() }
                );
                for j in 0..cols.len() {
                    let v = m[i][j].as_f64().unwrap_or(0.0);
                    let (hue, a) = (if v >= 0.0 { 0 } else { 220 }, v.abs().min(1.0));
                    let _ = write!(h, "<td style=\"background:hsla({hue},80%,50%,{a:.2})\">{v:.2}</td>");
                }
                h.push_str("</tr>");
            }
        }
        h.push_str("</table><p class=\"small\">Red: positive, blue: negative.</p>");
    }
}

/// X0, Y0, Z0 and the names of the results' rotation parameters (omega,
/// phi, kappa for opk), in the order of the covariance blocks.
fn orientation_names(r: &Value) -> Vec<&'static str> {
    let kind: RotationKind = r["rotation"].as_str().and_then(|k| k.parse().ok()).unwrap_or_default();
    ["X0", "Y0", "Z0"]
        .into_iter()
        .chain(kind.param_names().iter().copied())
        .collect()
}

fn residual_plots(h: &mut String, r: &Value) {
    let Some(obs) = r["observations"].as_array() else {
        return;
    };
    let vmax = obs
        .iter()
        .filter_map(|o| Some(f(&o["vx"])?.hypot(f(&o["vy"])?)))
        .fold(0.0f64, f64::max);
    // Panels in the order photos first appear; only photos the results
    // hold (a large block's subset keeps the worst observations of others).
    let photos = r["photos"].as_object();
    let mut by_photo: Vec<(String, Vec<&Value>)> = Vec::new();
    let mut slot: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    for o in obs {
        let id = o["photo"].as_str().unwrap_or("");
        if photos.is_some_and(|p| !p.contains_key(id)) {
            continue;
        }
        let k = *slot.entry(id).or_insert_with(|| {
            by_photo.push((id.to_string(), Vec::new()));
            by_photo.len() - 1
        });
        by_photo[k].1.push(o);
    }
    let mut extent = 0.0f64;
    for o in obs {
        extent = extent
            .max(f(&o["x"]).unwrap_or(0.0).abs())
            .max(f(&o["y"]).unwrap_or(0.0).abs());
    }
    let factor = if vmax > 0.0 { nice(0.12 * extent / vmax) } else { 1.0 };
    let _ = write!(h, "<h2>Residuals per photo</h2><p class=\"small\">Residual vectors v = computed − measured, exaggerated ×{factor} (photo units; the same scale in every photo); red: flagged by data snooping.</p><div class=\"grid\">");
    let ext = extent.max(1e-9) * 1.05;
    for (id, list) in by_photo {
        let frame = Frame::new(-ext, ext, -ext, ext, 240.0, 8.0);
        let mut s = String::new();
        let _ = write!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{:.0}\" viewBox=\"0 0 {:.0} {:.0}\">",
            frame.width, frame.height, frame.width, frame.height
        );
        let (ax, ay) = frame.map(-ext, ext);
        let (bx, by) = frame.map(ext, -ext);
        let _ = write!(
            s,
            "<rect class=\"frame\" x=\"{ax:.1}\" y=\"{ay:.1}\" width=\"{:.1}\" height=\"{:.1}\"/>",
            bx - ax,
            by - ay
        );
        for o in &list {
            let (Some(x), Some(y), Some(vx), Some(vy)) = (f(&o["x"]), f(&o["y"]), f(&o["vx"]), f(&o["vy"])) else {
                continue;
            };
            let (px, py) = frame.map(x, y);
            let class = if o["flagged"].as_bool() == Some(true) {
                "flag"
            } else {
                "res"
            };
            let _ = write!(s, "<circle class=\"tie\" cx=\"{px:.1}\" cy=\"{py:.1}\" r=\"1\"/>");
            arrow(
                &mut s,
                px,
                py,
                vx * factor * frame.scale(),
                -vy * factor * frame.scale(),
                class,
            );
        }
        s.push_str("</svg>");
        let _ = write!(
            h,
            "<div class=\"photo\"><div>photo {} ({} points)</div>{s}</div>",
            escape(&id),
            list.len()
        );
    }
    h.push_str("</div>");
}

fn snooping(h: &mut String, r: &Value) {
    let Some(obs) = r["observations"].as_array() else {
        return;
    };
    let mut w: Vec<(f64, &Value)> = obs
        .iter()
        .map(|o| {
            let m = o["w"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|v| v.as_f64())
                .fold(0.0f64, |a, b| a.max(b.abs()));
            (m, o)
        })
        .collect();
    w.sort_by(|a, b| b.0.total_cmp(&a.0));
    // The total from the results (a large block's subset holds only the worst).
    let flagged = r["snooping"]["flagged"]
        .as_u64()
        .map(|n| n as usize)
        .unwrap_or_else(|| obs.iter().filter(|o| o["flagged"].as_bool() == Some(true)).count());
    let _ = write!(
        h,
        "<h2>Data snooping</h2><p>Baarda's w-test per coordinate, α = {}, critical |w| = {}: <span id=\"flagged\" class=\"{}\">{flagged} observation(s) flagged</span>.</p><table><tr><th class=\"l\">photo</th><th class=\"l\">point</th><th>vx [photo units]</th><th>vy [photo units]</th><th>r_x</th><th>r_y</th><th>w_x</th><th>w_y</th><th class=\"l\"></th></tr>",
        r["snooping"]["alpha"],
        fmt(&r["snooping"]["critical_w"], 2),
        if flagged > 0 { "bad" } else { "ok" }
    );
    for (_, o) in w.iter().take(15) {
        let _ = write!(
            h,
            "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>",
            escape(o["photo"].as_str().unwrap_or("")),
            escape(o["point"].as_str().unwrap_or("")),
            fmt(&o["vx"], 4),
            fmt(&o["vy"], 4),
            fmt(&o["redundancy"][0], 3),
            fmt(&o["redundancy"][1], 3),
            fmt(&o["w"][0], 2),
            fmt(&o["w"][1], 2),
            if o["flagged"].as_bool() == Some(true) { "<span class=\"bad\">suspect</span>" } else { "" }
        );
    }
    h.push_str("</table>");
}

fn points_table(h: &mut String, r: &Value) {
    let Some(points) = r["points"].as_object() else { return };
    if let Some(rmse) = r["check_rmse"].as_object() {
        let _ = write!(
            h,
            "<h2>Check points</h2><p id=\"check_rmse\">RMSE of adjusted minus known coordinates: X {} m, Y {} m, Z {} m.</p><table><tr><th class=\"l\">point</th><th>dX [m]</th><th>dY [m]</th><th>dZ [m]</th></tr>",
            fmt(&rmse["X"], 4),
            fmt(&rmse["Y"], 4),
            fmt(&rmse["Z"], 4)
        );
        for (id, p) in points {
            if let Some(d) = p["check_difference"].as_object() {
                let _ = write!(
                    h,
                    "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                    escape(id),
                    fmt(&d["dX"], 4),
                    fmt(&d["dY"], 4),
                    fmt(&d["dZ"], 4)
                );
            }
        }
        h.push_str("</table>");
    }
    // A large block lists its control and check points (the ties are in
    // the points table beside).
    let subset = r["subset"].is_object();
    h.push_str(if subset {
        "<h2>Control and check points</h2><table>"
    } else {
        "<h2>Object points</h2><table>"
    });
    h.push_str("<tr><th class=\"l\">point</th><th class=\"l\">role</th><th>X [m]</th><th>Y [m]</th><th>Z [m]</th><th>σX</th><th>σY</th><th>σZ</th><th>rays</th></tr>");
    for (id, p) in points {
        if subset && p["role"] == "tie" {
            continue;
        }
        let _ = write!(
            h,
            "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(id),
            escape(p["role"].as_str().unwrap_or("")),
            fmt(&p["X"], 4),
            fmt(&p["Y"], 4),
            fmt(&p["Z"], 4),
            fmt_std(&p["std"][0]),
            fmt_std(&p["std"][1]),
            fmt_std(&p["std"][2]),
            p["rays"]
        );
    }
    h.push_str("</table>");
}

fn findings(h: &mut String, r: &Value) {
    let list = r["findings"].as_array().cloned().unwrap_or_default();
    h.push_str("<h2>Findings of the check</h2>");
    if list.is_empty() {
        h.push_str("<p>None.</p>");
        return;
    }
    h.push_str("<ul>");
    for fnd in list {
        let class = if fnd["severity"] == "error" { "bad" } else { "warn" };
        let _ = write!(
            h,
            "<li class=\"{class}\">{}: {}</li>",
            escape(fnd["severity"].as_str().unwrap_or("")),
            escape(fnd["message"].as_str().unwrap_or(""))
        );
    }
    h.push_str("</ul>");
}
