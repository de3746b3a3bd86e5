//! The training service every caller shares: what a method needs to know of a task
//! ([`TaskParts`]), f_phi for a camera ([`train_mapping`]), and the settings a method trains
//! under ([`TrainSettings`]). The product (`l2d2 train`, the web app) and the reproduction
//! both build their [`Context`] here, so the product's training does not borrow the
//! reproduction's presets and the two agree because they start from the same defaults.

use l2d2_core::camera::Camera;
use l2d2_core::scene::Scene;
use l2d2_core::sketch::Smoothing;
use l2d2_learn::mapping::{MappingConfig, MappingNet, PixelPairs};
use l2d2_learn::policy::PolicyConfig;
use l2d2_plugin::PluginError;
use l2d2_workcell::perception::{PerceptionMode, tracked_objects};
use l2d2_workcell::workbench::Workbench;

use crate::method::Context;
use crate::teacher::TimeModel;

/// What the methods need to know of a task: its objects, its rules, and which objects
/// perception tracks.
#[derive(Debug, Clone)]
pub struct TaskParts {
    /// The task's name.
    pub task: String,
    /// The task's objects.
    pub specs: Vec<l2d2_core::world::ObjectSpec>,
    /// Its dynamics rules, by name.
    pub rules: Vec<String>,
    /// The tracked objects.
    pub tracked: Vec<usize>,
    /// What each object holds at the start (a bowl's contents, 0 to 1), as the task's scenes
    /// begin: an image shows a full bowl, not how full.
    pub fills: Vec<f64>,
}

impl TaskParts {
    /// Read off `env`'s task on the scene of `seed`.
    pub fn of(env: &mut l2d2_workcell::sim::Env, seed: u64) -> Result<Self, PluginError> {
        let obs = env.reset(seed)?;
        Ok(Self {
            task: env.info().name.clone(),
            specs: env.info().objects.clone(),
            rules: env.info().dynamics.clone(),
            tracked: tracked_objects(&obs.objects),
            fills: obs.objects.iter().map(|o| o.fill).collect(),
        })
    }
}

/// Seeds of the held-out configurations of master seed `master` (the same for every method
/// and training seed; master seed 0 keeps the single-seed protocol's configurations).
pub fn eval_seed(master: u64, i: usize) -> u64 {
    9_000_000u64.wrapping_add(master.wrapping_mul(10_007)).wrapping_add(i as u64)
}

/// f_phi for `camera`, trained on pixel-position pairs sampled in the scene's workspace.
pub fn train_mapping(
    scene: &Scene,
    camera: &Camera,
    cfg: &MappingConfig,
    seed: u64,
) -> Result<MappingNet, l2d2_learn::LearnError> {
    let pairs = PixelPairs::synthetic(camera, &scene.workspace, cfg.samples, seed);
    MappingNet::train(&pairs, cfg, Some(&scene.workspace), seed)
}

/// How a method is trained: f_phi's and the policy's settings, how strokes are resampled, how
/// physical demonstrations' objects are perceived, and the teaching-time model.
#[derive(Debug, Clone)]
pub struct TrainSettings {
    /// f_phi.
    pub mapping: MappingConfig,
    /// The policy.
    pub policy: PolicyConfig,
    /// How physical demonstrations' objects (and a rollout's) are perceived.
    pub perception: PerceptionMode,
    /// Stroke smoothing.
    pub smoothing: Smoothing,
    /// Points a drawing is resampled to.
    pub points: usize,
    /// The segmenter plugin of image perception.
    pub segmenter: String,
    /// Teaching-time model.
    pub time: TimeModel,
}

impl Default for TrainSettings {
    /// The engine's defaults: what `l2d2 train` and the web app use, and what the paper's
    /// short-horizon experiment starts from.
    fn default() -> Self {
        Self {
            mapping: MappingConfig::default(),
            policy: PolicyConfig::default(),
            perception: PerceptionMode::Image { width: 270, every_steps: 10 },
            smoothing: Smoothing::default(),
            points: 100,
            segmenter: "color".into(),
            time: TimeModel::default(),
        }
    }
}

impl TrainSettings {
    /// The methods' shared context: drawing camera `camera`, f_phi `mapping`, training seed
    /// `seed`, physical demonstrations kept every `step_s` seconds (the rollout's step).
    pub fn context<'a>(
        &'a self,
        bench: &'a Workbench,
        parts: &'a TaskParts,
        mapping: &'a MappingNet,
        camera: Camera,
        seed: u64,
        step_s: f64,
    ) -> Context<'a> {
        Context {
            scene: bench.scene(),
            plugins: bench.plugins(),
            host: bench.host(),
            task: &parts.task,
            rules: &parts.rules,
            camera,
            specs: &parts.specs,
            tracked: &parts.tracked,
            fills: &parts.fills,
            mapping,
            policy: &self.policy,
            points: self.points,
            step_s,
            smoothing: self.smoothing,
            perception: self.perception,
            segmenter: &self.segmenter,
            time: &self.time,
            seed,
        }
    }
}
