//! Seeded weight initialisation for the burn models plugins ask for: every parameter drawn from
//! the engine's generator (burn's own generator is global, so two threads would race for it).

use burn::module::{ModuleMapper, Param};
use burn::prelude::*;

use l2d2_core::rng::Rng;

/// Re-initialises every parameter it maps: weights uniform in +-1/sqrt(fan-in) (PyTorch's
/// default; a linear weight is `[in, out]`, a convolution kernel `[out, in, kh, kw]`), biases
/// and layer-norm shifts zero, layer-norm scales one, learned positions uniform in +-0.02.
pub(crate) struct SeededInit {
    rng: Rng,
    path: Vec<String>,
}

impl SeededInit {
    /// An initialiser drawing from `stream` of `seed`.
    pub(crate) fn new(seed: u64, stream: &str) -> Self {
        Self { rng: Rng::derive(seed, stream), path: Vec::new() }
    }
}

impl ModuleMapper for SeededInit {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let shape = param.lazy_shape();
        let device = param.lazy_device();
        let n = shape.num_elements();
        let dims = shape.dims::<D>();
        let values: Vec<f32> = match self.path.last().map(String::as_str) {
            Some("gamma") => vec![1.0; n],
            Some("beta") | Some("bias") => vec![0.0; n],
            Some("position") => (0..n).map(|_| self.rng.range(-0.02, 0.02) as f32).collect(),
            _ => {
                let fan_in = if D == 4 { dims[1] * dims[2] * dims[3] } else { dims[0] };
                let bound = 1.0 / (fan_in.max(1) as f64).sqrt();
                (0..n).map(|_| self.rng.range(-bound, bound) as f32).collect()
            }
        };
        Param::from_data(TensorData::new(values, dims), &device)
    }
}
