//! The behaviour-cloning policy (paper Eq. 1, 11): an MLP from the state (TCP position,
//! slider angles, gripper, perceived objects) to the action (TCP displacement, slider-angle
//! change, next gripper state). Squared error on the displacements, binary cross-entropy on
//! the gripper; inputs and outputs standardised. Trained in sequence for L2D2: theta' on the
//! reconstructed drawings, then theta'' fine-tuned on the physical demonstrations.

use super::error::LearnError;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{
    Activation, Dataset, LossSpec, MlpConfig, MlpWeights, Scratch, Standardizer, TrainOptions, TrainReport, train,
};
use l2d2_core::demo::{RowOptions, Rows};

/// Shape and training of the policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyConfig {
    /// Hidden widths (the paper's code: four layers of 128).
    pub hidden: Vec<usize>,
    /// Ensemble members (their actions are averaged).
    pub ensemble: usize,
    /// Gradient steps of a training run.
    pub steps: usize,
    /// Minibatch per member.
    pub batch_size: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Weight of the gripper's cross-entropy against the squared error (the paper's code: 2).
    pub gripper_weight: f32,
    /// Demonstration steps the action looks ahead (see [`Rows::push`]); the policy's motion
    /// is divided by this, one step's worth. 1 is the paper's next-state difference.
    #[serde(default = "one")]
    pub lookahead: usize,
    /// Standard deviation of the TCP perturbation of extra training rows, m (see
    /// [`Rows::push`]).
    #[serde(default)]
    pub perturbation_m: f64,
    /// Perturbed copies of each training row.
    #[serde(default)]
    pub perturbed_copies: usize,
    /// Grasp-offset copies of each row with the gripper closed (see [`Rows::push`]).
    #[serde(default)]
    pub grasp_copies: usize,
    /// Largest grasp offset of those copies, m.
    #[serde(default)]
    pub grasp_offset_m: f64,
}

fn one() -> usize {
    1
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            hidden: vec![128, 128, 128, 128],
            ensemble: 5,
            steps: 3000,
            batch_size: 256,
            learning_rate: 1e-3,
            gripper_weight: 2.0,
            lookahead: 5,
            perturbation_m: 0.008,
            perturbed_copies: 2,
            // Across 3 master seeds they lift stack from 0.70 to 0.86 and leave the built-in
            // tasks where they were (docs/learner.md, "Grasp-offset copies").
            grasp_copies: 2,
            grasp_offset_m: 0.03,
        }
    }
}

/// A trained policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Policy {
    /// How it was built.
    pub config: PolicyConfig,
    /// Input standardisation.
    pub x_norm: Standardizer,
    /// Output standardisation (the gripper column passes through).
    pub y_norm: Standardizer,
    /// Weights.
    #[serde(skip)]
    pub weights: Option<MlpWeights>,
}

/// What the policy says to do.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PolicyAction {
    /// TCP displacement to the next state, m.
    pub displacement: [f64; 3],
    /// Slider-angle change, rad.
    pub rotation: [f64; 3],
    /// Probability the gripper should be closed.
    pub close_probability: f64,
}

/// Reusable buffers for [`Policy::act`].
#[derive(Debug, Clone, Default)]
pub struct PolicyScratch {
    x: Vec<f32>,
    y: [f32; 7],
    mlp: Scratch,
}

impl PolicyConfig {
    /// How demonstrations become this policy's rows; `seed` seeds the perturbations.
    pub fn rows(&self, seed: u64) -> RowOptions {
        RowOptions {
            lookahead: self.lookahead.max(1),
            perturbation_m: self.perturbation_m,
            perturbed_copies: self.perturbed_copies,
            grasp_copies: self.grasp_copies,
            grasp_offset_m: self.grasp_offset_m,
            seed,
        }
    }

    /// Checks the settings a user can change.
    pub fn validate(&self) -> Result<(), LearnError> {
        if self.lookahead == 0 || self.lookahead > 100 {
            return Err(LearnError::Config(format!(
                "policy lookahead must be within 1..=100 steps, found {}",
                self.lookahead
            )));
        }
        if !(0.0..=0.1).contains(&self.perturbation_m) {
            return Err(LearnError::Config(format!(
                "policy perturbation must be within 0..=0.1 m, found {}",
                self.perturbation_m
            )));
        }
        if self.grasp_copies > 16 || !(0.0..=0.1).contains(&self.grasp_offset_m) {
            return Err(LearnError::Config(format!(
                "policy grasp copies must be at most 16 and their offset within 0..=0.1 m, found {} and {}",
                self.grasp_copies, self.grasp_offset_m
            )));
        }
        if self.perturbed_copies > 16 {
            return Err(LearnError::Config(format!(
                "policy perturbed copies must be at most 16, found {}",
                self.perturbed_copies
            )));
        }
        Ok(())
    }
}

/// The least standard deviation of an input column: about the perception noise (1.5 px is
/// 0.0028 of the image's half-width; 3 mm, 3 mrad). A column the training rows hold constant,
/// such as a fixed bin's pixel or a slider nobody moved, would otherwise be scaled by 1e-6,
/// and that noise on it at test time (or in the physical data of L2D2's second stage) would
/// reach the net as an input thousands of deviations wide: on pick-place it took L2D2 from
/// 0.97 to 0.00. A larger floor (0.01) also compressed the noisy columns of the sketch
/// baselines' rolled-out data, and RT-Traj lost two thirds of its pick-place success.
pub const INPUT_STD_FLOOR: f32 = 3e-3;

/// The least standard deviation of a target column (1 mm or 1 mrad per look-ahead): a
/// rotation the drawings never asked for must not weigh a million times more in the loss
/// when the physical data hold a little of it.
pub const TARGET_STD_FLOOR: f32 = 1e-3;

impl Policy {
    /// Trains a policy on `rows` from scratch (fitting the standardisation to them).
    pub fn train(
        rows: &Rows,
        config: &PolicyConfig,
        seed: u64,
        progress: impl FnMut(usize),
    ) -> Result<(Self, TrainReport), LearnError> {
        Self::untrained(&[rows], config, seed)?.fine_tune(rows, config.steps, config.learning_rate, seed, progress)
    }

    /// A freshly initialised policy whose standardisation is fitted to all of `fit_to`
    /// together: the rows of every stage it will be trained on, so that a later stage's data
    /// (L2D2's physical demonstrations after the drawings) is scaled as the first stage's is.
    pub fn untrained(fit_to: &[&Rows], config: &PolicyConfig, seed: u64) -> Result<Self, LearnError> {
        let total: usize = fit_to.iter().map(|r| r.rows).sum();
        if total == 0 {
            return Err(LearnError::Data("no demonstration rows to train the policy on".into()));
        }
        config.validate()?;
        let inputs = fit_to.iter().find(|r| r.rows > 0).map_or(0, |r| r.inputs.len() / r.rows);
        if let Some(r) = fit_to.iter().find(|r| r.rows > 0 && r.inputs.len() / r.rows != inputs) {
            return Err(LearnError::Data(format!(
                "rows of one policy have {inputs} and {} inputs",
                r.inputs.len() / r.rows
            )));
        }
        let x: Vec<f32> = fit_to.iter().flat_map(|r| r.inputs.iter().copied()).collect();
        let y: Vec<f32> = fit_to.iter().flat_map(|r| r.targets.iter().copied()).collect();
        let x_norm = Standardizer::fit(&x, inputs, &[]).with_floor(INPUT_STD_FLOOR);
        // The gripper's logit (column 6) passes through unscaled.
        let y_norm = Standardizer::fit(&y, 7, &[6]).with_floor(TARGET_STD_FLOOR);
        let mlp = MlpConfig {
            inputs,
            hidden: config.hidden.clone(),
            outputs: 7,
            activation: Activation::Relu,
            ensemble: config.ensemble,
        };
        mlp.validate()?;
        Ok(Self { config: config.clone(), x_norm, y_norm, weights: Some(MlpWeights::init(&mlp, seed)) })
    }

    /// Continues training on `rows` (Eq. 11's second step), keeping the standardisation.
    pub fn fine_tune(
        &self,
        rows: &Rows,
        steps: usize,
        learning_rate: f64,
        seed: u64,
        progress: impl FnMut(usize),
    ) -> Result<(Self, TrainReport), LearnError> {
        let w = self.weights.as_ref().ok_or(LearnError::Data("the policy has no weights".into()))?;
        if rows.rows == 0 {
            return Err(LearnError::Data("no demonstration rows to train the policy on".into()));
        }
        let inputs = rows.inputs.len() / rows.rows;
        if inputs != w.config.inputs {
            return Err(LearnError::Data(format!("rows have {inputs} inputs, the policy takes {}", w.config.inputs)));
        }
        let mut x = rows.inputs.clone();
        let mut y = rows.targets.clone();
        self.x_norm.apply(&mut x);
        self.y_norm.apply(&mut y);
        let opts = TrainOptions {
            steps,
            batch_size: self.config.batch_size.min(rows.rows),
            learning_rate,
            seed: seed ^ 0xb0c1,
            deadline: None,
        };
        let loss = LossSpec { mse_columns: 6, bce_weight: self.config.gripper_weight };
        let (w2, report) = train(
            w,
            &Dataset {
                inputs: &x,
                targets: &y,
                rows: rows.rows,
                bce_weights: (rows.gripper_weights.len() == rows.rows).then_some(&rows.gripper_weights[..]),
            },
            &loss,
            &opts,
            progress,
        )?;
        Ok((Self { weights: Some(w2), ..self.clone() }, report))
    }

    /// The action for one state's features (the weights rounded to f16 for speed, see
    /// [`MlpWeights::predict_f16`]).
    pub fn act(&self, features: &[f32], scratch: &mut PolicyScratch) -> PolicyAction {
        debug_assert_eq!(features.len(), self.x_norm.cols(), "features of the width the policy was trained on");
        let Some(w) = &self.weights else { return PolicyAction::default() };
        scratch.x.clear();
        scratch.x.extend_from_slice(features);
        self.x_norm.apply(&mut scratch.x);
        // f16 weights: the rollout step streams the whole ensemble every step.
        w.predict_f16(&scratch.x, &mut scratch.y, None, &mut scratch.mlp);
        self.y_norm.invert(&mut scratch.y);
        let y = scratch.y;
        let per_step = 1.0 / self.config.lookahead.max(1) as f64;
        PolicyAction {
            displacement: [0, 1, 2].map(|k| f64::from(y[k]) * per_step),
            rotation: [3, 4, 5].map(|k| f64::from(y[k]) * per_step),
            close_probability: 1.0 / (1.0 + (-f64::from(y[6])).exp()),
        }
    }

    /// The width of the features it acts on.
    pub fn inputs(&self) -> usize {
        self.x_norm.cols()
    }

    /// Saves the policy (weights through burn's recorder at `path`, the rest as
    /// `path.policy.json`).
    pub fn save(&self, path: &Path) -> Result<(), LearnError> {
        self.weights.as_ref().ok_or(LearnError::checkpoint(path, "the policy has no weights"))?.save(path)?;
        let json = serde_json::to_vec_pretty(self).map_err(|e| LearnError::checkpoint(path, e))?;
        let meta = path.with_extension("policy.json");
        l2d2_core::files::write_atomic(&meta, &json).map_err(|e| LearnError::checkpoint(&meta, e))
    }

    /// Loads a policy saved by [`Policy::save`].
    pub fn load(path: &Path) -> Result<Self, LearnError> {
        let meta = path.with_extension("policy.json");
        let text = l2d2_core::files::read_input(&meta).map_err(|e| LearnError::checkpoint(&meta, e))?;
        let mut p: Policy = serde_json::from_str(&text).map_err(|e| LearnError::checkpoint(&meta, e))?;
        let w = MlpWeights::load(path)?;
        let bad = |e: String| LearnError::checkpoint(&meta, e);
        if w.config.outputs != 7 {
            return Err(bad(format!("a policy has 7 outputs, the weights have {}", w.config.outputs)));
        }
        p.x_norm.check(w.config.inputs, "x_norm").map_err(bad)?;
        p.y_norm.check(7, "y_norm").map_err(bad)?;
        p.weights = Some(w);
        Ok(p)
    }
}
