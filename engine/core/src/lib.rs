//! # l2d2-core: the types every layer of L2D2 shares
//!
//! Poses and twists ([`spatial`]), the UR10's kinematics ([`robot`]), the pinhole camera and
//! its PCA placement ([`camera`]), the workcell description ([`scene`]), the world a plugin
//! sees ([`world`]), drawings ([`sketch`]) and demonstrations ([`demo`]), with seeded random
//! numbers ([`rng`]), safe file writing ([`files`]) and the engine's log ([`log`]).
//!
//! It knows no plugin host, no learning and no simulator: those crates build on it.

pub mod camera;
pub mod demo;
pub mod files;
pub mod log;
pub mod rng;
pub mod robot;
pub mod scene;
pub mod sketch;
pub mod spatial;
pub mod world;

pub use camera::{Camera, Intrinsics, Pixel};
pub use robot::Robot;
pub use scene::Scene;
pub use spatial::{Pose, Twist};

#[cfg(test)]
mod scene_tests;
