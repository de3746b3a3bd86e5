//! # l2d2: robot learning from 2D drawings
//!
//! The `l2d2` command ([`cli`]) and the web app ([`webapp`]) on top of the engine's crates,
//! with the model folders both of them write ([`model_folder`]). The engine's layers, each a
//! crate that can only use the ones below it:
//!
//! | crate | what it holds |
//! |---|---|
//! | `l2d2-core` | poses, the UR10, the camera, the scene, drawings, demonstrations, the world |
//! | `l2d2-plugin` | the WebAssembly plugin host and the built-in plugins |
//! | `l2d2-learn` | the mapping ensemble, policies and learned models (burn) |
//! | `l2d2-workcell` | renderer, simulator, workbench, segmentation, perception, synthetic images |
//! | `l2d2-teach` | simulated teachers, aggregation, methods, teaching folders |
//! | `l2d2-eval` | rollouts, the paper's experiments, statistics, reports |
//!
//! They are re-exported here under their module names, so `l2d2::scene::Scene`,
//! `l2d2::plugin::Plugins` and `l2d2::eval::experiment` name the same items as the crates do.

pub mod advice;
pub mod cli;
pub mod model_folder;
pub mod webapp;

pub use l2d2_core::{Camera, Intrinsics, Pixel, Pose, Robot, Scene, Twist};
pub use l2d2_core::{camera, demo, files, log, rng, robot, scene, sketch, spatial, world};
pub use l2d2_eval as eval;
pub use l2d2_eval::plot;
pub use l2d2_learn as learn;
pub use l2d2_plugin as plugin;
pub use l2d2_teach::{aggregate, error, method, teacher, teaching};
pub use l2d2_workcell::{learned_models, perception, render, segmentation, sim, synth, workbench};
