//! COLMAP's sparse model as COLMAP writes it (#17 item 1), text
//! (`cameras.txt`, `images.txt`, `points3D.txt`) or binary (`.bin`), in
//! the current layout with `rigs` and `frames` beside them (COLMAP 3.12,
//! pycolmap 4) or the older one without. Values are kept as COLMAP has
//! them: its `cam_from_world` quaternion (w, x, y, z, Hamilton) and
//! translation, pixels with the centre of the top-left pixel at (0.5,
//! 0.5). [`crate::colmap_block`] converts to colinear's conventions.
//!
//! Layouts (COLMAP's `doc/format.rst`, `src/colmap/scene/reconstruction_io_*`):
//!
//! ```text
//! cameras    CAMERA_ID MODEL WIDTH HEIGHT PARAMS…              u32 id, i32 model, u64 w, u64 h, f64 params
//! images     IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME      u32 id, 7 f64, u32 camera, name\0,
//!            X Y POINT3D_ID …  (−1: none)                       u64 n, n × (f64 x, f64 y, u64 point; u64::MAX: none)
//! points3D   POINT3D_ID X Y Z R G B ERROR (IMAGE_ID POINT2D_IDX)…  u64 id, 3 f64, 3 u8, f64, u64 n, n × (u32, u32)
//! rigs       RIG_ID NUM_SENSORS [REF_TYPE REF_ID [TYPE ID HAS_POSE [7]]…]
//! ```
//!
//! An image's pose in `images` is its camera's `cam_from_world`, which is
//! all colinear needs of `frames`; a rig with more than one sensor is read
//! (its images are photos of their own) and [`ColmapModel::rig_sensors`]
//! says how many it has.

use crate::error::syntax;
use crate::input_file::{read_input_text, InputKind};
use crate::{FormatError, Location};
use std::path::{Path, PathBuf};

/// COLMAP's camera models colinear reads, by model id, with their
/// parameters in COLMAP's order: the subsets of OpenCV's camera they are
/// (`doc/cameras.rst`; `f` is fx = fy, `k` is k1).
pub const COLMAP_CAMERA_MODELS: [(i32, &str, &[&str]); 6] = [
    (0, "SIMPLE_PINHOLE", &["f", "cx", "cy"]),
    (1, "PINHOLE", &["fx", "fy", "cx", "cy"]),
    (2, "SIMPLE_RADIAL", &["f", "cx", "cy", "k"]),
    (3, "RADIAL", &["f", "cx", "cy", "k1", "k2"]),
    (4, "OPENCV", &["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"]),
    (
        6,
        "FULL_OPENCV",
        &["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"],
    ),
];

/// A camera as COLMAP has it.
#[derive(Debug, Clone, PartialEq)]
pub struct ColmapCamera {
    /// CAMERA_ID.
    pub id: u32,
    /// Its model's name (one of [`COLMAP_CAMERA_MODELS`]).
    pub model: String,
    /// Image width in pixels.
    pub width: u64,
    /// Image height in pixels.
    pub height: u64,
    /// The model's parameters in COLMAP's order and pixel convention.
    pub params: Vec<f64>,
}

/// An image: its pose and its 2D points.
#[derive(Debug, Clone, PartialEq)]
pub struct ColmapImage {
    /// IMAGE_ID.
    pub id: u32,
    /// `cam_from_world` rotation, quaternion (w, x, y, z).
    pub rotation: [f64; 4],
    /// `cam_from_world` translation.
    pub translation: [f64; 3],
    /// CAMERA_ID.
    pub camera: u32,
    /// NAME (the image file).
    pub name: String,
    /// Its 2D points (COLMAP's pixels) and the 3D point each belongs to.
    pub points2d: Vec<([f64; 2], Option<u64>)>,
}

/// A 3D point.
#[derive(Debug, Clone, PartialEq)]
pub struct ColmapPoint {
    /// POINT3D_ID.
    pub id: u64,
    /// X, Y, Z.
    pub xyz: [f64; 3],
    /// R, G, B.
    pub rgb: [u8; 3],
    /// COLMAP's mean reprojection error (−1: not computed).
    pub error: f64,
    /// (IMAGE_ID, POINT2D_IDX) of each observation.
    pub track: Vec<(u32, u32)>,
}

/// A sparse model.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ColmapModel {
    /// Its cameras.
    pub cameras: Vec<ColmapCamera>,
    /// Its registered images.
    pub images: Vec<ColmapImage>,
    /// Its 3D points.
    pub points: Vec<ColmapPoint>,
    /// (RIG_ID, NUM_SENSORS) of each rig; empty in the older layout.
    pub rig_sensors: Vec<(u32, u32)>,
}

/// The error of a camera whose model colinear does not read.
fn unknown_model(path: &Path, line: Option<usize>, id: u32, model: &str) -> FormatError {
    let names: Vec<&str> = COLMAP_CAMERA_MODELS.iter().map(|m| m.1).collect();
    syntax(
        path,
        line,
        format!(
            "camera {id}: model {model} is not one colinear reads ({})",
            names.join(", ")
        ),
    )
}

/// The parameter count of a model, or the error naming the camera.
fn parameter_count(path: &Path, line: Option<usize>, id: u32, model: &str) -> Result<usize, FormatError> {
    COLMAP_CAMERA_MODELS
        .iter()
        .find(|m| m.1 == model)
        .map(|m| m.2.len())
        .ok_or_else(|| unknown_model(path, line, id, model))
}

/// Reads the model in `dir`: the binary files where `cameras.bin` is
/// there, else the text ones (COLMAP's order).
pub fn read_colmap_model(dir: &Path) -> Result<ColmapModel, FormatError> {
    let (model, ext) = if dir.join("cameras.bin").exists() {
        (read_binary_model(dir)?, "bin")
    } else if dir.join("cameras.txt").exists() {
        (read_text_model(dir)?, "txt")
    } else {
        return Err(syntax(
            dir,
            None,
            "no COLMAP model here (cameras.txt, images.txt, points3D.txt or their .bin)",
        ));
    };
    consistent(&model, dir, ext)?;
    Ok(model)
}

/// The model's parts agree (#29): ids unique, every image's camera known,
/// and the tracks both ways: each track element names an image that has
/// that 2D point and says it sees this 3D point, and each 2D point with a
/// 3D point is in that point's track. COLMAP writes them so; a model that
/// disagrees was cut or edited, and reading on would drop or invent
/// observations.
fn consistent(model: &ColmapModel, dir: &Path, ext: &str) -> Result<(), FormatError> {
    use std::collections::{HashMap, HashSet};
    let file = |name: &str| dir.join(format!("{name}.{ext}"));
    let bad = |name: &str, message: String| syntax(&file(name), None, message);
    let mut cameras = HashSet::new();
    for c in &model.cameras {
        if !cameras.insert(c.id) {
            return Err(bad("cameras", format!("camera {} is given twice", c.id)));
        }
    }
    let mut images: HashMap<u32, &ColmapImage> = HashMap::new();
    let mut names: HashSet<&str> = HashSet::new();
    for im in &model.images {
        if images.insert(im.id, im).is_some() {
            return Err(bad("images", format!("image {} is given twice", im.id)));
        }
        // The name becomes a photo id: one a project can hold (#29: a
        // leading space or a NUL made a project adjust could not read).
        if im.name.is_empty() || im.name.trim() != im.name || im.name.chars().any(char::is_control) {
            return Err(bad(
                "images",
                format!(
                    "image {}: its name {:?} is empty, padded or holds control characters",
                    im.id, im.name
                ),
            ));
        }
        if !names.insert(im.name.as_str()) {
            return Err(bad(
                "images",
                format!("image {}: the name {:?} is another image's too", im.id, im.name),
            ));
        }
        if !cameras.contains(&im.camera) {
            return Err(bad(
                "images",
                format!(
                    "image {} ({}): camera {} is not in cameras.{ext}",
                    im.id, im.name, im.camera
                ),
            ));
        }
    }
    let mut tracked: HashSet<(u32, usize)> = HashSet::new();
    let mut points = HashSet::new();
    for p in &model.points {
        if !points.insert(p.id) {
            return Err(bad("points3D", format!("point {} is given twice", p.id)));
        }
        for &(image, idx) in &p.track {
            let Some(im) = images.get(&image) else {
                return Err(bad(
                    "points3D",
                    format!(
                        "point {}: its track names image {image}, which is not in images.{ext}",
                        p.id
                    ),
                ));
            };
            match im.points2d.get(idx as usize) {
                None => {
                    return Err(bad(
                        "points3D",
                        format!(
                            "point {}: its track names 2D point {idx} of image {image} ({}), which has {}",
                            p.id,
                            im.name,
                            im.points2d.len()
                        ),
                    ))
                }
                Some((_, seen)) if *seen != Some(p.id) => {
                    return Err(bad(
                        "points3D",
                        format!(
                            "point {}: its track names 2D point {idx} of image {image} ({}), which images.{ext} \
                             gives to {}",
                            p.id,
                            im.name,
                            seen.map_or("no 3D point".to_string(), |q| format!("point {q}"))
                        ),
                    ))
                }
                Some(_) => {}
            }
            tracked.insert((image, idx as usize));
        }
    }
    for im in &model.images {
        for (idx, (_, seen)) in im.points2d.iter().enumerate() {
            if let Some(q) = seen {
                if !tracked.contains(&(im.id, idx)) {
                    return Err(bad(
                        "images",
                        format!(
                            "image {} ({}): 2D point {idx} sees point {q}, whose track in points3D.{ext} does not \
                             hold it{}",
                            im.id,
                            im.name,
                            if points.contains(q) { "" } else { " (no such point)" }
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Lines that are neither empty nor comments, with their 1-based numbers.
fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

/// A whitespace-separated field parsed, or the error naming the file, line and what.
fn field<T: std::str::FromStr>(path: &Path, line: usize, f: &[&str], i: usize, what: &str) -> Result<T, FormatError> {
    f.get(i).and_then(|s| s.parse().ok()).ok_or_else(|| {
        syntax(
            path,
            Some(line),
            format!("{what}: {:?} is not valid", f.get(i).unwrap_or(&"")),
        )
    })
}

fn finite(path: &Path, line: usize, f: &[&str], i: usize, what: &str) -> Result<f64, FormatError> {
    let v: f64 = field(path, line, f, i, what)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(syntax(path, Some(line), format!("{what}: {v} is not finite")))
    }
}

/// `cameras.txt`.
pub fn read_cameras_text(path: &Path) -> Result<Vec<ColmapCamera>, FormatError> {
    let text = read_input_text(path, InputKind::ColmapModel)?;
    let mut out = Vec::new();
    for (n, line) in data_lines(&text) {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() < 4 {
            return Err(syntax(
                path,
                Some(n),
                "a camera is CAMERA_ID MODEL WIDTH HEIGHT PARAMS…",
            ));
        }
        let id: u32 = field(path, n, &f, 0, "CAMERA_ID")?;
        let count = parameter_count(path, Some(n), id, f[1])?;
        if f.len() != 4 + count {
            return Err(syntax(
                path,
                Some(n),
                format!("camera {id}: {} takes {count} parameters, {} given", f[1], f.len() - 4),
            ));
        }
        let camera = ColmapCamera {
            id,
            model: f[1].to_string(),
            width: field(path, n, &f, 2, "WIDTH")?,
            height: field(path, n, &f, 3, "HEIGHT")?,
            params: (4..f.len())
                .map(|i| finite(path, n, &f, i, &format!("camera {id} parameter")))
                .collect::<Result<_, _>>()?,
        };
        checked(path, Some(n), &camera)?;
        out.push(camera);
    }
    Ok(out)
}

/// A camera whose values make an OpenCV camera (a focal length > 0, ...),
/// else the error naming it and where it was read.
fn checked(path: &Path, line: Option<usize>, c: &ColmapCamera) -> Result<(), FormatError> {
    c.opencv().map(|_| ()).map_err(|source| FormatError::Geometry {
        at: Location {
            path: path.to_path_buf(),
            line,
        },
        entry: "camera",
        id: c.id.to_string(),
        source,
    })
}

fn read_images_text(path: &Path) -> Result<Vec<ColmapImage>, FormatError> {
    let text = read_input_text(path, InputKind::ColmapModel)?;
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let (n, line) = (i + 1, lines[i].trim());
        i += 1;
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() != 10 {
            return Err(syntax(
                path,
                Some(n),
                "an image is IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, then a line of its 2D points",
            ));
        }
        let id: u32 = field(path, n, &f, 0, "IMAGE_ID")?;
        let what = format!("image {id}");
        let v: Vec<f64> = (1..8)
            .map(|k| finite(path, n, &f, k, &what))
            .collect::<Result<_, _>>()?;
        // The next line, empty or not, holds the 2D points; a file that
        // ends without it was cut.
        let Some(points_line) = lines.get(i).copied() else {
            return Err(syntax(
                path,
                Some(n),
                format!("image {id}: the file ends before its line of 2D points (cut short?)"),
            ));
        };
        let pn = i + 1;
        i += 1;
        let p: Vec<&str> = points_line.split_whitespace().collect();
        if !p.len().is_multiple_of(3) {
            return Err(syntax(
                path,
                Some(pn),
                format!("image {id}: the 2D points are X Y POINT3D_ID triples"),
            ));
        }
        let mut points2d = Vec::with_capacity(p.len() / 3);
        for k in 0..p.len() / 3 {
            let xy = [
                finite(path, pn, &p, 3 * k, &what)?,
                finite(path, pn, &p, 3 * k + 1, &what)?,
            ];
            let point: i64 = field(path, pn, &p, 3 * k + 2, "POINT3D_ID")?;
            // −1 is COLMAP's "no 3D point"; another negative id is no id.
            let point = match point {
                -1 => None,
                p if p >= 0 => Some(p as u64),
                p => {
                    return Err(syntax(
                        path,
                        Some(pn),
                        format!("image {id}: POINT3D_ID {p} (−1 or an id ≥ 0)"),
                    ))
                }
            };
            points2d.push((xy, point));
        }
        out.push(ColmapImage {
            id,
            rotation: [v[0], v[1], v[2], v[3]],
            translation: [v[4], v[5], v[6]],
            camera: field(path, n, &f, 8, "CAMERA_ID")?,
            name: f[9].to_string(),
            points2d,
        });
    }
    Ok(out)
}

fn read_points_text(path: &Path) -> Result<Vec<ColmapPoint>, FormatError> {
    let text = read_input_text(path, InputKind::ColmapModel)?;
    let mut out = Vec::new();
    for (n, line) in data_lines(&text) {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() < 8 || !(f.len() - 8).is_multiple_of(2) {
            return Err(syntax(
                path,
                Some(n),
                "a point is POINT3D_ID X Y Z R G B ERROR (IMAGE_ID POINT2D_IDX)…",
            ));
        }
        let id: u64 = field(path, n, &f, 0, "POINT3D_ID")?;
        let what = format!("point {id}");
        out.push(ColmapPoint {
            id,
            xyz: [
                finite(path, n, &f, 1, &what)?,
                finite(path, n, &f, 2, &what)?,
                finite(path, n, &f, 3, &what)?,
            ],
            rgb: [
                field(path, n, &f, 4, "R")?,
                field(path, n, &f, 5, "G")?,
                field(path, n, &f, 6, "B")?,
            ],
            error: finite(path, n, &f, 7, &what)?,
            track: (0..(f.len() - 8) / 2)
                .map(|k| {
                    Ok((
                        field(path, n, &f, 8 + 2 * k, "IMAGE_ID")?,
                        field(path, n, &f, 9 + 2 * k, "POINT2D_IDX")?,
                    ))
                })
                .collect::<Result<_, FormatError>>()?,
        });
    }
    Ok(out)
}

fn read_rigs_text(path: &Path) -> Result<Vec<(u32, u32)>, FormatError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = read_input_text(path, InputKind::ColmapModel)?;
    data_lines(&text)
        .map(|(n, line)| {
            let f: Vec<&str> = line.split_whitespace().collect();
            Ok((field(path, n, &f, 0, "RIG_ID")?, field(path, n, &f, 1, "NUM_SENSORS")?))
        })
        .collect()
}

fn read_text_model(dir: &Path) -> Result<ColmapModel, FormatError> {
    Ok(ColmapModel {
        cameras: read_cameras_text(&dir.join("cameras.txt"))?,
        images: read_images_text(&dir.join("images.txt"))?,
        points: read_points_text(&dir.join("points3D.txt"))?,
        rig_sensors: read_rigs_text(&dir.join("rigs.txt"))?,
    })
}

/// A little-endian reader over a file's bytes whose errors name the file
/// and the byte offset.
struct Bytes {
    path: PathBuf,
    data: Vec<u8>,
    at: usize,
}

impl Bytes {
    fn open(path: &Path) -> Result<Self, FormatError> {
        let data = crate::read_input(path, InputKind::ColmapModel)?;
        Ok(Bytes {
            path: path.to_path_buf(),
            data,
            at: 0,
        })
    }

    fn take<const N: usize>(&mut self, what: &str) -> Result<[u8; N], FormatError> {
        let end = self.at + N;
        let bytes = self.data.get(self.at..end).ok_or_else(|| {
            syntax(
                &self.path,
                None,
                format!("ends at byte {} inside {what} (truncated?)", self.data.len()),
            )
        })?;
        self.at = end;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        Ok(out)
    }

    fn u8(&mut self, what: &str) -> Result<u8, FormatError> {
        Ok(self.take::<1>(what)?[0])
    }
    fn u32(&mut self, what: &str) -> Result<u32, FormatError> {
        Ok(u32::from_le_bytes(self.take(what)?))
    }
    fn i32(&mut self, what: &str) -> Result<i32, FormatError> {
        Ok(i32::from_le_bytes(self.take(what)?))
    }
    fn u64(&mut self, what: &str) -> Result<u64, FormatError> {
        Ok(u64::from_le_bytes(self.take(what)?))
    }
    fn f64(&mut self, what: &str) -> Result<f64, FormatError> {
        let v = f64::from_le_bytes(self.take(what)?);
        if v.is_finite() {
            Ok(v)
        } else {
            Err(syntax(
                &self.path,
                None,
                format!("{what}: {v} is not finite (byte {})", self.at - 8),
            ))
        }
    }

    /// A count of items of at least `least` bytes each, checked against
    /// the bytes left before anything is allocated for them.
    fn count(&mut self, what: &str, least: usize) -> Result<usize, FormatError> {
        let n = self.u64(what)?;
        let left = (self.data.len() - self.at) / least.max(1);
        match usize::try_from(n) {
            Ok(n) if n <= left => Ok(n),
            _ => Err(syntax(
                &self.path,
                None,
                format!(
                    "{what} = {n} at byte {}: more than the file holds (truncated?)",
                    self.at - 8
                ),
            )),
        }
    }

    fn name(&mut self) -> Result<String, FormatError> {
        let start = self.at;
        let end = self.data[start..]
            .iter()
            .position(|&b| b == 0)
            .map(|p| start + p)
            .ok_or_else(|| syntax(&self.path, None, format!("an image name at byte {start} does not end")))?;
        self.at = end + 1;
        String::from_utf8(self.data[start..end].to_vec())
            .map_err(|_| syntax(&self.path, None, format!("the image name at byte {start} is not UTF-8")))
    }
}

fn read_binary_model(dir: &Path) -> Result<ColmapModel, FormatError> {
    let mut b = Bytes::open(&dir.join("cameras.bin"))?;
    let mut cameras = Vec::new();
    for _ in 0..b.count("the number of cameras", 24)? {
        let id = b.u32("CAMERA_ID")?;
        let model_id = b.i32("MODEL_ID")?;
        let Some(&(_, model, names)) = COLMAP_CAMERA_MODELS.iter().find(|m| m.0 == model_id) else {
            return Err(unknown_model(&b.path, None, id, &format!("id {model_id}")));
        };
        let count = names.len();
        let (width, height) = (b.u64("WIDTH")?, b.u64("HEIGHT")?);
        let params = (0..count)
            .map(|_| b.f64("a camera parameter"))
            .collect::<Result<_, _>>()?;
        let camera = ColmapCamera {
            id,
            model: model.to_string(),
            width,
            height,
            params,
        };
        checked(&b.path, None, &camera)?;
        cameras.push(camera);
    }
    let mut b = Bytes::open(&dir.join("images.bin"))?;
    let mut images = Vec::new();
    for _ in 0..b.count("the number of images", 73)? {
        let id = b.u32("IMAGE_ID")?;
        let what = format!("image {id}");
        let v: Vec<f64> = (0..7).map(|_| b.f64(&what)).collect::<Result<_, _>>()?;
        let camera = b.u32("CAMERA_ID")?;
        let name = b.name()?;
        let n = b.count("the number of 2D points", 24)?;
        let mut points2d = Vec::with_capacity(n);
        for _ in 0..n {
            let xy = [b.f64(&what)?, b.f64(&what)?];
            let point = b.u64("POINT3D_ID")?;
            points2d.push((xy, (point != u64::MAX).then_some(point)));
        }
        images.push(ColmapImage {
            id,
            rotation: [v[0], v[1], v[2], v[3]],
            translation: [v[4], v[5], v[6]],
            camera,
            name,
            points2d,
        });
    }
    let mut b = Bytes::open(&dir.join("points3D.bin"))?;
    let mut points = Vec::new();
    for _ in 0..b.count("the number of 3D points", 43)? {
        let id = b.u64("POINT3D_ID")?;
        let what = format!("point {id}");
        let xyz = [b.f64(&what)?, b.f64(&what)?, b.f64(&what)?];
        let rgb = [b.u8("R")?, b.u8("G")?, b.u8("B")?];
        let error = b.f64(&what)?;
        let n = b.count("a track length", 8)?;
        let track = (0..n)
            .map(|_| Ok((b.u32("IMAGE_ID")?, b.u32("POINT2D_IDX")?)))
            .collect::<Result<_, FormatError>>()?;
        points.push(ColmapPoint {
            id,
            xyz,
            rgb,
            error,
            track,
        });
    }
    let mut rig_sensors = Vec::new();
    if dir.join("rigs.bin").exists() {
        let mut b = Bytes::open(&dir.join("rigs.bin"))?;
        for _ in 0..b.count("the number of rigs", 8)? {
            let id = b.u32("RIG_ID")?;
            let sensors = b.u32("NUM_SENSORS")?;
            if sensors > 0 {
                b.i32("REF_SENSOR_TYPE")?;
                b.u32("REF_SENSOR_ID")?;
            }
            for _ in 1..sensors {
                b.i32("SENSOR_TYPE")?;
                b.u32("SENSOR_ID")?;
                if b.u8("HAS_POSE")? != 0 {
                    for _ in 0..7 {
                        b.f64("a sensor_from_rig value")?;
                    }
                }
            }
            rig_sensors.push((id, sensors));
        }
    }
    Ok(ColmapModel {
        cameras,
        images,
        points,
        rig_sensors,
    })
}

/// `v` with the digits that give it back exactly (Rust's shortest
/// round-trip form).
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// Writes `model` as COLMAP's text files in `dir` (created if need be),
/// in the current layout: one rig per camera, one frame per image, each
/// file written atomically under `outputs`' policy (all five claimed before
/// the first is written). Every number is written with the digits that
/// read back to the same `f64`.
pub fn write_colmap_text(model: &ColmapModel, dir: &Path, outputs: &crate::Outputs) -> Result<(), FormatError> {
    use std::fmt::Write;
    if dir.join("cameras.bin").exists() {
        // COLMAP reads a binary model before the text one beside it.
        return Err(syntax(
            dir,
            None,
            "holds a binary COLMAP model, which COLMAP would read instead of the text files: write to another directory",
        ));
    }
    std::fs::create_dir_all(dir).map_err(|source| FormatError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut t = String::from(
        "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n",
    );
    let _ = writeln!(t, "# Number of cameras: {}", model.cameras.len());
    for c in &model.cameras {
        let params: Vec<String> = c.params.iter().map(|v| num(*v)).collect();
        let _ = writeln!(t, "{} {} {} {} {}", c.id, c.model, c.width, c.height, params.join(" "));
    }
    let cameras = t;
    let mut t = String::from(
        "# Image list with two lines of data per image:\n#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n#   POINTS2D[] as (X, Y, POINT3D_ID)\n",
    );
    let _ = writeln!(t, "# Number of images: {}", model.images.len());
    let mut frames = String::from(
        "# Frame list with one line of data per frame:\n#   FRAME_ID, RIG_ID, RIG_FROM_WORLD[QW, QX, QY, QZ, TX, TY, TZ], NUM_DATA_IDS, DATA_IDS[] as (SENSOR_TYPE, SENSOR_ID, DATA_ID)\n",
    );
    let _ = writeln!(frames, "# Number of frames: {}", model.images.len());
    for im in &model.images {
        let pose: Vec<String> = im.rotation.iter().chain(&im.translation).map(|v| num(*v)).collect();
        let _ = writeln!(t, "{} {} {} {}", im.id, pose.join(" "), im.camera, im.name);
        let points: Vec<String> = im
            .points2d
            .iter()
            .map(|(xy, p)| format!("{} {} {}", num(xy[0]), num(xy[1]), p.map_or(-1, |p| p as i64)))
            .collect();
        let _ = writeln!(t, "{}", points.join(" "));
        // One rig per camera, its only sensor the reference: the frame's
        // rig_from_world is the image's cam_from_world.
        let _ = writeln!(
            frames,
            "{} {} {} 1 CAMERA {} {}",
            im.id,
            im.camera,
            pose.join(" "),
            im.camera,
            im.id
        );
    }
    let images = t;
    let mut t = String::from(
        "# 3D point list with one line of data per point:\n#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n",
    );
    let _ = writeln!(t, "# Number of points: {}", model.points.len());
    for p in &model.points {
        let track: Vec<String> = p.track.iter().map(|(i, k)| format!("{i} {k}")).collect();
        let _ = writeln!(
            t,
            "{} {} {} {} {} {} {} {} {}",
            p.id,
            num(p.xyz[0]),
            num(p.xyz[1]),
            num(p.xyz[2]),
            p.rgb[0],
            p.rgb[1],
            p.rgb[2],
            num(p.error),
            track.join(" ")
        );
    }
    let points3d = t;
    let mut rigs = String::from(
        "# Rig calib list with one line of data per calib:\n#   RIG_ID, NUM_SENSORS, REF_SENSOR_TYPE, REF_SENSOR_ID, SENSORS[] as (SENSOR_TYPE, SENSOR_ID, HAS_POSE, [QW, QX, QY, QZ, TX, TY, TZ])\n",
    );
    let _ = writeln!(rigs, "# Number of rigs: {}", model.cameras.len());
    for c in &model.cameras {
        let _ = writeln!(rigs, "{} 1 CAMERA {}", c.id, c.id);
    }
    let files = [
        ("cameras.txt", cameras),
        ("images.txt", images),
        ("frames.txt", frames),
        ("points3D.txt", points3d),
        ("rigs.txt", rigs),
    ];
    for (name, _) in &files {
        outputs.check(&dir.join(name))?;
    }
    for (name, text) in &files {
        // COLMAP skips comment lines: the mark stays out of its way.
        outputs.write_text(&dir.join(name), text)?;
    }
    Ok(())
}
