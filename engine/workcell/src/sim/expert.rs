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
    given_up: Vec<(usize, f64)>,
}

impl KeyframeFollower {
    /// A follower starting with the gripper as `gripper`.
    pub fn new(keyframes: Vec<Keyframe>, gripper: GripperAction, gains: FollowerGains) -> Self {
        Self { keyframes, index: 0, dwell_left: 0.0, elapsed: 0.0, gripper, gains, given_up: Vec::new() }
    }

    /// Whether every keyframe has been reached and waited out.
    pub fn done(&self) -> bool {
        self.index >= self.keyframes.len()
    }

    /// The keyframe being followed (the plan's length once done).
    pub fn current(&self) -> usize {
        self.index
    }

    /// The keyframes given up on after [`FollowerGains::keyframe_timeout_s`], each with how
    /// far from it the TCP stopped, m.
    pub fn given_up(&self) -> &[(usize, f64)] {
        &self.given_up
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
        let reached = ep.norm() < g.position_tolerance_m && er.norm() < g.orientation_tolerance_rad;
        if reached || self.elapsed > g.keyframe_timeout_s {
            if !reached {
                self.given_up.push((self.index, ep.norm()));
            }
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
    /// Keyframes the arm could not follow, or that lie outside W, in plan order (empty for
    /// a sound plan; see [`KeyframeFault::is_fatal`]).
    pub problems: Vec<KeyframeProblem>,
}

/// A keyframe of an expert plan the arm cannot follow, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyframeProblem {
    /// Its index in the plan, from 0.
    pub index: usize,
    /// Keyframes in the plan.
    pub of: usize,
    /// Its TCP pose.
    pub tcp: Pose,
    /// Why it cannot be followed.
    pub fault: KeyframeFault,
}

/// Why a keyframe cannot be followed.
#[derive(Debug, Clone, PartialEq)]
pub enum KeyframeFault {
    /// Its pose holds NaN or infinity.
    NotFinite,
    /// Its position is outside the working region W.
    OutsideWorkspace {
        /// W's smallest corner, m.
        min: [f64; 3],
        /// W's largest corner, m.
        max: [f64; 3],
    },
    /// No branch of the arm reaches it (the inverse kinematics' reason).
    OutOfReach(String),
    /// Solutions exist, but none within the joint limits (the inverse kinematics' reason).
    NoIkSolution(String),
    /// The follower gave up on it after its timeout, this far from it (m): something (the
    /// table, the arm's speed, an unreachable orientation) kept the TCP away.
    NotReached {
        /// Distance left, m.
        short_m: f64,
        /// The timeout, s.
        after_s: f64,
    },
    /// The task's horizon ended while the follower was on it: it and the keyframes after it
    /// were never run.
    CutOff {
        /// The horizon, s.
        horizon_s: f64,
        /// Keyframes not run, this one included.
        left: usize,
    },
}

impl KeyframeFault {
    /// Whether the arm cannot follow the keyframe at all (an error of `plugins check` and
    /// `expert`). A keyframe just outside W is followed; it only lies where the mapping was
    /// not trained and drawings are not expected (a warning).
    pub fn is_fatal(&self) -> bool {
        // A plan cut off by the horizon may still have done the task (a last retreat left
        // out): the score says whether it matters.
        !matches!(self, KeyframeFault::OutsideWorkspace { .. } | KeyframeFault::CutOff { .. })
    }
}

impl std::fmt::Display for KeyframeProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t = self.tcp.translation.vector;
        let (r, p, y) = self.tcp.rotation.euler_angles();
        write!(
            f,
            "keyframe {} of {} (TCP at x {:.3}, y {:.3}, z {:.3} m, rpy {:.2}, {:.2}, {:.2} rad): ",
            self.index + 1,
            self.of,
            t.x,
            t.y,
            t.z,
            r,
            p,
            y
        )?;
        match &self.fault {
            KeyframeFault::NotFinite => write!(f, "the pose is not finite"),
            KeyframeFault::OutsideWorkspace { min, max } => write!(
                f,
                "outside the working region W (x {:.2}..{:.2}, y {:.2}..{:.2}, z {:.2}..{:.2} m)",
                min[0], max[0], min[1], max[1], min[2], max[2]
            ),
            KeyframeFault::OutOfReach(why) => write!(f, "out of the arm's reach ({why})"),
            KeyframeFault::NoIkSolution(why) => write!(f, "no inverse-kinematics solution ({why})"),
            KeyframeFault::NotReached { short_m, after_s } => {
                write!(f, "not reached: the follower gave up after {after_s:.0} s, {:.0} mm short", short_m * 1000.0)
            }
            KeyframeFault::CutOff { horizon_s, left } => write!(
                f,
                "not reached: the task's horizon of {horizon_s:.1} s ended first ({left} keyframe(s) never run)"
            ),
        }
    }
}

/// The keyframes of `plan` the arm cannot follow on their own (before running it): poses
/// that are not finite, out of the arm's reach, without an inverse-kinematics solution
/// within the joint limits (from `q`), or outside W.
pub fn check_plan(
    robot: &l2d2_core::robot::Robot,
    workspace: &l2d2_core::spatial::Aabb,
    q: &[f64],
    plan: &[Keyframe],
) -> Vec<KeyframeProblem> {
    use l2d2_core::robot::ik::IkError;
    let mut problems = Vec::new();
    for (index, k) in plan.iter().enumerate() {
        let t = k.tcp.translation.vector;
        let finite = t.iter().chain(k.tcp.rotation.coords.iter()).all(|v| v.is_finite());
        // The arm's own limits first: they are why a pose outside W is usually wrong too.
        let fault = if !finite {
            Some(KeyframeFault::NotFinite)
        } else {
            match robot.ik_tcp(&k.tcp, q) {
                Err(IkError::Unreachable(why)) => Some(KeyframeFault::OutOfReach(why)),
                Err(e @ IkError::OutsideLimits { .. }) => Some(KeyframeFault::NoIkSolution(e.to_string())),
                // The solver's own trouble (no convergence, a bad seed) is not the plan's
                // fault: following it shows whether the pose is reached.
                Err(_) => None,
                Ok(_) if !workspace.contains(&nalgebra::Point3::from(t)) => {
                    let (a, b) = (workspace.min, workspace.max);
                    Some(KeyframeFault::OutsideWorkspace { min: [a.x, a.y, a.z], max: [b.x, b.y, b.z] })
                }
                Ok(_) => None,
            }
        };
        if let Some(fault) = fault {
            problems.push(KeyframeProblem { index, of: plan.len(), tcp: k.tcp, fault });
        }
    }
    problems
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
    let mut problems = check_plan(env.sim.robot(), &cell.workspace, &env.sim.state().q, &plan);
    let tcps: Vec<Pose> = plan.iter().map(|k| k.tcp).collect();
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
    let after_s = follower.gains.keyframe_timeout_s;
    let mut watched = |index: usize, fault: KeyframeFault| {
        // What the run showed outranks a warning found before it (a keyframe below W's floor
        // that is also never reached is an error).
        match problems.iter().position(|p| p.index == index) {
            Some(k) if problems[k].fault.is_fatal() => {}
            Some(k) => problems[k].fault = fault,
            None => problems.push(KeyframeProblem { index, of: keyframes, tcp: tcps[index], fault }),
        }
    };
    for &(index, short_m) in follower.given_up() {
        watched(index, KeyframeFault::NotReached { short_m, after_s });
    }
    if !follower.done() {
        let index = follower.current();
        watched(index, KeyframeFault::CutOff { horizon_s: horizon as f64 * DT_S, left: keyframes - index });
    }
    problems.sort_by_key(|p| p.index);
    Ok(ExpertOutcome {
        scores: env.score()?,
        keyframes,
        duration_s: steps as f64 * DT_S,
        finished: follower.done(),
        problems,
    })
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
