use super::*;
use l2d2_core::scene::Scene;
use l2d2_core::world::GripperAction;
use l2d2_plugin::{Plugins, PluginsOptions};
use l2d2_workcell::render::Renderer;

fn bench() -> Workbench {
    Workbench::new(Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).unwrap())
}

fn live(bench: &Workbench) -> LiveTeleop {
    let (_, camera) = bench.drawing_camera().unwrap();
    let env = bench.env("lift").unwrap();
    LiveTeleop::start(env, Renderer::new(bench.scene(), camera), 7, TeleopLimits::default()).unwrap()
}

fn cmd(linear: [f64; 3], gripper: GripperAction, steps: usize) -> TeleopCommand {
    TeleopCommand { linear, angular: [0.0; 3], gripper, steps }
}

#[test]
fn teleop_moves_the_tcp_as_commanded_and_records_every_step() {
    let b = bench();
    let mut t = live(&b);
    let start = t.state();
    assert_eq!(start.frames, 1);
    // 0.05 m/s along +x for 0.5 s: about 2.5 cm (the controller ramps, so a little less).
    let st = t.step(&cmd([0.05, 0.0, 0.0], GripperAction::Open, 50)).unwrap();
    assert_eq!(st.frames, 51);
    let dx = st.tcp[0] - start.tcp[0];
    assert!((0.015..=0.026).contains(&dx), "moved {dx} m along x");
    assert!((st.tcp[1] - start.tcp[1]).abs() < 0.003 && (st.tcp[2] - start.tcp[2]).abs() < 0.003);
    let st = t.step(&cmd([0.0; 3], GripperAction::Close, 5)).unwrap();
    assert!(st.closed);
    // The page's frame is the drawing camera's image.
    let png = t.frame_png().unwrap();
    let img = image::load_from_memory(&png).unwrap();
    let (_, camera) = b.drawing_camera().unwrap();
    assert_eq!((img.width(), img.height()), (camera.intrinsics.width, camera.intrinsics.height));
    let demo = t.finish().unwrap();
    // 1 + 50 + 5 steps, then 30 held still to settle.
    assert_eq!(demo.frames.len(), 86);
    assert_eq!(demo.attempts, 1);
    assert!(demo.frames.windows(2).all(|w| w[1].time > w[0].time));
    assert!(demo.frames.last().unwrap().closed);
    assert_eq!(demo.success, 0.0, "nothing was lifted");
}

#[test]
fn teleop_clamps_speed_and_refuses_commands_outside_its_limits() {
    let b = bench();
    let mut t = live(&b);
    let start = t.state();
    // 10 m/s asked; the limit is 0.25 m/s, so 0.2 s moves 5 cm (the joint controller's
    // tracking adds micrometres).
    let st = t.step(&cmd([10.0, 0.0, 0.0], GripperAction::Open, 20)).unwrap();
    let moved = st.tcp[0] - start.tcp[0];
    assert!((0.03..=0.25 * 0.2 * 1.01).contains(&moved), "moved {moved} m");
    for bad in [cmd([0.0; 3], GripperAction::Open, 0), cmd([0.0; 3], GripperAction::Open, 51)] {
        let e = t.step(&bad).unwrap_err().to_string();
        assert!(e.contains("steps: expected 1..=50"), "{e}");
    }
    let e = t.step(&cmd([f64::NAN, 0.0, 0.0], GripperAction::Open, 1)).unwrap_err().to_string();
    assert!(e.contains("finite"), "{e}");
    assert_eq!(t.state().frames, 21, "refused commands record nothing");
}

#[test]
fn teleop_recording_is_bounded_in_length() {
    let b = bench();
    let (_, camera) = b.drawing_camera().unwrap();
    let limits = TeleopLimits { max_duration_s: 0.5, ..TeleopLimits::default() };
    let mut t = LiveTeleop::start(b.env("lift").unwrap(), Renderer::new(b.scene(), camera), 1, limits).unwrap();
    t.step(&cmd([0.0; 3], GripperAction::Open, 40)).unwrap();
    let e = t.step(&cmd([0.0; 3], GripperAction::Open, 20)).unwrap_err().to_string();
    assert!(e.contains("the limit is 0.5 s"), "{e}");
}
