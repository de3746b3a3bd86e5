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

/// How a tracked object's image centroid becomes the position a policy sees.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum ObjectPositions {
    /// f_phi of the centroid (the paper's L2D2, and every method but L2D2-A).
    #[default]
    Mapping,
    /// Where the centroid's ray meets the object's resting centre height (robot-frame z, one
    /// per tracked object), L2D2-A's: objects rest on known surfaces, while f_phi, grounded on
    /// the tool's positions in the air, puts a table pixel anywhere along its ray (a cube on
    /// the table at 0.45 m up, measured on a folder of 10 drawings and 2 physical
    /// demonstrations). A ray that misses that height in front of the camera falls back to f_phi.
    Resting(Vec<f64>),
}

impl ObjectPositions {
    /// Each tracked object resting on the table: its centre half its height above the top.
    pub fn on_table(table_top_z: f64, specs: &[ObjectSpec], tracked: &[usize]) -> Self {
        Self::Resting(tracked.iter().map(|&i| table_top_z + specs[i].shape.half_extents().z).collect())
    }

    /// The position of tracked object `k` whose centroid is at `pixel`.
    pub fn locate(
        &self,
        k: usize,
        pixel: &Pixel,
        camera: &Camera,
        mapping: &MappingNet,
        scratch: &mut MapScratch,
    ) -> Point3<f64> {
        if let Self::Resting(heights) = self
            && let Some(z) = heights.get(k)
            && let Some(p) = camera.ray_at_height(pixel, *z)
        {
            return p;
        }
        mapping.map(pixel, scratch).0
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
    positions: ObjectPositions,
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
            positions: ObjectPositions::Mapping,
        }
    }

    /// Perception whose features place objects by `positions` (f_phi unless told).
    pub fn with_positions(mut self, positions: ObjectPositions) -> Self {
        self.positions = positions;
        self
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

    /// Features of the last observation: centroid and its position (f_phi of it, or as
    /// [`Perception::with_positions`] says) per tracked object.
    pub fn features(&mut self, mapping: &MappingNet) -> Vec<ObjectFeature> {
        let mut out = Vec::with_capacity(self.last.len());
        for (k, p) in self.last.iter().enumerate() {
            let position = self.positions.locate(k, p, &self.camera, mapping, &mut self.scratch);
            out.push(ObjectFeature { pixel: *p, position });
        }
        out
    }
}

fn project_or_centre(camera: &Camera, p: &Point3<f64>) -> Pixel {
    camera.project(p).pixel().unwrap_or(Pixel::new(camera.intrinsics.cx, camera.intrinsics.cy))
}

#[cfg(test)]
mod tests {
    use super::*;
    use l2d2_core::scene::Scene;
    use l2d2_core::world::Shape;
    use l2d2_learn::mapping::{MappingConfig, PixelPairs};

    /// Resting objects come back where they are from their pixel alone; the others, and an
    /// object the heights do not cover, by f_phi.
    #[test]
    fn a_resting_object_is_placed_on_its_ray_at_its_resting_height() {
        let scene = Scene::builtin_default();
        let (_, camera) = scene.drawing_camera().unwrap();
        let cell = scene.workcell();
        let spec = |name: &str, size: [f64; 3]| ObjectSpec {
            name: name.into(),
            prompt: name.into(),
            shape: Shape::Box { size },
            color: [200, 40, 40],
            movable: true,
        };
        let specs = [spec("cube", [0.05, 0.05, 0.05]), spec("slab", [0.2, 0.1, 0.02]), spec("tall", [0.04, 0.04, 0.3])];
        let positions = ObjectPositions::on_table(cell.table_top_z, &specs, &[0, 2]);
        assert_eq!(positions, ObjectPositions::Resting(vec![cell.table_top_z + 0.025, cell.table_top_z + 0.15]));
        let mapping = MappingNet::train(
            &PixelPairs::synthetic(&camera, &scene.workspace, 500, 1),
            &MappingConfig { steps: 20, ..MappingConfig::default() },
            Some(&scene.workspace),
            1,
        )
        .unwrap();
        let mut scratch = MapScratch::default();
        for (x, y) in [(-0.3, 0.45), (0.0, 0.6), (0.25, 0.9)] {
            let (cube, tall) =
                (Point3::new(x, y, cell.table_top_z + 0.025), Point3::new(x, y, cell.table_top_z + 0.15));
            let px = camera.project(&cube).pixel().unwrap();
            let at = positions.locate(0, &px, &camera, &mapping, &mut scratch);
            assert!((at - cube).norm() < 1e-9, "{cube} came back at {at}");
            let px = camera.project(&tall).pixel().unwrap();
            assert!((positions.locate(1, &px, &camera, &mapping, &mut scratch) - tall).norm() < 1e-9);
            // Past the heights given, and without any: f_phi of the pixel.
            let by_mapping = mapping.map(&px, &mut scratch).0;
            assert_eq!(positions.locate(2, &px, &camera, &mapping, &mut scratch), by_mapping);
            assert_eq!(ObjectPositions::Mapping.locate(0, &px, &camera, &mapping, &mut scratch), by_mapping);
        }
        // Perception's features use them.
        let mut p =
            Perception::new(PerceptionMode::Projected { noise_px: 0.0 }, camera, None, None, &specs, vec![0], 3)
                .with_positions(ObjectPositions::on_table(cell.table_top_z, &specs, &[0]));
        let cube = ObjectState::resting(l2d2_core::spatial::Pose::translation(0.1, 0.7, cell.table_top_z + 0.025));
        p.observe(&[0.0; 6], 0.0, &specs, &[cube, cube, cube]).unwrap();
        let f = p.features(&mapping);
        assert!((f[0].position - cube.position()).norm() < 1e-9, "{:?}", f[0]);
    }
}
