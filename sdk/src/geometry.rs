//! Geometry helpers for rules and scorers: extents of shapes, signed distances, where the
//! fingertips and the spoon's scoop are.

use crate::types::{GripperSpec, ObjectState, Pose, RobotState, Shape, Vec3};

/// Half the edge lengths of a shape's bounding box, in the object frame.
pub fn half_extents(shape: &Shape) -> Vec3 {
    match shape {
        Shape::Box(s) => *s * 0.5,
        Shape::Cylinder(c) => Vec3::new(c.radius, c.radius, c.height * 0.5),
        Shape::Bowl(b) => Vec3::new(b.radius, b.radius, b.height * 0.5),
        Shape::Bin(b) => b.size * 0.5,
        Shape::Spoon(s) => Vec3::new(s.scoop_radius, s.scoop_radius, s.scoop_radius + s.handle_length * 0.5),
        Shape::Sphere(r) => Vec3::new(*r, *r, *r),
    }
}

/// Radius of the circle that bounds the shape's footprint on the table.
pub fn footprint_radius(shape: &Shape) -> f64 {
    let h = half_extents(shape);
    match shape {
        Shape::Cylinder(_) | Shape::Bowl(_) | Shape::Sphere(_) => h.x,
        _ => h.x.hypot(h.y),
    }
}

/// Signed distance from a point to a box of half extents `h` centred at the origin.
pub fn box_sdf(p: Vec3, h: Vec3) -> f64 {
    let q = Vec3::new(p.x.abs() - h.x, p.y.abs() - h.y, p.z.abs() - h.z);
    let outside = Vec3::new(q.x.max(0.0), q.y.max(0.0), q.z.max(0.0)).norm();
    outside + q.x.max(q.y).max(q.z).min(0.0)
}

/// Signed distance from a point to a z-axis cylinder centred at the origin.
pub fn cylinder_sdf(p: Vec3, radius: f64, half_height: f64) -> f64 {
    let dr = p.x.hypot(p.y) - radius;
    let dz = p.z.abs() - half_height;
    let outside = dr.max(0.0).hypot(dz.max(0.0));
    outside + dr.max(dz).min(0.0)
}

/// Signed distance from a world point to an object's solid (bowls and bins count as their
/// outer hull; use [`in_container`] for their inside).
pub fn distance_to_object(shape: &Shape, state: &ObjectState, p: Vec3) -> f64 {
    let local = state.pose.inverse_transform_point(p);
    match shape {
        Shape::Box(s) => box_sdf(local, *s * 0.5),
        Shape::Bin(b) => box_sdf(local, b.size * 0.5),
        Shape::Cylinder(c) => cylinder_sdf(local, c.radius, c.height * 0.5),
        Shape::Bowl(b) => cylinder_sdf(local, b.radius, b.height * 0.5),
        Shape::Sphere(r) => local.norm() - r,
        Shape::Spoon(s) => local.norm() - s.scoop_radius,
    }
}

/// Whether a world point is inside the open interior of a bowl or bin (below its rim,
/// inside its walls, above its bottom).
pub fn in_container(shape: &Shape, state: &ObjectState, p: Vec3) -> bool {
    let l = state.pose.inverse_transform_point(p);
    match shape {
        Shape::Bowl(b) => l.x.hypot(l.y) < b.radius - b.wall && l.z > -b.height * 0.5 + b.wall && l.z < b.height * 0.5,
        Shape::Bin(b) => {
            let h = b.size * 0.5;
            l.x.abs() < h.x - b.wall && l.y.abs() < h.y - b.wall && l.z > -h.z + b.wall && l.z < h.z
        }
        _ => false,
    }
}

/// The two fingertip centres of the gripper (tool x is the closing direction).
pub fn fingertips(robot: &RobotState, gripper: &GripperSpec) -> [Vec3; 2] {
    let half = robot.gripper_opening * 0.5 + gripper.finger_thickness * 0.5;
    let x = robot.tcp.x_axis();
    [robot.tcp.position + x * half, robot.tcp.position - x * half]
}

/// The centre of a spoon's scoop and the direction its opening faces, in the world.
pub fn spoon_scoop(state: &ObjectState) -> (Vec3, Vec3) {
    (state.pose.position, state.pose.x_axis())
}

/// An object's pose while held: the TCP pose composed with the grasp offset.
pub fn held_pose(tcp: &Pose, grasp: &Pose) -> Pose {
    *tcp * *grasp
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_distances() {
        let h = Vec3::new(0.5, 0.5, 0.5);
        assert!((box_sdf(Vec3::new(1.0, 0.0, 0.0), h) - 0.5).abs() < 1e-12);
        assert!((box_sdf(Vec3::ZERO, h) + 0.5).abs() < 1e-12);
        assert!((cylinder_sdf(Vec3::new(0.0, 2.0, 0.0), 1.0, 1.0) - 1.0).abs() < 1e-12);
        assert!((cylinder_sdf(Vec3::new(0.0, 0.0, 3.0), 1.0, 1.0) - 2.0).abs() < 1e-12);
    }
}
