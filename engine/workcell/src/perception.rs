//! Perception for policies: where each tracked object appears in the drawing camera's image,
//! and f_phi of that. Two modes: the image path (render the camera image, run the segmenter
//! plugin on it, take the detection centroid) and a fast mode for large sweeps (project the
//! object's true centre and add pixel noise, standing in for detection error).

use nalgebra::Point3;

use crate::render::{Pose3d, Renderer};
use l2d2_core::camera::{Camera, Pixel};
use l2d2_core::demo::ObjectFeature;
use l2d2_core::rng::Rng;
use l2d2_core::world::{ObjectSpec, ObjectState};
use l2d2_learn::mapping::{MapScratch, MappingNet};
use l2d2_plugin::{PluginError, Segmenter};

/// How object features are obtained.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PerceptionMode {
    /// Render the image (at `width` pixels across) every `every_steps` control steps and run
    /// the segmenter on it.
    Image {
        /// Render width (height follows the camera's aspect ratio).
        width: u32,
        /// Control steps between images.
        every_steps: usize,
    },
    /// Project the true object centre and add Gaussian pixel noise (per axis, full-resolution
    /// pixels), every control step.
    Projected {
        /// Noise standard deviation, pixels.
        noise_px: f64,
    },
}

impl PerceptionMode {
    /// The mode's name for reports.
    pub fn label(&self) -> String {
        match self {
            Self::Image { width, every_steps } => {
                format!("image ({width} px wide, segmenter every {every_steps} steps)")
            }
            Self::Projected { noise_px } => format!("projected centres + {noise_px} px noise"),
        }
    }
}

/// Which objects a policy tracks: the task's objects that do not start in the gripper (a held
/// spoon moves with the TCP, which the state already has).
pub fn tracked_objects(initial: &[ObjectState]) -> Vec<usize> {
    (0..initial.len()).filter(|&i| !initial[i].held).collect()
}

/// A perception pipeline for one episode.
pub struct Perception<'a> {
    mode: PerceptionMode,
    camera: Camera,
    renderer: Option<Renderer>,
    segmenter: Option<&'a mut dyn Segmenter>,
    prompts: Vec<String>,
    tracked: Vec<usize>,
    rng: Rng,
    last: Vec<Pixel>,
    step: usize,
    scratch: MapScratch,
}

impl<'a> Perception<'a> {
    /// Perception through `camera` (the drawing camera, full resolution). The image mode needs
    /// a renderer of the scene and a segmenter.
    pub fn new(
        mode: PerceptionMode,
        camera: Camera,
        renderer: Option<Renderer>,
        segmenter: Option<&'a mut dyn Segmenter>,
        specs: &[ObjectSpec],
        tracked: Vec<usize>,
        seed: u64,
    ) -> Self {
        let prompts = tracked.iter().map(|&i| specs[i].prompt.clone()).collect();
        let renderer = match (mode, renderer) {
            (PerceptionMode::Image { width, .. }, Some(r)) => Some(r.with_camera(camera.with_width(width))),
            _ => None,
        };
        Self {
            mode,
            camera,
            renderer,
            segmenter,
            prompts,
            last: Vec::new(),
            tracked,
            rng: Rng::derive(seed, "perception"),
            step: 0,
            scratch: MapScratch::default(),
        }
    }

    /// The tracked objects' image centroids (full-resolution pixels) for the current state.
    /// Objects the segmenter misses keep their last centroid.
    pub fn observe(
        &mut self,
        q: &[f64],
        gripper_opening: f64,
        specs: &[ObjectSpec],
        objects: &[ObjectState],
    ) -> Result<&[Pixel], PluginError> {
        let first = self.last.is_empty();
        if first {
            self.last = self.tracked.iter().map(|&i| project_or_centre(&self.camera, &objects[i].position())).collect();
        }
        match self.mode {
            PerceptionMode::Projected { noise_px } => {
                for (k, &i) in self.tracked.iter().enumerate() {
                    let p = project_or_centre(&self.camera, &objects[i].position());
                    self.last[k] =
                        Pixel::new(p.u + self.rng.gaussian(0.0, noise_px), p.v + self.rng.gaussian(0.0, noise_px));
                }
            }
            PerceptionMode::Image { every_steps, .. } => {
                if (first || self.step.is_multiple_of(every_steps.max(1)))
                    && let (Some(r), Some(seg)) = (&self.renderer, self.segmenter.as_deref_mut())
                {
                    {
                        let canvas = r.render(&Pose3d { q, gripper_opening, specs, objects });
                        let img = canvas.to_rgba();
                        let dets = seg.segment(&img, &self.prompts)?;
                        let sx = f64::from(self.camera.intrinsics.width) / f64::from(canvas.width);
                        let sy = f64::from(self.camera.intrinsics.height) / f64::from(canvas.height);
                        for k in 0..self.tracked.len() {
                            // An ambiguous prompt takes its best detection: the rollout goes on.
                            if let Some(d) = crate::segmentation::choose(&dets, k).best() {
                                self.last[k] = Pixel::new(d.centroid.u * sx, d.centroid.v * sy);
                            }
                        }
                    }
                }
            }
        }
        self.step += 1;
        Ok(&self.last)
    }

    /// The tracked objects (indices into the task's objects).
    pub fn tracked(&self) -> &[usize] {
        &self.tracked
    }

    /// Features of the last observation: centroid and f_phi(centroid) per tracked object.
    pub fn features(&mut self, mapping: &MappingNet) -> Vec<ObjectFeature> {
        let mut out = Vec::with_capacity(self.last.len());
        for p in &self.last {
            let (position, _) = mapping.map(p, &mut self.scratch);
            out.push(ObjectFeature { pixel: *p, position });
        }
        out
    }
}

fn project_or_centre(camera: &Camera, p: &Point3<f64>) -> Pixel {
    camera.project(p).pixel().unwrap_or(Pixel::new(camera.intrinsics.cx, camera.intrinsics.cy))
}
