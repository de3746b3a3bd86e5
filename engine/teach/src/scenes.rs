//! Scenes shown to a teacher: sampled, rendered and segmented ([`render_scene`]), drawn on by
//! the simulated drawer ([`draw_on`]) and written into a teaching folder
//! ([`record_drawing`]); [`SceneSource`] gives a run's images, rendered or synthetic. `l2d2
//! draw`, the web app and the reproduction all make their drawings here.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::error::EngineError;
use crate::method::{DrawnScene, Intent};
use crate::synthetic_scenes::SyntheticScenes;
use crate::teacher::{DrawerProfile, TimeModel, draw_with_keypoints};
use crate::teaching::{ImageMeta, TeachingError, TeachingFolder};
use l2d2_core::camera::Camera;
use l2d2_core::rng::Rng;
use l2d2_core::sketch::ImageRef;
use l2d2_core::world::GripperAction;
use l2d2_plugin::Segmenter;
use l2d2_workcell::perception::tracked_objects;
use l2d2_workcell::render::{Pose3d, Renderer};
use l2d2_workcell::sim::Env;
use l2d2_workcell::workbench::Workbench;

/// Where the images the drawings are made on come from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImageSource {
    /// A freshly sampled scene rendered for every drawing.
    #[default]
    Rendered,
    /// One rendered scene per job, its objects moved in the image for every drawing
    /// (Section 4.1; [`crate::synthetic_scenes`]).
    Synthetic,
}

impl ImageSource {
    /// The other source.
    pub fn other(self) -> Self {
        match self {
            Self::Rendered => Self::Synthetic,
            Self::Synthetic => Self::Rendered,
        }
    }

    /// The name in reports and on the command line.
    pub fn label(&self) -> &'static str {
        match self {
            Self::Rendered => "rendered",
            Self::Synthetic => "synthetic",
        }
    }
}

/// Writes a drawing with its image and the image's metadata into `folder` (named by the
/// image id), with the time the time model gives it; the name.
pub fn record_drawing(
    folder: &TeachingFolder,
    specs: &[l2d2_core::world::ObjectSpec],
    seed: u64,
    sd: &SceneDrawing,
    time: &TimeModel,
) -> Result<String, TeachingError> {
    let name = sd.drawn.drawing.image.id.clone();
    let size = (sd.canvas.width, sd.canvas.height);
    let meta = ImageMeta::rendered(size, seed, specs, &sd.tracked, &sd.drawn.object_pixels, &sd.objects);
    folder.save_image(&name, &sd.canvas.rgb_bytes(), &meta)?;
    folder.save_drawing(&name, &sd.drawn.drawing, Some(time.drawing_s(&sd.drawn.drawing)))?;
    Ok(name)
}

/// A drawing with the image it was made on.
pub struct SceneDrawing {
    /// The drawing and what perception found in the image.
    pub drawn: DrawnScene,
    /// The image.
    pub canvas: l2d2_workcell::render::Canvas,
    /// Every object's state in the scene shown.
    pub objects: Vec<l2d2_core::world::ObjectState>,
    /// The tracked objects, in the order of `drawn.object_pixels`.
    pub tracked: Vec<usize>,
}

/// The image of a freshly sampled scene and what perception found in it.
pub struct RenderedScene {
    /// The image.
    pub canvas: l2d2_workcell::render::Canvas,
    /// The scene as reset.
    pub obs: l2d2_workcell::sim::Observation,
    /// The tracked objects.
    pub tracked: Vec<usize>,
    /// Where perception found each tracked object (in `tracked` order).
    pub object_pixels: Vec<l2d2_core::camera::Pixel>,
}

/// A freshly sampled scene's image and the segmenter's detections of its tracked objects.
pub struct SegmentedScene {
    /// The image.
    pub canvas: l2d2_workcell::render::Canvas,
    /// The scene as reset.
    pub obs: l2d2_workcell::sim::Observation,
    /// The tracked objects.
    pub tracked: Vec<usize>,
    /// Their prompts, in `tracked` order (the detections' prompt indices).
    pub prompts: Vec<String>,
    /// What the segmenter found.
    pub detections: Vec<l2d2_plugin::Detection>,
}

/// The scene of `seed` sampled, rendered by `renderer` and segmented for its tracked objects.
pub fn render_and_segment(
    env: &mut l2d2_workcell::sim::Env,
    renderer: &Renderer,
    segmenter: &mut dyn l2d2_plugin::Segmenter,
    seed: u64,
) -> Result<SegmentedScene, EngineError> {
    let specs = env.info().objects.clone();
    let obs = env.reset(seed)?;
    let tracked = tracked_objects(&obs.objects);
    let canvas = renderer.render(&Pose3d {
        q: &obs.q,
        gripper_opening: obs.robot.gripper_opening,
        specs: &specs,
        objects: &obs.objects,
    });
    let prompts: Vec<String> = tracked.iter().map(|&j| specs[j].prompt.clone()).collect();
    let detections = segmenter.segment(&canvas.to_rgba(), &prompts)?;
    Ok(SegmentedScene { canvas, obs, tracked, prompts, detections })
}

/// The scene of `seed` sampled and rendered from `camera`, its tracked objects found by
/// `segmenter` (the projected centre where it finds nothing): the image a person draws on.
pub fn render_scene(
    env: &mut l2d2_workcell::sim::Env,
    renderer: &Renderer,
    segmenter: &mut dyn l2d2_plugin::Segmenter,
    camera: &Camera,
    seed: u64,
) -> Result<RenderedScene, EngineError> {
    let SegmentedScene { canvas, obs, tracked, detections: dets, .. } =
        render_and_segment(env, renderer, segmenter, seed)?;
    let object_pixels = tracked
        .iter()
        .enumerate()
        .map(|(k, &j)| {
            l2d2_workcell::segmentation::choose(&dets, k)
                .best()
                .map(|d| d.centroid)
                .or_else(|| camera.project(&obs.objects[j].position()).pixel())
                .unwrap_or(l2d2_core::camera::Pixel::new(camera.intrinsics.cx, camera.intrinsics.cy))
        })
        .collect();
    Ok(RenderedScene { canvas, obs, tracked, object_pixels })
}

/// The drawer's drawing on an image of a scene (rendered or synthetic), the episode started in
/// the scene the image shows. The plan is then carried out, only to measure what the drawing
/// meant (`DrawnScene::intent`).
pub fn draw_on(
    env: &mut l2d2_workcell::sim::Env,
    shown: RenderedScene,
    camera: &Camera,
    drawer: &DrawerProfile,
    task: &str,
    seed: u64,
    rng: &mut Rng,
) -> Result<SceneDrawing, EngineError> {
    let RenderedScene { canvas, obs, tracked, object_pixels } = shown;
    let cell = *env.sim.workcell();
    let plan = env.task.expert_plan(&cell, &obs.robot, &obs.objects)?;
    let start = GripperAction::holding(obs.robot.gripper_closed);
    let image =
        ImageRef { id: format!("{task}-{seed}"), width: camera.intrinsics.width, height: camera.intrinsics.height };
    let (drawing, keyed) = draw_with_keypoints(drawer, camera, image, &obs.robot.tcp, start, &plan, rng)
        .map_err(|e| EngineError::Teaching(format!("the simulated drawer failed on {task} seed {seed}: {e}")))?;
    let keypoints = keyed.iter().zip(&plan).map(|(&i, k)| (i, k.tcp.translation.vector.z - cell.table_top_z)).collect();
    let untracked = (0..obs.objects.len()).filter(|j| !tracked.contains(j)).map(|j| (j, obs.objects[j])).collect();
    // For the diagnostics only: where the plan works the gripper, and how far the first
    // tracked object goes when the plan is carried out.
    let mut gripper_points = Vec::new();
    let mut state = start;
    for k in &plan {
        if k.gripper != state {
            gripper_points.push(Point3::from(k.tcp.translation.vector));
            state = k.gripper;
        }
    }
    let before = tracked.first().map(|&j| obs.objects[j].position());
    l2d2_workcell::sim::expert::run_expert_with(env, obs.objects.clone())?;
    let after = tracked.first().map(|&j| env.sim.state().objects[j].position());
    let object_travel_m = before.zip(after).map(|(a, b)| (b - a).norm()).unwrap_or(0.0);
    let drawn = DrawnScene {
        drawing,
        object_pixels,
        untracked,
        scene: obs.objects.clone(),
        intent: Intent { gripper_points, object_travel_m, keypoints },
    };
    Ok(SceneDrawing { drawn, canvas, objects: obs.objects, tracked })
}

/// Where the images a teacher draws on come from, for one task: a fresh render of every
/// scene ([`ImageSource::Rendered`]), or one source scene's objects moved in its image per
/// seed ([`ImageSource::Synthetic`]; the source is rendered and segmented on first use).
/// `l2d2 draw`, the web app's image queue and the reproduction's teaching all take their
/// images from one.
pub struct SceneSource<'a> {
    bench: &'a Workbench,
    renderer: Renderer,
    camera: Camera,
    images: ImageSource,
    source_seed: u64,
    synthetic: Option<SyntheticScenes>,
}

impl<'a> SceneSource<'a> {
    /// Images from `camera` of `bench`'s scene, from `images`; a synthetic run moves the
    /// objects of the scene of `source_seed`.
    pub fn new(bench: &'a Workbench, camera: Camera, images: ImageSource, source_seed: u64) -> Self {
        let renderer = Renderer::new(bench.scene(), camera);
        Self { bench, renderer, camera, images, source_seed, synthetic: None }
    }

    /// The renderer of the images.
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// The image of scene `seed` (the episode of `env` started in the scene it shows) and
    /// where `segmenter` found its tracked objects.
    pub fn show(
        &mut self,
        env: &mut Env,
        segmenter: &mut dyn Segmenter,
        seed: u64,
    ) -> Result<RenderedScene, EngineError> {
        match self.images {
            ImageSource::Rendered => render_scene(env, &self.renderer, segmenter, &self.camera, seed),
            ImageSource::Synthetic => {
                let synthetic = match self.synthetic.take() {
                    Some(s) => s,
                    None => SyntheticScenes::new(
                        env,
                        self.bench.scene(),
                        &self.renderer,
                        segmenter,
                        &self.camera,
                        self.source_seed,
                    )?,
                };
                let shown = synthetic.scene(env, seed);
                self.synthetic = Some(synthetic);
                shown
            }
        }
    }

    /// The drawer's drawing on the image of scene `seed` ([`SceneSource::show`], then
    /// [`draw_on`]).
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &mut self,
        env: &mut Env,
        segmenter: &mut dyn Segmenter,
        drawer: &DrawerProfile,
        task: &str,
        seed: u64,
        rng: &mut Rng,
    ) -> Result<SceneDrawing, EngineError> {
        let shown = self.show(env, segmenter, seed)?;
        draw_on(env, shown, &self.camera, drawer, task, seed, rng)
    }
}
