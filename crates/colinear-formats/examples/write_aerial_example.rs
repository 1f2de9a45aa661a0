//! Writes `examples/aerial/` (the README's bundled example): a synthetic
//! two-strip aerial block with known truth, weighted control, check points
//! and tie points without coordinates, at national-grid coordinates.
//!
//! `cargo run -p colinear-formats --example write_aerial_example`

use colinear_formats::project_writer::project_texts;
use colinear_formats::ProjectSettings;
use colinear_geometry::{AngleUnit, RotationKind, Vector3};
use colinear_photogrammetry::synthetic::{aerial, AerialConfig};
use std::path::Path;

fn main() -> std::io::Result<()> {
    // `-- pair`: the small stereo pair of examples/pair (report fixtures).
    let pair = std::env::args().nth(1).as_deref() == Some("pair");
    let cfg = AerialConfig {
        strips: if pair { 1 } else { 2 },
        photos_per_strip: if pair { 2 } else { 5 },
        point_spacing: if pair { 450.0 } else { 300.0 },
        control_sigma: Some(Vector3::new(0.02, 0.02, 0.04)),
        check_points: true,
        offset: Vector3::new(500_000.0, 5_400_000.0, 200.0),
        ..AerialConfig::default()
    };
    let mut s = aerial(&cfg, 2026);
    // No approximate values anywhere: colinear computes them.
    let mut bare = colinear_photogrammetry::ImageBlock::new();
    for c in s.block.cameras() {
        bare.add_camera(c.clone()).map_err(std::io::Error::other)?;
    }
    for p in s.block.photos() {
        let mut p = p.clone();
        p.orientation = None;
        bare.add_photo(p).map_err(std::io::Error::other)?;
    }
    // Point coordinates as surveyed: to 0.1 mm.
    let mm = |v: f64| format!("{v:.4}").parse::<f64>().unwrap_or(v);
    for p in s.block.points() {
        let mut p = p.clone();
        p.point_in_object = p.point_in_object.map(|x| x.map(mm));
        bare.add_point(p).map_err(std::io::Error::other)?;
    }
    // Photo coordinates as measured: to 1 nm (the writer keeps every digit).
    let nm = |v: f64| format!("{v:.6}").parse::<f64>().unwrap_or(v);
    for o in s.block.observations() {
        let mut o = o.clone();
        o.xy_in_photo = colinear_geometry::Vector2::new(nm(o.xy_in_photo.x), nm(o.xy_in_photo.y));
        bare.add_observation(o).map_err(std::io::Error::other)?;
    }
    s.block = bare;
    let settings = ProjectSettings {
        angle_unit: AngleUnit::Gon,
        rotation: RotationKind::Opk,
        photo_sigma: Some(cfg.sigma),
        residual_frame: colinear_photogrammetry::adjust::ResidualFrame::Measured,
        crs: None,
    };
    let comment = if pair {
        "A synthetic stereo pair (c = 153 mm, 1:10 000, 60 % overlap) with weighted control, check and tie\n\
         points and no approximate orientation. Written by\n\
         `cargo run -p colinear-formats --example write_aerial_example -- pair`."
    } else {
        "A synthetic aerial block: 2 strips x 5 photos (c = 153 mm, 1:10 000, 60 % / 30 % overlap),\n\
                   weighted control (0.02/0.02/0.04 m), check points and tie points without coordinates,\n\
                   and no approximate orientation anywhere: colinear computes them.\n\
                   Photo coordinates carry 5 um noise. Written by\n\
                   `cargo run -p colinear-formats --example write_aerial_example`."
    };
    let (toml, csv) = project_texts(&s.block, &settings, "observations.csv", comment).map_err(std::io::Error::other)?;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(if pair {
        "../../examples/pair"
    } else {
        "../../examples/aerial"
    });
    std::fs::create_dir_all(&dir)?;
    std::fs::write(dir.join("project.toml"), toml)?;
    std::fs::write(dir.join("observations.csv"), csv)?;
    let mut truth = String::from(
        "# true orientations (the adjustment should find them within its standard deviations)\nphoto,X0,Y0,Z0\n",
    );
    for (p, t) in s.block.photos().iter().zip(&s.truth.photos) {
        let c = t.centre_in_object;
        truth.push_str(&format!("{},{:.4},{:.4},{:.4}\n", p.id, c.x, c.y, c.z));
    }
    std::fs::write(dir.join("truth.csv"), truth)?;
    println!("wrote {}", dir.display());
    Ok(())
}
