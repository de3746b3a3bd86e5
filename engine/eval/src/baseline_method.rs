//! Sketch baselines from plugins (RT-Traj, S2S, a lab's own) under the experiment's protocol.
//! 1. The plugin fits its mapping on `training_demos` task demonstrations: expert runs on
//!    scenes of their own, each turned into a hindsight sketch (state i of the trajectory is
//!    stroke point i: where the TCP appears in the image), with the heights at the plan's key
//!    points and, when asked, the same states seen by the second camera.
//! 2. The simulated teacher gives its inputs on as many fresh scenes as Teleop gets physical
//!    demonstrations (the scenes L2D2's drawings use): a drawing (without rotations or gripper
//!    marks unless the method asks for them), heights typed at key points with a person's
//!    error ([`HeightProfile`]), a second drawing on the second camera's image.
//! 3. Each reconstruction is rolled out on the simulated robot from the scene the teacher drew
//!    on, and the recording is the demonstration the policy learns from, its objects perceived
//!    as physical demonstrations' are. A method that needs no rollout still gets its
//!    trajectory's objects from the simulator's rules (as L2D2's aggregation does), without
//!    the reset and robot time.
//! 4. The same policy as every other method is trained on those demonstrations.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::experiment::config::{ExperimentConfig, scene_seed};
use l2d2_core::camera::{Camera, Pixel};
use l2d2_core::demo::Rows;
use l2d2_core::rng::Rng;
use l2d2_core::sketch::{Drawing, GripperEvent, ImageRef, RotationKeyframe};
use l2d2_core::spatial::slider_angles;
use l2d2_core::world::{GripperAction, Keyframe, ObjectState, RobotState};
use l2d2_learn::policy::Policy;
use l2d2_plugin::{BaselineExample, BaselineInfo, TeacherInput, TeacherInputs};
use l2d2_teach::error::EngineError;
use l2d2_teach::method::{Context, TeachingData, Trained};
use l2d2_teach::teacher::{PhysicalDemo, Recorded, draw, settle_and_score_segments, type_heights};
use l2d2_workcell::perception::ObjectPositions;
use l2d2_workcell::sim::expert::{FollowerGains, KeyframeFollower};
use l2d2_workcell::sim::{DT_S, Env};
use l2d2_workcell::workbench::Workbench;

/// The most training demonstrations a baseline plugin may ask for: each one is an expert run
/// the engine simulates for it.
pub const MAX_TRAINING_DEMOS: usize = 2000;

/// What one baseline run did, beyond the policy's success.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaselineReport {
    /// Task demonstrations the plugin fitted on.
    pub training_demos: usize,
    /// The plugin's final training loss.
    pub fit_loss: f64,
    /// Mean task success of the demonstrations recorded from the teacher's inputs.
    pub demo_success: f64,
    /// Mean score of each task segment over those recorded demonstrations, in the task's
    /// order (which segment the recordings miss).
    #[serde(default)]
    pub demo_segments: Vec<(String, f64)>,
    /// The teacher's sketches whose reconstruction failed (the plugin reported an error, or
    /// returned an empty trajectory or one that is not finite): skipped, and counted here.
    #[serde(default)]
    pub failed_reconstructions: usize,
    /// Mean absolute error of the typed heights against the heights the teacher meant, mm
    /// (none when the method asks for no heights).
    pub height_error_mm: Option<f64>,
    /// Teaching time of each sketch, s, in `TeachingData::sketches` order (for a user study's
    /// per-participant times; not reported).
    #[serde(skip)]
    pub sketch_times_s: Vec<f64>,
    /// The first [`TRACED_SKETCHES`] reconstructed sketches followed through, when the
    /// experiment asks for them ([`ExperimentConfig::trace_baselines`]; not reported).
    #[serde(skip)]
    pub traces: Vec<SketchTrace>,
}

/// How many of a run's sketches `reproduce --trace-baselines` draws.
pub const TRACED_SKETCHES: usize = 3;

/// One teacher sketch of a baseline run followed through, for a picture: the path the
/// drawer traced (the task's expert on the sketch's scene), the plugin's reconstruction of the
/// sketch, and the TCP path the robot recorded playing it (the demonstration the policy
/// learns from).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct SketchTrace {
    /// The sketch's place in the run's sketches.
    pub sketch: usize,
    /// The recorded demonstration's task success.
    pub success: f64,
    /// The expert's TCP positions on the sketch's scene, m.
    pub demonstrated: Vec<[f64; 3]>,
    /// The reconstruction's TCP positions, m.
    pub reconstructed: Vec<[f64; 3]>,
    /// The recording's TCP positions, m.
    pub recorded: Vec<[f64; 3]>,
}

/// A picture of a baseline run's traced sketches (one row each, from above and from the
/// side): demonstrated (black), reconstructed (the method's colour) and recorded (blue).
pub fn trace_chart(
    path: &std::path::Path,
    method: &str,
    task: &str,
    traces: &[SketchTrace],
) -> Result<(), crate::plot::PlotError> {
    use crate::plot::{PathLine, PathRow};
    let rows: Vec<PathRow> = traces
        .iter()
        .map(|t| PathRow {
            title: format!("{task} sketch {} (recorded success {:.2})", t.sketch, t.success),
            lines: vec![
                PathLine::new("demonstrated (drawn from)", plotters::style::BLACK, 2, &t.demonstrated),
                PathLine::new(format!("{method} reconstructed"), crate::plot::PALETTE[0], 3, &t.reconstructed),
                PathLine::new("recorded on the robot", crate::plot::PALETTE[8], 1, &t.recorded),
            ],
        })
        .collect();
    crate::plot::path_views(path, &rows)
}

/// Fits baseline plugin `name` on `task`, reconstructs the teacher's sketches in `data`
/// (adding what else the method asks of the teacher), rolls them out and trains the policy,
/// for training seed `train_seed`.
#[allow(clippy::too_many_arguments)]
pub fn train_baseline(
    bench: &Workbench,
    ctx: &Context,
    cfg: &ExperimentConfig,
    data: &TeachingData,
    task: &str,
    name: &str,
    train_seed: u64,
) -> Result<(Trained, BaselineReport), EngineError> {
    let mut plugin = bench.baseline(name)?;
    let info = plugin.info().clone();
    let n_train = info.training_demos as usize;
    if n_train > MAX_TRAINING_DEMOS {
        return Err(EngineError::Teaching(format!(
            "baseline plugin '{name}' asks for {n_train} training demonstrations; the engine simulates at most {MAX_TRAINING_DEMOS}"
        )));
    }
    let second = second_camera(bench, &info)?;
    let mut env = bench.env(task)?;
    let started = std::time::Instant::now();
    // 1. Fit on hindsight sketches of expert demonstrations.
    let examples = (0..n_train)
        .map(|i| hindsight_example(&mut env, &ctx.camera, second.as_ref(), &info, scene_seed(train_seed, 4, i)))
        .collect::<Result<Vec<_>, _>>()?;
    let seed = ctx.seed ^ name_seed(name);
    let simulated_s = started.elapsed().as_secs_f64();
    let fit_loss = plugin.fit(seed, &examples)?;
    let fitted_s = started.elapsed().as_secs_f64();
    // 2. The teacher's inputs, 3. rolled out.
    let mut rng = Rng::derive(cfg.seed ^ train_seed, &format!("teach-baseline-{name}-{task}"));
    let mut second_rng = Rng::derive(cfg.seed ^ train_seed, &format!("teach-baseline-second-{name}-{task}"));
    let bias = cfg.heights.person_bias(&mut rng);
    let asks = |i: TeacherInput| info.inputs.contains(&i);
    let (mut recorded, mut height_error, mut heights_typed) = (Vec::new(), 0.0, 0usize);
    let mut sketch_times_s = Vec::with_capacity(data.sketches.len());
    let (mut failed, mut segment_sums): (Vec<String>, Vec<(String, f64)>) = (Vec::new(), Vec::new());
    let mut traces = Vec::new();
    for (i, sd) in data.sketches.iter().enumerate() {
        let scene = scene_seed(train_seed, 1, i);
        // A user study's participant, or the experiment's one teacher.
        let (drawer, heights_profile, bias) = match data.sketch_people.get(i) {
            Some(p) => (&p.drawer, &p.heights, p.height_bias),
            None => (&cfg.drawer, &cfg.heights, bias),
        };
        let mut teaching_time = 0.0;
        let mut drawing = sd.drawing.clone();
        if !asks(TeacherInput::Rotations) {
            drawing.rotations.clear();
        }
        if !asks(TeacherInput::GripperMarks) {
            drawing.gripper.clear();
        }
        teaching_time += ctx.time.drawing_s(&drawing);
        let heights = if asks(TeacherInput::KeypointHeights) {
            let typed = type_heights(heights_profile, &sd.intent.keypoints, bias, &mut rng);
            for (t, k) in typed.iter().zip(&sd.intent.keypoints) {
                height_error += (t.1 - k.1).abs();
            }
            heights_typed += typed.len();
            teaching_time += ctx.time.height_s * typed.len() as f64;
            typed
        } else {
            Vec::new()
        };
        let second_drawing = match &second {
            Some((cam_name, cam)) => {
                let d = draw_second_view(&mut env, &sd.scene, cam_name, cam, drawer, task, scene, &mut second_rng)?;
                teaching_time += ctx.time.drawing_s(&d);
                Some(d)
            }
            None => None,
        };
        let inputs = TeacherInputs { drawing, second_drawing, heights, object_pixels: sd.object_pixels.clone() };
        // A failed reconstruction is the method's failure on that sketch: skipped and counted,
        // so one bad sketch does not end the run (every one failing does, below).
        let trajectory = match reconstruct_checked(plugin.as_mut(), &inputs) {
            Ok(t) => t,
            Err(ReconstructionFailure::InstanceLost(e)) => {
                return Err(EngineError::Plugin(e).within(format!("sketch {i} of {} ({task})", data.sketches.len())));
            }
            Err(ReconstructionFailure::Unusable(why)) => {
                l2d2_core::log::write(
                    l2d2_core::log::Level::Warn,
                    name,
                    &format!(
                        "{task}, training seed {train_seed}: sketch {i} skipped, its reconstruction failed: {why}"
                    ),
                );
                failed.push(why);
                sketch_times_s.push(teaching_time);
                continue;
            }
        };
        let (demo, segments) = execute_scored(&mut env, sd.scene.clone(), &trajectory)?;
        if cfg.trace_baselines.is_some() && traces.len() < TRACED_SKETCHES {
            traces.push(trace_sketch(&mut env, i, &sd.scene, &trajectory, &demo)?);
        }
        for (k, seg) in segments.iter().enumerate() {
            match segment_sums.get_mut(k) {
                Some((_, sum)) => *sum += seg.score,
                None => segment_sums.push((seg.name.clone(), seg.score)),
            }
        }
        if info.rollout_required {
            teaching_time += ctx.time.physical_s(1, demo.robot_time_s) - ctx.time.teleop_overhead_s;
        } else {
            // The sketch is drawn on a photo of the scene, which someone set up by hand (only
            // L2D2's synthetic images spare the reset).
            teaching_time += ctx.time.reset_s;
        }
        sketch_times_s.push(teaching_time);
        recorded.push(demo);
    }
    if recorded.is_empty() && !failed.is_empty() {
        return Err(EngineError::Teaching(format!(
            "baseline plugin '{name}' failed on every one of the {} sketches of {task}; the first: {}",
            failed.len(),
            failed[0]
        )));
    }
    let teaching_time: f64 = sketch_times_s.iter().sum();
    let taught_s = started.elapsed().as_secs_f64();
    let demo_success = recorded.iter().map(|d| d.success).sum::<f64>() / recorded.len().max(1) as f64;
    // 4. The same policy as every method.
    let demos = ctx.physical(&recorded, ctx.mapping, &ObjectPositions::Mapping)?;
    let policy_seed = seed.wrapping_mul(0x9e37);
    let rows = Rows::of(&demos, ctx.image(), &ctx.policy.rows(policy_seed));
    let (policy, _) = Policy::train(&rows, ctx.policy, policy_seed, |_| {})
        .map_err(|e| EngineError::learning(format!("the {name} policy"), e))?;
    l2d2_core::log::write(
        l2d2_core::log::Level::Info,
        name,
        &format!(
            "{task}, training seed {train_seed}: {n_train} training demonstrations simulated in {simulated_s:.1} s, fitted in {:.1} s; {} sketches reconstructed and rolled out in {:.1} s; policy trained in {:.1} s",
            fitted_s - simulated_s,
            recorded.len(),
            taught_s - fitted_s,
            started.elapsed().as_secs_f64() - taught_s
        ),
    );
    let trained = Trained {
        policy,
        mapping: ctx.mapping.clone(),
        teaching_time_s: teaching_time,
        demonstrations: (recorded.len(), 0),
        diagnostics: None,
        objects: ObjectPositions::Mapping,
        failing: Default::default(),
    };
    let report = BaselineReport {
        training_demos: n_train,
        fit_loss,
        demo_success,
        demo_segments: segment_sums.into_iter().map(|(n, sum)| (n, sum / recorded.len().max(1) as f64)).collect(),
        failed_reconstructions: failed.len(),
        height_error_mm: (heights_typed > 0).then(|| height_error / heights_typed as f64 * 1e3),
        sketch_times_s,
        traces,
    };
    Ok((trained, report))
}

/// [`SketchTrace`] of sketch `i`, drawn on the scene `objects`: the expert is run on that
/// scene for the path the drawer traced (after the recording, which it does not touch).
fn trace_sketch(
    env: &mut Env,
    i: usize,
    objects: &[ObjectState],
    trajectory: &[RobotState],
    demo: &PhysicalDemo,
) -> Result<SketchTrace, EngineError> {
    let position = |p: &l2d2_core::spatial::Pose| -> [f64; 3] { p.translation.vector.into() };
    l2d2_workcell::sim::expert::run_expert_with(env, objects.to_vec())?;
    Ok(SketchTrace {
        sketch: i,
        success: demo.success,
        demonstrated: env.rollout().iter().map(|f| position(&f.robot.tcp)).collect(),
        reconstructed: trajectory.iter().map(|s| position(&s.tcp)).collect(),
        recorded: demo.frames.iter().map(|f| position(&f.tcp)).collect(),
    })
}

/// A seed part from a plugin name, so two baselines never share a stream.
fn name_seed(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// The second camera a method asks for, from the scene.
fn second_camera(bench: &Workbench, info: &BaselineInfo) -> Result<Option<(String, Camera)>, EngineError> {
    let wants = info.inputs.contains(&TeacherInput::SecondViewDrawing);
    match (&info.second_camera, wants) {
        (None, false) => Ok(None),
        (None, true) => Err(EngineError::Teaching(format!(
            "baseline plugin '{}' asks for a second-view drawing but names no second camera in its info",
            info.name
        ))),
        (Some(name), _) => {
            let found = bench.host().cameras.iter().find(|(n, _)| n == name).map(|(_, c)| *c);
            match found {
                Some(c) => Ok(Some((name.clone(), c))),
                None => {
                    let known: Vec<&str> = bench.host().cameras.iter().map(|(n, _)| n.as_str()).collect();
                    Err(EngineError::Teaching(format!(
                        "baseline plugin '{}' asks for a drawing on camera '{name}', which scene {} does not have (its cameras: {}); add it to camera.candidates",
                        info.name,
                        bench.scene().path.display(),
                        known.join(", ")
                    )))
                }
            }
        }
    }
}

/// The expert plan of the scene of `seed`, run and recorded at 100 Hz.
fn record_expert(env: &mut Env, seed: u64) -> Result<(Vec<Recorded>, Vec<Keyframe>), EngineError> {
    let obs = env.reset(seed)?;
    let cell = *env.sim.workcell();
    let plan = env.task.expert_plan(&cell, &obs.robot, &obs.objects)?;
    let mut follower =
        KeyframeFollower::new(plan.clone(), GripperAction::holding(obs.robot.gripper_closed), FollowerGains::default());
    let frames = record(env, |tcp| (!follower.done()).then(|| follower.action(tcp)))?;
    Ok((frames, plan))
}

/// Runs `controller` (the command for the TCP pose, none once it is done) from the current
/// state, recording at 100 Hz, until it is done or the task's horizon ends.
fn record(
    env: &mut Env,
    mut controller: impl FnMut(&l2d2_core::spatial::Pose) -> Option<l2d2_workcell::sim::Action>,
) -> Result<Vec<Recorded>, EngineError> {
    let mut frames = vec![Recorded::of(env)];
    let horizon = env.horizon_steps();
    while frames.len() <= horizon {
        let Some(a) = controller(&env.sim.robot_state().tcp) else { break };
        env.advance(&a)?;
        frames.push(Recorded::of(env));
    }
    Ok(frames)
}

/// One training example: an expert demonstration and its hindsight sketch.
fn hindsight_example(
    env: &mut Env,
    camera: &Camera,
    second: Option<&(String, Camera)>,
    info: &BaselineInfo,
    seed: u64,
) -> Result<BaselineExample, EngineError> {
    let (frames, plan) = record_expert(env, seed)?;
    let cell = *env.sim.workcell();
    // States a drawing would show: every 4 px of image motion or 1 cm of travel, and every
    // gripper change.
    let mut kept: Vec<usize> = vec![0];
    for i in 1..frames.len() {
        let last = &frames[*kept.last().unwrap_or(&0)];
        let f = &frames[i];
        let moved = (f.tcp.translation.vector - last.tcp.translation.vector).norm();
        let px = match (pixel(camera, &last.tcp), pixel(camera, &f.tcp)) {
            (Some(a), Some(b)) => a.distance(&b),
            _ => 0.0,
        };
        if f.closed != frames[i - 1].closed || px >= 4.0 || moved >= 0.01 || i + 1 == frames.len() {
            kept.push(i);
        }
    }
    let states: Vec<RobotState> = kept
        .iter()
        .map(|&i| RobotState {
            tcp: frames[i].tcp,
            gripper_opening: frames[i].gripper_opening,
            gripper_closed: frames[i].closed,
        })
        .collect();
    let sketch = |cam: &Camera, id: String| -> Result<Drawing, EngineError> {
        let (w, h) = (f64::from(cam.intrinsics.width), f64::from(cam.intrinsics.height));
        let points: Vec<Pixel> = states
            .iter()
            .map(|s| {
                let p = pixel(cam, &s.tcp).unwrap_or(Pixel::new(cam.intrinsics.cx, cam.intrinsics.cy));
                Pixel::new(p.u.clamp(0.0, w), p.v.clamp(0.0, h))
            })
            .collect();
        let mut gripper = Vec::new();
        for (k, s) in states.iter().enumerate() {
            if (k == 0 && s.gripper_closed) || (k > 0 && s.gripper_closed != states[k - 1].gripper_closed) {
                gripper.push(GripperEvent { index: k, action: GripperAction::holding(s.gripper_closed) });
            }
        }
        let mut rotations: Vec<RotationKeyframe> = Vec::new();
        if info.inputs.contains(&TeacherInput::Rotations) {
            let mut last: Option<&RobotState> = None;
            for (k, s) in states.iter().enumerate() {
                if last.is_none_or(|l| l.tcp.rotation.angle_to(&s.tcp.rotation) > 2f64.to_radians()) {
                    rotations.push(RotationKeyframe { index: k, rpy_rad: slider_angles(&s.tcp.rotation) });
                    last = Some(s);
                }
            }
        }
        let image = ImageRef { id, width: cam.intrinsics.width, height: cam.intrinsics.height };
        Drawing::new(image, points, rotations, gripper)
            .map_err(|e| EngineError::Teaching(format!("the hindsight sketch of training scene {seed}: {e}")))
    };
    let drawing = sketch(camera, format!("hindsight-{seed}"))?;
    let second_drawing = match second {
        Some((name, cam)) => Some(sketch(cam, format!("hindsight-{seed}-{name}"))?),
        None => None,
    };
    // Heights where the plan's keyframes were reached, in order.
    let mut heights = Vec::new();
    if info.inputs.contains(&TeacherInput::KeypointHeights) {
        let mut from = 0;
        for kf in &plan {
            let target = kf.tcp.translation.vector;
            let d = |k: usize| (states[k].tcp.translation.vector - target).norm();
            let k = (from..states.len())
                .find(|&k| d(k) < 0.01)
                .or_else(|| (from..states.len()).min_by(|&a, &b| d(a).total_cmp(&d(b))))
                .unwrap_or(from.min(states.len() - 1));
            heights.push((k, states[k].tcp.translation.vector.z - cell.table_top_z));
            from = k;
        }
    }
    let first = &frames[0].objects;
    let object_pixels = first
        .iter()
        .map(|o| {
            camera.project(&o.position()).pixel().unwrap_or(Pixel::new(camera.intrinsics.cx, camera.intrinsics.cy))
        })
        .collect();
    Ok(BaselineExample {
        inputs: TeacherInputs { drawing, second_drawing, heights, object_pixels },
        trajectory: states,
    })
}

fn pixel(camera: &Camera, tcp: &l2d2_core::spatial::Pose) -> Option<Pixel> {
    camera.project(&Point3::from(tcp.translation.vector)).pixel()
}

/// The teacher's drawing of the same scene on the second camera's image, drawn on its own
/// (its drift and jitter independent of the first view's).
#[allow(clippy::too_many_arguments)]
fn draw_second_view(
    env: &mut Env,
    objects: &[ObjectState],
    cam_name: &str,
    cam: &Camera,
    drawer: &l2d2_teach::teacher::DrawerProfile,
    task: &str,
    scene: u64,
    rng: &mut Rng,
) -> Result<Drawing, EngineError> {
    let obs = env.reset_with(objects.to_vec())?;
    let cell = *env.sim.workcell();
    let plan = env.task.expert_plan(&cell, &obs.robot, &obs.objects)?;
    let image = ImageRef {
        id: format!("{task}-{scene}-{cam_name}"),
        width: cam.intrinsics.width,
        height: cam.intrinsics.height,
    };
    let start = GripperAction::holding(obs.robot.gripper_closed);
    draw(drawer, cam, image, &obs.robot.tcp, start, &plan, rng).map_err(|e| {
        EngineError::Teaching(format!("the simulated drawer failed on {task} seed {scene}, camera {cam_name}: {e}"))
    })
}

/// Why a reconstruction cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub enum ReconstructionFailure {
    /// The plugin answered with an error of its own or a trajectory that cannot be played:
    /// that sketch is lost, and the plugin can go on with the next.
    Unusable(String),
    /// The plugin's instance died (a trap, a panic, a timeout, out of memory): its fitted
    /// state went with it, so no later sketch could be reconstructed either.
    InstanceLost(l2d2_plugin::PluginError),
}

/// The plugin's reconstruction of `inputs`, or why it cannot be played on the robot: the
/// plugin's error, or [`check_reconstruction`]'s finding.
pub fn reconstruct_checked(
    plugin: &mut dyn l2d2_plugin::Baseline,
    inputs: &TeacherInputs,
) -> Result<Vec<RobotState>, ReconstructionFailure> {
    use l2d2_plugin::PluginErrorKind as K;
    let trajectory = plugin.reconstruct(inputs).map_err(|e| match e.kind {
        K::Trap | K::Panic | K::Timeout | K::OutOfMemory => ReconstructionFailure::InstanceLost(e),
        _ => ReconstructionFailure::Unusable(e.to_string()),
    })?;
    check_reconstruction(&trajectory).map_err(ReconstructionFailure::Unusable)?;
    Ok(trajectory)
}

/// Why a baseline's reconstruction cannot be played on the robot: it is empty, or a state
/// holds NaN or infinity.
pub fn check_reconstruction(trajectory: &[RobotState]) -> Result<(), String> {
    if trajectory.is_empty() {
        return Err("the reconstruction is an empty trajectory".into());
    }
    for (i, s) in trajectory.iter().enumerate() {
        let t = &s.tcp;
        let finite = t.translation.vector.iter().chain(t.rotation.coords.iter()).all(|v| v.is_finite())
            && s.gripper_opening.is_finite();
        if !finite {
            return Err(format!(
                "state {i} of {} of the reconstruction is not finite (position {:?})",
                trajectory.len(),
                [t.translation.x, t.translation.y, t.translation.z]
            ));
        }
    }
    Ok(())
}

/// Rolls a reconstructed trajectory out on the robot from the scene `objects`, with a
/// [`Tracker`], recorded at 100 Hz until done or the task's horizon.
pub fn execute(
    env: &mut Env,
    objects: Vec<ObjectState>,
    trajectory: &[RobotState],
) -> Result<PhysicalDemo, EngineError> {
    Ok(execute_scored(env, objects, trajectory)?.0)
}

/// [`execute`], with the recording's score of each task segment.
pub fn execute_scored(
    env: &mut Env,
    objects: Vec<ObjectState>,
    trajectory: &[RobotState],
) -> Result<(PhysicalDemo, Vec<l2d2_core::world::SegmentScore>), EngineError> {
    let obs = env.reset_with(objects)?;
    let mut tracker = Tracker::new(trajectory, obs.robot.gripper_closed);
    let mut frames = record(env, |tcp| (!tracker.done()).then(|| tracker.action(tcp)))?;
    let segments = settle_and_score_segments(env, &mut frames)?;
    let success = l2d2_core::world::success(&segments);
    let robot_time_s = frames.len() as f64 * DT_S;
    Ok((PhysicalDemo { frames, attempts: 1, robot_time_s, success }, segments))
}

/// Speed the robot executes a reconstructed trajectory at, m/s.
pub const EXECUTION_SPEED: f64 = 0.2;

/// Follows a trajectory as a robot plays back a path: at [`EXECUTION_SPEED`] through its
/// points (passing each within 1.5 cm), stopping only where the gripper changes (within 4 mm,
/// as the expert's follower) to work the gripper and wait 0.6 s, and at the end.
pub struct Tracker {
    points: Vec<(l2d2_core::spatial::Pose, bool, bool)>,
    index: usize,
    dwell_left: f64,
    elapsed: f64,
    closed: bool,
}

impl Tracker {
    const PASS_M: f64 = 0.015;
    const STOP_M: f64 = 0.004;
    const STOP_RAD: f64 = 0.03;
    const DWELL_S: f64 = 0.6;
    const TIMEOUT_S: f64 = 3.0;

    /// A tracker for `trajectory`, the gripper starting closed or not.
    pub fn new(trajectory: &[RobotState], closed: bool) -> Self {
        let mut points: Vec<(l2d2_core::spatial::Pose, bool, bool)> = Vec::with_capacity(trajectory.len());
        let mut was = closed;
        for (k, s) in trajectory.iter().enumerate() {
            let stop = s.gripper_closed != was || k + 1 == trajectory.len();
            let near = points
                .last()
                .is_some_and(|p| (p.0.translation.vector - s.tcp.translation.vector).norm() < 0.005 && !p.2);
            if near && !stop {
                continue;
            }
            points.push((s.tcp, s.gripper_closed, stop));
            was = s.gripper_closed;
        }
        Self { points, index: 0, dwell_left: 0.0, elapsed: 0.0, closed }
    }

    /// Whether the whole trajectory has been played.
    pub fn done(&self) -> bool {
        self.index >= self.points.len()
    }

    /// The command for this control period, given the TCP pose.
    pub fn action(&mut self, tcp: &l2d2_core::spatial::Pose) -> l2d2_workcell::sim::Action {
        use l2d2_workcell::sim::Action;
        let hold = |closed: bool| Action::hold(GripperAction::holding(closed));
        if self.dwell_left > 0.0 {
            self.dwell_left -= DT_S;
            if self.dwell_left <= 1e-9 {
                self.index += 1;
            }
            return hold(self.closed);
        }
        while let Some(&(target, closed, stop)) = self.points.get(self.index) {
            let e = l2d2_core::spatial::pose_error(tcp, &target);
            let ep = nalgebra::Vector3::new(e[0], e[1], e[2]);
            let er = nalgebra::Vector3::new(e[3], e[4], e[5]);
            let arrived =
                if stop { ep.norm() < Self::STOP_M && er.norm() < Self::STOP_RAD } else { ep.norm() < Self::PASS_M };
            if arrived || self.elapsed > Self::TIMEOUT_S {
                self.elapsed = 0.0;
                if stop {
                    let changed = closed != self.closed;
                    self.closed = closed;
                    if changed {
                        self.dwell_left = Self::DWELL_S;
                    } else {
                        self.index += 1;
                    }
                    return hold(self.closed);
                }
                self.index += 1;
                continue;
            }
            self.elapsed += DT_S;
            // Full speed along the path; slowing in proportion to the distance left only
            // where the robot has to stop.
            let v = if stop {
                let v = ep * 5.0;
                if v.norm() > EXECUTION_SPEED { v * (EXECUTION_SPEED / v.norm()) } else { v }
            } else {
                ep * (EXECUTION_SPEED / ep.norm().max(1e-9))
            };
            let mut w = er * 4.0;
            if w.norm() > 1.2 {
                w *= 1.2 / w.norm();
            }
            return Action {
                twist: l2d2_core::spatial::Twist::new(v, w),
                gripper: GripperAction::holding(self.closed),
            };
        }
        hold(self.closed)
    }
}

#[cfg(test)]
mod tests;

/// What `plugins check` finds of a baseline plugin: fitted on a few expert demonstrations of
/// a task, it reconstructs hindsight sketches of scenes it has not seen.
#[derive(Debug, Clone, Serialize)]
pub struct BaselineSelfTest {
    /// The baseline's name.
    pub method: String,
    /// The task.
    pub task: String,
    /// Demonstrations it was fitted on.
    pub fitted_on: usize,
    /// What its `fit` returned (its own measure).
    pub fit_loss: f64,
    /// Each held-out sketch's reconstruction.
    pub held_out: Vec<HeldOutReconstruction>,
}

/// One held-out sketch and its reconstruction, against the demonstration it was drawn from.
#[derive(Debug, Clone, Serialize)]
pub struct HeldOutReconstruction {
    /// The scene's seed.
    pub scene_seed: u64,
    /// Points of the sketch's stroke.
    pub stroke_points: usize,
    /// States of the demonstration.
    pub demonstrated_states: usize,
    /// States of the reconstruction.
    pub reconstructed_states: usize,
    /// Mean distance of a reconstructed state from the nearest demonstrated one, mm.
    pub mean_distance_mm: f64,
    /// The farthest a demonstrated state is from the reconstruction, mm (a reconstruction
    /// that stops short or skips a part of the path shows here).
    pub largest_miss_mm: f64,
    /// The demonstrated TCP positions, m (for the picture).
    #[serde(skip)]
    pub demonstrated: Vec<[f64; 3]>,
    /// The reconstructed TCP positions, m.
    #[serde(skip)]
    pub reconstructed: Vec<[f64; 3]>,
}

impl BaselineSelfTest {
    /// A picture of each held-out sketch's demonstrated path (black) and its reconstruction
    /// (orange), seen from above (x, y) and from the side (y, z), one row a sketch.
    pub fn chart(&self, path: &std::path::Path) -> Result<(), crate::plot::PlotError> {
        use crate::plot::{PathLine, PathRow};
        let rows: Vec<PathRow> = self
            .held_out
            .iter()
            .map(|h| PathRow {
                title: format!("scene {} ({:.0} mm mean)", h.scene_seed, h.mean_distance_mm),
                lines: vec![
                    PathLine::new("demonstrated", plotters::style::BLACK, 2, &h.demonstrated),
                    PathLine::new(
                        format!("{} reconstructed", self.method),
                        crate::plot::PALETTE[0],
                        2,
                        &h.reconstructed,
                    ),
                ],
            })
            .collect();
        crate::plot::path_views(path, &rows)
    }
}

/// Fits `plugin` on `fit_demos` expert demonstrations of `task` (at most what it asks for)
/// and reconstructs `held_out` hindsight sketches of other scenes. A reconstruction that is
/// empty or not finite, or a plugin error, is the error.
pub fn self_test(
    bench: &Workbench,
    plugin: &mut dyn l2d2_plugin::Baseline,
    task: &str,
    fit_demos: usize,
    held_out: usize,
) -> Result<BaselineSelfTest, EngineError> {
    let info = plugin.info().clone();
    let (_, camera) = bench.scene().drawing_camera()?;
    let second = second_camera(bench, &info)?;
    let mut env = bench.env(task)?;
    let fitted_on = fit_demos.min(info.training_demos as usize);
    let examples = (0..fitted_on)
        .map(|i| hindsight_example(&mut env, &camera, second.as_ref(), &info, i as u64))
        .collect::<Result<Vec<_>, _>>()?;
    let fit_loss = plugin.fit(0, &examples)?;
    let mut checks = Vec::with_capacity(held_out);
    for j in 0..held_out {
        let scene_seed = 1000 + j as u64;
        let example = hindsight_example(&mut env, &camera, second.as_ref(), &info, scene_seed)?;
        let trajectory = plugin.reconstruct(&example.inputs)?;
        check_reconstruction(&trajectory).map_err(|why| {
            EngineError::Plugin(l2d2_plugin::PluginError::invalid(
                &info.name,
                "reconstruct",
                format!("held-out sketch of {task} scene {scene_seed}: {why}"),
            ))
        })?;
        let position = |s: &RobotState| s.tcp.translation.vector;
        let nearest = |p: nalgebra::Vector3<f64>, path: &[RobotState]| {
            path.iter().map(|s| (position(s) - p).norm()).fold(f64::INFINITY, f64::min)
        };
        let demo = &example.trajectory;
        let mean = trajectory.iter().map(|s| nearest(position(s), demo)).sum::<f64>() / trajectory.len() as f64;
        let miss = demo.iter().map(|s| nearest(position(s), &trajectory)).fold(0.0, f64::max);
        checks.push(HeldOutReconstruction {
            scene_seed,
            stroke_points: example.inputs.drawing.stroke.len(),
            demonstrated_states: demo.len(),
            reconstructed_states: trajectory.len(),
            mean_distance_mm: mean * 1e3,
            largest_miss_mm: miss * 1e3,
            demonstrated: demo.iter().map(|s| position(s).into()).collect(),
            reconstructed: trajectory.iter().map(|s| position(s).into()).collect(),
        });
    }
    Ok(BaselineSelfTest { method: info.name.clone(), task: task.to_string(), fitted_on, fit_loss, held_out: checks })
}
