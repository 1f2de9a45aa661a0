//! Camera files users already have (#16 item 6), read into OpenCV's camera
//! model with their image size:
//!
//! - an OpenCV FileStorage calibration, YAML (`%YAML 1.2` or the older
//!   `%YAML:1.0`) or JSON, as `cv2.FileStorage` writes one: `camera_matrix`
//!   and `distortion_coefficients` (`!!opencv-matrix` with `rows`, `cols`,
//!   `dt`, `data`), `image_width`, `image_height`; other keys are ignored;
//! - COLMAP's `cameras.txt`: `CAMERA_ID MODEL WIDTH HEIGHT PARAMS…` for the
//!   models SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV and
//!   FULL_OPENCV. COLMAP puts the centre of the top-left pixel at (0.5, 0.5),
//!   OpenCV at (0, 0): its principal point is moved by half a pixel.

use crate::error::syntax;
use crate::input_file::{read_input_text, InputKind};
use crate::{FormatError, Location};
use colinear_geometry::opencv::OpenCvCamera;
use std::path::Path;

/// A camera read from a file, with its image size in pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraRecord {
    /// Its id: COLMAP's CAMERA_ID, or the file's stem for OpenCV.
    pub id: String,
    /// The camera, in OpenCV's pixel convention.
    pub camera: OpenCvCamera,
    /// Image width in pixels.
    pub width: f64,
    /// Image height in pixels.
    pub height: f64,
}

fn camera_of(
    path: &Path,
    line: Option<usize>,
    id: &str,
    k: &[f64; 9],
    dist: &[f64],
) -> Result<OpenCvCamera, FormatError> {
    OpenCvCamera::from_opencv(k, dist).map_err(|source| FormatError::Geometry {
        at: Location {
            path: path.to_path_buf(),
            line,
        },
        entry: "camera",
        id: id.to_string(),
        source,
    })
}

/// An OpenCV FileStorage calibration (`.yml`, `.yaml` or `.json`).
pub fn read_opencv_storage(path: &Path) -> Result<CameraRecord, FormatError> {
    let text = read_input_text(path, InputKind::Camera)?;
    let json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let fields = if json {
        json_fields(path, &text)?
    } else {
        yaml_fields(path, &text)?
    };
    // Only the four entries a camera needs are read; others (per-view
    // errors, extrinsics, binary blocks) may hold anything.
    let get = |key: &str| -> Result<(Vec<f64>, Option<usize>), FormatError> {
        let f = fields.iter().find(|f| f.key == key).ok_or_else(|| {
            syntax(
                path,
                None,
                format!("no {key} (an OpenCV calibration has camera_matrix, distortion_coefficients, image_width, image_height)"),
            )
        })?;
        if let Some(again) = fields.iter().filter(|g| g.key == key).nth(1) {
            let first = f.line.map_or(String::new(), |l| format!(" (first at line {l})"));
            return Err(syntax(path, again.line, format!("{key} is given twice{first}")));
        }
        let numbers = numbers(path, f)?;
        if let Some((rows, cols)) = f.shape {
            if rows * cols != numbers.len() {
                return Err(syntax(
                    path,
                    f.line,
                    format!("{key}: {rows} x {cols} matrix with {} values", numbers.len()),
                ));
            }
        }
        Ok((numbers, f.line))
    };
    let (k, k_line) = get("camera_matrix")?;
    let k: [f64; 9] = k
        .as_slice()
        .try_into()
        .map_err(|_| syntax(path, k_line, format!("camera_matrix has {} values, not 9", k.len())))?;
    let (dist, d_line) = get("distortion_coefficients")?;
    let size = |key: &str| -> Result<f64, FormatError> {
        let (v, line) = get(key)?;
        match v[..] {
            [x] if x.is_finite() && x >= 1.0 => Ok(x),
            _ => Err(syntax(path, line, format!("{key} {v:?} is not a size in pixels"))),
        }
    };
    let id = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(CameraRecord {
        camera: camera_of(path, k_line.or(d_line), &id, &k, &dist)?,
        width: size("image_width")?,
        height: size("image_height")?,
        id,
    })
}

/// One top-level entry of a FileStorage: its key, the text of its value
/// (a scalar, or a matrix's `data` list), the matrix's rows and columns,
/// and its line.
struct Field {
    key: String,
    text: String,
    shape: Option<(usize, usize)>,
    line: Option<usize>,
}

/// The numbers of an entry's text: comma- or space-separated, in brackets
/// or not, with YAML's `.nan`, `.inf` and `-.inf`.
fn numbers(path: &Path, f: &Field) -> Result<Vec<f64>, FormatError> {
    f.text
        .trim()
        .trim_start_matches('[')
        .trim_end_matches(']')
        .split([',', ' '])
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| match s.to_ascii_lowercase().as_str() {
            ".nan" => Ok(f64::NAN),
            ".inf" | "+.inf" => Ok(f64::INFINITY),
            "-.inf" => Ok(f64::NEG_INFINITY),
            _ => s
                .parse::<f64>()
                .map_err(|_| syntax(path, f.line, format!("{}: {s:?} is not a number", f.key))),
        })
        .collect()
}

/// The top-level entries of a FileStorage JSON.
fn json_fields(path: &Path, text: &str) -> Result<Vec<Field>, FormatError> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| syntax(path, Some(e.line()), e.to_string()))?;
    let Some(map) = v.as_object() else {
        return Err(syntax(path, None, "not an OpenCV FileStorage object"));
    };
    let list = |a: &[serde_json::Value]| a.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",");
    Ok(map
        .iter()
        .filter_map(|(k, v)| {
            let (text, shape) = match v {
                serde_json::Value::Number(n) => (n.to_string(), None),
                serde_json::Value::Object(m) => {
                    let data = m.get("data")?.as_array()?;
                    let dim = |d: &str| m.get(d).and_then(|x| x.as_u64()).map(|x| x as usize);
                    (list(data), dim("rows").zip(dim("cols")))
                }
                _ => return None,
            };
            Some(Field {
                key: k.clone(),
                text,
                shape,
                line: None,
            })
        })
        .collect())
}

/// The top-level entries of a FileStorage YAML: `key: value`, or
/// `key: !!opencv-matrix` with its indented `rows`, `cols` and `data: [...]`
/// (which may run over the following indented lines). ` #` starts a comment.
fn yaml_fields(path: &Path, text: &str) -> Result<Vec<Field>, FormatError> {
    let lines: Vec<&str> = text.lines().map(|l| l.split(" #").next().unwrap_or(l)).collect();
    if !lines.first().is_some_and(|l| l.starts_with("%YAML")) {
        return Err(syntax(
            path,
            Some(1),
            "not an OpenCV FileStorage YAML (no %YAML header)",
        ));
    }
    let indented = |l: &str| l.starts_with(' ') || l.starts_with('\t');
    let mut out = Vec::new();
    let mut i = 1;
    while i < lines.len() {
        let line = lines[i];
        let number = i + 1;
        i += 1;
        if line.trim().is_empty() || line.starts_with('#') || line.starts_with("---") || indented(line) {
            continue;
        }
        let Some((key, value)) = line.split_once(':') else {
            return Err(syntax(path, Some(number), format!("{line:?} is not `key: value`")));
        };
        let (key, value) = (key.trim().to_string(), value.trim());
        if value.starts_with("!!opencv-matrix") {
            let (mut data, mut rows, mut cols) = (String::new(), None, None);
            while i < lines.len() && indented(lines[i]) {
                let l = lines[i].trim();
                i += 1;
                if let Some(rest) = l.strip_prefix("data:") {
                    data.push_str(rest);
                    // The list runs on over indented lines until its `]`.
                    while !data.contains(']') && i < lines.len() && indented(lines[i]) {
                        data.push(' ');
                        data.push_str(lines[i]);
                        i += 1;
                    }
                } else if let Some(r) = l.strip_prefix("rows:") {
                    rows = r.trim().parse::<usize>().ok();
                } else if let Some(c) = l.strip_prefix("cols:") {
                    cols = c.trim().parse::<usize>().ok();
                }
            }
            out.push(Field {
                key,
                text: data,
                shape: rows.zip(cols),
                line: Some(number),
            });
        } else {
            out.push(Field {
                key,
                text: value.trim_matches('"').to_string(),
                shape: None,
                line: Some(number),
            });
        }
    }
    Ok(out)
}

/// An OpenCV FileStorage YAML of a camera, as `cv2.FileStorage` writes a
/// calibration (readable by `cv2.FileStorage(path, cv2.FILE_STORAGE_READ)`
/// and by [`read_opencv_storage`]); `comment` lines go first, after `---`.
/// The coefficients are written as 5 (k1, k2, p1, p2, k3) unless k4..k6 or
/// s1..s4 are used, then as 12.
pub fn opencv_storage_yaml(camera: &OpenCvCamera, width: f64, height: f64, comment: &str) -> String {
    let dist = camera.dist_coeffs();
    let list = |v: &[f64]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
    // OpenCV wants `%YAML:1.0` first: the mark of the output policy follows.
    let mut t = format!(
        "%YAML:1.0\n---\n# {} {}\n",
        crate::WRITTEN_BY,
        env!("CARGO_PKG_VERSION")
    );
    for line in comment.lines() {
        t.push_str(&format!("# {line}\n"));
    }
    t.push_str(&format!("image_width: {width}\nimage_height: {height}\n"));
    let k = camera.camera_matrix();
    t.push_str(&format!(
        "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {} ]\n",
        list(&k)
    ));
    t.push_str(&format!(
        "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: {}\n   dt: d\n   data: [ {} ]\n",
        dist.len(),
        list(&dist)
    ));
    t
}

/// COLMAP's `cameras.txt`, each camera as the OpenCV camera it is
/// ([`ColmapCamera::opencv`](crate::colmap_model::ColmapCamera::opencv)).
pub fn read_colmap_cameras(path: &Path) -> Result<Vec<CameraRecord>, FormatError> {
    crate::colmap_model::read_cameras_text(path)?
        .into_iter()
        .map(|c| {
            if c.width < 1 || c.height < 1 {
                return Err(syntax(
                    path,
                    None,
                    format!("camera {}: image size {} x {}", c.id, c.width, c.height),
                ));
            }
            let camera = c.opencv().map_err(|source| FormatError::Geometry {
                at: Location {
                    path: path.to_path_buf(),
                    line: None,
                },
                entry: "camera",
                id: c.id.to_string(),
                source,
            })?;
            Ok(CameraRecord {
                id: c.id.to_string(),
                camera,
                width: c.width as f64,
                height: c.height as f64,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../testdata/cameras")
            .join(name)
    }

    #[test]
    fn opencv_yaml_and_json_as_cv2_writes_them_read_the_same() {
        let y = read_opencv_storage(&data("calib.yml")).unwrap();
        let j = read_opencv_storage(&data("calib.json")).unwrap();
        assert_eq!(y.camera, j.camera);
        assert_eq!((y.width, y.height), (4000.0, 3000.0));
        assert_eq!((y.camera.fx, y.camera.cx, y.camera.cy), (6000.0, 2002.5, 1507.25));
        assert_eq!(y.camera.k[..3], [-0.12, 0.05, 0.003]);
        assert_eq!(y.camera.p, [1e-4, -2e-4]);
        let old = read_opencv_storage(&data("calib_yaml10.yml")).unwrap();
        assert_eq!(old.camera, y.camera);
    }

    #[test]
    fn what_is_written_reads_back() {
        let y = read_opencv_storage(&data("calib.yml")).unwrap();
        let dir = std::env::temp_dir().join(format!("colinear-camera-write-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for cam in [
            y.camera,
            OpenCvCamera {
                s: [1e-4, 0.0, 0.0, -2e-4],
                ..y.camera
            },
        ] {
            let p = dir.join("out.yml");
            std::fs::write(&p, opencv_storage_yaml(&cam, 4000.0, 3000.0, "a\nb")).unwrap();
            let back = read_opencv_storage(&p).unwrap();
            assert_eq!((back.camera, back.width, back.height), (cam, 4000.0, 3000.0));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn colmap_models_read_with_the_half_pixel_moved() {
        let c = read_colmap_cameras(&data("cameras.txt")).unwrap();
        assert_eq!(c.len(), 4);
        assert_eq!(
            (c[0].camera.fx, c[0].camera.fy, c[0].camera.cx),
            (2559.81, 2559.81, 1535.5)
        );
        assert_eq!(c[1].camera.fy, 2560.56);
        assert_eq!(c[2].camera.k[0], -0.0123);
        assert_eq!((c[3].camera.p, c[3].camera.cy), ([1e-4, -2e-4], 1507.25));
    }

    #[test]
    fn bad_files_name_the_file_and_line() {
        let dir = std::env::temp_dir().join(format!("colinear-camera-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("cameras.txt");
        std::fs::write(&p, "# x\n1 PINHOLE 100 100 50 50 1 2 3\n").unwrap();
        let e = read_colmap_cameras(&p).unwrap_err().to_string();
        assert!(
            e.contains("cameras.txt:2:") && e.contains("PINHOLE takes 4 parameters, 5 given"),
            "{e}"
        );
        std::fs::write(&p, "1 THIN_PRISM_FISHEYE 100 100 1 2 3\n").unwrap();
        let e = read_colmap_cameras(&p).unwrap_err().to_string();
        assert!(e.contains("THIN_PRISM_FISHEYE is not one colinear reads"), "{e}");
        std::fs::write(&p, "1 PINHOLE 100 100 -5 5 50 50\n").unwrap();
        let e = read_colmap_cameras(&p).unwrap_err().to_string();
        assert!(e.contains("cameras.txt:1:") && e.contains("camera 1"), "{e}");
        let y = dir.join("c.yml");
        std::fs::write(&y, "%YAML 1.2\n---\nimage_width: 10\nimage_height: 10\n").unwrap();
        let e = read_opencv_storage(&y).unwrap_err().to_string();
        assert!(e.contains("c.yml") && e.contains("no camera_matrix"), "{e}");
        // Entries a camera does not need may hold anything: NaN in
        // per-view errors, a base64 block, a commented value.
        std::fs::write(
            &y,
            "%YAML:1.0\n---\nimage_width: 4000 # px\nimage_height: \"3000\"\nper_view_errors: !!opencv-matrix\n   rows: 2\n   cols: 1\n   dt: d\n   data: [ .Nan, -.Inf ]\nblob: !!binary |\n   AAAA]\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 6000., 0., 2002.5, 0., 6000.,\n       1507.25, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n   data: [ -0.12, 0.05, 1e-4, -2e-4 ]\n",
        )
        .unwrap();
        let r = read_opencv_storage(&y).unwrap();
        assert_eq!((r.width, r.height, r.camera.cy), (4000.0, 3000.0, 1507.25));
        let bad = std::fs::read_to_string(&y).unwrap().replace("cols: 4", "cols: 5");
        std::fs::write(&y, bad).unwrap();
        let e = read_opencv_storage(&y).unwrap_err().to_string();
        assert!(e.contains("1 x 5 matrix with 4 values"), "{e}");
        std::fs::write(&y, "not yaml\n").unwrap();
        assert!(read_opencv_storage(&y).unwrap_err().to_string().contains("%YAML"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
