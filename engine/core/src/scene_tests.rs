//! Scene-file validation: each bad field is named in the error.

use std::path::Path;

use super::scene::{CameraSelect, Scene};

fn example() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/scenes/ur10-table.toml"))
        .unwrap()
}

fn load(text: &str) -> Result<Scene, String> {
    let at = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/scenes/test.toml");
    Scene::from_str_at(text, &at).map_err(|e| e.to_string())
}

#[test]
fn the_example_scene_loads() {
    let s = load(&example()).unwrap();
    assert_eq!(s.name, "ur10-table");
    assert_eq!(s.intrinsics.width, 1080);
    assert_eq!(s.candidates.len(), 6 + 15);
    assert!((s.table_top_z).abs() < 1e-12);
}

#[test]
fn bad_fields_are_named() {
    let cases = [
        ("min = [-0.45, 0.35, 0.02]", "min = [0.45, 0.35, 0.02]", "workspace"),
        ("fx = 900.0", "fx = -900.0", "camera.fx"),
        ("home = [-1.294042, -1.397546, -1.880656, -1.434188, 1.570796, 0.276754]", "home = [0.0, 0.0]", "robot.home"),
        ("max_opening_m = 0.085", "max_opening_m = 0.0", "gripper.max_opening_m"),
        ("size = [1.6, 1.3, 0.06]", "size = [1.6, 1.3]", "size"),
        ("select = \"best\"", "select = \"nowhere\"", "camera.select"),
        ("urdf = \"../../engine/core/assets/ur10.urdf\"", "urdf = \"missing.urdf\"", "robot.urdf"),
        ("fy = 900.0", "fy = 900.0\nzoom = 2", "zoom"),
        ("min = [-0.45, 0.35, 0.02]", "min = [-0.45, 0.35, -0.5]", "workspace.min[2]"),
        ("width = 1080", "width = \"wide\"", "width"),
        ("width = 1080", "width = 100000", "camera.width/height"),
        ("cx = 540.0", "cx = 0.0", "camera.cx/cy"),
        ("samples = 20000", "samples = 9000000000000000000", "camera.samples"),
    ];
    for (from, to, field) in cases {
        let text = example().replacen(from, to, 1);
        assert_ne!(text, example(), "case {field} did not change the file");
        let err = load(&text).expect_err(field);
        assert!(err.contains(field), "error for {field} does not name it: {err}");
        assert!(err.contains("test.toml"), "error does not name the file: {err}");
    }
}

#[test]
fn the_drawing_camera_is_chosen_once_and_anew_when_the_selection_changes() {
    let mut s = Scene::builtin_default();
    let (name, cam) = s.drawing_camera().unwrap();
    assert_eq!(name, "overhead");
    assert_eq!(s.drawing_camera().unwrap(), (name.clone(), cam));
    s.set_select(CameraSelect::Named("front".into()));
    let (front, front_cam) = s.drawing_camera().unwrap();
    assert_eq!(front, "front");
    assert_eq!(Some(front_cam), s.candidate("front"));
    s.set_select(CameraSelect::Best);
    assert_eq!(s.drawing_camera().unwrap().0, "overhead");
}
