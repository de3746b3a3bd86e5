//! `grasp-attach`: the paper's object-dynamics rule. When the gripper closes within 2 cm of a
//! movable object, the object attaches and moves rigidly with the gripper; when the gripper
//! opens, it is released (the engine then lets it fall).

use std::cell::RefCell;

use l2d2_sdk::prelude::*;

/// How close (signed distance from the TCP to the object's surface) the gripper must close.
const ATTACH_DISTANCE_M: f64 = 0.02;

struct GraspAttach;

struct Scene {
    specs: Vec<ObjectSpec>,
    states: RefCell<Vec<ObjectState>>,
}

impl DynamicsRule for GraspAttach {
    type Rule = Scene;

    fn info() -> RuleInfo {
        RuleInfo {
            name: "grasp-attach".into(),
            description:
                "Attach when the gripper closes within 2 cm of an object; carry while closed; release on opening."
                    .into(),
        }
    }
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

impl RuleState for Scene {
    fn new(_cell: Workcell, specs: Vec<ObjectSpec>, states: Vec<ObjectState>, _robot: RobotState) -> Self {
        Scene { specs, states: RefCell::new(states) }
    }

    fn set_states(&self, states: Vec<ObjectState>) {
        *self.states.borrow_mut() = states;
    }

    fn step(&self, robot: RobotState, _dt: f64) -> u64 {
        let mut states = self.states.borrow_mut();
        let mut changed = 0u64;
        let holding = states.iter().any(|s| s.held);
        let tool_x = robot.tcp.x_axis();
        for (i, (spec, s)) in self.specs.iter().zip(states.iter_mut()).enumerate() {
            let bit = if i < 64 { 1u64 << i } else { u64::MAX };
            if s.held {
                s.pose = held_pose(&robot.tcp, &s.grasp);
                // Following the gripper is the engine's job; only a release is news.
                if !robot.gripper_closed {
                    s.held = false;
                    changed |= bit;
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
                changed |= bit;
            }
        }
        changed
    }

    fn states(&self) -> Vec<ObjectState> {
        self.states.borrow().clone()
    }
}

l2d2_sdk::export_dynamics!(GraspAttach);
