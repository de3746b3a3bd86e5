//! # l2d2-sdk: write l2d2 plugins as WebAssembly components
//!
//! l2d2 loads four kinds of plugin, each a WebAssembly component built for `wasm32-wasip2`
//! against the WIT package `l2d2:plugin@0.3.0` (this crate's `wit/since_v0.3.0/`). You write
//! plain Rust against the traits below; the generated bindings stay inside this crate.
//!
//! | kind | implement | export with |
//! |---|---|---|
//! | task | [`Task`] | [`export_task!`] |
//! | dynamics rule | [`DynamicsRule`] | [`export_dynamics!`] |
//! | segmenter | [`Segmenter`] | [`export_segmenter!`] |
//! | baseline method | [`Baseline`] | [`export_baseline!`] |
//!
//! Every call returns [`Result`]: return an [`Error`] (with [`bail!`], [`ensure!`],
//! [`Context::context`] or `?` on a `String` error) and the engine stops the command with
//! `plugin 'NAME' failed in CALL: reported: MESSAGE`, instead of a panic. Every plugin may
//! call the engine through [`host`] (the scene's cameras, forward and inverse kinematics,
//! [`host::LearnedModel`], a network the engine trains and runs for the plugin) and log
//! with [`info!`], [`warn!`], [`debug!`] and [`error!`].
//!
//! A plugin crate is a `cdylib` with a `plugin.toml` manifest next to its `Cargo.toml`:
//!
//! ```toml
//! name = "my-task"       # must equal the name the plugin reports in info()
//! kind = "task"          # task | dynamics | segmenter | baseline
//! version = "0.1.0"      # the plugin's own version
//! interface = "0.3.0"    # the l2d2:plugin version it was built against (this SDK's)
//! description = "What it does, in one line."
//! capabilities = []      # e.g. ["clock"]; the user must grant each one
//! ```
//!
//! Start from `l2d2 plugins new --kind task my-task`, which writes a buildable crate; its
//! README walks through build, check, run and debug.
//!
//! ## Versions
//!
//! For 0.x the minor number is the major one: the engine loads components built against
//! every `0.MINOR.*` it supports (today 0.1, 0.2 and 0.3), whatever the patch. Plugins built
//! against SDK 0.1 or 0.2 keep loading unchanged. 0.3 added convolutional learned models
//! ([`host::LearnedModel::create_conv`]); nothing else changed.
//!
//! ## A task
//!
//! ```no_run
//! use l2d2_sdk::prelude::*;
//!
//! #[derive(Default)]
//! struct Reach;
//!
//! impl Task for Reach {
//!     fn info(&self) -> Result<TaskInfo> {
//!         Ok(TaskInfo {
//!             name: "reach".into(),
//!             description: "Touch the red cube.".into(),
//!             objects: vec![ObjectSpec {
//!                 name: "cube".into(),
//!                 prompt: "red cube".into(),
//!                 shape: Shape::Box(Vec3::new(0.05, 0.05, 0.05)),
//!                 color: Rgb { r: 200, g: 30, b: 30 },
//!                 movable: true,
//!             }],
//!             dynamics: vec![],
//!             horizon_s: 10.0,
//!             segments: vec![SegmentInfo { name: "reach".into(), weight: 1.0 }],
//!             stroke_points: 100,
//!         })
//!     }
//!     fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>> {
//!         let mut rng = SplitMix::new(seed);
//!         let (x, y) = (rng.range(-0.3, 0.3), rng.range(0.5, 0.9));
//!         Ok(vec![ObjectState::resting(Vec3::new(x, y, cell.table_top_z + 0.025))])
//!     }
//!     fn expert_plan(&mut self, _cell: &Workcell, _robot: &RobotState, objects: &[ObjectState]) -> Result<Vec<Keyframe>> {
//!         let cube = objects.first().context("the scene has no cube")?;
//!         let above = cube.pose.position + Vec3::new(0.0, 0.0, 0.05);
//!         Ok(vec![keyframe(above, Quat::DOWN, GripperAction::Open, 0.3, 0.0)])
//!     }
//!     fn score(&mut self, _cell: &Workcell, rollout: &[Frame]) -> Result<Vec<SegmentScore>> {
//!         let reached = ever(rollout, |f| f.robot.tcp.position.distance(f.objects[0].pose.position) < 0.06);
//!         Ok(vec![segment("reach", 1.0, reached)])
//!     }
//! }
//!
//! l2d2_sdk::export_task!(Reach);
//! ```
//!
//! ## A dynamics rule
//!
//! The SDK keeps each scene's object states: [`DynamicsRule::step`] gets them as a mutable
//! slice (held objects already moved with the gripper) and the SDK tells the engine which
//! ones changed. Return [`Claims`] for objects your rule controls, so gravity leaves them
//! where you put them. The order of everything the engine does in a step, and which shapes
//! support which, is in [`rule`].
//!
//! ```no_run
//! use l2d2_sdk::prelude::*;
//!
//! /// Objects inside a region on the table ride a conveyor along +x.
//! struct Conveyor { speed: f64 }
//!
//! impl DynamicsRule for Conveyor {
//!     fn info() -> RuleInfo {
//!         RuleInfo { name: "conveyor".into(), description: "Carries objects along +x at 5 cm/s.".into() }
//!     }
//!     fn start(_cell: &Workcell, _specs: &[ObjectSpec], _objects: &[ObjectState], _robot: &RobotState) -> Result<Self> {
//!         Ok(Conveyor { speed: 0.05 })
//!     }
//!     fn step(&mut self, _robot: &RobotState, dt: f64, objects: &mut [ObjectState]) -> Result<Claims> {
//!         let mut claims = Claims::NONE;
//!         for (i, o) in objects.iter_mut().enumerate() {
//!             if !o.held && o.pose.position.y > 0.9 {
//!                 o.pose.position.x += self.speed * dt;
//!                 claims.claim(i);
//!             }
//!         }
//!         Ok(claims)
//!     }
//! }
//!
//! l2d2_sdk::export_dynamics!(Conveyor);
//! ```
//!
//! ## A segmenter
//!
//! ```no_run
//! use l2d2_sdk::prelude::*;
//!
//! #[derive(Default)]
//! struct Nothing;
//! impl Segmenter for Nothing {
//!     fn info() -> SegmenterInfo { SegmenterInfo { name: "nothing".into(), description: "Finds nothing.".into() } }
//!     fn segment(&mut self, _image: &Image, _prompts: &[String]) -> Result<Vec<Detection>> { Ok(vec![]) }
//! }
//! l2d2_sdk::export_segmenter!(Nothing);
//! ```
//!
//! A backend that labels pixels turns each prompt's pixels into detections with [`blobs`]
//! (4-connected blobs of a mask) and [`blob_detection`] (mask, box and centroid of one blob, as
//! the engine expects them); `color` and `learned` (`plugins/segmenters/`) do. A plugin that
//! runs a model of its own reads it from a folder beside it granted by the manifest
//! (`capabilities = ["read:model"]`, then `std::fs::read("model/...")`; the user passes
//! `--grant NAME`): `learned` runs the engine's checkpoints that way, and
//! `l2d2 segment-eval --segmenter NAME` measures any backend against ground-truth masks.
//!
//! ## A baseline method
//!
//! A baseline is a sketch method: it says which inputs it asks of the teacher
//! ([`TeacherInput`]: a drawing, a second-view drawing, heights typed at key points, rotation
//! sliders, gripper marks) and turns them into a 3D trajectory, typically with a
//! [`host::LearnedModel`] fitted on task demonstrations. `l2d2 reproduce --methods NAME` runs
//! it under the experiment's protocol, next to the built-in methods and with their seeds:
//!
//! 1. `Baseline::new(seed)`, then `fit` on `training_demos` examples. Each [`Example`] is an
//!    expert demonstration of the task with its *hindsight sketch*: state `i` of
//!    `trajectory` appears at `inputs.drawing.points[i]` (so the two zip), the gripper marks
//!    sit where the gripper changed, `heights` are the TCP's height above the table top where
//!    the plan's keyframes were reached, and a second-view drawing is the same states seen
//!    by `second_camera`. Only the inputs listed in `info().inputs` are filled in.
//! 2. `reconstruct` for each of the teacher's demonstrations: the simulated person's drawing
//!    of a new scene (hand jitter, drift, button slips; no depth), the heights they type
//!    (their guesses, with a person's error), their second drawing made on its own.
//! 3. The engine rolls each trajectory out on the robot from that scene and records the
//!    demonstration; the policy (the same for every method) learns from the recordings.
//!    Each sketch costs the teacher its drawings and a scene reset (it is drawn on a photo of
//!    a scene set up by hand); `rollout_required: true` adds the robot time, as a rollout on a
//!    real robot would. A reconstruction that fails (an error, an empty trajectory, a state
//!    that is not finite) is skipped and counted in the report's "failed reconstructions".
//! 4. `fit`'s `FitReport::final_loss` is the report's "fit loss": the method's own training
//!    loss at its end (an engine-trained model's: on standardised targets, unitless, averaged
//!    over the last 5% of steps), so compare it only within one method.
//!
//! `l2d2 plugins check` tests a baseline the same way on a few demonstrations of a task and
//! three held-out sketches, naming a reconstruction that is not finite or far off.
//!
//! A complete one, mapping each drawn point to 3D with an engine-trained network:
//!
//! ```no_run
//! use l2d2_sdk::prelude::*;
//!
//! struct PixelMap { seed: u64, model: Option<host::LearnedModel> }
//!
//! fn scaled(p: &Pixel) -> [f32; 2] { [(p.u / 1000.0) as f32, (p.v / 1000.0) as f32] }
//!
//! impl Baseline for PixelMap {
//!     fn info() -> BaselineInfo {
//!         BaselineInfo {
//!             name: "pixel-map".into(),
//!             description: "Each drawn pixel mapped to 3D by a network.".into(),
//!             inputs: vec![TeacherInput::Drawing, TeacherInput::GripperMarks],
//!             second_camera: None,
//!             training_demos: 20,
//!             rollout_required: false,
//!         }
//!     }
//!     fn new(seed: u64) -> Result<Self> { Ok(PixelMap { seed, model: None }) }
//!     fn fit(&mut self, examples: &[Example]) -> Result<FitReport> {
//!         let (mut x, mut y) = (Vec::new(), Vec::new());
//!         for e in examples {
//!             // Hindsight sketches: stroke point i is where state i appears.
//!             for (p, s) in e.inputs.drawing.points.iter().zip(&e.trajectory) {
//!                 x.extend(scaled(p));
//!                 y.extend([s.tcp.position.x as f32, s.tcp.position.y as f32, s.tcp.position.z as f32]);
//!             }
//!         }
//!         ensure!(!x.is_empty(), "no drawing points to fit on");
//!         let spec = ModelSpec::Mlp(MlpSpec { inputs: 2, hidden: vec![64, 64], outputs: 3, activation: Activation::Relu, ensemble: 1 });
//!         let model = host::LearnedModel::create(&spec, self.seed)?;
//!         let report = model.fit(&x, &y, (x.len() / 2) as u32, FitOptions { steps: 1000, batch_size: 128, learning_rate: 3e-3, seed: self.seed })?;
//!         self.model = Some(model);
//!         Ok(report)
//!     }
//!     fn reconstruct(&mut self, inputs: &TeacherInputs) -> Result<Vec<RobotState>> {
//!         let model = self.model.as_ref().context("reconstruct was called before fit")?;
//!         let x: Vec<f32> = inputs.drawing.points.iter().flat_map(scaled).collect();
//!         let y = model.predict(&x, inputs.drawing.points.len() as u32)?;
//!         let positions = y.chunks(3).map(|p| Vec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])));
//!         Ok(trajectory_with_marks(positions, &inputs.drawing.gripper, 0.085))
//!     }
//! }
//! l2d2_sdk::export_baseline!(PixelMap);
//! ```
//!
//! `l2d2 plugins new --kind baseline NAME` writes this crate; `plugins/baselines/rt-traj` in
//! the l2d2 repository is a fuller one (heights, resampling, a sequence transformer), and
//! `plugins/baselines/s2s` one that reads images: two views rasterised to 64 x 64 sketches and
//! encoded by a convolutional model, made like this:
//!
//! ```no_run
//! use l2d2_sdk::prelude::*;
//! # fn f() -> Result<()> {
//! let spec = host::ConvSpec {
//!     views: 2, channels: 2, height: 64, width: 64,   // a row: 2 views x 2 x 64 x 64 numbers
//!     filters: vec![8, 16, 32],                         // stride-2 3x3 convolutions: 32, 16, 8 px
//!     shared_encoder: true,                             // one encoder for both views
//!     head: host::ConvHead::Vector(host::VectorHead { latent: 128, hidden: vec![256], outputs: 60 }),
//! };
//! let model = host::LearnedModel::create_conv(&spec, 7)?;
//! # let _ = model; Ok(()) }
//! ```
//!
//! `ConvHead::Dense(classes)` instead gives class probabilities for every pixel of one view
//! (targets: one-hot masks, `classes` x `height` x `width` a row), for a learned segmenter.
//!
//! Build with `cargo build --release --target wasm32-wasip2`, put `NAME.wasm` and its
//! manifest as `NAME.toml` in a folder, and run `l2d2 --plugins FOLDER plugins check NAME`.

#![deny(missing_docs)]

#[doc(hidden)]
#[allow(missing_docs, clippy::all)]
pub mod task_bindings {
    wit_bindgen::generate!({
        path: "wit/since_v0.3.0",
        world: "task",
        pub_export_macro: true,
        additional_derives: [PartialEq],
        default_bindings_module: "$crate::task_bindings",
    });
}

#[doc(hidden)]
#[allow(missing_docs, clippy::all)]
pub mod dynamics_bindings {
    wit_bindgen::generate!({
        path: "wit/since_v0.3.0",
        world: "dynamics",
        pub_export_macro: true,
        default_bindings_module: "$crate::dynamics_bindings",
        with: {
            "l2d2:plugin/types@0.3.0": crate::task_bindings::l2d2::plugin::types,
            "l2d2:plugin/host@0.3.0": crate::task_bindings::l2d2::plugin::host,
        },
    });
}

#[doc(hidden)]
#[allow(missing_docs, clippy::all)]
pub mod segmenter_bindings {
    wit_bindgen::generate!({
        path: "wit/since_v0.3.0",
        world: "segmenter",
        pub_export_macro: true,
        default_bindings_module: "$crate::segmenter_bindings",
        with: {
            "l2d2:plugin/types@0.3.0": crate::task_bindings::l2d2::plugin::types,
            "l2d2:plugin/host@0.3.0": crate::task_bindings::l2d2::plugin::host,
        },
    });
}

#[doc(hidden)]
#[allow(missing_docs, clippy::all)]
pub mod baseline_bindings {
    wit_bindgen::generate!({
        path: "wit/since_v0.3.0",
        world: "baseline",
        pub_export_macro: true,
        default_bindings_module: "$crate::baseline_bindings",
        with: {
            "l2d2:plugin/types@0.3.0": crate::task_bindings::l2d2::plugin::types,
            "l2d2:plugin/host@0.3.0": crate::task_bindings::l2d2::plugin::host,
        },
    });
}

pub mod baseline;
mod error;
pub mod geometry;
mod log;
pub mod math;
pub mod plan;
pub mod rng;
pub mod rule;
pub mod segmenter;
pub mod task;
pub mod upsample;

pub use baseline::{Baseline, BaselineInfo, Example, KeypointHeight, TeacherInput, TeacherInputs};
pub use error::{Context, Error, Result};
pub use rule::{Claims, DynamicsRule, RuleInfo, StepOutcome};
pub use segmenter::{Segmenter, SegmenterInfo, blob_detection, blobs, object_blobs};
pub use task::{SegmentInfo, Task, TaskInfo};
pub use upsample::{PixelClasses, shrink_rgb, upsample_classes};

/// What the export macros expand to; not an API.
#[doc(hidden)]
pub mod __private {
    use std::cell::RefCell;
    use std::thread::LocalKey;

    /// Runs `f` on the plugin's one instance, made with `Default` on first use. The engine calls a
    /// component from one thread and never re-enters it, so the borrow cannot clash.
    pub fn with_instance<T: Default + 'static, R>(
        key: &'static LocalKey<RefCell<Option<T>>>,
        f: impl FnOnce(&mut T) -> R,
    ) -> R {
        key.with(|cell| f(cell.borrow_mut().get_or_insert_with(T::default)))
    }
}

/// The shared records of the interface (vectors, poses, scenes, drawings, images, ...).
pub use task_bindings::l2d2::plugin::types;

/// What the engine offers every plugin: logging, cameras, kinematics, learned models.
pub mod host {
    pub use crate::task_bindings::l2d2::plugin::host::*;

    /// Logs at info level.
    pub fn info(message: &str) {
        log(LogLevel::Info, message);
    }

    /// Logs at warn level.
    pub fn warn(message: &str) {
        log(LogLevel::Warn, message);
    }
}

/// Everything a plugin usually needs, in one import.
pub mod prelude {
    pub use crate::geometry::*;
    pub use crate::host;
    pub use crate::math::QuatMean;
    pub use crate::plan::*;
    pub use crate::rng::SplitMix;
    pub use crate::types::*;
    pub use crate::{
        Baseline, BaselineInfo, Claims, Context, DynamicsRule, Error, Example, KeypointHeight, Result, RuleInfo,
        SegmentInfo, Segmenter, SegmenterInfo, Task, TaskInfo, TeacherInput, TeacherInputs,
    };
    pub use crate::{bail, ensure};
}
