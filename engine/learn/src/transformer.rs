//! A small transformer encoder over token sequences, for models plugins ask the engine to
//! train (RT-Traj-style methods condition on a trajectory as a sequence): tokens are embedded,
//! given learned positions, encoded with pre-norm self-attention, mean-pooled over the tokens
//! that are not padding, and mapped to the outputs.
//!
//! A row is `max_length` tokens of `inputs` features; a token whose features are all exactly
//! zero is padding (the first token of a row always counts, so every row has one).

use super::error::LearnError;
use burn::module::{Module, Param};

use super::init::SeededInit;
use burn::nn::transformer::{TransformerEncoder, TransformerEncoderConfig, TransformerEncoderInput};
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;

use super::normalize::Standardizer;
use super::train::{Minibatches, TrainOptions, TrainReport, fit_steps};
use l2d2_core::rng::Rng;

/// Shape of a sequence transformer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TransformerConfig {
    /// Features per token.
    pub inputs: usize,
    /// Outputs per row.
    pub outputs: usize,
    /// Width of the token embeddings.
    pub model_dim: usize,
    /// Attention heads (must divide `model_dim`).
    pub heads: usize,
    /// Encoder layers.
    pub layers: usize,
    /// Tokens per row.
    pub max_length: usize,
}

impl TransformerConfig {
    /// Checks that the sizes are positive, modest and consistent.
    pub fn validate(&self) -> Result<(), LearnError> {
        let check = |name: &str, v: usize, max: usize| {
            if v == 0 || v > max {
                Err(LearnError::Config(format!("{name} must be 1..={max}, found {v}")))
            } else {
                Ok(())
            }
        };
        check("inputs", self.inputs, 4096)?;
        check("outputs", self.outputs, 4096)?;
        check("model-dim", self.model_dim, 1024)?;
        check("heads", self.heads, 64)?;
        check("layers", self.layers, 12)?;
        check("max-length", self.max_length, 1024)?;
        if !self.model_dim.is_multiple_of(self.heads) {
            return Err(LearnError::Config(format!(
                "model-dim {} is not a multiple of heads {}",
                self.model_dim, self.heads
            )));
        }
        Ok(())
    }

    /// Trainable numbers: embedding, positions, per layer attention (4 d x d + biases), the
    /// feed-forward block (d x 4d twice) and two layer norms, and the head.
    pub fn parameters(&self) -> usize {
        let d = self.model_dim;
        let layer = 4 * (d * d + d) + (d * 4 * d + 4 * d) + (4 * d * d + d) + 4 * d;
        (self.inputs + 1) * d + self.max_length * d + self.layers * layer + (d + 1) * self.outputs
    }

    /// Floats of activations one training row keeps per layer (tokens x (feed-forward width +
    /// attention weights)): what bounds the batch size.
    pub fn activations_per_row(&self) -> usize {
        self.layers * self.max_length * (4 * self.model_dim + self.heads * self.max_length)
    }

    /// Numbers in one row of inputs.
    pub fn row_len(&self) -> usize {
        self.max_length * self.inputs
    }
}

/// The most activation floats one training batch or one inference chunk may hold (256 MB).
pub const MAX_CHUNK_ACTIVATIONS: usize = 64_000_000;

/// The burn model.
#[derive(Module, Debug)]
pub struct SequenceTransformer {
    embed: Linear,
    /// Learned position embeddings, `[max_length, model_dim]`.
    position: Param<Tensor<2>>,
    encoder: TransformerEncoder,
    head: Linear,
}

impl SequenceTransformer {
    /// A freshly initialised model on `device`: every weight drawn from the engine's seeded
    /// generator (burn's own generator is global, so two threads would race for it).
    pub fn new(cfg: &TransformerConfig, seed: u64, device: &Device) -> Self {
        let d = cfg.model_dim;
        let model = Self {
            embed: LinearConfig::new(cfg.inputs, d).init(device),
            position: Param::from_data(TensorData::new(vec![0f32; cfg.max_length * d], [cfg.max_length, d]), device),
            encoder: TransformerEncoderConfig::new(d, 4 * d, cfg.heads, cfg.layers)
                .with_dropout(0.0)
                .with_norm_first(true)
                .init(device),
            head: LinearConfig::new(d, cfg.outputs).init(device),
        };
        model.map(&mut SeededInit::new(seed, "transformer-init"))
    }

    /// `tokens`: `[B, L, inputs]`, `pad`: `[B, L]` (true = padding) to `[B, outputs]`.
    pub fn forward(&self, tokens: Tensor<3>, pad: Tensor<2, Bool>) -> Tensor<2> {
        let [b, l, _] = tokens.dims();
        let d = self.position.dims()[1];
        let h = self.embed.forward(tokens) + self.position.val().slice(s![0..l, ..]).reshape([1, l, d]);
        let h = self.encoder.forward(TransformerEncoderInput::new(h).mask_pad(pad.clone()));
        let keep = pad.bool_not().float().reshape([b, l, 1]);
        let pooled = (h * keep.clone()).sum_dim(1) / keep.sum_dim(1);
        self.head.forward(pooled.reshape([b, d]))
    }
}

/// A trained (or fresh) transformer with the standardisation of its data.
#[derive(Debug)]
pub struct TransformerModel {
    config: TransformerConfig,
    /// Held on the training device; inference uses its gradient-free view.
    model: SequenceTransformer,
    x_norm: Standardizer,
    y_norm: Standardizer,
    seed: u64,
}

impl TransformerModel {
    /// A fresh model, or why the config cannot be built.
    pub fn new(config: TransformerConfig, seed: u64) -> Result<Self, LearnError> {
        config.validate()?;
        Ok(Self {
            model: SequenceTransformer::new(&config, seed, &super::training_device()),
            x_norm: Standardizer::identity(config.inputs),
            y_norm: Standardizer::identity(config.outputs),
            config,
            seed,
        })
    }

    /// The model's shape.
    pub fn config(&self) -> &TransformerConfig {
        &self.config
    }

    /// Fits `rows` rows of `inputs` (`rows x max_length x inputs`, zero-padded) to `targets`
    /// (`rows x outputs`) with minibatch Adam on squared error, standardising token features
    /// (over real tokens) and targets first.
    pub fn fit(
        &mut self,
        inputs: &[f32],
        targets: &[f32],
        rows: usize,
        opts: &TrainOptions,
    ) -> Result<TrainReport, LearnError> {
        let (l, ni, no) = (self.config.max_length, self.config.inputs, self.config.outputs);
        if inputs.len() != rows * l * ni || targets.len() != rows * no {
            return Err(LearnError::Data(format!(
                "{rows} rows of {l} tokens x {ni} features and {no} targets need {} and {} numbers, got {} and {}",
                rows * l * ni,
                rows * no,
                inputs.len(),
                targets.len()
            )));
        }
        if rows == 0 {
            return Err(LearnError::Data("no training rows".into()));
        }
        let pad = padding(inputs, l, ni);
        let real: Vec<f32> =
            inputs.chunks_exact(ni).zip(&pad).filter(|(_, p)| !**p).flat_map(|(t, _)| t.iter().copied()).collect();
        self.x_norm = Standardizer::fit(&real, ni, &[]);
        self.y_norm = Standardizer::fit(targets, no, &[]);
        let x = self.standardised_tokens(inputs, &pad);
        let mut y = targets.to_vec();
        self.y_norm.apply(&mut y);

        let device = super::training_device();
        let b = opts.batch_size.clamp(1, rows);
        let mut rng = Rng::derive(opts.seed ^ self.seed, "transformer-minibatches");
        let mut order = Minibatches::new(rows, &mut rng);
        let (mut xs, mut ps, mut ys) = (vec![0f32; b * l * ni], vec![false; b * l], vec![0f32; b * no]);
        let step_loss = |model: &SequenceTransformer, _step: usize| {
            for r in 0..b {
                let row = order.next_row(&mut rng);
                xs[r * l * ni..(r + 1) * l * ni].copy_from_slice(&x[row * l * ni..(row + 1) * l * ni]);
                ps[r * l..(r + 1) * l].copy_from_slice(&pad[row * l..(row + 1) * l]);
                ys[r * no..(r + 1) * no].copy_from_slice(&y[row * no..(row + 1) * no]);
            }
            let tx = Tensor::<3>::from_data(TensorData::new(xs.clone(), [b, l, ni]), &device);
            let tp = Tensor::<2, Bool>::from_data(TensorData::new(ps.clone(), [b, l]), &device);
            let ty = Tensor::<2>::from_data(TensorData::new(ys.clone(), [b, no]), &device);
            let d = model.forward(tx, tp) - ty;
            (d.clone() * d).mean()
        };
        let (model, report) = fit_steps(self.model.clone(), opts, 1.0, step_loss, |_| {})?;
        self.model = model;
        Ok(report)
    }

    /// Predicts `rows` rows (in target units).
    pub fn predict(&self, inputs: &[f32], rows: usize) -> Result<Vec<f32>, LearnError> {
        let (l, ni, no) = (self.config.max_length, self.config.inputs, self.config.outputs);
        if inputs.len() != rows * l * ni {
            return Err(LearnError::Data(format!(
                "inputs: {rows} rows of {l} tokens x {ni} features need {} numbers, got {}",
                rows * l * ni,
                inputs.len()
            )));
        }
        let pad = padding(inputs, l, ni);
        let x = self.standardised_tokens(inputs, &pad);
        let model = self.model.valid();
        let device = super::inference_device();
        let mut out = Vec::with_capacity(rows * no);
        // Rows a chunk, so one chunk's activations stay within what a training batch may hold.
        let per_row =
            (self.config.max_length * (4 * self.config.model_dim + self.config.heads * self.config.max_length)).max(1);
        let chunk = (MAX_CHUNK_ACTIVATIONS / per_row).clamp(1, 256);
        for start in (0..rows).step_by(chunk) {
            let n = chunk.min(rows - start);
            let tx = Tensor::<3>::from_data(
                TensorData::new(x[start * l * ni..(start + n) * l * ni].to_vec(), [n, l, ni]),
                &device,
            );
            let tp = Tensor::<2, Bool>::from_data(
                TensorData::new(pad[start * l..(start + n) * l].to_vec(), [n, l]),
                &device,
            );
            let y = model.forward(tx, tp).try_into_vec_as::<f32>();
            out.extend(y.map_err(|e| LearnError::Backend(format!("reading predictions: {e:?}")))?);
        }
        self.y_norm.invert(&mut out);
        Ok(out)
    }

    /// Inputs with real tokens standardised and padding left at zero.
    fn standardised_tokens(&self, inputs: &[f32], pad: &[bool]) -> Vec<f32> {
        let mut x = inputs.to_vec();
        for (token, p) in x.chunks_exact_mut(self.config.inputs).zip(pad) {
            if !*p {
                self.x_norm.apply(token);
            }
        }
        x
    }
}

/// Which tokens are padding: all features exactly zero, except the first token of a row.
fn padding(inputs: &[f32], max_length: usize, features: usize) -> Vec<bool> {
    inputs.chunks_exact(features).enumerate().map(|(i, t)| i % max_length != 0 && t.iter().all(|v| *v == 0.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(steps: usize, seed: u64) -> TrainOptions {
        TrainOptions { steps, batch_size: 32, learning_rate: 3e-3, seed, deadline: None }
    }

    /// Rows of 2-feature tokens of random length 2..=6, zero-padded to 6; the target is the
    /// mean of the real tokens' first feature and the last real token's second feature, which
    /// an MLP on a flattened row cannot see without knowing the length.
    fn sequences(rows: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let mut rng = Rng::new(seed);
        let (l, f) = (6, 2);
        let (mut x, mut y) = (vec![0f32; rows * l * f], Vec::with_capacity(rows * 2));
        for r in 0..rows {
            let len = 2 + rng.below(5);
            let mut sum = 0.0;
            let mut last = 0.0;
            for t in 0..len {
                let a = rng.range(0.5, 2.0) as f32;
                let b = rng.range(-1.0, 1.0) as f32;
                x[(r * l + t) * f] = a;
                x[(r * l + t) * f + 1] = b;
                sum += a;
                last = b;
            }
            y.push(sum / len as f32);
            y.push(last);
        }
        (x, y)
    }

    fn config() -> TransformerConfig {
        TransformerConfig { inputs: 2, outputs: 2, model_dim: 32, heads: 4, layers: 2, max_length: 6 }
    }

    #[test]
    fn learns_a_function_of_variable_length_sequences() {
        let (x, y) = sequences(512, 1);
        let (xt, yt) = sequences(128, 2);
        let mut m = TransformerModel::new(config(), 7).unwrap();
        let baseline: f64 = {
            let mean = [y.iter().step_by(2).sum::<f32>() / 512.0, y.iter().skip(1).step_by(2).sum::<f32>() / 512.0];
            yt.chunks(2).map(|t| ((t[0] - mean[0]).powi(2) + (t[1] - mean[1]).powi(2)) as f64).sum::<f64>() / 128.0
        };
        m.fit(&x, &y, 512, &opts(600, 3)).unwrap();
        let p = m.predict(&xt, 128).unwrap();
        let mse = p.iter().zip(&yt).map(|(a, b)| f64::from((a - b).powi(2))).sum::<f64>() / 128.0;
        assert!(mse < 0.15 * baseline, "held-out mse {mse} vs predicting the mean {baseline}");
    }

    #[test]
    fn padding_does_not_change_the_prediction_and_seeds_repeat() {
        let (x, y) = sequences(64, 4);
        let mut a = TransformerModel::new(config(), 9).unwrap();
        let mut b = TransformerModel::new(config(), 9).unwrap();
        let ra = a.fit(&x, &y, 64, &opts(20, 5)).unwrap();
        let rb = b.fit(&x, &y, 64, &opts(20, 5)).unwrap();
        assert_eq!(ra, rb);
        assert_eq!(a.predict(&x, 64).unwrap(), b.predict(&x, 64).unwrap());
        // Masked tokens are invisible: junk in the padded positions changes nothing.
        let device = crate::inference_device();
        let net = a.model.valid();
        let pad =
            Tensor::<2, Bool>::from_data(TensorData::new(vec![false, false, false, true, true, true], [1, 6]), &device);
        let mut tokens = vec![0.3f32, -0.2, 1.1, 0.5, -0.7, 0.9, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let clean =
            net.forward(Tensor::<3>::from_data(TensorData::new(tokens.clone(), [1, 6, 2]), &device), pad.clone());
        tokens[6..].copy_from_slice(&[5.0, -4.0, 3.0, 9.0, -8.0, 2.0]);
        let junk = net.forward(Tensor::<3>::from_data(TensorData::new(tokens, [1, 6, 2]), &device), pad);
        let (c, j) = (clean.try_into_vec_as::<f32>().unwrap(), junk.try_into_vec_as::<f32>().unwrap());
        assert!(c.iter().zip(&j).all(|(a, b)| (a - b).abs() < 1e-5), "{c:?} vs {j:?}");
        // And a row predicts the same alone as in a batch.
        let alone = a.predict(&x[..12], 1).unwrap();
        let batch = a.predict(&x, 64).unwrap();
        assert!((alone[0] - batch[0]).abs() < 1e-5 && (alone[1] - batch[1]).abs() < 1e-5);
    }

    #[test]
    fn bad_shapes_are_refused() {
        let bad = TransformerConfig { model_dim: 30, heads: 4, ..config() };
        let e = TransformerModel::new(bad, 0).unwrap_err();
        assert!(matches!(&e, LearnError::Config(m) if m.contains("multiple of heads")), "{e}");
        let m = TransformerModel::new(config(), 0).unwrap();
        let e = m.predict(&[0.0; 5], 1).unwrap_err();
        assert!(matches!(&e, LearnError::Data(m) if m.contains("need 12 numbers")), "{e}");
    }
}
