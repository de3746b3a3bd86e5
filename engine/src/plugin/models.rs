//! Engine-owned learned models that plugins create, fit and query through the
//! `learned-model` host resource: the network lives and trains in the engine (burn), the
//! plugin only passes numbers.

use crate::learn::{Activation, Dataset, LossSpec, MlpConfig, MlpWeights, Scratch, Standardizer, TrainOptions, train};

/// The most rows one `fit` or `predict` call may pass.
pub const MAX_ROWS: usize = 1_000_000;

/// A model held for a plugin.
#[derive(Debug)]
pub struct ModelHandle {
    config: MlpConfig,
    weights: MlpWeights,
    x_norm: Standardizer,
    y_norm: Standardizer,
    seed: u64,
}

/// What a plugin may ask for.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelRequest {
    /// An MLP ensemble.
    Mlp(MlpConfig),
    /// A transformer encoder; not provided by this engine version.
    Transformer,
}

impl ModelHandle {
    /// Creates a model, or says why it cannot.
    pub fn create(request: ModelRequest, seed: u64) -> Result<Self, String> {
        match request {
            ModelRequest::Mlp(config) => {
                config.validate()?;
                let weights = MlpWeights::init(&config, seed);
                Ok(Self {
                    x_norm: Standardizer::identity(config.inputs),
                    y_norm: Standardizer::identity(config.outputs),
                    config,
                    weights,
                    seed,
                })
            }
            ModelRequest::Transformer => {
                Err("transformer models are not available in this engine version (l2d2 0.1 provides MLP ensembles); \
                 flatten the sequence and use an mlp spec"
                    .into())
            }
        }
    }

    /// Fits the model (standardising inputs and targets first); returns (steps, final loss).
    pub fn fit(
        &mut self,
        inputs: &[f32],
        targets: &[f32],
        rows: usize,
        opts: TrainOptions,
    ) -> Result<(usize, f64), String> {
        self.check_rows(inputs, rows, self.config.inputs, "inputs")?;
        self.check_rows(targets, rows, self.config.outputs, "targets")?;
        if opts.steps == 0 || opts.steps > 200_000 {
            return Err(format!("steps must be 1..=200000, found {}", opts.steps));
        }
        if !(opts.learning_rate.is_finite() && opts.learning_rate > 0.0 && opts.learning_rate < 1.0) {
            return Err(format!("learning-rate must be in (0, 1), found {}", opts.learning_rate));
        }
        self.x_norm = Standardizer::fit(inputs, self.config.inputs, &[]);
        self.y_norm = Standardizer::fit(targets, self.config.outputs, &[]);
        let mut x = inputs.to_vec();
        let mut y = targets.to_vec();
        self.x_norm.apply(&mut x);
        self.y_norm.apply(&mut y);
        let opts = TrainOptions { seed: opts.seed ^ self.seed, ..opts };
        let (w, report) = train(
            &self.weights,
            &Dataset { inputs: &x, targets: &y, rows },
            &LossSpec::mse(self.config.outputs),
            &opts,
            |_| {},
        )?;
        self.weights = w;
        Ok((report.steps, report.final_loss))
    }

    /// Predicts `rows` rows (ensemble mean, in target units).
    pub fn predict(&self, inputs: &[f32], rows: usize) -> Result<Vec<f32>, String> {
        self.check_rows(inputs, rows, self.config.inputs, "inputs")?;
        let (ni, no) = (self.config.inputs, self.config.outputs);
        let mut out = vec![0f32; rows * no];
        let mut scratch = Scratch::default();
        let mut row = vec![0f32; ni];
        for r in 0..rows {
            row.copy_from_slice(&inputs[r * ni..(r + 1) * ni]);
            self.x_norm.apply(&mut row);
            self.weights.predict(&row, &mut out[r * no..(r + 1) * no], None, &mut scratch);
        }
        self.y_norm.invert(&mut out);
        Ok(out)
    }

    fn check_rows(&self, data: &[f32], rows: usize, cols: usize, what: &str) -> Result<(), String> {
        if rows == 0 || rows > MAX_ROWS {
            return Err(format!("rows must be 1..={MAX_ROWS}, found {rows}"));
        }
        if data.len() != rows * cols {
            return Err(format!(
                "{what}: {rows} rows of {cols} values need {} numbers, got {}",
                rows * cols,
                data.len()
            ));
        }
        if data.iter().any(|v| !v.is_finite()) {
            return Err(format!("{what} hold NaN or infinite values"));
        }
        Ok(())
    }
}

/// Maps the WIT activation to the engine's.
pub fn activation(a: super::bindings::wit::Activation) -> Activation {
    use super::bindings::wit::Activation as A;
    match a {
        A::Relu => Activation::Relu,
        A::Tanh => Activation::Tanh,
        A::Gelu => Activation::Gelu,
    }
}
