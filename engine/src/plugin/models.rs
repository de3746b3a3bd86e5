//! Engine-owned learned models that plugins create, fit and query through the
//! `learned-model` host resource: the network lives and trains in the engine (burn), the
//! plugin only passes numbers.

use crate::learn::{
    Activation, Dataset, LossSpec, MlpConfig, MlpWeights, Scratch, Standardizer, TrainOptions, TransformerConfig,
    TransformerModel, train,
};

/// The most rows one `fit` or `predict` call may pass.
pub const MAX_ROWS: usize = 1_000_000;

/// The most trainable numbers a plugin's model may have (64 MB of f32; training holds four
/// times that with gradients and Adam's moments). The plugin's memory cap does not cover
/// engine-side memory, so these limits do.
pub const MAX_PARAMETERS: usize = 16_000_000;

/// The most numbers one `predict` may return.
pub const MAX_OUTPUT_NUMBERS: usize = 16_000_000;

/// The most activation floats one training minibatch (or one `predict` chunk) may hold
/// (256 MB). A model whose single row needs more is refused when it is created.
pub const MAX_BATCH_ACTIVATIONS: usize = crate::learn::transformer::MAX_CHUNK_ACTIVATIONS;

/// The most parameters all of one plugin instance's live models may have together (freed
/// when a model is dropped or the instance goes).
pub const MAX_PLUGIN_PARAMETERS: usize = 32_000_000;

/// The most models one plugin instance may hold at once.
pub const MAX_PLUGIN_MODELS: usize = 64;

/// Training work one `fit` may ask for, in multiply-adds (about a minute here).
pub const MAX_FIT_WORK: f64 = 1.0e12;

/// Training work one plugin instance may spend over its life, in multiply-adds.
pub const MAX_PLUGIN_FIT_WORK: f64 = 5.0e12;

/// A model held for a plugin.
#[derive(Debug)]
pub struct ModelHandle {
    model: Model,
    seed: u64,
}

#[derive(Debug)]
enum Model {
    Mlp(Box<MlpModel>),
    Transformer(Box<TransformerModel>),
}

/// An MLP ensemble with the standardisation of its data.
#[derive(Debug)]
struct MlpModel {
    config: MlpConfig,
    weights: MlpWeights,
    x_norm: Standardizer,
    y_norm: Standardizer,
}

/// What a plugin may ask for.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelRequest {
    /// An MLP ensemble.
    Mlp(MlpConfig),
    /// A sequence transformer encoder.
    Transformer(TransformerConfig),
}

impl ModelHandle {
    /// Creates a model, or says why it cannot.
    pub fn create(request: ModelRequest, seed: u64) -> Result<Self, String> {
        let parameters = match &request {
            ModelRequest::Mlp(c) => c.validate().map(|_| c.parameters())?,
            ModelRequest::Transformer(c) => c.validate().map(|_| c.parameters())?,
        };
        if parameters > MAX_PARAMETERS {
            return Err(format!("the model has {parameters} parameters; at most {MAX_PARAMETERS} are allowed"));
        }
        let per_row = activations_per_row(&request);
        if per_row > MAX_BATCH_ACTIVATIONS {
            return Err(format!(
                "one row of this model holds {per_row} activations in training, over the {MAX_BATCH_ACTIVATIONS} a batch may hold: use fewer heads, layers or tokens"
            ));
        }
        let model = match request {
            ModelRequest::Mlp(config) => Model::Mlp(Box::new(MlpModel {
                weights: MlpWeights::init(&config, seed),
                x_norm: Standardizer::identity(config.inputs),
                y_norm: Standardizer::identity(config.outputs),
                config,
            })),
            ModelRequest::Transformer(config) => Model::Transformer(Box::new(TransformerModel::new(config, seed)?)),
        };
        Ok(Self { model, seed })
    }

    /// Trainable numbers.
    pub fn parameters(&self) -> usize {
        match &self.model {
            Model::Mlp(m) => m.config.parameters(),
            Model::Transformer(t) => t.config().parameters(),
        }
    }

    /// Multiply-adds `steps` of training at `batch` rows cost (forward and backward: three
    /// passes over every parameter a row touches, and attention's scores for transformers).
    pub fn fit_work(&self, steps: usize, batch: usize) -> f64 {
        let per_row = match &self.model {
            Model::Mlp(m) => m.config.parameters() as f64,
            Model::Transformer(t) => {
                let c = t.config();
                let (l, d) = (c.max_length as f64, c.model_dim as f64);
                c.parameters() as f64 * l + c.layers as f64 * 2.0 * l * l * d
            }
        };
        3.0 * per_row * batch as f64 * steps as f64
    }

    /// Numbers per input row and per output row.
    fn row_shape(&self) -> (usize, usize) {
        match &self.model {
            Model::Mlp(m) => (m.config.inputs, m.config.outputs),
            Model::Transformer(t) => (t.config().row_len(), t.config().outputs),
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
        let (ni, no) = self.row_shape();
        check_rows(inputs, rows, ni, "inputs")?;
        check_rows(targets, rows, no, "targets")?;
        if opts.steps == 0 || opts.steps > 200_000 {
            return Err(format!("steps must be 1..=200000, found {}", opts.steps));
        }
        if !(opts.learning_rate.is_finite() && opts.learning_rate > 0.0 && opts.learning_rate < 1.0) {
            return Err(format!("learning-rate must be in (0, 1), found {}", opts.learning_rate));
        }
        let per_row = match &self.model {
            Model::Mlp(m) => activations_per_row(&ModelRequest::Mlp(m.config.clone())),
            Model::Transformer(t) => t.config().activations_per_row(),
        };
        let work = self.fit_work(opts.steps, opts.batch_size.min(rows));
        if work > MAX_FIT_WORK {
            return Err(format!(
                "{} steps at batch {} are {work:.2e} multiply-adds of training; one fit may ask for at most {MAX_FIT_WORK:.0e}",
                opts.steps,
                opts.batch_size.min(rows)
            ));
        }
        let max_batch = (MAX_BATCH_ACTIVATIONS / per_row.max(1)).max(1);
        if opts.batch_size.min(rows) > max_batch {
            return Err(format!("batch-size {} is too large for this model: at most {max_batch}", opts.batch_size));
        }
        let opts = TrainOptions { seed: opts.seed ^ self.seed, ..opts };
        match &mut self.model {
            Model::Mlp(m) => {
                let MlpModel { config, weights, x_norm, y_norm } = &mut **m;
                *x_norm = Standardizer::fit(inputs, ni, &[]);
                *y_norm = Standardizer::fit(targets, no, &[]);
                let mut x = inputs.to_vec();
                let mut y = targets.to_vec();
                x_norm.apply(&mut x);
                y_norm.apply(&mut y);
                let (w, report) = train(
                    weights,
                    &Dataset { inputs: &x, targets: &y, rows, bce_weights: None },
                    &LossSpec::mse(config.outputs),
                    &opts,
                    |_| {},
                )?;
                *weights = w;
                Ok((report.steps, report.final_loss))
            }
            Model::Transformer(t) => {
                let report = t.fit(inputs, targets, rows, &opts)?;
                Ok((report.steps, report.final_loss))
            }
        }
    }

    /// Predicts `rows` rows (ensemble mean for MLPs, in target units).
    pub fn predict(&self, inputs: &[f32], rows: usize) -> Result<Vec<f32>, String> {
        let (ni, no) = self.row_shape();
        check_rows(inputs, rows, ni, "inputs")?;
        if rows * no > MAX_OUTPUT_NUMBERS {
            return Err(format!(
                "{rows} rows of {no} outputs are {} numbers; at most {MAX_OUTPUT_NUMBERS} a call",
                rows * no
            ));
        }
        match &self.model {
            Model::Mlp(m) => {
                let MlpModel { weights, x_norm, y_norm, .. } = &**m;
                let mut out = vec![0f32; rows * no];
                let mut scratch = Scratch::default();
                let mut row = vec![0f32; ni];
                for r in 0..rows {
                    row.copy_from_slice(&inputs[r * ni..(r + 1) * ni]);
                    x_norm.apply(&mut row);
                    weights.predict(&row, &mut out[r * no..(r + 1) * no], None, &mut scratch);
                }
                y_norm.invert(&mut out);
                Ok(out)
            }
            Model::Transformer(t) => Ok(t.predict(inputs, rows)?),
        }
    }
}

/// Activation floats one training row of a model keeps.
fn activations_per_row(request: &ModelRequest) -> usize {
    match request {
        ModelRequest::Mlp(c) => c.ensemble * c.widths().iter().sum::<usize>(),
        ModelRequest::Transformer(c) => c.activations_per_row(),
    }
}

/// Checks a row-major block: a sane row count, the right length, finite numbers.
fn check_rows(data: &[f32], rows: usize, cols: usize, what: &str) -> Result<(), String> {
    if rows == 0 || rows > MAX_ROWS {
        return Err(format!("rows must be 1..={MAX_ROWS}, found {rows}"));
    }
    if data.len() != rows * cols {
        return Err(format!("{what}: {rows} rows of {cols} values need {} numbers, got {}", rows * cols, data.len()));
    }
    if data.iter().any(|v| !v.is_finite()) {
        return Err(format!("{what} hold NaN or infinite values"));
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(steps: usize) -> TrainOptions {
        TrainOptions { steps, batch_size: 64, learning_rate: 3e-3, seed: 1 }
    }

    #[test]
    fn both_kinds_fit_and_predict_in_target_units() {
        // y = 100 * (a - b): targets far from unit scale, so standardisation must be undone.
        let rows = 256;
        let x: Vec<f32> = (0..rows * 2).map(|i| ((i * 37 % 101) as f32 / 101.0) - 0.5).collect();
        let y: Vec<f32> = x.chunks(2).map(|r| 100.0 * (r[0] - r[1])).collect();
        let mlp = ModelRequest::Mlp(MlpConfig {
            inputs: 2,
            hidden: vec![32, 32],
            outputs: 1,
            activation: Activation::Relu,
            ensemble: 2,
        });
        // The transformer reads each row as two one-feature tokens.
        let tf = ModelRequest::Transformer(TransformerConfig {
            inputs: 1,
            outputs: 1,
            model_dim: 16,
            heads: 2,
            layers: 1,
            max_length: 2,
        });
        for request in [mlp, tf] {
            let mut m = ModelHandle::create(request.clone(), 3).unwrap();
            let (steps, _) = m.fit(&x, &y, rows, opts(400)).unwrap();
            assert_eq!(steps, 400);
            let p = m.predict(&x, rows).unwrap();
            let rmse = (p.iter().zip(&y).map(|(a, b)| (a - b).powi(2)).sum::<f32>() / rows as f32).sqrt();
            assert!(rmse < 5.0, "{request:?}: rmse {rmse} on targets of spread ~40");
        }
    }

    #[test]
    fn wrong_shapes_and_settings_are_named() {
        let tf = TransformerConfig { inputs: 3, outputs: 2, model_dim: 8, heads: 2, layers: 1, max_length: 4 };
        let mut m = ModelHandle::create(ModelRequest::Transformer(tf), 0).unwrap();
        let err = m.predict(&[0.0; 11], 1).unwrap_err();
        assert!(err.contains("inputs: 1 rows of 12 values need 12 numbers, got 11"), "{err}");
        let err = m.fit(&[0.0; 12], &[0.0; 2], 1, opts(0)).unwrap_err();
        assert!(err.contains("steps must be"), "{err}");
        let err = m.fit(&[f32::NAN; 12], &[0.0; 2], 1, opts(5)).unwrap_err();
        assert!(err.contains("NaN"), "{err}");
        let bad = TransformerConfig { heads: 3, ..tf };
        assert!(ModelHandle::create(ModelRequest::Transformer(bad), 0).unwrap_err().contains("multiple of heads"));
        // Engine-side memory is bounded: the plugin's memory cap does not cover it.
        let huge = MlpConfig {
            inputs: 4096,
            hidden: vec![4096; 16],
            outputs: 4096,
            activation: Activation::Relu,
            ensemble: 64,
        };
        let err = ModelHandle::create(ModelRequest::Mlp(huge), 0).unwrap_err();
        assert!(err.contains("at most 16000000 are allowed"), "{err}");
        let long = TransformerConfig { inputs: 1, outputs: 1, model_dim: 64, heads: 8, layers: 4, max_length: 1024 };
        let mut m = ModelHandle::create(ModelRequest::Transformer(long), 0).unwrap();
        let rows = 64;
        let err = m.fit(&vec![1.0; rows * 1024], &vec![0.0; rows], rows, TrainOptions { batch_size: 64, ..opts(1) });
        assert!(err.unwrap_err().contains("batch-size 64 is too large for this model: at most 1"));
    }
}
