//! An image block as a project in its JSON form (the structure of
//! `docs/project-file.md`, observations inline): the canonical exchange
//! with the Python package, read back by [`parse_project`](crate::project::parse_project).

use crate::{FormatError, ProjectSettings};
use colinear_geometry::CameraModelKind;
use colinear_photogrammetry::{ImageBlock, ObservationPrecision, OrientationState, PointRole, Sigma3, Treatment};
use serde_json::{json, Map, Value};

/// The project as JSON; an orientation that cannot be written in the
/// project's rotation (gimbal lock) is an error naming the photo.
pub fn project_json(block: &ImageBlock, settings: &ProjectSettings) -> Result<Value, FormatError> {
    let unit = settings.angle_unit;
    let mut header = json!({"angle_unit": unit.name(), "rotation": settings.rotation.name()});
    if let Some(s) = settings.photo_sigma {
        header["photo_sigma"] = json!(s);
    }
    if settings.residual_frame != colinear_photogrammetry::adjust::ResidualFrame::Measured {
        header["residual_frame"] = json!(settings.residual_frame.name());
    }
    if let Some(c) = &settings.crs {
        header["crs"] = json!(c);
    }
    let cameras: Vec<Value> = block
        .cameras()
        .iter()
        .map(camera_json)
        .collect::<Result<_, FormatError>>()?;
    let photos: Vec<Value> = block
        .photos()
        .iter()
        .map(|p| {
            let mut m = Map::new();
            m.insert("id".into(), json!(p.id.as_str()));
            m.insert("camera".into(), json!(p.camera.as_str()));
            if let Some(o) = p.orientation {
                let (key, eo) = match o {
                    OrientationState::Known(e) => ("known", e),
                    OrientationState::Approximate(e) => ("approx", e),
                };
                let params = crate::project_writer::orientation_params(p, &eo, settings)?;
                let c = eo.centre_in_object;
                let mut t = Map::new();
                t.insert("X0".into(), json!(c.x));
                t.insert("Y0".into(), json!(c.y));
                t.insert("Z0".into(), json!(c.z));
                for (n, v) in settings.rotation.param_names().iter().zip(params) {
                    t.insert((*n).into(), json!(v));
                }
                m.insert(key.into(), Value::Object(t));
            }
            m.insert("fixed".into(), json!(p.fixed));
            if let Some(prior) = p.prior {
                if let Some((c, s)) = prior.centre {
                    let mut t = Map::new();
                    t.insert("X0".into(), json!(c.x));
                    t.insert("Y0".into(), json!(c.y));
                    t.insert("Z0".into(), json!(c.z));
                    let (key, values) = sigma3_field(&s, 1.0);
                    t.insert(key.into(), json!(values));
                    m.insert("gnss".into(), Value::Object(t));
                }
                if let Some((a, s)) = prior.angles {
                    let names = settings.rotation.param_names();
                    let mut t = Map::new();
                    for k in 0..3 {
                        t.insert(names[k].into(), json!(unit.from_rad(a[k])));
                    }
                    let (key, values) = sigma3_field(&s, unit.from_rad(1.0));
                    t.insert(key.into(), json!(values));
                    m.insert("imu".into(), Value::Object(t));
                }
            }
            Ok(Value::Object(m))
        })
        .collect::<Result<_, FormatError>>()?;
    let points: Vec<Value> = block
        .points()
        .iter()
        .map(|p| {
            let mut m = json!({"id": p.id.as_str(), "role": p.role.name()});
            if let Some(x) = p.point_in_object {
                m["X"] = json!(x.x);
                m["Y"] = json!(x.y);
                m["Z"] = json!(x.z);
            }
            if let (PointRole::Control, Some(s)) = (p.role, p.sigma) {
                let (key, values) = sigma3_field(&s, 1.0);
                m[key] = json!(values);
            }
            m
        })
        .collect();
    let observations: Vec<Value> = block
        .observations()
        .iter()
        .map(|o| {
            let mut m = json!({"photo": o.photo.as_str(), "point": o.point.as_str(), "x": o.xy_in_photo.x, "y": o.xy_in_photo.y});
            match o.precision {
                ObservationPrecision::Sigma(s) => m["sigma"] = json!(s),
                ObservationPrecision::Covariance(c) => m["cov"] = json!([c[(0, 0)], c[(0, 1)], c[(1, 1)]]),
                ObservationPrecision::Default => {}
            }
            m
        })
        .collect();
    Ok(json!({"project": header, "camera": cameras, "photo": photos, "point": points, "observation": observations}))
}

/// Whether a camera's file says `fix_aspect_ratio = true`: an opencv
/// camera's fy tied to fx, the one tie a project file can say. Any other
/// is an error naming the camera, not a tie dropped.
pub(crate) fn fix_aspect_ratio(c: &colinear_photogrammetry::Camera) -> Result<bool, FormatError> {
    let mut fixed = false;
    for (i, t) in c.treatment.iter().enumerate() {
        if let Treatment::Tied { leader } = *t {
            if c.model.kind() == CameraModelKind::OpenCv && i == 1 && leader == 0 {
                fixed = true;
            } else {
                return Err(FormatError::InvalidValue {
                    at: crate::Location {
                        path: std::path::PathBuf::new(),
                        line: None,
                    },
                    entry: "camera",
                    id: c.id.to_string(),
                    field: c.parameter_names().get(i).copied().unwrap_or("?").to_string(),
                    problem: "is tied to another parameter, which a project file cannot say (only an opencv camera's fy to fx: fix_aspect_ratio)".into(),
                });
            }
        }
    }
    Ok(fixed)
}

/// One camera's `[[camera]]` entry: its model (where not the default), its
/// values, unknowns, priors and tie.
pub(crate) fn camera_json(c: &colinear_photogrammetry::Camera) -> Result<Value, FormatError> {
    let v = c.values();
    let mut m = Map::new();
    m.insert("id".into(), json!(c.id.as_str()));
    if c.model.kind() != CameraModelKind::Photogrammetric {
        m.insert("model".into(), json!(c.model.kind().name()));
    }
    for (i, n) in c.parameter_names().iter().enumerate() {
        m.insert((*n).into(), json!(v[i]));
    }
    let est: Vec<&str> = c
        .parameter_names()
        .iter()
        .zip(&c.treatment)
        .filter(|(_, t)| matches!(t, Treatment::Free))
        .map(|(n, _)| *n)
        .collect();
    m.insert("estimate".into(), json!(est));
    let mut sig = Map::new();
    for (n, t) in c.parameter_names().iter().zip(&c.treatment) {
        if let Treatment::Observed { sigma } = t {
            sig.insert((*n).into(), json!(sigma));
        }
    }
    m.insert("sigma".into(), Value::Object(sig));
    if fix_aspect_ratio(c)? {
        m.insert("fix_aspect_ratio".into(), json!(true));
    }
    Ok(Value::Object(m))
}

/// The file's form of a precision: `sigma` (three values) when diagonal,
/// else `cov` (the upper triangle, six values); `unit` converts one
/// internal unit into the file's.
pub(crate) fn sigma3_field(s: &Sigma3, unit: f64) -> (&'static str, Vec<f64>) {
    if s.is_diagonal() {
        ("sigma", s.axis_sigmas().iter().map(|v| v * unit).collect())
    } else {
        let c = s.matrix() * (unit * unit);
        (
            "cov",
            vec![c[(0, 0)], c[(0, 1)], c[(0, 2)], c[(1, 1)], c[(1, 2)], c[(2, 2)]],
        )
    }
}
