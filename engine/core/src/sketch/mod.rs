//! Drawings: the format people (and simulated teachers) produce, its validation, resampling
//! and smoothing. A leaf: turning drawings into demonstrations (paper Algorithm 2) is
//! [`l2d2_teach::aggregate`]'s job.

pub mod drawing;
pub mod stroke;

pub use drawing::{Drawing, DrawingError, GripperEvent, ImageRef, RotationKeyframe};
pub use stroke::{Resampled, Smoothing, resample, savitzky_golay};
