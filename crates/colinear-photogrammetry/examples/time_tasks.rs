//! Single-thread timing of the fixed-size resection and intersection (run
//! by hand: cargo run --release -p colinear-photogrammetry --example time_tasks).
use colinear_geometry::estimate::vertical_photo_similarity;
use colinear_geometry::{project_with_matrix, InteriorOrientation, Opk, Rotation, RotationMatrix, Vector2, Vector3};
use colinear_photogrammetry::synthetic::Rng;
use colinear_photogrammetry::tasks::{
    intersect, intersect_batch, resect_exterior, resect_exterior_batch, IntersectionRay, ResectionInput,
};
use colinear_photogrammetry::ExteriorOrientation;
use std::time::Instant;

fn main() {
    let io = InteriorOrientation::new(152.0, 0.0, 0.0).expect("io");
    let mut rng = Rng::new(1);
    for n in [10, 20, 50] {
        let photos: Vec<(Vec<Vector3>, Vec<Vector2<f64>>)> = (0..2000)
            .map(|_| {
                let r = Opk::new(rng.range(-0.05, 0.05), rng.range(-0.05, 0.05), rng.range(-3.0, 3.0)).matrix();
                let c = Vector3::new(rng.range(-100.0, 100.0), rng.range(-100.0, 100.0), 1500.0);
                let pts: Vec<Vector3> = (0..n)
                    .map(|_| {
                        Vector3::new(
                            rng.range(-700.0, 700.0),
                            rng.range(-700.0, 700.0),
                            rng.range(-50.0, 50.0),
                        )
                    })
                    .collect();
                let xy = pts
                    .iter()
                    .map(|x| {
                        project_with_matrix(&io, &r, &c, x).expect("xy")
                            + Vector2::new(rng.normal(), rng.normal()) * 0.005
                    })
                    .collect();
                (pts, xy)
            })
            .collect();
        let t = Instant::now();
        let mut its = 0;
        for (p, q) in &photos {
            its += resect_exterior(&io, p, q, 0.005).expect("resection").iterations;
        }
        let tr = t.elapsed().as_secs_f64() / photos.len() as f64;
        let camera = io.into();
        let inputs: Vec<ResectionInput<'_>> = photos
            .iter()
            .map(|(p, q)| ResectionInput {
                camera: &camera,
                points: p,
                xy: q,
            })
            .collect();
        let mut tb = f64::INFINITY;
        for _ in 0..3 {
            let t = Instant::now();
            std::hint::black_box(resect_exterior_batch(&inputs, 0.005));
            tb = tb.min(t.elapsed().as_secs_f64() / photos.len() as f64);
        }
        println!(
            "n {n:2}: batch on {} threads {:.2} us/photo",
            rayon::current_num_threads(),
            tb * 1e6
        );
        let t = Instant::now();
        for (p, q) in &photos {
            std::hint::black_box(vertical_photo_similarity(p, q, &io).ok());
        }
        let ts = t.elapsed().as_secs_f64() / photos.len() as f64;
        println!(
            "n {n:2}: resection {:.2} us/photo ({:.2} iterations), of which the similarity {:.2} us",
            tr * 1e6,
            its as f64 / photos.len() as f64,
            ts * 1e6
        );
    }
    let eo = |opk: Opk, c: Vector3| ExteriorOrientation {
        centre_in_object: c,
        object_from_photo: RotationMatrix::new(opk.matrix()).expect("r"),
    };
    let a = eo(Opk::new(0.01, 0.02, 0.1), Vector3::new(0.0, 0.0, 1500.0));
    let b = eo(Opk::new(-0.02, 0.01, 0.05), Vector3::new(900.0, 20.0, 1510.0));
    let rays: Vec<Vec<IntersectionRay>> = (0..100_000)
        .map(|_| {
            let x = Vector3::new(
                rng.range(200.0, 700.0),
                rng.range(-300.0, 300.0),
                rng.range(-30.0, 30.0),
            );
            [a, b]
                .iter()
                .map(|e| IntersectionRay {
                    camera: io.into(),
                    eo: *e,
                    xy: project_with_matrix(&io, e.object_from_photo.as_matrix(), &e.centre_in_object, &x).expect("xy")
                        + Vector2::new(rng.normal(), rng.normal()) * 0.005,
                    sigma: 0.005,
                })
                .collect()
        })
        .collect();
    let t = Instant::now();
    let mut its = 0;
    for r in &rays {
        its += intersect(r).expect("intersection").iterations;
    }
    let mut tb = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        std::hint::black_box(intersect_batch(&rays));
        tb = tb.min(t.elapsed().as_secs_f64() / rays.len() as f64);
    }
    println!(
        "intersection batch on {} threads: {:.3} us/point",
        rayon::current_num_threads(),
        tb * 1e6
    );
    println!(
        "intersection: {:.3} us/point ({:.2} iterations)",
        t.elapsed().as_secs_f64() / rays.len() as f64 * 1e6,
        its as f64 / rays.len() as f64
    );
}
