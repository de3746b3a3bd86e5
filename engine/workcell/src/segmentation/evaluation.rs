//! A segmenter measured against the renderer's ground truth (`l2d2 segment-eval`), and the
//! labelled renders that both the evaluation and the learned segmenter's training set use.

use std::time::Instant;

use serde::Serialize;

use super::fcn::LabelledImage;
use super::{Choice, Mask, MaskScore, choose};
use crate::render::photo::PhotoStyle;
use crate::render::raster::object_instance;
use crate::render::{Pose3d, Renderer};
use crate::sim::Env;
use l2d2_core::world::ObjectSpec;
use l2d2_plugin::{Detection, PluginError, Segmenter};

/// How a labelled render looks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImageStyle {
    /// The renderer's flat-shaded image.
    Flat,
    /// The render turned photo-like: lighting, colour cast, blur, noise, JPEG (seeded).
    Photo,
}

impl ImageStyle {
    /// The name on the command line and in reports.
    pub fn label(self) -> &'static str {
        match self {
            Self::Flat => "flat",
            Self::Photo => "photo",
        }
    }
}

/// Scene `seed` of the task of `env` rendered by `renderer` in `style`, with the prompts and
/// ground-truth masks (the visible pixels) of its tracked objects.
pub fn labelled_scene(
    env: &mut Env,
    renderer: &Renderer,
    specs: &[ObjectSpec],
    seed: u64,
    style: ImageStyle,
) -> Result<LabelledImage, PluginError> {
    let obs = env.reset(seed)?;
    let tracked = crate::perception::tracked_objects(&obs.objects);
    let canvas = renderer.render(&Pose3d {
        q: &obs.q,
        gripper_opening: obs.robot.gripper_opening,
        specs,
        objects: &obs.objects,
    });
    let image = match style {
        ImageStyle::Flat => canvas.to_rgba(),
        ImageStyle::Photo => PhotoStyle::sample(seed).apply(&canvas.to_rgba(), seed),
    };
    let prompts = tracked.iter().map(|&j| specs[j].prompt.clone()).collect();
    let truths = tracked
        .iter()
        .map(|&j| Mask { width: canvas.width, height: canvas.height, data: canvas.instance_pixels(object_instance(j)) })
        .collect();
    Ok(LabelledImage { image, prompts, truths })
}

/// One row of the evaluation: a task in one style.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalRow {
    /// The task.
    pub task: String,
    /// How its renders looked.
    pub style: ImageStyle,
    /// Tracked objects the camera sees, over all scenes.
    pub objects: usize,
    /// Of those, the ones found (best detection answered the prompt).
    pub found: usize,
    /// The ones not found.
    pub not_found: usize,
    /// The ones two confident detections of different objects answered.
    pub ambiguous: usize,
    /// Mean IoU over the visible objects (a missed object counts 0).
    pub mean_iou: f64,
    /// Share of visible objects with IoU >= 0.8.
    pub iou_at_least_0_8: f64,
    /// Centroid error over the objects found, pixels.
    pub mean_centroid_error_px: f64,
    /// Its 95th percentile.
    pub p95_centroid_error_px: f64,
    /// Mean segmenter time per image, ms.
    pub ms_per_image: f64,
}

/// A segmenter's scores summed over the images of one row.
#[derive(Debug, Default)]
pub struct Evaluation {
    scores: Vec<MaskScore>,
    not_found: usize,
    ambiguous: usize,
    seconds: f64,
    images: usize,
}

impl Evaluation {
    /// Segments `img` for `prompts` with `seg` and scores each visible object against its
    /// ground-truth mask in `truths` (objects the camera does not see are left out).
    pub fn image(
        &mut self,
        seg: &mut dyn Segmenter,
        img: &image::RgbaImage,
        prompts: &[String],
        truths: &[Mask],
    ) -> Result<(), PluginError> {
        let t = Instant::now();
        let dets: Vec<Detection> = seg.segment(img, prompts)?;
        self.seconds += t.elapsed().as_secs_f64();
        self.images += 1;
        for (k, truth) in truths.iter().enumerate() {
            if truth.area() == 0 {
                continue;
            }
            let choice = choose(&dets, k);
            match choice {
                Choice::NotFound => self.not_found += 1,
                Choice::Ambiguous { .. } => self.ambiguous += 1,
                Choice::Found(_) => {}
            }
            self.scores.push(MaskScore::of(&choice, truth));
        }
        Ok(())
    }

    /// The row of `task` in `style` so far.
    pub fn row(&self, task: &str, style: ImageStyle) -> EvalRow {
        let n = self.scores.len();
        let mut errors: Vec<f64> = self.scores.iter().filter_map(|s| s.centroid_error_px).collect();
        errors.sort_by(f64::total_cmp);
        let mean = |v: &[f64]| if v.is_empty() { 0.0 } else { v.iter().sum::<f64>() / v.len() as f64 };
        let ious: Vec<f64> = self.scores.iter().map(|s| s.iou).collect();
        EvalRow {
            task: task.to_string(),
            style,
            objects: n,
            found: n - self.not_found,
            not_found: self.not_found,
            ambiguous: self.ambiguous,
            mean_iou: mean(&ious),
            iou_at_least_0_8: if n == 0 { 0.0 } else { ious.iter().filter(|v| **v >= 0.8).count() as f64 / n as f64 },
            mean_centroid_error_px: mean(&errors),
            p95_centroid_error_px: errors
                .get(((errors.len() as f64 * 0.95).ceil() as usize).saturating_sub(1))
                .copied()
                .unwrap_or(0.0),
            ms_per_image: if self.images == 0 { 0.0 } else { self.seconds * 1000.0 / self.images as f64 },
        }
    }
}

/// A scene of the evaluation could not be rendered or segmented.
#[derive(Debug, thiserror::Error)]
#[error("{task} seed {seed}: {source}")]
pub struct EvalError {
    /// The task.
    pub task: String,
    /// The scene's seed.
    pub seed: u64,
    /// What failed: the task's reset or the segmenter.
    pub source: PluginError,
}

/// `seg` measured on scenes `seeds` of the task of `env` rendered in `style`; `done` is called
/// after each image.
pub fn evaluate(
    env: &mut Env,
    renderer: &Renderer,
    seg: &mut dyn Segmenter,
    seeds: std::ops::Range<u64>,
    style: ImageStyle,
    done: &mut dyn FnMut(),
) -> Result<EvalRow, EvalError> {
    let task = env.info().name.clone();
    let specs = env.info().objects.clone();
    let mut acc = Evaluation::default();
    for seed in seeds {
        let at = |source| EvalError { task: task.clone(), seed, source };
        let li = labelled_scene(env, renderer, &specs, seed, style).map_err(at)?;
        acc.image(seg, &li.image, &li.prompts, &li.truths).map_err(at)?;
        done();
    }
    Ok(acc.row(&task, style))
}
