//! Learned models that plugins create, fit and query through the `learned-model` host
//! resource: the network lives and trains in the engine, the plugin only passes numbers.
//!
//! This module owns the contract and the limits; the networks come from a [`ModelBackend`]
//! in the [`HostContext`](super::HostContext), which the composition root fills with the
//! engine's learning layer (`l2d2_workcell::learned_models`). The plugin layer never names a network
//! type, so it does not depend on the learning code.

use std::fmt::Debug;

use crate::bindings::{wit, wit_host};

/// The most rows one `fit` or `predict` call may pass.
pub const MAX_ROWS: usize = 1_000_000;

/// The most trainable numbers a plugin's model may have (64 MB of f32; training holds four
/// times that with gradients and Adam's moments). The plugin's memory cap does not cover
/// engine-side memory, so these limits do.
pub const MAX_PARAMETERS: usize = 16_000_000;

/// The most numbers one `predict` may return.
pub const MAX_OUTPUT_NUMBERS: usize = 16_000_000;

/// The most activation floats one training minibatch (or one `predict` chunk) may hold
/// (256 MB). A model whose single row needs more is refused when it is created. The engine's
/// backend chunks predictions to the same size.
pub const MAX_BATCH_ACTIVATIONS: usize = 64_000_000;

/// The most parameters all of one plugin instance's live models may have together (freed
/// when a model is dropped or the instance goes).
pub const MAX_PLUGIN_PARAMETERS: usize = 32_000_000;

/// The most models one plugin instance may hold at once.
pub const MAX_PLUGIN_MODELS: usize = 64;

/// Training work one `fit` may ask for, in multiply-adds (about a minute here).
pub const MAX_FIT_WORK: f64 = 1.0e12;

/// Training work one plugin instance may spend over its life, in multiply-adds.
pub const MAX_PLUGIN_FIT_WORK: f64 = 5.0e12;

/// Work one `predict` may ask for, in multiply-adds (a few seconds here). The time it and every
/// other engine service take also counts against the instance's time budget.
pub const MAX_PREDICT_WORK: f64 = 1.0e11;

/// The fixed cost of one pass through one layer, in multiply-adds (what about 60 us of tensor
/// operations would compute here): backends add it per layer to [`ModelCost::overhead_per_pass`].
pub const OVERHEAD_PER_LAYER: f64 = 1.0e6;

/// The most parameters the live models of all plugin instances of one host may hold together
/// (a task listing 16 rules, each within its own cap, cannot make the engine hold 16 caps).
pub const MAX_TOTAL_PARAMETERS: usize = 48_000_000;

/// Hidden-layer activation of an MLP a plugin asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelActivation {
    /// max(0, x).
    Relu,
    /// tanh(x).
    Tanh,
    /// GELU.
    Gelu,
}

/// An MLP ensemble: `ensemble` members of `inputs` -> `hidden`... -> `outputs`.
#[derive(Debug, Clone, PartialEq)]
pub struct MlpSpec {
    /// Input width.
    pub inputs: usize,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Output width.
    pub outputs: usize,
    /// Hidden activation.
    pub activation: ModelActivation,
    /// Members (their predictions are averaged).
    pub ensemble: usize,
}

/// A sequence transformer encoder reading each row as `max_length` tokens of `inputs`
/// features, pooled to `outputs`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransformerSpec {
    /// Features per token.
    pub inputs: usize,
    /// Outputs per row.
    pub outputs: usize,
    /// Model width.
    pub model_dim: usize,
    /// Attention heads.
    pub heads: usize,
    /// Encoder layers.
    pub layers: usize,
    /// Tokens per row.
    pub max_length: usize,
}

/// What a convolutional model outputs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ConvHeadSpec {
    /// `outputs` values a row from the views' concatenated latents, through an MLP.
    Vector {
        /// Values each view's features are projected to.
        latent: usize,
        /// Hidden widths of the MLP (ReLU).
        hidden: Vec<usize>,
        /// Outputs a row.
        outputs: usize,
    },
    /// `classes` probabilities per input pixel (one view).
    Dense {
        /// Classes per pixel.
        classes: usize,
    },
}

/// A convolutional image model: each row is `views` images of `channels` x `height` x
/// `width`, each encoded by stride-2 3 x 3 convolutions (`filters` channels per layer).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConvSpec {
    /// Images a row.
    pub views: usize,
    /// Channels of an image.
    pub channels: usize,
    /// Image height.
    pub height: usize,
    /// Image width.
    pub width: usize,
    /// Channels after each convolution.
    pub filters: Vec<usize>,
    /// One encoder for every view, or one each.
    pub shared_encoder: bool,
    /// The head.
    pub head: ConvHeadSpec,
}

/// What a plugin may ask for.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelRequest {
    /// An MLP ensemble.
    Mlp(MlpSpec),
    /// A sequence transformer encoder.
    Transformer(TransformerSpec),
    /// A convolutional image model.
    Conv(ConvSpec),
}

/// How one `fit` trains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// Gradient steps.
    pub steps: usize,
    /// Rows a step.
    pub batch_size: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Minibatch seed.
    pub seed: u64,
    /// When training must stop (the host sets it from the plugin's time budget; `None`: no
    /// limit).
    pub deadline: Option<std::time::Instant>,
}

/// What a model will cost the engine, known before it exists.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelCost {
    /// Trainable numbers.
    pub parameters: usize,
    /// Activation floats one training row keeps.
    pub activations_per_row: usize,
    /// Multiply-adds of one row's forward pass.
    pub work_per_row: f64,
    /// The fixed cost of one forward pass whatever the batch (tensor operations, dispatch),
    /// in the multiply-adds the same time would compute: a tiny model stepped a million times
    /// is not free. Training a step costs three forward passes, a prediction one.
    pub overhead_per_pass: f64,
    /// Numbers per input row and per output row.
    pub row_shape: (usize, usize),
}

/// A live model, implemented by the engine's learning layer. The plugin layer has checked
/// every argument against the limits and shapes before it calls.
pub trait LearnedModel: Send + Debug {
    /// Fits on `rows` rows (standardising inputs and targets); returns (steps, final loss).
    fn fit(
        &mut self,
        inputs: &[f32],
        targets: &[f32],
        rows: usize,
        settings: &FitSettings,
    ) -> Result<(usize, f64), String>;
    /// Predicts `rows` rows, in target units.
    fn predict(&self, inputs: &[f32], rows: usize) -> Result<Vec<f32>, String>;
}

/// Makes models: the seam between the plugin layer and whatever trains networks.
pub trait ModelBackend: Send + Sync + Debug {
    /// Checks a request and says what it would cost, without allocating it.
    fn cost(&self, request: &ModelRequest) -> Result<ModelCost, String>;
    /// Creates the model with weights drawn from `seed`.
    fn create(&self, request: &ModelRequest, seed: u64) -> Result<Box<dyn LearnedModel>, String>;
}

/// A model held for a plugin, with the limits applied around every call.
#[derive(Debug)]
pub struct ModelHandle {
    model: Box<dyn LearnedModel>,
    cost: ModelCost,
    seed: u64,
}

impl ModelHandle {
    /// Creates a model through `backend`, or says why it cannot (before anything is allocated
    /// when it is too large).
    pub fn create(backend: &dyn ModelBackend, request: ModelRequest, seed: u64) -> Result<Self, String> {
        let cost = backend.cost(&request)?;
        if cost.parameters > MAX_PARAMETERS {
            return Err(format!("the model has {} parameters; at most {MAX_PARAMETERS} are allowed", cost.parameters));
        }
        if cost.activations_per_row > MAX_BATCH_ACTIVATIONS {
            let smaller = match request {
                ModelRequest::Mlp(_) => "narrower layers or fewer members",
                ModelRequest::Transformer(_) => "fewer heads, layers or tokens",
                ModelRequest::Conv(_) => "smaller images, fewer views or fewer filters",
            };
            return Err(format!(
                "one row of this model holds {} activations in training, over the {MAX_BATCH_ACTIVATIONS} a batch may hold: use {smaller}",
                cost.activations_per_row
            ));
        }
        Ok(Self { model: backend.create(&request, seed)?, cost, seed })
    }

    /// Trainable numbers.
    pub fn parameters(&self) -> usize {
        self.cost.parameters
    }

    /// Multiply-adds `steps` of training at `batch` rows cost (forward and backward: three
    /// forward passes' worth).
    pub fn fit_work(&self, steps: usize, batch: usize) -> f64 {
        3.0 * (self.cost.work_per_row * batch as f64 + self.cost.overhead_per_pass) * steps as f64
    }

    /// Multiply-adds predicting `rows` rows costs.
    pub fn predict_work(&self, rows: usize) -> f64 {
        self.cost.work_per_row * rows as f64 + self.cost.overhead_per_pass
    }

    /// Fits the model; returns (steps, final loss).
    pub fn fit(
        &mut self,
        inputs: &[f32],
        targets: &[f32],
        rows: usize,
        settings: FitSettings,
    ) -> Result<(usize, f64), String> {
        let (ni, no) = self.cost.row_shape;
        check_rows(inputs, rows, ni, "inputs")?;
        check_rows(targets, rows, no, "targets")?;
        if settings.steps == 0 || settings.steps > 200_000 {
            return Err(format!("steps must be 1..=200000, found {}", settings.steps));
        }
        if !(settings.learning_rate.is_finite() && settings.learning_rate > 0.0 && settings.learning_rate < 1.0) {
            return Err(format!("learning-rate must be in (0, 1), found {}", settings.learning_rate));
        }
        let batch = settings.batch_size.min(rows);
        let work = self.fit_work(settings.steps, batch);
        if work > MAX_FIT_WORK {
            return Err(format!(
                "{} steps at batch {batch} are {work:.2e} multiply-adds of training; one fit may ask for at most {MAX_FIT_WORK:.0e}",
                settings.steps
            ));
        }
        let max_batch = (MAX_BATCH_ACTIVATIONS / self.cost.activations_per_row.max(1)).max(1);
        if batch > max_batch {
            return Err(format!("batch-size {} is too large for this model: at most {max_batch}", settings.batch_size));
        }
        let settings = FitSettings { seed: settings.seed ^ self.seed, ..settings };
        self.model.fit(inputs, targets, rows, &settings)
    }

    /// Predicts `rows` rows (ensemble mean for MLPs, in target units).
    pub fn predict(&self, inputs: &[f32], rows: usize) -> Result<Vec<f32>, String> {
        let (ni, no) = self.cost.row_shape;
        if rows == 0 || rows > MAX_ROWS {
            return Err(format!("rows must be 1..={MAX_ROWS}, found {rows}"));
        }
        if rows * no > MAX_OUTPUT_NUMBERS {
            return Err(format!(
                "{rows} rows of {no} outputs are {} numbers; at most {MAX_OUTPUT_NUMBERS} a call",
                rows * no
            ));
        }
        let work = self.predict_work(rows);
        if work > MAX_PREDICT_WORK {
            return Err(format!(
                "{rows} rows are {work:.2e} multiply-adds; one predict may ask for at most {MAX_PREDICT_WORK:.0e} (predict fewer rows a call)"
            ));
        }
        check_rows(inputs, rows, ni, "inputs")?;
        self.model.predict(inputs, rows)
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

// What a plugin asks for (the WIT's records) as the request the engine's learning layer
// answers (`l2d2_workcell::learned_models` turns requests into `l2d2_learn` configs): the
// request is the seam that keeps this crate free of the learning code, so these are the only
// conversions on this side of it.

impl From<wit::Activation> for ModelActivation {
    fn from(a: wit::Activation) -> Self {
        match a {
            wit::Activation::Relu => ModelActivation::Relu,
            wit::Activation::Tanh => ModelActivation::Tanh,
            wit::Activation::Gelu => ModelActivation::Gelu,
        }
    }
}

impl From<wit::ModelSpec> for ModelRequest {
    fn from(spec: wit::ModelSpec) -> Self {
        match spec {
            wit::ModelSpec::Mlp(m) => ModelRequest::Mlp(MlpSpec {
                inputs: m.inputs as usize,
                hidden: sizes(&m.hidden),
                outputs: m.outputs as usize,
                activation: m.activation.into(),
                // 0 members means the default, one network.
                ensemble: m.ensemble.max(1) as usize,
            }),
            wit::ModelSpec::Transformer(t) => ModelRequest::Transformer(TransformerSpec {
                inputs: t.inputs as usize,
                outputs: t.outputs as usize,
                model_dim: t.model_dim as usize,
                heads: t.heads as usize,
                layers: t.layers as usize,
                max_length: t.max_length as usize,
            }),
        }
    }
}

impl From<wit_host::ConvSpec> for ModelRequest {
    fn from(spec: wit_host::ConvSpec) -> Self {
        ModelRequest::Conv(ConvSpec {
            views: spec.views as usize,
            channels: spec.channels as usize,
            height: spec.height as usize,
            width: spec.width as usize,
            filters: sizes(&spec.filters),
            shared_encoder: spec.shared_encoder,
            head: match spec.head {
                wit_host::ConvHead::Vector(v) => ConvHeadSpec::Vector {
                    latent: v.latent as usize,
                    hidden: sizes(&v.hidden),
                    outputs: v.outputs as usize,
                },
                wit_host::ConvHead::Dense(classes) => ConvHeadSpec::Dense { classes: classes as usize },
            },
        })
    }
}

fn sizes(v: &[u32]) -> Vec<usize> {
    v.iter().map(|x| *x as usize).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A backend that counts what it was asked to make: the limits act before it allocates.
    #[derive(Debug, Default)]
    struct Counting {
        created: std::sync::atomic::AtomicUsize,
    }

    #[derive(Debug)]
    struct Echo;

    impl LearnedModel for Echo {
        fn fit(&mut self, _: &[f32], _: &[f32], _: usize, s: &FitSettings) -> Result<(usize, f64), String> {
            Ok((s.steps, 0.0))
        }
        fn predict(&self, inputs: &[f32], _: usize) -> Result<Vec<f32>, String> {
            Ok(inputs.to_vec())
        }
    }

    impl ModelBackend for Counting {
        fn cost(&self, r: &ModelRequest) -> Result<ModelCost, String> {
            let ModelRequest::Mlp(m) = r else { return Err("only MLPs here".into()) };
            let parameters = m.inputs * m.outputs * m.ensemble;
            Ok(ModelCost {
                parameters,
                // As if every hidden layer were as wide as asked (`hidden[0]` here).
                activations_per_row: m.hidden.first().map_or(m.inputs, |h| *h) * m.ensemble,
                work_per_row: parameters as f64,
                overhead_per_pass: OVERHEAD_PER_LAYER,
                row_shape: (m.inputs, m.outputs),
            })
        }
        fn create(&self, _: &ModelRequest, _: u64) -> Result<Box<dyn LearnedModel>, String> {
            self.created.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            Ok(Box::new(Echo))
        }
    }

    fn mlp(inputs: usize, outputs: usize, ensemble: usize) -> ModelRequest {
        ModelRequest::Mlp(MlpSpec { inputs, hidden: vec![], outputs, activation: ModelActivation::Relu, ensemble })
    }

    #[test]
    fn limits_act_before_the_backend_allocates() {
        let b = Counting::default();
        let err = ModelHandle::create(&b, mlp(4096, 4096, 2), 0).unwrap_err();
        assert!(err.contains("33554432 parameters; at most 16000000"), "{err}");
        let wide = ModelRequest::Mlp(MlpSpec {
            inputs: 1,
            hidden: vec![70_000_000],
            outputs: 1,
            activation: ModelActivation::Relu,
            ensemble: 1,
        });
        let err = ModelHandle::create(&b, wide, 0).unwrap_err();
        assert!(err.contains("activations in training"), "{err}");
        assert_eq!(b.created.load(std::sync::atomic::Ordering::SeqCst), 0);
        let mut m = ModelHandle::create(&b, mlp(3, 1, 1), 0).unwrap();
        let fit = |steps, lr| FitSettings { steps, batch_size: 8, learning_rate: lr, seed: 0, deadline: None };
        assert!(m.fit(&[0.0; 6], &[0.0; 2], 2, fit(0, 1e-3)).unwrap_err().contains("steps must be"));
        assert!(m.fit(&[0.0; 6], &[0.0; 2], 2, fit(5, 2.0)).unwrap_err().contains("learning-rate"));
        assert!(m.fit(&[f32::NAN; 6], &[0.0; 2], 2, fit(5, 1e-3)).unwrap_err().contains("NaN"));
        assert!(m.predict(&[0.0; 5], 2).unwrap_err().contains("2 rows of 3 values need 6 numbers, got 5"));
        assert_eq!(m.fit(&[0.0; 6], &[0.0; 2], 2, fit(5, 1e-3)).unwrap(), (5, 0.0));
        // Every step costs its overhead: a tiny model stepped without end is refused.
        assert_eq!(m.fit_work(1000, 2), 3.0 * (3.0 * 2.0 + OVERHEAD_PER_LAYER) * 1000.0);
        // A prediction is bounded in work, not only in the numbers it returns.
        let big = ModelHandle::create(&b, mlp(200_000, 1, 1), 0).unwrap();
        let err = big.predict(&[], 1_000_000).unwrap_err();
        assert!(err.contains("one predict may ask for at most 1e11"), "{err}");
        assert!(big.predict(&[], 2).unwrap_err().contains("need 400000 numbers, got 0"));
    }
}
