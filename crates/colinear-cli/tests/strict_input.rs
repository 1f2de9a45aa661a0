//! #29 items 3 and 4 from the command line: duplicates refused by file and
//! line, exit statuses that tell the truth, arguments in their range.
#![allow(clippy::unwrap_used)]

mod common;

use common::{colinear, colmap_text_model, fails_with, repo, run, stderr};
use std::path::{Path, PathBuf};

fn tmpdir(name: &str) -> PathBuf {
    common::tmpdir("strict-cli", name)
}

/// A vertical photo 1000 above four control points, its photo points
/// exact for c = 100.
fn resection_inputs(d: &Path) -> (PathBuf, PathBuf) {
    let control = d.join("control.csv");
    let xy = d.join("xy.csv");
    let pts = [
        ("A", 0.0, 0.0, 0.0),
        ("B", 400.0, 0.0, 10.0),
        ("C", 0.0, 400.0, -5.0),
        ("D", 400.0, 400.0, 20.0),
    ];
    let (x0, y0, z0, c) = (200.0, 200.0, 1000.0, 100.0);
    let mut ctext = String::from("id,X,Y,Z\n");
    let mut xtext = String::from("photo,point,x,y\n");
    for (id, x, y, z) in pts {
        ctext.push_str(&format!("{id},{x},{y},{z}\n"));
        let s = -c / (z - z0);
        xtext.push_str(&format!("1,{id},{},{}\n", s * (x - x0), s * (y - y0)));
    }
    std::fs::write(&control, ctext).unwrap();
    std::fs::write(&xy, xtext).unwrap();
    (control, xy)
}

#[test]
fn a_control_point_listed_twice_is_refused_not_taken_last() {
    let d = tmpdir("twice");
    let (control, xy) = resection_inputs(&d);
    let ok = colinear()
        .args(["resect", "--camera", "c=100", "--control"])
        .arg(&control)
        .arg("--photo-points")
        .arg(&xy)
        .output()
        .unwrap();
    assert!(ok.status.success(), "{}", stderr(&ok));
    let mut text = std::fs::read_to_string(&control).unwrap();
    text.push_str("A,2124,0,0\n");
    std::fs::write(&control, text).unwrap();
    let o = colinear()
        .args(["resect", "--camera", "c=100", "--control"])
        .arg(&control)
        .arg("--photo-points")
        .arg(&xy)
        .output()
        .unwrap();
    fails_with(&o, 2, "control.csv:6: point A is given twice (first at line 2)");
    // A --camera key given twice.
    let o = colinear()
        .args([
            "resect",
            "--camera",
            "model=opencv,fx=1000,fy=1000,cx=0,cy=0,fx=2000",
            "--control",
        ])
        .arg(&control)
        .arg("--photo-points")
        .arg(&xy)
        .output()
        .unwrap();
    fails_with(&o, 2, "--camera: fx is given twice");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn intersect_and_monoplot_exit_3_when_rows_fail_and_name_the_photo() {
    let d = tmpdir("fail");
    let (_, xy) = resection_inputs(&d);
    // The photo's orientation as written, and the same angles read in the
    // wrong unit: every ray misses.
    let orient = d.join("orient.csv");
    std::fs::write(
        &orient,
        "photo,X0,Y0,Z0,omega,phi,kappa\n1,200,200,1000,0,0,0\n2,600,200,1000,0,0,0\n",
    )
    .unwrap();
    let mut obs = std::fs::read_to_string(&xy).unwrap();
    for l in std::fs::read_to_string(&xy).unwrap().lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        // Photo 2 sees each point 400 further along x: x shifted by 40.
        let x: f64 = f[2].parse().unwrap();
        obs.push_str(&format!("2,{},{},{}\n", f[1], x - 40.0, f[3]));
    }
    std::fs::write(&xy, obs).unwrap();
    let o = colinear()
        .args(["monoplot", "--camera", "c=100", "--z", "0", "--orientations"])
        .arg(&orient)
        .arg("--photo-points")
        .arg(&xy)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    // A photo looking up: every ray points away from the plane.
    std::fs::write(
        &orient,
        "photo,X0,Y0,Z0,omega,phi,kappa\n1,200,200,1000,3.14159,0,0\n2,600,200,1000,3.14159,0,0\n",
    )
    .unwrap();
    let o = colinear()
        .args(["monoplot", "--camera", "c=100", "--z", "0", "--orientations"])
        .arg(&orient)
        .arg("--photo-points")
        .arg(&xy)
        .output()
        .unwrap();
    fails_with(&o, 3, "8 of 8 photo point(s) not monoplotted");
    assert!(stderr(&o).contains("photo 1 point A:"), "{}", stderr(&o));
    // Every point in one photo only: no row can be intersected.
    let one = d.join("one.csv");
    let text = std::fs::read_to_string(&xy).unwrap();
    std::fs::write(
        &one,
        text.lines()
            .filter(|l| !l.starts_with("2,"))
            .collect::<Vec<_>>()
            .join("\n"),
    )
    .unwrap();
    let o = colinear()
        .args(["intersect", "--camera", "c=100", "--orientations"])
        .arg(&orient)
        .arg("--photo-points")
        .arg(&one)
        .output()
        .unwrap();
    fails_with(&o, 3, "4 of 4 point(s) not intersected");
    let e = stderr(&o);
    assert!(e.contains("point A: "), "{e}");
    assert!(!e.contains("photo 0") && !e.contains("ray 0"), "ids, not indices: {e}");
    // Arguments out of their range.
    for (flag, value, what) in [
        ("--z", "nan", "--z NaN must be a finite height"),
        ("--dtm-sigma", "-1", "--dtm-sigma -1"),
    ] {
        let mut c = colinear();
        c.args(["monoplot", "--camera", "c=100", "--orientations"]).arg(&orient);
        c.arg("--photo-points").arg(&xy);
        if flag != "--z" {
            c.args(["--z", "0"]);
        }
        let o = c.arg(format!("{flag}={value}")).output().unwrap();
        fails_with(&o, 2, what);
    }
    let grid = d.join("nodata.asc");
    std::fs::write(
        &grid,
        "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 100\nNODATA_value -9999\n-9999 -9999\n-9999 -9999\n",
    )
    .unwrap();
    let o = colinear()
        .args(["monoplot", "--camera", "c=100", "--orientations"])
        .arg(&orient)
        .arg("--photo-points")
        .arg(&xy)
        .arg("--dtm")
        .arg(&grid)
        .output()
        .unwrap();
    fails_with(&o, 2, "every cell is NODATA");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn limits_and_sizes_out_of_range_are_refused_not_read_as_none() {
    let project = repo().join("examples/aerial/project.toml");
    for v in ["-1", "nan", "inf"] {
        let o = colinear()
            .arg("adjust")
            .arg(&project)
            .arg(format!("--time-limit={v}"))
            .arg("--show-config")
            .output()
            .unwrap();
        fails_with(&o, 2, "is not a number of seconds >= 0");
    }
    let o = colinear()
        .args([
            "calibrate",
            "--width",
            "0",
            "--height",
            "960",
            "--target",
            "t.csv",
            "--marks",
            "m.csv",
        ])
        .output()
        .unwrap();
    fails_with(&o, 2, "is not a size in pixels");
}

#[test]
fn fixed_without_a_given_value_is_refused() {
    let d = tmpdir("fixed");
    for f in ["project.toml", "observations.csv"] {
        std::fs::copy(repo().join("examples/aerial").join(f), d.join(f)).unwrap();
    }
    let p = d.join("project.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    let at = text.find("[[photo]]").unwrap();
    let line_end = text[at..].find("\n").unwrap() + at + 1;
    let edited = format!("{}fixed = [\"Z0\"]\n{}", &text[..line_end], &text[line_end..]);
    assert!(
        !edited[at..].split("[[photo]]").nth(1).unwrap().contains("approx"),
        "the example's photos have no approx"
    );
    std::fs::write(&p, edited).unwrap();
    let o = colinear().arg("check").arg(&p).output().unwrap();
    fails_with(
        &o,
        2,
        "fixed holds components at their given value, and this photo gives none",
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn export_refuses_a_camera_type_that_cannot_hold_the_adjusted_values() {
    let d = tmpdir("export-type");
    let model = colmap_text_model(&d);
    let export = |results: &Path| {
        run(&[
            &"export",
            &"colmap",
            &results,
            &"--model",
            &model,
            &"-o",
            &d.join("out"),
        ])
    };
    let project = d.join("p.toml");
    let o = colinear()
        .args(["import", "colmap"])
        .arg(&model)
        .arg("-o")
        .arg(&project)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let o = colinear()
        .args(["adjust", "--quiet", "--no-report"])
        .arg(&project)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    // Camera 1 was SIMPLE_RADIAL (f, cx, cy, k): its adjusted k does not
    // fit a SIMPLE_PINHOLE.
    let cams = std::fs::read_to_string(model.join("cameras.txt")).unwrap();
    let edited: String = cams
        .lines()
        .map(|l| {
            if l.starts_with("1 SIMPLE_RADIAL") {
                let f: Vec<&str> = l.split_whitespace().collect();
                format!("1 SIMPLE_PINHOLE {} {} {} {} {}\n", f[2], f[3], f[4], f[5], f[6])
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    std::fs::write(model.join("cameras.txt"), edited).unwrap();
    let o = export(&d.join("p.results.json"));
    fails_with(&o, 2, "camera 1: a SIMPLE_PINHOLE camera cannot hold the adjusted k1");
    // Results of another schema are refused as report refuses them.
    let r = d.join("p.results.json");
    let text = std::fs::read_to_string(&r)
        .unwrap()
        .replace("colinear.results/2", "colinear.results/1");
    std::fs::write(d.join("old.json"), text).unwrap();
    let o = export(&d.join("old.json"));
    fails_with(&o, 2, "not colinear results");
    std::fs::remove_dir_all(&d).unwrap();
}

/// #29: `resect --approx` with a poor approximation (the README: poor
/// approximations are replaced) gives the right photo, saying so; an angle
/// beyond a full turn in its unit is refused.
#[test]
fn a_poor_given_approximation_is_replaced_and_a_turn_too_far_refused() {
    let d = tmpdir("approx");
    let (control, xy) = resection_inputs(&d);
    let approx = d.join("approx.csv");
    // Below the ground, looking down: every point behind the photo.
    std::fs::write(&approx, "photo,X0,Y0,Z0,omega,phi,kappa\n1,200,200,-1000,0,0,0\n").unwrap();
    let o = run(&[
        &"resect",
        &"--camera",
        &"c=100",
        &"--control",
        &control,
        &"--photo-points",
        &xy,
        &"--approx",
        &approx,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("photo 1: the approximation given in --approx led to no solution"),
        "{}",
        stderr(&o)
    );
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let row: Vec<&str> = out.lines().nth(1).unwrap().split(',').collect();
    let x0: f64 = row[2].parse().unwrap();
    assert!((x0 - 200.0).abs() < 1e-3, "{out}");
    assert!(out.contains("replacing the given one"), "{out}");
    std::fs::write(&approx, "photo,X0,Y0,Z0,omega,phi,kappa\n1,200,200,1000,1000,0,0\n").unwrap();
    let o = run(&[
        &"resect",
        &"--camera",
        &"c=100",
        &"--angle-unit",
        &"gon",
        &"--control",
        &control,
        &"--photo-points",
        &xy,
        &"--approx",
        &approx,
    ]);
    fails_with(&o, 2, "omega = 1000 gon is more than a full turn (400 gon)");
    std::fs::remove_dir_all(&d).unwrap();
}

/// #29: a mark on an image the COLMAP model does not have is refused by
/// file and line, not dropped with a warning that blames its point.
#[test]
fn a_mark_on_an_unknown_image_is_named() {
    let d = tmpdir("marks");
    let model = colmap_text_model(&d);
    let (control, marks) = (d.join("control.csv"), d.join("marks.csv"));
    std::fs::write(&control, "id,X,Y,Z\nG1,0,0,0\nG2,1,0,0\nG3,0,1,0\n").unwrap();
    let name = "camera000001_frame000000.png";
    std::fs::write(
        &marks,
        format!("photo,point,x,y\n{name},G1,100,100\nnope.png,G1,200,200\n"),
    )
    .unwrap();
    let o = run(&[
        &"import",
        &"colmap",
        &model,
        &"-o",
        &d.join("p.toml"),
        &"--control",
        &control,
        &"--marks",
        &marks,
    ]);
    fails_with(
        &o,
        2,
        "marks.csv:3: mark G1: photo \"nope.png\" is no image of the COLMAP model",
    );
    std::fs::remove_dir_all(&d).unwrap();
}
