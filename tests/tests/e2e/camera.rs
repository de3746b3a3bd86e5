//! `l2d2 camera place` and `l2d2 camera project`.

use crate::{l2d2, scene};

#[test]
fn place_reports_pca_candidates_and_the_optimal_camera() {
    let dir = crate::temp_dir("place");
    let heat = dir.join("heat.png");
    let r = l2d2(&["camera", "place", "--scene", &scene(), "--json", "--heatmap", heat.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let ev: Vec<f64> = j["pca"]["eigenvalues"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(ev.len(), 3);
    assert!(ev[0] >= ev[1] && ev[1] >= ev[2] && ev[2] > 0.0);
    assert_eq!(j["pca"]["axes"].as_array().unwrap().len(), 3);
    let opt = j["pca"]["i_loss_optimal"].as_f64().unwrap();
    assert!((opt - ev[2] / (ev[0] + ev[1] + ev[2])).abs() < 1e-12);
    let cands = j["candidates"].as_array().unwrap();
    assert!(cands.len() > 5);
    let best = j["best"].as_u64().unwrap() as usize;
    assert!(cands[best]["sees_workspace"].as_bool().unwrap());
    let best_loss = cands[best]["i_loss"].as_f64().unwrap();
    for c in cands {
        assert_eq!(c["extrinsic"].as_array().unwrap().len(), 4);
        assert!(c["i_loss"].as_f64().unwrap() >= opt - 1e-9);
        if c["sees_workspace"].as_bool().unwrap() {
            assert!(c["i_loss"].as_f64().unwrap() >= best_loss);
        }
    }
    assert!((j["optimal_camera"]["i_loss"].as_f64().unwrap() - opt).abs() < 1e-9);
    let img = image::open(&heat).expect("a PNG heat map");
    assert!(img.width() >= 800 && img.height() >= 500);
}

#[test]
fn project_gives_pixels_and_depths() {
    let r = l2d2(&[
        "camera",
        "project",
        "--scene",
        &scene(),
        "--camera",
        "front",
        "--points",
        "0,0.62,0.15;0.2,0.6,0.1",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let px = j["pixels"].as_array().unwrap();
    assert_eq!(px.len(), 2);
    // The front camera looks at (0, 0.62, 0.15): that point is at the principal point.
    assert!((px[0][0].as_f64().unwrap() - 540.0).abs() < 1e-6);
    assert!((px[0][1].as_f64().unwrap() - 405.0).abs() < 1e-6);
    let d = j["depths"].as_array().unwrap();
    let expected = ((2.35f64 - 0.62).powi(2) + (1.0f64 - 0.15).powi(2)).sqrt();
    assert!((d[0].as_f64().unwrap() - expected).abs() < 1e-9);
    // +x in the robot frame is to the left when looking from the front (towards -y).
    assert!(px[1][0].as_f64().unwrap() < 540.0);
}

#[test]
fn camera_bad_input() {
    let r = l2d2(&["camera", "project", "--scene", &scene(), "--points", "0,0.62"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("--points point 1: expected 3"), "{}", r.stderr);
    // A bad name on the command line is usage (exit 2), in every command.
    let r = l2d2(&["camera", "project", "--scene", &scene(), "--camera", "moon", "--points", "0,0,0"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("--camera") && r.stderr.contains("moon"), "{}", r.stderr);
    let r = l2d2(&["camera", "place", "--scene", "no/such/scene.toml"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("no/such/scene.toml"), "{}", r.stderr);
    let d = crate::temp_dir("badscene");
    let f = d.join("bad.toml");
    let text = std::fs::read_to_string(scene()).unwrap().replace("fx = 900.0", "fx = \"wide\"");
    std::fs::write(&f, text).unwrap();
    let r = l2d2(&["camera", "place", "--scene", f.to_str().unwrap()]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("bad.toml") && r.stderr.contains("fx"), "{}", r.stderr);
}
