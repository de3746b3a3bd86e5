//! A person tele-operating the simulated arm from the page: end-effector velocity, rotation
//! rate and the gripper, applied for a few 10 ms steps per request, recorded at 100 Hz as the
//! simulated tele-operator records. This is the seam where a real robot would be driven.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use l2d2_core::spatial::{Twist, slider_angles};
use l2d2_core::world::GripperAction;
use l2d2_teach::error::EngineError;
use l2d2_teach::teacher::{PhysicalDemo, Recorded, settle_and_score};
use l2d2_workcell::render::{Pose3d, Renderer};
use l2d2_workcell::sim::{Action, DT_S, Env};

/// The bounds on what the page may command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TeleopLimits {
    /// Largest TCP speed, m/s.
    pub max_linear_m_s: f64,
    /// Largest rotation rate, rad/s.
    pub max_angular_rad_s: f64,
    /// Most 10 ms steps one command may advance.
    pub max_steps: usize,
    /// Longest recording, s of robot time (the memory a demonstration may take).
    pub max_duration_s: f64,
}

impl Default for TeleopLimits {
    fn default() -> Self {
        Self { max_linear_m_s: 0.25, max_angular_rad_s: 1.0, max_steps: 50, max_duration_s: 180.0 }
    }
}

/// One command from the page.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeleopCommand {
    /// TCP velocity in the robot base frame, m/s (clamped to the limit).
    #[serde(default)]
    pub linear: [f64; 3],
    /// Rotation rate about the base axes, rad/s (clamped to the limit).
    #[serde(default)]
    pub angular: [f64; 3],
    /// The gripper.
    pub gripper: GripperAction,
    /// 10 ms steps to apply it for.
    pub steps: usize,
}

/// Where the recording is, for the page.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TeleopState {
    /// The scene seed.
    pub seed: u64,
    /// Robot time recorded, s.
    pub time_s: f64,
    /// Frames recorded.
    pub frames: usize,
    /// TCP position, m.
    pub tcp: [f64; 3],
    /// TCP orientation as slider angles, rad.
    pub rpy_rad: [f64; 3],
    /// Gripper commanded closed.
    pub closed: bool,
    /// Whether the table stopped the gripper on the last step.
    pub table_contact: bool,
}

/// A tele-operation being recorded.
pub struct LiveTeleop {
    env: Env,
    renderer: Renderer,
    seed: u64,
    frames: Vec<Recorded>,
    limits: TeleopLimits,
    table_contact: bool,
}

/// A command was refused.
#[derive(Debug, thiserror::Error)]
pub enum TeleopError {
    /// The command is outside what is allowed.
    #[error("{0}")]
    Command(String),
    /// The simulation failed.
    #[error(transparent)]
    Engine(#[from] EngineError),
}

impl LiveTeleop {
    /// Starts recording on the scene of `seed`.
    pub fn start(mut env: Env, renderer: Renderer, seed: u64, limits: TeleopLimits) -> Result<Self, EngineError> {
        env.reset(seed)?;
        let frames = vec![Recorded::of(&env)];
        Ok(Self { env, renderer, seed, frames, limits, table_contact: false })
    }

    /// Applies a command; the state after it.
    pub fn step(&mut self, cmd: &TeleopCommand) -> Result<TeleopState, TeleopError> {
        if cmd.steps == 0 || cmd.steps > self.limits.max_steps {
            return Err(TeleopError::Command(format!(
                "steps: expected 1..={}, found {}",
                self.limits.max_steps, cmd.steps
            )));
        }
        if !cmd.linear.iter().chain(&cmd.angular).all(|v| v.is_finite()) {
            return Err(TeleopError::Command("linear, angular: expected finite numbers".into()));
        }
        let recorded_s = self.frames.len() as f64 * DT_S;
        if recorded_s + cmd.steps as f64 * DT_S > self.limits.max_duration_s {
            return Err(TeleopError::Command(format!(
                "the recording is {recorded_s:.1} s long, the limit is {} s: finish or discard it",
                self.limits.max_duration_s
            )));
        }
        let clamp = |v: [f64; 3], max: f64| {
            let v = Vector3::from(v);
            if v.norm() > max { v * (max / v.norm()) } else { v }
        };
        let action = Action {
            twist: Twist::new(
                clamp(cmd.linear, self.limits.max_linear_m_s),
                clamp(cmd.angular, self.limits.max_angular_rad_s),
            ),
            gripper: cmd.gripper,
        };
        for _ in 0..cmd.steps {
            let obs = self.env.step(&action).map_err(EngineError::from)?;
            self.table_contact = obs.table_contact;
            self.frames.push(Recorded::of(&self.env));
        }
        Ok(self.state())
    }

    /// Where the recording is.
    pub fn state(&self) -> TeleopState {
        let robot = self.env.sim.robot_state();
        TeleopState {
            seed: self.seed,
            time_s: self.env.sim.state().time,
            frames: self.frames.len(),
            tcp: robot.tcp.translation.vector.into(),
            rpy_rad: slider_angles(&robot.tcp.rotation),
            closed: robot.gripper_closed,
            table_contact: self.table_contact,
        }
    }

    /// The drawing camera's view now, as PNG.
    pub fn frame_png(&self) -> Result<Vec<u8>, image::ImageError> {
        let st = self.env.sim.state();
        let canvas = self.renderer.render(&Pose3d {
            q: &st.q,
            gripper_opening: st.gripper_opening,
            specs: self.env.sim.specs(),
            objects: &st.objects,
        });
        l2d2_core::files::encode_png_rgb(canvas.width, canvas.height, &canvas.rgb_bytes())
    }

    /// The scene seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Ends the recording as the simulated operator ends an attempt (the arm held still for
    /// 0.3 s, then scored): the demonstration, one attempt.
    pub fn finish(mut self) -> Result<PhysicalDemo, EngineError> {
        let success = settle_and_score(&mut self.env, &mut self.frames)?;
        let robot_time_s = self.frames.len() as f64 * DT_S;
        Ok(PhysicalDemo { frames: self.frames, attempts: 1, robot_time_s, success })
    }
}
