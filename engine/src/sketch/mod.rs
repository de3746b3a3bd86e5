//! Drawings: the format people (and simulated teachers) produce, its validation, resampling
//! and smoothing, and the aggregation of drawings into demonstrations (paper Algorithm 2).

pub mod aggregate;
pub mod drawing;
pub mod stroke;

pub use aggregate::{AggregateError, Aggregator};
pub use drawing::{Drawing, DrawingError, GripperEvent, ImageRef, RotationKeyframe};
pub use stroke::{Resampled, Smoothing, resample, savitzky_golay};
