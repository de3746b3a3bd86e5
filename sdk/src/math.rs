//! Arithmetic on the interface's vectors, quaternions and poses.

use crate::types::{ObjectState, Pixel, Pose, Quat, Vec3};
use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = Vec3 { x: 0.0, y: 0.0, z: 0.0 };
    /// Unit x.
    pub const X: Vec3 = Vec3 { x: 1.0, y: 0.0, z: 0.0 };
    /// Unit y.
    pub const Y: Vec3 = Vec3 { x: 0.0, y: 1.0, z: 0.0 };
    /// Unit z (up).
    pub const Z: Vec3 = Vec3 { x: 0.0, y: 0.0, z: 1.0 };

    /// A vector from components.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vec3 { x, y, z }
    }
    /// Dot product.
    pub fn dot(self, o: Vec3) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product.
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3::new(self.y * o.z - self.z * o.y, self.z * o.x - self.x * o.z, self.x * o.y - self.y * o.x)
    }
    /// Length.
    pub fn norm(self) -> f64 {
        self.dot(self).sqrt()
    }
    /// Distance to another point.
    pub fn distance(self, o: Vec3) -> f64 {
        (self - o).norm()
    }
    /// Horizontal (x, y) distance to another point.
    pub fn distance_xy(self, o: Vec3) -> f64 {
        (self.x - o.x).hypot(self.y - o.y)
    }
    /// Unit vector in the same direction (zero stays zero).
    pub fn normalized(self) -> Vec3 {
        let n = self.norm();
        if n > 0.0 { self * (1.0 / n) } else { self }
    }
    /// Linear interpolation: `self` at t = 0, `o` at t = 1.
    pub fn lerp(self, o: Vec3, t: f64) -> Vec3 {
        self + (o - self) * t
    }
    /// Whether every component is finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl AddAssign for Vec3 {
    fn add_assign(&mut self, o: Vec3) {
        *self = *self + o;
    }
}
impl Sub for Vec3 {
    type Output = Vec3;
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl SubAssign for Vec3 {
    fn sub_assign(&mut self, o: Vec3) {
        *self = *self - o;
    }
}
impl Mul<f64> for Vec3 {
    type Output = Vec3;
    fn mul(self, s: f64) -> Vec3 {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}
impl Neg for Vec3 {
    type Output = Vec3;
    fn neg(self) -> Vec3 {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}

/// The average of several rotations: their quaternions summed in one hemisphere (q and -q are
/// the same rotation) and normalised. Good for rotations that are close to each other, such as
/// one demonstration step's orientation across demonstrations.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QuatMean {
    sum: [f64; 4],
    count: usize,
}

impl QuatMean {
    /// Adds one rotation.
    pub fn add(&mut self, q: Quat) {
        let [x, y, z, w] = self.sum;
        let sign = if self.count > 0 && x * q.x + y * q.y + z * q.z + w * q.w < 0.0 { -1.0 } else { 1.0 };
        self.sum = [x + sign * q.x, y + sign * q.y, z + sign * q.z, w + sign * q.w];
        self.count += 1;
    }

    /// How many rotations were added.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The mean, or `None` when nothing (or rotations that cancel out) was added.
    pub fn mean(&self) -> Option<Quat> {
        let [x, y, z, w] = self.sum;
        let n = (x * x + y * y + z * z + w * w).sqrt();
        (self.count > 0 && n > 1e-12).then(|| Quat { x: x / n, y: y / n, z: z / n, w: w / n })
    }
}

impl Quat {
    /// No rotation.
    pub const IDENTITY: Quat = Quat { x: 0.0, y: 0.0, z: 0.0, w: 1.0 };
    /// The gripper pointing straight down: half a turn about x (tool z = -world z).
    pub const DOWN: Quat = Quat { x: 1.0, y: 0.0, z: 0.0, w: 0.0 };

    /// Rotation of `angle` radians about a unit `axis`.
    pub fn from_axis_angle(axis: Vec3, angle: f64) -> Quat {
        let a = axis.normalized();
        let (s, c) = (angle * 0.5).sin_cos();
        Quat { x: a.x * s, y: a.y * s, z: a.z * s, w: c }
    }
    /// From roll, pitch, yaw about fixed x, y, z axes (as URDF and the drawing sliders).
    pub fn from_rpy(roll: f64, pitch: f64, yaw: f64) -> Quat {
        Quat::from_axis_angle(Vec3::Z, yaw)
            * Quat::from_axis_angle(Vec3::Y, pitch)
            * Quat::from_axis_angle(Vec3::X, roll)
    }
    /// Roll, pitch, yaw (fixed axes x, y, z).
    pub fn to_rpy(self) -> Vec3 {
        let q = self.normalized();
        let (x, y, z, w) = (q.x, q.y, q.z, q.w);
        let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
        let sp = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0);
        let pitch = sp.asin();
        let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
        Vec3::new(roll, pitch, yaw)
    }
    /// The inverse rotation.
    pub fn conjugate(self) -> Quat {
        Quat { x: -self.x, y: -self.y, z: -self.z, w: self.w }
    }
    /// Scaled to unit length.
    pub fn normalized(self) -> Quat {
        let n = (self.x * self.x + self.y * self.y + self.z * self.z + self.w * self.w).sqrt();
        if n > 0.0 { Quat { x: self.x / n, y: self.y / n, z: self.z / n, w: self.w / n } } else { Quat::IDENTITY }
    }
    /// Rotates a vector.
    pub fn rotate(self, v: Vec3) -> Vec3 {
        let u = Vec3::new(self.x, self.y, self.z);
        let t = u.cross(v) * 2.0;
        v + t * self.w + u.cross(t)
    }
    /// The angle (0 to pi) of the rotation that takes `self` to `o`.
    pub fn angle_to(self, o: Quat) -> f64 {
        let d = (self.x * o.x + self.y * o.y + self.z * o.z + self.w * o.w).abs().min(1.0);
        2.0 * d.acos()
    }
    /// Whether every component is finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite() && self.w.is_finite()
    }
}

impl Mul for Quat {
    type Output = Quat;
    fn mul(self, o: Quat) -> Quat {
        Quat {
            w: self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            x: self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            y: self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            z: self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        }
    }
}

impl Pose {
    /// No translation, no rotation.
    pub const IDENTITY: Pose = Pose { position: Vec3::ZERO, orientation: Quat::IDENTITY };

    /// A pose from a position and an orientation.
    pub const fn new(position: Vec3, orientation: Quat) -> Self {
        Pose { position, orientation }
    }
    /// A pure translation.
    pub const fn at(position: Vec3) -> Self {
        Pose { position, orientation: Quat::IDENTITY }
    }
    /// Maps a point from this pose's frame into the parent frame.
    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        self.orientation.rotate(p) + self.position
    }
    /// Maps a point from the parent frame into this pose's frame.
    pub fn inverse_transform_point(&self, p: Vec3) -> Vec3 {
        self.orientation.conjugate().rotate(p - self.position)
    }
    /// The inverse transform.
    pub fn inverse(&self) -> Pose {
        let r = self.orientation.conjugate();
        Pose { position: -r.rotate(self.position), orientation: r }
    }
    /// This pose's z axis in the parent frame.
    pub fn z_axis(&self) -> Vec3 {
        self.orientation.rotate(Vec3::Z)
    }
    /// This pose's x axis in the parent frame.
    pub fn x_axis(&self) -> Vec3 {
        self.orientation.rotate(Vec3::X)
    }
    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.position.is_finite() && self.orientation.is_finite()
    }
}

impl Mul for Pose {
    type Output = Pose;
    fn mul(self, o: Pose) -> Pose {
        Pose {
            position: self.transform_point(o.position),
            orientation: (self.orientation * o.orientation).normalized(),
        }
    }
}

impl Pixel {
    /// A pixel from coordinates.
    pub const fn new(u: f64, v: f64) -> Self {
        Pixel { u, v }
    }
}

impl ObjectState {
    /// An upright object at rest at `position`, not held, empty.
    pub fn resting(position: Vec3) -> Self {
        ObjectState { pose: Pose::at(position), held: false, grasp: Pose::IDENTITY, fill: 0.0 }
    }
}
