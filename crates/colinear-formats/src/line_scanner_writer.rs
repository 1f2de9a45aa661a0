//! Writes a line scanner block as a project (docs/project-file.md, "Line
//! scanners"): `STEM.toml`, one trajectory file per strip, the points and
//! the observations, every number in the shortest text that reads back to
//! the same f64.

use crate::{FormatError, Outputs};
use colinear_geometry::{AngleUnit, RotationKind};
use colinear_photogrammetry::line_scanner::LineScannerBlock;
use colinear_photogrammetry::PointRole;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Writes `block` under `dir` as `STEM.toml` with `STEM.STRIP.trajectory.csv`,
/// `STEM.points.csv` and `STEM.observations.csv`; angles in degrees,
/// rotations omega-phi-kappa. A fix's GNSS sigmas are written per axis;
/// its IMU covariance (about the object axes) as the angle sigmas of its
/// diagonal, which is exact for a covariance σ²I at omega = phi = 0 and
/// within (1 − cos phi) of it near nadir; a point's as its axis sigmas.
/// Returns the project's path.
pub fn write_line_scanner_project(
    block: &LineScannerBlock,
    camera_id: &str,
    fix_spacing: Option<f64>,
    dir: &Path,
    stem: &str,
    comment: &str,
    outputs: &Outputs,
) -> Result<PathBuf, FormatError> {
    std::fs::create_dir_all(dir).map_err(|source| FormatError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let unit = AngleUnit::Deg;
    let sigma = block.observations.first().map_or(0.001, |o| o.sigma);
    let mut files: Vec<(PathBuf, String)> = Vec::new();
    let mut toml = String::new();
    for l in comment.lines() {
        let _ = writeln!(toml, "# {l}");
    }
    let _ = writeln!(
        toml,
        "\n[project]\nangle_unit = \"deg\"\nrotation = \"opk\"\nphoto_sigma = {sigma:?}\npoints = \"{stem}.points.csv\"\nobservations = \"{stem}.observations.csv\"\n"
    );
    let c = &block.camera;
    let _ = writeln!(
        toml,
        "[[camera]]\nid = \"{camera_id}\"\nmodel = \"line_scanner\"\nc = {:?}",
        c.c
    );
    let _ = writeln!(toml, "lines = [");
    for l in &c.lines {
        let x: Vec<String> = l.x_of_pixel.iter().map(|a| format!("{a:?}")).collect();
        let _ = writeln!(
            toml,
            "  {{ name = \"{}\", y = {:?}, x = [{}], pixels = {} }},",
            l.name,
            l.y,
            x.join(", "),
            l.pixels
        );
    }
    let _ = writeln!(toml, "]");
    for s in &block.strips {
        let file = format!("{stem}.{}.trajectory.csv", s.id);
        let _ = writeln!(
            toml,
            "\n[[strip]]\nid = \"{}\"\ncamera = \"{camera_id}\"\ntrajectory = \"{file}\"",
            s.id
        );
        if let Some(d) = fix_spacing {
            let _ = writeln!(toml, "fix_spacing = {d:?}");
        }
        let mut csv = String::from("time,X0,Y0,Z0,omega,phi,kappa,sX0,sY0,sZ0,somega,sphi,skappa\n");
        let gnss = s.gnss.iter().map(Some).chain(std::iter::repeat(None));
        let imu = s.imu.iter().map(Some).chain(std::iter::repeat(None));
        for ((f, g), i) in s.trajectory.fixes().iter().zip(gnss).zip(imu) {
            // The record is the GNSS/IMU observation where there is one,
            // else the fix's approximation.
            let centre = g.and_then(|g| g.as_ref()).map_or(f.centre_in_object, |g| g.0);
            let r = i.and_then(|i| i.as_ref()).map_or(f.object_from_sensor, |i| i.0);
            let a = RotationKind::Opk
                .params_from_matrix(r.as_matrix(), unit)
                .map_err(|source| FormatError::Geometry {
                    at: crate::Location {
                        path: dir.join(&file),
                        line: None,
                    },
                    entry: "strip",
                    id: s.id.clone(),
                    source,
                })?;
            let _ = write!(
                csv,
                "{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
                f.time, centre.x, centre.y, centre.z, a[0], a[1], a[2]
            );
            match g.and_then(|g| g.as_ref()) {
                Some((_, s)) => {
                    let v = s.axis_sigmas();
                    let _ = write!(csv, ",{:?},{:?},{:?}", v.x, v.y, v.z);
                }
                None => csv.push_str(",,,"),
            }
            match i.and_then(|i| i.as_ref()) {
                Some((_, s)) => {
                    let v = s.axis_sigmas().map(|x| unit.from_rad(x));
                    let _ = writeln!(csv, ",{:?},{:?},{:?}", v.x, v.y, v.z);
                }
                None => csv.push_str(",,,\n"),
            }
        }
        files.push((dir.join(&file), csv));
    }
    let mut points = String::from("id,X,Y,Z,role,sX,sY,sZ\n");
    for p in &block.points {
        let role = match p.role {
            PointRole::Control => "control",
            PointRole::Check => "check",
            PointRole::Tie => "tie",
        };
        match p.point_in_object {
            Some(x) => {
                let _ = write!(points, "{},{:?},{:?},{:?},{role}", p.id, x.x, x.y, x.z);
            }
            None => {
                let _ = write!(points, "{},,,,{role}", p.id);
            }
        }
        match p.sigma {
            Some(s) => {
                let v = s.axis_sigmas();
                let _ = writeln!(points, ",{:?},{:?},{:?}", v.x, v.y, v.z);
            }
            None => points.push_str(",,,\n"),
        }
    }
    files.push((dir.join(format!("{stem}.points.csv")), points));
    let mut obs = String::from("strip,line,point,time,x,sigma\n");
    for o in &block.observations {
        let _ = write!(
            obs,
            "{},{},{},{:?},{:?}",
            block.strips[o.strip].id, c.lines[o.line].name, o.point, o.time, o.x
        );
        if o.sigma == sigma {
            obs.push_str(",\n");
        } else {
            let _ = writeln!(obs, ",{:?}", o.sigma);
        }
    }
    files.push((dir.join(format!("{stem}.observations.csv")), obs));
    let path = dir.join(format!("{stem}.toml"));
    files.push((path.clone(), toml));
    for (p, _) in &files {
        outputs.check(p)?;
    }
    for (p, text) in &files {
        outputs.write_text(p, text)?;
    }
    Ok(path)
}
