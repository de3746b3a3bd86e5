//! The short-horizon experiment (paper Section 5.1): Lift and Push, taught by L2D2, L2D2-D,
//! Teleop and Teleop-min with the same demonstration budget, each policy evaluated on the same
//! held-out configurations over several training seeds.

use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use super::baseline_method::BaselineReport;
use super::rollout::{RolloutConfig, RolloutOutcome, rollout};
use l2d2_core::camera::Camera;
use l2d2_core::demo::ImageSize;
use l2d2_core::rng::Rng;
use l2d2_core::scene::Scene;
use l2d2_core::sketch::{ImageRef, Smoothing};
use l2d2_core::world::GripperAction;
use l2d2_learn::mapping::{MappingConfig, MappingReport};
use l2d2_learn::policy::PolicyConfig;
use l2d2_plugin::PluginError;
use l2d2_teach::error::EngineError;
use l2d2_teach::method::{DrawnScene, Intent, Method, MethodId, ReconstructionDiagnostics, TeachingData};
use l2d2_teach::teacher::{DrawerProfile, HeightProfile, OperatorProfile, TimeModel, draw_with_keypoints, teleoperate};
use l2d2_teach::teaching::{ImageMeta, TeachingError, TeachingFolder};
use l2d2_teach::training::TrainSettings;
pub use l2d2_teach::training::{TaskParts, eval_seed, train_mapping};
use l2d2_workcell::perception::{Perception, PerceptionMode, tracked_objects};
use l2d2_workcell::render::{Pose3d, Renderer};
use l2d2_workcell::workbench::Workbench;
use nalgebra::Point3;

/// Everything that defines a run of the experiment (and nothing that does not change its
/// numbers: worker threads, shards and the checkpoint folder stay out of reports).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentConfig {
    /// Experiment name.
    pub experiment: String,
    /// Tasks.
    pub tasks: Vec<String>,
    /// Methods: built in, or baseline plugins by name.
    pub methods: Vec<MethodId>,
    /// Drawings L2D2 and L2D2-D get.
    pub drawings: usize,
    /// Physical demonstrations L2D2 and Teleop-min get.
    pub physical_few: usize,
    /// Physical demonstrations Teleop gets.
    pub physical_all: usize,
    /// Held-out configurations per task.
    pub eval_configs: usize,
    /// Training seeds.
    pub train_seeds: usize,
    /// f_phi.
    pub mapping: MappingConfig,
    /// The policy.
    pub policy: PolicyConfig,
    /// Perception in rollouts and for physical demonstrations.
    pub perception: PerceptionMode,
    /// Perception, described.
    pub perception_label: String,
    /// The drawer.
    pub drawer: DrawerProfile,
    /// The tele-operator.
    pub operator: OperatorProfile,
    /// How the teacher judges heights (RT-Traj's key points).
    #[serde(default = "HeightProfile::expert")]
    pub heights: HeightProfile,
    /// Teaching-time model.
    pub time: TimeModel,
    /// Policy-to-command conversion.
    pub rollout: RolloutConfig,
    /// Stroke smoothing.
    pub smoothing: Smoothing,
    /// Points per demonstration.
    pub points: usize,
    /// Worker threads.
    #[serde(skip, default = "one_thread")]
    pub threads: usize,
    /// Master seed: the first of `master_seeds` consecutive ones.
    pub seed: u64,
    /// Independent repetitions of the whole experiment (new teaching data, new training, new
    /// held-out configurations), master seeds `seed..seed + master_seeds`. Claims are judged
    /// on the spread across them: the rollouts of one policy are not independent samples.
    pub master_seeds: usize,
    /// Segmenter plugin for image perception and for the drawings' object centroids.
    pub segmenter: String,
    /// Also evaluate one L2D2 policy with both perception modes.
    pub perception_check: bool,
    /// The images the drawer draws on.
    #[serde(default)]
    pub images: ImageSource,
    /// Also teach L2D2 from drawings on the other kind of image in every job (the same
    /// physical demonstrations and held-out configurations), for the report's comparison of
    /// synthetic and rendered images.
    #[serde(default)]
    pub image_check: bool,
    /// A user study's participants (`--experiment user-study`): each method learns from
    /// every participant's demonstrations, pooled, instead of one teacher's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study: Option<super::user_study::StudyConfig>,
    /// Save every trained policy and mapping here (burn records with their configs).
    #[serde(skip)]
    pub checkpoints: Option<std::path::PathBuf>,
    /// Draw the first sketches of every baseline run here (`reproduce --trace-baselines`):
    /// demonstrated, reconstructed and recorded paths, one PNG a run.
    #[serde(skip)]
    pub trace_baselines: Option<std::path::PathBuf>,
}

impl ExperimentConfig {
    /// The paper's protocol: 50 drawings + 10 physical (L2D2), 60 physical (Teleop), 60
    /// sketches (RT-Traj), 60 demonstrations drawn in two views (S2S, 120 drawings), 10
    /// held-out configurations, 3 training seeds.
    pub fn short_horizon() -> Self {
        // The training settings are the engine's defaults, which the product trains with too.
        let TrainSettings { mapping, policy, perception, smoothing, points, segmenter, time } =
            TrainSettings::default();
        Self {
            experiment: "short-horizon".into(),
            tasks: vec!["lift".into(), "push".into()],
            methods: Method::PAPER
                .iter()
                .map(|&m| MethodId::from(m))
                .chain(l2d2_teach::method::PAPER_BASELINES.iter().map(|(name, _)| MethodId::Baseline((*name).into())))
                .collect(),
            drawings: 50,
            physical_few: 10,
            physical_all: 60,
            eval_configs: 10,
            train_seeds: 3,
            mapping,
            policy,
            perception,
            perception_label: String::new(),
            drawer: DrawerProfile::expert(),
            operator: OperatorProfile::expert(),
            heights: HeightProfile::expert(),
            time,
            rollout: RolloutConfig::default(),
            smoothing,
            points,
            threads: 2,
            seed: 0,
            master_seeds: 1,
            segmenter,
            perception_check: true,
            images: ImageSource::Synthetic,
            image_check: true,
            study: None,
            checkpoints: None,
            trace_baselines: None,
        }
        .labelled()
    }

    /// The long-horizon experiment (Section 5.3): Set-table (push the bowl to the centre, then
    /// pick the can and place it next to the bowl), L2D2 with 100 drawings + 25 physical
    /// against Teleop with 125 physical, 10 held-out configurations, 3 training seeds.
    pub fn long_horizon() -> Self {
        Self {
            experiment: "long-horizon".into(),
            tasks: vec!["set-table".into()],
            methods: vec![Method::L2d2.into(), Method::Teleop.into()],
            drawings: 100,
            physical_few: 25,
            physical_all: 125,
            ..Self::short_horizon()
        }
        .labelled()
    }

    /// The user study (Section 5.2): Pick-and-Place and Scooping, 12 simulated first-time
    /// users (novice drawer, tele-operator and height typist, each person at their own
    /// distance from the expert, with a practice effect), 5 demonstrations each per method
    /// (Teleop 5 physical, RT-Traj 5 sketches, S2S 5 sketches in two views, L2D2 4 drawings + 1
    /// physical) in a Latin-square order, pooled across users; 10 held-out configurations, 3
    /// training seeds.
    pub fn user_study() -> Self {
        let study = super::user_study::StudyConfig::default();
        Self {
            experiment: "user-study".into(),
            tasks: vec!["pick-place".into(), "scoop".into()],
            methods: [Method::L2d2, Method::Teleop]
                .into_iter()
                .map(MethodId::from)
                .chain(l2d2_teach::method::PAPER_BASELINES.iter().map(|(name, _)| MethodId::Baseline((*name).into())))
                .collect(),
            drawings: study.users * study.l2d2_drawings,
            physical_few: study.users * (study.demos_per_method - study.l2d2_drawings),
            physical_all: study.users * study.demos_per_method,
            drawer: DrawerProfile::novice(),
            operator: OperatorProfile::novice(),
            heights: HeightProfile::novice(),
            study: Some(study),
            // Participants draw on rendered images of the scenes they also tele-operate.
            images: ImageSource::Rendered,
            image_check: false,
            ..Self::short_horizon()
        }
        .labelled()
    }

    /// A smaller run with the same protocol shape (fewer training steps, one seed fewer,
    /// projected perception) for a first look in a couple of minutes.
    pub fn quick() -> Self {
        Self::short_horizon().quickened()
    }

    /// This protocol with fewer training steps, one training seed fewer and projected
    /// perception.
    pub fn quickened(self) -> Self {
        let mut c = self;
        c.train_seeds = 2;
        c.mapping.steps = 1500;
        c.policy.steps = 1500;
        c.perception = PerceptionMode::Projected { noise_px: 1.5 };
        c.perception_check = false;
        c.labelled()
    }

    /// Updates the perception label.
    pub fn labelled(mut self) -> Self {
        self.perception_label = self.perception.label();
        self
    }
}

fn one_thread() -> usize {
    1
}

/// Where the images the drawings are made on come from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImageSource {
    /// A freshly sampled scene rendered for every drawing.
    #[default]
    Rendered,
    /// One rendered scene per job, its objects moved in the image for every drawing
    /// (Section 4.1; [`super::synthetic_scenes`]).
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

/// One master seed's figures for one method on one task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedResult {
    /// The master seed.
    pub seed: u64,
    /// Mean success over its training seeds and held-out configurations.
    pub success_mean: f64,
    /// Mean modelled teaching time over its training seeds, s.
    pub teaching_time_s: f64,
}

/// The outcome of one method on one task (all training seeds).
#[derive(Debug, Clone, Serialize)]
pub struct MethodResult {
    /// Task.
    pub task: String,
    /// Method.
    pub method: MethodId,
    /// Every rollout (master seeds x training seeds x held-out configurations).
    pub rollouts: Vec<RolloutOutcome>,
    /// Per master seed, in seed order.
    pub seeds: Vec<SeedResult>,
    /// Teaching time per training seed, s.
    pub teaching_time_s: Vec<f64>,
    /// Demonstrations used (drawings, physical).
    pub demonstrations: (usize, usize),
    /// Per training seed, for the drawing methods: how much of the drawings survived
    /// reconstruction.
    pub diagnostics: Vec<ReconstructionDiagnostics>,
    /// Per training seed, for a baseline plugin: its fit and recorded demonstrations.
    pub baselines: Vec<BaselineReport>,
    /// In a user study, per (master seed, training seed): each participant's teaching time.
    pub user_times_s: Vec<(u64, u64, Vec<f64>)>,
}

/// f_phi's quality for one camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraMapping {
    /// Which camera.
    pub camera: String,
    /// Its report.
    pub report: MappingReport,
}

/// Everything the experiment produced.
#[derive(Debug, Clone, Serialize)]
pub struct ExperimentOutcome {
    /// The configuration.
    pub config: ExperimentConfig,
    /// The drawing camera's name.
    pub camera: String,
    /// Per task and method.
    pub results: Vec<MethodResult>,
    /// f_phi on the drawing camera, the PCA-optimal camera and a poor candidate.
    pub mapping: Vec<CameraMapping>,
    /// The image path against the projected mode for the same L2D2 policy (task, method,
    /// success with the image path, success with projected perception).
    pub perception_check: Option<(String, String, f64, f64)>,
    /// With [`ExperimentConfig::image_check`], per job: L2D2 taught on this run's images and
    /// on the other kind.
    pub image_check: Vec<ImageCheckJob>,
    /// Wall-clock seconds.
    pub wall_s: f64,
}

/// One job's L2D2 taught on both kinds of image.
#[derive(Debug, Clone, Serialize)]
pub struct ImageCheckJob {
    /// Task.
    pub task: String,
    /// Master seed.
    pub master: u64,
    /// Success of each rollout of the policy taught on the run's images.
    pub this: Vec<f64>,
    /// The same for the policy taught on the other kind.
    pub other: Vec<f64>,
}

/// Seed of the `i`-th scene of `kind` (1 drawings, 2 physical, 3 the synthetic source, 4 a
/// baseline's training demonstrations) for training seed `train_seed`.
pub(crate) fn scene_seed(train_seed: u64, kind: u64, i: usize) -> u64 {
    1_000_000 * (train_seed + 1) + kind * 100_000 + i as u64
}

/// Produces the teachers' data for one task and training seed: drawings on images of freshly
/// sampled scenes, and tele-operated physical demonstrations.
pub fn teach(
    bench: &Workbench,
    task: &str,
    cfg: &ExperimentConfig,
    train_seed: u64,
) -> Result<TeachingData, EngineError> {
    teach_into(bench, task, cfg, train_seed, None)
}

/// As [`teach`], also writing every image, drawing and physical demonstration into `folder`
/// as `l2d2 draw` and `l2d2 teleop` write them, so the folder holds the reproduction's data.
pub fn teach_into(
    bench: &Workbench,
    task: &str,
    cfg: &ExperimentConfig,
    train_seed: u64,
    folder: Option<&TeachingFolder>,
) -> Result<TeachingData, EngineError> {
    let (_, camera) = bench.drawing_camera()?;
    let camera = &camera;
    let mut env = bench.env(task)?;
    let specs = env.info().objects.clone();
    let renderer = Renderer::new(bench.scene(), *camera);
    let mut segmenter = bench.segmenter(&cfg.segmenter)?;
    let teaching = EngineError::Folder;
    // Drawer and operator draw from streams of their own, so a run without the drawing
    // methods gets the same physical demonstrations as one with them.
    let mut rng = Rng::derive(cfg.seed ^ train_seed, &format!("teach-{task}"));
    // The sketch baselines get drawings of the same scenes by the same person.
    let l2d2_draws = if cfg.methods.iter().any(MethodId::uses_drawings) { cfg.drawings } else { 0 };
    let sketch_draws =
        if cfg.methods.iter().any(|m| matches!(m, MethodId::Baseline(_))) { cfg.physical_all } else { 0 };
    let draws = l2d2_draws.max(sketch_draws);
    let mut drawings = Vec::with_capacity(draws);
    let synthetic = match cfg.images {
        ImageSource::Synthetic if draws > 0 => Some(super::synthetic_scenes::SyntheticScenes::new(
            &mut env,
            bench.scene(),
            &renderer,
            segmenter.as_mut(),
            camera,
            scene_seed(train_seed, 3, 0),
        )?),
        _ => None,
    };
    for i in 0..draws {
        let seed = scene_seed(train_seed, 1, i);
        let sd = match &synthetic {
            None => draw_scene(&mut env, &renderer, segmenter.as_mut(), camera, &cfg.drawer, task, seed, &mut rng)?,
            Some(s) => {
                let shown = s.scene(&mut env, seed)?;
                draw_on(&mut env, shown, camera, &cfg.drawer, task, seed, &mut rng)?
            }
        };
        if let Some(f) = folder {
            record_drawing(f, &specs, seed, &sd, &cfg.time).map_err(teaching)?;
        }
        drawings.push(sd.drawn);
    }
    let mut rng = Rng::derive(cfg.seed ^ train_seed, &format!("teleoperate-{task}"));
    let mut physical = Vec::with_capacity(cfg.physical_all);
    // The first `few` are the same whatever else runs.
    let count = if cfg.methods.contains(&Method::Teleop.into()) {
        cfg.physical_all.max(cfg.physical_few)
    } else {
        cfg.physical_few
    };
    for i in 0..count {
        let seed = scene_seed(train_seed, 2, i);
        let demo = teleoperate(&mut env, seed, &cfg.operator, &mut rng)?;
        if let Some(f) = folder {
            // Named so that the folder's sorted order is the order they were made in.
            f.save_physical(&format!("teleop-{task}-{i:05}"), &demo, Some(seed)).map_err(teaching)?;
        }
        physical.push(demo);
    }
    let sketches = drawings[..sketch_draws].to_vec();
    drawings.truncate(l2d2_draws);
    Ok(TeachingData { drawings, physical, few: cfg.physical_few, sketches, sketch_people: Vec::new() })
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

/// One drawing as a person makes it: the image of [`render_scene`] and the drawer's drawing
/// on it. Returns it with the image it was drawn on. The plan is then carried out, only to
/// measure what the drawing meant (`DrawnScene::intent`).
#[allow(clippy::too_many_arguments)]
pub fn draw_scene(
    env: &mut l2d2_workcell::sim::Env,
    renderer: &Renderer,
    segmenter: &mut dyn l2d2_plugin::Segmenter,
    camera: &Camera,
    drawer: &DrawerProfile,
    task: &str,
    seed: u64,
    rng: &mut Rng,
) -> Result<SceneDrawing, EngineError> {
    let shown = render_scene(env, renderer, segmenter, camera, seed)?;
    draw_on(env, shown, camera, drawer, task, seed, rng)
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

/// What one job produced for one method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobMethod {
    /// The method.
    pub method: MethodId,
    /// Its rollouts on the held-out configurations.
    pub rollouts: Vec<RolloutOutcome>,
    /// Modelled teaching time, s.
    pub teaching_time_s: f64,
    /// Demonstrations it learned from (drawings, physical).
    pub demonstrations: (usize, usize),
    /// For the drawing methods: what survived reconstruction.
    pub diagnostics: Option<ReconstructionDiagnostics>,
    /// Mean success of the same policy under the other perception mode (first job only).
    pub other_perception: Option<f64>,
    /// For L2D2 with [`ExperimentConfig::image_check`]: the rollouts of the policy taught from
    /// drawings on the other kind of image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other_images: Option<Vec<RolloutOutcome>>,
    /// For a baseline plugin: its fit and the demonstrations it recorded.
    #[serde(default)]
    pub baseline: Option<BaselineReport>,
    /// In a user study: each participant's teaching time with this method, s.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub user_times_s: Vec<f64>,
}

/// What one (master seed, task, training seed) job produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobOutcome {
    /// The job's place in [`jobs`].
    pub index: usize,
    /// Master seed.
    pub master: u64,
    /// Task.
    pub task: String,
    /// Training seed.
    pub train_seed: u64,
    /// Every method's outcome, in the configuration's method order.
    pub methods: Vec<JobMethod>,
}

/// One of `count` equal parts of a run's jobs (0-based `index`): job `k` belongs to shard
/// `k % count`, so every shard gets a share of every task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which part, 0-based.
    pub index: usize,
    /// How many parts.
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` (0 <= I < N <= 10000), as a scheduler's array index gives it.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || format!("--shard expects I/N with 0 <= I < N (e.g. 0/8), found '{text}'");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || count > 10_000 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// Whether job `k` is this shard's.
    pub fn has(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

/// Every job of a run, in a fixed order: (master seed, task, training seed).
pub fn jobs(cfg: &ExperimentConfig) -> Vec<(u64, String, u64)> {
    let masters = (0..cfg.master_seeds.max(1) as u64).map(|k| cfg.seed.wrapping_add(k));
    masters
        .flat_map(|m| cfg.tasks.iter().flat_map(move |t| (0..cfg.train_seeds as u64).map(move |s| (m, t.clone(), s))))
        .collect()
}

/// What every job of a run shares.
struct Shared<'a> {
    bench: &'a Workbench,
    camera: &'a Camera,
    cfg: &'a ExperimentConfig,
}

/// One (task, training seed) job: teach, train every method, evaluate.
fn run_job(
    sh: &Shared,
    task: &str,
    train_seed: u64,
    check_perception: bool,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<JobMethod>, EngineError> {
    let Shared { bench, camera, cfg } = *sh;
    let scene = bench.scene();
    let seed = cfg.job_seed(train_seed);
    let mapping =
        train_mapping(scene, camera, &cfg.mapping, seed).map_err(|e| EngineError::learning("the mapping", e))?;
    // A user study pools its participants' demonstrations per method; otherwise one teacher
    // gives every method its data.
    let study = match &cfg.study {
        Some(s) => Some((s, super::user_study::teach(bench, task, cfg, s, train_seed)?)),
        None => None,
    };
    let shared_data = if study.is_none() { teach(bench, task, cfg, train_seed)? } else { TeachingData::default() };
    tick();
    let mut env = bench.env(task)?;
    let parts = TaskParts::of(&mut env, eval_seed(cfg.seed, 0))?;
    let settings = cfg.train_settings();
    let ctx = settings.context(bench, &parts, &mapping, *camera, seed, cfg.rollout.step_s);
    let image = ImageSize { width: f64::from(camera.intrinsics.width), height: f64::from(camera.intrinsics.height) };
    let mut segmenter = bench.segmenter(&cfg.segmenter)?;
    let renderer = Renderer::new(scene, *camera);
    let mut out = Vec::new();
    for (k, method) in cfg.methods.iter().enumerate() {
        let data = study.as_ref().map_or(&shared_data, |(_, s)| &s.methods[k].1);
        let (trained, baseline) = match method {
            MethodId::Builtin(m) => (ctx.train(*m, data)?, None),
            MethodId::Baseline(name) => {
                let (t, r) = super::baseline_method::train_baseline(bench, &ctx, cfg, data, task, name, train_seed)?;
                if let Some(dir) = &cfg.trace_baselines {
                    let label = method.label().to_lowercase();
                    let path = dir.join(format!("{task}-{label}-master{}-seed{train_seed}.png", cfg.seed));
                    std::fs::create_dir_all(dir)
                        .map_err(|e| EngineError::Write { path: dir.clone(), message: e.to_string() })?;
                    super::baseline_method::trace_chart(&path, method.label(), task, &r.traces)
                        .map_err(|e| EngineError::Write { path: path.clone(), message: e.to_string() })?;
                    // The same paths for programs.
                    let json = path.with_extension("json");
                    let text = serde_json::to_string(&r.traces)
                        .map_err(|e| EngineError::Write { path: json.clone(), message: e.to_string() })?;
                    l2d2_core::files::write_atomic(&json, text.as_bytes())
                        .map_err(|e| EngineError::Write { path: json.clone(), message: e.to_string() })?;
                }
                (t, Some(r))
            }
        };
        if let Some(dir) = &cfg.checkpoints {
            let stem = format!("{task}-{}-seed{train_seed}", method.label().to_lowercase());
            let write = |path: std::path::PathBuf, r: Result<(), String>| {
                r.map_err(|message| EngineError::Write { path: path.clone(), message })
            };
            write(dir.clone(), std::fs::create_dir_all(dir).map_err(|e| e.to_string()))?;
            let policy = dir.join(format!("{stem}-policy.bpk"));
            write(policy.clone(), trained.policy.save(&policy).map_err(String::from))?;
            let mapping = dir.join(format!("{stem}-mapping.bpk"));
            write(mapping.clone(), trained.mapping.save(&mapping).map_err(String::from))?;
        }
        let mut evaluate =
            |trained: &l2d2_teach::method::Trained, mode: PerceptionMode| -> Result<Vec<RolloutOutcome>, PluginError> {
                (0..cfg.eval_configs)
                    .map(|i| {
                        let mut perception = Perception::new(
                            mode,
                            *camera,
                            Some(renderer.with_camera(*camera)),
                            Some(segmenter.as_mut()),
                            &parts.specs,
                            parts.tracked.clone(),
                            seed ^ (i as u64) << 8,
                        );
                        rollout(
                            &mut env,
                            eval_seed(cfg.seed, i),
                            &trained.policy,
                            &trained.mapping,
                            &mut perception,
                            image,
                            &cfg.rollout,
                        )
                    })
                    .collect()
            };
        let rollouts = evaluate(&trained, cfg.perception)?;
        // The same policy under the other perception mode, once.
        let other_perception = if check_perception && method.is(Method::L2d2) {
            let other = match cfg.perception {
                PerceptionMode::Image { .. } => PerceptionMode::Projected { noise_px: 1.5 },
                PerceptionMode::Projected { .. } => PerceptionMode::Image { width: 270, every_steps: 10 },
            };
            let r = evaluate(&trained, other)?;
            Some(super::stats::mean(&r.iter().map(|o| o.success).collect::<Vec<_>>()))
        } else {
            None
        };
        // L2D2 again, from drawings on the other kind of image (the same scenes' seeds, the
        // same physical demonstrations: the teacher's streams do not depend on the images).
        let other_images = if cfg.image_check && study.is_none() && method.is(Method::L2d2) {
            let other_cfg =
                ExperimentConfig { images: cfg.images.other(), methods: vec![Method::L2d2.into()], ..cfg.clone() };
            let data = teach(bench, task, &other_cfg, train_seed)?;
            let other = ctx.train(Method::L2d2, &data)?;
            Some(evaluate(&other, cfg.perception)?)
        } else {
            None
        };
        let user_times_s = match &study {
            Some((config, s)) => {
                let (m, d, owners) = &s.methods[k];
                let sketch_times = baseline.as_ref().map_or(&[][..], |b| b.sketch_times_s.as_slice());
                super::user_study::user_times(config, &s.participants, m, d, owners, sketch_times, ctx.time)
            }
            None => Vec::new(),
        };
        out.push(JobMethod {
            method: method.clone(),
            rollouts,
            // A user study's teaching time is per participant.
            teaching_time_s: if user_times_s.is_empty() {
                trained.teaching_time_s
            } else {
                super::stats::mean(&user_times_s)
            },
            user_times_s,
            demonstrations: trained.demonstrations,
            diagnostics: trained.diagnostics,
            other_perception,
            other_images,
            baseline,
        });
        tick();
    }
    Ok(out)
}

impl ExperimentConfig {
    /// The seed of f_phi and the methods for training seed `train_seed` under this master
    /// seed (for master seed 0, the training seed itself).
    pub fn job_seed(&self, train_seed: u64) -> u64 {
        self.seed.wrapping_mul(1_000_003) ^ train_seed
    }

    /// The settings its methods train under.
    pub fn train_settings(&self) -> TrainSettings {
        TrainSettings {
            mapping: self.mapping.clone(),
            policy: self.policy.clone(),
            perception: self.perception,
            smoothing: self.smoothing,
            points: self.points,
            segmenter: self.segmenter.clone(),
            time: self.time,
        }
    }
}

/// Work units [`run`] reports through its `tick` callback.
pub fn ticks(cfg: &ExperimentConfig) -> u64 {
    (cfg.master_seeds.max(1) * cfg.tasks.len() * cfg.train_seeds * (1 + cfg.methods.len())) as u64
}

/// Runs the experiment; `tick` is called as work completes (see [`ticks`]).
pub fn run(
    bench: &Workbench,
    cfg: &ExperimentConfig,
    tick: &(dyn Fn() + Sync),
) -> Result<ExperimentOutcome, EngineError> {
    let started = std::time::Instant::now();
    let (camera, done) = run_jobs(bench, cfg, None, tick)?;
    let (_, cam) = bench.drawing_camera()?;
    let mapping = mapping_reports(bench.scene(), &camera, &cam, &cfg.mapping, cfg.seed)?;
    let mut outcome = assemble(cfg, camera, done, mapping);
    outcome.wall_s = started.elapsed().as_secs_f64();
    Ok(outcome)
}

/// Runs the jobs of `shard` (all of them with `None`) on `cfg.threads` workers; returns the
/// drawing camera's name and the jobs' outcomes in job order.
pub fn run_jobs(
    bench: &Workbench,
    cfg: &ExperimentConfig,
    shard: Option<Shard>,
    tick: &(dyn Fn() + Sync),
) -> Result<(String, Vec<JobOutcome>), EngineError> {
    let (camera_name, camera) = bench.drawing_camera()?;
    let all = jobs(cfg);
    // Each master seed is the whole experiment again under its own seed.
    let per_master: Vec<ExperimentConfig> = (0..cfg.master_seeds.max(1) as u64)
        .map(|k| ExperimentConfig { seed: cfg.seed.wrapping_add(k), master_seeds: 1, ..cfg.clone() })
        .collect();
    let mine: Vec<(usize, (u64, String, u64))> =
        all.into_iter().enumerate().filter(|(k, _)| shard.is_none_or(|s| s.has(*k))).collect();
    let queue = Mutex::new(mine.into_iter().rev().collect::<Vec<_>>());
    let results: Mutex<Vec<(usize, Result<JobOutcome, EngineError>)>> = Mutex::new(Vec::new());
    // One workbench (registry, sandbox host, host context) for all workers: components
    // compile once, and the host's memory cap for all plugin instances covers the whole run.
    std::thread::scope(|s| {
        for _ in 0..cfg.threads.max(1) {
            s.spawn(|| {
                loop {
                    let next = queue.lock().ok().and_then(|mut q| q.pop());
                    let Some((k, (master, task, train_seed))) = next else { break };
                    let check = cfg.perception_check && k == 0;
                    let Some(job_cfg) = per_master.iter().find(|c| c.seed == master) else { break };
                    let shared = Shared { bench, camera: &camera, cfg: job_cfg };
                    let r = run_job(&shared, &task, train_seed, check, tick).map(|methods| JobOutcome {
                        index: k,
                        master,
                        task: task.clone(),
                        train_seed,
                        methods,
                    });
                    if let Ok(mut all) = results.lock() {
                        all.push((k, r));
                    }
                }
            });
        }
    });
    let mut done = results.into_inner().map_err(|e| EngineError::Worker(e.to_string()))?;
    done.sort_by_key(|(k, _)| *k);
    let outcomes = done.into_iter().map(|(_, r)| r).collect::<Result<Vec<_>, _>>()?;
    Ok((camera_name.to_string(), outcomes))
}

/// Builds the experiment's outcome from its jobs' outcomes (all of them, in job order: from
/// one run, or merged from shards) and the mapping reports.
pub fn assemble(
    cfg: &ExperimentConfig,
    camera: String,
    done: Vec<JobOutcome>,
    mapping: Vec<CameraMapping>,
) -> ExperimentOutcome {
    let masters: Vec<u64> = (0..cfg.master_seeds.max(1) as u64).map(|k| cfg.seed.wrapping_add(k)).collect();
    let mut per: Vec<MethodResult> = Vec::new();
    // Per result: (master seed, its rollouts' success, teaching time) of every job.
    let mut by_seed: Vec<Vec<(u64, Vec<f64>, f64)>> = Vec::new();
    let mut perception_check = None;
    let mut image_check = Vec::new();
    for job in done {
        let JobOutcome { master, task, methods, train_seed, .. } = job;
        for j in methods {
            let mean_success = super::stats::mean(&j.rollouts.iter().map(|o| o.success).collect::<Vec<_>>());
            if let Some(other) = j.other_perception {
                let (image, projected) = match cfg.perception {
                    PerceptionMode::Image { .. } => (mean_success, other),
                    PerceptionMode::Projected { .. } => (other, mean_success),
                };
                perception_check = Some((task.clone(), j.method.label().to_string(), image, projected));
            }
            if let Some(other) = &j.other_images {
                image_check.push(ImageCheckJob {
                    task: task.clone(),
                    master,
                    this: j.rollouts.iter().map(|o| o.success).collect(),
                    other: other.iter().map(|o| o.success).collect(),
                });
            }
            let slot = match per.iter().position(|m| m.task == task && m.method == j.method) {
                Some(i) => i,
                None => {
                    per.push(MethodResult {
                        task: task.clone(),
                        method: j.method.clone(),
                        rollouts: Vec::new(),
                        seeds: Vec::new(),
                        teaching_time_s: Vec::new(),
                        demonstrations: j.demonstrations,
                        diagnostics: Vec::new(),
                        baselines: Vec::new(),
                        user_times_s: Vec::new(),
                    });
                    by_seed.push(Vec::new());
                    per.len() - 1
                }
            };
            by_seed[slot].push((master, j.rollouts.iter().map(|o| o.success).collect(), j.teaching_time_s));
            let m = &mut per[slot];
            m.rollouts.extend(j.rollouts);
            m.teaching_time_s.push(j.teaching_time_s);
            m.diagnostics.extend(j.diagnostics);
            m.baselines.extend(j.baseline);
            if !j.user_times_s.is_empty() {
                m.user_times_s.push((master, train_seed, j.user_times_s));
            }
        }
    }
    for (m, jobs) in per.iter_mut().zip(&by_seed) {
        m.seeds = seed_results(&masters, jobs);
    }
    per.sort_by(|a, b| {
        (cfg.tasks.iter().position(|t| t == &a.task), &a.method)
            .cmp(&(cfg.tasks.iter().position(|t| t == &b.task), &b.method))
    });
    ExperimentOutcome { config: cfg.clone(), camera, results: per, mapping, perception_check, image_check, wall_s: 0.0 }
}

/// The partial report of one shard: its jobs' raw outcomes, merged by [`merge`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartialReport {
    /// Always `l2d2-partial-report`.
    pub format: String,
    /// Format version, [`PARTIAL_VERSION`].
    pub version: u32,
    /// The run's configuration (identical in every shard).
    pub config: ExperimentConfig,
    /// The drawing camera's name.
    pub camera: String,
    /// Which shard.
    pub shard: Shard,
    /// Its jobs' outcomes.
    pub jobs: Vec<JobOutcome>,
    /// The mapping reports (shard 0 only: they do not depend on the jobs).
    pub mapping: Option<Vec<CameraMapping>>,
}

/// The partial-report format version this build writes and reads.
pub const PARTIAL_VERSION: u32 = 1;

/// Why partial reports do not merge.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MergeError {
    /// No partial reports.
    #[error("no partial reports to merge")]
    Empty,
    /// Not a partial report of this version.
    #[error(
        "{source_name}: not an l2d2 partial report of version {PARTIAL_VERSION} (format '{format}', version {version})"
    )]
    Format {
        /// Which input.
        source_name: String,
        /// Its format field.
        format: String,
        /// Its version field.
        version: u32,
    },
    /// Shards of different runs.
    #[error("{source_name}: {what} differs from the first partial report's: these are shards of different runs")]
    Mismatch {
        /// Which input.
        source_name: String,
        /// What differs.
        what: &'static str,
    },
    /// A shard given twice.
    #[error("shard {index}/{count} is given twice ({first} and {second})")]
    Duplicate {
        /// The shard.
        index: usize,
        /// Of how many.
        count: usize,
        /// One input.
        first: String,
        /// The other.
        second: String,
    },
    /// Shards missing.
    #[error("shards missing: {missing} of {count} (have {have})")]
    Missing {
        /// Which, e.g. `1/4, 3/4`.
        missing: String,
        /// Of how many.
        count: usize,
        /// How many were given.
        have: usize,
    },
    /// A shard whose jobs are not the ones its index names.
    #[error("{source_name}: holds jobs [{got}]; shard {index}/{count} of this run has jobs [{expected}]")]
    Jobs {
        /// Which input.
        source_name: String,
        /// The jobs it holds.
        got: String,
        /// The jobs its shard has.
        expected: String,
        /// Its shard index.
        index: usize,
        /// Of how many.
        count: usize,
    },
}

/// Merges the partial reports of every shard of one run (`(name, report)` pairs, any order)
/// into the outcome the unsharded run gives.
pub fn merge(partials: Vec<(String, PartialReport)>) -> Result<ExperimentOutcome, MergeError> {
    let Some(first) = partials.first().map(|(_, p)| p.clone()) else { return Err(MergeError::Empty) };
    let count = first.shard.count;
    let mut seen: Vec<Option<String>> = vec![None; count];
    let all = jobs(&first.config);
    let mut done = Vec::with_capacity(all.len());
    let mut mapping = None;
    for (name, p) in partials {
        if p.format != "l2d2-partial-report" || p.version != PARTIAL_VERSION {
            return Err(MergeError::Format { source_name: name, format: p.format, version: p.version });
        }
        if p.config != first.config {
            return Err(MergeError::Mismatch { source_name: name, what: "the configuration" });
        }
        if p.camera != first.camera {
            return Err(MergeError::Mismatch { source_name: name, what: "the drawing camera" });
        }
        if p.shard.count != count || p.shard.index >= count {
            return Err(MergeError::Mismatch { source_name: name, what: "the shard count" });
        }
        if let Some(prev) = &seen[p.shard.index] {
            return Err(MergeError::Duplicate { index: p.shard.index, count, first: prev.clone(), second: name });
        }
        let expected: Vec<usize> = (0..all.len()).filter(|k| p.shard.has(*k)).collect();
        let got: Vec<usize> = p.jobs.iter().map(|j| j.index).collect();
        if got != expected {
            let list = |v: &[usize]| v.iter().map(usize::to_string).collect::<Vec<_>>().join(", ");
            return Err(MergeError::Jobs {
                source_name: name,
                got: list(&got),
                expected: list(&expected),
                index: p.shard.index,
                count,
            });
        }
        if p.shard.index == 0 {
            mapping = p.mapping.clone();
        }
        seen[p.shard.index] = Some(name);
        done.extend(p.jobs);
    }
    let missing: Vec<String> =
        seen.iter().enumerate().filter(|(_, s)| s.is_none()).map(|(i, _)| format!("{i}/{count}")).collect();
    if !missing.is_empty() {
        let have = count - missing.len();
        return Err(MergeError::Missing { missing: missing.join(", "), count, have });
    }
    done.sort_by_key(|j| j.index);
    Ok(assemble(&first.config, first.camera, done, mapping.unwrap_or_default()))
}

/// Per master seed (in `masters` order), the mean success over all its jobs' rollouts and
/// the mean teaching time over its jobs.
fn seed_results(masters: &[u64], jobs: &[(u64, Vec<f64>, f64)]) -> Vec<SeedResult> {
    masters
        .iter()
        .filter_map(|&seed| {
            let mine: Vec<&(u64, Vec<f64>, f64)> = jobs.iter().filter(|j| j.0 == seed).collect();
            if mine.is_empty() {
                return None;
            }
            let success: Vec<f64> = mine.iter().flat_map(|j| j.1.iter().copied()).collect();
            let times: Vec<f64> = mine.iter().map(|j| j.2).collect();
            Some(SeedResult {
                seed,
                success_mean: super::stats::mean(&success),
                teaching_time_s: super::stats::mean(&times),
            })
        })
        .collect()
}

/// f_phi on the drawing camera, the PCA-optimal camera and the worst candidate that still sees
/// W: held-out error and the information loss left, next to the linear figure.
pub fn mapping_reports(
    scene: &Scene,
    name: &str,
    camera: &Camera,
    cfg: &MappingConfig,
    seed: u64,
) -> Result<Vec<CameraMapping>, EngineError> {
    let placement = scene.placement();
    let worst = placement
        .scores
        .iter()
        .enumerate()
        .filter(|(_, s)| s.sees_workspace)
        .max_by(|a, b| a.1.i_loss.total_cmp(&b.1.i_loss))
        .map(|(i, _)| scene.candidates[i].clone());
    let mut cams = vec![(format!("{name} (drawing camera)"), *camera), ("pca-optimal".to_string(), placement.optimal)];
    if let Some((n, c)) = worst {
        cams.push((format!("{n} (worst candidate)"), c));
    }
    cams.into_iter()
        .map(|(n, c)| {
            let net = train_mapping(scene, &c, cfg, seed).map_err(|e| EngineError::learning("the mapping", e))?;
            Ok(CameraMapping { camera: n, report: net.evaluate(&c, &scene.workspace, 5000, seed) })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn master_seeds_draw_their_own_held_out_configurations() {
        assert_eq!(eval_seed(0, 3), 9_000_003, "master seed 0 keeps the single-seed protocol");
        let mut all = std::collections::HashSet::new();
        for m in 0..50 {
            for i in 0..100 {
                assert!(all.insert(eval_seed(m, i)), "master {m} configuration {i} repeats another's");
            }
        }
    }

    #[test]
    fn seed_results_average_each_master_seed_over_its_jobs() {
        let jobs = vec![(4, vec![1.0, 0.0], 100.0), (3, vec![1.0], 50.0), (4, vec![1.0, 1.0], 300.0)];
        let r = seed_results(&[3, 4, 9], &jobs);
        assert_eq!(r.len(), 2, "seed 9 ran nothing");
        assert_eq!((r[0].seed, r[0].success_mean, r[0].teaching_time_s), (3, 1.0, 50.0));
        assert_eq!((r[1].seed, r[1].success_mean, r[1].teaching_time_s), (4, 0.75, 200.0));
    }

    #[test]
    fn a_seeded_experiment_repeats_exactly() {
        let s = l2d2_core::scene::Scene::builtin_default();
        let mut cfg = crate::ExperimentConfig::quick();
        cfg.tasks = vec!["lift".into()];
        cfg.train_seeds = 1;
        cfg.drawings = 4;
        cfg.physical_few = 2;
        cfg.physical_all = 3;
        cfg.eval_configs = 2;
        cfg.mapping.steps = 60;
        cfg.policy.steps = 60;
        cfg.threads = 1;
        // S2S's fit costs a minute a run; its determinism is checked end to end
        // (`a_seeded_quick_reproduction_is_deterministic_and_writes_its_report`).
        cfg.methods.retain(|m| m != &l2d2_teach::method::MethodId::Baseline("s2s".into()));
        let run = || {
            let bench = l2d2_workcell::workbench::Workbench::new(
                s.clone(),
                l2d2_plugin::Plugins::new(&l2d2_plugin::PluginsOptions::default()).unwrap(),
            );
            crate::run(&bench, &cfg, &|| {}).unwrap()
        };
        let (x, y) = (run(), run());
        let flat = |o: &crate::ExperimentOutcome| {
            o.results
                .iter()
                .flat_map(|r| {
                    r.rollouts.iter().map(|x| x.success.to_bits()).chain(r.teaching_time_s.iter().map(|t| t.to_bits()))
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(x.results.len(), 5, "all five methods ran, RT-Traj included");
        assert_eq!(flat(&x), flat(&y));
        let mx: Vec<u64> = x.mapping.iter().map(|m| m.report.mean_error_mm.to_bits()).collect();
        let my: Vec<u64> = y.mapping.iter().map(|m| m.report.mean_error_mm.to_bits()).collect();
        assert_eq!(mx, my);
    }
}
