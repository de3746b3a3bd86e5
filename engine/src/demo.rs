//! Demonstrations as the policy learns from them: a sequence of states (TCP position, slider
//! rotation, gripper, and what perception reports of each object), from drawings (paper
//! Algorithm 2) or from physical runs, and their conversion into behaviour-cloning rows where
//! the action is the difference to the next state.

use nalgebra::Point3;
use serde::Serialize;

use crate::camera::Pixel;

/// What perception reports of an object: its image centroid and f_phi of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectFeature {
    /// Centroid in the drawing camera's image, pixels.
    pub pixel: Pixel,
    /// f_phi(pixel), robot frame.
    pub position: Point3<f64>,
}

/// One state of a demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoState {
    /// TCP position, robot frame.
    pub tcp: Point3<f64>,
    /// Slider angles of the gripper orientation (see [`crate::spatial::slider_angles`]).
    pub rotation: [f64; 3],
    /// Gripper commanded closed.
    pub closed: bool,
    /// Perceived objects, in the order the task lists the tracked ones.
    pub objects: Vec<ObjectFeature>,
    /// Where the tracked objects are in the robot frame as far as this demonstration knows
    /// (the dynamics rules' positions for drawings, the simulator's for physical runs). Not a
    /// policy input; used to measure reconstructions.
    pub rule_objects: Vec<Point3<f64>>,
}

/// Where a demonstration came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Source {
    /// Reconstructed from a drawing.
    Drawing,
    /// Recorded on the (simulated) robot.
    Physical,
}

/// A demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    /// Its states, evenly spaced along the motion.
    pub states: Vec<DemoState>,
    /// Drawing or physical.
    pub source: Source,
}

/// Zero-action rows appended at the end of each demonstration, so the policy learns to stop
/// (the paper's code appended 10).
pub const ZERO_ACTION_ROWS: usize = 10;

/// Image size used to scale pixel features to about -1..1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageSize {
    /// Width, pixels.
    pub width: f64,
    /// Height, pixels.
    pub height: f64,
}

/// The policy's input for a state: TCP xyz, slider angles, gripper (0/1), then per object
/// the centroid (scaled to -1..1) and f_phi of it.
pub fn features(s: &DemoState, image: ImageSize, out: &mut Vec<f32>) {
    out.clear();
    out.extend([s.tcp.x, s.tcp.y, s.tcp.z].map(|v| v as f32));
    out.extend(s.rotation.map(|v| v as f32));
    out.push(if s.closed { 1.0 } else { 0.0 });
    for o in &s.objects {
        out.push((2.0 * o.pixel.u / image.width - 1.0) as f32);
        out.push((2.0 * o.pixel.v / image.height - 1.0) as f32);
        out.extend([o.position.x, o.position.y, o.position.z].map(|v| v as f32));
    }
}

/// Behaviour-cloning rows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rows {
    /// Inputs, row-major.
    pub inputs: Vec<f32>,
    /// Targets: delta xyz, delta slider angles, next gripper state (0/1).
    pub targets: Vec<f32>,
    /// Rows.
    pub rows: usize,
}

impl Rows {
    /// Appends a demonstration: (s_t, s_{t+1} - s_t) for every step, then zero-action rows at
    /// the final state.
    pub fn push(&mut self, d: &Demonstration, image: ImageSize) {
        let mut f = Vec::new();
        for w in d.states.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            features(a, image, &mut f);
            self.inputs.extend_from_slice(&f);
            let dp = b.tcp - a.tcp;
            self.targets.extend([dp.x, dp.y, dp.z].map(|v| v as f32));
            self.targets.extend((0..3).map(|k| (b.rotation[k] - a.rotation[k]) as f32));
            self.targets.push(if b.closed { 1.0 } else { 0.0 });
            self.rows += 1;
        }
        if let Some(last) = d.states.last() {
            features(last, image, &mut f);
            for _ in 0..ZERO_ACTION_ROWS {
                self.inputs.extend_from_slice(&f);
                self.targets.extend([0.0; 6]);
                self.targets.push(if last.closed { 1.0 } else { 0.0 });
                self.rows += 1;
            }
        }
    }

    /// Rows of many demonstrations.
    pub fn of(demos: &[Demonstration], image: ImageSize) -> Self {
        let mut r = Self::default();
        for d in demos {
            r.push(d, image);
        }
        r
    }
}
