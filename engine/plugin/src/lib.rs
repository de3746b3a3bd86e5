//! The plugin boundary. The engine works with four Rust traits, [`Task`], [`DynamicsRule`],
//! [`Segmenter`] and [`Baseline`]; WebAssembly components (sandboxed, see [`host`]) and
//! trusted native segmenters ([`native`]) implement them. Nothing outside this crate knows a
//! plugin is WebAssembly.
//!
//! ```no_run
//! use l2d2_plugin::{Plugins, PluginsOptions};
//! let plugins = Plugins::new(&PluginsOptions::default()).unwrap();
//! let mut lift = plugins.task("lift", Default::default()).unwrap();
//! println!("{}", lift.info().description);
//! ```

pub mod bindings;
mod convert;
pub mod error;
pub mod folder;
pub mod host;
pub mod manifest;
mod mask;
pub mod models;
pub mod native;
pub mod output;
pub mod registry;
mod versions;
mod wasm;

use std::path::PathBuf;
use std::sync::Arc;

use serde::Serialize;

pub use error::{PluginError, PluginErrorKind};
pub use host::{Grants, HostContext, PluginHost, SandboxConfig};
pub use manifest::{Capability, INTERFACE_VERSION, Manifest, PluginKind};
pub use registry::{DiscoveryOptions, PluginEntry, PluginSource, Registry};

use l2d2_core::camera::Pixel;
use l2d2_core::sketch::Drawing;
use l2d2_core::world::{Frame, Keyframe, ObjectSpec, ObjectState, RobotState, SegmentScore, TaskInfo, Workcell};

/// A task: objects, scenes, the expert's intent, and segment scoring.
pub trait Task: Send {
    /// The task's description (read once at load).
    fn info(&self) -> &TaskInfo;
    /// Initial object states for a seed, one per object of `info().objects`.
    fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>, PluginError>;
    /// The keyframes a skilled teacher intends for a scene.
    fn expert_plan(
        &mut self,
        cell: &Workcell,
        robot: &RobotState,
        objects: &[ObjectState],
    ) -> Result<Vec<Keyframe>, PluginError>;
    /// Scores a rollout into `info().segments`.
    fn score(&mut self, cell: &Workcell, rollout: &[Frame]) -> Result<Vec<SegmentScore>, PluginError>;
}

/// An object-dynamics rule applied to one scene at a time.
pub trait DynamicsRule: Send {
    /// The rule's name.
    fn name(&self) -> &str;
    /// Starts the rule on a scene.
    fn start(
        &mut self,
        cell: &Workcell,
        specs: &[ObjectSpec],
        states: &[ObjectState],
        robot: &RobotState,
    ) -> Result<(), PluginError>;
    /// Replaces the object states the rule holds.
    fn set_states(&mut self, states: &[ObjectState]) -> Result<(), PluginError>;
    /// One step: which objects it changed and which it claims.
    fn step(&mut self, robot: &RobotState, dt: f64) -> Result<StepOutcome, PluginError>;
    /// The current object states, written into `out`.
    fn states(&mut self, out: &mut Vec<ObjectState>) -> Result<(), PluginError>;
}

/// What one step of a rule did, as bit masks over the task's objects (bit i: object i).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepOutcome {
    /// Objects whose state the rule changed (all bits: every object).
    pub changed: u64,
    /// Objects the rule controls this step: gravity and support leave them alone.
    pub claimed: u64,
}

pub use mask::Mask;

/// One detected object.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Which prompt it answers.
    pub prompt_index: usize,
    /// Label.
    pub label: String,
    /// Confidence 0..1.
    pub score: f64,
    /// Its pixels.
    pub mask: Mask,
    /// Mask centroid.
    pub centroid: Pixel,
    /// Bounding box (min, max).
    pub bbox: (Pixel, Pixel),
}

/// A segmentation backend.
pub trait Segmenter: Send {
    /// The backend's name.
    fn name(&self) -> &str;
    /// Detections for the prompts in an RGBA image.
    fn segment(&mut self, image: &image::RgbaImage, prompts: &[String]) -> Result<Vec<Detection>, PluginError>;
}

/// What a baseline asks a teacher for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TeacherInput {
    /// A drawing on the main image.
    Drawing,
    /// A drawing on a second camera's image.
    SecondViewDrawing,
    /// Heights typed at key points.
    KeypointHeights,
    /// Rotation sliders.
    Rotations,
    /// Gripper marks.
    GripperMarks,
}

/// A baseline method's description.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BaselineInfo {
    /// Name.
    pub name: String,
    /// One line.
    pub description: String,
    /// Inputs it asks of the teacher.
    pub inputs: Vec<TeacherInput>,
    /// Second camera, when it asks for a second view.
    pub second_camera: Option<String>,
    /// Task demonstrations it needs to fit its mapping.
    pub training_demos: u32,
    /// Whether reconstructions must be rolled out to record demonstrations.
    pub rollout_required: bool,
}

/// What a teacher gave for one demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct TeacherInputs {
    /// The main drawing.
    pub drawing: Drawing,
    /// The second-view drawing, when asked.
    pub second_drawing: Option<Drawing>,
    /// (stroke index, height in m) typed at key points.
    pub heights: Vec<(usize, f64)>,
    /// Object centroids in the main image.
    pub object_pixels: Vec<Pixel>,
}

/// A training pair for a baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct BaselineExample {
    /// The teacher's inputs.
    pub inputs: TeacherInputs,
    /// The demonstrated trajectory.
    pub trajectory: Vec<RobotState>,
}

/// A sketch-based baseline method.
pub trait Baseline: Send {
    /// Its description.
    fn info(&self) -> &BaselineInfo;
    /// Fits the method's mapping (a fresh instance seeded with `seed`); returns the final loss.
    fn fit(&mut self, seed: u64, examples: &[BaselineExample]) -> Result<f64, PluginError>;
    /// Turns a teacher's inputs into a trajectory.
    fn reconstruct(&mut self, inputs: &TeacherInputs) -> Result<Vec<RobotState>, PluginError>;
}

/// How to find and sandbox plugins (the command line's `--plugins`, `--override`,
/// `--grant`, `--native-segmenter` and the sandbox limits).
#[derive(Debug, Clone, Default)]
pub struct PluginsOptions {
    /// Discovery.
    pub discovery: DiscoveryOptions,
    /// Capability grants.
    pub grants: Grants,
    /// Sandbox limits (default when `None`).
    pub sandbox: Option<SandboxConfig>,
    /// Trusted native segmentation libraries to load.
    pub native_segmenters: Vec<PathBuf>,
}

/// The registry, the host and the grants together: the one object the rest of the engine
/// asks for plugins.
#[derive(Debug, Clone)]
pub struct Plugins {
    /// What is installed.
    pub registry: Registry,
    host: PluginHost,
    grants: Grants,
    native: Vec<PathBuf>,
}

impl Plugins {
    /// Discovers plugins and starts the host.
    pub fn new(opts: &PluginsOptions) -> Result<Self, PluginError> {
        let registry = Registry::discover(&opts.discovery)?;
        let host = PluginHost::new(opts.sandbox.clone().unwrap_or_default())?;
        Ok(Self { registry, host, grants: opts.grants.clone(), native: opts.native_segmenters.clone() })
    }

    /// Loads every `--native-segmenter` library and returns each one's path and name, so a
    /// missing or broken library is reported when plugins are listed, not when first used.
    pub fn native_segmenters(&self) -> Result<Vec<(PathBuf, String)>, PluginError> {
        self.native
            .iter()
            .map(|p| native::NativeSegmenter::load(p).map(|s| (p.clone(), s.name().to_string())))
            .collect()
    }

    /// The host (its limits).
    pub fn host(&self) -> &PluginHost {
        &self.host
    }

    /// Loads a task plugin.
    pub fn task(&self, name: &str, ctx: Arc<HostContext>) -> Result<Box<dyn Task>, PluginError> {
        let entry = self.registry.find(PluginKind::Task, name)?;
        Ok(Box::new(wasm::WasmTask::load(&self.host, entry, ctx, &self.grants)?))
    }

    /// Loads a dynamics rule plugin.
    pub fn dynamics(&self, name: &str, ctx: Arc<HostContext>) -> Result<Box<dyn DynamicsRule>, PluginError> {
        let entry = self.registry.find(PluginKind::Dynamics, name)?;
        Ok(Box::new(wasm::WasmDynamics::load(&self.host, entry, ctx, &self.grants)?))
    }

    /// Loads a segmenter: a native library given with `--native-segmenter` whose name
    /// matches, else a WASM plugin.
    pub fn segmenter(&self, name: &str, ctx: Arc<HostContext>) -> Result<Box<dyn Segmenter>, PluginError> {
        for path in &self.native {
            let s = native::NativeSegmenter::load(path)?;
            if s.name() == name {
                return Ok(Box::new(s));
            }
        }
        let entry = self.registry.find(PluginKind::Segmenter, name)?;
        Ok(Box::new(wasm::WasmSegmenter::load(&self.host, entry, ctx, &self.grants)?))
    }

    /// Loads a baseline plugin.
    pub fn baseline(&self, name: &str, ctx: Arc<HostContext>) -> Result<Box<dyn Baseline>, PluginError> {
        let entry = self.registry.find(PluginKind::Baseline, name)?;
        Ok(Box::new(wasm::WasmBaseline::load(&self.host, entry, ctx, &self.grants)?))
    }

    /// Loads any plugin from an entry (for `plugins check`), as the trait of its kind.
    pub fn load_entry(&self, entry: &PluginEntry, ctx: Arc<HostContext>) -> Result<LoadedPlugin, PluginError> {
        Ok(match entry.manifest.kind {
            PluginKind::Task => {
                LoadedPlugin::Task(Box::new(wasm::WasmTask::load(&self.host, entry, ctx, &self.grants)?))
            }
            PluginKind::Dynamics => {
                LoadedPlugin::Dynamics(Box::new(wasm::WasmDynamics::load(&self.host, entry, ctx, &self.grants)?))
            }
            PluginKind::Segmenter => {
                LoadedPlugin::Segmenter(Box::new(wasm::WasmSegmenter::load(&self.host, entry, ctx, &self.grants)?))
            }
            PluginKind::Baseline => {
                LoadedPlugin::Baseline(Box::new(wasm::WasmBaseline::load(&self.host, entry, ctx, &self.grants)?))
            }
        })
    }
}

/// A loaded plugin of any kind.
pub enum LoadedPlugin {
    /// A task.
    Task(Box<dyn Task>),
    /// A dynamics rule.
    Dynamics(Box<dyn DynamicsRule>),
    /// A segmenter.
    Segmenter(Box<dyn Segmenter>),
    /// A baseline.
    Baseline(Box<dyn Baseline>),
}
