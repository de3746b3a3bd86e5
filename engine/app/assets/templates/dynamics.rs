//! A complete l2d2 dynamics rule in one file: a magnet. While the gripper is open and its
//! tool centre point is within 3 cm above a movable object, the magnet holds the object 2 cm
//! under the TCP and claims it, so gravity leaves it there; anything else is left to the
//! engine. Change `step` to make your own rule.

use l2d2_sdk::prelude::*;

/// How close above an object the TCP must be to pick it up, m.
const REACH_M: f64 = 0.03;

/// The rule on one scene: what each object is.
struct Magnet {
    specs: Vec<ObjectSpec>,
}

impl DynamicsRule for Magnet {
    fn info() -> RuleInfo {
        RuleInfo { name: "__NAME__".into(), description: "An open gripper holds objects just under it like a magnet.".into() }
    }

    fn start(_cell: &Workcell, specs: &[ObjectSpec], _objects: &[ObjectState], _robot: &RobotState) -> Result<Self> {
        Ok(Magnet { specs: specs.to_vec() })
    }

    fn step(&mut self, robot: &RobotState, _dt: f64, objects: &mut [ObjectState]) -> Result<Claims> {
        let mut claims = Claims::NONE;
        if robot.gripper_closed {
            return Ok(claims);
        }
        let tcp = robot.tcp.position;
        for (i, (spec, o)) in self.specs.iter().zip(objects.iter_mut()).enumerate() {
            let below = tcp.z - o.pose.position.z;
            if spec.movable && !o.held && o.pose.position.distance_xy(tcp) < REACH_M && (0.0..REACH_M).contains(&below) {
                o.pose.position = tcp - Vec3::new(0.0, 0.0, 0.02);
                claims.claim(i);
            }
        }
        Ok(claims)
    }
}

l2d2_sdk::export_dynamics!(Magnet);
