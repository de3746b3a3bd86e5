use super::*;
use l2d2_core::scene::Scene;
use l2d2_plugin::{Plugins, PluginsOptions};

/// Mean distance from each reconstructed point to the demonstrated path (its nearest state), m.
fn path_error(reconstructed: &[RobotState], demonstrated: &[RobotState]) -> f64 {
    let nearest = |s: &RobotState| {
        demonstrated
            .iter()
            .map(|t| (t.tcp.translation.vector - s.tcp.translation.vector).norm())
            .fold(f64::INFINITY, f64::min)
    };
    reconstructed.iter().map(nearest).sum::<f64>() / reconstructed.len() as f64
}

/// The baseline machinery and the RT-Traj plugin together, on Lift: a demonstrated trajectory
/// rolled out again does the task; RT-Traj fitted on 160 hindsight sketches reconstructs
/// held-out ones (exact heights) close to the demonstrated path, and its reconstructions
/// rolled out do the task.
#[test]
fn rt_traj_reconstructs_held_out_sketches_whose_rollouts_do_the_task() {
    let bench = Workbench::new(Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).unwrap());
    let (_, camera) = bench.drawing_camera().unwrap();
    let mut env = bench.env("lift").unwrap();
    let mut plugin = bench.baseline("rt-traj").unwrap();
    let info = plugin.info().clone();
    assert_eq!(info.training_demos, 160);
    assert!(info.inputs.contains(&TeacherInput::KeypointHeights) && !info.inputs.contains(&TeacherInput::Rotations));
    let train = (0..160u64)
        .map(|i| hindsight_example(&mut env, &camera, None, &info, 50_000 + i))
        .collect::<Result<Vec<_>, _>>()
        .unwrap();
    // A hindsight sketch: one stroke point per state, heights at the plan's 3 keyframes.
    let e = &train[0];
    assert_eq!(e.inputs.drawing.stroke.len(), e.trajectory.len());
    assert_eq!(e.inputs.heights.len(), 3);
    assert!(e.inputs.drawing.rotations.is_empty());
    let loss = plugin.fit(3, &train).unwrap();
    assert!(loss.is_finite() && loss < 0.05, "fit loss {loss}");
    let (mut errors, mut replayed, mut reconstructed) = (Vec::new(), 0.0, 0.0);
    for i in 0..10u64 {
        let seed = 90_000 + i;
        let held_out = hindsight_example(&mut env, &camera, None, &info, seed).unwrap();
        let objects = env.reset(seed).unwrap().objects;
        replayed += execute(&mut env, objects.clone(), &held_out.trajectory).unwrap().success;
        let trajectory = plugin.reconstruct(&held_out.inputs).unwrap();
        assert_eq!(trajectory.len(), 64);
        errors.push(path_error(&trajectory, &held_out.trajectory));
        reconstructed += execute(&mut env, objects, &trajectory).unwrap().success;
    }
    let mean_error = errors.iter().sum::<f64>() / errors.len() as f64;
    eprintln!(
        "rt-traj, held-out lift sketches with exact heights: fit loss {loss:.4}, points {:.1} mm from the path, {reconstructed} of 10 rollouts lift, {replayed} of 10 replays",
        mean_error * 1e3
    );
    assert_eq!(replayed, 10.0, "the demonstrated trajectories, rolled out again");
    assert!(mean_error < 0.01, "reconstructed points lie {:.1} mm from the demonstrated path", mean_error * 1e3);
    assert!(reconstructed >= 8.0, "{reconstructed} of 10 reconstructions lift the cube");
}

/// S2S on Lift: the scene's second view is near-orthogonal to the main one; fitted on 160
/// two-view hindsight sketches, it reconstructs held-out ones (a B-spline of 100 points) close
/// to the demonstrated path, and their rollouts do the task.
#[test]
fn s2s_reconstructs_held_out_two_view_sketches_whose_rollouts_do_the_task() {
    let bench = Workbench::new(Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).unwrap());
    let (_, camera) = bench.drawing_camera().unwrap();
    let mut env = bench.env("lift").unwrap();
    let mut plugin = bench.baseline("s2s").unwrap();
    let info = plugin.info().clone();
    assert_eq!((info.training_demos, info.second_camera.as_deref()), (160, Some("second")));
    assert!(!info.inputs.contains(&TeacherInput::Rotations) && !info.inputs.contains(&TeacherInput::KeypointHeights));
    let second = second_camera(&bench, &info).unwrap().unwrap();
    // The two lines of sight (camera z axes in the robot frame) are within 30 degrees of square.
    let axis = |c: &Camera| c.t_cr.rotation.inverse() * nalgebra::Vector3::z();
    let angle = axis(&camera).angle(&axis(&second.1)).to_degrees();
    assert!((60.0..=120.0).contains(&angle), "the views are {angle:.0} degrees apart");
    let train = (0..160u64)
        .map(|i| hindsight_example(&mut env, &camera, Some(&second), &info, 50_000 + i))
        .collect::<Result<Vec<_>, _>>()
        .unwrap();
    let e = &train[0];
    let views = e.inputs.second_drawing.as_ref().expect("a second view");
    assert_eq!(views.stroke.len(), e.inputs.drawing.stroke.len());
    assert_ne!(views.stroke[0], e.inputs.drawing.stroke[0]);
    let loss = plugin.fit(3, &train).unwrap();
    assert!(loss.is_finite(), "fit loss {loss}");
    let (mut errors, mut reconstructed) = (Vec::new(), 0.0);
    for i in 0..10u64 {
        let seed = 90_000 + i;
        let held_out = hindsight_example(&mut env, &camera, Some(&second), &info, seed).unwrap();
        let objects = env.reset(seed).unwrap().objects;
        let trajectory = plugin.reconstruct(&held_out.inputs).unwrap();
        assert_eq!(trajectory.len(), 100);
        errors.push(path_error(&trajectory, &held_out.trajectory));
        reconstructed += execute(&mut env, objects, &trajectory).unwrap().success;
    }
    let mean_error = errors.iter().sum::<f64>() / errors.len() as f64;
    eprintln!(
        "s2s, held-out two-view lift sketches: fit loss {loss:.4}, points {:.1} mm from the path, {reconstructed} of 10 rollouts lift",
        mean_error * 1e3
    );
    assert!(mean_error < 0.02, "reconstructed points lie {:.1} mm from the demonstrated path", mean_error * 1e3);
    assert!(reconstructed >= 7.0, "{reconstructed} of 10 reconstructions lift the cube");
}

/// A method that asks for a second view names a camera the scene has, or fails saying so.
#[test]
fn a_second_view_needs_a_camera_of_the_scene() {
    let bench = Workbench::new(Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).unwrap());
    let info = BaselineInfo {
        name: "two-views".into(),
        description: String::new(),
        inputs: vec![TeacherInput::Drawing, TeacherInput::SecondViewDrawing],
        second_camera: Some("side".into()),
        training_demos: 1,
        rollout_required: false,
    };
    let e = second_camera(&bench, &info).unwrap_err().to_string();
    assert!(e.contains("'two-views'") && e.contains("camera 'side'") && e.contains("its cameras: main"), "{e}");
    let unnamed = BaselineInfo { second_camera: None, ..info.clone() };
    assert!(second_camera(&bench, &unnamed).unwrap_err().to_string().contains("names no second camera"));
    let main = BaselineInfo { second_camera: Some("main".into()), ..info };
    assert_eq!(second_camera(&bench, &main).unwrap().map(|(n, _)| n), Some("main".to_string()));
}

/// A baseline written in the test: it returns whatever `reply` makes of the stroke length.
struct Scripted {
    info: BaselineInfo,
    reply: fn(usize) -> Result<Vec<RobotState>, l2d2_plugin::PluginError>,
}

impl l2d2_plugin::Baseline for Scripted {
    fn info(&self) -> &BaselineInfo {
        &self.info
    }
    fn fit(&mut self, _seed: u64, _examples: &[BaselineExample]) -> Result<f64, l2d2_plugin::PluginError> {
        Ok(0.0)
    }
    fn reconstruct(&mut self, inputs: &TeacherInputs) -> Result<Vec<RobotState>, l2d2_plugin::PluginError> {
        (self.reply)(inputs.drawing.stroke.len())
    }
}

fn state_at(z: f64) -> RobotState {
    RobotState {
        tcp: l2d2_core::spatial::Pose::translation(0.5, 0.0, z),
        gripper_opening: 0.085,
        gripper_closed: false,
    }
}

/// What reproduce skips and counts, and plugins check refuses: an error, an empty
/// trajectory, a NaN state; a finite trajectory passes; a trap ends the method.
#[test]
fn a_reconstruction_that_is_empty_not_finite_or_an_error_is_refused_with_the_reason() {
    let info = BaselineInfo {
        name: "scripted".into(),
        description: String::new(),
        inputs: vec![TeacherInput::Drawing],
        second_camera: None,
        training_demos: 0,
        rollout_required: false,
    };
    let drawing = Drawing::new(
        ImageRef { id: "x".into(), width: 640, height: 480 },
        vec![Pixel::new(10.0, 10.0), Pixel::new(20.0, 20.0)],
        vec![],
        vec![],
    )
    .unwrap();
    let inputs = TeacherInputs { drawing, second_drawing: None, heights: vec![], object_pixels: vec![] };
    let run = |reply: fn(usize) -> Result<Vec<RobotState>, l2d2_plugin::PluginError>| {
        reconstruct_checked(&mut Scripted { info: info.clone(), reply }, &inputs)
    };
    let unusable = |r: Result<Vec<RobotState>, ReconstructionFailure>| match r {
        Err(ReconstructionFailure::Unusable(why)) => why,
        other => panic!("expected an unusable reconstruction, got {other:?}"),
    };
    assert_eq!(run(|n| Ok((0..n).map(|i| state_at(0.9 + i as f64 * 0.01)).collect())).unwrap().len(), 2);
    assert_eq!(unusable(run(|_| Ok(vec![]))), "the reconstruction is an empty trajectory");
    let nan = unusable(run(|_| Ok(vec![state_at(0.9), state_at(f64::NAN)])));
    assert!(nan.starts_with("state 1 of 2 of the reconstruction is not finite"), "{nan}");
    let failed = unusable(run(|_| Err(l2d2_plugin::PluginError::reported("scripted", "reconstruct", "no model"))));
    assert!(failed.contains("scripted") && failed.contains("no model"), "{failed}");
    // A trap took the fitted instance with it: not one lost sketch, the end of the method.
    let trapped = run(|_| {
        Err(l2d2_plugin::PluginError::new(l2d2_plugin::PluginErrorKind::Trap, "scripted", "reconstruct", "unreachable"))
    });
    assert!(
        matches!(trapped, Err(ReconstructionFailure::InstanceLost(e)) if e.kind == l2d2_plugin::PluginErrorKind::Trap)
    );
}

/// `reproduce --trace-baselines`' trace of a sketch: the demonstrated path is the expert's on
/// the sketch's scene, the recorded one is what playing the reconstruction did. Played back
/// from the expert's own states, the recording follows the demonstrated path, and the
/// picture has a row a sketch.
#[test]
fn a_traced_sketch_holds_the_demonstrated_reconstructed_and_recorded_paths() {
    let bench = Workbench::new(Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).unwrap());
    let (_, camera) = bench.drawing_camera().unwrap();
    let mut env = bench.env("lift").unwrap();
    let info = bench.baseline("rt-traj").unwrap().info().clone();
    let seed = 4242;
    let example = hindsight_example(&mut env, &camera, None, &info, seed).unwrap();
    let objects = env.reset(seed).unwrap().objects;
    let demo = execute(&mut env, objects.clone(), &example.trajectory).unwrap();
    let trace = trace_sketch(&mut env, 0, &objects, &example.trajectory, &demo).unwrap();
    assert_eq!(trace.success, 1.0);
    assert_eq!(trace.reconstructed.len(), example.trajectory.len());
    assert_eq!(trace.recorded.len(), demo.frames.len());
    let gap = |a: &[f64; 3], path: &[[f64; 3]]| {
        path.iter().map(|b| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()).fold(f64::INFINITY, f64::min)
    };
    let mean = trace.recorded.iter().map(|p| gap(p, &trace.demonstrated)).sum::<f64>() / trace.recorded.len() as f64;
    assert!(mean < 0.01, "the recording lies {:.1} mm from the demonstrated path", mean * 1e3);
    // The expert lifts the cube: the demonstrated path rises well above where it grasps.
    let low = trace.demonstrated.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
    let end = trace.demonstrated.last().unwrap()[2];
    assert!(end - low > 0.05, "lifted {:.3} m", end - low);
    let png = std::env::temp_dir().join(format!("l2d2-trace-{}.png", std::process::id()));
    trace_chart(&png, "RT-Traj", "lift", &[trace.clone(), trace.clone(), trace]).unwrap();
    let bytes = std::fs::read(&png).unwrap();
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    assert_eq!((&bytes[1..4], be(16), be(20)), (&b"PNG"[..], 960, 960), "a PNG of 3 rows");
    std::fs::remove_file(&png).unwrap();
}
