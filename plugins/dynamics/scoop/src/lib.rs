//! `scoop`: a spoon held in the gripper moves with it; it collects the bowl's contents when its
//! scoop is inside the filled part of the bowl with its opening facing up, and spills them
//! when tipped over.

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

/// The rule on one scene: which objects are the spoon and the bowl.
struct Scoop {
    spoon: Option<usize>,
    bowl: Option<(usize, BowlShape)>,
}

/// Height of the contents' surface in a bowl (world z), from its fill.
fn contents_top(bowl: &BowlShape, state: &ObjectState) -> f64 {
    let floor = state.pose.position.z - bowl.height * 0.5 + bowl.wall;
    floor + 0.6 * (bowl.height - bowl.wall) * state.fill.clamp(0.0, 1.0)
}

impl DynamicsRule for Scoop {
    fn info() -> RuleInfo {
        RuleInfo {
            name: "scoop".into(),
            description:
                "A held spoon collects a bowl's contents when it scoops through them facing up; it spills when tipped."
                    .into(),
        }
    }

    fn start(_cell: &Workcell, specs: &[ObjectSpec], _objects: &[ObjectState], _robot: &RobotState) -> Result<Self> {
        let spoon = specs.iter().position(|o| matches!(o.shape, Shape::Spoon(_)));
        let bowl = specs.iter().enumerate().find_map(|(i, o)| match o.shape {
            Shape::Bowl(b) => Some((i, b)),
            _ => None,
        });
        Ok(Scoop { spoon, bowl })
    }

    fn step(&mut self, _robot: &RobotState, dt: f64, states: &mut [ObjectState]) -> Result<Claims> {
        // A scene without a spoon or a bowl has nothing to scoop.
        let (Some(si), Some((bi, bowl))) = (self.spoon, self.bowl) else { return Ok(Claims::NONE) };
        let bowl_spec = Shape::Bowl(bowl);
        let (centre, opening) = spoon_scoop(&states[si]);
        let inside = in_container(&bowl_spec, &states[bi], centre);
        let up = opening.z;
        let spoon_fill = states[si].fill;
        if inside && centre.z < contents_top(&bowl, &states[bi]) + 0.005 && up > COLLECT_UP && spoon_fill < 1.0 {
            let gain = (COLLECT_PER_S * dt).min(1.0 - spoon_fill).min(states[bi].fill / SPOONFUL_OF_BOWL);
            states[si].fill += gain;
            states[bi].fill = (states[bi].fill - gain * SPOONFUL_OF_BOWL).max(0.0);
        } else if spoon_fill > 0.0 && up < SPILL_UP {
            let loss = (SPILL_PER_S * dt).min(spoon_fill);
            states[si].fill -= loss;
            if inside {
                states[bi].fill = (states[bi].fill + loss * SPOONFUL_OF_BOWL).min(1.0);
            }
        }
        Ok(Claims::NONE)
    }
}

l2d2_sdk::export_dynamics!(Scoop);
