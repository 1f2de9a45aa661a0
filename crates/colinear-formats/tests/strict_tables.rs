//! #29 item 3: strict tables. An id given twice is refused by file and line
//! in every CSV, camera file and COLMAP model (no row silently wins); a
//! COLMAP model's tracks must agree with its images both ways; a cut text
//! model is refused; a quaternion of any norm gives its rotation.
#![allow(clippy::unwrap_used)]

use colinear_formats::camera_files::read_opencv_storage;
use colinear_formats::cameras_csv::read_cameras_csv;
use colinear_formats::colmap_model::read_colmap_model;
use colinear_formats::line_scanner_csv::parse_line_observations_csv;
use colinear_formats::orientations_csv::read_orientations_csv;
use colinear_formats::points_csv::parse_points_csv;
use colinear_geometry::{AngleUnit, RotationKind};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("colinear-strict-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn an_id_given_twice_in_a_table_is_refused_with_both_lines() {
    let e = parse_points_csv(
        "id,X,Y,Z\n# a comment\nA,1,2,3\nB,4,5,6\nA,1009.9,2,3\n",
        Path::new("control.csv"),
    )
    .unwrap_err()
    .to_string();
    assert_eq!(e, "control.csv:5: point A is given twice (first at line 3)");
    let d = tmpdir("tables");
    let orient = d.join("orient.csv");
    std::fs::write(
        &orient,
        "photo,X0,Y0,Z0,omega,phi,kappa\n1,0,0,1000,0,0,0\n2,500,0,1000,0,0,0\n1,9,9,9,0,0,0\n",
    )
    .unwrap();
    let e = read_orientations_csv(&orient, RotationKind::Opk, AngleUnit::Rad)
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with("orient.csv:4: photo 1 is given twice (first at line 2)"),
        "{e}"
    );
    let cams = d.join("cameras.csv");
    std::fs::write(&cams, "photo,c\n1,153\n1,100\n").unwrap();
    let e = read_cameras_csv(&cams).unwrap_err().to_string();
    assert!(
        e.ends_with("cameras.csv:3: photo 1 is given twice (first at line 2)"),
        "{e}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_repeated_line_observation_is_refused_and_another_sighting_is_not() {
    let text = "strip,line,point,time,x\nS1,nadir,P1,10.5,0.1\nS1,nadir,P1,12.0,0.2\nS1,nadir,P1,10.5,0.1\n";
    let e = parse_line_observations_csv(text, Path::new("obs.csv"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("obs.csv:4: observation S1/nadir/P1 at time 10.5"), "{e}");
    assert!(e.contains("first at line 2"), "{e}");
    // The same point seen again by the line at another time (a turn) is
    // another measurement.
    assert_eq!(
        parse_line_observations_csv(
            "strip,line,point,time,x\nS1,nadir,P1,10.5,0.1\nS1,nadir,P1,12.0,0.2\n",
            Path::new("o.csv")
        )
        .unwrap()
        .len(),
        2
    );
}

#[test]
fn an_opencv_entry_given_twice_is_refused() {
    let d = tmpdir("yaml");
    let text = std::fs::read_to_string(repo().join("testdata/cameras/calib.yml")).unwrap();
    let start = text.find("camera_matrix").unwrap();
    let end = text[start..].find("distortion_coefficients").unwrap() + start;
    let twice = format!("{}{}{}", &text[..end], &text[start..end], &text[end..]);
    let y = d.join("twice.yml");
    std::fs::write(&y, twice).unwrap();
    let e = read_opencv_storage(&y).unwrap_err().to_string();
    assert!(e.contains("camera_matrix is given twice (first at line"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// The text model of testdata/colmap with `edit` applied to one file.
fn edited_model(name: &str, file: &str, edit: impl Fn(&str) -> String) -> PathBuf {
    let d = tmpdir(name);
    for f in ["cameras.txt", "images.txt", "points3D.txt", "frames.txt", "rigs.txt"] {
        let t = std::fs::read_to_string(repo().join("testdata/colmap/text").join(f)).unwrap();
        std::fs::write(d.join(f), if f == file { edit(&t) } else { t }).unwrap();
    }
    d
}

fn model_error(name: &str, file: &str, edit: impl Fn(&str) -> String) -> String {
    let d = edited_model(name, file, edit);
    let e = read_colmap_model(&d).err().map(|e| e.to_string()).unwrap_or_default();
    std::fs::remove_dir_all(&d).unwrap();
    e
}

/// The data lines of a COLMAP text file, mapped by `f` (index, line).
fn map_data_lines(t: &str, f: impl Fn(usize, &str) -> String) -> String {
    let mut k = 0;
    t.lines()
        .map(|l| {
            if l.starts_with('#') || l.trim().is_empty() {
                l.to_string()
            } else {
                k += 1;
                f(k - 1, l)
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

#[test]
fn a_colmap_model_whose_parts_disagree_is_refused_by_name() {
    // The model as it is reads.
    let d = edited_model("ok", "", |t| t.to_string());
    assert_eq!(read_colmap_model(&d).unwrap().points.len(), 60);
    std::fs::remove_dir_all(&d).unwrap();
    // A CAMERA_ID twice.
    let e = model_error("camera-twice", "cameras.txt", |t| {
        let line = t.lines().find(|l| l.starts_with("1 ")).unwrap().to_string();
        format!("{t}{line}\n")
    });
    assert!(e.contains("cameras.txt: camera 1 is given twice"), "{e}");
    // A track naming an image that does not exist, a 2D point beyond the
    // image's, or a 2D point another 3D point holds.
    let e = model_error("unknown-image", "points3D.txt", |t| {
        map_data_lines(t, |k, l| if k == 0 { format!("{l} 99 0") } else { l.to_string() })
    });
    assert!(
        e.contains("point 1: its track names image 99, which is not in images.txt"),
        "{e}"
    );
    let e = model_error("index", "points3D.txt", |t| {
        map_data_lines(t, |k, l| if k == 0 { format!("{l} 1 100000") } else { l.to_string() })
    });
    assert!(e.contains("point 1: its track names 2D point 100000 of image 1"), "{e}");
    let e = model_error("disagree", "points3D.txt", |t| {
        map_data_lines(t, |k, l| {
            if k == 0 {
                // Point 1's first track element given to point 2 as well.
                l.to_string()
            } else if k == 1 {
                let f: Vec<&str> = l.split_whitespace().collect();
                let first = t.lines().find(|x| x.starts_with("1 ")).unwrap();
                let g: Vec<&str> = first.split_whitespace().collect();
                format!("{} {} {}", f.join(" "), g[8], g[9])
            } else {
                l.to_string()
            }
        })
    });
    assert!(e.contains("point 2: its track names 2D point"), "{e}");
    assert!(e.contains("gives to point 1"), "{e}");
    // A 2D point that says it sees a 3D point whose track lacks it.
    let e = model_error("one-way", "points3D.txt", |t| {
        map_data_lines(t, |k, l| {
            if k == 0 {
                let f: Vec<&str> = l.split_whitespace().collect();
                f[..f.len() - 2].join(" ")
            } else {
                l.to_string()
            }
        })
    });
    assert!(e.contains("images.txt: image 8"), "{e}");
    assert!(
        e.contains("sees point 1, whose track in points3D.txt does not hold it"),
        "{e}"
    );
    // Two images of one name would be one photo twice.
    let e = model_error("same-name", "images.txt", |t| {
        let first = t
            .lines()
            .find(|l| l.starts_with("1 "))
            .unwrap()
            .split_whitespace()
            .last()
            .unwrap()
            .to_string();
        map_data_lines(t, |k, l| {
            if k == 2 {
                let mut f: Vec<&str> = l.split_whitespace().collect();
                *f.last_mut().unwrap() = &first;
                f.join(" ")
            } else {
                l.to_string()
            }
        })
    });
    assert!(e.contains("is another image's too"), "{e}");
}

#[test]
fn a_cut_text_model_and_a_bad_point3d_id_are_refused() {
    // images.txt cut after its last image line: its 2D points are gone.
    let e = model_error("cut", "images.txt", |t| {
        let mut lines: Vec<&str> = t.lines().collect();
        lines.pop();
        lines.join("\n") + "\n"
    });
    assert!(e.contains("the file ends before its line of 2D points"), "{e}");
    // −1 is "no 3D point"; −5 is no id.
    let e = model_error("negative", "images.txt", |t| {
        map_data_lines(t, |k, l| {
            if k == 1 {
                let mut f: Vec<String> = l.split_whitespace().map(str::to_string).collect();
                f[2] = "-5".into();
                f.join(" ")
            } else {
                l.to_string()
            }
        })
    });
    assert!(e.contains("POINT3D_ID -5"), "{e}");
}

#[test]
fn a_colmap_quaternion_of_any_norm_is_its_rotation() {
    use colinear_formats::colmap_block::orientation_of_pose;
    let q = [0.33, -0.061, 0.94, 0.02];
    let t = [0.1, -0.2, 5.0];
    let unit = orientation_of_pose(q, t).unwrap();
    let huge = orientation_of_pose(q.map(|v| v * 1e200), t).unwrap();
    assert!((unit.centre_in_object - huge.centre_in_object).norm() < 1e-12);
    assert!(orientation_of_pose([0.0; 4], t).is_err());
}

/// #29: coordinates and control sigmas outside the documented range are
/// named by file, line and id, not blamed on another point or on rays.
#[test]
fn coordinates_and_sigmas_out_of_range_are_named_where_they_are() {
    let e = parse_points_csv("id,X,Y,Z\nA,1,2,3\nB,1e300,2,3\n", Path::new("pts.csv"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("pts.csv:3: point B: X "), "{e}");
    assert!(e.contains("1e300"), "{e}");
    let e = parse_points_csv("id,X,Y,Z,sX,sY,sZ\nA,1,2,3,0.01,1e-300,0.01\n", Path::new("pts.csv"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("pts.csv:2: point A: sY "), "{e}");
    let toml = "[[point]]\nid = \"A\"\nX = 1.0\nY = 2.0\nZ = 3.0\nsigma = [0.01, 0.01, 1e-300]\n";
    let e = colinear_formats::project::parse_project(toml, Path::new("p.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("p.toml:1: point A: sZ "), "{e}");
}
