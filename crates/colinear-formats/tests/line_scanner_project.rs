//! Line scanner projects (#18 item 3): a simulated flight written as a
//! project reads back as the same block and adjusts as it does; bad input
//! is named by file, line and id; the IMU sigmas' conversion is checked
//! against numerical differentiation.
#![allow(clippy::unwrap_used, clippy::result_large_err)]

use colinear_formats::line_scanner_project::angle_sigmas_about_object_axes;
use colinear_formats::line_scanner_writer::write_line_scanner_project;
use colinear_formats::{read_any_project, read_project, AnyProject, FormatError, LineScannerProject};
use colinear_geometry::rotation::rotation_vector_between;
use colinear_geometry::{AngleUnit, Matrix3, RotationKind, Vector3};
use colinear_lsq::Options;
use colinear_photogrammetry::line_scanner::adjust_line_scanner;
use colinear_photogrammetry::line_scanner::synthetic::{line_scanner_flight, LineScannerConfig};
use std::path::{Path, PathBuf};

/// A directory of its own per test, removed after it.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Self {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let d = std::env::temp_dir().join(format!("colinear-ls-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        TempDir(d)
    }
    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn written(dir: &Path) -> (colinear_photogrammetry::line_scanner::LineScannerBlock, PathBuf) {
    let cfg = LineScannerConfig {
        seconds: 30.0,
        point_spacing: 250.0,
        ..LineScannerConfig::default()
    };
    let (block, _) = line_scanner_flight(&cfg, 7).unwrap();
    let path = write_line_scanner_project(
        &block,
        "ads",
        Some(cfg.fix_spacing),
        dir,
        "flight",
        "a test flight",
        &colinear_formats::Outputs::new(Vec::new(), true),
    )
    .unwrap();
    (block, path)
}

fn read_ls(path: &Path) -> Result<LineScannerProject, FormatError> {
    match read_any_project(path, &|_| ())? {
        AnyProject::LineScanner(p) => Ok(p),
        AnyProject::Frames(_) => panic!("read as frames"),
    }
}

#[test]
fn a_written_flight_reads_back_and_adjusts_as_the_block_does() {
    let dir = TempDir::new();
    let (block, path) = written(dir.path());
    let p = read_ls(&path).unwrap();
    let b = &p.block;
    assert_eq!(b.camera, block.camera);
    assert_eq!(b.points, block.points);
    assert_eq!(b.observations, block.observations, "times and x to the last bit");
    assert_eq!(b.strips.len(), block.strips.len());
    for (r, s) in b.strips.iter().zip(&block.strips) {
        assert_eq!(r.id, s.id);
        assert_eq!(r.trajectory.fixes().len(), s.trajectory.fixes().len());
        for (k, (f, g)) in r.trajectory.fixes().iter().zip(s.trajectory.fixes()).enumerate() {
            assert!((f.time - g.time).abs() < 1e-12, "fix {k}");
            assert!((f.centre_in_object - g.centre_in_object).norm() < 1e-9, "fix {k}");
            let angle = rotation_vector_between(g.object_from_sensor.as_matrix(), f.object_from_sensor.as_matrix())
                .unwrap()
                .norm();
            assert!(angle < 1e-12, "fix {k}: {angle} rad");
            let (gr, gs) = (r.gnss[k].unwrap(), s.gnss[k].unwrap());
            assert!((gr.0 - gs.0).norm() < 1e-9);
            assert_eq!(gr.1, gs.1);
            // The IMU's σ²I about the object axes, written as angle sigmas:
            // equal within the tilt's (1 − cos φ) (docs/project-file.md).
            let (ir, is) = (r.imu[k].unwrap().1.matrix(), s.imu[k].unwrap().1.matrix());
            assert!((ir - is).norm() < 2e-2 * is.norm(), "fix {k}: {ir} against {is}");
        }
    }
    let direct = adjust_line_scanner(&block, &Options::default()).unwrap();
    let read = adjust_line_scanner(b, &Options::default()).unwrap();
    let (s0, s1) = (direct.summary.sigma0.unwrap(), read.summary.sigma0.unwrap());
    assert!((s0 - s1).abs() < 1e-3 * s0, "σ0 {s0} directly, {s1} read");
    assert_eq!(direct.summary.redundancy, read.summary.redundancy);
}

/// `M diag(σ²) Mᵀ` against the numerical Jacobian of `Log(R(a + δ) R(a)ᵀ)`.
#[test]
fn angle_sigmas_turn_into_the_covariance_of_the_small_rotation() {
    let sigma = Vector3::new(1e-3, 2e-3, 3e-3);
    for kind in [RotationKind::Opk, RotationKind::Pok] {
        for a in [[0.0, 0.0, 0.0], [0.3, -0.4, 1.2], [-0.7, 0.5, -2.0]] {
            let r = |v: [f64; 3]| kind.matrix_from_params(&v, AngleUnit::Rad).unwrap();
            let r0 = r(a);
            let mut j = Matrix3::zeros();
            let h = 1e-6;
            for k in 0..3 {
                let (mut p, mut m) = (a, a);
                p[k] += h;
                m[k] -= h;
                let d = (rotation_vector_between(&r0, &r(p)).unwrap() - rotation_vector_between(&r0, &r(m)).unwrap())
                    / (2.0 * h);
                j.set_column(k, &d);
            }
            // rotation_vector_between(from, to) = Log(to fromᵀ): object axes.
            let numeric = j * Matrix3::from_diagonal(&sigma.component_mul(&sigma)) * j.transpose();
            let analytic = angle_sigmas_about_object_axes(kind, a, sigma).unwrap().matrix();
            assert!(
                (numeric - analytic).norm() < 1e-8 * analytic.norm(),
                "{kind} {a:?}: {numeric} against {analytic}"
            );
        }
    }
    assert!(angle_sigmas_about_object_axes(RotationKind::Quaternion, [0.0; 3], sigma).is_none());
}

/// The project text with `from` replaced by `to` (the edit must apply).
fn edited(path: &Path, file: &str, from: &str, to: &str) {
    let f = path.with_file_name(file);
    let text = std::fs::read_to_string(&f).unwrap();
    assert!(text.contains(from), "{from:?} not in {file}");
    std::fs::write(&f, text.replacen(from, to, 1)).unwrap();
}

fn error_of(edit: impl Fn(&Path)) -> String {
    let dir = TempDir::new();
    let (_, path) = written(dir.path());
    edit(&path);
    read_ls(&path).unwrap_err().to_string()
}

#[test]
fn bad_input_is_named_by_file_line_and_id() {
    type Edit = Box<dyn Fn(&Path)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|p| edited(p, "flight.S1.trajectory.csv", "\n2.0,", "\n-1.0,")),
            "flight.S1.trajectory.csv:3: trajectory record t = -1: time is not after the previous record's 0",
        ),
        (
            Box::new(|p| edited(p, "flight.observations.csv", "\nS1,", "\nS9,")),
            "flight.observations.csv:2: observation S9/",
        ),
        (
            Box::new(|p| edited(p, "flight.observations.csv", "S1,nadir,", "S1,middle,")),
            "line \"middle\" is not one of the camera's lines (forward, nadir, backward)",
        ),
        (
            Box::new(|p| {
                edited(
                    p,
                    "flight.observations.csv",
                    "\nS1,nadir,P000_000,0.0,",
                    "\nS1,nadir,P000_000,99.0,",
                )
            }),
            "time 99.0 s is outside strip S1's trajectory [0.0, 30.0]",
        ),
        (
            Box::new(|p| edited(p, "flight.toml", "c = 62.77", "c = 62.77\nk1 = 0.0")),
            "flight.toml:10: camera ads: k1 is not a line scanner camera's field",
        ),
        (
            Box::new(|p| edited(p, "flight.toml", "fix_spacing = 2.0", "fix_spacing = 1e-6")),
            "strip S1: fix_spacing 0.000001 s over the trajectory's 30 s gives more than 1000000 fixes",
        ),
        (
            Box::new(|p| edited(p, "flight.toml", "observations = \"flight.observations.csv\"\n", "")),
            "observations is missing",
        ),
        (
            Box::new(|p| {
                edited(
                    p,
                    "flight.toml",
                    "pixels = 12000 },\n  { name = \"nadir\"",
                    "pixels = 12000 },\n  { name = \"forward\"",
                )
            }),
            "two lines have one name",
        ),
        (
            Box::new(|p| edited(p, "flight.toml", "camera = \"ads\"", "camera = \"other\"")),
            "strip S1: camera \"other\" is not the project's camera \"ads\"",
        ),
        (
            Box::new(|p| {
                let f = p.with_file_name("flight.observations.csv");
                let text = std::fs::read_to_string(&f).unwrap();
                let mut lines: Vec<String> = text.lines().map(String::from).collect();
                lines[0] = "strip,line,point,line_number,x,sigma".into();
                std::fs::write(&f, lines.join("\n")).unwrap();
            }),
            "line_number needs the strip's line_rate and first_line_time",
        ),
        (
            Box::new(|p| {
                let f = p.with_file_name("flight.observations.csv");
                let text = std::fs::read_to_string(&f).unwrap();
                let mut lines: Vec<String> = text.lines().map(String::from).collect();
                let mut fields: Vec<String> = lines[1].split(',').map(String::from).collect();
                fields[4] = "1e300".into();
                lines[1] = fields.join(",");
                std::fs::write(&f, lines.join("\n") + "\n").unwrap();
            }),
            "flight.observations.csv:2: observation S1/nadir/P000_000: x = 1e300 is outside the range",
        ),
        (
            Box::new(|p| edited(p, "flight.toml", "photo_sigma = ", "photo_sigma = 1e-300 #")),
            "sigma = 1e-300 is outside the range colinear accepts",
        ),
        (
            Box::new(|p| edited(p, "flight.toml", "[project]\n", "[project]\ncrs = \"EPSG:32632\"\n")),
            "crs is not offered for line scanner projects yet",
        ),
        (
            Box::new(|p| {
                edited(
                    p,
                    "flight.toml",
                    "[project]\n",
                    "[project]\nresidual_frame = \"corrected\"\n",
                )
            }),
            "residual_frame is a frame camera's option",
        ),
        (
            Box::new(|p| {
                edited(
                    p,
                    "flight.toml",
                    "fix_spacing = 2.0",
                    "fix_spacing = 2.0\ngnss_sigma = [0.1, -1.0, 0.1]",
                )
            }),
            "strip S1: gnss_sigma -1 must be finite and > 0",
        ),
        (
            // A record's IMU sigmas no covariance can hold: named at the record.
            Box::new(|p| {
                let f = p.with_file_name("flight.S1.trajectory.csv");
                let text = std::fs::read_to_string(&f).unwrap();
                let mut lines: Vec<String> = text.lines().map(String::from).collect();
                let mut fields: Vec<String> = lines[3].split(',').map(String::from).collect();
                fields[10] = "1e200".into();
                lines[3] = fields.join(",");
                std::fs::write(&f, lines.join("\n") + "\n").unwrap();
            }),
            "flight.S1.trajectory.csv:4: trajectory record S1: imu sigmas",
        ),
        (
            // A turn the records are too sparse for: named at its record.
            Box::new(|p| {
                let f = p.with_file_name("flight.S1.trajectory.csv");
                let text = std::fs::read_to_string(&f).unwrap();
                let mut lines: Vec<String> = text.lines().map(String::from).collect();
                let mut fields: Vec<String> = lines[5].split(',').map(String::from).collect();
                fields[4] = "150.0".into();
                lines[5] = fields.join(",");
                std::fs::write(&f, lines.join("\n") + "\n").unwrap();
            }),
            "flight.S1.trajectory.csv:6: trajectory record S1: attitude turns by",
        ),
    ];
    for (edit, expected) in cases {
        let e = error_of(edit);
        assert!(e.contains(expected), "{e}\n  should contain {expected:?}");
    }
}

#[test]
fn line_numbers_and_pixels_become_times_and_x() {
    let dir = TempDir::new();
    let (block, path) = written(dir.path());
    let o = &block.observations[0];
    let line = &block.camera.lines[o.line];
    let (rate, t0) = (800.0, -0.25);
    let n = (o.time - t0) * rate;
    let pixel = (o.x - line.x_of_pixel[0]) / line.x_of_pixel[1];
    let f = path.with_file_name("flight.observations.csv");
    let text = std::fs::read_to_string(&f).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[0] = "strip,line,point,line_number,pixel,sigma".into();
    lines.truncate(2);
    lines[1] = format!("S1,{},{},{n:?},{pixel:?},", line.name, o.point);
    std::fs::write(&f, lines.join("\n") + "\n").unwrap();
    edited(
        &path,
        "flight.toml",
        "fix_spacing = 2.0",
        "fix_spacing = 2.0\nline_rate = 800.0\nfirst_line_time = -0.25",
    );
    let p = read_ls(&path).unwrap();
    let r = &p.block.observations[0];
    assert!((r.time - o.time).abs() < 1e-12, "{} against {}", r.time, o.time);
    assert!((r.x - o.x).abs() < 1e-12, "{} against {}", r.x, o.x);
    // A pixel off the line is refused.
    let bad = format!("S1,{},{},{n:?},12000.0,", line.name, o.point);
    std::fs::write(&f, lines[0].clone() + "\n" + &bad + "\n").unwrap();
    let e = read_ls(&path).unwrap_err().to_string();
    assert!(e.contains("pixel 12000 is outside line"), "{e}");
}

#[test]
fn frame_readers_refuse_a_line_scanner_project_by_name() {
    let dir = TempDir::new();
    let (_, path) = written(dir.path());
    let e = read_project(&path).unwrap_err();
    assert!(matches!(e, FormatError::LineScannerProject(_)), "{e}");
    assert!(e.to_string().contains("a line scanner project"), "{e}");
    // And a frame camera does not take lines.
    let frames = dir.path().join("frames.toml");
    std::fs::write(
        &frames,
        "[[camera]]\nid = \"c\"\nc = 100.0\nlines = [{ name = \"n\", y = 0.0, x = [0.0, 1.0], pixels = 10 }]\n",
    )
    .unwrap();
    let e = read_project(&frames).unwrap_err().to_string();
    assert!(e.contains("lines are a line scanner camera's"), "{e}");
}

/// Fixes denser than the records: each record informs one fix (its
/// nearest), so the GNSS/IMU observations count once, not once per fix
/// (fixes every 0.1 s on records every 2 s would otherwise weigh each
/// record 20 times and fail the χ² test). The fixes between hang on the
/// images alone, and where those are too sparse the check names them.
#[test]
fn fixes_denser_than_the_records_count_each_record_once() {
    let dir = TempDir::new();
    let (block, path) = written(dir.path());
    let records = block.strips[0].trajectory.fixes().len();
    edited(&path, "flight.toml", "fix_spacing = 2.0", "fix_spacing = 0.5");
    edited(&path, "flight.toml", "fix_spacing = 2.0", "fix_spacing = 0.5");
    let p = read_ls(&path).unwrap();
    let s = &p.block.strips[0];
    assert_eq!(s.trajectory.fixes().len(), 4 * (records - 1) + 1);
    assert_eq!(s.gnss.iter().flatten().count(), records);
    assert_eq!(s.imu.iter().flatten().count(), records);
    // Each prior sits at a record's time.
    for (f, g) in s.trajectory.fixes().iter().zip(&s.gnss) {
        assert_eq!(
            g.is_some(),
            (f.time / 2.0 - (f.time / 2.0).round()).abs() < 1e-9,
            "t = {}",
            f.time
        );
    }
    // This flight's points are 250 m apart (4 s of flight): fixes half a
    // second apart are not all held by them, and the check says which.
    let e = adjust_line_scanner(&p.block, &Options::default()).unwrap_err();
    let message = e.to_string();
    assert!(
        message.contains("not solvable") && message.contains("undetermined") && message.contains("more errors"),
        "{message}"
    );
}
