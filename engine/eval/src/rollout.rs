//! Running a policy in the simulator at 100 Hz: perception gives the objects' centroids, f_phi
//! their positions, the policy an action, the action a velocity command.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use l2d2_core::demo::{DemoState, EpisodeMemory, ImageSize, features};
use l2d2_core::spatial::{Twist, rotation_from_sliders, slider_angles};
use l2d2_core::world::{GripperAction, SegmentScore, success};
use l2d2_learn::mapping::MappingNet;
use l2d2_learn::policy::{Policy, PolicyScratch};
use l2d2_plugin::PluginError;
use l2d2_workcell::perception::Perception;
use l2d2_workcell::sim::{Action, Env};

/// How policy outputs become velocity commands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RolloutConfig {
    /// Seconds one demonstration step stands for: velocity = displacement / this.
    pub step_s: f64,
    /// Largest TCP speed, m/s.
    pub max_speed: f64,
    /// Largest angular speed, rad/s.
    pub max_angular_speed: f64,
}

impl Default for RolloutConfig {
    fn default() -> Self {
        Self { step_s: 0.06, max_speed: 0.3, max_angular_speed: 1.0 }
    }
}

/// How a rollout went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutOutcome {
    /// Scene seed.
    pub seed: u64,
    /// Weighted success.
    pub success: f64,
    /// Segment scores.
    pub segments: Vec<SegmentScore>,
}

/// The command for one policy output at the current TCP orientation.
pub fn command(
    out: &l2d2_learn::policy::PolicyAction,
    rotation: &nalgebra::UnitQuaternion<f64>,
    current: &[f64; 3],
    cfg: &RolloutConfig,
) -> Action {
    let mut v = Vector3::from(out.displacement) / cfg.step_s;
    if v.norm() > cfg.max_speed {
        v *= cfg.max_speed / v.norm();
    }
    let target = rotation_from_sliders(&std::array::from_fn(|k| current[k] + out.rotation[k]));
    let mut w = (target * rotation.inverse()).scaled_axis() / cfg.step_s;
    if w.norm() > cfg.max_angular_speed {
        w *= cfg.max_angular_speed / w.norm();
    }
    let gripper = if out.close_probability > 0.5 { GripperAction::Close } else { GripperAction::Open };
    Action { twist: Twist::new(v, w), gripper }
}

/// Rolls `policy` out on the scene of `seed` for the task's horizon and scores it.
pub fn rollout(
    env: &mut Env,
    seed: u64,
    policy: &Policy,
    mapping: &MappingNet,
    perception: &mut Perception<'_>,
    image: ImageSize,
    cfg: &RolloutConfig,
) -> Result<RolloutOutcome, PluginError> {
    rollout_observed(env, seed, policy, mapping, perception, image, cfg, &mut |_| {})
}

/// As [`rollout`], calling `observe` with the environment after the reset and after every
/// step (to record an animation).
#[allow(clippy::too_many_arguments)]
pub fn rollout_observed(
    env: &mut Env,
    seed: u64,
    policy: &Policy,
    mapping: &MappingNet,
    perception: &mut Perception<'_>,
    image: ImageSize,
    cfg: &RolloutConfig,
    observe: &mut dyn FnMut(&Env),
) -> Result<RolloutOutcome, PluginError> {
    let obs = env.reset(seed)?;
    let specs = env.info().objects.clone();
    let horizon = env.horizon_steps();
    let mut scratch = PolicyScratch::default();
    let mut x = Vec::new();
    let mut robot = obs.robot;
    let mut memory = EpisodeMemory::default();
    observe(env);
    for _ in 0..horizon {
        let st = env.sim.state();
        perception.observe(&st.q, st.gripper_opening, &specs, &st.objects)?;
        let objects = perception.features(mapping);
        let rotation = slider_angles(&robot.tcp.rotation);
        let state = DemoState {
            tcp: robot.tcp.translation.vector.into(),
            rotation,
            closed: robot.gripper_closed,
            objects,
            rule_objects: Vec::new(),
        };
        memory.observe(&state);
        features(&state, &memory, image, &mut x);
        let out = policy.act(&x, &mut scratch);
        let a = command(&out, &robot.tcp.rotation, &rotation, cfg);
        env.advance(&a)?;
        observe(env);
        robot = env.sim.robot_state();
    }
    let segments = env.score()?;
    Ok(RolloutOutcome { seed, success: success(&segments), segments })
}
