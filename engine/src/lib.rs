//! # l2d2: robot learning from 2D drawings
//!
//! The engine behind the `l2d2` command: the UR10 kinematics, the camera model with PCA
//! camera placement, the workcell simulation and its renderer, the WASM plugin host, the
//! 2D-to-3D mapping net, drawings and their aggregation into demonstrations, behaviour
//! cloning, the simulated teachers and the experiments of the L2D2 paper.
//!
//! Start with [`scene::Scene::load`] for a workcell, [`robot::Robot`] for kinematics,
//! [`camera`] for projection and placement, [`sim::Env`] for the simulator, [`plugin::Plugins`]
//! for tasks and rules, and [`eval::experiment`] for the paper's experiments.

pub mod aggregate;
pub mod camera;
pub mod cli;
pub mod demo;
pub mod error;
pub mod eval;
pub mod files;
pub mod learn;
pub mod learned_models;
pub mod log;
pub mod method;
pub mod model_folder;
pub mod perception;
pub mod plot;
pub mod plugin;
pub mod render;
pub mod rng;
pub mod robot;
pub mod scene;
pub mod segmentation;
pub mod sim;
pub mod sketch;
pub mod spatial;
pub mod synth;
pub mod teacher;
pub mod teaching;
pub mod webapp;
pub mod workbench;
pub mod world;

pub use camera::{Camera, Intrinsics, Pixel};
pub use robot::Robot;
pub use scene::Scene;
pub use spatial::{Pose, Twist};

#[cfg(test)]
mod scene_tests;
