//! The HTML report: well-formed, self-contained, numbers equal to the
//! results JSON, and its snapshot (`UPDATE_SNAPSHOTS=1` rewrites it).
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests")
}

/// The report of results given as JSON (the tests edit the fixture's JSON).
fn html_report(r: &serde_json::Value, title: &str) -> String {
    colinear_report::html_report(&serde_json::from_value(r.clone()).unwrap(), title)
}

fn fixture() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir().join("fixtures/pair.results.json")).unwrap()).unwrap()
}

#[test]
fn report_is_well_formed_xhtml() {
    let html = html_report(&fixture(), "pair.toml");
    let doc = roxmltree::Document::parse_with_options(
        &html,
        roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("not well-formed: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "html");
    assert!(
        doc.descendants().filter(|n| n.has_tag_name("svg")).count() >= 3,
        "plan view and residual plots"
    );
    assert!(doc.descendants().any(|n| n.has_tag_name("ellipse")), "error ellipses");
}

#[test]
fn report_references_nothing_external() {
    let html = html_report(&fixture(), "pair.toml");
    for bad in ["<script", "<link", "src=", "url(", "@import", "<img", "<iframe"] {
        assert!(!html.contains(bad), "contains {bad}");
    }
    // The only URIs are XML namespace names, which are not fetched.
    let uris: Vec<&str> = html
        .match_indices("http")
        .map(|(i, _)| &html[i..(i + 40).min(html.len())])
        .collect();
    assert!(uris.iter().all(|u| u.starts_with("http://www.w3.org/")), "{uris:?}");
}

#[test]
fn numbers_equal_those_of_the_json() {
    let r = fixture();
    let html = html_report(&r, "pair.toml");
    let doc = roxmltree::Document::parse_with_options(
        &html,
        roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        },
    )
    .unwrap();
    let cell = |id: &str| {
        doc.descendants()
            .find(|n| n.attribute("id") == Some(id))
            .and_then(|n| n.text())
            .unwrap_or("")
            .to_string()
    };
    assert_eq!(cell("sigma0"), format!("{:.6}", r["sigma0"].as_f64().unwrap()));
    for k in ["equations", "unknowns", "redundancy"] {
        assert_eq!(cell(k), r[k].to_string(), "{k}");
    }
    assert_eq!(cell("verdict"), r["verdict"].as_str().unwrap().replace('_', " "));
    for (id, p) in r["photos"].as_object().unwrap() {
        let x0 = format!("{:.4}", p["X0"].as_f64().unwrap());
        let kappa = format!("{:.6}", p["kappa"].as_f64().unwrap());
        assert!(
            html.contains(&format!("<td>{x0}</td>")) && html.contains(&format!("<td>{kappa}</td>")),
            "photo {id}"
        );
    }
    let rmse = format!("Z {:.4} m", r["check_rmse"]["Z"].as_f64().unwrap());
    assert!(html.contains(&rmse));
}

#[test]
fn report_matches_its_snapshot() {
    let html = html_report(&fixture(), "pair.toml");
    let path = dir().join("snapshots/pair.report.html");
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() || !path.exists() {
        std::fs::write(&path, &html).unwrap();
    }
    let want = std::fs::read_to_string(&path).unwrap();
    assert!(
        html == want,
        "the report differs from {} (UPDATE_SNAPSHOTS=1 to accept)",
        path.display()
    );
}

#[test]
fn a_run_that_did_not_converge_reports_its_history_only() {
    let mut r = fixture();
    r["converged"] = serde_json::json!(false);
    r["termination"] = serde_json::json!("max_iterations");
    let html = html_report(&r, "pair.toml");
    assert!(html.contains("did not converge"));
    assert!(!html.contains("Plan view"));
}

#[test]
fn interior_exterior_correlations_render_as_a_heat_map() {
    let mut r = fixture();
    let cam = r["cameras"].as_object_mut().unwrap().values_mut().next().unwrap();
    cam["estimated"] = serde_json::json!(["c"]);
    cam["correlation_with_photos"] = serde_json::json!({"101": [[0.1, -0.2, 0.97, 0.0, 0.05, -0.5]]});
    let html = html_report(&r, "pair.toml");
    assert!(html.contains("Correlations of camera"));
    assert!(html.contains("hsla(0,80%,50%,0.97)\">0.97"), "positive, strong");
    assert!(html.contains("hsla(220,80%,50%,0.50)\">-0.50"), "negative");
}

/// #13 item 11: the heat map named the rotation parameters r1..r3.
#[test]
fn the_correlation_heat_map_names_the_rotation_parameters() {
    let mut r = fixture();
    let cam = r["cameras"].as_object_mut().unwrap().values_mut().next().unwrap();
    cam["estimated"] = serde_json::json!(["c"]);
    cam["correlation_with_photos"] = serde_json::json!({"101": [[0.1, 0.2, 0.99, 0.0, 0.0, 0.0]]});
    let html = html_report(&r, "pair.toml");
    for name in ["X0", "Z0", "omega", "phi", "kappa"] {
        assert!(html.contains(&format!("<th>{name}</th>")), "{name}");
    }
    assert!(!html.contains("<th>r1</th>"));
    r["rotation"] = serde_json::json!("pok");
    r["photo_parameters"] = serde_json::json!(["X0", "Y0", "Z0", "phi", "omega", "kappa"]);
    let html = html_report(&r, "pair.toml");
    let (phi, omega) = (html.find("<th>phi</th>").unwrap(), html.find("<th>omega</th>").unwrap());
    assert!(phi < omega, "phi-omega-kappa order");
}

/// A parameter tied to another (fy to fx with a fixed aspect ratio) has a
/// standard deviation but is no unknown of its own: "tied", not "fixed".
#[test]
fn a_tied_parameter_is_reported_as_tied() {
    let mut r = fixture();
    let cam = r["cameras"].as_object_mut().unwrap().values_mut().next().unwrap();
    cam["estimated"] = serde_json::json!(["c"]);
    cam["std"]["c"] = serde_json::json!(0.01);
    cam["std"]["x0"] = serde_json::json!(0.01);
    let html = html_report(&r, "pair.toml");
    assert!(html.contains(">tied<"), "x0 has a sigma, and is not estimated");
    assert!(html.contains(">yes<") && html.contains(">fixed<"));
}

/// #17 item 1: the report says what holds the datum (a COLMAP model's free
/// network: a photo and one coordinate of another fixed).
#[test]
fn the_report_says_what_holds_the_datum() {
    let mut r = fixture();
    r["datum"] = serde_json::json!({
        "control_points": 0, "weighted_control_points": 0, "photos_with_priors": 0,
        "fixed_photos": ["img1.png"], "fixed_components": {"img2.png": ["X0"]}
    });
    let html = html_report(&r, "pair.toml");
    assert!(
        html.contains("photo img1.png fixed; X0 of photo img2.png fixed (the standard deviations refer to it)"),
        "{html}"
    );
}

/// #17 item 3: a project in a CRS says which, and where it was adjusted.
#[test]
fn the_report_names_the_crs_of_the_coordinates() {
    let mut r = fixture();
    assert!(!html_report(&r, "pair.toml").contains("id=\"frame\""));
    r["frame"] = serde_json::json!({
        "crs": "EPSG:32632", "name": "WGS 84 / UTM zone 32N",
        "origin": {"X": 512000.0, "Y": 5316000.0, "Z": 450.0},
        "latitude": 47.99, "longitude": 9.16, "height": 450.0
    });
    let html = html_report(&r, "pair.toml");
    assert!(
        html.contains(
            "EPSG:32632 (WGS 84 / UTM zone 32N); adjusted in the topocentric frame at 47.990000° N 9.160000° E 450.0 m"
        ),
        "{html}"
    );
}

/// #18: a line scanner's strips and fixes render (track, correction plot,
/// table), and inline results with many points draw their tie points as
/// dots and list only control and check points.
#[test]
fn strips_render_and_many_inline_points_are_summarised() {
    let mut r = fixture();
    let fix = |t: f64| {
        serde_json::json!({
            "time": t, "X0": 100.0 * t, "Y0": 0.0, "Z0": 1000.0, "omega": 0.0, "phi": 0.0, "kappa": 0.0,
            "correction": {"X0": 0.01, "Y0": 0.0, "Z0": -0.02, "about_X": 1e-4 * t, "about_Y": 0.0, "about_Z": -1e-4},
            "std": {"X0": 0.05, "Y0": 0.05, "Z0": 0.05, "about_X": 2e-4, "about_Y": 2e-4, "about_Z": 3e-4}
        })
    };
    r["photos"] = serde_json::json!({});
    r["strips"] = serde_json::json!({"S7": {"camera": "ads", "fixes": [fix(0.0), fix(2.0), fix(4.0)]}});
    let html = html_report(&r, "flight.toml");
    assert!(
        html.contains("<h2>Orientation fixes</h2>") && html.contains("strip S7: attitude correction"),
        "{html}"
    );
    assert!(html.contains("class=\"track\""));
    assert!(!html.contains("Residuals per photo"));
    let points = r["points"].as_object().unwrap().clone();
    let (id, tie) = points.iter().find(|(_, p)| p["role"] == "tie").unwrap();
    let ellipses = |h: &str| h.matches("class=\"ell\"").count();
    let few = html_report(&r, "flight.toml");
    let mut many = points.clone();
    for k in 0..2100 {
        many.insert(format!("{id}_{k}"), tie.clone());
    }
    r["points"] = serde_json::Value::Object(many);
    let html = html_report(&r, "flight.toml");
    assert!(html.contains("tie points are dots without ellipses"), "{html}");
    let ties = points.values().filter(|p| p["role"] == "tie").count();
    assert!(ties > 0 && ellipses(&few) == points.len());
    assert_eq!(
        ellipses(&html),
        points.len() - ties,
        "every tie point's ellipse is left out"
    );
    assert!(html.contains("<h2>Control and check points</h2>") && !html.contains(&format!(">{id}_7<")));
}
