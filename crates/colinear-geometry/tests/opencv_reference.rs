//! colinear's OpenCV model reproduces OpenCV's own `cv2.projectPoints`
//! (testdata/opencv/project_points.json, written by
//! testdata/opencv/make_project_points.py) for 4, 5, 8 and 12 distortion
//! coefficients.
#![allow(clippy::unwrap_used)]

use colinear_geometry::opencv::OpenCvCamera;
use nalgebra::Vector3;

#[test]
fn pixels_equal_those_of_cv2_project_points() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../testdata/opencv/project_points.json");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let k: Vec<f64> = v["camera_matrix"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
        .collect();
    let k: [f64; 9] = k.try_into().unwrap();
    let points: Vec<Vector3<f64>> = v["points_in_camera"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| Vector3::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap(), p[2].as_f64().unwrap()))
        .collect();
    let mut worst = 0.0f64;
    for case in v["cases"].as_array().unwrap() {
        let dist: Vec<f64> = case["dist_coeffs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let cam = OpenCvCamera::from_opencv(&k, &dist).unwrap();
        for (p, want) in points.iter().zip(case["pixels"].as_array().unwrap()) {
            let (uv, _) = cam.project(p).unwrap();
            let d = (uv.x - want[0].as_f64().unwrap()).hypot(uv.y - want[1].as_f64().unwrap());
            worst = worst.max(d);
        }
    }
    eprintln!("largest difference from cv2.projectPoints: {worst:e} px");
    // OpenCV computes in double precision: agreement to rounding.
    assert!(worst < 1e-9, "largest difference {worst:e} px");
}
