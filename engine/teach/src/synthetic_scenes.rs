//! The reproduction's synthetic images (paper Section 4.1): one rendered scene per job is
//! segmented, and for every drawing its movable objects are moved in the image by
//! [`l2d2_workcell::synth`]. The drawer takes the image to show each moved object on the table plane at
//! the height it had, where its moved pixels are; aggregation takes the object pixels the
//! synthetic image recorded.

use nalgebra::Point3;

use crate::error::EngineError;
use crate::scenes::{RenderedScene, SegmentedScene, render_and_segment};
use l2d2_core::camera::{Camera, Pixel};
use l2d2_core::world::ObjectState;
use l2d2_plugin::Segmenter;
use l2d2_workcell::render::raster::{INSTANCE_ROBOT, object_instance};
use l2d2_workcell::render::{Canvas, Renderer};
use l2d2_workcell::segmentation::{Choice, Mask, choose};
use l2d2_workcell::sim::Env;
use l2d2_workcell::synth::{SourceObject, Synthesizer, table_corners, table_region};

/// Synthetic variations of one rendered scene, and the scenes they show.
pub struct SyntheticScenes {
    synth: Synthesizer,
    camera: Camera,
    /// The source scene's objects.
    source: Vec<ObjectState>,
    /// The object index of each object the synthesiser moves.
    moved: Vec<usize>,
    tracked: Vec<usize>,
    /// Where the segmenter found each tracked object in the source image.
    source_pixels: Vec<Pixel>,
}

impl SyntheticScenes {
    /// Renders the scene of `source_seed` from `camera` and segments its tracked objects; the
    /// movable ones will be moved, the fixed ones stay and are kept clear of, as the arm is.
    pub fn new(
        env: &mut Env,
        scene: &l2d2_core::scene::Scene,
        renderer: &Renderer,
        segmenter: &mut dyn Segmenter,
        camera: &Camera,
        source_seed: u64,
    ) -> Result<Self, EngineError> {
        let specs = env.info().objects.clone();
        let SegmentedScene { canvas, obs, tracked, prompts, detections: dets } =
            render_and_segment(env, renderer, segmenter, source_seed)?;
        let img = canvas.to_rgba();
        let (w, h) = (canvas.width, canvas.height);
        let mut keep_out = Mask { width: w, height: h, data: canvas.instance_pixels(INSTANCE_ROBOT) };
        let mut objects = Vec::new();
        let mut moved = Vec::new();
        let mut source_pixels = Vec::new();
        let source = |why: String| {
            EngineError::Teaching(format!("the synthetic images' source scene (seed {source_seed}): {why}"))
        };
        for (k, &j) in tracked.iter().enumerate() {
            let d = match choose(&dets, k) {
                Choice::Found(d) => d,
                Choice::NotFound => return Err(source(format!("the segmenter found no \"{}\"", prompts[k]))),
                Choice::Ambiguous { .. } => {
                    return Err(source(format!("\"{}\" is ambiguous: two objects answer it", prompts[k])));
                }
            };
            source_pixels.push(d.centroid);
            if specs[j].movable {
                objects.push(SourceObject { prompt: prompts[k].clone(), mask: d.mask.clone() });
                moved.push(j);
            } else {
                for (o, m) in keep_out.data.iter_mut().zip(&d.mask.data) {
                    *o |= *m;
                }
            }
        }
        // Untracked objects (a spoon in the gripper) stay where they are, as the arm does.
        for j in (0..obs.objects.len()).filter(|j| !tracked.contains(j)) {
            for (o, m) in keep_out.data.iter_mut().zip(canvas.instance_pixels(object_instance(j))) {
                *o |= m;
            }
        }
        let (table, footprint) = table_corners(scene);
        let region = table_region(camera, &table, &footprint);
        let synth = Synthesizer::new(&img, objects, &region, &keep_out, None).map_err(|e| source(e.to_string()))?;
        Ok(Self { synth, camera: *camera, source: obs.objects, moved, tracked, source_pixels })
    }

    /// The synthetic image of `seed`, the episode started in the scene it shows, and the
    /// object pixels it recorded.
    pub fn scene(&self, env: &mut Env, seed: u64) -> Result<RenderedScene, EngineError> {
        let out = self.synth.sample(seed).map_err(|e| EngineError::Teaching(format!("synthetic image {seed}: {e}")))?;
        let mut objects = self.source.clone();
        let mut object_pixels = self.source_pixels.clone();
        for (p, &j) in out.objects.iter().zip(&self.moved) {
            let from = objects[j].position();
            let seen = self.camera.project(&from).pixel().ok_or_else(|| {
                EngineError::Teaching(format!("synthetic image {seed}: object {j} is not in front of the camera"))
            })?;
            let to = Pixel::new(seen.u + p.offset[0] as f64, seen.v + p.offset[1] as f64);
            let at = on_plane(&self.camera, &to, from.z).ok_or_else(|| {
                EngineError::Teaching(format!(
                    "synthetic image {seed}: the ray through ({:.0}, {:.0}) misses the table",
                    to.u, to.v
                ))
            })?;
            objects[j].pose.translation.vector = at.coords;
            if let Some(k) = self.tracked.iter().position(|&t| t == j) {
                object_pixels[k] = Pixel::new(p.centroid[0], p.centroid[1]);
            }
        }
        let obs = env.reset_with(objects)?;
        Ok(RenderedScene { canvas: Canvas::from_rgba(&out.image), obs, tracked: self.tracked.clone(), object_pixels })
    }
}

/// Where the camera ray through `pixel` meets the horizontal plane at height `z`.
fn on_plane(camera: &Camera, pixel: &Pixel, z: f64) -> Option<Point3<f64>> {
    let eye = camera.eye();
    let dir = camera.unproject(pixel, 1.0) - eye;
    if dir.z.abs() < 1e-9 {
        return None;
    }
    let t = (z - eye.z) / dir.z;
    (t > 0.0).then(|| eye + dir * t)
}

#[cfg(test)]
mod tests;
