//! A batched ensemble of multi-layer perceptrons: K members trained as one burn model (weights
//! `[K, in, out]`), and the same weights as plain Rust for fast inference in control loops.

use super::error::LearnError;
use std::path::Path;
use std::sync::OnceLock;

use burn::module::{Module, Param};
use burn::prelude::*;
use burn::tensor::activation;
use serde::{Deserialize, Serialize};

use super::inference::{dense, dense_half, to_half_rows};
use l2d2_core::rng::Rng;

/// The most parameters a model read from disk may have (a policy or f_phi of the engine's
/// settings has under half a million): a shape edited into a model folder cannot make the
/// engine allocate gigabytes. The same bound as a plugin's models.
pub const MAX_LOADED_PARAMETERS: usize = 16_000_000;

/// Hidden-layer activation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// max(0, x).
    #[default]
    Relu,
    /// tanh(x).
    Tanh,
    /// GELU (tanh approximation at inference).
    Gelu,
}

/// Shape of an ensemble MLP.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MlpConfig {
    /// Input width.
    pub inputs: usize,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Output width.
    pub outputs: usize,
    /// Hidden activation.
    pub activation: Activation,
    /// Ensemble members (>= 1).
    pub ensemble: usize,
}

impl MlpConfig {
    /// Widths from input to output.
    pub fn widths(&self) -> Vec<usize> {
        let mut w = vec![self.inputs];
        w.extend(&self.hidden);
        w.push(self.outputs);
        w
    }

    /// Weights and biases of all members.
    pub fn parameters(&self) -> usize {
        let w = self.widths();
        self.ensemble * w.windows(2).map(|p| (p[0] + 1) * p[1]).sum::<usize>()
    }

    /// Checks that every width and the ensemble size are positive and modest.
    pub fn validate(&self) -> Result<(), LearnError> {
        if self.ensemble == 0 || self.ensemble > 64 {
            return Err(LearnError::Config(format!("ensemble must be 1..=64, found {}", self.ensemble)));
        }
        if self.widths().iter().any(|w| *w == 0 || *w > 4096) {
            return Err(LearnError::Config(format!("layer widths must be 1..=4096, found {:?}", self.widths())));
        }
        if self.hidden.len() > 16 {
            return Err(LearnError::Config(format!("at most 16 hidden layers, found {}", self.hidden.len())));
        }
        Ok(())
    }
}

/// One layer of all members.
#[derive(Module, Debug)]
pub struct EnsembleLayer {
    /// `[K, in, out]`.
    pub weight: Param<Tensor<3>>,
    /// `[K, 1, out]`.
    pub bias: Param<Tensor<3>>,
}

/// The burn model: K MLPs evaluated with batched matrix products.
#[derive(Module, Debug)]
pub struct EnsembleMlp {
    /// Layers, input to output.
    pub layers: Vec<EnsembleLayer>,
    /// Activation code (0 relu, 1 tanh, 2 gelu), a constant of the module.
    pub activation: usize,
}

fn act_code(a: Activation) -> usize {
    match a {
        Activation::Relu => 0,
        Activation::Tanh => 1,
        Activation::Gelu => 2,
    }
}

impl EnsembleMlp {
    /// Builds the model on `device` from plain weights.
    pub fn from_weights(w: &MlpWeights, device: &Device) -> Self {
        let k = w.config.ensemble;
        let widths = w.config.widths();
        let layers = w
            .layers
            .iter()
            .enumerate()
            .map(|(l, (weight, bias))| {
                let (i, o) = (widths[l], widths[l + 1]);
                EnsembleLayer {
                    weight: Param::from_data(TensorData::new(weight.clone(), [k, i, o]), device),
                    bias: Param::from_data(TensorData::new(bias.clone(), [k, 1, o]), device),
                }
            })
            .collect();
        Self { layers, activation: act_code(w.config.activation) }
    }

    /// `x`: `[K, B, in]` (or `[1, B, in]`, shared by all members) to `[K, B, out]`.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let n = self.layers.len();
        let mut h = x;
        for (i, layer) in self.layers.iter().enumerate() {
            h = h.matmul(layer.weight.val()) + layer.bias.val();
            if i + 1 < n {
                h = match self.activation {
                    1 => activation::tanh(h),
                    2 => activation::gelu(h),
                    _ => activation::relu(h),
                };
            }
        }
        h
    }

    /// The weights as plain vectors, or which layer is not of `config`'s shape or holds a
    /// weight that is not finite (NaN or infinite: a broken or edited model file, or training
    /// that diverged).
    pub fn to_weights(&self, config: &MlpConfig) -> Result<MlpWeights, String> {
        let widths = config.widths();
        if self.layers.len() + 1 != widths.len() {
            return Err(format!("{} layers, the shape {widths:?} has {}", self.layers.len(), widths.len() - 1));
        }
        let k = config.ensemble;
        let mut layers = Vec::with_capacity(self.layers.len());
        for (l, layer) in self.layers.iter().enumerate() {
            let read = |t: Tensor<3>, what: &str, len: usize| -> Result<Vec<f32>, String> {
                let v = t.try_into_vec_as::<f32>().map_err(|e| format!("layer {l} {what}: {e:?}"))?;
                if v.len() != len {
                    return Err(format!("layer {l} {what}: {} values, the shape needs {len}", v.len()));
                }
                if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                    return Err(format!("layer {l} {what}: value {i} is {} (weights must be finite)", v[i]));
                }
                Ok(v)
            };
            let w = read(layer.weight.val(), "weights", k * widths[l] * widths[l + 1])?;
            let b = read(layer.bias.val(), "biases", k * widths[l + 1])?;
            layers.push((w, b));
        }
        Ok(MlpWeights { config: config.clone(), layers, half: OnceLock::new() })
    }
}

/// Weights of all members as plain vectors: layer l holds `[K][in][out]` weights and `[K][out]`
/// biases, row-major.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MlpWeights {
    /// The shape.
    pub config: MlpConfig,
    /// (weights, biases) per layer.
    pub layers: Vec<(Vec<f32>, Vec<f32>)>,
    /// f16 copies of the weight matrices for [`MlpWeights::predict_f16`], made on first use.
    #[serde(skip)]
    half: OnceLock<Vec<HalfLayer>>,
}

/// One layer's weights rounded to f16, `[K][in][stride]` (rows padded with zeros).
#[derive(Debug, Clone)]
struct HalfLayer {
    weights: Vec<u16>,
    stride: usize,
}

impl PartialEq for MlpWeights {
    /// The weights decide; the f16 copy is derived from them.
    fn eq(&self, other: &Self) -> bool {
        self.config == other.config && self.layers == other.layers
    }
}

impl MlpWeights {
    /// Xavier-uniform weights and zero biases, drawn from `seed` (members get different
    /// draws), as the paper's code initialised its nets.
    pub fn init(config: &MlpConfig, seed: u64) -> Self {
        let mut rng = Rng::derive(seed, "mlp-init");
        let widths = config.widths();
        let k = config.ensemble;
        let layers = widths
            .windows(2)
            .map(|w| {
                let (i, o) = (w[0], w[1]);
                let a = (6.0 / (i + o) as f64).sqrt();
                let weight = (0..k * i * o).map(|_| rng.range(-a, a) as f32).collect();
                (weight, vec![0.0; k * o])
            })
            .collect();
        Self { config: config.clone(), layers, half: OnceLock::new() }
    }

    /// Evaluates every member on one input row; `out` gets `[K][outputs]`. `scratch` is
    /// reused between calls so the loop does not allocate.
    pub fn forward_members(&self, input: &[f32], out: &mut Vec<f32>, scratch: &mut (Vec<f32>, Vec<f32>)) {
        self.forward_members_in(Precision::F32, input, out, scratch);
    }

    fn forward_members_in(
        &self,
        precision: Precision,
        input: &[f32],
        out: &mut Vec<f32>,
        scratch: &mut (Vec<f32>, Vec<f32>),
    ) {
        let half = match precision {
            Precision::F32 => None,
            Precision::F16 => Some(self.half_layers()),
        };
        let k = self.config.ensemble;
        let n_layers = self.layers.len();
        out.clear();
        for m in 0..k {
            let (a, b) = scratch;
            a.clear();
            a.extend_from_slice(input);
            for (l, (w, bias)) in self.layers.iter().enumerate() {
                // Sizes from the layer itself: no allocation on this per-step path.
                let no = bias.len() / k;
                let ni = w.len() / (k * no);
                b.clear();
                b.extend_from_slice(&bias[m * no..(m + 1) * no]);
                match half {
                    None => dense(a, &w[m * ni * no..(m + 1) * ni * no], b),
                    Some(h) => {
                        let HalfLayer { weights, stride } = &h[l];
                        let size = ni * stride;
                        dense_half(a, &weights[m * size..(m + 1) * size], *stride, b);
                    }
                }
                if l + 1 < n_layers {
                    match self.config.activation {
                        Activation::Relu => b.iter_mut().for_each(|v| *v = v.max(0.0)),
                        Activation::Tanh => b.iter_mut().for_each(|v| *v = v.tanh()),
                        Activation::Gelu => b.iter_mut().for_each(|v| {
                            let x = *v;
                            *v = 0.5 * x * (1.0 + (0.797_884_6 * (x + 0.044_715 * x * x * x)).tanh());
                        }),
                    }
                }
                std::mem::swap(a, b);
            }
            out.extend_from_slice(a);
        }
    }

    /// The f16 weight copies, rounded (to nearest, ties to even) on first use.
    fn half_layers(&self) -> &[HalfLayer] {
        self.half.get_or_init(|| {
            let k = self.config.ensemble;
            self.layers
                .iter()
                .map(|(w, bias)| {
                    let no = bias.len() / k;
                    let (weights, stride) = to_half_rows(w, w.len() / no, no);
                    HalfLayer { weights, stride }
                })
                .collect()
        })
    }

    /// Ensemble mean of one input row into `mean`, and the members' standard deviation per
    /// output into `spread` (a confidence: large where members disagree).
    pub fn predict(&self, input: &[f32], mean: &mut [f32], spread: Option<&mut [f32]>, scratch: &mut Scratch) {
        self.predict_in(Precision::F32, input, mean, spread, scratch);
    }

    /// [`MlpWeights::predict`] with the weights rounded to f16 (11 significant bits; the
    /// activations and sums stay f32). Half the bytes to stream per call: the policy's rollout
    /// step uses it, where the 5-net ensemble's 1 MiB of f32 weights made the step bound by
    /// cache bandwidth.
    pub fn predict_f16(&self, input: &[f32], mean: &mut [f32], spread: Option<&mut [f32]>, scratch: &mut Scratch) {
        self.predict_in(Precision::F16, input, mean, spread, scratch);
    }

    fn predict_in(
        &self,
        precision: Precision,
        input: &[f32],
        mean: &mut [f32],
        spread: Option<&mut [f32]>,
        scratch: &mut Scratch,
    ) {
        let o = self.config.outputs;
        let k = self.config.ensemble;
        self.forward_members_in(precision, input, &mut scratch.members, &mut scratch.buffers);
        for (j, mj) in mean.iter_mut().enumerate().take(o) {
            *mj = (0..k).map(|m| scratch.members[m * o + j]).sum::<f32>() / k as f32;
        }
        if let Some(s) = spread {
            for j in 0..o {
                let v = (0..k).map(|m| (scratch.members[m * o + j] - mean[j]).powi(2)).sum::<f32>() / k as f32;
                s[j] = v.sqrt();
            }
        }
    }

    /// Saves the weights with burn's recorder (burnpack) at `path` (`.bpk`), and the shape beside
    /// it as `path.json`, written atomically.
    pub fn save(&self, path: &Path) -> Result<(), LearnError> {
        let device = super::inference_device();
        let model = EnsembleMlp::from_weights(self, &device);
        let tmp = path.with_extension("bpk.tmp");
        model.save_file(&tmp).map_err(|e| LearnError::checkpoint(path, e))?;
        let written = if tmp.exists() { tmp.clone() } else { tmp.with_extension("tmp.bpk") };
        std::fs::rename(&written, path).map_err(|e| LearnError::checkpoint(path, e))?;
        let json = serde_json::to_vec_pretty(&self.config).map_err(|e| LearnError::checkpoint(path, e))?;
        l2d2_core::files::write_atomic(&path.with_extension("json"), &json).map_err(|e| LearnError::checkpoint(path, e))
    }

    /// Loads weights saved by [`MlpWeights::save`]. The files are input like any other (a
    /// model folder may have been edited): the shape is checked against
    /// [`MAX_LOADED_PARAMETERS`] before anything is allocated, the weights file is read through
    /// a cap that the shape sets, and every weight must be finite.
    pub fn load(path: &Path) -> Result<Self, LearnError> {
        let cfg_path = path.with_extension("json");
        let text = l2d2_core::files::read_input(&cfg_path).map_err(|e| LearnError::checkpoint(&cfg_path, e))?;
        let config: MlpConfig = serde_json::from_str(&text).map_err(|e| LearnError::checkpoint(&cfg_path, e))?;
        config.validate().map_err(|e| LearnError::checkpoint(&cfg_path, e))?;
        let parameters = config.parameters();
        if parameters > MAX_LOADED_PARAMETERS {
            return Err(LearnError::checkpoint(
                &cfg_path,
                format!(
                    "the shape {:?} x {} members has {parameters} parameters; a model file may have at most {MAX_LOADED_PARAMETERS}",
                    config.widths(),
                    config.ensemble
                ),
            ));
        }
        // f32 weights plus the burnpack header (names, shapes: well under a mebibyte).
        let cap = (parameters as u64) * 4 + (1 << 20);
        let bytes = l2d2_core::files::read_bytes_capped(path, cap).map_err(|e| LearnError::checkpoint(path, e))?;
        let record = burn::store::ModuleRecord::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes))
            .map_err(|e| LearnError::checkpoint(path, e))?;
        let device = super::inference_device();
        let shell = EnsembleMlp::from_weights(&MlpWeights::init(&config, 0), &device);
        let model = shell.try_load_record(record).map_err(|e| LearnError::checkpoint(path, e))?;
        model.to_weights(&config).map_err(|e| LearnError::checkpoint(path, e))
    }
}

/// Number format of the weights during plain inference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Precision {
    F32,
    F16,
}

/// Reusable buffers for [`MlpWeights::predict`].
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    members: Vec<f32>,
    buffers: (Vec<f32>, Vec<f32>),
}
