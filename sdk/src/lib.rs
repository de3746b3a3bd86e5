//! # l2d2-sdk: write l2d2 plugins as WebAssembly components
//!
//! l2d2 loads four kinds of plugin, each a WebAssembly component built for
//! `wasm32-wasip2` against the WIT package `l2d2:plugin@0.1.0` (in this crate's `wit/`):
//!
//! | kind | world | implement | export with |
//! |---|---|---|---|
//! | task | `task` | [`Task`] | [`export_task!`] |
//! | dynamics rule | `dynamics` | [`DynamicsRule`] + [`RuleState`] | [`export_dynamics!`] |
//! | segmenter | `segmenter` | [`Segmenter`] | [`export_segmenter!`] |
//! | baseline method | `baseline` | [`Baseline`] + [`MethodState`] | [`export_baseline!`] |
//!
//! Every plugin may call the engine through [`host`]: logging, the scene's cameras,
//! forward and inverse kinematics, and [`host::LearnedModel`], a neural network the engine
//! trains and runs for the plugin.
//!
//! A plugin crate is a `cdylib` with a `plugin.toml` manifest next to its `Cargo.toml`:
//!
//! ```toml
//! name = "my-task"
//! kind = "task"          # task | dynamics | segmenter | baseline
//! version = "0.1.0"
//! interface = "0.1.0"    # the l2d2:plugin version it was built against
//! description = "What it does, in one line."
//! capabilities = []      # e.g. ["clock"]; the user must grant each one
//! ```
//!
//! ## A task
//!
//! ```no_run
//! use l2d2_sdk::prelude::*;
//!
//! struct Reach;
//!
//! impl Task for Reach {
//!     fn info() -> TaskInfo {
//!         TaskInfo {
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
//!             budget: Budget { drawings: 10, physical: 2 },
//!             segments: vec![SegmentInfo { name: "reach".into(), weight: 1.0 }],
//!             stroke_points: 100,
//!         }
//!     }
//!     fn sample_scene(seed: u64, cell: Workcell) -> Vec<ObjectState> {
//!         let mut rng = SplitMix::new(seed);
//!         let (x, y) = (rng.range(-0.3, 0.3), rng.range(0.5, 0.9));
//!         vec![ObjectState::resting(Vec3::new(x, y, cell.table_top_z + 0.025))]
//!     }
//!     fn expert_plan(_cell: Workcell, _robot: RobotState, objects: Vec<ObjectState>) -> Vec<Keyframe> {
//!         let above = objects[0].pose.position + Vec3::new(0.0, 0.0, 0.05);
//!         vec![Keyframe { tcp: Pose::new(above, Quat::DOWN), gripper: GripperAction::Open, speed: 0.3, dwell: 0.0 }]
//!     }
//!     fn score(_cell: Workcell, rollout: Vec<Frame>) -> Vec<SegmentScore> {
//!         let reached = rollout.iter().any(|f| f.robot.tcp.position.distance(f.objects[0].pose.position) < 0.06);
//!         vec![SegmentScore { name: "reach".into(), weight: 1.0, score: if reached { 1.0 } else { 0.0 } }]
//!     }
//! }
//!
//! l2d2_sdk::export_task!(Reach);
//! ```
//!
//! ## A dynamics rule
//!
//! A rule keeps the object states of one scene between steps, so each step carries only
//! the robot's state. `step` returns a bit mask of the objects it changed; the engine then
//! reads [`RuleState::states`].
//!
//! ```no_run
//! use std::cell::RefCell;
//! use l2d2_sdk::prelude::*;
//!
//! struct Sticky;
//! struct StickyState { states: RefCell<Vec<ObjectState>> }
//!
//! impl DynamicsRule for Sticky {
//!     type Rule = StickyState;
//!     fn info() -> RuleInfo { RuleInfo { name: "sticky".into(), description: "Objects follow a closed gripper.".into() } }
//! }
//! impl RuleState for StickyState {
//!     fn new(_cell: Workcell, _specs: Vec<ObjectSpec>, states: Vec<ObjectState>, _robot: RobotState) -> Self {
//!         StickyState { states: RefCell::new(states) }
//!     }
//!     fn set_states(&self, states: Vec<ObjectState>) { *self.states.borrow_mut() = states; }
//!     fn step(&self, robot: RobotState, _dt: f64) -> u64 {
//!         let mut changed = 0;
//!         for (i, s) in self.states.borrow_mut().iter_mut().enumerate() {
//!             if robot.gripper_closed && s.pose.position.distance(robot.tcp.position) < 0.03 {
//!                 s.pose.position = robot.tcp.position;
//!                 changed |= 1 << i;
//!             }
//!         }
//!         changed
//!     }
//!     fn states(&self) -> Vec<ObjectState> { self.states.borrow().clone() }
//! }
//!
//! l2d2_sdk::export_dynamics!(Sticky);
//! ```
//!
//! ## A segmenter
//!
//! ```no_run
//! use l2d2_sdk::prelude::*;
//!
//! struct Nothing;
//! impl Segmenter for Nothing {
//!     fn info() -> SegmenterInfo { SegmenterInfo { name: "nothing".into(), description: "Finds nothing.".into() } }
//!     fn segment(_image: Image, _prompts: Vec<String>) -> Result<Vec<Detection>, String> { Ok(vec![]) }
//! }
//! l2d2_sdk::export_segmenter!(Nothing);
//! ```
//!
//! ## A baseline method
//!
//! A baseline says which inputs it asks of the teacher ([`TeacherInput`]) and turns them
//! into a 3D trajectory, typically by fitting a [`host::LearnedModel`] on task
//! demonstrations. See the `baselines/` plugins of the l2d2 repository.
//!
//! Build with `cargo build --release --target wasm32-wasip2` and load the `.wasm` (with its
//! `plugin.toml` beside it, same stem) with `l2d2 --plugins DIR ...`.

#![deny(missing_docs)]

#[doc(hidden)]
#[allow(missing_docs, clippy::all)]
pub mod task_bindings {
    wit_bindgen::generate!({
        path: "wit",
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
        path: "wit",
        world: "dynamics",
        pub_export_macro: true,
        default_bindings_module: "$crate::dynamics_bindings",
        with: {
            "l2d2:plugin/types@0.1.0": crate::task_bindings::l2d2::plugin::types,
            "l2d2:plugin/host@0.1.0": crate::task_bindings::l2d2::plugin::host,
        },
    });
}

#[doc(hidden)]
#[allow(missing_docs, clippy::all)]
pub mod segmenter_bindings {
    wit_bindgen::generate!({
        path: "wit",
        world: "segmenter",
        pub_export_macro: true,
        default_bindings_module: "$crate::segmenter_bindings",
        with: {
            "l2d2:plugin/types@0.1.0": crate::task_bindings::l2d2::plugin::types,
            "l2d2:plugin/host@0.1.0": crate::task_bindings::l2d2::plugin::host,
        },
    });
}

#[doc(hidden)]
#[allow(missing_docs, clippy::all)]
pub mod baseline_bindings {
    wit_bindgen::generate!({
        path: "wit",
        world: "baseline",
        pub_export_macro: true,
        default_bindings_module: "$crate::baseline_bindings",
        with: {
            "l2d2:plugin/types@0.1.0": crate::task_bindings::l2d2::plugin::types,
            "l2d2:plugin/host@0.1.0": crate::task_bindings::l2d2::plugin::host,
        },
    });
}

pub mod geometry;
pub mod math;
pub mod plan;
pub mod rng;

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

/// Implement this for a task plugin.
pub use task_bindings::exports::l2d2::plugin::task_api::Guest as Task;
pub use task_bindings::exports::l2d2::plugin::task_api::{Budget, SegmentInfo, TaskInfo};

/// Implement this for a dynamics-rule plugin (with [`RuleState`] for its per-scene state).
pub use dynamics_bindings::exports::l2d2::plugin::dynamics_api::Guest as DynamicsRule;
/// The per-scene state of a dynamics rule.
pub use dynamics_bindings::exports::l2d2::plugin::dynamics_api::GuestRule as RuleState;
pub use dynamics_bindings::exports::l2d2::plugin::dynamics_api::RuleInfo;

/// Implement this for a segmenter plugin.
pub use segmenter_bindings::exports::l2d2::plugin::segmenter_api::Guest as Segmenter;
pub use segmenter_bindings::exports::l2d2::plugin::segmenter_api::SegmenterInfo;

/// Implement this for a baseline plugin (with [`MethodState`] for a fitted instance).
pub use baseline_bindings::exports::l2d2::plugin::baseline_api::Guest as Baseline;
/// A fitted instance of a baseline method.
pub use baseline_bindings::exports::l2d2::plugin::baseline_api::GuestMethod as MethodState;
pub use baseline_bindings::exports::l2d2::plugin::baseline_api::{
    BaselineInfo, Example, KeypointHeight, TeacherInput, TeacherInputs,
};

/// Everything a plugin usually needs, in one import.
pub mod prelude {
    pub use crate::geometry::*;
    pub use crate::host;
    pub use crate::plan::*;
    pub use crate::rng::SplitMix;
    pub use crate::types::*;
    pub use crate::{
        Baseline, BaselineInfo, Budget, DynamicsRule, Example, KeypointHeight, MethodState, RuleInfo, RuleState,
        SegmentInfo, Segmenter, SegmenterInfo, Task, TaskInfo, TeacherInput, TeacherInputs,
    };
}

/// Exports a type implementing [`Task`] as the plugin's task.
#[macro_export]
macro_rules! export_task {
    ($t:ident) => {
        $crate::task_bindings::export!($t with_types_in $crate::task_bindings);
    };
}

/// Exports a type implementing [`DynamicsRule`] as the plugin's rule.
#[macro_export]
macro_rules! export_dynamics {
    ($t:ident) => {
        $crate::dynamics_bindings::export!($t with_types_in $crate::dynamics_bindings);
    };
}

/// Exports a type implementing [`Segmenter`] as the plugin's segmenter.
#[macro_export]
macro_rules! export_segmenter {
    ($t:ident) => {
        $crate::segmenter_bindings::export!($t with_types_in $crate::segmenter_bindings);
    };
}

/// Exports a type implementing [`Baseline`] as the plugin's baseline method.
#[macro_export]
macro_rules! export_baseline {
    ($t:ident) => {
        $crate::baseline_bindings::export!($t with_types_in $crate::baseline_bindings);
    };
}
