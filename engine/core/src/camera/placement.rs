//! Camera placement by information loss (paper Section 4.2, Eq. 4-7, Algorithm 1 line 2):
//! sample the working region W, measure how much of its variance each camera's depth axis
//! carries, find the PCA-optimal view, and choose among candidate placements.

use nalgebra::{Matrix3, Point3, SymmetricEigen, Vector3};
use serde::Serialize;

use super::model::{Camera, Intrinsics};
use crate::rng::Rng;
use crate::spatial::Aabb;

/// Points drawn uniformly from a box.
pub fn sample_box(region: &Aabb, n: usize, seed: u64) -> Vec<Point3<f64>> {
    let mut rng = Rng::derive(seed, "workspace-samples");
    (0..n)
        .map(|_| {
            Point3::new(
                rng.range(region.min.x, region.max.x),
                rng.range(region.min.y, region.max.y),
                rng.range(region.min.z, region.max.z),
            )
        })
        .collect()
}

/// Sample covariance (n - 1 normalisation) of points.
pub fn covariance(points: &[Point3<f64>]) -> Matrix3<f64> {
    let n = points.len().max(2) as f64;
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / points.len().max(1) as f64;
    let mut c = Matrix3::zeros();
    for p in points {
        let d = p.coords - mean;
        c += d * d.transpose();
    }
    c / (n - 1.0)
}

/// Principal components of the working region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pca {
    /// Eigenvalues of the covariance, largest first (m^2).
    pub eigenvalues: [f64; 3],
    /// Unit eigenvectors matching `eigenvalues` (robot frame).
    pub axes: [Vector3<f64>; 3],
}

impl Pca {
    /// PCA of a point cloud.
    pub fn of_points(points: &[Point3<f64>]) -> Self {
        Self::of_covariance(&covariance(points))
    }

    /// PCA of a covariance matrix.
    pub fn of_covariance(cov: &Matrix3<f64>) -> Self {
        let eig = SymmetricEigen::new(*cov);
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let eigenvalues = idx.map(|i| eig.eigenvalues[i].max(0.0));
        let axes = idx.map(|i| eig.eigenvectors.column(i).into_owned());
        Self { eigenvalues, axes }
    }

    /// The least information loss any camera can have: lambda_3 / sum(lambda) (Eq. 7).
    pub fn i_loss_optimal(&self) -> f64 {
        let s: f64 = self.eigenvalues.iter().sum();
        if s > 0.0 { self.eigenvalues[2] / s } else { 0.0 }
    }

    /// The optimal viewing direction: the last principal axis (Eq. 6).
    pub fn optimal_view_direction(&self) -> Vector3<f64> {
        self.axes[2]
    }
}

/// I_loss(C) = Var(z_C) / (Var(x_C) + Var(y_C) + Var(z_C)) over `points` (Eq. 4).
pub fn information_loss(camera: &Camera, points: &[Point3<f64>]) -> f64 {
    let pts: Vec<Point3<f64>> = points.iter().map(|p| camera.to_camera(p)).collect();
    let c = covariance(&pts);
    let total = c.trace();
    if total > 0.0 { c[(2, 2)] / total } else { 0.0 }
}

/// The same loss for a viewing direction alone, from the covariance of W (the loss depends
/// only on where the optical axis points).
pub fn information_loss_of_direction(cov: &Matrix3<f64>, view: &Vector3<f64>) -> f64 {
    let d = view.normalize();
    let total = cov.trace();
    if total > 0.0 { (d.transpose() * cov * d)[(0, 0)] / total } else { 0.0 }
}

/// Whether every corner of the region is in front of the camera and inside its image (for a
/// box this means all of it is in view).
pub fn sees_region(camera: &Camera, region: &Aabb) -> bool {
    region.corners().iter().all(|c| camera.sees(c))
}

/// The PCA-optimal camera: optical axis along the last principal axis (pointed downwards when
/// it has a vertical part), image axes along the first two, placed on the axis through W's
/// centre just far enough that all of W is in view, plus `margin` (e.g. 0.05 = 5%).
pub fn optimal_camera(intrinsics: Intrinsics, pca: &Pca, region: &Aabb, margin: f64) -> Camera {
    let mut z = pca.axes[2].normalize();
    if z.z > 0.0 || (z.z.abs() < 1e-9 && z.y < 0.0) {
        z = -z;
    }
    let mut x = pca.axes[0].normalize();
    if x.x < 0.0 || (x.x.abs() < 1e-9 && x.y < 0.0) {
        x = -x;
    }
    x = (x - z * z.dot(&x)).normalize();
    let y = z.cross(&x);
    let c = region.center();
    let k = intrinsics;
    let (w, h) = (f64::from(k.width), f64::from(k.height));
    let mut d_min = 0.0_f64;
    for corner in region.corners() {
        let a = corner - c;
        let (ax, ay, az) = (a.dot(&x), a.dot(&y), a.dot(&z));
        let need = (k.fx * ax / (w - k.cx)).max(-k.fx * ax / k.cx).max(k.fy * ay / (h - k.cy)).max(-k.fy * ay / k.cy);
        d_min = d_min.max(need - az).max(super::model::MIN_DEPTH_M * 10.0 - az);
    }
    let d = d_min * (1.0 + margin);
    let eye = c - z * d;
    Camera::from_axes(intrinsics, eye, x, y, z)
}

/// How one candidate placement scores.
#[derive(Debug, Clone, Serialize)]
pub struct CandidateScore {
    /// The candidate's name.
    pub name: String,
    /// Its information loss over W.
    pub i_loss: f64,
    /// Whether all of W is in view.
    pub sees_workspace: bool,
}

/// The result of placing a camera.
#[derive(Debug, Clone)]
pub struct Placement {
    /// PCA of the working region.
    pub pca: Pca,
    /// Every candidate, in the scene's order.
    pub scores: Vec<CandidateScore>,
    /// Index of the candidate with the least I_loss among those that see all of W.
    pub best: Option<usize>,
    /// The PCA-optimal camera.
    pub optimal: Camera,
    /// Its information loss over the samples.
    pub optimal_i_loss: f64,
}

/// Scores every candidate camera over `samples` points of W and picks the best one that keeps
/// W in view (Algorithm 1, line 2).
pub fn place(
    intrinsics: Intrinsics,
    candidates: &[(String, Camera)],
    region: &Aabb,
    samples: usize,
    seed: u64,
) -> Placement {
    let points = sample_box(region, samples.max(3), seed);
    let pca = Pca::of_points(&points);
    let scores: Vec<CandidateScore> = candidates
        .iter()
        .map(|(name, cam)| CandidateScore {
            name: name.clone(),
            i_loss: information_loss(cam, &points),
            sees_workspace: sees_region(cam, region),
        })
        .collect();
    let best = scores
        .iter()
        .enumerate()
        .filter(|(_, s)| s.sees_workspace)
        .min_by(|a, b| a.1.i_loss.total_cmp(&b.1.i_loss))
        .map(|(i, _)| i);
    let optimal = optimal_camera(intrinsics, &pca, region, 0.05);
    let optimal_i_loss = information_loss(&optimal, &points);
    Placement { pca, scores, best, optimal, optimal_i_loss }
}

/// Azimuth and elevation (degrees) of a camera's position around a centre: azimuth from +x
/// towards +y, elevation above the horizontal plane.
pub fn azimuth_elevation(camera: &Camera, center: &Point3<f64>) -> (f64, f64) {
    let d = camera.eye() - center;
    let az = d.y.atan2(d.x).to_degrees().rem_euclid(360.0);
    let el = (d.z / d.norm()).clamp(-1.0, 1.0).asin().to_degrees();
    (az, el)
}

/// The unit view direction of a camera on a sphere at (azimuth, elevation) degrees looking at
/// the centre.
pub fn view_from_azimuth_elevation(az_deg: f64, el_deg: f64) -> Vector3<f64> {
    let (az, el) = (az_deg.to_radians(), el_deg.to_radians());
    -Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
}
