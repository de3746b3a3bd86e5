//! A serial kinematic chain built from a URDF file: the joints from the root link to a tip
//! link, their fixed origins, axes and limits, and the collision geometry of every link on
//! the way (used for contact checks and rendering).

use std::path::Path;

use nalgebra::{Matrix3, Unit, Vector3};

use crate::spatial::{Pose, pose_from_xyz_rpy};

/// What went wrong while reading a robot description.
#[derive(Debug, thiserror::Error)]
pub enum RobotModelError {
    /// The URDF file could not be read.
    #[error("cannot read URDF file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The reason.
        source: std::io::Error,
    },
    /// The URDF text is not valid URDF.
    #[error("URDF {origin} is malformed: {message}")]
    Parse {
        /// The file, or "<string>".
        origin: String,
        /// What the parser said.
        message: String,
    },
    /// The description is valid URDF but not a chain this engine can use.
    #[error("URDF {origin}: {message}")]
    Structure {
        /// The file, or "<string>".
        origin: String,
        /// What is wrong, naming the link or joint.
        message: String,
    },
}

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotates about its axis (revolute or continuous).
    Revolute,
    /// Slides along its axis.
    Prismatic,
}

/// Position and velocity limits of one joint (radians or metres, per second).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest position.
    pub lower: f64,
    /// Highest position.
    pub upper: f64,
    /// Largest speed (absolute).
    pub velocity: f64,
}

impl JointLimits {
    /// Whether `q` lies within the position limits (with a small tolerance for round-off).
    pub fn contains(&self, q: f64) -> bool {
        q >= self.lower - 1e-12 && q <= self.upper + 1e-12
    }
}

/// One movable joint of the chain.
#[derive(Debug, Clone)]
pub struct ChainJoint {
    /// The URDF joint name.
    pub name: String,
    /// The child link the joint moves.
    pub child_link: String,
    /// Fixed transform from the previous movable joint's frame (or the root) to this joint's
    /// frame at zero position, with any fixed joints in between folded in.
    pub origin: Pose,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Limits.
    pub limits: JointLimits,
}

/// A simple solid attached to a link, in the link's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinkShape {
    /// A box with full edge lengths.
    Box {
        /// Edge lengths along the shape's x, y, z.
        size: [f64; 3],
    },
    /// A cylinder along the shape's z axis, centred on its origin.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Full length, m.
        length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// A capsule along z: a cylinder of `length` with hemispherical caps.
    Capsule {
        /// Radius, m.
        radius: f64,
        /// Length of the cylindrical part, m.
        length: f64,
    },
}

/// A link on the chain and where it hangs.
#[derive(Debug, Clone)]
pub struct ChainLink {
    /// The URDF link name.
    pub name: String,
    /// Index of the last movable joint before this link (`None`: fixed to the root).
    pub after_joint: Option<usize>,
    /// Fixed transform from that joint's frame (or the root) to the link frame.
    pub offset: Pose,
    /// Collision solids in the link frame.
    pub shapes: Vec<(Pose, LinkShape)>,
}

/// A serial chain from a root link to a tip link.
#[derive(Debug, Clone)]
pub struct RobotModel {
    /// The robot's name from the URDF.
    pub name: String,
    /// The root link name (the base frame).
    pub root: String,
    /// The tip link name (e.g. `tool0`).
    pub tip: String,
    /// Movable joints, root to tip.
    pub joints: Vec<ChainJoint>,
    /// Links on the chain, root to tip.
    pub links: Vec<ChainLink>,
    /// Fixed transform from the last movable joint's frame to the tip link.
    pub tip_offset: Pose,
    pub(crate) fast: Vec<FastJoint>,
    pub(crate) fast_tip: Frame,
}

/// A rigid transform as rotation matrix + translation: cheaper to compose than a quaternion
/// pose, which is what forward kinematics does most.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Frame {
    pub r: Matrix3<f64>,
    pub p: Vector3<f64>,
}

impl Frame {
    pub fn identity() -> Self {
        Self { r: Matrix3::identity(), p: Vector3::zeros() }
    }
    pub fn from_pose(pose: &Pose) -> Self {
        Self { r: *pose.rotation.to_rotation_matrix().matrix(), p: pose.translation.vector }
    }
    pub fn to_pose(self) -> Pose {
        let rot = nalgebra::Rotation3::from_matrix_unchecked(self.r);
        Pose::from_parts(self.p.into(), nalgebra::UnitQuaternion::from_rotation_matrix(&rot))
    }
    #[inline]
    pub fn mul(&self, o: &Frame) -> Frame {
        Frame { r: self.r * o.r, p: self.r * o.p + self.p }
    }
}

/// A joint reduced to what forward kinematics needs.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FastJoint {
    pub origin: Frame,
    pub axis: Vector3<f64>,
    pub z_axis: bool,
    pub prismatic: bool,
}

impl FastJoint {
    /// The frame of the joint's child at position `q`, relative to `parent`.
    #[inline]
    pub fn apply(&self, parent: &Frame, q: f64) -> Frame {
        let f = parent.mul(&self.origin);
        if self.prismatic {
            return Frame { r: f.r, p: f.p + f.r * (self.axis * q) };
        }
        let (s, c) = q.sin_cos();
        if self.z_axis {
            // R * Rz(q): only the first two columns change.
            let c0 = f.r.column(0).into_owned();
            let c1 = f.r.column(1).into_owned();
            let mut r = f.r;
            r.set_column(0, &(c0 * c + c1 * s));
            r.set_column(1, &(c1 * c - c0 * s));
            Frame { r, p: f.p }
        } else {
            let rot = rodrigues(&self.axis, s, c);
            Frame { r: f.r * rot, p: f.p }
        }
    }
}

fn rodrigues(k: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let kx = Matrix3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
    Matrix3::identity() + kx * s + kx * kx * (1.0 - c)
}

/// The largest length (m) a robot description may use: no arm this engine simulates is
/// larger, and beyond it a typo (a value in millimetres) is far more likely than a robot.
pub const MAX_URDF_LENGTH_M: f64 = 50.0;

/// Checks one length of a URDF: finite, positive where it is a size, within
/// [`MAX_URDF_LENGTH_M`].
fn check_length(what: &str, value: f64, size: bool) -> Result<(), String> {
    if !value.is_finite() {
        return Err(format!("{what} is {value}, expected a finite number"));
    }
    if size && value <= 0.0 {
        return Err(format!("{what} is {value}, expected a positive size in metres"));
    }
    if value.abs() > MAX_URDF_LENGTH_M {
        return Err(format!("{what} is {value} m, more than the {MAX_URDF_LENGTH_M} m a robot arm can measure"));
    }
    Ok(())
}

/// Checks a pose (`xyz` in metres, `rpy` in radians) of a URDF element.
fn check_origin(what: &str, o: &urdf_rs::Pose) -> Result<(), String> {
    for (axis, v) in ["x", "y", "z"].iter().zip(o.xyz.0) {
        check_length(&format!("{what} origin {axis}"), v, false)?;
    }
    for (axis, v) in ["roll", "pitch", "yaw"].iter().zip(o.rpy.0) {
        if !v.is_finite() {
            return Err(format!("{what} origin {axis} is {v}, expected a finite angle"));
        }
    }
    Ok(())
}

/// A collision shape, checked (`what` names the link for errors); meshes are skipped: the
/// engine only uses primitive collision geometry.
fn convert_shape(g: &urdf_rs::Geometry, what: &str) -> Result<Option<LinkShape>, String> {
    let shape = match g {
        urdf_rs::Geometry::Box { size } => {
            for (axis, v) in ["x", "y", "z"].iter().zip(size.0) {
                check_length(&format!("{what} box size {axis}"), v, true)?;
            }
            LinkShape::Box { size: size.0 }
        }
        urdf_rs::Geometry::Cylinder { radius, length } => {
            check_length(&format!("{what} cylinder radius"), *radius, true)?;
            check_length(&format!("{what} cylinder length"), *length, true)?;
            LinkShape::Cylinder { radius: *radius, length: *length }
        }
        urdf_rs::Geometry::Capsule { radius, length } => {
            check_length(&format!("{what} capsule radius"), *radius, true)?;
            check_length(&format!("{what} capsule length"), *length, true)?;
            LinkShape::Capsule { radius: *radius, length: *length }
        }
        urdf_rs::Geometry::Sphere { radius } => {
            check_length(&format!("{what} sphere radius"), *radius, true)?;
            LinkShape::Sphere { radius: *radius }
        }
        urdf_rs::Geometry::Mesh { .. } => return Ok(None),
    };
    Ok(Some(shape))
}

impl RobotModel {
    /// The links that carry collision solids, with their index on the chain (the index
    /// forward kinematics reports link frames by).
    pub fn shaped_links(&self) -> impl Iterator<Item = (usize, &ChainLink)> {
        self.links.iter().enumerate().filter(|(_, l)| !l.shapes.is_empty())
    }

    /// Reads a URDF file and builds the chain from its root link to `tip`.
    pub fn from_urdf_file(path: &Path, tip: &str) -> Result<Self, RobotModelError> {
        let text = crate::files::read_input(path)
            .map_err(|source| RobotModelError::Io { path: path.display().to_string(), source })?;
        Self::from_urdf_str(&text, tip, &path.display().to_string())
    }

    /// The UR10 description shipped with the engine (`engine/core/assets/ur10.urdf`), to `tool0`.
    pub fn ur10() -> Self {
        Self::from_urdf_str(UR10_URDF, "tool0", "builtin ur10.urdf").expect("the built-in UR10 URDF is valid")
    }

    /// Parses URDF text (`origin` names it in errors) and builds the chain from its root link
    /// to `tip`.
    pub fn from_urdf_str(text: &str, tip: &str, origin: &str) -> Result<Self, RobotModelError> {
        let urdf = urdf_rs::read_from_string(text)
            .map_err(|e| RobotModelError::Parse { origin: origin.to_string(), message: e.to_string() })?;
        let structure = |message: String| RobotModelError::Structure { origin: origin.to_string(), message };
        if urdf.links.is_empty() {
            return Err(structure("it has no links".into()));
        }
        // Walk from the tip up to the root through parent joints.
        let mut path = Vec::new(); // joints, tip to root
        let mut current = tip.to_string();
        if !urdf.links.iter().any(|l| l.name == current) {
            return Err(structure(format!(
                "there is no link named '{tip}' (links: {})",
                urdf.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", ")
            )));
        }
        loop {
            let parents: Vec<&urdf_rs::Joint> = urdf.joints.iter().filter(|j| j.child.link == current).collect();
            match parents.len() {
                0 => break,
                1 => {
                    if path.len() > urdf.joints.len() {
                        return Err(structure("the joints form a cycle".into()));
                    }
                    path.push(parents[0]);
                    current = parents[0].parent.link.clone();
                }
                _ => return Err(structure(format!("link '{current}' has more than one parent joint"))),
            }
        }
        let root = current;
        path.reverse();

        let root_link = urdf.links.iter().find(|l| l.name == root);
        let mut joints = Vec::new();
        let mut links = Vec::new();
        let mut pending = Pose::identity(); // fixed transforms since the last movable joint
        // Every geometric quantity is checked here, once, so no command meets a negative
        // radius later (parry3d asserts on them).
        let link_shapes = |name: &str| -> Result<Vec<(Pose, LinkShape)>, RobotModelError> {
            let Some(l) = urdf.links.iter().find(|l| l.name == name) else { return Ok(Vec::new()) };
            let mut shapes = Vec::new();
            for (k, c) in l.collision.iter().enumerate() {
                let what = format!("link '{name}' collision {k}");
                check_origin(&what, &c.origin).map_err(structure)?;
                if let Some(s) = convert_shape(&c.geometry, &what).map_err(structure)? {
                    shapes.push((pose_from_xyz_rpy(c.origin.xyz.0, c.origin.rpy.0), s));
                }
            }
            Ok(shapes)
        };
        links.push(ChainLink {
            name: root.clone(),
            after_joint: None,
            offset: Pose::identity(),
            shapes: if root_link.is_some() { link_shapes(&root)? } else { Vec::new() },
        });
        for j in &path {
            check_origin(&format!("joint '{}'", j.name), &j.origin).map_err(structure)?;
            let origin = pose_from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0);
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => None,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Some(JointKind::Revolute),
                urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
                ref other => {
                    return Err(structure(format!(
                        "joint '{}' is of type {other:?}; only revolute, continuous, prismatic and fixed joints are supported",
                        j.name
                    )));
                }
            };
            match kind {
                None => {
                    pending *= origin;
                    links.push(ChainLink {
                        name: j.child.link.clone(),
                        after_joint: joints.len().checked_sub(1),
                        offset: pending,
                        shapes: link_shapes(&j.child.link)?,
                    });
                }
                Some(kind) => {
                    let axis = Vector3::from(j.axis.xyz.0);
                    let norm = axis.norm();
                    if !norm.is_finite() || norm < 1e-9 {
                        return Err(structure(format!("joint '{}' has a zero or invalid axis", j.name)));
                    }
                    let continuous = matches!(j.joint_type, urdf_rs::JointType::Continuous);
                    let (lower, upper) =
                        if continuous { (f64::NEG_INFINITY, f64::INFINITY) } else { (j.limit.lower, j.limit.upper) };
                    let finite = lower.is_finite() && upper.is_finite();
                    if lower.is_nan() || upper.is_nan() || !(continuous || finite) {
                        return Err(structure(format!(
                            "joint '{}' has limits lower {lower}, upper {upper}; expected finite numbers",
                            j.name
                        )));
                    }
                    if lower > upper {
                        return Err(structure(format!("joint '{}' has limits lower {lower} > upper {upper}", j.name)));
                    }
                    let velocity = if j.limit.velocity > 0.0 && j.limit.velocity.is_finite() {
                        j.limit.velocity
                    } else {
                        return Err(structure(format!(
                            "joint '{}' needs a positive velocity limit, found {}",
                            j.name, j.limit.velocity
                        )));
                    };
                    joints.push(ChainJoint {
                        name: j.name.clone(),
                        child_link: j.child.link.clone(),
                        origin: pending * origin,
                        axis: Unit::new_normalize(axis),
                        kind,
                        limits: JointLimits { lower, upper, velocity },
                    });
                    pending = Pose::identity();
                    links.push(ChainLink {
                        name: j.child.link.clone(),
                        after_joint: Some(joints.len() - 1),
                        offset: Pose::identity(),
                        shapes: link_shapes(&j.child.link)?,
                    });
                }
            }
        }
        if joints.is_empty() {
            return Err(structure(format!("the chain from '{root}' to '{tip}' has no movable joint")));
        }
        let fast = joints
            .iter()
            .map(|j| FastJoint {
                origin: Frame::from_pose(&j.origin),
                axis: j.axis.into_inner(),
                z_axis: (j.axis.into_inner() - Vector3::z()).norm() < 1e-12,
                prismatic: j.kind == JointKind::Prismatic,
            })
            .collect();
        Ok(Self {
            name: urdf.name,
            root,
            tip: tip.to_string(),
            joints,
            links,
            tip_offset: pending,
            fast,
            fast_tip: Frame::from_pose(&pending),
        })
    }

    /// Number of movable joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Index of a link on the chain by name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Position limits as (lower, upper) per joint.
    pub fn limits(&self) -> Vec<JointLimits> {
        self.joints.iter().map(|j| j.limits).collect()
    }
}

/// The UR10 URDF shipped with the engine.
pub const UR10_URDF: &str = include_str!("../../assets/ur10.urdf");
