//! The train button: a method trained on the folder's data in a background thread, saved to
//! `DIR/models/METHOD/`, and rolled out on new scenes with an animated GIF per seed, while the
//! page polls the status.

use std::path::PathBuf;
use std::sync::Arc;

use serde::Serialize;

use super::{AppState, lock};
use crate::model_folder::{self, AnimationSettings, RolloutRow, TrainStage};
use l2d2_teach::method::Method;

/// Where the train button's job is.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "state", rename_all = "kebab-case")]
pub enum TrainStatus {
    /// Nothing trained since the server started.
    Idle,
    /// Training or rolling out.
    Running {
        /// The method's label.
        method: String,
        /// `mapping`, `policy` or `rollout`.
        stage: String,
        /// Rollouts done.
        rolled_out: usize,
        /// Rollouts to do.
        rollouts: usize,
    },
    /// Finished.
    Done {
        /// The method's label.
        method: String,
        /// The model folder.
        model: PathBuf,
        /// Drawings it learned from.
        drawings: usize,
        /// Physical demonstrations it learned from.
        physical: usize,
        /// Mean success over the rollouts.
        success_mean: f64,
        /// Its standard error.
        success_sem: f64,
        /// Each rollout (the GIF of seed S is `/api/train/rollouts/S`).
        rollouts: Vec<RolloutRow>,
    },
    /// Training or rolling out failed.
    Failed {
        /// The method's label.
        method: String,
        /// The engine's message.
        error: String,
    },
}

impl TrainStatus {
    /// Whether a job is running.
    pub fn running(&self) -> bool {
        matches!(self, TrainStatus::Running { .. })
    }
}

/// Where the model of `method` and its rollouts go.
fn model_dir(state: &AppState, method: Method) -> PathBuf {
    state.folder.dir().join("models").join(method.label().to_ascii_lowercase())
}

/// Runs the job in a thread (the caller marked it running, so no second one starts).
pub(super) fn start(state: Arc<AppState>, method: Method) {
    let seeds = state.cfg.rollout_seeds.clone();
    let label = method.label().to_string();
    std::thread::spawn(move || {
        let set = |s: TrainStatus| *lock(&state.train) = s;
        let running = |stage: &str, rolled_out: usize| TrainStatus::Running {
            method: label.clone(),
            stage: stage.into(),
            rolled_out,
            rollouts: seeds.len(),
        };
        let out = model_dir(&state, method);
        let result = (|| {
            let model = model_folder::train(&state.bench, &state.folder, method, 0, &mut |stage| {
                set(running(if stage == TrainStage::Mapping { "mapping" } else { "policy" }, 0));
            })?;
            model.save(&out)?;
            set(running("rollout", 0));
            let animate = AnimationSettings::into_dir(&out.join("rollouts"));
            let mut n = 0;
            let rows = model_folder::roll_out(&state.bench, &model, &seeds, Some(&animate), &mut |_| {
                n += 1;
                set(running("rollout", n));
            })?;
            Ok::<_, model_folder::ModelError>((model, rows))
        })();
        match result {
            Ok((model, rows)) => {
                let success: Vec<f64> = rows.iter().map(|r| r.success).collect();
                set(TrainStatus::Done {
                    method: label.clone(),
                    model: out,
                    drawings: model.info.drawings,
                    physical: model.info.physical,
                    success_mean: l2d2_eval::stats::mean(&success),
                    success_sem: l2d2_eval::stats::sem(&success),
                    rollouts: rows,
                });
            }
            Err(e) => set(TrainStatus::Failed { method: label.clone(), error: e.to_string() }),
        }
    });
}
