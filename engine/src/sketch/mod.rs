//! Drawings: the format people (and simulated teachers) produce, its validation, resampling
//! and smoothing, and the aggregation of drawings into demonstrations (paper Algorithm 2).

pub mod drawing;

pub use drawing::{Drawing, DrawingError, GripperEvent, ImageRef, RotationKeyframe};
