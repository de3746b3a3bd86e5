//! `scoop`: a spoon held in the gripper moves with it; it collects the bowl's contents when its
//! scoop is inside the filled part of the bowl with its opening facing up, and spills them
//! when tipped over.

use std::cell::RefCell;

use l2d2_sdk::prelude::*;

/// Fill gained per second while scooping (a full spoon in a third of a second).
const COLLECT_PER_S: f64 = 3.0;
/// Fill lost per second while tipped over.
const SPILL_PER_S: f64 = 4.0;
/// The opening must face at least this far up (cosine to vertical) to collect.
const COLLECT_UP: f64 = 0.3;
/// Below this the contents pour out.
const SPILL_UP: f64 = -0.2;
/// One spoonful in bowl units (a full bowl holds many spoonfuls).
const SPOONFUL_OF_BOWL: f64 = 0.05;

struct Scoop;

struct Scene {
    specs: Vec<ObjectSpec>,
    states: RefCell<Vec<ObjectState>>,
}

impl DynamicsRule for Scoop {
    type Rule = Scene;

    fn info() -> RuleInfo {
        RuleInfo {
            name: "scoop".into(),
            description:
                "A held spoon collects a bowl's contents when it scoops through them facing up; it spills when tipped."
                    .into(),
        }
    }
}

/// Height of the contents' surface in a bowl (world z), from its fill.
fn contents_top(bowl: &BowlShape, state: &ObjectState) -> f64 {
    let floor = state.pose.position.z - bowl.height * 0.5 + bowl.wall;
    floor + 0.6 * (bowl.height - bowl.wall) * state.fill.clamp(0.0, 1.0)
}

impl RuleState for Scene {
    fn new(_cell: Workcell, specs: Vec<ObjectSpec>, states: Vec<ObjectState>, _robot: RobotState) -> Self {
        Scene { specs, states: RefCell::new(states) }
    }

    fn set_states(&self, states: Vec<ObjectState>) {
        *self.states.borrow_mut() = states;
    }

    fn step(&self, robot: RobotState, dt: f64) -> u64 {
        let mut states = self.states.borrow_mut();
        let mut changed = 0u64;
        // Held objects follow the gripper (the engine moves its copy the same way).
        for s in states.iter_mut().filter(|s| s.held) {
            s.pose = held_pose(&robot.tcp, &s.grasp);
        }
        let spoon = self.specs.iter().position(|o| matches!(o.shape, Shape::Spoon(_)));
        let bowl = self.specs.iter().position(|o| matches!(o.shape, Shape::Bowl(_)));
        let (Some(si), Some(bi)) = (spoon, bowl) else { return changed };
        let Shape::Bowl(bowl_shape) = self.specs[bi].shape else { return changed };
        let (centre, opening) = spoon_scoop(&states[si]);
        let inside = in_container(&self.specs[bi].shape, &states[bi], centre);
        let up = opening.z;
        let spoon_fill = states[si].fill;
        if inside && centre.z < contents_top(&bowl_shape, &states[bi]) + 0.005 && up > COLLECT_UP && spoon_fill < 1.0 {
            let gain = (COLLECT_PER_S * dt).min(1.0 - spoon_fill).min(states[bi].fill / SPOONFUL_OF_BOWL);
            states[si].fill += gain;
            states[bi].fill = (states[bi].fill - gain * SPOONFUL_OF_BOWL).max(0.0);
            changed |= (1 << si.min(63)) | (1 << bi.min(63));
        } else if spoon_fill > 0.0 && up < SPILL_UP {
            let loss = (SPILL_PER_S * dt).min(spoon_fill);
            states[si].fill -= loss;
            if inside {
                states[bi].fill = (states[bi].fill + loss * SPOONFUL_OF_BOWL).min(1.0);
            }
            changed |= (1 << si.min(63)) | (1 << bi.min(63));
        }
        changed
    }

    fn states(&self) -> Vec<ObjectState> {
        self.states.borrow().clone()
    }
}

l2d2_sdk::export_dynamics!(Scoop);
