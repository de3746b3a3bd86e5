//! Running keyframe plans through the same velocity controller a policy uses: a follower turns
//! each keyframe into end-effector velocity commands with the keyframe's speed, applies the
//! gripper command on arrival and waits out the dwell.

use nalgebra::Vector3;

use super::{Action, DT_S, Env};
use l2d2_core::scene::Scene;
use l2d2_core::spatial::{Pose, Twist, pose_error};
use l2d2_core::world::{GripperAction, Keyframe, ObjectSpec, ObjectState, RobotState, SegmentScore, Shape};
use l2d2_plugin::{DynamicsRule, PluginError};

/// Gains and limits of the keyframe follower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerGains {
    /// Proportional gain on position error, 1/s.
    pub position_gain: f64,
    /// Proportional gain on orientation error, 1/s.
    pub orientation_gain: f64,
    /// Largest angular speed, rad/s.
    pub max_angular_speed: f64,
    /// A keyframe counts as reached within this distance, m.
    pub position_tolerance_m: f64,
    /// And within this angle, rad.
    pub orientation_tolerance_rad: f64,
    /// Give up on a keyframe after this long, s.
    pub keyframe_timeout_s: f64,
}

impl Default for FollowerGains {
    fn default() -> Self {
        Self {
            position_gain: 5.0,
            orientation_gain: 4.0,
            max_angular_speed: 1.2,
            position_tolerance_m: 0.004,
            orientation_tolerance_rad: 0.03,
            keyframe_timeout_s: 8.0,
        }
    }
}

/// Follows keyframes one after another.
#[derive(Debug, Clone)]
pub struct KeyframeFollower {
    keyframes: Vec<Keyframe>,
    index: usize,
    dwell_left: f64,
    elapsed: f64,
    gripper: GripperAction,
    gains: FollowerGains,
}

impl KeyframeFollower {
    /// A follower starting with the gripper as `gripper`.
    pub fn new(keyframes: Vec<Keyframe>, gripper: GripperAction, gains: FollowerGains) -> Self {
        Self { keyframes, index: 0, dwell_left: 0.0, elapsed: 0.0, gripper, gains }
    }

    /// Whether every keyframe has been reached and waited out.
    pub fn done(&self) -> bool {
        self.index >= self.keyframes.len()
    }

    /// The command for this control period, given the TCP pose.
    pub fn action(&mut self, tcp: &Pose) -> Action {
        let Some(k) = self.keyframes.get(self.index).copied() else { return Action::hold(self.gripper) };
        if self.dwell_left > 0.0 {
            self.dwell_left -= DT_S;
            if self.dwell_left <= 1e-9 {
                self.advance();
            }
            return Action::hold(self.gripper);
        }
        self.elapsed += DT_S;
        let e = pose_error(tcp, &k.tcp);
        let ep = Vector3::new(e[0], e[1], e[2]);
        let er = Vector3::new(e[3], e[4], e[5]);
        let g = &self.gains;
        if (ep.norm() < g.position_tolerance_m && er.norm() < g.orientation_tolerance_rad)
            || self.elapsed > g.keyframe_timeout_s
        {
            self.gripper = k.gripper;
            if k.dwell > 0.0 {
                self.dwell_left = k.dwell;
            } else {
                self.advance();
            }
            return Action::hold(self.gripper);
        }
        let mut v = ep * g.position_gain;
        if v.norm() > k.speed {
            v *= k.speed / v.norm();
        }
        let mut w = er * g.orientation_gain;
        if w.norm() > g.max_angular_speed {
            w *= g.max_angular_speed / w.norm();
        }
        Action { twist: Twist::new(v, w), gripper: self.gripper }
    }

    fn advance(&mut self) {
        self.index += 1;
        self.elapsed = 0.0;
        self.dwell_left = 0.0;
    }
}

/// What running an expert plan produced.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpertOutcome {
    /// Segment scores of the rollout.
    pub scores: Vec<SegmentScore>,
    /// Keyframes in the plan.
    pub keyframes: usize,
    /// Simulated seconds until the plan finished (or the horizon).
    pub duration_s: f64,
    /// Whether the plan finished within the horizon.
    pub finished: bool,
}

/// Runs the expert plan in an [`Env`] (the gym-like path) and scores it.
pub fn run_expert_env(env: &mut Env, seed: u64) -> Result<ExpertOutcome, PluginError> {
    run_expert_env_observed(env, seed, &mut |_| {})
}

/// [`run_expert_env`], calling `observe` with the environment after the reset and after
/// every step (to record or render the episode).
pub fn run_expert_env_observed(
    env: &mut Env,
    seed: u64,
    observe: &mut dyn FnMut(&Env),
) -> Result<ExpertOutcome, PluginError> {
    let obs = env.reset(seed)?;
    run_expert_from(env, obs, observe)
}

/// [`run_expert_env`] on a scene given by its object states instead of a seed.
pub fn run_expert_with(env: &mut Env, objects: Vec<ObjectState>) -> Result<ExpertOutcome, PluginError> {
    let obs = env.reset_with(objects)?;
    run_expert_from(env, obs, &mut |_| {})
}

fn run_expert_from(
    env: &mut Env,
    obs: crate::sim::Observation,
    observe: &mut dyn FnMut(&Env),
) -> Result<ExpertOutcome, PluginError> {
    observe(env);
    let cell = *env.sim.workcell();
    let plan = env.task.expert_plan(&cell, &obs.robot, &obs.objects)?;
    let keyframes = plan.len();
    let start = GripperAction::holding(obs.robot.gripper_closed);
    let mut follower = KeyframeFollower::new(plan, start, FollowerGains::default());
    let horizon = env.horizon_steps();
    let mut steps = 0;
    while steps < horizon && !follower.done() {
        let tcp = env.sim.robot_state().tcp;
        let a = follower.action(&tcp);
        env.advance(&a)?;
        observe(env);
        steps += 1;
    }
    let hold = Action::hold(if env.sim.state().gripper_closed { GripperAction::Close } else { GripperAction::Open });
    for _ in 0..60 {
        env.advance(&hold)?;
        observe(env);
    }
    Ok(ExpertOutcome { scores: env.score()?, keyframes, duration_s: steps as f64 * DT_S, finished: follower.done() })
}

/// Exercises a dynamics rule for `steps` steps: a cube on the table, the gripper coming down on
/// it, closing and lifting. Returns the steps run; a misbehaving rule fails with its error.
pub fn exercise_rule(scene: &Scene, rule: &mut dyn DynamicsRule, steps: usize) -> Result<usize, PluginError> {
    let cell = scene.workcell();
    let specs = vec![ObjectSpec {
        name: "cube".into(),
        prompt: "red cube".into(),
        shape: Shape::Box { size: [0.05, 0.05, 0.05] },
        color: [200, 30, 30],
        movable: true,
    }];
    let c = scene.workspace.center();
    let cube = ObjectState::resting(Pose::translation(c.x, c.y, cell.table_top_z + 0.025));
    let down = nalgebra::UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0);
    let robot_at = |z: f64, closed: bool, opening: f64| RobotState {
        tcp: Pose::from_parts(nalgebra::Translation3::new(c.x, c.y, z), down),
        gripper_opening: opening,
        gripper_closed: closed,
    };
    let start = robot_at(cell.table_top_z + 0.2, false, cell.gripper.max_opening_m);
    rule.start(&cell, &specs, &[cube], &start)?;
    let mut out = Vec::new();
    for k in 0..steps {
        let t = k as f64 / steps as f64;
        let r = if t < 0.4 {
            robot_at(cell.table_top_z + 0.2 - 0.175 * t / 0.4, false, cell.gripper.max_opening_m)
        } else if t < 0.6 {
            robot_at(cell.table_top_z + 0.025, true, (cell.gripper.max_opening_m * (1.0 - (t - 0.4) / 0.2)).max(0.05))
        } else {
            robot_at(cell.table_top_z + 0.025 + 0.2 * (t - 0.6), true, 0.05)
        };
        let outcome = rule.step(&r, DT_S)?;
        if outcome.changed != 0 {
            rule.states(&mut out)?;
        }
    }
    Ok(steps)
}
