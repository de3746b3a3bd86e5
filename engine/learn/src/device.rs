//! Where burn runs. The one place that picks a backend: burn's pure-Rust CPU backend (Flex,
//! single-threaded, deterministic) by default. A GPU backend is a cargo feature and a line here
//! away.

use burn::tensor::Device;

/// The device training runs on, with autodiff.
pub fn training_device() -> Device {
    inference_device().autodiff()
}

/// The device without autodiff.
pub fn inference_device() -> Device {
    Device::flex()
}
