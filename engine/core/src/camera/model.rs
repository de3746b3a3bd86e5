//! The pinhole camera: intrinsics, the extrinsic T_CR (robot frame to camera frame, OpenCV
//! convention: x right, y down, z forward), projection and unprojection.

use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::spatial::Pose;

/// The largest image side the engine renders or accepts in a scene (pixels): 16384 x 16384
/// RGBA is 1 GiB.
pub const MAX_IMAGE_SIDE: u32 = 16_384;

/// A point on the image, in pixels: `u` to the right, `v` down, (0, 0) the top-left corner of
/// the top-left pixel.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pixel {
    /// Column coordinate.
    pub u: f64,
    /// Row coordinate.
    pub v: f64,
}

impl Pixel {
    /// A pixel from its coordinates.
    pub const fn new(u: f64, v: f64) -> Self {
        Self { u, v }
    }

    /// Whether both coordinates are finite.
    pub fn is_finite(&self) -> bool {
        self.u.is_finite() && self.v.is_finite()
    }

    /// Euclidean distance to another pixel.
    pub fn distance(&self, o: &Pixel) -> f64 {
        (self.u - o.u).hypot(self.v - o.v)
    }
}

/// Focal lengths, principal point and image size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u, pixels.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl Intrinsics {
    /// The same camera at another resolution (focal lengths and principal point scaled).
    pub fn scaled(&self, width: u32, height: u32) -> Self {
        let sx = f64::from(width) / f64::from(self.width);
        let sy = f64::from(height) / f64::from(self.height);
        Self { fx: self.fx * sx, fy: self.fy * sy, cx: self.cx * sx, cy: self.cy * sy, width, height }
    }
}

/// Where a 3D point lands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// In front of the camera: the pixel (possibly outside the image) and the depth z_C (m).
    InFront {
        /// The pixel.
        pixel: Pixel,
        /// Distance along the optical axis, m.
        depth: f64,
    },
    /// On or behind the camera plane (z_C <= 1 mm): no pixel.
    Behind {
        /// The (non-positive or tiny) depth.
        depth: f64,
    },
}

impl Projection {
    /// The pixel, when in front.
    pub fn pixel(&self) -> Option<Pixel> {
        match self {
            Projection::InFront { pixel, .. } => Some(*pixel),
            Projection::Behind { .. } => None,
        }
    }
}

/// Points closer than this to the camera plane count as behind it.
pub const MIN_DEPTH_M: f64 = 1e-3;

/// A calibrated pinhole camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// T_CR: maps robot-frame points into the camera frame.
    pub t_cr: Pose,
    // Row-major 3x4 of K * [R | t], cached for fast projection.
    p: [f64; 12],
    // T_CR rotation and translation, for depth.
    rt: [f64; 12],
}

impl Camera {
    /// A camera from intrinsics and T_CR.
    pub fn new(intrinsics: Intrinsics, t_cr: Pose) -> Self {
        let r = t_cr.rotation.to_rotation_matrix();
        let r = r.matrix();
        let t = t_cr.translation.vector;
        let k = Matrix3::new(intrinsics.fx, 0.0, intrinsics.cx, 0.0, intrinsics.fy, intrinsics.cy, 0.0, 0.0, 1.0);
        let kr = k * r;
        let kt = k * t;
        let mut p = [0.0; 12];
        let mut rt = [0.0; 12];
        for row in 0..3 {
            for col in 0..3 {
                p[row * 4 + col] = kr[(row, col)];
                rt[row * 4 + col] = r[(row, col)];
            }
            p[row * 4 + 3] = kt[row];
            rt[row * 4 + 3] = t[row];
        }
        Self { intrinsics, t_cr, p, rt }
    }

    /// A camera at `eye` looking at `target`, with `up` (robot frame) pointing up in the image
    /// as far as possible. Fails when `eye == target` or `up` is parallel to the view.
    pub fn look_at(intrinsics: Intrinsics, eye: Point3<f64>, target: Point3<f64>, up: Vector3<f64>) -> Option<Self> {
        let forward = (target - eye).try_normalize(1e-12)?;
        let right = forward.cross(&up).try_normalize(1e-9)?;
        let down = forward.cross(&right);
        Some(Self::from_axes(intrinsics, eye, right, down, forward))
    }

    /// A camera at `eye` whose x (right), y (down) and z (forward) axes are given in the robot
    /// frame (orthonormal, right-handed).
    pub fn from_axes(
        intrinsics: Intrinsics,
        eye: Point3<f64>,
        x: Vector3<f64>,
        y: Vector3<f64>,
        z: Vector3<f64>,
    ) -> Self {
        let r_rc = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        let t_rc = Pose::from_parts(Translation3::from(eye.coords), UnitQuaternion::from_rotation_matrix(&r_rc));
        Self::new(intrinsics, t_rc.inverse())
    }

    /// Camera position in the robot frame.
    pub fn eye(&self) -> Point3<f64> {
        self.t_cr.inverse() * Point3::origin()
    }

    /// Optical axis (camera +z) in the robot frame.
    pub fn view_direction(&self) -> Vector3<f64> {
        self.t_cr.rotation.inverse() * Vector3::z()
    }

    /// A point in the camera frame.
    #[inline]
    pub fn to_camera(&self, p: &Point3<f64>) -> Point3<f64> {
        let m = &self.rt;
        Point3::new(
            m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3],
            m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7],
            m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11],
        )
    }

    /// Projects a robot-frame point (Eq. 2-3 of the paper, with the principal point).
    #[inline]
    pub fn project(&self, p: &Point3<f64>) -> Projection {
        let m = &self.p;
        let x = m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3];
        let y = m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7];
        let z = m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11];
        if z <= MIN_DEPTH_M || !z.is_finite() {
            return Projection::Behind { depth: z };
        }
        let inv = 1.0 / z;
        Projection::InFront { pixel: Pixel::new(x * inv, y * inv), depth: z }
    }

    /// Projects many points into `pixels` and `depths` (cleared first). Points behind the
    /// camera get a NaN pixel and their (non-positive) depth.
    pub fn project_many(&self, points: &[Point3<f64>], pixels: &mut Vec<Pixel>, depths: &mut Vec<f64>) {
        pixels.clear();
        depths.clear();
        pixels.reserve(points.len());
        depths.reserve(points.len());
        let m = self.p;
        for p in points {
            let x = m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3];
            let y = m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7];
            let z = m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11];
            let ok = z > MIN_DEPTH_M;
            let inv = if ok { 1.0 / z } else { f64::NAN };
            pixels.push(Pixel::new(x * inv, y * inv));
            depths.push(z);
        }
    }

    /// The robot-frame point that projects to `pixel` at camera depth `depth` (m).
    pub fn unproject(&self, pixel: &Pixel, depth: f64) -> Point3<f64> {
        let k = &self.intrinsics;
        let pc = Point3::new((pixel.u - k.cx) / k.fx * depth, (pixel.v - k.cy) / k.fy * depth, depth);
        self.t_cr.inverse_transform_point(&pc)
    }

    /// The point of `pixel`'s ray at height `z` (robot frame): where an object resting at that
    /// height is when its centre appears at `pixel`. None when the ray runs parallel to that
    /// plane or meets it behind the camera.
    pub fn ray_at_height(&self, pixel: &Pixel, z: f64) -> Option<Point3<f64>> {
        let eye = self.eye();
        let direction = self.unproject(pixel, 1.0) - eye;
        if direction.z.abs() < 1e-9 {
            return None;
        }
        let t = (z - eye.z) / direction.z;
        (t > 0.0 && t.is_finite()).then(|| eye + direction * t)
    }

    /// Whether a pixel lies on the image.
    pub fn in_image(&self, pixel: &Pixel) -> bool {
        pixel.u >= 0.0
            && pixel.v >= 0.0
            && pixel.u <= f64::from(self.intrinsics.width)
            && pixel.v <= f64::from(self.intrinsics.height)
    }

    /// Whether a robot-frame point is in front of the camera and inside the image.
    pub fn sees(&self, p: &Point3<f64>) -> bool {
        match self.project(p) {
            Projection::InFront { pixel, .. } => self.in_image(&pixel),
            Projection::Behind { .. } => false,
        }
    }

    /// The same camera rendering at another resolution.
    pub fn with_resolution(&self, width: u32, height: u32) -> Self {
        Self::new(self.intrinsics.scaled(width, height), self.t_cr)
    }

    /// The same camera at `width` pixels wide, the height following the aspect ratio (at most
    /// [`MAX_IMAGE_SIDE`], so an extreme aspect cannot ask for an absurd image).
    pub fn with_width(&self, width: u32) -> Self {
        let k = &self.intrinsics;
        let h = (f64::from(width) * f64::from(k.height) / f64::from(k.width.max(1))).round();
        self.with_resolution(width, h.clamp(1.0, f64::from(MAX_IMAGE_SIDE)) as u32)
    }
}
