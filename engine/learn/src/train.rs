//! The training loop every model shares (`fit_steps`: minibatch Adam, the deadline, the
//! reported loss) and the MLP ensemble's training on it: minibatch Adam on a batched ensemble, each member
//! drawing its own shuffled minibatches, on standardised data.

use super::error::LearnError;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use burn::tensor::activation::log_sigmoid;

use super::mlp::{EnsembleMlp, MlpWeights};
use l2d2_core::rng::Rng;

/// Settings of one training run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainOptions {
    /// Gradient steps.
    pub steps: usize,
    /// Rows per member per step.
    pub batch_size: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Seed for the minibatch order.
    pub seed: u64,
    /// When training must stop (checked before every step; `None`: no limit). The plugin host
    /// sets it so the engine's work for a plugin stays within the plugin's time budget.
    pub deadline: Option<std::time::Instant>,
}

impl TrainOptions {
    /// Refuses step `step` once the deadline has passed.
    pub fn check_deadline(&self, step: usize) -> Result<(), LearnError> {
        match self.deadline {
            Some(d) if std::time::Instant::now() >= d => Err(LearnError::OutOfTime { done: step, steps: self.steps }),
            _ => Ok(()),
        }
    }
}

/// How outputs are scored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossSpec {
    /// The first `mse_columns` outputs: mean squared error.
    pub mse_columns: usize,
    /// The remaining outputs are logits scored by binary cross-entropy against 0/1 targets,
    /// weighted by this factor.
    pub bce_weight: f32,
}

impl LossSpec {
    /// Squared error on every output.
    pub fn mse(outputs: usize) -> Self {
        Self { mse_columns: outputs, bce_weight: 0.0 }
    }
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    /// Steps taken.
    pub steps: usize,
    /// Mean loss over the last 5% of steps.
    pub final_loss: f64,
}

/// Training data, row-major, already standardised.
#[derive(Debug, Clone, Copy)]
pub struct Dataset<'a> {
    /// `rows x inputs`.
    pub inputs: &'a [f32],
    /// `rows x outputs`.
    pub targets: &'a [f32],
    /// Rows.
    pub rows: usize,
    /// Per-row weights of the cross-entropy columns (`rows` long), e.g. 0 for rows that
    /// should teach the other outputs only; `None` weighs every row 1.
    pub bce_weights: Option<&'a [f32]>,
}

/// A minibatch order over `rows` rows: a shuffled pass, shuffled again when it runs out.
pub(crate) struct Minibatches {
    order: Vec<usize>,
    cursor: usize,
}

impl Minibatches {
    /// The first pass over `rows` rows, shuffled by `rng`.
    pub(crate) fn new(rows: usize, rng: &mut Rng) -> Self {
        Self { order: rng.permutation(rows), cursor: 0 }
    }

    /// The next row (a new pass from `rng` when this one is done).
    pub(crate) fn next_row(&mut self, rng: &mut Rng) -> usize {
        if self.cursor == self.order.len() {
            self.order = rng.permutation(self.order.len());
            self.cursor = 0;
        }
        let row = self.order[self.cursor];
        self.cursor += 1;
        row
    }
}

/// The loop every model trains with: `opts.steps` Adam steps (epsilon 1e-8, PyTorch's) on
/// `model`, `loss(model, step)` giving a step's loss on the minibatch it draws. The deadline is
/// checked before every step and `progress` called every 50 steps. The reported loss is the
/// mean over the last 5 % of the steps, divided by `report_divisor`.
pub(crate) fn fit_steps<M: burn::module::Module>(
    mut model: M,
    opts: &TrainOptions,
    report_divisor: f64,
    mut loss: impl FnMut(&M, usize) -> Tensor<1>,
    mut progress: impl FnMut(usize),
) -> Result<(M, TrainReport), LearnError> {
    let mut optim = AdamConfig::new().with_epsilon(1e-8).init();
    let tail = (opts.steps / 20).max(1);
    let (mut tail_loss, mut tail_n) = (0.0f64, 0usize);
    for step in 0..opts.steps {
        opts.check_deadline(step)?;
        let l = loss(&model, step);
        if step + tail >= opts.steps {
            tail_loss += f64::from(l.clone().into_scalar::<f32>()) / report_divisor;
            tail_n += 1;
        }
        let grads = GradientsParams::from_grads(l.backward(), &model);
        model = optim.step(opts.learning_rate, model, grads);
        if step % 50 == 49 {
            progress(step + 1);
        }
    }
    let final_loss = if tail_n > 0 { tail_loss / tail_n as f64 } else { f64::NAN };
    Ok((model, TrainReport { steps: opts.steps, final_loss }))
}

/// Trains `weights` on `data` and returns the new weights. `progress` is called with the
/// step count every 50 steps.
pub fn train(
    weights: &MlpWeights,
    data: &Dataset,
    loss: &LossSpec,
    opts: &TrainOptions,
    mut progress: impl FnMut(usize),
) -> Result<(MlpWeights, TrainReport), LearnError> {
    let cfg = &weights.config;
    let (ni, no, k) = (cfg.inputs, cfg.outputs, cfg.ensemble);
    if data.rows == 0 {
        return Err(LearnError::Data("no training rows".into()));
    }
    if data.inputs.len() != data.rows * ni || data.targets.len() != data.rows * no {
        return Err(LearnError::Data(format!(
            "data shape mismatch: {} rows need {} inputs and {} targets, got {} and {}",
            data.rows,
            data.rows * ni,
            data.rows * no,
            data.inputs.len(),
            data.targets.len()
        )));
    }
    if data.bce_weights.is_some_and(|w| w.len() != data.rows) {
        return Err(LearnError::Data(format!("{} rows need {} cross-entropy weights", data.rows, data.rows)));
    }
    if data.inputs.iter().chain(data.targets).chain(data.bce_weights.unwrap_or(&[])).any(|v| !v.is_finite()) {
        return Err(LearnError::Data("training data holds NaN or infinite values".into()));
    }
    if loss.mse_columns > no {
        return Err(LearnError::Config(format!(
            "loss has {} squared-error columns but the model has {no} outputs",
            loss.mse_columns
        )));
    }
    let device = super::training_device();
    let model = EnsembleMlp::from_weights(weights, &device);
    let b = opts.batch_size.clamp(1, data.rows.max(1));
    let mut rng = Rng::derive(opts.seed, "minibatches");
    let mut orders: Vec<Minibatches> = (0..k).map(|_| Minibatches::new(data.rows, &mut rng)).collect();
    let mut xs = vec![0f32; k * b * ni];
    let mut ys = vec![0f32; k * b * no];
    let mut ws = vec![1f32; k * b];
    // Weighted rows keep the cross-entropy's overall weight: divide by the mean weight.
    let w_scale = data.bce_weights.map_or(1.0, |w| {
        let m = w.iter().map(|&v| f64::from(v)).sum::<f64>() / w.len().max(1) as f64;
        if m > 0.0 { (1.0 / m) as f32 } else { 0.0 }
    });
    let m = loss.mse_columns;
    let step_loss = |model: &EnsembleMlp, _step: usize| {
        for (member, order) in orders.iter_mut().enumerate() {
            for r in 0..b {
                let row = order.next_row(&mut rng);
                let dst = member * b + r;
                xs[dst * ni..(dst + 1) * ni].copy_from_slice(&data.inputs[row * ni..(row + 1) * ni]);
                ys[dst * no..(dst + 1) * no].copy_from_slice(&data.targets[row * no..(row + 1) * no]);
                if let Some(w) = data.bce_weights {
                    ws[dst] = w[row] * w_scale;
                }
            }
        }
        let x = Tensor::<3>::from_data(TensorData::new(xs.clone(), [k, b, ni]), &device);
        let y = Tensor::<3>::from_data(TensorData::new(ys.clone(), [k, b, no]), &device);
        let pred = model.forward(x);
        // Sum of per-member means: each member trains as if alone.
        let scale = k as f32;
        // Every tensor op costs about as much as the arithmetic of these small nets: skip the
        // slices when every output is squared error.
        let mut total = if m == no {
            let d = pred.clone() - y.clone();
            (d.clone() * d).mean() * scale
        } else if m > 0 {
            let d = pred.clone().slice(s![.., .., 0..m]) - y.clone().slice(s![.., .., 0..m]);
            (d.clone() * d).mean() * (scale * m as f32 / no as f32)
        } else {
            Tensor::<1>::zeros([1], &device)
        };
        if m < no {
            let z = pred.slice(s![.., .., m..no]);
            let t = y.slice(s![.., .., m..no]);
            let per = z.clone() - z.clone() * t - log_sigmoid(z);
            let bce = if data.bce_weights.is_some() {
                let w = Tensor::<3>::from_data(TensorData::new(ws.clone(), [k, b, 1]), &device);
                (per * w).mean()
            } else {
                per.mean()
            };
            total = total + bce * (scale * loss.bce_weight * (no - m) as f32 / no as f32);
        }
        total
    };
    // The reported loss is a member's: the sum over members divided by their count.
    let (model, report) = fit_steps(model, opts, k as f64, step_loss, &mut progress)?;
    // A plugin's data can make training diverge: an error, not a panic or a NaN policy.
    let out = model.valid().to_weights(cfg).map_err(|e| LearnError::Data(format!("training diverged: {e}")))?;
    Ok((out, report))
}
