//! Gravity and support: objects that are not held fall until they rest on the table, on a
//! bin's floor or on its rim.

use nalgebra::Vector3;

use crate::spatial::Pose;
use crate::world::{ObjectSpec, ObjectState, Shape, Workcell};

/// Gravitational acceleration, m/s^2.
pub const GRAVITY: f64 = 9.81;
/// Where objects that fall off the table stop (the floor), below the table top, m.
pub const FLOOR_BELOW_TABLE_M: f64 = 0.75;

/// Half the height of an object's rotated bounding box along world z.
pub fn vertical_half_extent(shape: &Shape, pose: &Pose) -> f64 {
    let h = shape.half_extents();
    let r = pose.rotation;
    (r * Vector3::x()).z.abs() * h.x + (r * Vector3::y()).z.abs() * h.y + (r * Vector3::z()).z.abs() * h.z
}

/// The lowest point of an object at `pose`, world z (the spoon hangs from its scoop, so its
/// handle is not symmetric about the pose).
pub fn lowest_point(shape: &Shape, pose: &Pose) -> f64 {
    let c = pose.translation.vector;
    match *shape {
        Shape::Spoon { handle_length, handle_radius, scoop_radius } => {
            let end = pose * nalgebra::Point3::new(0.0, 0.0, scoop_radius + handle_length);
            (c.z - scoop_radius).min(end.z - handle_radius)
        }
        _ => c.z - vertical_half_extent(shape, pose),
    }
}

/// The height an object at (x, y) of footprint radius `r` comes to rest on (the surface z).
fn support_z(specs: &[ObjectSpec], states: &[ObjectState], me: usize, x: f64, y: f64, r: f64, cell: &Workcell) -> f64 {
    let on_table = x >= cell.table_min.x && x <= cell.table_max.x && y >= cell.table_min.y && y <= cell.table_max.y;
    let mut z = if on_table { cell.table_top_z } else { cell.table_top_z - FLOOR_BELOW_TABLE_M };
    for (k, (spec, s)) in specs.iter().zip(states).enumerate() {
        if k == me || s.held {
            continue;
        }
        if let Shape::Bin { size, wall } = spec.shape {
            let c = s.pose.translation.vector;
            let (hx, hy) = (size[0] * 0.5, size[1] * 0.5);
            let (dx, dy) = ((x - c.x).abs(), (y - c.y).abs());
            let bottom = c.z - size[2] * 0.5;
            if dx < hx - wall && dy < hy - wall {
                z = z.max(bottom + wall);
            } else if dx < hx + r && dy < hy + r {
                z = z.max(bottom + size[2]);
            }
        }
    }
    z
}

/// Lets every free object fall for `dt`; returns whether any moved.
pub fn settle(
    specs: &[ObjectSpec],
    states: &mut [ObjectState],
    fall_speed: &mut [f64],
    cell: &Workcell,
    dt: f64,
) -> bool {
    let mut moved = false;
    for i in 0..states.len() {
        if states[i].held || !specs[i].movable {
            fall_speed[i] = 0.0;
            continue;
        }
        let p = states[i].pose.translation.vector;
        let h = vertical_half_extent(&specs[i].shape, &states[i].pose);
        let r = {
            let e = specs[i].shape.half_extents();
            e.x.max(e.y) * 0.7
        };
        let rest = support_z(specs, states, i, p.x, p.y, r, cell) + h;
        if p.z > rest + 1e-6 {
            fall_speed[i] -= GRAVITY * dt;
            let z = (p.z + fall_speed[i] * dt).max(rest);
            if z <= rest {
                fall_speed[i] = 0.0;
            }
            states[i].pose.translation.vector.z = z;
            moved = true;
        } else if p.z < rest - 1e-6 && (rest - p.z) < 0.05 {
            // Slightly sunk (e.g. released at the surface): put it on top.
            states[i].pose.translation.vector.z = rest;
            fall_speed[i] = 0.0;
            moved = true;
        } else {
            fall_speed[i] = 0.0;
        }
    }
    moved
}
