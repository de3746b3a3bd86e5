//! The simulated tele-operator: drives the robot through the task with a joystick, which here
//! means following the expert's keyframes through the velocity controller with the aim errors,
//! unsteady speed and occasional overshoot-and-correct of a person. Each run is recorded at
//! 100 Hz; a run that fails the task is tried again, as a person would, and the time counts.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use l2d2_core::rng::Rng;
use l2d2_core::spatial::{Pose, Twist};
use l2d2_core::world::{GripperAction, Keyframe, ObjectState, success};
use l2d2_plugin::PluginError;
use l2d2_workcell::sim::expert::{FollowerGains, KeyframeFollower};
use l2d2_workcell::sim::{Action, DT_S, Env};

/// How a person tele-operates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OperatorProfile {
    /// Aim error at each keyframe, m (standard deviation, horizontal).
    pub aim_error_m: f64,
    /// Speed relative to the expert plan's keyframe speeds.
    pub speed_scale: f64,
    /// Unsteadiness of the commanded velocity, fraction of the speed (standard deviation).
    pub velocity_noise: f64,
    /// Chance per keyframe of overshooting it and coming back.
    pub correction_probability: f64,
    /// Attempts before giving up on a scene.
    pub max_attempts: usize,
}

impl OperatorProfile {
    /// A practised operator.
    pub fn expert() -> Self {
        Self {
            aim_error_m: 0.003,
            speed_scale: 0.8,
            velocity_noise: 0.15,
            correction_probability: 0.15,
            max_attempts: 3,
        }
    }

    /// A novice with five minutes of practice.
    pub fn novice() -> Self {
        Self {
            aim_error_m: 0.008,
            speed_scale: 0.55,
            velocity_noise: 0.3,
            correction_probability: 0.35,
            max_attempts: 4,
        }
    }

    /// An operator `level` of the way from this profile to `other` (0: this one, 1: `other`;
    /// above 1 clumsier than `other`).
    pub fn toward(&self, other: &Self, level: f64) -> Self {
        let l = |a: f64, b: f64| a + level * (b - a);
        Self {
            aim_error_m: l(self.aim_error_m, other.aim_error_m).max(0.0),
            speed_scale: l(self.speed_scale, other.speed_scale).clamp(0.2, 1.5),
            velocity_noise: l(self.velocity_noise, other.velocity_noise).max(0.0),
            correction_probability: l(self.correction_probability, other.correction_probability).clamp(0.0, 0.95),
            max_attempts: l(self.max_attempts as f64, other.max_attempts as f64).round().clamp(1.0, 10.0) as usize,
        }
    }
}

/// One recorded moment of a physical demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    /// Seconds since the start of the run.
    pub time: f64,
    /// Joint angles.
    pub q: Vec<f64>,
    /// TCP pose.
    pub tcp: Pose,
    /// Finger distance.
    pub gripper_opening: f64,
    /// Gripper commanded closed.
    pub closed: bool,
    /// Object states.
    pub objects: Vec<ObjectState>,
}

/// A recorded physical demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct PhysicalDemo {
    /// The successful (or last) attempt, at 100 Hz.
    pub frames: Vec<Recorded>,
    /// Attempts made.
    pub attempts: usize,
    /// Robot time of all attempts, s.
    pub robot_time_s: f64,
    /// Task success of the kept attempt.
    pub success: f64,
}

impl Recorded {
    /// The moment `env` is at now.
    pub fn of(env: &Env) -> Self {
        let st = env.sim.state();
        Self {
            time: st.time,
            q: st.q.clone(),
            tcp: env.sim.robot_state().tcp,
            gripper_opening: st.gripper_opening,
            closed: st.gripper_closed,
            objects: st.objects.clone(),
        }
    }
}

/// Tele-operates the scene of `seed` until the task succeeds or the attempts run out.
pub fn teleoperate(
    env: &mut Env,
    seed: u64,
    profile: &OperatorProfile,
    rng: &mut Rng,
) -> Result<PhysicalDemo, PluginError> {
    let mut robot_time = 0.0;
    let mut last = None;
    for attempt in 1..=profile.max_attempts.max(1) {
        let obs = env.reset(seed)?;
        let cell = *env.sim.workcell();
        let plan = env.task.expert_plan(&cell, &obs.robot, &obs.objects)?;
        let plan = perturb(&plan, profile, rng);
        let start = GripperAction::holding(obs.robot.gripper_closed);
        let mut follower =
            KeyframeFollower::new(plan, start, FollowerGains { keyframe_timeout_s: 6.0, ..FollowerGains::default() });
        let mut frames = vec![Recorded::of(env)];
        let horizon = env.horizon_steps();
        let mut wobble = Vector3::zeros();
        let mut steps = 0;
        while steps < horizon && !follower.done() {
            let tcp = env.sim.robot_state().tcp;
            let mut a = follower.action(&tcp);
            // Unsteady hands: a slowly varying error on the commanded velocity.
            let speed = a.twist.linear.norm();
            wobble = wobble * 0.95
                + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * (0.05 * profile.velocity_noise);
            a.twist = Twist::new(a.twist.linear + wobble * speed, a.twist.angular);
            env.advance(&a)?;
            frames.push(Recorded::of(env));
            steps += 1;
        }
        let s = settle_and_score(env, &mut frames)?;
        robot_time += frames.len() as f64 * DT_S;
        last = Some(PhysicalDemo { frames, attempts: attempt, robot_time_s: robot_time, success: s });
        if s > 0.999 {
            break;
        }
    }
    Ok(last.expect("at least one attempt"))
}

/// Ends an attempt as an operator does: the arm held still for 0.3 s (recorded into
/// `frames`) so objects settle, then the task's score of the run.
pub fn settle_and_score(env: &mut Env, frames: &mut Vec<Recorded>) -> Result<f64, PluginError> {
    Ok(success(&settle_and_score_segments(env, frames)?))
}

/// [`settle_and_score`], with each segment's score.
pub fn settle_and_score_segments(
    env: &mut Env,
    frames: &mut Vec<Recorded>,
) -> Result<Vec<l2d2_core::world::SegmentScore>, PluginError> {
    let hold = Action::hold(GripperAction::holding(env.sim.state().gripper_closed));
    for _ in 0..30 {
        env.advance(&hold)?;
        frames.push(Recorded::of(env));
    }
    env.score()
}

/// The operator's version of the plan: aim errors, slower, and some overshoots that get
/// corrected.
fn perturb(plan: &[Keyframe], p: &OperatorProfile, rng: &mut Rng) -> Vec<Keyframe> {
    let mut out = Vec::with_capacity(plan.len() * 2);
    let mut prev: Option<Vector3<f64>> = None;
    for k in plan {
        let mut kf = *k;
        kf.speed = (kf.speed * p.speed_scale).max(0.02);
        let e = Vector3::new(
            rng.gaussian(0.0, p.aim_error_m),
            rng.gaussian(0.0, p.aim_error_m),
            rng.gaussian(0.0, p.aim_error_m * 0.5),
        );
        kf.tcp.translation.vector += e;
        let target = kf.tcp.translation.vector;
        if let Some(from) = prev
            && rng.uniform() < p.correction_probability
        {
            let d = target - from;
            if d.norm() > 0.05 {
                // Overshoot by a few centimetres along the motion (not into the table), then
                // correct.
                let mut over = kf;
                over.tcp.translation.vector = target + d.normalize() * rng.range(0.015, 0.035);
                over.tcp.translation.vector.z = over.tcp.translation.vector.z.max(target.z);
                over.gripper = out.last().map(|o: &Keyframe| o.gripper).unwrap_or(kf.gripper);
                over.dwell = 0.0;
                out.push(over);
            }
        }
        prev = Some(target);
        out.push(kf);
    }
    out
}
