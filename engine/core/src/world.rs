//! The things in a workcell as the engine and its plugins share them: object shapes, specs and
//! states, the robot's state, keyframes, rollouts and their scores. Plugin adapters convert
//! these to and from the WIT records; nothing here knows about WebAssembly.

use nalgebra::{Point3, Vector3};
use serde::Serialize;

use crate::spatial::{Aabb, Pose};

/// The shape of an object. Poses are at the centre of the bounding box (the scoop's centre
/// for a spoon), z up when upright.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Shape {
    /// A box with full edge lengths.
    Box {
        /// Edge lengths, m.
        size: [f64; 3],
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Height, m.
        height: f64,
    },
    /// An open-top bowl.
    Bowl {
        /// Outer radius, m.
        radius: f64,
        /// Height, m.
        height: f64,
        /// Wall and bottom thickness, m.
        wall: f64,
    },
    /// An open-top box.
    Bin {
        /// Outer edge lengths, m.
        size: [f64; 3],
        /// Wall and bottom thickness, m.
        wall: f64,
    },
    /// A spoon: handle along +z from the scoop, scoop opening facing +x.
    Spoon {
        /// Handle length, m.
        handle_length: f64,
        /// Handle radius, m.
        handle_radius: f64,
        /// Scoop radius, m.
        scoop_radius: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
}

impl Shape {
    /// Half the edge lengths of the bounding box in the object frame.
    pub fn half_extents(&self) -> Vector3<f64> {
        match *self {
            Shape::Box { size } | Shape::Bin { size, .. } => Vector3::from(size) * 0.5,
            Shape::Cylinder { radius, height } | Shape::Bowl { radius, height, .. } => {
                Vector3::new(radius, radius, height * 0.5)
            }
            Shape::Spoon { handle_length, scoop_radius, .. } => {
                Vector3::new(scoop_radius, scoop_radius, scoop_radius + handle_length * 0.5)
            }
            Shape::Sphere { radius } => Vector3::new(radius, radius, radius),
        }
    }

    /// Whether every dimension is positive and finite (walls thinner than the object).
    pub fn is_valid(&self) -> bool {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        match *self {
            Shape::Box { size } => size.iter().all(|v| pos(*v)),
            Shape::Bin { size, wall } => size.iter().all(|v| pos(*v)) && pos(wall) && wall * 2.0 < size[0].min(size[1]),
            Shape::Cylinder { radius, height } => pos(radius) && pos(height),
            Shape::Bowl { radius, height, wall } => {
                pos(radius) && pos(height) && pos(wall) && wall < radius.min(height)
            }
            Shape::Spoon { handle_length, handle_radius, scoop_radius } => {
                pos(handle_length) && pos(handle_radius) && pos(scoop_radius)
            }
            Shape::Sphere { radius } => pos(radius),
        }
    }
}

/// What an object is (fixed for a task).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectSpec {
    /// Unique name within the scene.
    pub name: String,
    /// The language prompt a segmenter receives.
    pub prompt: String,
    /// Its shape.
    pub shape: Shape,
    /// Colour, sRGB.
    pub color: [u8; 3],
    /// False for fixtures.
    pub movable: bool,
}

/// Where an object is and what it carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectState {
    /// Pose in the robot base frame.
    pub pose: Pose,
    /// Moving rigidly with the gripper.
    pub held: bool,
    /// Object pose in the TCP frame while held.
    pub grasp: Pose,
    /// Contents carried, 0 to 1.
    pub fill: f64,
}

impl ObjectState {
    /// An object at rest, not held, empty.
    pub fn resting(pose: Pose) -> Self {
        Self { pose, held: false, grasp: Pose::identity(), fill: 0.0 }
    }

    /// Its position.
    pub fn position(&self) -> Point3<f64> {
        Point3::from(self.pose.translation.vector)
    }
}

/// The robot's state as tasks and rules see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// TCP pose in the base frame.
    pub tcp: Pose,
    /// Finger distance, m.
    pub gripper_opening: f64,
    /// Commanded closed.
    pub gripper_closed: bool,
}

/// Open or close the gripper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GripperAction {
    /// Open.
    Open,
    /// Close.
    Close,
}

impl GripperAction {
    /// The command that keeps a gripper as it is.
    pub fn holding(closed: bool) -> Self {
        if closed { Self::Close } else { Self::Open }
    }
}

/// A keyframe of an expert plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keyframe {
    /// Target TCP pose.
    pub tcp: Pose,
    /// Gripper command on arrival.
    pub gripper: GripperAction,
    /// Travel speed, m/s.
    pub speed: f64,
    /// Wait after arrival, s.
    pub dwell: f64,
}

/// One moment of a rollout.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Seconds since the start.
    pub time: f64,
    /// The robot.
    pub robot: RobotState,
    /// Object states in task order.
    pub objects: Vec<ObjectState>,
}

/// The score of one success segment.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SegmentScore {
    /// Segment name.
    pub name: String,
    /// Share of the task's success.
    pub weight: f64,
    /// 0 to 1.
    pub score: f64,
}

/// Weighted success of a scored rollout (0 to 1).
pub fn success(scores: &[SegmentScore]) -> f64 {
    scores.iter().map(|s| s.weight * s.score).sum()
}

/// A task's description.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskInfo {
    /// Name.
    pub name: String,
    /// One line.
    pub description: String,
    /// Objects of every scene.
    pub objects: Vec<ObjectSpec>,
    /// Dynamics rules, by plugin name.
    pub dynamics: Vec<String>,
    /// Rollout time limit, s.
    pub horizon_s: f64,
    /// Success segments and weights.
    pub segments: Vec<(String, f64)>,
    /// Points a drawing is resampled to.
    pub stroke_points: u32,
}

/// The workcell as plugins see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workcell {
    /// Table top height in the base frame.
    pub table_top_z: f64,
    /// Table top extent (x, y; z is the top).
    pub table_min: Point3<f64>,
    /// Table top extent.
    pub table_max: Point3<f64>,
    /// The working region W.
    pub workspace: Aabb,
    /// The gripper.
    pub gripper: GripperGeometry,
}

/// The two-finger gripper on the robot's tip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperGeometry {
    /// Distance between the fingers when fully open, m.
    pub max_opening_m: f64,
    /// How fast the fingers move (opening change per second), m/s.
    pub speed_m_per_s: f64,
    /// Finger length along the tool axis, m.
    pub finger_length_m: f64,
    /// Finger width (across the closing direction), m.
    pub finger_width_m: f64,
    /// Finger thickness (along the closing direction), m.
    pub finger_thickness_m: f64,
    /// Palm box between the flange and the fingers, m.
    pub palm_size_m: [f64; 3],
}
