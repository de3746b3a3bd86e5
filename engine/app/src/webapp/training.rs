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
        /// What to say about drawings whose reconstruction leaves the task undone (L2D2-A),
        /// if any.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        failing: Option<String>,
        /// Mean success over the rollouts.
        success_mean: f64,
        /// Its standard error.
        success_sem: f64,
        /// Each rollout (the GIF of seed S is `/api/train/rollouts/S`).
        rollouts: Vec<RolloutRow>,
        /// How this much data did in the measured data-efficiency sweep, and what more
        /// helped more there.
        #[serde(skip_serializing_if = "Option::is_none")]
        advice: Option<String>,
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

/// The file beside a model's rollout GIFs that keeps the last results of the Train button.
const RESULTS: &str = "rollouts/results.json";

/// What the Train tab lists of a model folder under `DIR/models/`: the method, and the last
/// results the Train button wrote there (none for a model trained elsewhere, or a results file
/// that cannot be read, with why).
#[derive(Debug, Clone, Serialize)]
pub struct ModelListing {
    /// The method's label.
    pub method: String,
    /// The model folder.
    pub model: PathBuf,
    /// The last Train button's results (a [`TrainStatus::Done`]).
    pub results: Option<serde_json::Value>,
    /// Why the results could not be read, when they could not.
    pub results_error: Option<String>,
}

/// The model folders of every method in `DIR/models/`, in the page's method order.
pub(super) fn list_models(state: &AppState) -> Vec<ModelListing> {
    Method::product_order()
        .filter_map(|method| {
            let dir = model_dir(state, method);
            if !dir.join("model.json").is_file() {
                return None;
            }
            // A folder may have been edited: read within the input cap, and as JSON only.
            let path = dir.join(RESULTS);
            // Results older than the model are another model's (`l2d2 train --out` replaced it).
            let modified = |p: &std::path::Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
            let stale = matches!((modified(&path), modified(&dir.join("model.json"))), (Some(r), Some(m)) if r < m);
            let (results, results_error) = if stale {
                (None, Some("trained again since its last results here (e.g. by l2d2 train)".to_string()))
            } else if path.is_file() {
                match l2d2_core::files::read_input(&path)
                    .map_err(|e| e.to_string())
                    .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).map_err(|e| e.to_string()))
                {
                    Ok(v) if v.get("state").and_then(|s| s.as_str()) == Some("done") => (Some(v), None),
                    Ok(_) => (None, Some(format!("{}: not a Train result", path.display()))),
                    Err(e) => (None, Some(format!("{}: {e}", path.display()))),
                }
            } else {
                (None, None)
            };
            Some(ModelListing { method: method.label().to_string(), model: dir, results, results_error })
        })
        .collect()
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
            let rows =
                model_folder::roll_out(&state.bench, &model, &seeds, Some(&animate), &mut |_| {}, &mut |_, _| {
                    n += 1;
                    set(running("rollout", n));
                })?;
            Ok::<_, model_folder::ModelError>((model, rows))
        })();
        match result {
            Ok((model, rows)) => {
                let success: Vec<f64> = rows.iter().map(|r| r.success).collect();
                let task = &state.folder.session().task;
                let kind = crate::advice::TaskKind::of_task(&state.bench, task);
                let advice = crate::advice::advise(task, kind, &label, model.info.drawings, model.info.physical);
                let done = TrainStatus::Done {
                    advice: advice.map(|x| x.text),
                    method: label.clone(),
                    model: out.clone(),
                    drawings: model.info.drawings,
                    physical: model.info.physical,
                    failing: crate::advice::failing_note(&model.info.failing_drawings),
                    success_mean: l2d2_eval::stats::mean(&success),
                    success_sem: l2d2_eval::stats::sem(&success),
                    rollouts: rows,
                };
                // Kept beside the GIFs, so the Train tab shows them after a restart.
                let kept = serde_json::to_vec_pretty(&done)
                    .map_err(|e| e.to_string())
                    .and_then(|b| l2d2_core::files::write_atomic(&out.join(RESULTS), &b).map_err(|e| e.to_string()));
                match kept {
                    Ok(()) => set(done),
                    Err(e) => set(TrainStatus::Failed {
                        method: label.clone(),
                        error: format!("trained and rolled out, but cannot write {}: {e}", out.join(RESULTS).display()),
                    }),
                }
            }
            Err(e) => set(TrainStatus::Failed { method: label.clone(), error: e.to_string() }),
        }
    });
}
