//! Learning with burn: the batched MLP ensembles behind the 2D-to-3D mapping net f_phi, the
//! behaviour-cloning policy and the models plugins ask the engine to train, and a small
//! sequence transformer for plugins whose methods read trajectories as token sequences, and a
//! small convolutional network for plugins that read images (sketch rasters, camera images).

pub mod conv;
pub mod device;
pub mod error;
mod inference;
mod init;
pub mod mapping;
pub mod mlp;
pub mod normalize;
pub mod policy;
pub mod stage;
pub mod train;
pub mod transformer;

pub use conv::{ConvConfig, ConvHead, ConvModel};
pub use device::{inference_device, training_device};
pub use error::LearnError;
pub use mlp::{Activation, MlpConfig, MlpWeights, Scratch};
pub use normalize::Standardizer;
pub use train::{Dataset, LossSpec, TrainOptions, TrainReport, train};
pub use transformer::{TransformerConfig, TransformerModel};

#[cfg(test)]
mod tests;
