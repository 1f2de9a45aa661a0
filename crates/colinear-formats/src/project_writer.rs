//! Writes an image block as a project: the TOML file and its observation
//! CSV (the inverse of [`read_project`](crate::read_project)).

use crate::{FormatError, Location, ProjectSettings};
use colinear_photogrammetry::{
    ExteriorOrientation, ImageBlock, ObservationPrecision, OrientationState, Photo, PointRole, Treatment,
    CAMERA_PARAMETERS,
};
use std::fmt::Write;

/// The TOML text of a project whose observations are in `observations_file`,
/// and the text of that CSV file; an orientation that cannot be written in
/// the project's rotation (gimbal lock) is an error naming the photo.
pub fn project_texts(
    block: &ImageBlock,
    settings: &ProjectSettings,
    observations_file: &str,
    comment: &str,
) -> Result<(String, String), FormatError> {
    let unit = settings.angle_unit;
    let mut t = String::new();
    for line in comment.lines() {
        let _ = writeln!(t, "# {line}");
    }
    let _ = writeln!(
        t,
        "[project]\nangle_unit = \"{}\"\nrotation = \"{}\"",
        unit.name(),
        settings.rotation.name()
    );
    if let Some(s) = settings.photo_sigma {
        let _ = writeln!(t, "photo_sigma = {s}");
    }
    let _ = writeln!(t, "observations = \"{observations_file}\"");
    for c in block.cameras() {
        let v = c.values();
        let _ = writeln!(t, "\n[[camera]]\nid = \"{}\"", c.id);
        for (i, n) in CAMERA_PARAMETERS.iter().enumerate() {
            if i < 3 || v[i] != 0.0 {
                let _ = writeln!(t, "{n} = {}", v[i]);
            }
        }
        let est: Vec<String> = CAMERA_PARAMETERS
            .iter()
            .zip(c.treatment)
            .filter(|(_, t)| matches!(t, Treatment::Free))
            .map(|(n, _)| format!("\"{n}\""))
            .collect();
        if !est.is_empty() {
            let _ = writeln!(t, "estimate = [{}]", est.join(", "));
        }
    }
    for p in block.photos() {
        let _ = writeln!(t, "\n[[photo]]\nid = \"{}\"\ncamera = \"{}\"", p.id, p.camera);
        if let Some(o) = p.orientation {
            let (key, eo) = match o {
                OrientationState::Known(e) => ("known", e),
                OrientationState::Approximate(e) => ("approx", e),
            };
            let params = orientation_params(p, &eo, settings)?;
            let c = eo.centre_in_object;
            // A known orientation is data: every digit (Rust's shortest
            // round-trip form). An approximation is a starting value.
            let known = matches!(o, OrientationState::Known(_));
            let num = |v: f64, decimals: usize| {
                if known {
                    format!("{v}")
                } else {
                    format!("{v:.decimals$}")
                }
            };
            let mut fields = vec![
                format!("X0 = {}", num(c.x, 3)),
                format!("Y0 = {}", num(c.y, 3)),
                format!("Z0 = {}", num(c.z, 3)),
            ];
            for (n, v) in settings.rotation.param_names().iter().zip(params) {
                fields.push(format!("{n} = {}", num(v, 4)));
            }
            let _ = writeln!(t, "{key} = {{ {} }}", fields.join(", "));
        }
    }
    for p in block.points() {
        let _ = writeln!(t, "\n[[point]]\nid = \"{}\"", p.id);
        if let Some(x) = p.point_in_object {
            let _ = writeln!(t, "X = {}\nY = {}\nZ = {}", x.x, x.y, x.z);
        }
        if p.role != PointRole::Control {
            let _ = writeln!(t, "role = \"{}\"", p.role.name());
        }
        if let Some(s) = p.sigma {
            let _ = writeln!(t, "sigma = [{}, {}, {}]", s.x, s.y, s.z);
        }
    }
    let mut csv = String::from("photo,point,x,y,sigma\n");
    for o in block.observations() {
        let sigma = match o.precision {
            ObservationPrecision::Sigma(s) => s.to_string(),
            _ => String::new(),
        };
        let _ = writeln!(
            csv,
            "{},{},{},{},{}",
            o.photo, o.point, o.xy_in_photo.x, o.xy_in_photo.y, sigma
        );
    }
    Ok((t, csv))
}

/// The rotation parameters of a photo's orientation in the project's
/// rotation and unit, for both writers. An orientation the rotation cannot
/// express (gimbal lock) is an error naming the photo, never one written
/// without its angles.
pub(crate) fn orientation_params(
    photo: &Photo,
    eo: &ExteriorOrientation,
    settings: &ProjectSettings,
) -> Result<Vec<f64>, FormatError> {
    settings
        .rotation
        .params_from_matrix(eo.object_from_photo.as_matrix(), settings.angle_unit)
        .map_err(|source| FormatError::Geometry {
            at: Location::in_memory(),
            entry: "photo",
            id: photo.id.to_string(),
            source,
        })
}
