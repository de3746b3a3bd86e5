//! Gravity and support: objects that are neither held nor claimed by a rule fall until they
//! rest on the highest surface under their footprint: the table (or the floor beside it), the
//! top face of a box or a cylinder, a bowl's or a bin's floor or rim. Released objects stack.
//!
//! Footprints are shapes in the table plane: discs for upright cylinders, bowls and spheres,
//! rectangles (turned with the object's yaw) for upright boxes and bins, and the bounding
//! rectangle of anything tipped. Nothing tips or slides: an object keeps its orientation.

use nalgebra::{Vector2, Vector3};

use l2d2_core::spatial::Pose;
use l2d2_core::world::{ObjectSpec, ObjectState, Shape, Workcell};

/// Gravitational acceleration, m/s^2.
pub const GRAVITY: f64 = 9.81;
/// Where objects that fall off the table stop (the floor), below the table top, m.
pub const FLOOR_BELOW_TABLE_M: f64 = 0.75;
/// Footprints must overlap by this much for one object to rest on another, m (edges that
/// merely graze do not hold an object up).
pub const MIN_OVERLAP_M: f64 = 0.005;
/// A surface counts as under an object when it is at most this far above the object's lowest
/// point, m; higher surfaces are beside it. Also how far a slightly sunk object is lifted out.
pub const SUPPORT_REACH_M: f64 = 0.03;
/// How far from vertical (cosine) an object's z axis may be to count as upright.
const UPRIGHT_COS: f64 = 0.999;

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

/// A region of the table plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Footprint {
    /// A disc.
    Disc {
        /// Centre.
        centre: Vector2<f64>,
        /// Radius.
        radius: f64,
    },
    /// A rectangle turned by `yaw` about its centre.
    Rect {
        /// Centre.
        centre: Vector2<f64>,
        /// Half edge lengths along its own axes.
        half: Vector2<f64>,
        /// Rotation about world z, rad.
        yaw: f64,
    },
}

impl Footprint {
    /// The footprint of `shape` at `pose`, shrunk on every side by `inset` (a wall).
    pub fn of(shape: &Shape, pose: &Pose, inset: f64) -> Self {
        let c = pose.translation.vector;
        let centre = Vector2::new(c.x, c.y);
        let r = pose.rotation;
        let upright = (r * Vector3::z()).z.abs() > UPRIGHT_COS;
        let h = shape.half_extents();
        match shape {
            Shape::Cylinder { .. } | Shape::Bowl { .. } if upright => Footprint::Disc { centre, radius: h.x - inset },
            Shape::Sphere { radius } => Footprint::Disc { centre, radius: radius - inset },
            Shape::Box { .. } | Shape::Bin { .. } if upright => {
                let x = r * Vector3::x();
                Footprint::Rect { centre, half: Vector2::new(h.x - inset, h.y - inset), yaw: x.y.atan2(x.x) }
            }
            _ => {
                // Tipped: the bounding rectangle of the rotated box.
                let (ax, ay, az) = (r * Vector3::x(), r * Vector3::y(), r * Vector3::z());
                let hx = ax.x.abs() * h.x + ay.x.abs() * h.y + az.x.abs() * h.z;
                let hy = ax.y.abs() * h.x + ay.y.abs() * h.y + az.y.abs() * h.z;
                Footprint::Rect { centre, half: Vector2::new(hx - inset, hy - inset), yaw: 0.0 }
            }
        }
    }

    /// Whether a point of the plane lies inside.
    pub fn contains(&self, p: Vector2<f64>) -> bool {
        match *self {
            Footprint::Disc { centre, radius } => (p - centre).norm() <= radius,
            Footprint::Rect { centre, half, yaw } => {
                let l = rotate(p - centre, -yaw);
                l.x.abs() <= half.x && l.y.abs() <= half.y
            }
        }
    }

    /// How deep two footprints overlap, m (negative: the gap between them).
    pub fn overlap(&self, other: &Footprint) -> f64 {
        use Footprint::{Disc, Rect};
        match (*self, *other) {
            (Disc { centre: a, radius: ra }, Disc { centre: b, radius: rb }) => ra + rb - (a - b).norm(),
            (Disc { centre, radius }, r @ Rect { .. }) | (r @ Rect { .. }, Disc { centre, radius }) => {
                radius - r.signed_distance(centre)
            }
            (Rect { .. }, Rect { .. }) => self.rect_overlap(other),
        }
    }

    /// Signed distance from a point to a rectangle (negative inside).
    fn signed_distance(&self, p: Vector2<f64>) -> f64 {
        let Footprint::Rect { centre, half, yaw } = *self else { return 0.0 };
        let l = rotate(p - centre, -yaw);
        let q = Vector2::new(l.x.abs() - half.x, l.y.abs() - half.y);
        Vector2::new(q.x.max(0.0), q.y.max(0.0)).norm() + q.x.max(q.y).min(0.0)
    }

    /// Overlap of two rectangles along the separating axis that separates them most.
    fn rect_overlap(&self, other: &Footprint) -> f64 {
        let (Footprint::Rect { centre: ca, half: ha, yaw: ya }, Footprint::Rect { centre: cb, half: hb, yaw: yb }) =
            (*self, *other)
        else {
            return 0.0;
        };
        let axes = |yaw: f64| [Vector2::new(yaw.cos(), yaw.sin()), Vector2::new(-yaw.sin(), yaw.cos())];
        let (a, b) = (axes(ya), axes(yb));
        let d = cb - ca;
        a.iter()
            .chain(b.iter())
            .map(|n| {
                let ra = ha.x * a[0].dot(n).abs() + ha.y * a[1].dot(n).abs();
                let rb = hb.x * b[0].dot(n).abs() + hb.y * b[1].dot(n).abs();
                ra + rb - d.dot(n).abs()
            })
            .fold(f64::INFINITY, f64::min)
    }
}

fn rotate(v: Vector2<f64>, angle: f64) -> Vector2<f64> {
    let (s, c) = angle.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// A horizontal surface another object can rest on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// Height, world z.
    pub z: f64,
    /// Where it is.
    pub area: Footprint,
    /// A container's floor holds what has its centre over it; a top face or a rim holds what
    /// overlaps it.
    pub holds_by_centre: bool,
}

/// The surfaces an object offers at `pose` (at most two; a container's floor first): the top of
/// a box or a cylinder; a bowl's or bin's floor and rim (only upright ones hold anything
/// inside); nothing for spheres and spoons. An array, not a `Vec`: this runs for every pair of
/// objects every simulation step.
pub fn surfaces(shape: &Shape, pose: &Pose) -> [Option<Surface>; 2] {
    let c = pose.translation.vector;
    let half = vertical_half_extent(shape, pose);
    let upright = (pose.rotation * Vector3::z()).z > UPRIGHT_COS;
    let face = Surface { z: c.z + half, area: Footprint::of(shape, pose, 0.0), holds_by_centre: false };
    match *shape {
        Shape::Box { .. } | Shape::Cylinder { .. } => [Some(face), None],
        Shape::Bowl { wall, .. } | Shape::Bin { wall, .. } if upright => {
            let floor = Surface { z: c.z - half + wall, area: Footprint::of(shape, pose, wall), holds_by_centre: true };
            [Some(floor), Some(face)]
        }
        Shape::Bowl { .. } | Shape::Bin { .. } => [Some(face), None],
        Shape::Sphere { .. } | Shape::Spoon { .. } => [None, None],
    }
}

/// The height of the surface object `me` comes to rest on, from where it is now.
pub fn support_z(specs: &[ObjectSpec], states: &[ObjectState], me: usize, cell: &Workcell) -> f64 {
    let pose = &states[me].pose;
    let p = pose.translation.vector;
    let centre = Vector2::new(p.x, p.y);
    let on_table =
        p.x >= cell.table_min.x && p.x <= cell.table_max.x && p.y >= cell.table_min.y && p.y <= cell.table_max.y;
    let mut z = if on_table { cell.table_top_z } else { cell.table_top_z - FLOOR_BELOW_TABLE_M };
    let mine = Footprint::of(&specs[me].shape, pose, 0.0);
    let bottom = lowest_point(&specs[me].shape, pose);
    for (k, (spec, s)) in specs.iter().zip(states).enumerate() {
        if k == me || s.held {
            continue;
        }
        // A container's floor holds what is over it; its rim only what is not.
        let mut inside = false;
        for surface in surfaces(&spec.shape, &s.pose).into_iter().flatten() {
            if surface.z > bottom + SUPPORT_REACH_M {
                continue;
            }
            let under = if surface.holds_by_centre {
                inside = surface.area.contains(centre);
                inside
            } else {
                !inside && surface.area.overlap(&mine) >= MIN_OVERLAP_M
            };
            if under {
                z = z.max(surface.z);
            }
        }
    }
    z
}

/// Lets every object that is movable and neither held nor in `claimed` (bit i: object i) fall
/// for `dt`; returns whether any moved.
pub fn settle(
    specs: &[ObjectSpec],
    states: &mut [ObjectState],
    fall_speed: &mut [f64],
    claimed: u64,
    cell: &Workcell,
    dt: f64,
) -> bool {
    let mut moved = false;
    for i in 0..states.len() {
        let is_claimed = i < 64 && claimed & (1u64 << i) != 0;
        if states[i].held || !specs[i].movable || is_claimed {
            fall_speed[i] = 0.0;
            continue;
        }
        let z = states[i].pose.translation.vector.z;
        // How far the pose sits above the object's lowest point.
        let offset = z - lowest_point(&specs[i].shape, &states[i].pose);
        let rest = support_z(specs, states, i, cell) + offset;
        if z > rest + 1e-6 {
            fall_speed[i] -= GRAVITY * dt;
            let next = (z + fall_speed[i] * dt).max(rest);
            if next <= rest {
                fall_speed[i] = 0.0;
            }
            states[i].pose.translation.vector.z = next;
            moved = true;
        } else if z < rest - 1e-6 && (rest - z) <= SUPPORT_REACH_M {
            // Slightly sunk (released at the surface): put it on top.
            states[i].pose.translation.vector.z = rest;
            fall_speed[i] = 0.0;
            moved = true;
        } else {
            fall_speed[i] = 0.0;
        }
    }
    moved
}

#[cfg(test)]
mod tests;
