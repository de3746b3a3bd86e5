//! `grasp-attach`: the paper's object-dynamics rule. When the gripper closes within 2 cm of a
//! movable object, the object attaches and moves rigidly with the gripper; when the gripper
//! opens, it is released (the engine then lets it fall).

use l2d2_sdk::prelude::*;

/// How close (signed distance from the TCP to the object's surface) the gripper must close.
const ATTACH_DISTANCE_M: f64 = 0.02;

/// The rule on one scene.
struct GraspAttach {
    specs: Vec<ObjectSpec>,
}

/// Width of an object across the gripper's closing direction (tool x), m.
fn width_along(spec: &ObjectSpec, state: &ObjectState, tool_x: Vec3) -> f64 {
    let h = half_extents(&spec.shape);
    let q = state.pose.orientation;
    // Extent of the bounding box projected on the closing axis.
    2.0 * (q.rotate(Vec3::X).dot(tool_x).abs() * h.x
        + q.rotate(Vec3::Y).dot(tool_x).abs() * h.y
        + q.rotate(Vec3::Z).dot(tool_x).abs() * h.z)
}

impl DynamicsRule for GraspAttach {
    fn info() -> RuleInfo {
        RuleInfo {
            name: "grasp-attach".into(),
            description:
                "Attach when the gripper closes within 2 cm of an object; carry while closed; release on opening."
                    .into(),
        }
    }

    fn start(_cell: &Workcell, specs: &[ObjectSpec], _objects: &[ObjectState], _robot: &RobotState) -> Result<Self> {
        Ok(GraspAttach { specs: specs.to_vec() })
    }

    fn step(&mut self, robot: &RobotState, _dt: f64, states: &mut [ObjectState]) -> Result<Claims> {
        let holding = states.iter().any(|s| s.held);
        let tool_x = robot.tcp.x_axis();
        for (spec, s) in self.specs.iter().zip(states.iter_mut()) {
            if s.held {
                if !robot.gripper_closed {
                    s.held = false;
                }
                continue;
            }
            if !spec.movable || holding || !robot.gripper_closed {
                continue;
            }
            // The fingers must still be at least half the object's width apart: a gripper
            // that already closed on nothing cannot pick the object up.
            let width = width_along(spec, s, tool_x);
            if robot.gripper_opening + 1e-9 < 0.5 * width {
                continue;
            }
            if distance_to_object(&spec.shape, s, robot.tcp.position) < ATTACH_DISTANCE_M {
                s.held = true;
                s.grasp = robot.tcp.inverse() * s.pose;
            }
        }
        // Released objects are the engine's: gravity and support put them down.
        Ok(Claims::NONE)
    }
}

l2d2_sdk::export_dynamics!(GraspAttach);
