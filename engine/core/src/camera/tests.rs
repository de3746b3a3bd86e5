//! Camera tests: projection against the formula, round trips, information loss and placement.

use nalgebra::{Point3, Vector3};

use super::*;
use crate::camera::placement::{covariance, information_loss_of_direction};
use crate::rng::Rng;
use crate::spatial::Aabb;

fn intr() -> Intrinsics {
    Intrinsics { fx: 900.0, fy: 880.0, cx: 540.0, cy: 405.0, width: 1080, height: 810 }
}

#[test]
fn projection_follows_the_pinhole_formula_and_round_trips() {
    let cam = Camera::look_at(intr(), Point3::new(0.3, 2.0, 1.4), Point3::new(0.0, 0.6, 0.1), Vector3::z()).unwrap();
    let mut rng = Rng::new(5);
    for _ in 0..1000 {
        let p = Point3::new(rng.range(-0.5, 0.5), rng.range(0.3, 1.0), rng.range(0.0, 0.5));
        let pc = cam.t_cr * p;
        match cam.project(&p) {
            Projection::InFront { pixel, depth } => {
                assert!((depth - pc.z).abs() < 1e-12);
                assert!((pixel.u - (900.0 * pc.x / pc.z + 540.0)).abs() < 1e-9);
                assert!((pixel.v - (880.0 * pc.y / pc.z + 405.0)).abs() < 1e-9);
                let back = cam.unproject(&pixel, depth);
                assert!((back - p).norm() < 1e-12);
            }
            Projection::Behind { .. } => panic!("point in front of the camera reported behind"),
        }
    }
    // Behind the camera: a clear result, no pixel.
    let behind = cam.eye() - cam.view_direction() * 0.5;
    assert!(matches!(cam.project(&behind), Projection::Behind { depth } if depth < 0.0));
    assert!(!cam.sees(&behind));
    // The target is at the principal point; the optical axis points at it.
    let px = cam.project(&Point3::new(0.0, 0.6, 0.1)).pixel().unwrap();
    assert!((px.u - 540.0).abs() < 1e-9 && (px.v - 405.0).abs() < 1e-9);
    // World up appears as image up (v decreases).
    let up = cam.project(&Point3::new(0.0, 0.6, 0.3)).pixel().unwrap();
    assert!(up.v < px.v);
    // Batch projection agrees.
    let pts = vec![Point3::new(0.1, 0.7, 0.2), behind];
    let (mut pix, mut dep) = (vec![], vec![]);
    cam.project_many(&pts, &mut pix, &mut dep);
    assert!((pix[0].u - cam.project(&pts[0]).pixel().unwrap().u).abs() < 1e-12);
    assert!(pix[1].u.is_nan() && dep[1] < 0.0);
}

#[test]
fn pca_optimal_camera_has_the_least_information_loss() {
    let w = Aabb::new(Point3::new(-0.45, 0.35, 0.02), Point3::new(0.45, 1.0, 0.45));
    let pts = sample_box(&w, 20_000, 1);
    let pca = Pca::of_points(&pts);
    assert!(pca.eigenvalues[0] >= pca.eigenvalues[1] && pca.eigenvalues[1] >= pca.eigenvalues[2]);
    // For a box, the variances are edge^2/12 along the axes: x 0.0675, y 0.0352, z 0.0154.
    assert!((pca.eigenvalues[0] - 0.81 / 12.0).abs() < 0.003, "{:?}", pca.eigenvalues);
    assert!((pca.eigenvalues[2] - 0.1849 / 12.0).abs() < 0.001);
    assert!(pca.optimal_view_direction().z.abs() > 0.99, "the least-variance axis of W is vertical");
    let opt = optimal_camera(intr(), &pca, &w, 0.05);
    let loss_opt = information_loss(&opt, &pts);
    assert!((loss_opt - pca.i_loss_optimal()).abs() < 1e-9, "{loss_opt} vs {}", pca.i_loss_optimal());
    assert!(sees_region(&opt, &w), "the optimal camera keeps W in view");
    // Closer than the computed distance some corner leaves the image.
    let eye = opt.eye();
    let closer = Camera::look_at(intr(), W_CENTER_TOWARDS(&w, &eye, 0.9), w.center(), Vector3::y()).unwrap();
    assert!(!sees_region(&closer, &w));
    // No direction does better (scan the sphere).
    let cov = covariance(&pts);
    let mut rng = Rng::new(9);
    for _ in 0..2000 {
        let d = Vector3::new(rng.normal(), rng.normal(), rng.normal());
        assert!(information_loss_of_direction(&cov, &d) >= pca.i_loss_optimal() - 1e-12);
    }
}

#[allow(non_snake_case)]
fn W_CENTER_TOWARDS(w: &Aabb, eye: &Point3<f64>, f: f64) -> Point3<f64> {
    w.center() + (eye - w.center()) * f
}

#[test]
fn the_example_scene_chooses_a_candidate_that_sees_w() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/scenes/ur10-table.toml");
    let scene = crate::scene::Scene::load(&path).unwrap();
    let p = scene.placement();
    let best = p.best.expect("some candidate sees W");
    assert!(p.scores[best].sees_workspace);
    assert!(sees_region(&scene.candidates[best].1, &scene.workspace));
    for s in p.scores.iter().filter(|s| s.sees_workspace) {
        assert!(s.i_loss >= p.scores[best].i_loss);
        assert!(s.i_loss >= p.pca.i_loss_optimal() - 1e-9);
    }
    assert!(p.optimal_i_loss <= p.scores[best].i_loss + 1e-12);
    // The home configuration puts the TCP inside W, pointing down.
    let tcp = scene.robot.fk_tcp(&scene.home);
    assert!(scene.workspace.contains(&Point3::from(tcp.translation.vector)));
    assert!((tcp.rotation * Vector3::z()).z < -0.999);
}
