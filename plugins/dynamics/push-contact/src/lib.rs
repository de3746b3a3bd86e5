//! `push-contact`: the gripper's fingertips push objects standing on the table (bowls, cans,
//! blocks) when they touch them. The fingertip path between steps is swept in small
//! sub-steps, so even full-speed motion cannot tunnel through an object.

use l2d2_sdk::prelude::*;

/// The rule on one scene.
struct PushContact {
    cell: Workcell,
    specs: Vec<ObjectSpec>,
    previous: RobotState,
}

/// Radius of the circle a standing object occupies on the table, if it can be pushed.
fn push_radius(shape: &Shape) -> Option<f64> {
    match shape {
        Shape::Bowl(b) => Some(b.radius),
        Shape::Cylinder(c) => Some(c.radius),
        Shape::Box(s) => Some(s.x.max(s.y) * 0.5),
        Shape::Sphere(r) => Some(*r),
        Shape::Bin(_) | Shape::Spoon(_) => None,
    }
}

fn lerp_robot(a: &RobotState, b: &RobotState, t: f64) -> RobotState {
    RobotState {
        tcp: Pose::new(a.tcp.position.lerp(b.tcp.position, t), b.tcp.orientation),
        gripper_opening: a.gripper_opening + (b.gripper_opening - a.gripper_opening) * t,
        gripper_closed: b.gripper_closed,
    }
}

impl PushContact {
    /// Pushes objects out of one fingertip position; returns the changed mask.
    fn resolve(&self, states: &mut [ObjectState], robot: &RobotState) -> u64 {
        let g = &self.cell.gripper;
        let tip_radius = 0.5 * g.finger_width.max(g.finger_thickness);
        let tool_z = robot.tcp.z_axis();
        // Fingers reach from the tips back towards the palm.
        let reach_up = g.finger_length * (-tool_z.z).max(0.0);
        let mut changed = 0u64;
        for tip in fingertips(robot, g) {
            let (lo, hi) = (tip.z - tip_radius, tip.z + reach_up);
            for (i, (spec, s)) in self.specs.iter().zip(states.iter_mut()).enumerate() {
                if s.held || !spec.movable {
                    continue;
                }
                let Some(r) = push_radius(&spec.shape) else { continue };
                let h = half_extents(&spec.shape).z;
                let c = s.pose.position;
                if hi < c.z - h || lo > c.z + h {
                    continue;
                }
                let (dx, dy) = (c.x - tip.x, c.y - tip.y);
                let d = dx.hypot(dy);
                let min = r + tip_radius;
                if d >= min {
                    continue;
                }
                let (nx, ny) = if d > 1e-9 { (dx / d, dy / d) } else { (1.0, 0.0) };
                let mut x = tip.x + nx * min;
                let mut y = tip.y + ny * min;
                // Objects stay on the table.
                x = x.clamp(self.cell.table_min.x + r, self.cell.table_max.x - r);
                y = y.clamp(self.cell.table_min.y + r, self.cell.table_max.y - r);
                s.pose.position = Vec3::new(x, y, c.z);
                changed |= if i < 64 { 1 << i } else { u64::MAX };
            }
        }
        changed
    }

    /// Separates pushed objects from the others they now overlap.
    fn separate(&self, states: &mut [ObjectState], moved: u64) {
        for i in 0..states.len() {
            if moved & (1u64 << i.min(63)) == 0 || states[i].held {
                continue;
            }
            let Some(ri) = push_radius(&self.specs[i].shape) else { continue };
            for j in 0..states.len() {
                if i == j || states[j].held {
                    continue;
                }
                let Some(rj) = push_radius(&self.specs[j].shape) else { continue };
                let (a, b) = (states[i].pose.position, states[j].pose.position);
                let d = a.distance_xy(b);
                if d < ri + rj && d > 1e-9 {
                    let k = (ri + rj) / d;
                    states[i].pose.position = Vec3::new(b.x + (a.x - b.x) * k, b.y + (a.y - b.y) * k, a.z);
                }
            }
        }
    }
}

impl DynamicsRule for PushContact {
    fn info() -> RuleInfo {
        RuleInfo {
            name: "push-contact".into(),
            description: "Fingertips push table-top objects on contact, swept so fast motion cannot tunnel.".into(),
        }
    }

    fn start(cell: &Workcell, specs: &[ObjectSpec], _objects: &[ObjectState], robot: &RobotState) -> Result<Self> {
        Ok(PushContact { cell: *cell, specs: specs.to_vec(), previous: *robot })
    }

    fn step(&mut self, robot: &RobotState, _dt: f64, states: &mut [ObjectState]) -> Result<Claims> {
        let before = std::mem::replace(&mut self.previous, *robot);
        let mut changed = 0u64;
        let g = &self.cell.gripper;
        let tip_radius = 0.5 * g.finger_width.max(g.finger_thickness);
        let travel =
            before.tcp.position.distance(robot.tcp.position) + (before.gripper_opening - robot.gripper_opening).abs();
        let steps = ((travel / (0.3 * tip_radius)).ceil() as usize).clamp(1, 256);
        for k in 1..=steps {
            let r = lerp_robot(&before, robot, k as f64 / steps as f64);
            changed |= self.resolve(states, &r);
        }
        if changed != 0 {
            self.separate(states, changed);
        }
        // Pushed objects stay on the table: gravity and support keep them there.
        Ok(Claims::NONE)
    }
}

l2d2_sdk::export_dynamics!(PushContact);
