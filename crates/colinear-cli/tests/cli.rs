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
