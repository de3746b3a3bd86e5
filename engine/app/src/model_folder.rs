//! Model folders: a method trained on a teaching folder's data exactly as the reproduction
//! trains it, saved with what it was trained for, and its policy rolled out in the simulator.
//! `l2d2 train` / `l2d2 rollout` and the web app's train button share this module.
//!
//! ```text
//! MODEL_DIR/model.json    task, method, scene, camera, seed, data counts (format l2d2-model)
//! MODEL_DIR/policy.bpk    the policy (burn checkpoint)
//! MODEL_DIR/mapping.bpk   f_phi for the session's camera
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use l2d2_core::demo::ImageSize;
use l2d2_core::world::SegmentScore;
use l2d2_eval::rollout::{RolloutConfig, rollout_observed};
use l2d2_learn::LearnError;
use l2d2_learn::mapping::MappingNet;
use l2d2_learn::policy::Policy;
use l2d2_teach::error::EngineError;
use l2d2_teach::method::{FailingDrawings, Method};
use l2d2_teach::teaching::{DataShape, TeachingError, TeachingFolder};
use l2d2_teach::training::{TaskParts, TrainSettings, eval_seed, train_mapping};
use l2d2_workcell::perception::{ObjectPositions, Perception};
use l2d2_workcell::render::animation::Animation;
use l2d2_workcell::render::{Pose3d, Renderer};
use l2d2_workcell::workbench::Workbench;

/// The format name of `model.json`.
pub const MODEL_FORMAT: &str = "l2d2-model";
/// Its version.
pub const MODEL_VERSION: u32 = 1;

/// A model could not be trained, saved, loaded or rolled out.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The teaching folder could not be read.
    #[error(transparent)]
    Teaching(#[from] TeachingError),
    /// Training or rolling out failed.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The folder lacks the data the method learns from.
    #[error(
        "{data}: {method} learns from {need}; the folder has {drawings} drawing(s) and {physical} physical demonstration(s) (add them with `l2d2 draw` / `l2d2 teleop` or the web app)"
    )]
    NotEnoughData {
        /// The teaching folder.
        data: PathBuf,
        /// The method's label.
        method: &'static str,
        /// What it needs.
        need: &'static str,
        /// Drawings there.
        drawings: usize,
        /// Physical demonstrations there.
        physical: usize,
    },
    /// The policy does not fit the task `model.json` names (an edited or mixed-up folder).
    #[error(
        "model.json says task '{task}', whose policy reads {expected} features ({tracked} tracked object(s)); the policy reads {found}: it was trained for another task"
    )]
    Shape {
        /// The task model.json names.
        task: String,
        /// Tracked objects of that task.
        tracked: usize,
        /// The task's feature width.
        expected: usize,
        /// The policy's.
        found: usize,
    },
    /// model.json's object heights do not fit its task (the message names both counts).
    #[error("{message}")]
    ObjectHeights {
        /// What is wrong.
        message: String,
    },
    /// A checkpoint could not be written or read (the error names the file).
    #[error(transparent)]
    Checkpoint(LearnError),
    /// The model folder cannot be written (the error names it).
    #[error(transparent)]
    Output(std::io::Error),
    /// A model file is missing or wrong.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl From<LearnError> for ModelError {
    fn from(e: LearnError) -> Self {
        ModelError::Checkpoint(e)
    }
}

/// What a model folder was trained for (`model.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelInfo {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// Always [`MODEL_VERSION`].
    pub version: u32,
    /// The task.
    pub task: String,
    /// The method's label.
    pub method: String,
    /// The scene file, or `builtin`.
    pub scene: String,
    /// The drawing camera.
    pub camera: String,
    /// The training seed.
    pub seed: u64,
    /// Drawings it was given (those left out, in `failing_drawings`, included).
    pub drawings: usize,
    /// Physical demonstrations it learned from.
    pub physical: usize,
    /// Modelled teaching time of that data, s.
    pub teaching_time_s: f64,
    /// Where its perception places each tracked object: on the pixel's ray at this height
    /// (robot-frame z, m, one per tracked object; L2D2-A), or, when absent, at f_phi of the
    /// pixel (every other method, and L2D2-A models written before this field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object_heights: Option<Vec<f64>>,
    /// L2D2-A: the drawings whose reconstruction leaves the task undone under its dynamics
    /// rules, and whether it left them out (absent: none failed).
    #[serde(default, skip_serializing_if = "FailingDrawings::is_empty")]
    pub failing_drawings: FailingDrawings,
}

impl ModelInfo {
    /// Checks what serde cannot: every object height finite and within 10 m of the base.
    fn check(&self) -> Result<(), String> {
        let heights = self.object_heights.as_deref().unwrap_or_default();
        match heights.iter().enumerate().find(|(_, z)| !(z.is_finite() && z.abs() <= 10.0)) {
            Some((k, z)) => Err(format!("object_heights[{k}] is {z}; expected a height within 10 m of the base")),
            None => Ok(()),
        }
    }

    /// How the model's perception places objects, given the `tracked` objects of its task (one
    /// height each).
    pub fn object_positions(&self, tracked: usize) -> Result<ObjectPositions, String> {
        let Some(heights) = &self.object_heights else { return Ok(ObjectPositions::Mapping) };
        if heights.len() != tracked {
            return Err(format!(
                "model.json's object_heights lists {} heights, but task '{}' tracks {tracked} objects",
                heights.len(),
                self.task
            ));
        }
        Ok(ObjectPositions::Resting(heights.clone()))
    }
}

/// A trained method: its policy, its f_phi and what it was trained for.
#[derive(Debug, Clone)]
pub struct TrainedModel {
    /// What it was trained for.
    pub info: ModelInfo,
    /// The policy.
    pub policy: Policy,
    /// f_phi, for the objects' features at test time.
    pub mapping: MappingNet,
}

/// Where training is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TrainStage {
    /// Training f_phi for the session's camera.
    Mapping,
    /// Grounding, aggregation and behaviour cloning.
    Policy,
}

/// Trains `method` on `folder`'s data with training seed `seed` and the engine's training
/// settings (what `l2d2 train` and the web app use); `bench` must hold the session's scene with
/// its camera selected. `stage` hears when each stage starts.
pub fn train(
    bench: &Workbench,
    folder: &TeachingFolder,
    method: Method,
    seed: u64,
    stage: &mut dyn FnMut(TrainStage),
) -> Result<TrainedModel, ModelError> {
    train_with(bench, folder, method, seed, &TrainSettings::default(), &RolloutConfig::default(), stage)
}

/// [`train`] with other training settings and rollout step (the reproduction's, e.g. its
/// `--quick` ones): with the reproduction's settings, a folder holding its data trains its
/// policy.
pub fn train_with(
    bench: &Workbench,
    folder: &TeachingFolder,
    method: Method,
    seed: u64,
    settings: &TrainSettings,
    rollout: &RolloutConfig,
    stage: &mut dyn FnMut(TrainStage),
) -> Result<TrainedModel, ModelError> {
    let session = folder.session().clone();
    let (_, camera) = bench.drawing_camera().map_err(EngineError::from)?;
    let mut env = bench.env(&session.task).map_err(EngineError::from)?;
    folder.check_shape(DataShape { joints: env.sim.robot().model.dof(), objects: env.info().objects.len() })?;
    let data = folder.teaching_data()?;
    let (drawings, physical) = (data.drawings.len(), data.physical.len());
    let needs_drawings = method.uses_drawings();
    let needs_physical = method != Method::L2d2Drawings;
    if (needs_drawings && drawings == 0) || (needs_physical && physical == 0) {
        let need = match (needs_drawings, needs_physical) {
            (true, true) => "drawings and physical demonstrations",
            (true, false) => "drawings",
            _ => "physical demonstrations",
        };
        return Err(ModelError::NotEnoughData {
            data: folder.dir().to_path_buf(),
            method: method.label(),
            need,
            drawings,
            physical,
        });
    }
    // The reproduction's seeds for master seed 0 (where the job seed is the training seed): a
    // folder holding the reproduction's data trains the reproduction's policy.
    let parts = TaskParts::of(&mut env, eval_seed(0, 0)).map_err(EngineError::from)?;
    stage(TrainStage::Mapping);
    let mapping = train_mapping(bench.scene(), &camera, &settings.mapping, seed)
        .map_err(|e| EngineError::learning("f_phi", e))?;
    stage(TrainStage::Policy);
    let trained = settings.context(bench, &parts, &mapping, camera, seed, rollout.step_s).train(method, &data)?;
    let info = ModelInfo {
        format: MODEL_FORMAT.into(),
        version: MODEL_VERSION,
        task: session.task,
        method: method.label().into(),
        scene: session.scene,
        camera: session.camera,
        seed,
        drawings: trained.demonstrations.0,
        physical: trained.demonstrations.1,
        teaching_time_s: trained.teaching_time_s,
        object_heights: match &trained.objects {
            ObjectPositions::Resting(h) => Some(h.clone()),
            ObjectPositions::Mapping => None,
        },
        failing_drawings: trained.failing,
    };
    Ok(TrainedModel { info, policy: trained.policy, mapping: trained.mapping })
}

impl TrainedModel {
    /// Writes the model folder `out`, replacing it whole (staged, then renamed).
    pub fn save(&self, out: &Path) -> Result<(), ModelError> {
        self.save_into(Self::begin_output(out)?)
    }

    /// Starts the model folder `out` before any training, so an unwritable `--out` fails at
    /// once instead of after the work.
    pub fn begin_output(out: &Path) -> Result<l2d2_core::files::OutputFolder, ModelError> {
        l2d2_core::files::OutputFolder::begin(out).map_err(ModelError::Output)
    }

    /// Writes the model into a folder from [`TrainedModel::begin_output`] and swaps it in.
    pub fn save_into(&self, set: l2d2_core::files::OutputFolder) -> Result<(), ModelError> {
        let out = set.target().to_path_buf();
        let file = |e: std::io::Error| ModelError::File { path: out.clone(), message: e.to_string() };
        self.policy.save(&set.path().join("policy.bpk"))?;
        self.mapping.save(&set.path().join("mapping.bpk"))?;
        let json = serde_json::to_vec_pretty(&self.info)
            .map_err(|e| ModelError::File { path: out.join("model.json"), message: e.to_string() })?;
        l2d2_core::files::write_atomic(&set.path().join("model.json"), &json).map_err(file)?;
        set.commit().map_err(ModelError::Output)
    }

    /// Reads a model folder written by [`TrainedModel::save`].
    pub fn load(dir: &Path) -> Result<Self, ModelError> {
        let path = dir.join("model.json");
        let bad = |message: String| ModelError::File { path: path.clone(), message };
        let text = l2d2_core::files::read_input(&path).map_err(|e| bad(e.to_string()))?;
        let info: ModelInfo = serde_json::from_str(&text).map_err(|e| bad(l2d2_core::files::json_error(&text, &e)))?;
        if info.format != MODEL_FORMAT || info.version != MODEL_VERSION {
            return Err(bad(format!(
                "expected {MODEL_FORMAT} version {MODEL_VERSION}, found {} version {}",
                info.format, info.version
            )));
        }
        info.check().map_err(bad)?;
        let policy = Policy::load(&dir.join("policy.bpk"))?;
        let mapping = MappingNet::load(&dir.join("mapping.bpk"))?;
        Ok(Self { info, policy, mapping })
    }
}

/// One scored episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RolloutRow {
    /// The scene seed.
    pub seed: u64,
    /// Weighted success, 0 to 1.
    pub success: f64,
    /// The task's segment scores.
    pub segments: Vec<SegmentScore>,
}

/// How rollouts are animated: one GIF per seed, `rollout-SEED.gif` in `dir`.
#[derive(Debug, Clone)]
pub struct AnimationSettings {
    /// Where the GIFs go.
    pub dir: PathBuf,
    /// Frame width, pixels.
    pub width: u32,
    /// Simulation steps (10 ms) per frame.
    pub every_steps: usize,
}

impl AnimationSettings {
    /// 480 pixels wide at 10 frames per simulated second.
    pub fn into_dir(dir: &Path) -> Self {
        Self { dir: dir.to_path_buf(), width: 480, every_steps: 10 }
    }

    /// The GIF of `seed`.
    pub fn gif(&self, seed: u64) -> PathBuf {
        self.dir.join(format!("rollout-{seed}.gif"))
    }
}

/// Rolls the model's policy out on the scene of each seed (perception and segmenter as the
/// reproduction's), scores each with the task plugin and, when `animate` is given, writes a
/// GIF per seed. `observe` sees the environment after each reset and step (to record the
/// episode); `done` hears each row as it is scored, with the environment that ran it.
pub fn roll_out(
    bench: &Workbench,
    model: &TrainedModel,
    seeds: &[u64],
    animate: Option<&AnimationSettings>,
    observe: &mut dyn FnMut(&l2d2_workcell::sim::Env),
    done: &mut dyn FnMut(&RolloutRow, &l2d2_workcell::sim::Env),
) -> Result<Vec<RolloutRow>, ModelError> {
    let (_, camera) = bench.drawing_camera().map_err(EngineError::from)?;
    let (settings, rollout) = (TrainSettings::default(), RolloutConfig::default());
    let mut env = bench.env(&model.info.task).map_err(EngineError::from)?;
    let parts = TaskParts::of(&mut env, eval_seed(0, 0)).map_err(EngineError::from)?;
    let expected = l2d2_core::demo::feature_width(parts.tracked.len());
    if model.policy.inputs() != expected {
        return Err(ModelError::Shape {
            task: model.info.task.clone(),
            tracked: parts.tracked.len(),
            expected,
            found: model.policy.inputs(),
        });
    }
    let renderer = Renderer::new(bench.scene(), camera);
    let mut segmenter = bench.segmenter(&settings.segmenter).map_err(EngineError::from)?;
    let image = ImageSize { width: f64::from(camera.intrinsics.width), height: f64::from(camera.intrinsics.height) };
    if let Some(a) = animate {
        l2d2_core::files::create_folder(&a.dir)
            .map_err(|e| ModelError::File { path: a.dir.clone(), message: e.to_string() })?;
    }
    let positions =
        model.info.object_positions(parts.tracked.len()).map_err(|message| ModelError::ObjectHeights { message })?;
    let mut rows = Vec::with_capacity(seeds.len());
    for &seed in seeds {
        let mut perception = Perception::new(
            settings.perception,
            camera,
            Some(renderer.with_camera(camera)),
            Some(segmenter.as_mut()),
            &parts.specs,
            parts.tracked.clone(),
            seed,
        )
        .with_positions(positions.clone());
        let mut animation = animate.map(|a| Animation::new(&renderer, &camera, a.width, a.every_steps, 100));
        let mut observe = |env: &l2d2_workcell::sim::Env| {
            observe(env);
            if let Some(anim) = animation.as_mut() {
                let st = env.sim.state();
                anim.offer(&Pose3d {
                    q: &st.q,
                    gripper_opening: st.gripper_opening,
                    specs: env.sim.specs(),
                    objects: &st.objects,
                });
            }
        };
        let o = rollout_observed(
            &mut env,
            seed,
            &model.policy,
            &model.mapping,
            &mut perception,
            image,
            &rollout,
            &mut observe,
        )
        .map_err(EngineError::from)?;
        if let (Some(a), Some(anim)) = (animate, animation) {
            let path = a.gif(seed);
            anim.write_gif(&path).map_err(|e| ModelError::File { path: path.clone(), message: e.to_string() })?;
        }
        let row = RolloutRow { seed, success: o.success, segments: o.segments };
        done(&row, &env);
        rows.push(row);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests;
