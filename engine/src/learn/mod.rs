//! Learning with burn: the batched MLP ensembles behind the 2D-to-3D mapping net f_phi, the
//! behaviour-cloning policy and the models plugins ask the engine to train.

pub mod device;
pub mod mapping;
pub mod mlp;
pub mod normalize;
pub mod policy;
pub mod train;

pub use device::{inference_device, training_device};
pub use mlp::{Activation, MlpConfig, MlpWeights, Scratch};
pub use normalize::Standardizer;
pub use train::{Dataset, LossSpec, TrainOptions, TrainReport, train};

#[cfg(test)]
mod tests;
