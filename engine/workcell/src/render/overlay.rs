//! Overlays for people: a drawn path, keyframe markers, gripper events and the working region.

use nalgebra::Point3;

use super::Canvas;
use l2d2_core::camera::{Camera, Pixel};
use l2d2_core::spatial::Aabb;

/// Path colour.
pub const PATH: [u8; 3] = [255, 110, 20];
/// Keyframe marker colour.
pub const KEYFRAME: [u8; 3] = [255, 255, 255];
/// Gripper-close marker colour.
pub const CLOSE: [u8; 3] = [220, 30, 120];
/// Gripper-open marker colour.
pub const OPEN: [u8; 3] = [30, 200, 120];
/// Working-region colour.
pub const REGION: [u8; 3] = [0, 190, 230];

/// Scales pixels of `from` resolution to the canvas.
fn scale(canvas: &Canvas, camera: &Camera, p: &Pixel) -> (f64, f64) {
    let sx = f64::from(canvas.width) / f64::from(camera.intrinsics.width);
    let sy = f64::from(canvas.height) / f64::from(camera.intrinsics.height);
    (p.u * sx, p.v * sy)
}

/// A polyline through image points.
pub fn path(canvas: &mut Canvas, camera: &Camera, points: &[Pixel], color: [u8; 3], width: f64) {
    for w in points.windows(2) {
        canvas.line(scale(canvas, camera, &w[0]), scale(canvas, camera, &w[1]), width, color, 0.9, 0.0);
    }
}

/// A polyline through 3D points (robot frame), split where it goes behind the camera.
pub fn path_3d(canvas: &mut Canvas, camera: &Camera, points: &[Point3<f64>], color: [u8; 3], width: f64) {
    let px: Vec<Option<Pixel>> = points.iter().map(|p| camera.project(p).pixel()).collect();
    for w in px.windows(2) {
        if let (Some(a), Some(b)) = (w[0], w[1]) {
            canvas.line(scale(canvas, camera, &a), scale(canvas, camera, &b), width, color, 0.9, 0.0);
        }
    }
}

/// A round marker with a dark rim.
pub fn marker(canvas: &mut Canvas, camera: &Camera, p: &Pixel, color: [u8; 3], radius: f64) {
    let (x, y) = scale(canvas, camera, p);
    canvas.disc(x, y, radius + 1.5, [20, 20, 20], 0.85);
    canvas.disc(x, y, radius, color, 1.0);
}

/// The edges of the working region, dashed.
pub fn region(canvas: &mut Canvas, camera: &Camera, w: &Aabb) {
    let c = w.corners();
    let edges = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)];
    for (a, b) in edges {
        if let (Some(pa), Some(pb)) = (camera.project(&c[a]).pixel(), camera.project(&c[b]).pixel()) {
            canvas.line(scale(canvas, camera, &pa), scale(canvas, camera, &pb), 2.0, REGION, 0.8, 9.0);
        }
    }
}
