//! The command line as a user meets it: the README's example, bad input,
//! exit statuses, atomic output.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn colinear() -> Command {
    Command::new(env!("CARGO_BIN_EXE_colinear"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("colinear-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn readme_example_projects_every_point_into_both_photos() {
    let out = colinear()
        .arg("project")
        .arg(repo().join("examples/projection/project.toml"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<_> = text.lines().collect();
    assert_eq!(lines[0], "photo,point,x,y");
    assert_eq!(lines.len(), 1 + 2 * 5);
    // Every point lands inside the 230 mm × 230 mm format.
    for l in &lines[1..] {
        let f: Vec<_> = l.split(',').collect();
        let (x, y): (f64, f64) = (f[2].parse().unwrap(), f[3].parse().unwrap());
        assert!(x.abs() < 115.0 && y.abs() < 115.0, "{l}");
    }
}

#[test]
fn json_output_is_written_atomically_to_a_file() {
    let d = tmpdir("json");
    let target = d.join("xy.json");
    let out = colinear()
        .args(["project", "--format", "json", "-o"])
        .arg(&target)
        .arg(repo().join("examples/projection/project.toml"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&target).unwrap()).unwrap();
    assert_eq!(v["projected"].as_array().unwrap().len(), 10);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_input_exits_2_with_file_line_and_id_and_writes_nothing() {
    let d = tmpdir("bad");
    let project = d.join("p.toml");
    std::fs::write(&project, "[[camera]]\nid = \"k\"\nc = -1.0\n").unwrap();
    let target = d.join("out.csv");
    std::fs::write(&target, "previous\n").unwrap();
    let out = colinear()
        .arg("project")
        .arg(&project)
        .arg("-o")
        .arg(&target)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("p.toml:1") && err.contains("camera k"), "{err}");
    assert_eq!(err.lines().count(), 1, "one-line reason: {err}");
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "previous\n");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn missing_file_and_garbage_are_errors_not_panics() {
    let out = colinear().args(["project", "/nonexistent.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let d = tmpdir("garbage");
    let project = d.join("g.toml");
    std::fs::write(&project, [0xffu8, 0xfe, 0x00, 0x12, 0x80]).unwrap();
    let out = colinear().arg("project").arg(&project).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
    std::fs::remove_dir_all(&d).unwrap();
}

fn copy_example(name: &str) -> PathBuf {
    let d = tmpdir(name);
    for f in ["project.toml", "observations.csv"] {
        std::fs::copy(repo().join("examples/aerial").join(f), d.join(f)).unwrap();
    }
    d
}

#[test]
fn adjust_writes_results_beside_the_project() {
    let d = copy_example("adjust");
    let out = colinear().arg("adjust").arg(d.join("project.toml")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("SIGMA0") && text.contains("VERDICT   controllable"),
        "{text}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("project.results.json")).unwrap()).unwrap();
    assert_eq!(v["schema"], "colinear.results/2");
    assert_eq!(v["converged"], true);
    assert_eq!(v["verdict"], "controllable");
    assert_eq!(v["angle_unit"], "gon");
    assert_eq!(v["rotation"], "opk");
    let (n, u, r) = (
        v["equations"].as_i64().unwrap(),
        v["unknowns"].as_i64().unwrap(),
        v["redundancy"].as_i64().unwrap(),
    );
    assert_eq!(r, n - u);
    assert!(v["sigma0"].as_f64().unwrap() > 0.8 && v["sigma0"].as_f64().unwrap() < 1.2);
    let p = &v["photos"]["101"];
    for k in ["X0", "Y0", "Z0", "omega", "phi", "kappa"] {
        assert!(p[k].is_number() && p["std"][k].as_f64().unwrap() > 0.0, "{k}");
    }
    let obs = v["observations"].as_array().unwrap();
    assert_eq!(
        obs.len() as i64 * 2 + 3 * 7,
        n,
        "2 per observation + 3 per weighted control point"
    );
    for o in obs {
        assert!(o["vx"].is_number() && o["redundancy"][0].as_f64().unwrap() <= 1.0 && o["flagged"].is_boolean());
    }
    assert!(v["check_rmse"]["Z"].as_f64().unwrap() > 0.0);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn check_prints_the_verdict_as_json() {
    let d = copy_example("check");
    let out = colinear()
        .args(["check", "--json"])
        .arg(d.join("project.toml"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["verdict"], "controllable");
    for k in ["equations", "unknowns", "redundancy", "findings"] {
        assert!(!v[k].is_null(), "{k}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn not_solvable_exits_3_and_writes_nothing() {
    let d = copy_example("unsolvable");
    // Drop all control: no datum.
    let text = std::fs::read_to_string(d.join("project.toml")).unwrap();
    let no_control = text.replace("sigma = [0.02, 0.02, 0.04]", "role = \"check\"");
    std::fs::write(d.join("project.toml"), no_control).unwrap();
    let out = colinear().arg("adjust").arg(d.join("project.toml")).output().unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("no datum"), "{err}");
    assert_eq!(err.lines().count(), 1);
    assert!(!d.join("project.results.json").exists());
    let out = colinear().args(["check"]).arg(d.join("project.toml")).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn not_converged_exits_4_with_the_history() {
    let d = copy_example("noconv");
    let out = colinear()
        .args(["adjust", "--max-iterations", "1", "--quiet"])
        .arg(d.join("project.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(4));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("project.results.json")).unwrap()).unwrap();
    assert_eq!(v["converged"], false);
    assert_eq!(v["history"].as_array().unwrap().len(), 1);
    assert!(
        v.get("photos").is_none(),
        "no estimates from a run that did not converge"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_observations_name_file_line_and_ids() {
    let cases = [
        ("101,NOPE,1.0,2.0,0.005\n", "unknown point NOPE", 2),
        ("999,P000,1.0,2.0,0.005\n", "unknown photo 999", 2),
        ("101,P003,abc,2.0,0.005\n", "\"abc\" is not a finite number", 2),
        ("101,P003,NaN,2.0,0.005\n", "is not a finite number", 2),
    ];
    for (row, want, status) in cases {
        let d = copy_example("badobs");
        std::fs::write(d.join("observations.csv"), format!("photo,point,x,y,sigma\n{row}")).unwrap();
        let out = colinear().arg("adjust").arg(d.join("project.toml")).output().unwrap();
        assert_eq!(out.status.code(), Some(status));
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(err.contains("observations.csv:2") && err.contains(want), "{row}: {err}");
        assert!(!d.join("project.results.json").exists());
        std::fs::remove_dir_all(&d).unwrap();
    }
    // A point measured twice in one photo.
    let d = copy_example("dupobs");
    let csv = std::fs::read_to_string(d.join("observations.csv")).unwrap();
    let second = csv.lines().nth(1).unwrap().to_string();
    std::fs::write(d.join("observations.csv"), format!("{csv}{second}\n")).unwrap();
    let out = colinear().arg("adjust").arg(d.join("project.toml")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("measured twice"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn empty_project_is_not_solvable_not_a_panic() {
    let d = tmpdir("empty");
    std::fs::write(d.join("p.toml"), "").unwrap();
    let out = colinear().arg("adjust").arg(d.join("p.toml")).output().unwrap();
    assert!(matches!(out.status.code(), Some(2) | Some(3)), "{:?}", out.status);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn full_covariance_on_request() {
    let d = copy_example("fullcov");
    let out = colinear()
        .args(["adjust", "--quiet", "--full-covariance"])
        .arg(d.join("project.toml"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("project.results.json")).unwrap()).unwrap();
    let names = v["covariance"]["parameters"].as_array().unwrap();
    let m = v["covariance"]["matrix"].as_array().unwrap();
    assert_eq!(names.len() as i64, v["unknowns"].as_i64().unwrap());
    assert_eq!(m.len(), names.len());
    assert_eq!(names[0], "photo 101 X0");
    // The diagonal agrees with the per-photo standard deviation.
    let sd = v["photos"]["101"]["std"]["X0"].as_f64().unwrap();
    assert!((m[0][0].as_f64().unwrap().sqrt() - sd).abs() < 1e-12 * sd.max(1.0));
    let corr = v["photos"]["101"]["correlation"].as_array().unwrap();
    assert_eq!(corr.len(), 6);
    assert!((corr[2][2].as_f64().unwrap() - 1.0).abs() < 1e-12);
    std::fs::remove_dir_all(&d).unwrap();
}

/// Writes CSV inputs for the task commands from a noise-free synthetic block.
fn task_inputs(name: &str) -> (PathBuf, colinear_photogrammetry::synthetic::Synthetic) {
    use colinear_photogrammetry::synthetic::{aerial, AerialConfig};
    use colinear_photogrammetry::PointRole;
    let d = tmpdir(name);
    let s = aerial(
        &AerialConfig {
            noise: 0.0,
            strips: 1,
            photos_per_strip: 3,
            point_spacing: 200.0,
            ..AerialConfig::default()
        },
        3,
    );
    let mut control = String::from("id,X,Y,Z\n");
    for (p, t) in s.block.points().iter().zip(&s.truth.points) {
        if p.role == PointRole::Control || p.id.as_str().ends_with('0') {
            control.push_str(&format!("{},{},{},{}\n", p.id, t.x, t.y, t.z));
        }
    }
    std::fs::write(d.join("control.csv"), control).unwrap();
    let mut obs = String::from("photo,point,x,y\n");
    for o in s.block.observations() {
        obs.push_str(&format!(
            "{},{},{},{}\n",
            o.photo, o.point, o.xy_in_photo.x, o.xy_in_photo.y
        ));
    }
    std::fs::write(d.join("obs.csv"), obs).unwrap();
    let mut orient = String::from("photo,X0,Y0,Z0,omega,phi,kappa\n");
    for (p, t) in s.block.photos().iter().zip(&s.truth.photos) {
        use colinear_geometry::Rotation;
        let o = colinear_geometry::Opk::try_from_matrix(t.object_from_photo.as_matrix()).unwrap();
        let c = t.centre_in_object;
        orient.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            p.id,
            c.x,
            c.y,
            c.z,
            o.omega.to_degrees(),
            o.phi.to_degrees(),
            // in [0°, 360°), as many programs write kappa
            o.kappa.to_degrees().rem_euclid(360.0)
        ));
    }
    std::fs::write(d.join("orient.csv"), orient).unwrap();
    (d, s)
}

#[test]
fn resect_intersect_and_monoplot_commands() {
    let (d, s) = task_inputs("tasks");
    let cam = "c=153,x0=0,y0=0";
    let out = colinear()
        .args(["resect", "--camera", cam, "--format", "json", "--control"])
        .arg(d.join("control.csv"))
        .arg("--photo-points")
        .arg(d.join("obs.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for (row, t) in rows.iter().zip(&s.truth.photos) {
        assert!(
            (row["X0"].as_f64().unwrap() - t.centre_in_object.x).abs() < 1e-5,
            "{row}"
        );
        assert!(row["verdict"].as_str().unwrap().contains("control"));
    }
    // The orientations are in degrees; read as radians (the default) they
    // are refused, naming the row and the likely unit.
    let out = colinear()
        .args(["intersect", "--camera", cam, "--orientations"])
        .arg(d.join("orient.csv"))
        .arg("--photo-points")
        .arg(d.join("obs.csv"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("orient.csv:2: photo") && err.contains("more than a full turn") && err.contains("deg or gon"),
        "{err}"
    );
    let out = colinear()
        .args(["intersect", "--camera", cam, "--angle-unit", "deg", "--orientations"])
        .arg(d.join("orient.csv"))
        .arg("--photo-points")
        .arg(d.join("obs.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("point,rays,X,Y,Z,sX,sY,sZ"));
    let first = text.lines().nth(1).unwrap();
    let id = first.split(',').next().unwrap();
    let k = s.block.points().iter().position(|p| p.id.as_str() == id).unwrap();
    let x: f64 = first.split(',').nth(2).unwrap().parse().unwrap();
    assert!((x - s.truth.points[k].x).abs() < 1e-5, "{first}");
    let out = colinear()
        .args([
            "monoplot",
            "--camera",
            cam,
            "--z",
            "-10",
            "--format",
            "json",
            "--angle-unit",
            "deg",
            "--orientations",
        ])
        .arg(d.join("orient.csv"))
        .arg("--photo-points")
        .arg(d.join("obs.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v[0]["Z"].as_f64().unwrap(), -10.0);
    // Bad camera argument: exit 2 with the reason.
    let out = colinear()
        .args([
            "intersect",
            "--camera",
            "f=153",
            "--orientations",
            "x",
            "--photo-points",
            "y",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--camera"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn text_report_of_the_pair_matches_its_snapshot() {
    let d = tmpdir("snap");
    for f in ["project.toml", "observations.csv"] {
        std::fs::copy(repo().join("examples/pair").join(f), d.join(f)).unwrap();
    }
    let out = colinear()
        .args(["adjust", "--no-report"])
        .arg(d.join("project.toml"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let text: String = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("results written to"))
        .map(|l| format!("{l}\n"))
        .collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/pair.txt");
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() || !path.exists() {
        std::fs::write(&path, &text).unwrap();
    }
    assert!(
        text == std::fs::read_to_string(&path).unwrap(),
        "text report differs from {} (UPDATE_SNAPSHOTS=1 to accept)",
        path.display()
    );
    assert!(!d.join("project.report.html").exists(), "--no-report");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn report_command_renders_saved_results_and_adjust_writes_one() {
    let d = copy_example("report");
    let out = colinear()
        .args(["adjust", "--quiet"])
        .arg(d.join("project.toml"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let first = std::fs::read_to_string(d.join("project.report.html")).unwrap();
    std::fs::remove_file(d.join("project.report.html")).unwrap();
    let out = colinear()
        .arg("report")
        .arg(d.join("project.results.json"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let again = std::fs::read_to_string(d.join("project.report.html")).unwrap();
    assert_eq!(first, again, "the report from saved results is the same report");
    std::fs::write(d.join("x.json"), "{\"a\": 1}").unwrap();
    let out = colinear().arg("report").arg(d.join("x.json")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a colinear results file"));
    // Results of the previous schema are refused by name, not by a missing field.
    std::fs::write(
        d.join("old.json"),
        "{\"schema\": \"colinear.results/1\", \"converged\": true}",
    )
    .unwrap();
    let out = colinear().arg("report").arg(d.join("old.json")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("colinear.results/1") && err.contains("colinear.results/2") && err.contains("adjust again"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn time_limit_ends_a_run_as_not_converged() {
    let d = copy_example("timelimit");
    let out = colinear()
        .args(["adjust", "--quiet", "--time-limit", "0"])
        .arg(d.join("project.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(4));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("project.results.json")).unwrap()).unwrap();
    assert_eq!(v["termination"], "time_limit");
    std::fs::remove_dir_all(&d).unwrap();
}

/// Killing a run at any moment leaves the previous results whole: the file
/// is either the old one or a complete new one, never a half-written one.
#[test]
fn a_killed_run_leaves_previous_outputs_intact() {
    let d = copy_example("kill");
    let results = d.join("project.results.json");
    let report = d.join("project.report.html");
    for delay_ms in [0u64, 5, 15, 30, 60] {
        // Outputs of an earlier run (colinear replaces only its own files).
        let previous_report = "<title>colinear: previous</title>\n";
        std::fs::write(&results, "{\"schema\": \"colinear.results/1\", \"previous\": true}\n").unwrap();
        std::fs::write(&report, previous_report).unwrap();
        let mut child = colinear()
            .args(["adjust", "--quiet", "--solver", "dense-normal"])
            .arg(d.join("project.toml"))
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = child.kill();
        let _ = child.wait();
        let text = std::fs::read_to_string(&results).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&text).unwrap_or_else(|e| panic!("half-written results after {delay_ms} ms: {e}"));
        assert!(v.get("previous").is_some() || v["converged"] == true);
        let html = std::fs::read_to_string(&report).unwrap();
        assert!(
            html == previous_report || html.ends_with("</html>\n"),
            "half-written report after {delay_ms} ms"
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bal_prints_the_iterations_and_the_summary_on_the_real_ladybug_problem() {
    let file = repo().join("testdata/reference/bal/problem-49-7776-pre.txt");
    let out = colinear()
        .args(["bal", "--max-iterations", "3", "--threads", "2"])
        .arg(&file)
        .output()
        .unwrap();
    // Stopped by the iteration limit: the summary, and exit 4.
    assert_eq!(out.status.code(), Some(4), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not converged after 3 iterations (max_iterations)"));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("49 cameras, 7776 points, 31843 observations"), "{text}");
    assert!(text.contains("initial cost 8.509124607e5"), "{text}");
    assert!(text.contains("termination  max_iterations"), "{text}");
    assert!(text.contains("31 observations with the point behind the camera at the start, kept (as Ceres does)"));
    for key in ["final cost", "wall time", "peak memory", "sigma0", "phases"] {
        assert!(text.contains(key), "{key} missing: {text}");
    }
    assert_eq!(text.lines().filter(|l| l.contains("  cost ")).count(), 3, "{text}");
    let d = tmpdir("bal-cov");
    let cov = d.join("cov.json");
    let out = colinear()
        .args(["bal", "--max-iterations", "1", "--drop-behind", "--covariance"])
        .arg(&cov)
        .arg(&file)
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("at the start, 31 dropped"), "{text}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&cov).unwrap()).unwrap();
    assert_eq!(v["schema"], "colinear.bal-covariance/1");
    assert_eq!(v["cameras"].as_array().unwrap().len(), 49);
    assert_eq!(v["points"].as_array().unwrap().len(), 7776);
    assert_eq!(v["datum"].as_array().unwrap().len(), 7);
    std::fs::remove_dir_all(&d).unwrap();
    assert!(text.contains("initial cost 8.508020903e5"), "{text}");
    // The dense reference is for small problems: refused here, by name.
    let out = colinear()
        .args(["bal", "--max-iterations", "1", "--solver", "dense-normal"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(4));
    assert!(String::from_utf8_lossy(&out.stderr).contains("exceed the reference's limit"));
    // A wall-clock limit of zero ends the run before its first iteration.
    let out = colinear()
        .args(["bal", "--time-limit", "0"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(4));
    assert!(String::from_utf8_lossy(&out.stdout).contains("termination  time_limit"));
}

#[test]
fn bal_with_a_bad_camera_index_exits_2_naming_the_line() {
    let d = tmpdir("bal-bad");
    let f = d.join("bad.txt");
    std::fs::write(&f, "1 1 1\n5 0 1.0 2.0\n0 0 0 0 0 -10 500 0 0\n0 0 0\n").unwrap();
    let out = colinear().arg("bal").arg(&f).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.txt") && err.contains(":2"), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn generate_writes_a_project_of_tables_that_checks() {
    let d = tmpdir("generate");
    let out = colinear()
        .args([
            "generate", "aerial", "--strips", "2", "--photos", "5", "--seed", "4", "-o",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in [
        "block.toml",
        "block.photos.csv",
        "block.points.csv",
        "block.observations.csv",
        "block.truth.csv",
    ] {
        assert!(d.join(f).exists(), "{f}");
    }
    let out = colinear().arg("check").arg(d.join("block.toml")).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("controllable"), "{text}");
    // Bad arguments: exit 2 with the reason.
    let out = colinear()
        .args(["generate", "aerial", "--forward-overlap", "1.2", "-o"])
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--forward-overlap"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A line scanner flight from the generator: check counts as the chapter
/// does, adjust writes results whose strips hold every fix, the report and
/// `project` work, and what is not offered is refused by name.
#[test]
fn a_generated_line_scanner_flight_checks_adjusts_and_projects() {
    let d = tmpdir("line-scanner");
    let out = colinear()
        .args([
            "generate",
            "line-scanner",
            "--seconds",
            "20",
            "--point-spacing",
            "300",
            "-o",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let project = d.join("flight.toml");
    let out = colinear().arg("check").arg(&project).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let check: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // 2 strips of 11 fixes: 7 unknowns and 1 condition each.
    assert_eq!(check["conditions"], 22);
    let out = colinear()
        .arg("adjust")
        .arg(&project)
        .arg("--timings")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && text.contains("STRIPS"), "{text}{err}");
    // The engine's parts, as for frames (bench/line_scanner.sh reads them).
    assert!(
        err.contains("TIMINGS") && err.contains("reduced solve") && err.contains("statistics"),
        "{err}"
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("flight.results.json")).unwrap()).unwrap();
    assert_eq!(r["strips"]["S1"]["fixes"].as_array().unwrap().len(), 11);
    assert!(r["strips"]["S2"]["fixes"][3]["std"]["about_Z"].as_f64().unwrap() > 0.0);
    assert_eq!(r["observations"][0]["photo"], "S1");
    assert!(r["observations"][0]["line"].is_string() && r["observations"][0]["time"].is_number());
    let html = std::fs::read_to_string(d.join("flight.report.html")).unwrap();
    assert!(html.contains("Orientation fixes") && html.contains("strip S1"));
    let out = colinear()
        .arg("project")
        .arg(&project)
        .args(["--format", "json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let p: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(!p["projected"].as_array().unwrap().is_empty(), "{p}");
    for (args, said) in [
        (vec!["--tables", "parquet"], "--tables parquet is not offered"),
        (vec!["--full-covariance"], "--full-covariance is not offered"),
    ] {
        let out = colinear().arg("adjust").arg(&project).args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2));
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(said),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // A tie point whose two rays are one (a row given twice): refused as
    // a duplicate by file and line (#29; it was one measurement counted
    // twice), naming the point.
    let obs = d.join("flight.observations.csv");
    let text = std::fs::read_to_string(&obs).unwrap();
    let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    let ties: std::collections::HashSet<String> = std::fs::read_to_string(d.join("flight.points.csv"))
        .unwrap()
        .lines()
        .filter(|l| l.contains(",tie,"))
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect();
    let point = |r: &str| r.split(',').nth(2).unwrap().to_string();
    let (k, tie) = rows
        .iter()
        .enumerate()
        .skip(1)
        .map(|(k, r)| (k, point(r)))
        .find(|(_, p)| ties.contains(p) && rows.iter().filter(|r| point(r) == *p).count() == 2)
        .unwrap();
    let other = rows.iter().rposition(|r| point(r) == tie).unwrap();
    let mut edited: Vec<&str> = rows.clone();
    edited[other] = rows[k];
    std::fs::write(&obs, edited.join("\n") + "\n").unwrap();
    let out = colinear().arg("adjust").arg(&project).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("/{tie} at time")) && err.contains("is given twice"),
        "{err}"
    );
    std::fs::write(&obs, text).unwrap();
    let out = colinear()
        .args(["generate", "line-scanner", "--fix-spacing", "0", "-o"])
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--fix-spacing"));
    // A terrain too fine to simulate is refused before any work.
    let out = colinear()
        .args(["generate", "line-scanner", "--point-spacing", "0.01", "-o"])
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("more than 5 million"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// The Parquet tables of a large block hold what the inline JSON holds:
/// the same rows and the same numbers, read back by the parquet reader.
#[test]
fn parquet_tables_hold_every_photo_point_and_observation() {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let d = copy_example("tables");
    let project = d.join("project.toml");
    let inline = d.join("inline.results.json");
    let tables = d.join("big.results.json");
    for (out, mode) in [(&inline, "inline"), (&tables, "parquet")] {
        let o = colinear()
            .args(["adjust", "--no-report", "-q", "--tables", mode, "-o"])
            .arg(out)
            .arg(&project)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // Both layouts are results of the typed model, field for field.
    for f in [&inline, &tables] {
        let r = colinear_results::Results::from_json(&std::fs::read_to_string(f).unwrap()).unwrap();
        assert!(r.converged && !r.photos.is_empty(), "{}", f.display());
    }
    let full: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&inline).unwrap()).unwrap();
    let small: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&tables).unwrap()).unwrap();
    assert_eq!(small["tables"]["observations"], "big.observations.parquet");
    assert_eq!(small["sigma0"], full["sigma0"]);
    assert_eq!(small["snooping"]["flagged"], full["snooping"]["flagged"]);
    assert_eq!(
        small["photo_centres"].as_array().unwrap().len(),
        full["photos"].as_object().unwrap().len()
    );
    let rows = |name: &str| -> Vec<Vec<(String, Field)>> {
        let f = std::fs::File::open(d.join(name)).unwrap();
        let r = SerializedFileReader::new(f).unwrap();
        r.get_row_iter(None)
            .unwrap()
            .map(|row| {
                row.unwrap()
                    .get_column_iter()
                    .map(|(k, v)| (k.clone(), v.clone()))
                    .collect()
            })
            .collect()
    };
    let get = |row: &[(String, Field)], k: &str| row.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()).unwrap();
    let num = |f: Field| match f {
        Field::Double(v) => Some(v),
        Field::Null => None,
        other => panic!("{other:?}"),
    };
    let obs = rows("big.observations.parquet");
    let json_obs = full["observations"].as_array().unwrap();
    assert_eq!(obs.len(), json_obs.len());
    for (row, o) in obs.iter().zip(json_obs) {
        assert_eq!(get(row, "photo"), Field::Str(o["photo"].as_str().unwrap().into()));
        assert_eq!(num(get(row, "vx")), o["vx"].as_f64());
        assert_eq!(num(get(row, "r_y")), o["redundancy"][1].as_f64());
        assert_eq!(num(get(row, "w_x")), o["w"][0].as_f64(), "uncontrolled w are nulls");
        assert_eq!(get(row, "flagged"), Field::Bool(o["flagged"].as_bool().unwrap()));
    }
    let photos = rows("big.photos.parquet");
    assert_eq!(photos.len(), full["photos"].as_object().unwrap().len());
    for row in &photos {
        let Field::Str(id) = get(row, "id") else { panic!() };
        let p = &full["photos"][id.as_str()];
        assert_eq!(
            num(get(row, "kappa")),
            p["kappa"].as_f64(),
            "angles in the project's unit"
        );
        assert_eq!(num(get(row, "sZ0")), p["std"]["Z0"].as_f64());
        let c = num(get(row, "cov_X0_omega")).unwrap();
        assert!((c - p["covariance"][0][3].as_f64().unwrap()).abs() <= 1e-12 * c.abs().max(1e-30));
    }
    let points = rows("big.points.parquet");
    assert_eq!(points.len(), full["points"].as_object().unwrap().len());
    for row in &points {
        let Field::Str(id) = get(row, "id") else { panic!() };
        let p = &full["points"][id.as_str()];
        assert_eq!(num(get(row, "sY")), p["std"]["Y"].as_f64());
        assert_eq!(num(get(row, "dZ")), p["check_difference"]["Z"].as_f64());
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// On a terminal (a pseudo-terminal through `script`) adjust shows the
/// reading, every iteration and a bar for the statistics on stderr; in a
/// pipe it shows none of it.
#[test]
fn adjust_shows_progress_on_a_terminal_only() {
    let has_script = Command::new("script")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    let d = copy_example("progress");
    let project = d.join("project.toml");
    let piped = colinear()
        .args(["adjust", "--no-report"])
        .arg(&project)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&piped.stderr);
    assert!(!err.contains("iteration") && !err.contains("statistics"), "{err}");
    if !has_script {
        eprintln!("script(1) is missing: the terminal half of this test is skipped");
        return;
    }
    let cmd = format!(
        "{} adjust --no-report {}",
        env!("CARGO_BIN_EXE_colinear"),
        project.display()
    );
    let tty = Command::new("script")
        .args(["-qec", &cmd, "/dev/null"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&tty.stdout);
    for want in [
        "reading",
        "reading     [####################] 100 %",
        "iteration   1",
        "statistics",
        "SIGMA0",
    ] {
        assert!(text.contains(want), "{want} missing: {text}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// `colinear … | head`: the reader goes before colinear writes. The pipe's
/// read end is closed before colinear starts, so every write fails.
fn run_into_a_closed_pipe(args: &[&str], stderr_too: bool) -> std::process::Output {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let mut cmd = colinear();
    cmd.args(args).arg(repo().join("examples/projection/project.toml"));
    if stderr_too {
        cmd.stderr(writer.try_clone().unwrap());
    }
    cmd.stdout(writer);
    cmd.output().unwrap()
}

#[test]
fn a_closed_pipe_ends_quietly_with_141_not_a_panic() {
    for stderr_too in [false, true] {
        let out = run_into_a_closed_pipe(&["project"], stderr_too);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(141), "stderr: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(err.is_empty(), "{err}");
    }
}

/// #13 item 4: a decimal-comma row (`102,P000,-99,5,-94,3` in a 4-column
/// file) was read as x = −99, y = 5 and `adjust` exited 0 with σ0 = 2908.
#[test]
fn a_decimal_comma_row_stops_adjust_naming_the_line() {
    let d = tmpdir("decimal-comma");
    std::fs::copy(repo().join("examples/pair/project.toml"), d.join("project.toml")).unwrap();
    let text = std::fs::read_to_string(repo().join("examples/pair/observations.csv")).unwrap();
    let text = text.replacen("102,P000,-99.528174,-94.352509,0.005", "102,P000,-99,5,-94,3,0.005", 1);
    std::fs::write(d.join("observations.csv"), text).unwrap();
    let out = colinear().arg("adjust").arg(d.join("project.toml")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("observations.csv:3") && err.contains("line 3 has 7 fields, the header 5 (decimal comma?)"),
        "{err}"
    );
    assert!(!d.join("project.results.json").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// #13 item 7: `report R.json` wrote NAME.report.html against its help,
/// and default outputs overwrote whatever was there.
#[test]
fn report_names_its_output_as_the_help_says_and_never_replaces_a_foreign_file() {
    let d = copy_example("report-names");
    let project = d.join("project.toml");
    let out = colinear().args(["adjust", "--quiet"]).arg(&project).output().unwrap();
    assert!(out.status.success());
    std::fs::copy(d.join("project.results.json"), d.join("r.json")).unwrap();
    let out = colinear().arg("report").arg(d.join("r.json")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(d.join("r.html").exists(), "RESULTS with .html");
    // A report colinear wrote is replaced; a file of the user's is not.
    let out = colinear().arg("report").arg(d.join("r.json")).output().unwrap();
    assert!(out.status.success());
    std::fs::write(d.join("r.html"), "my notes").unwrap();
    let out = colinear().arg("report").arg(d.join("r.json")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("r.html: exists and was not written by colinear"), "{err}");
    assert_eq!(std::fs::read_to_string(d.join("r.html")).unwrap(), "my notes");
    // Named explicitly too (#29): the user's file is replaced only with
    // --force.
    let named = |force: bool| {
        let mut c = colinear();
        c.arg("report").arg(d.join("r.json")).arg("-o").arg(d.join("r.html"));
        if force {
            c.arg("--force");
        }
        c.output().unwrap()
    };
    assert_eq!(named(false).status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(d.join("r.html")).unwrap(), "my notes");
    assert!(named(true).status.success());
    // adjust refuses before any work when its default output is foreign.
    std::fs::write(d.join("project.report.html"), "my notes").unwrap();
    let out = colinear().args(["adjust", "--quiet"]).arg(&project).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("project.report.html: exists and was not written by colinear")
    );
    assert_eq!(
        std::fs::read_to_string(d.join("project.report.html")).unwrap(),
        "my notes"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// #13 item 8: errors keep their promised shape.
#[test]
fn errors_keep_their_shape_file_id_and_hint() {
    let d = tmpdir("shapes");
    // An empty project is not solvable, and only that.
    std::fs::write(d.join("empty.toml"), "").unwrap();
    let out = colinear().arg("check").arg(d.join("empty.toml")).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{text}");
    assert!(!text.contains("not controllable"), "{text}");
    assert!(!text.contains("not solvable: not solvable"), "{text}");
    // An unknown unit: the file, the [project] line, no stray space.
    std::fs::write(d.join("u.toml"), "# units\n[project]\nangle_unit = \"mil\"\n").unwrap();
    let out = colinear().arg("check").arg(d.join("u.toml")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("u.toml:2: project: unknown angle unit"), "{err}");
    // A photo without orientation in `project`: the file and what to add.
    std::fs::write(
        d.join("p.toml"),
        "[[camera]]\nid = \"k\"\nc = 150\n[[photo]]\nid = \"101\"\ncamera = \"k\"\n\
         [[point]]\nid = \"A\"\nX = 1\nY = 2\nZ = 3\n",
    )
    .unwrap();
    let out = colinear().arg("project").arg(d.join("p.toml")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("p.toml: photo 101 has no exterior orientation") && err.contains("known"),
        "{err}"
    );
    // BAL header: what is wrong in the words of the format.
    std::fs::write(d.join("b.txt"), "16 x 10\n").unwrap();
    let out = colinear().arg("bal").arg(d.join("b.txt")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("b.txt:1: the header's point count \"x\" is not a count"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// #13 item 8: batch resection exited 0 when every photo failed, and
/// dropped a photo point missing from the control without a word.
#[test]
fn batch_resection_says_what_it_left_out_and_fails_when_nothing_is_resected() {
    let (d, _) = task_inputs("resect-batch");
    let control = std::fs::read_to_string(d.join("control.csv")).unwrap();
    let mut lines: Vec<&str> = control.lines().collect();
    lines.pop();
    std::fs::write(d.join("fewer.csv"), lines.join("\n") + "\n").unwrap();
    // Per photo, how many of its points the warnings say were left out.
    let left_out = |control: &str| -> usize {
        let out = colinear()
            .args(["resect", "--camera", "c=153", "--control"])
            .arg(d.join(control))
            .arg("--photo-points")
            .arg(d.join("obs.csv"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        err.lines()
            .filter(|l| l.starts_with("warning: photo") && l.ends_with("left out"))
            .map(|l| {
                l.split(": ")
                    .nth(2)
                    .unwrap()
                    .split(' ')
                    .next()
                    .unwrap()
                    .parse::<usize>()
                    .unwrap()
            })
            .sum()
    };
    assert!(
        left_out("fewer.csv") > left_out("control.csv"),
        "the dropped point is reported"
    );
    // Two control points only: no photo can be resected.
    std::fs::write(d.join("two.csv"), lines[..3].join("\n") + "\n").unwrap();
    let out = colinear()
        .args(["resect", "--camera", "c=153", "--control"])
        .arg(d.join("two.csv"))
        .arg("--photo-points")
        .arg(d.join("obs.csv"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("3 of 3 photo(s) not resected"), "{err}");
    // The CSV still has one row per photo, its error quoted.
    let text = String::from_utf8_lossy(&out.stdout);
    for row in text.lines().skip(1) {
        assert!(row.ends_with('"'), "{row}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// #14 item 5a: the first row's sigma weighted every point of the photo:
/// 5 points at 0.002 and 5 at 0.02 gave sigma0 8.58, where the weighted
/// least squares gives about 1. Each row is now weighted by its own sigma.
#[test]
fn batch_resection_weights_each_row_by_its_own_sigma() {
    use colinear_geometry::{project, InteriorOrientation, Opk, Vector3};
    let d = tmpdir("resect-sigma");
    let io = InteriorOrientation::new(153.0, 0.0, 0.0).unwrap();
    let opk = Opk::new(0.01, -0.02, 0.3);
    let centre = Vector3::new(500.0, 400.0, 1500.0);
    let (mut control, mut obs) = (String::from("id,X,Y,Z\n"), String::from("photo,point,x,y,sigma\n"));
    // Noise of about one sigma per row, signs alternating.
    let noise = [0.8, -1.1, 0.9, -1.2, 1.0, -0.7, 1.3, -0.9, 1.1, -1.0];
    for i in 0..10 {
        let x = Vector3::new(
            100.0 * (i % 4) as f64 + 150.0 * (i / 4) as f64,
            90.0 * (i % 3) as f64 + 60.0 * (i / 3) as f64,
            10.0 * (i % 5) as f64,
        );
        let s = if i < 5 { 0.002 } else { 0.02 };
        let xy = project(&io, &opk, &centre, &x, None).unwrap();
        control.push_str(&format!("P{i},{},{},{}\n", x.x, x.y, x.z));
        obs.push_str(&format!(
            "101,P{i},{},{},{s}\n",
            xy.x + noise[i] * s,
            xy.y - noise[9 - i] * s
        ));
    }
    std::fs::write(d.join("control.csv"), control).unwrap();
    std::fs::write(d.join("obs.csv"), obs).unwrap();
    let out = colinear()
        .args(["resect", "--camera", "c=153", "--format", "json", "--control"])
        .arg(d.join("control.csv"))
        .arg("--photo-points")
        .arg(d.join("obs.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let sigma0 = v[0]["sigma0"].as_f64().unwrap();
    assert!((0.5..2.0).contains(&sigma0), "sigma0 {sigma0}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// #14 item 6: `intersect --closed-form` gives the chapter's two-ray point
/// for every point in two photos, an error row for the others.
#[test]
fn intersect_closed_form_gives_the_chapters_two_ray_point() {
    let (d, s) = task_inputs("closed-form");
    let out = colinear()
        .args([
            "intersect",
            "--camera",
            "c=153",
            "--angle-unit",
            "deg",
            "--closed-form",
            "--format",
            "json",
        ])
        .arg("--orientations")
        .arg(d.join("orient.csv"))
        .arg("--photo-points")
        .arg(d.join("obs.csv"))
        .output()
        .unwrap();
    // The points in three photos are error rows, and the status says so
    // (#29), as resect's does.
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("point(s) not intersected"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let (mut two, mut more) = (0, 0);
    for row in v.as_array().unwrap() {
        let id = row["point"].as_str().unwrap();
        let k = s.block.points().iter().position(|p| p.id.as_str() == id).unwrap();
        if row["rays"] == 2 {
            two += 1;
            let x = row["X"].as_f64().unwrap();
            // Noisy photo coordinates: within a few decimetres at 1:10 000.
            assert!((x - s.truth.points[k].x).abs() < 1.0, "{row}");
            assert!(row.get("sX").is_none_or(|v| v.is_null()), "no statistics: {row}");
        } else {
            more += 1;
            assert!(row["error"].as_str().unwrap().contains("exactly two rays"), "{row}");
        }
    }
    assert!(two > 0 && more > 0, "{two} two-ray and {more} other points");
    std::fs::remove_dir_all(&d).unwrap();
}

/// #14 item 1: where no approximations can be computed, `check` printed no
/// verdict at all. It prints the verdict and the counts, and the reason.
#[test]
fn check_prints_its_verdict_when_no_approximation_can_be_computed() {
    use colinear_geometry::{project, InteriorOrientation, Opk, Vector3};
    let d = tmpdir("no-approx");
    let io = InteriorOrientation::new(153.0, 0.0, 0.0).unwrap();
    let photos = [
        (Opk::new(0.01, 0.0, 0.0), Vector3::new(0.0, 0.0, 1500.0)),
        (Opk::new(0.0, 0.01, 0.0), Vector3::new(600.0, 0.0, 1500.0)),
    ];
    let mut toml = String::from("[[camera]]\nid = \"k\"\nc = 153\n\n[[photo]]\nid = \"1\"\ncamera = \"k\"\n\n[[photo]]\nid = \"2\"\ncamera = \"k\"\n");
    let mut obs = String::from("photo,point,x,y\n");
    // Photo 1 sees six control points; photo 2 only three tie points that
    // photo 1 sees too: nothing orients it (a relative orientation needs five).
    for i in 0..9 {
        let x = Vector3::new(
            -300.0 + 150.0 * (i % 3) as f64 + 100.0 * (i / 6) as f64,
            -250.0 + 200.0 * (i / 3) as f64,
            5.0 * i as f64,
        );
        if i < 6 {
            toml.push_str(&format!(
                "\n[[point]]\nid = \"C{i}\"\nX = {}\nY = {}\nZ = {}\n",
                x.x, x.y, x.z
            ));
        } else {
            toml.push_str(&format!("\n[[point]]\nid = \"C{i}\"\nrole = \"tie\"\n"));
        }
        for (k, (o, c)) in photos.iter().enumerate() {
            if k == 1 && i < 6 {
                continue;
            }
            let xy = project(&io, o, c, &x, None).unwrap();
            obs.push_str(&format!("{},C{i},{},{}\n", k + 1, xy.x, xy.y));
        }
    }
    toml = format!("[project]\nphoto_sigma = 0.005\nobservations = \"obs.csv\"\n\n{toml}");
    std::fs::write(d.join("p.toml"), toml).unwrap();
    std::fs::write(d.join("obs.csv"), obs).unwrap();
    let out = colinear().arg("check").arg(d.join("p.toml")).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{text}{err}");
    assert!(
        text.contains("VERDICT   not solvable") && text.contains("COUNTS"),
        "{text}{err}"
    );
    assert!(text.contains("ERROR     no approximate orientations"), "{text}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// #14 item 5d (in part): orientations in pok or quaternions are read as
/// such (`--rotation`), and give the same points as omega-phi-kappa.
#[test]
fn intersect_reads_orientations_in_every_rotation_kind() {
    let (d, s) = task_inputs("rotation-kinds");
    let mut quat = String::from("photo,X0,Y0,Z0,q0,q1,q2,q3\n");
    for (p, t) in s.block.photos().iter().zip(&s.truth.photos) {
        use colinear_geometry::Rotation;
        let q = colinear_geometry::UnitQuaternion::try_from_matrix(t.object_from_photo.as_matrix()).unwrap();
        let [q0, q1, q2, q3] = q.as_array();
        let c = t.centre_in_object;
        quat.push_str(&format!("{},{},{},{},{q0},{q1},{q2},{q3}\n", p.id, c.x, c.y, c.z));
    }
    std::fs::write(d.join("quat.csv"), quat).unwrap();
    let run = |args: &[&str], file: &str| {
        let out = colinear()
            .args(["intersect", "--camera", "c=153", "--format", "json"])
            .args(args)
            .arg("--orientations")
            .arg(d.join(file))
            .arg("--photo-points")
            .arg(d.join("obs.csv"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let opk = run(&["--angle-unit", "deg"], "orient.csv");
    let q = run(&["--rotation", "quaternion"], "quat.csv");
    for (a, b) in opk.as_array().unwrap().iter().zip(q.as_array().unwrap()) {
        for k in ["X", "Y", "Z"] {
            assert!(
                (a[k].as_f64().unwrap() - b[k].as_f64().unwrap()).abs() < 1e-6,
                "{a} {b}"
            );
        }
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// #14 item 5d: a camera per photo (`--cameras`), not one `--camera` for
/// all: photos of two principal distances resect to the truth.
#[test]
fn tasks_take_a_camera_per_photo() {
    use colinear_geometry::{project, InteriorOrientation, Opk, Vector3};
    let d = tmpdir("cameras");
    let (mut control, mut obs) = (String::from("id,X,Y,Z\n"), String::from("photo,point,x,y\n"));
    let photos = [
        ("101", 153.0, Vector3::new(400.0, 300.0, 1500.0)),
        ("102", 100.0, Vector3::new(700.0, 300.0, 1000.0)),
    ];
    for i in 0..8 {
        let x = Vector3::new(
            150.0 * (i % 4) as f64 + 200.0,
            120.0 * (i / 4) as f64 + 200.0,
            7.0 * i as f64,
        );
        control.push_str(&format!("P{i},{},{},{}\n", x.x, x.y, x.z));
        for (id, c, centre) in &photos {
            let io = InteriorOrientation::new(*c, 0.0, 0.0).unwrap();
            let xy = project(&io, &Opk::new(0.01, -0.01, 0.2), centre, &x, None).unwrap();
            obs.push_str(&format!("{id},P{i},{},{}\n", xy.x, xy.y));
        }
    }
    std::fs::write(d.join("control.csv"), control).unwrap();
    std::fs::write(d.join("obs.csv"), obs).unwrap();
    std::fs::write(d.join("cameras.csv"), "photo,c\n101,153\n102,100\n").unwrap();
    let out = colinear()
        .args(["resect", "--format", "json", "--cameras"])
        .arg(d.join("cameras.csv"))
        .arg("--control")
        .arg(d.join("control.csv"))
        .arg("--photo-points")
        .arg(d.join("obs.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for (row, (_, _, centre)) in v.as_array().unwrap().iter().zip(&photos) {
        assert!((row["Z0"].as_f64().unwrap() - centre.z).abs() < 1e-6, "{row}");
    }
    // A photo in neither: named.
    std::fs::write(d.join("cameras.csv"), "photo,c\n101,153\n").unwrap();
    let out = colinear()
        .args(["resect", "--cameras"])
        .arg(d.join("cameras.csv"))
        .arg("--control")
        .arg(d.join("control.csv"))
        .arg("--photo-points")
        .arg(d.join("obs.csv"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("photo 102 has no interior orientation"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// #14 item 5c/5d: three points of a terrestrial photo are ambiguous; an
/// approximation (here as a quaternion) chooses, and no warning is given.
#[test]
fn resect_takes_approximations_in_any_rotation_kind() {
    use colinear_geometry::{project, InteriorOrientation, Opk, Rotation, UnitQuaternion, Vector3};
    let d = tmpdir("resect-approx");
    let io = InteriorOrientation::new(50.0, 0.0, 0.0).unwrap();
    let opk = Opk::new(std::f64::consts::FRAC_PI_2, 0.0, 0.05);
    let centre = Vector3::new(0.0, -50.0, 10.0);
    let g = [
        Vector3::new(-8.0, 0.0, 12.0),
        Vector3::new(9.0, 3.0, 4.0),
        Vector3::new(2.0, -2.0, 19.0),
    ];
    let (mut control, mut obs) = (String::from("id,X,Y,Z\n"), String::from("photo,point,x,y\n"));
    for (i, x) in g.iter().enumerate() {
        control.push_str(&format!("P{i},{},{},{}\n", x.x, x.y, x.z));
        let xy = project(&io, &opk, &centre, x, None).unwrap();
        obs.push_str(&format!("1,P{i},{},{}\n", xy.x, xy.y));
    }
    std::fs::write(d.join("control.csv"), control).unwrap();
    std::fs::write(d.join("obs.csv"), obs).unwrap();
    let near = Opk::new(std::f64::consts::FRAC_PI_2 - 0.05, 0.03, 0.0).matrix();
    let [q0, q1, q2, q3] = UnitQuaternion::try_from_matrix(&near).unwrap().as_array();
    std::fs::write(
        d.join("approx.csv"),
        format!("photo,X0,Y0,Z0,q0,q1,q2,q3\n1,2,-45,12,{q0},{q1},{q2},{q3}\n"),
    )
    .unwrap();
    let run = |extra: &[&str]| {
        colinear()
            .args(["resect", "--camera", "c=50", "--format", "json", "--control"])
            .arg(d.join("control.csv"))
            .arg("--photo-points")
            .arg(d.join("obs.csv"))
            .args(extra)
            .output()
            .unwrap()
    };
    let without = run(&[]);
    assert!(
        String::from_utf8_lossy(&without.stderr).contains("admit"),
        "ambiguous without an approximation"
    );
    let approx = d.join("approx.csv");
    let with = run(&["--rotation", "quaternion", "--approx", approx.to_str().unwrap()]);
    assert!(with.status.success(), "{}", String::from_utf8_lossy(&with.stderr));
    assert!(!String::from_utf8_lossy(&with.stderr).contains("admit"));
    let v: serde_json::Value = serde_json::from_slice(&with.stdout).unwrap();
    assert!((v[0]["Y0"].as_f64().unwrap() - centre.y).abs() < 1e-6, "{v}");
    assert_eq!(v[0]["approximation"], "given");
    std::fs::remove_dir_all(&d).unwrap();
}

/// #15 item 7: angle_axis reaches no adjustment. `check` and `adjust` say it
/// is not solvable and what to use, before any work.
#[test]
fn an_angle_axis_project_is_not_solvable_and_says_what_to_use() {
    let d = copy_example("angle-axis");
    let p = d.join("project.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("rotation = \"opk\""));
    std::fs::write(&p, text.replace("rotation = \"opk\"", "rotation = \"angle_axis\"")).unwrap();
    for cmd in ["check", "adjust"] {
        let out = colinear().arg(cmd).arg(&p).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{cmd}: {err}");
        assert!(
            err.contains("project.toml") && err.contains("opk, pok or quaternion"),
            "{cmd}: {err}"
        );
    }
    assert!(!d.join("project.results.json").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// #16 item 6: cameras users have, converted to colinear's; what is written
/// reads back as a project's cameras.
#[test]
fn camera_convert_reads_opencv_and_colmap_files() {
    let d = tmpdir("camera-convert");
    let out = d.join("cameras.toml");
    let o = colinear()
        .args(["camera", "convert", "--pixel-size", "0.004", "-o"])
        .arg(&out)
        .arg(repo().join("testdata/cameras/calib.yml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("fitted: largest residual 0.0215 px"), "{text}");
    // The tables are a project's cameras: add a photo and read it back.
    std::fs::write(
        d.join("p.toml"),
        format!(
            "[project]\n{}\n[[photo]]\nid = \"1\"\ncamera = \"calib\"\n",
            text.replace("[project]", "")
        ),
    )
    .unwrap();
    let o = colinear().arg("check").arg(d.join("p.toml")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("p.toml:"), "the converted camera must read: {err}");
    let o = colinear()
        .args(["camera", "convert"])
        .arg(repo().join("testdata/cameras/cameras.txt"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.matches("[[camera]]").count() == 4, "{text}");
    assert!(
        text.contains("camera 1: exact") && text.contains("photo units: pixels"),
        "{text}"
    );
    let o = colinear().args(["camera", "convert", "x.csv"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    std::fs::remove_dir_all(&d).unwrap();
}

/// #16 item 3: `camera convert --to opencv` writes a project's camera as an
/// OpenCV calibration (cv2.FileStorage reads it: checked by hand), and the
/// way back gives the camera again.
#[test]
fn camera_convert_to_opencv_and_back() {
    let d = tmpdir("camera-to-opencv");
    std::fs::write(
        d.join("p.toml"),
        "[project]\n\n[[camera]]\nid = \"k\"\nc = 24.0\nx0 = 0.012\ny0 = -0.031\nk1 = 2e-4\np1 = 1e-5\n",
    )
    .unwrap();
    let yml = d.join("k.yml");
    let o = colinear()
        .args([
            "camera",
            "convert",
            "--to",
            "opencv",
            "--width",
            "4000",
            "--height",
            "3000",
            "--pixel-size",
            "0.004",
            "-o",
        ])
        .arg(&yml)
        .arg(d.join("p.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&yml).unwrap();
    assert!(
        text.starts_with("%YAML:1.0\n") && text.contains("fitted: largest residual"),
        "{text}"
    );
    let o = colinear()
        .args(["camera", "convert", "--pixel-size", "0.004"])
        .arg(&yml)
        .output()
        .unwrap();
    let back = String::from_utf8_lossy(&o.stdout);
    let c: f64 = back
        .lines()
        .find_map(|l| l.strip_prefix("c = "))
        .unwrap()
        .parse()
        .unwrap();
    assert!((c - 24.0).abs() < 1e-3, "{back}");
    let o = colinear()
        .args(["camera", "convert", "--to", "opencv"])
        .arg(d.join("p.toml"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    std::fs::remove_dir_all(&d).unwrap();
}

/// #16 item 5: `colinear calibrate` reproduces OpenCV's own
/// `cv2.calibrateCamera` of the same marks (testdata/calibration, written by
/// bench/calibrate.py): the RMS to 1e-6 px, every parameter within a
/// hundredth of its standard deviation, and the views' rvec/tvec.
#[test]
fn calibrate_reproduces_opencv_s_calibrate_camera() {
    let d = tmpdir("calibrate");
    for f in ["target.csv", "marks.csv"] {
        std::fs::copy(repo().join("testdata/calibration").join(f), d.join(f)).unwrap();
    }
    let o = colinear()
        .args([
            "calibrate",
            "--width",
            "1280",
            "--height",
            "960",
            "--sigma",
            "0.2",
            "--json",
            "--target",
        ])
        .arg(d.join("target.csv"))
        .arg("--marks")
        .arg(d.join("marks.csv"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let want: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("testdata/calibration/opencv_calibrate_camera.json")).unwrap(),
    )
    .unwrap();
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let rms = (f(&got["rms_px"]) - f(&want["rms_px"])).abs();
    assert!(rms < 1e-6, "RMS {} against OpenCV's {}", got["rms_px"], want["rms_px"]);
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("calibration.results.json")).unwrap()).unwrap();
    let cam = &results["cameras"]["calibrated"];
    assert_eq!(cam["model"], "opencv");
    let k = &want["camera_matrix"];
    let dist = &want["dist_coeffs"];
    for (name, opencv) in [
        ("fx", f(&k[0][0])),
        ("fy", f(&k[1][1])),
        ("cx", f(&k[0][2])),
        ("cy", f(&k[1][2])),
        ("k1", f(&dist[0])),
        ("k2", f(&dist[1])),
        ("p1", f(&dist[2])),
        ("p2", f(&dist[3])),
        ("k3", f(&dist[4])),
    ] {
        let z = (f(&cam[name]) - opencv) / f(&cam["std"][name]);
        assert!(
            z.abs() < 0.01,
            "{name}: {} against OpenCV's {opencv} ({z} σ)",
            cam[name]
        );
    }
    for (v, (r, t)) in got["views"].as_array().unwrap().iter().zip(
        want["rvecs"]
            .as_array()
            .unwrap()
            .iter()
            .zip(want["tvecs"].as_array().unwrap()),
    ) {
        for i in 0..3 {
            assert!((f(&v["rvec"][i]) - f(&r[i])).abs() < 1e-5, "{} rvec", v["photo"]);
            assert!((f(&v["tvec"][i]) - f(&t[i])).abs() < 1e-6, "{} tvec", v["photo"]);
        }
    }
    // The calibration is a project: colinear adjust runs it again.
    let o = colinear()
        .arg("adjust")
        .arg(d.join("calibration.toml"))
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // OpenCV's calibration file, the report.
    let yml = std::fs::read_to_string(d.join("calibration.opencv.yml")).unwrap();
    assert!(
        yml.contains("image_width: 1280") && yml.contains("distortion_coefficients"),
        "{yml}"
    );
    assert!(d.join("calibration.report.html").exists());
}

#[test]
fn calibrate_names_the_file_and_the_row_of_bad_input() {
    let d = tmpdir("calibrate-bad");
    std::fs::copy(repo().join("testdata/calibration/target.csv"), d.join("target.csv")).unwrap();
    let marks = std::fs::read_to_string(repo().join("testdata/calibration/marks.csv")).unwrap();
    let run = |marks: &str, extra: &[&str]| {
        std::fs::write(d.join("marks.csv"), marks).unwrap();
        let o = colinear()
            .args(["calibrate", "--quiet", "--target"])
            .arg(d.join("target.csv"))
            .arg("--marks")
            .arg(d.join("marks.csv"))
            .args(extra)
            .output()
            .unwrap();
        (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (code, err) = run(&marks.replace("view03,c7,", "view03,c777,"), &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("view03") && err.contains("c777"), "{err}");
    let (code, err) = run(&marks, &["--sigma", "-1"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("sigma = -1 px must be a number > 0"), "{err}");
    // Two views of the board's first row only: no homography.
    let row: Vec<&str> = marks
        .lines()
        .filter(|l| {
            let f: Vec<&str> = l.split(',').collect();
            f[0] == "photo" || (["view00", "view01"].contains(&f[0]) && ["c0", "c1", "c2", "c3", "c4"].contains(&f[1]))
        })
        .collect();
    let (code, err) = run(&(row.join("\n") + "\n"), &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("photo view00") && err.contains("on a line"), "{err}");
    let (code, err) = run(&marks, &["--estimate", "fx,c"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("\"c\" is not a parameter"), "{err}");
    let lines: Vec<&str> = marks.lines().collect();
    let bad = format!("{}\n{}\nview00,c1,NaN,3.0\n", lines[0], lines[1]);
    let (code, err) = run(&bad, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("marks.csv:3"), "{err}");
    // Nothing is written before the input is good.
    assert!(!d.join("calibration.toml").exists());
}

/// `--fix-aspect-ratio` is OpenCV's `CALIB_FIX_ASPECT_RATIO`: fy moves with
/// fx (here from fx = fy), reproducing OpenCV's calibration with that flag.
#[test]
fn calibrate_with_a_fixed_aspect_ratio_reproduces_opencv_s() {
    let d = tmpdir("calibrate-aspect");
    for f in ["target.csv", "marks.csv"] {
        std::fs::copy(repo().join("testdata/calibration").join(f), d.join(f)).unwrap();
    }
    let o = colinear()
        .args([
            "calibrate",
            "--fix-aspect-ratio",
            "--sigma",
            "0.2",
            "--json",
            "--no-report",
            "--target",
        ])
        .arg(d.join("target.csv"))
        .arg("--marks")
        .arg(d.join("marks.csv"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let all: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("testdata/calibration/opencv_calibrate_camera.json")).unwrap(),
    )
    .unwrap();
    let want = &all["fix_aspect_ratio"];
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    assert!(
        (f(&got["rms_px"]) - f(&want["rms_px"])).abs() < 1e-6,
        "{} {}",
        got["rms_px"],
        want["rms_px"]
    );
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("calibration.results.json")).unwrap()).unwrap();
    let cam = &results["cameras"]["calibrated"];
    // fy follows fx: not estimated, equal, with fx's standard deviation.
    assert_eq!(cam["fx"], cam["fy"]);
    assert_eq!(cam["std"]["fx"], cam["std"]["fy"]);
    assert!(!cam["estimated"].as_array().unwrap().contains(&"fy".into()));
    let k = &want["camera_matrix"];
    let dist = &want["dist_coeffs"];
    for (name, opencv) in [
        ("fx", f(&k[0][0])),
        ("cx", f(&k[0][2])),
        ("cy", f(&k[1][2])),
        ("k1", f(&dist[0])),
        ("k3", f(&dist[4])),
    ] {
        let z = (f(&cam[name]) - opencv) / f(&cam["std"][name]);
        assert!(
            z.abs() < 0.01,
            "{name}: {} against OpenCV's {opencv} ({z} σ)",
            cam[name]
        );
    }
    // The project says it and reads back.
    let toml = std::fs::read_to_string(d.join("calibration.toml")).unwrap();
    assert!(toml.contains("fix_aspect_ratio = true"), "{toml}");
    let o = colinear()
        .args(["calibrate", "--fix-aspect-ratio", "--estimate", "fx,fy", "--target"])
        .arg(d.join("target.csv"))
        .arg("--marks")
        .arg(d.join("marks.csv"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("fy to fx"));
}

/// `colinear project` through an opencv camera: OpenCV's pixels (y down,
/// distortion forward), by hand: x' = 0.1, y' = −0.2 (north is up the
/// photo, down the pixel rows), (1 − 0.2 r²) = 0.99.
#[test]
fn project_through_an_opencv_camera_gives_opencv_pixels() {
    let d = tmpdir("project-opencv");
    std::fs::write(
        d.join("p.toml"),
        "[project]\n\n[[camera]]\nid = \"cv\"\nmodel = \"opencv\"\nfx = 1500.0\nfy = 1500.0\ncx = 639.5\ncy = 479.5\nk1 = -0.2\n\n\
         [[photo]]\nid = \"down\"\ncamera = \"cv\"\nknown = { X0 = 0.0, Y0 = 0.0, Z0 = 10.0, omega = 0.0, phi = 0.0, kappa = 0.0 }\n\n\
         [[point]]\nid = \"A\"\nX = 1.0\nY = 2.0\nZ = 0.0\n",
    )
    .unwrap();
    let o = colinear().arg("project").arg(d.join("p.toml")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    let (u, v) = (1500.0 * 0.1 * 0.99 + 639.5, -1500.0 * 0.2 * 0.99 + 479.5);
    assert!(out.contains(&format!("down,A,{u:.6},{v:.6}")), "{out}");
}

/// `--model photogrammetric`: c, x0, y0, k1..p2 in millimetres over the
/// format, from the same marks; in OpenCV's terms by the conversion, with
/// its residual said.
#[test]
fn calibrate_the_photogrammetric_camera() {
    let d = tmpdir("calibrate-photogrammetric");
    for f in ["target.csv", "marks.csv"] {
        std::fs::copy(repo().join("testdata/calibration").join(f), d.join(f)).unwrap();
    }
    let run = |extra: &[&str]| {
        colinear()
            .args([
                "calibrate",
                "--model",
                "photogrammetric",
                "--sigma",
                "0.2",
                "--no-report",
                "--target",
            ])
            .arg(d.join("target.csv"))
            .arg("--marks")
            .arg(d.join("marks.csv"))
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&["--width", "1280", "--height", "960", "--pixel-size", "0.005", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let c = got["camera"]["c"].as_f64().unwrap();
    assert!((c / 0.005 - 1500.0).abs() < 10.0, "c = {c}");
    assert!(got["opencv_residual_px"].as_f64().unwrap() > 0.0);
    let toml = std::fs::read_to_string(d.join("calibration.toml")).unwrap();
    assert!(
        !toml.contains("model = ") && toml.contains("estimate = [\"c\""),
        "{toml}"
    );
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--pixel-size"));
}

/// #16: the OpenCV camera in resect and monoplot: `--camera` takes an
/// OpenCV calibration file or `model=opencv,fx=…`, the photo points and
/// `--sigma` are then pixels (OpenCV's origin, y down), and
/// `--estimate-io` estimates fx, fy, cx, cy.
#[test]
fn resect_and_monoplot_take_an_opencv_camera_in_pixels() {
    use colinear_formats::camera_files::read_opencv_storage;
    use colinear_geometry::{Opk, Rotation, Vector3};
    let d = tmpdir("opencv-tasks");
    let calib = repo().join("testdata/cameras/calib.yml");
    let cam = read_opencv_storage(&calib).unwrap().camera;
    let (opk, centre) = (Opk::new(0.03, -0.02, 0.0), Vector3::new(1.0, -1.0, 60.0));
    let rt = opk.matrix().transpose();
    let (mut control, mut obs) = (String::from("id,X,Y,Z\n"), String::from("photo,point,x,y\n"));
    for i in 0..12 {
        let t = i as f64;
        let x = Vector3::new(
            9.0 * (1.3 * t).sin(),
            6.0 * (0.7 * t).cos(),
            10.0 * (0.5 * t).sin().abs(),
        );
        let uv = cam.project_photo_space(&(rt * (x - centre))).unwrap().0;
        assert!(uv.x > 0.0 && uv.x < 4000.0 && uv.y > 0.0 && uv.y < 3000.0, "{uv}");
        control.push_str(&format!("P{i},{},{},{}\n", x.x, x.y, x.z));
        obs.push_str(&format!("img,P{i},{},{}\n", uv.x, uv.y));
    }
    std::fs::write(d.join("control.csv"), control).unwrap();
    std::fs::write(d.join("obs.csv"), obs).unwrap();
    let resect = |camera: &str, extra: &[&str]| {
        let out = colinear()
            .args([
                "resect",
                "--camera",
                camera,
                "--sigma",
                "0.3",
                "--format",
                "json",
                "--control",
            ])
            .arg(d.join("control.csv"))
            .arg("--photo-points")
            .arg(d.join("obs.csv"))
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v[0].clone()
    };
    let row = resect(calib.to_str().unwrap(), &[]);
    for (k, n) in ["X0", "Y0", "Z0"].iter().enumerate() {
        assert!((row[n].as_f64().unwrap() - centre[k]).abs() < 1e-6, "{n}: {row}");
    }
    // The same camera written out, its focal lengths and principal point
    // unknowns started 2 % and 8 px off.
    let given = "model=opencv,fx=5880,fy=5880,cx=1995,cy=1515,k1=-0.12,k2=0.05,p1=0.0001,p2=-0.0002,k3=0.003";
    let row = resect(given, &["--estimate-io"]);
    for (n, want) in [("fx", 6000.0), ("fy", 6000.0), ("cx", 2002.5), ("cy", 1507.25)] {
        let (got, sd) = (
            row[n].as_f64().unwrap(),
            row[format!("s{n}").as_str()].as_f64().unwrap(),
        );
        assert!((got - want).abs() < 1e-4 && sd >= 0.0, "{n}: {row}");
    }
    // Monoplotting the first point's pixel at its height gives it back.
    std::fs::write(
        d.join("orient.csv"),
        format!(
            "photo,X0,Y0,Z0,omega,phi,kappa\nimg,1,-1,60,{},{},{}\n",
            opk.omega, opk.phi, opk.kappa
        ),
    )
    .unwrap();
    let first = Vector3::new(0.0, 6.0, 0.0);
    let out = colinear()
        .args([
            "monoplot",
            "--camera",
            calib.to_str().unwrap(),
            "--z",
            "0",
            "--format",
            "json",
        ])
        .arg("--orientations")
        .arg(d.join("orient.csv"))
        .arg("--photo-points")
        .arg(d.join("obs.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let p0 = &v[0];
    assert!(
        (p0["X"].as_f64().unwrap() - first.x).abs() < 1e-6 && (p0["Y"].as_f64().unwrap() - first.y).abs() < 1e-6,
        "{p0}"
    );
    // Bad cameras are named.
    for (camera, says) in [
        ("model=opencv,fx=6000", "needs fy"),
        (
            "model=opencv,c=6000,fy=1,cx=1,cy=1",
            "unknown parameter \"c\" of the opencv camera",
        ),
        ("model=fisheye,f=1", "not photogrammetric or opencv"),
        ("no-such-calibration.yml", "no-such-calibration.yml"),
    ] {
        let out = colinear()
            .args(["resect", "--camera", camera, "--control"])
            .arg(d.join("control.csv"))
            .arg("--photo-points")
            .arg(d.join("obs.csv"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{camera}: {err}");
        assert!(err.contains(says), "{camera}: {err}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// #17 item 1: `colinear import colmap` writes a project that adjusts as it
/// is (the free network held by COLMAP's seven degrees of freedom), `colinear export colmap`
/// writes the adjusted values into the model; bad input is named.
#[test]
fn a_colmap_model_imports_adjusts_and_exports() {
    use colinear_formats::colmap_model::read_colmap_model;
    let d = tmpdir("colmap");
    let model = repo().join("testdata/colmap/bin");
    let project = d.join("project.toml");
    let out = colinear()
        .args(["import", "colmap"])
        .arg(&model)
        .arg("-o")
        .arg(&project)
        .args(["--sigma", "0.5"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(d.join("project.observations.csv").exists());
    let text = std::fs::read_to_string(&project).unwrap();
    assert!(
        text.contains("the seven degrees of freedom COLMAP's bundle adjustment fixes"),
        "{text}"
    );
    let results = d.join("results.json");
    let out = colinear()
        .arg("adjust")
        .arg(&project)
        .arg("-o")
        .arg(&results)
        .args(["--quiet", "--no-report", "--tables", "inline"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&results).unwrap()).unwrap();
    let s0 = r["sigma0"].as_f64().unwrap();
    assert!((s0 - 1.0).abs() < 0.15, "σ0 {s0}");
    let adjusted = d.join("adjusted");
    let out = colinear()
        .args(["export", "colmap"])
        .arg(&results)
        .arg("--model")
        .arg(&model)
        .arg("-o")
        .arg(&adjusted)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (a, b) = (
        read_colmap_model(&model).unwrap(),
        read_colmap_model(&adjusted).unwrap(),
    );
    assert_eq!(a.images.len(), b.images.len());
    // The 2D points without a 3D point and the image sizes are the model's.
    for (x, y) in a.images.iter().zip(&b.images) {
        assert_eq!(x.points2d, y.points2d);
    }
    assert_eq!(
        (a.cameras[0].width, a.cameras[0].height),
        (b.cameras[0].width, b.cameras[0].height)
    );
    assert!(b.points.iter().all(|p| p.error > 0.0 && p.error < 2.0));
    // Bad input, named.
    for (args, says) in [
        (
            vec!["import", "colmap", "/no/such/model", "-o", "x.toml"],
            "no COLMAP model here",
        ),
        (
            vec![
                "export",
                "colmap",
                "/no/such/results.json",
                "--model",
                "/no/such/model",
                "-o",
                "x",
            ],
            "results.json",
        ),
    ] {
        let out = colinear().args(&args).current_dir(&d).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(says), "{err}");
    }
    let broken = d.join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::copy(model.join("cameras.bin"), broken.join("cameras.bin")).unwrap();
    let images = std::fs::read(model.join("images.bin")).unwrap();
    std::fs::write(broken.join("images.bin"), &images[..images.len() / 2]).unwrap();
    std::fs::copy(model.join("points3D.bin"), broken.join("points3D.bin")).unwrap();
    let out = colinear()
        .args(["import", "colmap"])
        .arg(&broken)
        .args(["-o", "x.toml"])
        .current_dir(&d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("images.bin") && err.contains("truncated"), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// #17 item 2: a COLMAP model brought onto ground control at import: the
/// similarity from control points that are COLMAP points and from one that
/// is only marked, one gross error left out of it and named, a check point
/// carried along; the adjustment then holds the datum by the control.
#[test]
fn a_colmap_model_is_brought_onto_ground_control() {
    use colinear_formats::colmap_block::{block_of_colmap, Datum};
    use colinear_formats::colmap_model::read_colmap_model;
    use colinear_geometry::{Opk, Rotation, Vector3};
    let d = tmpdir("colmap-control");
    let dir = repo().join("testdata/colmap/text");
    let model = read_colmap_model(&dir).unwrap();
    let free = block_of_colmap(&model, &dir, Datum::None, true).unwrap().block;
    // The world: a national grid, 3.7 × the model's scale, turned.
    let (s, r, t) = (
        3.7,
        Opk::new(0.3, -0.2, 1.1).matrix(),
        Vector3::new(500_000.0, 4_000_000.0, 210.0),
    );
    let world = |x: &Vector3| s * (r * x) + t;
    let (mut control, mut marks) = (
        String::from("id,X,Y,Z,role,sX,sY,sZ\n"),
        String::from("photo,point,x,y\n"),
    );
    for (k, p) in model.points.iter().take(9).enumerate() {
        let mut w = world(&Vector3::from(p.xyz));
        if k == 3 {
            w.z += 5.0; // a gross error
        }
        let (role, sigmas) = if k == 8 {
            ("check", ",,")
        } else {
            ("control", "0.01,0.01,0.02")
        };
        control.push_str(&format!("{},{},{},{},{role},{sigmas}\n", p.id, w.x, w.y, w.z));
    }
    // A ground point COLMAP does not have, marked in three images.
    let g = Vector3::new(0.1, -0.2, 0.15);
    let gw = world(&g);
    control.push_str(&format!("GCP1,{},{},{},control,0.01,0.01,0.02\n", gw.x, gw.y, gw.z));
    for photo in free.photos().iter().take(3) {
        let eo = photo.orientation.as_ref().unwrap().orientation();
        let cam = free.camera(&photo.camera).unwrap();
        let p = eo.object_from_photo.as_matrix().transpose() * (g - eo.centre_in_object);
        let uv = cam.model.project_photo_space(&p).unwrap();
        marks.push_str(&format!("{},GCP1,{},{}\n", photo.id.0, uv.x + 0.5, uv.y + 0.5));
    }
    std::fs::write(d.join("control.csv"), control).unwrap();
    std::fs::write(d.join("marks.csv"), marks).unwrap();
    let project = d.join("project.toml");
    let out = colinear()
        .args(["import", "colmap"])
        .arg(&dir)
        .arg("-o")
        .arg(&project)
        .args(["--sigma", "0.5", "--control"])
        .arg(d.join("control.csv"))
        .arg("--marks")
        .arg(d.join("marks.csv"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let bad = model.points[3].id;
    assert!(err.contains(&format!("control point {bad} lies 5.0")), "{err}");
    let text = std::fs::read_to_string(&project).unwrap();
    assert!(
        text.contains("s = 3.70000") && text.contains("The control holds the datum"),
        "{text}"
    );
    // The blunder is a check point now: the adjustment is not spoilt by it,
    // and its difference shows it.
    let results = d.join("results.json");
    let out = colinear()
        .arg("adjust")
        .arg(&project)
        .arg("-o")
        .arg(&results)
        .args(["--quiet", "--no-report", "--tables", "inline"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&results).unwrap()).unwrap();
    // The photos are in the world, where the similarity puts COLMAP's.
    for p in free.photos() {
        let want = world(&p.orientation.as_ref().unwrap().orientation().centre_in_object);
        let v = &r["photos"][&p.id.0];
        let got = Vector3::new(
            v["X0"].as_f64().unwrap(),
            v["Y0"].as_f64().unwrap(),
            v["Z0"].as_f64().unwrap(),
        );
        assert!((got - want).norm() < 0.05, "{}: {got} {want}", p.id.0);
    }
    let s0 = r["sigma0"].as_f64().unwrap();
    assert!((s0 - 1.0).abs() < 0.2, "σ0 {s0}");
    let dz = r["points"][bad.to_string()]["check_difference"]["Z"].as_f64().unwrap();
    assert!((dz.abs() - 5.0).abs() < 0.1, "{dz}");
    // Two control points give no similarity, and say so.
    let two: String = std::fs::read_to_string(d.join("control.csv"))
        .unwrap()
        .lines()
        .take(3)
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(d.join("two.csv"), two).unwrap();
    let out = colinear()
        .args(["import", "colmap"])
        .arg(&dir)
        .arg("-o")
        .arg(d.join("two.toml"))
        .arg("--control")
        .arg(d.join("two.csv"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("two.csv: 2 control point(s) placed in the network"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// The cargo-built binary carries no PROJ: a project in a CRS is refused
/// before any work, naming the file, the CRS and where PROJ is.
#[test]
fn a_crs_project_without_proj_is_refused_by_name() {
    let dir = copy_example("crs");
    let p = dir.join("project.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, text.replacen("[project]\n", "[project]\ncrs = \"EPSG:32632\"\n", 1)).unwrap();
    for cmd in ["adjust", "check"] {
        let out = colinear().arg(cmd).arg(&p).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{cmd}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("project.toml") && err.contains("EPSG:32632") && err.contains("pyproj"),
            "{cmd}: {err}"
        );
    }
    assert!(!dir.join("project.results.json").exists());
}
