//! Contact geometry with parry3d: the gripper's fingers and palm, the held objects, the arm's
//! links, the table and every object. parry3d works in f32 with glam types; this module is the
//! one place that converts.

use parry3d::glamx::{Quat, Vec3};
use parry3d::math::Pose as PPose;
use parry3d::query;
use parry3d::shape::{Ball, Capsule, Cuboid, Cylinder, SharedShape};

use l2d2_core::robot::{LinkShape, Robot};
use l2d2_core::scene::{GripperGeometry, Scene};
use l2d2_core::spatial::Pose;
use l2d2_core::world::{ObjectSpec, ObjectState, Shape};

/// An engine pose as a parry pose.
pub fn to_parry(p: &Pose) -> PPose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    PPose::from_parts(
        Vec3::new(t.x as f32, t.y as f32, t.z as f32),
        Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32),
    )
}

fn local(p: PPose, q: PPose) -> PPose {
    p * q
}

/// A URDF-style cylinder along z as a parry shape (parry's cylinders run along y).
fn z_cylinder(radius: f64, length: f64) -> (PPose, SharedShape) {
    (
        PPose::from_rotation(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)),
        SharedShape::new(Cylinder::new(length as f32 * 0.5, radius as f32)),
    )
}

/// The parry shape of a link solid, with its local offset.
fn link_shape(shape: &LinkShape) -> (PPose, SharedShape) {
    match *shape {
        LinkShape::Box { size } => (
            PPose::IDENTITY,
            SharedShape::new(Cuboid::new(Vec3::new(size[0] as f32, size[1] as f32, size[2] as f32) * 0.5)),
        ),
        LinkShape::Cylinder { radius, length } => z_cylinder(radius, length),
        LinkShape::Sphere { radius } => (PPose::IDENTITY, SharedShape::new(Ball::new(radius as f32))),
        LinkShape::Capsule { radius, length } => {
            (PPose::IDENTITY, SharedShape::new(Capsule::new_z(length as f32 * 0.5, radius as f32)))
        }
    }
}

/// The solids an object is made of, in its frame (bowls and bins as walls and a bottom, so
/// the inside is free space).
pub fn object_parts(shape: &Shape) -> Vec<(PPose, SharedShape)> {
    match *shape {
        Shape::Box { size } => vec![(
            PPose::IDENTITY,
            SharedShape::cuboid(size[0] as f32 * 0.5, size[1] as f32 * 0.5, size[2] as f32 * 0.5),
        )],
        Shape::Cylinder { radius, height } => vec![z_cylinder(radius, height)],
        Shape::Sphere { radius } => vec![(PPose::IDENTITY, SharedShape::ball(radius as f32))],
        Shape::Bowl { radius, height, wall } => {
            let mut parts = vec![(
                PPose::from_translation(Vec3::new(0.0, 0.0, (-height * 0.5 + wall * 0.5) as f32)),
                z_cylinder(radius, wall).1,
            )];
            // The wall as 16 thin boxes around the rim.
            let n = 16;
            for k in 0..n {
                let a = k as f32 / n as f32 * std::f32::consts::TAU;
                let r = (radius - wall * 0.5) as f32;
                let seg = (2.0 * std::f32::consts::PI * radius as f32 / n as f32) * 0.55;
                let pose = PPose::from_parts(Vec3::new(r * a.cos(), r * a.sin(), 0.0), Quat::from_rotation_z(a));
                parts.push((pose, SharedShape::cuboid(wall as f32 * 0.5, seg, height as f32 * 0.5)));
            }
            parts
        }
        Shape::Bin { size, wall } => {
            let (hx, hy, hz, w) = (size[0] as f32 * 0.5, size[1] as f32 * 0.5, size[2] as f32 * 0.5, wall as f32);
            vec![
                (PPose::from_translation(Vec3::new(0.0, 0.0, -hz + w * 0.5)), SharedShape::cuboid(hx, hy, w * 0.5)),
                (PPose::from_translation(Vec3::new(hx - w * 0.5, 0.0, 0.0)), SharedShape::cuboid(w * 0.5, hy, hz)),
                (PPose::from_translation(Vec3::new(-hx + w * 0.5, 0.0, 0.0)), SharedShape::cuboid(w * 0.5, hy, hz)),
                (PPose::from_translation(Vec3::new(0.0, hy - w * 0.5, 0.0)), SharedShape::cuboid(hx, w * 0.5, hz)),
                (PPose::from_translation(Vec3::new(0.0, -hy + w * 0.5, 0.0)), SharedShape::cuboid(hx, w * 0.5, hz)),
            ]
        }
        Shape::Spoon { handle_length, handle_radius, scoop_radius } => vec![
            (PPose::IDENTITY, SharedShape::ball(scoop_radius as f32)),
            (
                PPose::from_translation(Vec3::new(0.0, 0.0, (scoop_radius + handle_length * 0.5) as f32)),
                SharedShape::capsule_z(handle_length as f32 * 0.5, handle_radius as f32),
            ),
        ],
    }
}

/// The gripper's solids in the TCP frame for a finger opening: two fingers (tool x is the
/// closing direction) and the palm behind them.
pub fn gripper_parts(g: &GripperGeometry, opening: f64) -> [(PPose, Cuboid); 3] {
    let (t, w, l) = (g.finger_thickness_m as f32, g.finger_width_m as f32, g.finger_length_m as f32);
    let x = opening as f32 * 0.5 + t * 0.5;
    let finger = Cuboid::new(Vec3::new(t * 0.5, w * 0.5, l * 0.5));
    let p = g.palm_size_m;
    [
        (PPose::from_translation(Vec3::new(x, 0.0, -l * 0.5)), finger),
        (PPose::from_translation(Vec3::new(-x, 0.0, -l * 0.5)), finger),
        (
            PPose::from_translation(Vec3::new(0.0, 0.0, -l - p[2] as f32 * 0.5)),
            Cuboid::new(Vec3::new(p[0] as f32 * 0.5, p[1] as f32 * 0.5, p[2] as f32 * 0.5)),
        ),
    ]
}

/// Every collision solid of the workcell that does not move with the objects.
#[derive(Clone)]
pub struct CollisionWorld {
    table_pose: PPose,
    table: Cuboid,
    gripper: GripperGeometry,
    links: Vec<(usize, Vec<(PPose, SharedShape)>)>,
}

/// A contact found by [`CollisionWorld::contacts`].
#[derive(Debug, Clone, PartialEq)]
pub struct ContactReport {
    /// What touches.
    pub a: String,
    /// What it touches.
    pub b: String,
    /// Penetration depth (positive), m.
    pub depth: f64,
}

impl CollisionWorld {
    /// The solids of a scene.
    pub fn new(scene: &Scene) -> Self {
        let h = scene.table_size * 0.5;
        let links = scene
            .robot
            .model
            .shaped_links()
            .map(|(i, l)| {
                (
                    i,
                    l.shapes
                        .iter()
                        .map(|(p, s)| {
                            let (off, shape) = link_shape(s);
                            (local(to_parry(p), off), shape)
                        })
                        .collect(),
                )
            })
            .collect();
        Self {
            table_pose: to_parry(&scene.table_pose),
            table: Cuboid::new(Vec3::new(h.x as f32, h.y as f32, h.z as f32)),
            gripper: scene.gripper,
            links,
        }
    }

    /// How far the gripper (and anything it holds) reaches into the table, m (0 when clear).
    pub fn gripper_table_depth(&self, tcp: &Pose, opening: f64, specs: &[ObjectSpec], states: &[ObjectState]) -> f64 {
        let tcp_p = to_parry(tcp);
        let mut depth = 0.0f64;
        for (off, cub) in gripper_parts(&self.gripper, opening) {
            if let Ok(Some(c)) = query::contact(&(tcp_p * off), &cub, &self.table_pose, &self.table, 0.0) {
                depth = depth.max(-f64::from(c.dist));
            }
        }
        for (spec, state) in specs.iter().zip(states).filter(|(_, o)| o.held) {
            let op = to_parry(&state.pose);
            for (off, shape) in object_parts(&spec.shape) {
                if let Ok(Some(c)) = query::contact(&(op * off), shape.as_ref(), &self.table_pose, &self.table, 0.0) {
                    depth = depth.max(-f64::from(c.dist));
                }
            }
        }
        depth
    }

    /// Contacts of the arm's links with the table and the objects, and of objects with each
    /// other (for diagnostics and tests; not run every step).
    pub fn contacts(
        &self,
        robot: &Robot,
        q: &[f64],
        specs: &[ObjectSpec],
        states: &[ObjectState],
    ) -> Vec<ContactReport> {
        let poses = robot.model.fk_all_links(q);
        let mut out = Vec::new();
        let objects: Vec<Vec<(PPose, SharedShape)>> = specs
            .iter()
            .zip(states)
            .map(|(s, st)| object_parts(&s.shape).into_iter().map(|(o, sh)| (to_parry(&st.pose) * o, sh)).collect())
            .collect();
        for (li, shapes) in &self.links {
            let lp = to_parry(&poses[*li]);
            let lname = &robot.model.links[*li].name;
            // The base stands on the table by design.
            let skip_table = lname == "base_link";
            for (off, shape) in shapes {
                let pose = lp * *off;
                if !skip_table
                    && let Ok(Some(c)) = query::contact(&pose, shape.as_ref(), &self.table_pose, &self.table, 0.0)
                {
                    out.push(ContactReport { a: lname.clone(), b: "table".into(), depth: -f64::from(c.dist) });
                }
                for (k, parts) in objects.iter().enumerate() {
                    for (op, osh) in parts {
                        if let Ok(Some(c)) = query::contact(&pose, shape.as_ref(), op, osh.as_ref(), 0.0) {
                            out.push(ContactReport {
                                a: lname.clone(),
                                b: specs[k].name.clone(),
                                depth: -f64::from(c.dist),
                            });
                        }
                    }
                }
            }
        }
        out
    }
}
