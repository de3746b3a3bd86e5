//! # l2d2-workcell: the simulated workcell
//!
//! The software renderer ([`render`]), the simulator with its object-dynamics rule chain
//! ([`sim`]), the [`workbench`] that joins a scene, its plugins and the engine's learned models
//! ([`learned_models`]), segmentation of images ([`segmentation`]), perception of objects in
//! rendered or real images ([`perception`]) and synthetic scene images ([`synth`]).

pub mod learned_models;
pub mod perception;
pub mod render;
pub mod segmentation;
pub mod sim;
pub mod synth;
pub mod workbench;
