//! A model of teaching time (labelled as a model: no person was timed). Its defaults follow
//! the paper's user study, where in the time of 10 physical demonstrations people made about
//! 20 drawings: a physical demonstration costs resetting the scene by hand plus driving the
//! robot through it; a drawing costs drawing on a synthetic image that needs no reset.

use serde::{Deserialize, Serialize};

use l2d2_core::sketch::Drawing;

/// Seconds people spend, by activity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimeModel {
    /// Drawing one stroke on an image, s.
    pub stroke_s: f64,
    /// Setting the sliders at one rotation keyframe, s.
    pub rotation_keyframe_s: f64,
    /// Pressing a gripper button, s.
    pub gripper_event_s: f64,
    /// Moving the task's objects by hand before a physical demonstration, s.
    pub reset_s: f64,
    /// Taking up the joystick and starting, per physical attempt, s.
    pub teleop_overhead_s: f64,
    /// Judging and typing one key-point height (RT-Traj), s.
    #[serde(default = "default_height_s")]
    pub height_s: f64,
}

fn default_height_s() -> f64 {
    4.0
}

impl Default for TimeModel {
    fn default() -> Self {
        // A lift demonstration: about 6 s of robot motion at the operator's pace plus 4 s
        // overhead plus a 10 s reset: 20 s; a drawing of it: about 10 s. Two drawings per
        // physical demonstration, as in the study.
        // Typing a height means judging it from the image first: 4 s each.
        Self {
            stroke_s: 8.0,
            rotation_keyframe_s: 3.0,
            gripper_event_s: 1.0,
            reset_s: 10.0,
            teleop_overhead_s: 4.0,
            height_s: default_height_s(),
        }
    }
}

impl TimeModel {
    /// Time to make one drawing.
    pub fn drawing_s(&self, d: &Drawing) -> f64 {
        self.stroke_s
            + self.rotation_keyframe_s * d.rotations.len() as f64
            + self.gripper_event_s * d.gripper.len() as f64
    }

    /// Time for one physical demonstration that took `attempts` runs and `robot_s` seconds of
    /// robot motion in all (every attempt needs a reset).
    pub fn physical_s(&self, attempts: usize, robot_s: f64) -> f64 {
        attempts as f64 * (self.reset_s + self.teleop_overhead_s) + robot_s
    }
}
