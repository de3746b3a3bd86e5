//! A small convolutional network for plugins whose methods read images: a sketch encoder
//! (Sketch-to-Skill reads each view's 64 x 64 raster) or a per-pixel classifier (a learned
//! segmenter).
//!
//! A row is `views` images of `channels` x `height` x `width` values, channel-major, row by
//! row. Each view goes through an encoder of 3 x 3 convolutions of stride 2 (padding 1, ReLU),
//! `filters[i]` channels after layer i; the views share one encoder unless asked otherwise.
//! Then one of two heads:
//! - [`ConvHead::Vector`]: each view's last feature map is flattened and projected to `latent`
//!   values, the views' latents are concatenated and an MLP (`hidden` widths, ReLU) maps them
//!   to `outputs` values. Trained on squared error with standardised targets.
//! - [`ConvHead::Dense`]: one view; the encoder's features are brought back to the input size
//!   by 2 x 2 transposed convolutions of stride 2 (ReLU), each added to the encoder's feature
//!   map of the same size (a U-Net's skips), and a 1 x 1 convolution gives `classes` scores per
//!   pixel. Targets are per-pixel class probabilities (one-hot masks), trained with
//!   cross-entropy; predictions are softmax probabilities, laid out like targets
//!   (`classes` x `height` x `width` a row).

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig, ConvTranspose2d, ConvTranspose2dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::{log_softmax, relu, softmax};

use super::error::LearnError;
use super::init::SeededInit;
use super::normalize::Standardizer;
use super::train::{Minibatches, TrainOptions, TrainReport, fit_steps};
use super::transformer::MAX_CHUNK_ACTIVATIONS;
use l2d2_core::rng::Rng;

/// What a convolutional model outputs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ConvHead {
    /// A vector a row, from the concatenated view latents.
    Vector {
        /// Values each view is projected to.
        latent: usize,
        /// Hidden widths of the MLP over the concatenated latents.
        hidden: Vec<usize>,
        /// Outputs a row.
        outputs: usize,
    },
    /// Class probabilities per pixel (one view only).
    Dense {
        /// Classes per pixel.
        classes: usize,
    },
}

/// Shape of a convolutional model.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConvConfig {
    /// Images a row.
    pub views: usize,
    /// Channels of each image.
    pub channels: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Image width in pixels.
    pub width: usize,
    /// Channels after each stride-2 convolution.
    pub filters: Vec<usize>,
    /// Whether the views share one encoder (otherwise each has its own).
    pub shared_encoder: bool,
    /// The head.
    pub head: ConvHead,
}

impl ConvConfig {
    /// Checks that the sizes are positive, modest and consistent.
    pub fn validate(&self) -> Result<(), LearnError> {
        let check = |name: &str, v: usize, lo: usize, max: usize| {
            if v < lo || v > max {
                Err(LearnError::Config(format!("{name} must be {lo}..={max}, found {v}")))
            } else {
                Ok(())
            }
        };
        check("views", self.views, 1, 8)?;
        check("channels", self.channels, 1, 16)?;
        check("height", self.height, 2, 2048)?;
        check("width", self.width, 2, 2048)?;
        check("filters (layers)", self.filters.len(), 1, 8)?;
        for (i, f) in self.filters.iter().enumerate() {
            check(&format!("filters[{i}]"), *f, 1, 512)?;
        }
        match &self.head {
            ConvHead::Vector { latent, hidden, outputs } => {
                check("latent", *latent, 1, 4096)?;
                check("hidden (layers)", hidden.len(), 0, 8)?;
                for (i, h) in hidden.iter().enumerate() {
                    check(&format!("hidden[{i}]"), *h, 1, 4096)?;
                }
                check("outputs", *outputs, 1, 4096)?;
            }
            ConvHead::Dense { classes } => {
                check("classes", *classes, 2, 256)?;
                if self.views != 1 {
                    return Err(LearnError::Config(format!(
                        "a dense head reads one view, found views = {}",
                        self.views
                    )));
                }
                let scale = 1usize << self.filters.len();
                if !self.height.is_multiple_of(scale) || !self.width.is_multiple_of(scale) {
                    return Err(LearnError::Config(format!(
                        "a dense head with {} layers needs height and width that are multiples of {scale}, found {} x {}",
                        self.filters.len(),
                        self.width,
                        self.height
                    )));
                }
            }
        }
        Ok(())
    }

    /// (channels, height, width) of the input and after each encoder layer.
    fn maps(&self) -> Vec<(usize, usize, usize)> {
        let mut out = vec![(self.channels, self.height, self.width)];
        for f in &self.filters {
            let (_, h, w) = out[out.len() - 1];
            out.push((*f, h.div_ceil(2), w.div_ceil(2)));
        }
        out
    }

    fn encoders(&self) -> usize {
        if self.shared_encoder { 1 } else { self.views }
    }

    /// Numbers of the last feature map of one view.
    fn flat(&self) -> usize {
        let (c, h, w) = self.maps()[self.filters.len()];
        c * h * w
    }

    /// (inputs, outputs) of each layer of the vector head's MLP.
    fn mlp_layers(&self) -> Vec<(usize, usize)> {
        let ConvHead::Vector { latent, hidden, outputs } = &self.head else { return Vec::new() };
        let mut widths = vec![self.views * latent];
        widths.extend(hidden);
        widths.push(*outputs);
        widths.windows(2).map(|w| (w[0], w[1])).collect()
    }

    /// (in, out) channels of each decoder layer, deepest first: each ends at the channels of the
    /// encoder map it is added to (the first layer's own channels at full size).
    fn decoder_layers(&self) -> Vec<(usize, usize)> {
        let f = &self.filters;
        (1..=f.len()).rev().map(|k| (f[k - 1], if k >= 2 { f[k - 2] } else { f[0] })).collect()
    }

    /// Trainable numbers.
    pub fn parameters(&self) -> usize {
        let maps = self.maps();
        let encoder: usize = maps.windows(2).map(|m| 9 * m[0].0 * m[1].0 + m[1].0).sum();
        let head = match &self.head {
            ConvHead::Vector { latent, .. } => {
                self.encoders() * (self.flat() * latent + latent)
                    + self.mlp_layers().iter().map(|(i, o)| i * o + o).sum::<usize>()
            }
            ConvHead::Dense { classes } => {
                self.decoder_layers().iter().map(|(i, o)| 4 * i * o + o).sum::<usize>()
                    + self.filters[0] * classes
                    + classes
            }
        };
        self.encoders() * encoder + head
    }

    /// Floats of activations one training row keeps (each map before and after its ReLU).
    pub fn activations_per_row(&self) -> usize {
        let maps = self.maps();
        let encoder: usize = maps[1..].iter().map(|(c, h, w)| 2 * c * h * w).sum();
        let head = match &self.head {
            ConvHead::Vector { latent, .. } => {
                self.views * latent + self.mlp_layers().iter().map(|(_, o)| 2 * o).sum::<usize>()
            }
            // The decoder mirrors the encoder, plus the full-size map and the scores.
            ConvHead::Dense { classes } => encoder + 2 * (self.filters[0] + classes) * self.height * self.width,
        };
        self.views * encoder + head
    }

    /// Multiply-adds of one row's forward pass.
    pub fn work_per_row(&self) -> f64 {
        let maps = self.maps();
        let encoder: f64 = maps.windows(2).map(|m| 9.0 * (m[0].0 * m[1].0 * m[1].1 * m[1].2) as f64).sum();
        let head = match &self.head {
            ConvHead::Vector { .. } => {
                self.parameters() as f64
                    - self.encoders() as f64 * maps.windows(2).map(|m| 9 * m[0].0 * m[1].0).sum::<usize>() as f64
            }
            ConvHead::Dense { classes } => {
                let dec: f64 = self
                    .decoder_layers()
                    .iter()
                    .zip(maps[..self.filters.len()].iter().rev())
                    .map(|((i, o), (_, h, w))| 4.0 * (i * o * h * w) as f64)
                    .sum();
                dec + (self.filters[0] * classes * self.height * self.width) as f64
            }
        };
        self.views as f64 * encoder + head
    }

    /// Numbers in one row of inputs.
    pub fn row_len(&self) -> usize {
        self.views * self.channels * self.height * self.width
    }

    /// Numbers in one row of outputs.
    pub fn outputs(&self) -> usize {
        match &self.head {
            ConvHead::Vector { outputs, .. } => *outputs,
            ConvHead::Dense { classes } => classes * self.height * self.width,
        }
    }
}

/// One view's encoder.
#[derive(Module, Debug)]
pub struct Encoder {
    layers: Vec<Conv2d>,
}

impl Encoder {
    /// Every layer's output, shallowest first.
    fn forward(&self, x: Tensor<4>) -> Vec<Tensor<4>> {
        let mut maps = Vec::with_capacity(self.layers.len());
        let mut h = x;
        for l in &self.layers {
            h = relu(l.forward(h));
            maps.push(h.clone());
        }
        maps
    }
}

/// The burn model.
#[derive(Module, Debug)]
pub struct ConvNet {
    encoders: Vec<Encoder>,
    projections: Vec<Linear>,
    mlp: Vec<Linear>,
    decoder: Vec<ConvTranspose2d>,
    classifier: Vec<Conv2d>,
}

impl ConvNet {
    /// A freshly initialised model on `device`, every weight drawn from `seed`.
    pub fn new(cfg: &ConvConfig, seed: u64, device: &Device) -> Self {
        let maps = cfg.maps();
        let encoder = || Encoder {
            layers: maps
                .windows(2)
                .map(|m| {
                    Conv2dConfig::new([m[0].0, m[1].0], [3, 3])
                        .with_stride([2, 2])
                        .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                        .init(device)
                })
                .collect(),
        };
        let encoders = (0..cfg.encoders()).map(|_| encoder()).collect();
        let (projections, mlp, decoder, classifier) = match &cfg.head {
            ConvHead::Vector { latent, .. } => (
                (0..cfg.encoders()).map(|_| LinearConfig::new(cfg.flat(), *latent).init(device)).collect(),
                cfg.mlp_layers().iter().map(|(i, o)| LinearConfig::new(*i, *o).init(device)).collect(),
                Vec::new(),
                Vec::new(),
            ),
            ConvHead::Dense { classes } => (
                Vec::new(),
                Vec::new(),
                cfg.decoder_layers()
                    .iter()
                    .map(|(i, o)| ConvTranspose2dConfig::new([*i, *o], [2, 2]).with_stride([2, 2]).init(device))
                    .collect(),
                vec![Conv2dConfig::new([cfg.filters[0], *classes], [1, 1]).init(device)],
            ),
        };
        let model = Self { encoders, projections, mlp, decoder, classifier };
        model.map(&mut SeededInit::new(seed, "conv-init"))
    }

    /// `x`: `[B, row_len]` (standardised) to `[B, outputs]`: vector outputs, or per-pixel class
    /// scores (logits) for a dense head.
    pub fn forward(&self, cfg: &ConvConfig, x: Tensor<2>) -> Tensor<2> {
        let b = x.dims()[0];
        let (v, c, h, w) = (cfg.views, cfg.channels, cfg.height, cfg.width);
        match &cfg.head {
            ConvHead::Vector { latent, .. } => {
                let flat = cfg.flat();
                let mut z = if cfg.shared_encoder {
                    let maps = self.encoders[0].forward(x.reshape([b * v, c, h, w]));
                    let last = maps.into_iter().next_back().expect("at least one layer (validated)");
                    self.projections[0].forward(last.reshape([b * v, flat])).reshape([b, v * latent])
                } else {
                    let x = x.reshape([b, v, c * h * w]);
                    let parts = (0..v)
                        .map(|i| {
                            let xi = x.clone().slice(s![.., i..i + 1, ..]).reshape([b, c, h, w]);
                            let maps = self.encoders[i].forward(xi);
                            let last = maps.into_iter().next_back().expect("at least one layer (validated)");
                            self.projections[i].forward(last.reshape([b, flat]))
                        })
                        .collect();
                    Tensor::cat(parts, 1)
                };
                for (k, l) in self.mlp.iter().enumerate() {
                    z = l.forward(z);
                    if k + 1 < self.mlp.len() {
                        z = relu(z);
                    }
                }
                z
            }
            ConvHead::Dense { classes } => {
                let maps = self.encoders[0].forward(x.reshape([b, c, h, w]));
                let depth = maps.len();
                let mut g = maps[depth - 1].clone();
                for (j, up) in self.decoder.iter().enumerate() {
                    g = relu(up.forward(g));
                    // Level depth - 1 - j: add the encoder's map of that size (none at full size).
                    let level = depth - 1 - j;
                    if level >= 1 {
                        g = g + maps[level - 1].clone();
                    }
                }
                self.classifier[0].forward(g).reshape([b, classes * h * w])
            }
        }
    }
}

/// Per-channel standardisation of image rows.
#[derive(Debug, Clone)]
struct ChannelNorm {
    mean: Vec<f32>,
    inv_sd: Vec<f32>,
}

impl ChannelNorm {
    fn identity(channels: usize) -> Self {
        Self { mean: vec![0.0; channels], inv_sd: vec![1.0; channels] }
    }

    /// Mean and spread of each channel over every pixel of every view; a constant channel keeps
    /// unit scale.
    fn fit(inputs: &[f32], channels: usize, plane: usize) -> Self {
        let (mut sum, mut sq, mut n) = (vec![0f64; channels], vec![0f64; channels], vec![0f64; channels]);
        for (k, p) in inputs.chunks_exact(plane).enumerate() {
            let ch = k % channels;
            for &x in p {
                sum[ch] += f64::from(x);
                sq[ch] += f64::from(x) * f64::from(x);
            }
            n[ch] += plane as f64;
        }
        let mut out = Self::identity(channels);
        for ch in 0..channels {
            if n[ch] > 0.0 {
                let m = sum[ch] / n[ch];
                let var = (sq[ch] / n[ch] - m * m).max(0.0);
                out.mean[ch] = m as f32;
                out.inv_sd[ch] = if var > 1e-12 { (1.0 / var.sqrt()) as f32 } else { 1.0 };
            }
        }
        out
    }

    fn apply(&self, inputs: &mut [f32], plane: usize) {
        let channels = self.mean.len();
        for (k, p) in inputs.chunks_exact_mut(plane).enumerate() {
            let ch = k % channels;
            for x in p {
                *x = (*x - self.mean[ch]) * self.inv_sd[ch];
            }
        }
    }
}

/// A trained (or fresh) convolutional model with the standardisation of its data.
#[derive(Debug)]
pub struct ConvModel {
    config: ConvConfig,
    model: ConvNet,
    x_norm: ChannelNorm,
    /// Vector heads only: dense targets are probabilities and stay as they are.
    y_norm: Standardizer,
    seed: u64,
}

impl ConvModel {
    /// A fresh model, or why the config cannot be built.
    pub fn new(config: ConvConfig, seed: u64) -> Result<Self, LearnError> {
        config.validate()?;
        Ok(Self {
            model: ConvNet::new(&config, seed, &super::training_device()),
            x_norm: ChannelNorm::identity(config.channels),
            y_norm: Standardizer::identity(config.outputs()),
            config,
            seed,
        })
    }

    /// The model's shape.
    pub fn config(&self) -> &ConvConfig {
        &self.config
    }

    fn plane(&self) -> usize {
        self.config.height * self.config.width
    }

    fn check(&self, inputs: &[f32], targets: Option<&[f32]>, rows: usize) -> Result<(), LearnError> {
        let (ni, no) = (self.config.row_len(), self.config.outputs());
        if inputs.len() != rows * ni {
            return Err(LearnError::Data(format!(
                "inputs: {rows} rows of {} images of {} x {} x {} need {} numbers, got {}",
                self.config.views,
                self.config.channels,
                self.config.height,
                self.config.width,
                rows * ni,
                inputs.len()
            )));
        }
        if let Some(t) = targets
            && t.len() != rows * no
        {
            return Err(LearnError::Data(format!(
                "targets: {rows} rows of {no} outputs need {} numbers, got {}",
                rows * no,
                t.len()
            )));
        }
        Ok(())
    }

    /// Fits `rows` rows with minibatch Adam: squared error on standardised targets for a
    /// vector head, per-pixel cross-entropy for a dense one.
    pub fn fit(
        &mut self,
        inputs: &[f32],
        targets: &[f32],
        rows: usize,
        opts: &TrainOptions,
    ) -> Result<TrainReport, LearnError> {
        self.check(inputs, Some(targets), rows)?;
        if rows == 0 {
            return Err(LearnError::Data("no training rows".into()));
        }
        let (ni, no, plane) = (self.config.row_len(), self.config.outputs(), self.plane());
        let dense = matches!(self.config.head, ConvHead::Dense { .. });
        self.x_norm = ChannelNorm::fit(inputs, self.config.channels, plane);
        let mut x = inputs.to_vec();
        self.x_norm.apply(&mut x, plane);
        let mut y = targets.to_vec();
        if !dense {
            self.y_norm = Standardizer::fit(targets, no, &[]);
            self.y_norm.apply(&mut y);
        }

        let device = super::training_device();
        let b = opts.batch_size.clamp(1, rows);
        let mut rng = Rng::derive(opts.seed ^ self.seed, "conv-minibatches");
        let mut order = Minibatches::new(rows, &mut rng);
        let (mut xs, mut ys) = (vec![0f32; b * ni], vec![0f32; b * no]);
        let config = &self.config;
        let step_loss = |model: &ConvNet, _step: usize| {
            for r in 0..b {
                let row = order.next_row(&mut rng);
                xs[r * ni..(r + 1) * ni].copy_from_slice(&x[row * ni..(row + 1) * ni]);
                ys[r * no..(r + 1) * no].copy_from_slice(&y[row * no..(row + 1) * no]);
            }
            let tx = Tensor::<2>::from_data(TensorData::new(xs.clone(), [b, ni]), &device);
            let ty = Tensor::<2>::from_data(TensorData::new(ys.clone(), [b, no]), &device);
            let out = model.forward(config, tx);
            match config.head {
                ConvHead::Dense { classes } => {
                    let shape = [b, classes, plane];
                    let logp = log_softmax(out.reshape(shape), 1);
                    (logp * ty.reshape(shape)).sum().neg() / (b * plane) as f32
                }
                ConvHead::Vector { .. } => {
                    let d = out - ty;
                    (d.clone() * d).mean()
                }
            }
        };
        let (model, report) = fit_steps(self.model.clone(), opts, 1.0, step_loss, |_| {})?;
        self.model = model;
        Ok(report)
    }

    /// Predicts `rows` rows: vector outputs in target units, or per-pixel class probabilities.
    pub fn predict(&self, inputs: &[f32], rows: usize) -> Result<Vec<f32>, LearnError> {
        self.check(inputs, None, rows)?;
        let (ni, no, plane) = (self.config.row_len(), self.config.outputs(), self.plane());
        let mut x = inputs.to_vec();
        self.x_norm.apply(&mut x, plane);
        let model = self.model.valid();
        let device = super::inference_device();
        let mut out = Vec::with_capacity(rows * no);
        // Rows a chunk, so one chunk's activations stay within what a training batch may hold.
        let chunk = (MAX_CHUNK_ACTIVATIONS / self.config.activations_per_row().max(1)).clamp(1, 256);
        for start in (0..rows).step_by(chunk) {
            let n = chunk.min(rows - start);
            let tx =
                Tensor::<2>::from_data(TensorData::new(x[start * ni..(start + n) * ni].to_vec(), [n, ni]), &device);
            let mut y = model.forward(&self.config, tx);
            if let ConvHead::Dense { classes } = self.config.head {
                y = softmax(y.reshape([n, classes, plane]), 1).reshape([n, no]);
            }
            let y = y.try_into_vec_as::<f32>();
            out.extend(y.map_err(|e| LearnError::Backend(format!("reading predictions: {e:?}")))?);
        }
        if !matches!(self.config.head, ConvHead::Dense { .. }) {
            self.y_norm.invert(&mut out);
        }
        Ok(out)
    }
}

/// A dense model's weights in plain arrays, for runtimes without burn (the `learned`
/// segmenter plugin's forward pass): the input standardisation and every tensor in the order
/// the forward pass uses them.
#[derive(Debug, Clone)]
pub struct DenseWeights {
    /// Per-channel mean of the training inputs.
    pub mean: Vec<f32>,
    /// Per-channel standard deviation of the training inputs.
    pub sd: Vec<f32>,
    /// `(name, shape, values)`: `encoder.i.weight` `[out, in, 3, 3]` and `.bias`, then
    /// `decoder.j.weight` `[in, out, 2, 2]` and `.bias` (deepest first), then
    /// `classifier.weight` `[classes, filters[0], 1, 1]` and `.bias`.
    pub tensors: Vec<(String, Vec<usize>, Vec<f32>)>,
}

impl ConvModel {
    /// The weights of a dense model (one view, one encoder), or why there are none.
    pub fn dense_weights(&self) -> Result<DenseWeights, LearnError> {
        if !matches!(self.config.head, ConvHead::Dense { .. }) {
            return Err(LearnError::Config("only a dense head's weights are exported".into()));
        }
        let read = |t: Tensor<4>| t.into_data().try_to_vec::<f32>().map_err(|e| LearnError::Backend(format!("{e:?}")));
        let read1 = |t: Tensor<1>| t.into_data().try_to_vec::<f32>().map_err(|e| LearnError::Backend(format!("{e:?}")));
        let mut tensors = Vec::new();
        let mut push =
            |name: String, w: &burn::module::Param<Tensor<4>>, b: &Option<burn::module::Param<Tensor<1>>>| {
                let shape = w.val().dims().to_vec();
                tensors.push((format!("{name}.weight"), shape.clone(), read(w.val())?));
                let bias = match b {
                    Some(b) => read1(b.val())?,
                    None => vec![0.0; if name.starts_with("decoder") { shape[1] } else { shape[0] }],
                };
                tensors.push((format!("{name}.bias"), vec![bias.len()], bias));
                Ok::<(), LearnError>(())
            };
        for (i, l) in self.model.encoders[0].layers.iter().enumerate() {
            push(format!("encoder.{i}"), &l.weight, &l.bias)?;
        }
        for (j, l) in self.model.decoder.iter().enumerate() {
            push(format!("decoder.{j}"), &l.weight, &l.bias)?;
        }
        push("classifier".into(), &self.model.classifier[0].weight, &self.model.classifier[0].bias)?;
        Ok(DenseWeights {
            mean: self.x_norm.mean.clone(),
            sd: self.x_norm.inv_sd.iter().map(|s| 1.0 / s).collect(),
            tensors,
        })
    }
}

#[cfg(test)]
mod tests;
