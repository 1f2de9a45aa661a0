//! #29 item 1: no output replaces an input of the same run or a file
//! colinear did not write (docs/reliability.md, "Outputs"). Every command
//! is tried against each of its inputs, with and without `--force`.
#![allow(clippy::unwrap_used)]

mod common;

use common::{colmap_text_model, fails_with, repo, run, stderr};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn colinear() -> Command {
    common::colinear()
}

fn tmpdir(name: &str) -> PathBuf {
    common::tmpdir("outputs", name)
}

fn copy(from: &Path, files: &[&str], to: &Path) {
    for f in files {
        std::fs::copy(from.join(f), to.join(f)).unwrap();
    }
}

fn aerial(name: &str) -> PathBuf {
    let d = tmpdir(name);
    copy(
        &repo().join("examples/aerial"),
        &["project.toml", "observations.csv"],
        &d,
    );
    d
}

/// The run was refused with exit 2 naming `what`, and every file in
/// `kept` still holds what it held.
fn refused(o: &Output, what: &str, kept: &[(&Path, &[u8])]) {
    fails_with(o, 2, what);
    for (p, bytes) in kept {
        assert_eq!(&std::fs::read(p).unwrap(), bytes, "{} changed", p.display());
    }
}

fn snapshot(paths: &[PathBuf]) -> Vec<(PathBuf, Vec<u8>)> {
    paths.iter().map(|p| (p.clone(), std::fs::read(p).unwrap())).collect()
}

fn kept(s: &[(PathBuf, Vec<u8>)]) -> Vec<(&Path, &[u8])> {
    s.iter().map(|(p, b)| (p.as_path(), b.as_slice())).collect()
}

#[test]
fn adjust_never_replaces_its_project_or_tables_even_when_forced() {
    let d = aerial("adjust");
    let (p, obs) = (d.join("project.toml"), d.join("observations.csv"));
    let s = snapshot(&[p.clone(), obs.clone()]);
    for force in [false, true] {
        let f: &[&str] = if force { &["--force"] } else { &[] };
        for (flag, target) in [("-o", &p), ("-o", &obs), ("--report", &obs), ("--report", &p)] {
            let mut c = colinear();
            c.args(["adjust", "--quiet"]).arg(&p).arg(flag).arg(target).args(f);
            refused(&c.output().unwrap(), "is an input of this run", &kept(&s));
        }
    }
    // Through another name of the same file: a symbolic link, `..`.
    std::os::unix::fs::symlink(&obs, d.join("link.csv")).unwrap();
    let o = run(&[&"adjust", &"--quiet", &p, &"-o", &d.join("link.csv")]);
    refused(&o, "is an input of this run", &kept(&s));
    let o = run(&[&"adjust", &"--quiet", &p, &"-o", &d.join("sub/../observations.csv")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // Two outputs of one run on one file.
    let o = run(&[
        &"adjust",
        &"--quiet",
        &p,
        &"-o",
        &d.join("x.json"),
        &"--report",
        &d.join("x.json"),
    ]);
    refused(&o, "named for two outputs of this run", &kept(&s));
    assert!(!d.join("x.json").exists(), "refused before any work");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_named_output_onto_a_foreign_file_needs_force_and_colinears_own_are_replaced() {
    let d = aerial("foreign");
    let p = d.join("project.toml");
    let notes = d.join("notes.json");
    std::fs::write(&notes, "my notes").unwrap();
    let o = run(&[&"adjust", &"--quiet", &p, &"-o", &notes]);
    refused(
        &o,
        "notes.json: exists and was not written by colinear",
        &[(&notes, b"my notes")],
    );
    assert!(stderr(&o).contains("--force"), "the way out is named");
    let o = run(&[&"adjust", &"--quiet", &p, &"-o", &notes, &"--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Now colinear's: a second run replaces it without --force, and so
    // the default outputs beside the project.
    let o = run(&[&"adjust", &"--quiet", &p, &"-o", &notes]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&[&"adjust", &"--quiet", &p]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&[&"adjust", &"--quiet", &p]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn links_keep_their_node_and_devices_get_a_stream() {
    let d = aerial("links");
    let p = d.join("project.toml");
    // A link to a file colinear may write: the target is replaced, the
    // link stays a link.
    let target = d.join("target.json");
    std::fs::write(&target, "").unwrap();
    let link = d.join("r.json");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let o = run(&[&"adjust", &"--quiet", &"--no-report", &p, &"-o", &link]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(std::fs::read_to_string(&target)
        .unwrap()
        .contains("\"schema\": \"colinear.results/"));
    // -o /dev/stdout writes to standard output.
    let o = run(&[
        &"project",
        &repo().join("examples/projection/project.toml"),
        &"-o",
        &"/dev/stdout",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("photo,point,x,y"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn report_and_convert_never_replace_their_input() {
    let d = aerial("report");
    let p = d.join("project.toml");
    let o = run(&[&"adjust", &"--quiet", &"--no-report", &p]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = d.join("project.results.json");
    let s = snapshot(std::slice::from_ref(&r));
    for f in [None, Some("--force")] {
        let mut c = colinear();
        c.arg("report").arg(&r).arg("-o").arg(&r).args(f);
        refused(&c.output().unwrap(), "is an input of this run", &kept(&s));
    }
    // A project file given to `report` is named for what it is not.
    let o = run(&[&"report", &p]);
    refused(&o, "not a colinear results file", &[]);
    let c = d.join("calib.yml");
    std::fs::copy(repo().join("testdata/cameras/calib.yml"), &c).unwrap();
    let s = snapshot(std::slice::from_ref(&c));
    let o = run(&[
        &"camera",
        &"convert",
        &"--max-residual",
        &"100",
        &c,
        &"-o",
        &c,
        &"--force",
    ]);
    refused(&o, "is an input of this run", &kept(&s));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_tasks_never_replace_their_tables() {
    let d = tmpdir("tasks");
    let control = d.join("control.csv");
    let xy = d.join("xy.csv");
    std::fs::write(&control, "id,X,Y,Z\nA,0,0,0\nB,100,0,0\nC,0,100,0\nD,100,100,5\n").unwrap();
    std::fs::write(&xy, "photo,point,x,y\n1,A,-10,-10\n1,B,10,-10\n1,C,-10,10\n1,D,10,10\n").unwrap();
    let s = snapshot(&[control.clone(), xy.clone()]);
    for target in [&xy, &control] {
        let o = run(&[
            &"resect",
            &"--camera",
            &"c=100",
            &"--control",
            &control,
            &"--photo-points",
            &xy,
            &"-o",
            target,
            &"--force",
        ]);
        refused(&o, "is an input of this run", &kept(&s));
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn calibrate_never_replaces_its_marks_or_a_foreign_calibration() {
    let d = tmpdir("calibrate");
    copy(&repo().join("testdata/calibration"), &["target.csv", "marks.csv"], &d);
    let (t, m) = (d.join("target.csv"), d.join("marks.csv"));
    let s = snapshot(&[t.clone(), m.clone()]);
    for out in [&m, &t] {
        let o = run(&[
            &"calibrate",
            &"--quiet",
            &"--target",
            &t,
            &"--marks",
            &m,
            &"--project",
            out,
            &"--force",
        ]);
        refused(&o, "is an input of this run", &kept(&s));
    }
    // A foreign calibration.toml at the default output is refused, and
    // nothing of the run is written.
    std::fs::write(d.join("calibration.toml"), "# mine\n").unwrap();
    let o = run(&[&"calibrate", &"--quiet", &"--target", &t, &"--marks", &m]);
    refused(
        &o,
        "calibration.toml: exists and was not written by colinear",
        &[(&d.join("calibration.toml"), b"# mine\n")],
    );
    assert!(!d.join("calibration.observations.csv").exists());
    // So is a foreign OpenCV file, before the project is written.
    std::fs::remove_file(d.join("calibration.toml")).unwrap();
    std::fs::write(d.join("calibration.opencv.yml"), "%YAML:1.0\n").unwrap();
    let with_opencv_file = || {
        run(&[
            &"calibrate",
            &"--quiet",
            &"--width",
            &"1280",
            &"--height",
            &"960",
            &"--target",
            &t,
            &"--marks",
            &m,
        ])
    };
    let o = with_opencv_file();
    refused(
        &o,
        "calibration.opencv.yml: exists and was not written by colinear",
        &[],
    );
    assert!(!d.join("calibration.toml").exists());
    // Twice in a row: its own files are replaced.
    std::fs::remove_file(d.join("calibration.opencv.yml")).unwrap();
    for _ in 0..2 {
        let o = with_opencv_file();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(std::fs::read_to_string(d.join("calibration.opencv.yml"))
        .unwrap()
        .starts_with("%YAML:1.0\n---\n# written by colinear"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn colmap_import_and_export_never_replace_the_model() {
    let d = tmpdir("colmap");
    let model = colmap_text_model(&d);
    let files = ["cameras.txt", "images.txt", "points3D.txt", "frames.txt", "rigs.txt"];
    let paths: Vec<PathBuf> = files.iter().map(|f| model.join(f)).collect();
    let s = snapshot(&paths);
    let o = run(&[
        &"import",
        &"colmap",
        &model,
        &"-o",
        &model.join("cameras.txt"),
        &"--force",
    ]);
    refused(&o, "is an input of this run", &kept(&s));
    let project = d.join("p.toml");
    let o = run(&[&"import", &"colmap", &model, &"-o", &project]);
    assert!(o.status.success(), "{}", stderr(&o));
    let results = d.join("p.results.json");
    let o = run(&[&"adjust", &"--quiet", &"--no-report", &project]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&[
        &"export", &"colmap", &results, &"--model", &model, &"-o", &model, &"--force",
    ]);
    refused(&o, "is an input of this run", &kept(&s));
    // Into another directory: its foreign files are refused, none written.
    let other = d.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("points3D.txt"), "mine").unwrap();
    let o = run(&[&"export", &"colmap", &results, &"--model", &model, &"-o", &other]);
    refused(&o, "points3D.txt: exists and was not written by colinear", &[]);
    assert!(
        !other.join("cameras.txt").exists(),
        "nothing written before the refusal"
    );
    std::fs::remove_file(other.join("points3D.txt")).unwrap();
    for _ in 0..2 {
        let o = run(&[&"export", &"colmap", &results, &"--model", &model, &"-o", &other]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bal_and_generate_never_replace_an_input_or_a_foreign_file() {
    let d = tmpdir("bal");
    let bal = d.join("p.txt");
    std::fs::copy(repo().join("testdata/reference/bal/problem-49-7776-pre.txt"), &bal).unwrap();
    let s = snapshot(std::slice::from_ref(&bal));
    let o = run(&[
        &"bal",
        &"--max-iterations",
        &"1",
        &bal,
        &"--covariance",
        &bal,
        &"--force",
    ]);
    refused(&o, "is an input of this run", &kept(&s));
    let g = d.join("gen");
    std::fs::create_dir_all(&g).unwrap();
    std::fs::write(g.join("block.points.csv"), "mine").unwrap();
    let o = run(&[
        &"generate",
        &"aerial",
        &"--strips",
        &"2",
        &"--photos",
        &"4",
        &"--name",
        &"block",
        &"-o",
        &g,
    ]);
    refused(&o, "block.points.csv: exists and was not written by colinear", &[]);
    assert!(!g.join("block.toml").exists(), "nothing written before the refusal");
    std::fs::remove_file(g.join("block.points.csv")).unwrap();
    for _ in 0..2 {
        let o = run(&[
            &"generate",
            &"aerial",
            &"--strips",
            &"2",
            &"--photos",
            &"4",
            &"--name",
            &"block",
            &"-o",
            &g,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// #29 item 2: inputs that never end or block are refused by name.
#[test]
fn devices_and_fifos_are_refused_as_inputs_without_reading_them() {
    let d = tmpdir("devices");
    let fifo = d.join("fifo.toml");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let started = std::time::Instant::now();
    for input in [Path::new("/dev/zero"), fifo.as_path()] {
        let o = run(&[&"adjust", &input]);
        refused(&o, "not a regular file", &[]);
        let o = run(&[&"check", &input]);
        refused(&o, "not a regular file", &[]);
    }
    let o = run(&[&"report", &"/dev/urandom"]);
    refused(&o, "/dev/urandom: is a character device", &[]);
    let o = run(&[&"bal", &"/dev/zero"]);
    refused(&o, "/dev/zero: is a character device", &[]);
    assert!(started.elapsed().as_secs() < 20, "nothing read whole or waited on");
    std::fs::remove_dir_all(&d).unwrap();
}
