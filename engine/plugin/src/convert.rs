//! Conversions between the engine's types and the WIT records, with the checks that turn a
//! plugin's malformed output into a `bad_output` error instead of a NaN in the simulation.

use nalgebra::{Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

use super::bindings::wit;
use l2d2_core::camera::Pixel;
use l2d2_core::spatial::Pose;
use l2d2_core::world::{
    GripperAction, Keyframe, ObjectSpec, ObjectState, RobotState, SegmentScore, Shape, TaskInfo, Workcell,
};

/// What is wrong with an output value (the adapter adds plugin and call).
pub type Invalid = String;

pub fn vec3(v: &Vector3<f64>) -> wit::Vec3 {
    wit::Vec3 { x: v.x, y: v.y, z: v.z }
}

pub fn point3(p: &Point3<f64>) -> wit::Vec3 {
    wit::Vec3 { x: p.x, y: p.y, z: p.z }
}

pub fn from_vec3(v: &wit::Vec3, what: &str) -> Result<Vector3<f64>, Invalid> {
    if v.x.is_finite() && v.y.is_finite() && v.z.is_finite() {
        Ok(Vector3::new(v.x, v.y, v.z))
    } else {
        Err(format!("{what} is not finite: ({}, {}, {})", v.x, v.y, v.z))
    }
}

pub fn pose(p: &Pose) -> wit::Pose {
    let q = p.rotation.quaternion();
    wit::Pose { position: vec3(&p.translation.vector), orientation: wit::Quat { x: q.i, y: q.j, z: q.k, w: q.w } }
}

/// The farthest a position a plugin returns may lie from the robot's base along any axis, m:
/// a workcell is metres across, and a finite but absurd number (1e300) would turn into NaN in
/// the next plugin's arithmetic and be blamed on it.
pub const MAX_POSITION_M: f64 = 1000.0;

pub fn from_pose(p: &wit::Pose, what: &str) -> Result<Pose, Invalid> {
    let t = from_vec3(&p.position, &format!("{what}.position"))?;
    if t.iter().any(|c| c.abs() > MAX_POSITION_M) {
        return Err(format!(
            "{what}.position ({}, {}, {}) is more than {MAX_POSITION_M} m from the robot's base",
            t.x, t.y, t.z
        ));
    }
    let q = &p.orientation;
    let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if !n.is_finite() {
        return Err(format!("{what}.orientation is not finite: ({}, {}, {}, {})", q.x, q.y, q.z, q.w));
    }
    if (n - 1.0).abs() > 1e-3 {
        return Err(format!("{what}.orientation is not a unit quaternion (norm {n:.6})"));
    }
    Ok(Pose::from_parts(Translation3::from(t), UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z))))
}

pub fn robot_state(r: &RobotState) -> wit::RobotState {
    wit::RobotState { tcp: pose(&r.tcp), gripper_opening: r.gripper_opening, gripper_closed: r.gripper_closed }
}

pub fn from_robot_state(r: &wit::RobotState, what: &str) -> Result<RobotState, Invalid> {
    if !r.gripper_opening.is_finite() || r.gripper_opening < 0.0 {
        return Err(format!("{what}.gripper-opening must be finite and non-negative, found {}", r.gripper_opening));
    }
    Ok(RobotState {
        tcp: from_pose(&r.tcp, &format!("{what}.tcp"))?,
        gripper_opening: r.gripper_opening,
        gripper_closed: r.gripper_closed,
    })
}

pub fn shape(s: &Shape) -> wit::Shape {
    match *s {
        Shape::Box { size } => wit::Shape::Box(vec3(&Vector3::from(size))),
        Shape::Cylinder { radius, height } => wit::Shape::Cylinder(wit::CylinderShape { radius, height }),
        Shape::Bowl { radius, height, wall } => wit::Shape::Bowl(wit::BowlShape { radius, height, wall }),
        Shape::Bin { size, wall } => wit::Shape::Bin(wit::BinShape { size: vec3(&Vector3::from(size)), wall }),
        Shape::Spoon { handle_length, handle_radius, scoop_radius } => {
            wit::Shape::Spoon(wit::SpoonShape { handle_length, handle_radius, scoop_radius })
        }
        Shape::Sphere { radius } => wit::Shape::Sphere(radius),
    }
}

pub fn from_shape(s: &wit::Shape, what: &str) -> Result<Shape, Invalid> {
    let v = |v: &wit::Vec3| [v.x, v.y, v.z];
    let out = match s {
        wit::Shape::Box(size) => Shape::Box { size: v(size) },
        wit::Shape::Cylinder(c) => Shape::Cylinder { radius: c.radius, height: c.height },
        wit::Shape::Bowl(b) => Shape::Bowl { radius: b.radius, height: b.height, wall: b.wall },
        wit::Shape::Bin(b) => Shape::Bin { size: v(&b.size), wall: b.wall },
        wit::Shape::Spoon(sp) => Shape::Spoon {
            handle_length: sp.handle_length,
            handle_radius: sp.handle_radius,
            scoop_radius: sp.scoop_radius,
        },
        wit::Shape::Sphere(r) => Shape::Sphere { radius: *r },
    };
    if out.is_valid() { Ok(out) } else { Err(format!("{what} has a non-positive or inconsistent dimension: {out:?}")) }
}

pub fn object_spec(o: &ObjectSpec) -> wit::ObjectSpec {
    wit::ObjectSpec {
        name: o.name.clone(),
        prompt: o.prompt.clone(),
        shape: shape(&o.shape),
        color: wit::Rgb { r: o.color[0], g: o.color[1], b: o.color[2] },
        movable: o.movable,
    }
}

pub fn from_object_spec(o: &wit::ObjectSpec, what: &str) -> Result<ObjectSpec, Invalid> {
    if o.name.trim().is_empty() {
        return Err(format!("{what}.name is empty"));
    }
    Ok(ObjectSpec {
        name: o.name.clone(),
        prompt: o.prompt.clone(),
        shape: from_shape(&o.shape, &format!("{what}.shape"))?,
        color: [o.color.r, o.color.g, o.color.b],
        movable: o.movable,
    })
}

pub fn object_state(o: &ObjectState) -> wit::ObjectState {
    wit::ObjectState { pose: pose(&o.pose), held: o.held, grasp: pose(&o.grasp), fill: o.fill }
}

pub fn from_object_state(o: &wit::ObjectState, what: &str) -> Result<ObjectState, Invalid> {
    if !o.fill.is_finite() || !(-1e-9..=1.0 + 1e-9).contains(&o.fill) {
        return Err(format!("{what}.fill must be within 0..1, found {}", o.fill));
    }
    Ok(ObjectState {
        pose: from_pose(&o.pose, &format!("{what}.pose"))?,
        held: o.held,
        grasp: from_pose(&o.grasp, &format!("{what}.grasp"))?,
        fill: o.fill.clamp(0.0, 1.0),
    })
}

pub fn object_states(states: &[ObjectState]) -> Vec<wit::ObjectState> {
    states.iter().map(object_state).collect()
}

pub fn from_object_states(
    states: &[wit::ObjectState],
    expected: usize,
    what: &str,
) -> Result<Vec<ObjectState>, Invalid> {
    if states.len() != expected {
        return Err(format!("{what}: expected {expected} object states (one per object), got {}", states.len()));
    }
    states.iter().enumerate().map(|(i, s)| from_object_state(s, &format!("{what}[{i}]"))).collect()
}

pub fn workcell(c: &Workcell) -> wit::Workcell {
    let g = &c.gripper;
    wit::Workcell {
        table_top_z: c.table_top_z,
        table_min: point3(&c.table_min),
        table_max: point3(&c.table_max),
        workspace_min: point3(&c.workspace.min),
        workspace_max: point3(&c.workspace.max),
        gripper: wit::GripperSpec {
            max_opening: g.max_opening_m,
            finger_length: g.finger_length_m,
            finger_width: g.finger_width_m,
            finger_thickness: g.finger_thickness_m,
        },
    }
}

pub fn gripper_action(a: GripperAction) -> wit::GripperAction {
    match a {
        GripperAction::Open => wit::GripperAction::Open,
        GripperAction::Close => wit::GripperAction::Close,
    }
}

pub fn from_gripper_action(a: wit::GripperAction) -> GripperAction {
    match a {
        wit::GripperAction::Open => GripperAction::Open,
        wit::GripperAction::Close => GripperAction::Close,
    }
}

/// The most keyframes an expert plan may have.
pub const MAX_KEYFRAMES: usize = 1000;

/// How far from the robot base a planned TCP may be (metres): far beyond any arm's reach, near
/// enough that paths through it stay small.
pub const MAX_REACH_M: f64 = 10.0;

pub fn from_keyframes(k: &[wit::Keyframe]) -> Result<Vec<Keyframe>, Invalid> {
    if k.is_empty() || k.len() > MAX_KEYFRAMES {
        return Err(format!("a plan needs 1 to {MAX_KEYFRAMES} keyframes, found {}", k.len()));
    }
    k.iter()
        .enumerate()
        .map(|(i, f)| {
            let p = &f.tcp.position;
            // Finite is not enough: a keyframe a kilometre away would have the drawer and the
            // follower walk a path of millions of points.
            if (p.x * p.x + p.y * p.y + p.z * p.z).sqrt() > MAX_REACH_M {
                return Err(format!(
                    "keyframe[{i}].tcp.position ({}, {}, {}) is more than {MAX_REACH_M} m from the robot base",
                    p.x, p.y, p.z
                ));
            }
            if !(f.speed.is_finite() && f.speed > 0.0 && f.speed <= 3.0) {
                return Err(format!("keyframe[{i}].speed must be within (0, 3] m/s, found {}", f.speed));
            }
            if !(f.dwell.is_finite() && (0.0..=60.0).contains(&f.dwell)) {
                return Err(format!("keyframe[{i}].dwell must be within 0..60 s, found {}", f.dwell));
            }
            Ok(Keyframe {
                tcp: from_pose(&f.tcp, &format!("keyframe[{i}].tcp"))?,
                gripper: from_gripper_action(f.gripper),
                speed: f.speed,
                dwell: f.dwell,
            })
        })
        .collect()
}

pub fn from_segment_scores(s: &[wit::SegmentScore], info: &TaskInfo) -> Result<Vec<SegmentScore>, Invalid> {
    if s.len() != info.segments.len() {
        return Err(format!("expected {} segment scores (as info declares), got {}", info.segments.len(), s.len()));
    }
    s.iter()
        .zip(&info.segments)
        .enumerate()
        .map(|(i, (x, (name, weight)))| {
            if &x.name != name {
                return Err(format!("segment[{i}] is \"{}\", but info declares \"{name}\" there", x.name));
            }
            if !(x.score.is_finite() && (0.0..=1.0).contains(&x.score)) {
                return Err(format!("segment[{i}] ({name}) score must be within 0..1, found {}", x.score));
            }
            if (x.weight - weight).abs() > 1e-9 {
                return Err(format!("segment[{i}] ({name}) weight {} differs from the declared {weight}", x.weight));
            }
            Ok(SegmentScore { name: x.name.clone(), weight: x.weight, score: x.score })
        })
        .collect()
}

pub fn from_pixel(p: &wit::Pixel) -> Pixel {
    Pixel::new(p.u, p.v)
}

pub fn pixel(p: &Pixel) -> wit::Pixel {
    wit::Pixel { u: p.u, v: p.v }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keyframe(x: f64) -> wit::Keyframe {
        wit::Keyframe {
            tcp: wit::Pose {
                position: wit::Vec3 { x, y: 0.7, z: 0.2 },
                orientation: wit::Quat { x: 1.0, y: 0.0, z: 0.0, w: 0.0 },
            },
            gripper: wit::GripperAction::Open,
            speed: 0.2,
            dwell: 0.0,
        }
    }

    #[test]
    fn plans_far_away_or_too_long_are_bad_output() {
        assert_eq!(from_keyframes(&[keyframe(0.1)]).unwrap().len(), 1);
        let err = from_keyframes(&[keyframe(0.1), keyframe(1e12)]).unwrap_err();
        assert!(err.contains("keyframe[1].tcp.position") && err.contains("more than 10 m"), "{err}");
        let err = from_keyframes(&vec![keyframe(0.1); MAX_KEYFRAMES + 1]).unwrap_err();
        assert!(err.contains("1 to 1000 keyframes, found 1001"), "{err}");
        assert!(from_keyframes(&[]).unwrap_err().contains("found 0"));
    }
}
