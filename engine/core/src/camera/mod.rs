//! The camera: pinhole model, information loss, PCA placement and the placement heat map
//! (paper Section 4.2).

pub mod model;
pub mod placement;

pub use model::{Camera, Intrinsics, MAX_IMAGE_SIDE, MIN_DEPTH_M, Pixel, Projection};
pub use placement::{CandidateScore, Pca, Placement, information_loss, optimal_camera, place, sample_box, sees_region};

#[cfg(test)]
mod tests;
