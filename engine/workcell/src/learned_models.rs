//! The engine's learning layer behind the plugin layer's [`ModelBackend`]: MLP ensembles, the
//! sequence transformer and the convolutional image model from [`l2d2_learn`], trained with burn, answering the
//! `learned-model` resource of plugins. The composition root puts [`EngineModels`] into every
//! [`HostContext`](l2d2_plugin::HostContext) it builds.

use l2d2_learn::{
    Activation, ConvConfig, ConvHead, ConvModel, Dataset, LossSpec, MlpConfig, MlpWeights, Scratch, Standardizer,
    TrainOptions, TransformerConfig, TransformerModel, train,
};
use l2d2_plugin::models::{
    ConvHeadSpec, ConvSpec, FitSettings, LearnedModel, MlpSpec, ModelActivation, ModelBackend, ModelCost, ModelRequest,
    OVERHEAD_PER_LAYER, TransformerSpec,
};

/// The engine's models for plugins.
#[derive(Debug, Default, Clone, Copy)]
pub struct EngineModels;

impl ModelBackend for EngineModels {
    fn cost(&self, request: &ModelRequest) -> Result<ModelCost, String> {
        Ok(match request {
            ModelRequest::Mlp(m) => {
                let c = mlp_config(m);
                c.validate()?;
                ModelCost {
                    parameters: c.parameters(),
                    activations_per_row: c.ensemble * c.widths().iter().sum::<usize>(),
                    work_per_row: c.parameters() as f64,
                    overhead_per_pass: OVERHEAD_PER_LAYER * c.widths().len().saturating_sub(1) as f64,
                    row_shape: (c.inputs, c.outputs),
                }
            }
            ModelRequest::Transformer(t) => {
                let c = transformer_config(t);
                c.validate()?;
                let (l, d) = (c.max_length as f64, c.model_dim as f64);
                ModelCost {
                    parameters: c.parameters(),
                    activations_per_row: c.activations_per_row(),
                    // Every parameter once per token, and attention's scores.
                    work_per_row: c.parameters() as f64 * l + c.layers as f64 * 2.0 * l * l * d,
                    // Attention, two projections and two norms a layer, and the head.
                    overhead_per_pass: OVERHEAD_PER_LAYER * (6 * c.layers + 2) as f64,
                    row_shape: (c.row_len(), c.outputs),
                }
            }
            ModelRequest::Conv(spec) => {
                let c = conv_config(spec);
                c.validate()?;
                ModelCost {
                    parameters: c.parameters(),
                    activations_per_row: c.activations_per_row(),
                    work_per_row: c.work_per_row(),
                    overhead_per_pass: OVERHEAD_PER_LAYER * (c.filters.len() * c.views + 3) as f64,
                    row_shape: (c.row_len(), c.outputs()),
                }
            }
        })
    }

    fn create(&self, request: &ModelRequest, seed: u64) -> Result<Box<dyn LearnedModel>, String> {
        Ok(match request {
            ModelRequest::Mlp(m) => {
                let config = mlp_config(m);
                Box::new(MlpModel {
                    weights: MlpWeights::init(&config, seed),
                    x_norm: Standardizer::identity(config.inputs),
                    y_norm: Standardizer::identity(config.outputs),
                    config,
                })
            }
            ModelRequest::Transformer(t) => Box::new(Transformer(TransformerModel::new(transformer_config(t), seed)?)),
            ModelRequest::Conv(c) => Box::new(Conv(ConvModel::new(conv_config(c), seed)?)),
        })
    }
}

fn mlp_config(m: &MlpSpec) -> MlpConfig {
    MlpConfig {
        inputs: m.inputs,
        hidden: m.hidden.clone(),
        outputs: m.outputs,
        activation: match m.activation {
            ModelActivation::Relu => Activation::Relu,
            ModelActivation::Tanh => Activation::Tanh,
            ModelActivation::Gelu => Activation::Gelu,
        },
        ensemble: m.ensemble,
    }
}

fn transformer_config(t: &TransformerSpec) -> TransformerConfig {
    TransformerConfig {
        inputs: t.inputs,
        outputs: t.outputs,
        model_dim: t.model_dim,
        heads: t.heads,
        layers: t.layers,
        max_length: t.max_length,
    }
}

fn conv_config(c: &ConvSpec) -> ConvConfig {
    ConvConfig {
        views: c.views,
        channels: c.channels,
        height: c.height,
        width: c.width,
        filters: c.filters.clone(),
        shared_encoder: c.shared_encoder,
        head: match &c.head {
            ConvHeadSpec::Vector { latent, hidden, outputs } => {
                ConvHead::Vector { latent: *latent, hidden: hidden.clone(), outputs: *outputs }
            }
            ConvHeadSpec::Dense { classes } => ConvHead::Dense { classes: *classes },
        },
    }
}

fn options(s: &FitSettings) -> TrainOptions {
    TrainOptions {
        steps: s.steps,
        batch_size: s.batch_size,
        learning_rate: s.learning_rate,
        seed: s.seed,
        deadline: s.deadline,
    }
}

/// An MLP ensemble with the standardisation of its data.
#[derive(Debug)]
struct MlpModel {
    config: MlpConfig,
    weights: MlpWeights,
    x_norm: Standardizer,
    y_norm: Standardizer,
}

impl LearnedModel for MlpModel {
    fn fit(&mut self, inputs: &[f32], targets: &[f32], rows: usize, s: &FitSettings) -> Result<(usize, f64), String> {
        let (ni, no) = (self.config.inputs, self.config.outputs);
        self.x_norm = Standardizer::fit(inputs, ni, &[]);
        self.y_norm = Standardizer::fit(targets, no, &[]);
        let mut x = inputs.to_vec();
        let mut y = targets.to_vec();
        self.x_norm.apply(&mut x);
        self.y_norm.apply(&mut y);
        let (w, report) = train(
            &self.weights,
            &Dataset { inputs: &x, targets: &y, rows, bce_weights: None },
            &LossSpec::mse(no),
            &options(s),
            |_| {},
        )?;
        self.weights = w;
        Ok((report.steps, report.final_loss))
    }

    fn predict(&self, inputs: &[f32], rows: usize) -> Result<Vec<f32>, String> {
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
}

#[derive(Debug)]
struct Transformer(TransformerModel);

impl LearnedModel for Transformer {
    fn fit(&mut self, inputs: &[f32], targets: &[f32], rows: usize, s: &FitSettings) -> Result<(usize, f64), String> {
        let report = self.0.fit(inputs, targets, rows, &options(s))?;
        Ok((report.steps, report.final_loss))
    }

    fn predict(&self, inputs: &[f32], rows: usize) -> Result<Vec<f32>, String> {
        Ok(self.0.predict(inputs, rows)?)
    }
}

#[derive(Debug)]
struct Conv(ConvModel);

impl LearnedModel for Conv {
    fn fit(&mut self, inputs: &[f32], targets: &[f32], rows: usize, s: &FitSettings) -> Result<(usize, f64), String> {
        let report = self.0.fit(inputs, targets, rows, &options(s))?;
        Ok((report.steps, report.final_loss))
    }

    fn predict(&self, inputs: &[f32], rows: usize) -> Result<Vec<f32>, String> {
        Ok(self.0.predict(inputs, rows)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use l2d2_plugin::models::{MAX_BATCH_ACTIVATIONS, ModelHandle};

    fn opts(steps: usize) -> FitSettings {
        FitSettings { steps, batch_size: 64, learning_rate: 3e-3, seed: 1, deadline: None }
    }

    /// The plugin layer's limit on one batch is the transformer's prediction chunk.
    #[test]
    fn the_batch_limit_matches_the_prediction_chunk() {
        assert_eq!(MAX_BATCH_ACTIVATIONS, l2d2_learn::transformer::MAX_CHUNK_ACTIVATIONS);
    }

    #[test]
    fn both_kinds_fit_and_predict_in_target_units() {
        // y = 100 * (a - b): targets far from unit scale, so standardisation must be undone.
        let rows = 256;
        let x: Vec<f32> = (0..rows * 2).map(|i| ((i * 37 % 101) as f32 / 101.0) - 0.5).collect();
        let y: Vec<f32> = x.chunks(2).map(|r| 100.0 * (r[0] - r[1])).collect();
        let mlp = ModelRequest::Mlp(MlpSpec {
            inputs: 2,
            hidden: vec![32, 32],
            outputs: 1,
            activation: ModelActivation::Relu,
            ensemble: 2,
        });
        // The transformer reads each row as two one-feature tokens.
        let tf = ModelRequest::Transformer(TransformerSpec {
            inputs: 1,
            outputs: 1,
            model_dim: 16,
            heads: 2,
            layers: 1,
            max_length: 2,
        });
        for request in [mlp, tf] {
            let mut m = ModelHandle::create(&EngineModels, request.clone(), 3).unwrap();
            let (steps, _) = m.fit(&x, &y, rows, opts(400)).unwrap();
            assert_eq!(steps, 400);
            let p = m.predict(&x, rows).unwrap();
            let rmse = (p.iter().zip(&y).map(|(a, b)| (a - b).powi(2)).sum::<f32>() / rows as f32).sqrt();
            assert!(rmse < 5.0, "{request:?}: rmse {rmse} on targets of spread ~40");
        }
    }

    #[test]
    fn wrong_shapes_and_settings_are_named() {
        let tf = TransformerSpec { inputs: 3, outputs: 2, model_dim: 8, heads: 2, layers: 1, max_length: 4 };
        let mut m = ModelHandle::create(&EngineModels, ModelRequest::Transformer(tf), 0).unwrap();
        let err = m.predict(&[0.0; 11], 1).unwrap_err();
        assert!(err.contains("inputs: 1 rows of 12 values need 12 numbers, got 11"), "{err}");
        let err = m.fit(&[0.0; 12], &[0.0; 2], 1, opts(0)).unwrap_err();
        assert!(err.contains("steps must be"), "{err}");
        let err = m.fit(&[f32::NAN; 12], &[0.0; 2], 1, opts(5)).unwrap_err();
        assert!(err.contains("NaN"), "{err}");
        let bad = TransformerSpec { heads: 3, ..tf };
        let err = ModelHandle::create(&EngineModels, ModelRequest::Transformer(bad), 0).unwrap_err();
        assert!(err.contains("multiple of heads"), "{err}");
        // Engine-side memory is bounded: the plugin's memory cap does not cover it.
        let huge = MlpSpec {
            inputs: 4096,
            hidden: vec![4096; 16],
            outputs: 4096,
            activation: ModelActivation::Relu,
            ensemble: 64,
        };
        let err = ModelHandle::create(&EngineModels, ModelRequest::Mlp(huge), 0).unwrap_err();
        assert!(err.contains("at most 16000000 are allowed"), "{err}");
        let long = TransformerSpec { inputs: 1, outputs: 1, model_dim: 64, heads: 8, layers: 4, max_length: 1024 };
        let mut m = ModelHandle::create(&EngineModels, ModelRequest::Transformer(long), 0).unwrap();
        let rows = 64;
        let err = m.fit(&vec![1.0; rows * 1024], &vec![0.0; rows], rows, FitSettings { batch_size: 64, ..opts(1) });
        assert!(err.unwrap_err().contains("batch-size 64 is too large for this model: at most 1"));
    }
}
