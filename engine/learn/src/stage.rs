//! Stage-aware grounding (beyond the paper): a correction to the grounded f_phi' conditioned
//! on what a drawing carries besides its pixels: where along the stroke a point lies, whether
//! the gripper button is pressed, and how many times it has been pressed or released so far.
//!
//! Why: f_phi' sees only a pixel and answers with the average position along its ray, so a
//! lift drawn from a camera that looks down comes back at table height. The few physical
//! demonstrations say how the TCP's real position differs from f_phi' at each stage of the
//! task (after the grasp, near the end of the motion, ...); a small net learns that residual
//! from them and adds it to every stroke point. It uses nothing a person could not draw: no
//! depth, no 3D path.

use super::error::LearnError;
use nalgebra::{Point3, Vector3};

use super::{Activation, Dataset, LossSpec, MlpConfig, MlpWeights, Scratch, Standardizer, TrainOptions, train};
use crate::mapping::{MapScratch, MappingNet};
use l2d2_core::camera::{Camera, Pixel};

/// What the correction sees of one stroke point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeContext {
    /// The point's pixel.
    pub pixel: Pixel,
    /// Position along the stroke (0 at the start, 1 at the end).
    pub progress: f64,
    /// Gripper button state at the point.
    pub closed: bool,
    /// Gripper changes before the point.
    pub gripper_changes: u32,
}

/// Inputs of the correction net.
const INPUTS: usize = 5;

fn inputs(c: &StrokeContext, width: f64, height: f64) -> [f32; INPUTS] {
    [
        (2.0 * c.pixel.u / width - 1.0) as f32,
        (2.0 * c.pixel.v / height - 1.0) as f32,
        c.progress as f32,
        if c.closed { 1.0 } else { 0.0 },
        c.gripper_changes.min(6) as f32,
    ]
}

/// The learned residual: TCP position minus f_phi'(pixel), as a function of the stroke context.
#[derive(Debug, Clone, PartialEq)]
pub struct StageCorrection {
    weights: MlpWeights,
    x_norm: Standardizer,
    y_norm: Standardizer,
    width: f64,
    height: f64,
}

/// Settings of the correction's fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageCorrectionConfig {
    /// Gradient steps.
    pub steps: usize,
    /// Hidden width (two layers).
    pub hidden: usize,
    /// Every `stride`-th frame of a recording is a sample.
    pub stride: usize,
}

impl Default for StageCorrectionConfig {
    fn default() -> Self {
        Self { steps: 1500, hidden: 64, stride: 5 }
    }
}

impl StageCorrection {
    /// Fits the correction on physical demonstrations, each given as its recorded frames'
    /// (TCP position, gripper closed): each position is seen by `camera` as a pixel, `mapping`
    /// (the grounded f_phi') maps that pixel back, and the net learns the difference from the
    /// frame's stroke context.
    pub fn fit(
        demos: &[Vec<(Point3<f64>, bool)>],
        camera: &Camera,
        mapping: &MappingNet,
        cfg: &StageCorrectionConfig,
        seed: u64,
    ) -> Result<Self, LearnError> {
        let (width, height) = (f64::from(camera.intrinsics.width), f64::from(camera.intrinsics.height));
        let mut x = Vec::new();
        let mut y = Vec::new();
        let mut scratch = MapScratch::default();
        for d in demos {
            // Progress as a drawing has it: by length along the path in the image (a stroke is
            // resampled evenly along its pixels), not by time.
            let pixels: Vec<Option<Pixel>> =
                d.iter().map(|(p, _)| camera.project(p).pixel().filter(|px| camera.in_image(px))).collect();
            let mut along = vec![0.0f64; d.len()];
            for i in 1..d.len() {
                let step = match (pixels[i - 1], pixels[i]) {
                    (Some(a), Some(b)) => ((b.u - a.u).powi(2) + (b.v - a.v).powi(2)).sqrt(),
                    _ => 0.0,
                };
                along[i] = along[i - 1] + step;
            }
            let total = along.last().copied().unwrap_or(0.0).max(1e-9);
            let mut changes = 0u32;
            for (i, &(p, closed)) in d.iter().enumerate() {
                if i > 0 && closed != d[i - 1].1 {
                    changes += 1;
                }
                if i % cfg.stride.max(1) != 0 {
                    continue;
                }
                let Some(px) = pixels[i] else { continue };
                let (guess, _) = mapping.map(&px, &mut scratch);
                let c = StrokeContext { pixel: px, progress: along[i] / total, closed, gripper_changes: changes };
                x.extend(inputs(&c, width, height));
                let r = p - guess;
                y.extend([r.x as f32, r.y as f32, r.z as f32]);
            }
        }
        let rows = y.len() / 3;
        if rows < 10 {
            return Err(LearnError::Data(format!(
                "stage correction: {rows} usable frames in the physical demonstrations (need 10)"
            )));
        }
        let x_norm = Standardizer::fit(&x, INPUTS, &[]);
        let y_norm = Standardizer::fit(&y, 3, &[]);
        x_norm.apply(&mut x);
        y_norm.apply(&mut y);
        let mlp = MlpConfig {
            inputs: INPUTS,
            hidden: vec![cfg.hidden, cfg.hidden],
            outputs: 3,
            activation: Activation::Relu,
            ensemble: 1,
        };
        mlp.validate()?;
        let init = MlpWeights::init(&mlp, seed ^ 0x57a6e);
        let opts =
            TrainOptions { steps: cfg.steps, batch_size: 256.min(rows), learning_rate: 1e-3, seed, deadline: None };
        let data = Dataset { inputs: &x, targets: &y, rows, bce_weights: None };
        let (weights, _) = train(&init, &data, &LossSpec::mse(3), &opts, |_| {})?;
        Ok(Self { weights, x_norm, y_norm, width, height })
    }

    /// The residual to add to f_phi'(pixel) at a stroke point.
    pub fn residual(&self, c: &StrokeContext, scratch: &mut Scratch) -> Vector3<f64> {
        let mut x = inputs(c, self.width, self.height);
        self.x_norm.apply(&mut x);
        let mut out = [0f32; 3];
        self.weights.predict(&x, &mut out, None, scratch);
        self.y_norm.invert(&mut out);
        Vector3::new(f64::from(out[0]), f64::from(out[1]), f64::from(out[2]))
    }
}
