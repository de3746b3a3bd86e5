//! The simulated drawer: a model of a person drawing on the camera image. It takes the path a
//! skilled teacher intends (the task's expert keyframes), sees it the way the image shows it
//! (projected through the camera), and draws it with hand jitter and a slow drift, sets the
//! rotation sliders where the plan turns (with slider error) and presses the gripper buttons
//! near where the plan opens and closes. The drawing carries pixels only: no depth, no 3D path.

use nalgebra::{Point3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use l2d2_core::camera::{Camera, Pixel};
use l2d2_core::rng::Rng;
use l2d2_core::sketch::{Drawing, DrawingError, GripperEvent, ImageRef, RotationKeyframe};
use l2d2_core::spatial::{Pose, slider_angles};
use l2d2_core::world::{GripperAction, Keyframe};

/// How carefully a person draws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DrawerProfile {
    /// Per-point hand jitter, pixels (standard deviation).
    pub jitter_px: f64,
    /// Slow drift away from the intended path, pixels (standard deviation).
    pub drift_px: f64,
    /// Drift correlation between consecutive stroke points (0..1).
    pub drift_correlation: f64,
    /// Slider setting error, degrees (standard deviation).
    pub slider_noise_deg: f64,
    /// How far a gripper button lands from the intended point, stroke points (std dev).
    pub button_slip_points: f64,
    /// Spacing between the points a touch screen records, pixels (min, max).
    pub spacing_px: (f64, f64),
}

impl DrawerProfile {
    /// An experienced user of the interface.
    pub fn expert() -> Self {
        Self {
            jitter_px: 1.5,
            drift_px: 4.0,
            drift_correlation: 0.97,
            slider_noise_deg: 3.0,
            button_slip_points: 0.8,
            spacing_px: (2.0, 6.0),
        }
    }

    /// A first-time user after five minutes of practice.
    pub fn novice() -> Self {
        Self {
            jitter_px: 3.5,
            drift_px: 11.0,
            drift_correlation: 0.97,
            slider_noise_deg: 10.0,
            button_slip_points: 3.0,
            spacing_px: (2.0, 9.0),
        }
    }

    /// A drawer `level` of the way from this profile to `other` (0: this one, 1: `other`; above
    /// 1 shakier than `other`): every error scales, the correlation and point spacing follow.
    pub fn toward(&self, other: &Self, level: f64) -> Self {
        let l = |a: f64, b: f64| (a + level * (b - a)).max(0.0);
        Self {
            jitter_px: l(self.jitter_px, other.jitter_px),
            drift_px: l(self.drift_px, other.drift_px),
            drift_correlation: l(self.drift_correlation, other.drift_correlation).min(0.999),
            slider_noise_deg: l(self.slider_noise_deg, other.slider_noise_deg),
            button_slip_points: l(self.button_slip_points, other.button_slip_points),
            spacing_px: (
                l(self.spacing_px.0, other.spacing_px.0).max(0.5),
                l(self.spacing_px.1, other.spacing_px.1).max(1.0),
            ),
        }
    }
}

/// A point of the intended path, densely sampled.
struct Intended {
    position: Point3<f64>,
}

/// Draws the plan from `start` (the TCP at the start of the task) on the image `image`.
pub fn draw(
    profile: &DrawerProfile,
    camera: &Camera,
    image: ImageRef,
    start: &Pose,
    start_gripper: GripperAction,
    plan: &[Keyframe],
    rng: &mut Rng,
) -> Result<Drawing, DrawingError> {
    draw_with_keypoints(profile, camera, image, start, start_gripper, plan, rng).map(|(d, _)| d)
}

/// As [`draw`], also returning the stroke point the drawer drew each plan keyframe at: where
/// the person knows the path turns, so where they would type a height (RT-Traj).
pub fn draw_with_keypoints(
    profile: &DrawerProfile,
    camera: &Camera,
    image: ImageRef,
    start: &Pose,
    start_gripper: GripperAction,
    plan: &[Keyframe],
    rng: &mut Rng,
) -> Result<(Drawing, Vec<usize>), DrawingError> {
    // 1. The intended 3D path: straight segments between keyframes, every 4 mm.
    let mut path: Vec<Intended> = vec![Intended { position: start.translation.vector.into() }];
    let mut keyframe_point = Vec::with_capacity(plan.len());
    let mut prev = *start;
    for kf in plan {
        let a = prev.translation.vector;
        let b = kf.tcp.translation.vector;
        let steps = (((b - a).norm() / 0.004).ceil() as usize).max(1);
        for s in 1..=steps {
            let t = s as f64 / steps as f64;
            path.push(Intended { position: (a + (b - a) * t).into() });
        }
        keyframe_point.push(path.len() - 1);
        prev = kf.tcp;
    }
    // 2. How the path looks in the image.
    let pixels: Vec<Option<Pixel>> = path.iter().map(|p| camera.project(&p.position).pixel()).collect();
    // 3. A touch screen records points at irregular spacing along the 2D curve; every
    //    keyframe's point is drawn through.
    let mut chosen: Vec<usize> = vec![0];
    let mut since = 0.0;
    let mut next = rng.range(profile.spacing_px.0, profile.spacing_px.1);
    for i in 1..path.len() {
        if let (Some(a), Some(b)) = (pixels[i - 1], pixels[i]) {
            since += a.distance(&b);
        }
        let is_key = keyframe_point.contains(&i);
        if since >= next || is_key {
            if is_key && since < 0.5 && chosen.last().is_some_and(|&c| keyframe_point.contains(&c)) {
                // Two keyframes at the same image point (e.g. a lift seen from above): one
                // touch serves both.
            } else {
                chosen.push(i);
            }
            since = 0.0;
            next = rng.range(profile.spacing_px.0, profile.spacing_px.1);
        }
    }
    // 4. Hand jitter and drift.
    let (w, h) = (f64::from(image.width), f64::from(image.height));
    let (mut du, mut dv) = (0.0, 0.0);
    let rho = profile.drift_correlation;
    let kick = profile.drift_px * (1.0 - rho * rho).sqrt();
    let mut stroke = Vec::with_capacity(chosen.len());
    let mut source = Vec::with_capacity(chosen.len());
    for &i in &chosen {
        let Some(p) = pixels[i] else { continue };
        du = rho * du + kick * rng.normal();
        dv = rho * dv + kick * rng.normal();
        let u = (p.u + du + profile.jitter_px * rng.normal()).clamp(0.0, w);
        let v = (p.v + dv + profile.jitter_px * rng.normal()).clamp(0.0, h);
        stroke.push(Pixel::new(u, v));
        source.push(i);
    }
    let stroke_index_of = |path_index: usize| -> usize {
        source.iter().enumerate().min_by_key(|(_, s)| s.abs_diff(path_index)).map(|(k, _)| k).unwrap_or(0)
    };
    // 5. Sliders: a keyframe at the start of every turn and at its end.
    let noise = profile.slider_noise_deg.to_radians();
    let mut rotations: Vec<RotationKeyframe> = Vec::new();
    let set = |index: usize, rot: &UnitQuaternion<f64>, rng: &mut Rng, rotations: &mut Vec<RotationKeyframe>| {
        let a = slider_angles(rot);
        let rpy = a.map(|x| if x.abs() < 1e-9 { 0.0 } else { x + noise * rng.normal() });
        rotations.retain(|r| r.index != index);
        rotations.push(RotationKeyframe { index, rpy_rad: rpy });
    };
    let mut before = *start;
    for (k, kf) in plan.iter().enumerate() {
        if before.rotation.angle_to(&kf.tcp.rotation) > 2f64.to_radians() {
            let from = if k == 0 { 0 } else { keyframe_point[k - 1] };
            set(stroke_index_of(from), &before.rotation, rng, &mut rotations);
            set(stroke_index_of(keyframe_point[k]), &kf.tcp.rotation, rng, &mut rotations);
        }
        before = kf.tcp;
    }
    if rotations.is_empty() && slider_angles(&start.rotation).iter().any(|a| a.abs() > 1e-6) {
        set(0, &start.rotation, rng, &mut rotations);
    }
    // 6. Buttons: near the point where the plan's gripper command changes.
    let mut gripper = Vec::new();
    let mut state = start_gripper;
    let n = stroke.len();
    for (k, kf) in plan.iter().enumerate() {
        if kf.gripper != state {
            let at = stroke_index_of(keyframe_point[k]) as f64 + profile.button_slip_points * rng.normal();
            let index = (at.round().max(0.0) as usize).min(n.saturating_sub(1));
            gripper.push(GripperEvent { index, action: kf.gripper });
            state = kf.gripper;
        }
    }
    if start_gripper == GripperAction::Close {
        gripper.insert(0, GripperEvent { index: 0, action: GripperAction::Close });
    }
    let keypoints = keyframe_point.iter().map(|&p| stroke_index_of(p)).collect();
    Ok((Drawing::new(image, stroke, rotations, gripper)?, keypoints))
}
