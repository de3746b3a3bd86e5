//! Spatial types shared by every module: poses, twists and the conversions people type in
//! scene files (xyz + roll-pitch-yaw).
//!
//! All frames are right-handed, lengths are metres, angles radians. The robot base frame
//! (`base_link` of the URDF) is the world frame of a scene.

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};

/// A rigid transform: where a frame is and how it is rotated, relative to a parent frame.
pub type Pose = Isometry3<f64>;

/// Builds a pose from a translation and URDF-style roll, pitch, yaw (fixed axes x, y, z).
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// A pose as a row-major 4 x 4 homogeneous matrix, the form the command line prints.
pub fn pose_to_rows(pose: &Pose) -> [[f64; 4]; 4] {
    let m = pose.to_homogeneous();
    let mut rows = [[0.0; 4]; 4];
    for (r, row) in rows.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = m[(r, c)];
        }
    }
    rows
}

/// Why a 4 x 4 matrix is not a rigid transform.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseMatrixError {
    /// A value is NaN or infinite.
    #[error("the matrix holds a value that is not finite")]
    NotFinite,
    /// The last row is not `0 0 0 1`.
    #[error("the last row must be 0 0 0 1, found {0:?}")]
    BadLastRow([f64; 4]),
    /// The upper-left 3 x 3 block is not a rotation.
    #[error("the upper-left 3x3 block is not a rotation (|R^T R - I| = {0:.2e}, det = {1:.6})")]
    NotARotation(f64, f64),
}

/// How far a matrix may be from orthonormal (Frobenius norm of R^T R - I, and |det - 1|) and
/// still be read as a rotation: a rotation printed to 3 or more decimals (as `l2d2 fk` and
/// most tools print) passes; a scaled or sheared matrix does not.
pub const ROTATION_TOLERANCE: f64 = 1e-2;

/// Reads a row-major 4 x 4 homogeneous matrix as a pose, checking that it is a rigid transform
/// (a rotation to [`ROTATION_TOLERANCE`], re-orthonormalised; last row 0 0 0 1).
pub fn pose_from_rows(rows: &[[f64; 4]; 4]) -> Result<Pose, PoseMatrixError> {
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return Err(PoseMatrixError::NotFinite);
    }
    let last = rows[3];
    if last[0].abs() > 1e-9 || last[1].abs() > 1e-9 || last[2].abs() > 1e-9 || (last[3] - 1.0).abs() > 1e-9 {
        return Err(PoseMatrixError::BadLastRow(last));
    }
    let r = Matrix3::from_fn(|i, j| rows[i][j]);
    let ortho_err = (r.transpose() * r - Matrix3::identity()).norm();
    let det = r.determinant();
    if ortho_err > ROTATION_TOLERANCE || (det - 1.0).abs() > ROTATION_TOLERANCE {
        return Err(PoseMatrixError::NotARotation(ortho_err, det));
    }
    // A rotation printed to a few decimals is not exactly orthonormal: use the nearest
    // rotation (from_matrix iterates to it).
    let rotation = UnitQuaternion::from_matrix(&r);
    Ok(Isometry3::from_parts(Translation3::new(rows[0][3], rows[1][3], rows[2][3]), rotation))
}

/// Roll, pitch, yaw (fixed axes x, y, z) of a rotation: the angles the drawing sliders set.
pub fn rotation_to_rpy(rotation: &UnitQuaternion<f64>) -> [f64; 3] {
    let (r, p, y) = rotation.euler_angles();
    [r, p, y]
}

/// An end-effector velocity: linear (m/s) and angular (rad/s), both in the base frame, the
/// linear part taken at the tool centre point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Linear velocity of the tool centre point, m/s, base frame.
    pub linear: Vector3<f64>,
    /// Angular velocity, rad/s, base frame.
    pub angular: Vector3<f64>,
}

impl Twist {
    /// A twist from its linear and angular parts.
    pub fn new(linear: Vector3<f64>, angular: Vector3<f64>) -> Self {
        Self { linear, angular }
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.linear.iter().chain(self.angular.iter()).all(|v| v.is_finite())
    }
}

/// The 6-vector error that takes pose `from` to pose `to`: position difference and the
/// rotation vector of `to * from^-1`, both in the base frame.
pub fn pose_error(from: &Pose, to: &Pose) -> [f64; 6] {
    let dp = to.translation.vector - from.translation.vector;
    let dr = (to.rotation * from.rotation.inverse()).scaled_axis();
    [dp.x, dp.y, dp.z, dr.x, dr.y, dr.z]
}

/// An axis-aligned box in some frame, metres: the working region W, a table top.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// The corner with the smallest coordinates.
    pub min: Point3<f64>,
    /// The corner with the largest coordinates.
    pub max: Point3<f64>,
}

impl Aabb {
    /// A box from two corners; the caller ensures `min <= max` componentwise.
    pub fn new(min: Point3<f64>, max: Point3<f64>) -> Self {
        Self { min, max }
    }

    /// The centre point.
    pub fn center(&self) -> Point3<f64> {
        nalgebra::center(&self.min, &self.max)
    }

    /// Edge lengths along x, y, z.
    pub fn size(&self) -> Vector3<f64> {
        self.max - self.min
    }

    /// The eight corners.
    pub fn corners(&self) -> [Point3<f64>; 8] {
        let (a, b) = (self.min, self.max);
        [
            Point3::new(a.x, a.y, a.z),
            Point3::new(b.x, a.y, a.z),
            Point3::new(a.x, b.y, a.z),
            Point3::new(b.x, b.y, a.z),
            Point3::new(a.x, a.y, b.z),
            Point3::new(b.x, a.y, b.z),
            Point3::new(a.x, b.y, b.z),
            Point3::new(b.x, b.y, b.z),
        ]
    }

    /// Whether a point lies inside or on the box.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// The point of the box nearest to `p`.
    pub fn clamp(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::new(
            p.x.clamp(self.min.x, self.max.x),
            p.y.clamp(self.min.y, self.max.y),
            p.z.clamp(self.min.z, self.max.z),
        )
    }
}

/// The gripper's default orientation: pointing straight down (half a turn about x), the
/// fingers closing along the base x axis.
pub fn gripper_down() -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0)
}

/// The drawing interface's slider angles (rot_x, rot_y, rot_z) for a gripper orientation:
/// roll, pitch, yaw about the base axes of the rotation that takes the default pointing-down
/// orientation to `rotation`. Zero for the default, so small tilts never wrap around.
pub fn slider_angles(rotation: &UnitQuaternion<f64>) -> [f64; 3] {
    rotation_to_rpy(&(rotation * gripper_down().inverse()))
}

/// The gripper orientation the sliders describe (inverse of [`slider_angles`]).
pub fn rotation_from_sliders(angles: &[f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(angles[0], angles[1], angles[2]) * gripper_down()
}
