//! The short-horizon experiment (paper Section 5.1): Lift and Push, taught by L2D2, L2D2-D,
//! Teleop and Teleop-min with the same demonstration budget, each policy evaluated on the same
//! held-out configurations over several training seeds.
//!
//! [`config`] defines a run, [`teaching`] makes a job's data (through `l2d2_teach::scenes`),
//! [`jobs`] runs the jobs, [`merge`] turns their outcomes (one run's or shards') into the
//! [`ExperimentOutcome`] the reports read.

pub mod config;
pub mod jobs;
pub mod merge;
pub mod teaching;

pub use config::*;
pub use jobs::*;
pub use merge::*;
pub use teaching::*;

use crate::baseline_method::BaselineReport;
use crate::rollout::RolloutOutcome;
use l2d2_learn::mapping::MappingReport;
use l2d2_teach::method::{MethodId, ReconstructionDiagnostics};
pub use l2d2_teach::training::{TaskParts, eval_seed, train_mapping};
use serde::{Deserialize, Serialize};

/// One master seed's figures for one method on one task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedResult {
    /// The master seed.
    pub seed: u64,
    /// Mean success over its training seeds and held-out configurations.
    pub success_mean: f64,
    /// Mean modelled teaching time over its training seeds, s.
    pub teaching_time_s: f64,
}

/// The outcome of one method on one task (all training seeds).
#[derive(Debug, Clone, Serialize)]
pub struct MethodResult {
    /// Task.
    pub task: String,
    /// Method.
    pub method: MethodId,
    /// Every rollout (master seeds x training seeds x held-out configurations).
    pub rollouts: Vec<RolloutOutcome>,
    /// Per master seed, in seed order.
    pub seeds: Vec<SeedResult>,
    /// Teaching time per training seed, s.
    pub teaching_time_s: Vec<f64>,
    /// Demonstrations used (drawings, physical).
    pub demonstrations: (usize, usize),
    /// Per training seed, for the drawing methods: how much of the drawings survived
    /// reconstruction.
    pub diagnostics: Vec<ReconstructionDiagnostics>,
    /// Per training seed, for a baseline plugin: its fit and recorded demonstrations.
    pub baselines: Vec<BaselineReport>,
    /// In a user study, per (master seed, training seed): each participant's teaching time.
    pub user_times_s: Vec<(u64, u64, Vec<f64>)>,
}

/// f_phi's quality for one camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraMapping {
    /// Which camera.
    pub camera: String,
    /// Its report.
    pub report: MappingReport,
}

/// Everything the experiment produced.
#[derive(Debug, Clone, Serialize)]
pub struct ExperimentOutcome {
    /// The configuration.
    pub config: ExperimentConfig,
    /// The drawing camera's name.
    pub camera: String,
    /// Per task and method.
    pub results: Vec<MethodResult>,
    /// f_phi on the drawing camera, the PCA-optimal camera and a poor candidate.
    pub mapping: Vec<CameraMapping>,
    /// The image path against the projected mode for the same L2D2 policy (task, method,
    /// success with the image path, success with projected perception).
    pub perception_check: Option<(String, String, f64, f64)>,
    /// With [`ExperimentConfig::image_check`], per job: L2D2 taught on this run's images and
    /// on the other kind.
    pub image_check: Vec<ImageCheckJob>,
    /// Wall-clock seconds.
    pub wall_s: f64,
}

/// One job's L2D2 taught on both kinds of image.
#[derive(Debug, Clone, Serialize)]
pub struct ImageCheckJob {
    /// Task.
    pub task: String,
    /// Master seed.
    pub master: u64,
    /// Success of each rollout of the policy taught on the run's images.
    pub this: Vec<f64>,
    /// The same for the policy taught on the other kind.
    pub other: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn master_seeds_draw_their_own_held_out_configurations() {
        assert_eq!(eval_seed(0, 3), 9_000_003, "master seed 0 keeps the single-seed protocol");
        let mut all = std::collections::HashSet::new();
        for m in 0..50 {
            for i in 0..100 {
                assert!(all.insert(eval_seed(m, i)), "master {m} configuration {i} repeats another's");
            }
        }
    }

    #[test]
    fn seed_results_average_each_master_seed_over_its_jobs() {
        let jobs = vec![(4, vec![1.0, 0.0], 100.0), (3, vec![1.0], 50.0), (4, vec![1.0, 1.0], 300.0)];
        let r = merge::seed_results(&[3, 4, 9], &jobs);
        assert_eq!(r.len(), 2, "seed 9 ran nothing");
        assert_eq!((r[0].seed, r[0].success_mean, r[0].teaching_time_s), (3, 1.0, 50.0));
        assert_eq!((r[1].seed, r[1].success_mean, r[1].teaching_time_s), (4, 0.75, 200.0));
    }

    #[test]
    fn a_seeded_experiment_repeats_exactly() {
        let s = l2d2_core::scene::Scene::builtin_default();
        let mut cfg = crate::ExperimentConfig::quick();
        cfg.tasks = vec!["lift".into()];
        cfg.train_seeds = 1;
        cfg.drawings = 4;
        cfg.physical_few = 2;
        cfg.physical_all = 3;
        cfg.eval_configs = 2;
        cfg.mapping.steps = 60;
        cfg.policy.steps = 60;
        cfg.threads = 1;
        // S2S's fit costs a minute a run; its determinism is checked end to end
        // (`a_seeded_quick_reproduction_is_deterministic_and_writes_its_report`).
        cfg.methods.retain(|m| m != &l2d2_teach::method::MethodId::Baseline("s2s".into()));
        let run = || {
            let bench = l2d2_workcell::workbench::Workbench::new(
                s.clone(),
                l2d2_plugin::Plugins::new(&l2d2_plugin::PluginsOptions::default()).unwrap(),
            );
            crate::run(&bench, &cfg, &|| {}).unwrap()
        };
        let (x, y) = (run(), run());
        let flat = |o: &crate::ExperimentOutcome| {
            o.results
                .iter()
                .flat_map(|r| {
                    r.rollouts.iter().map(|x| x.success.to_bits()).chain(r.teaching_time_s.iter().map(|t| t.to_bits()))
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(x.results.len(), 5, "all five methods ran, RT-Traj included");
        assert_eq!(flat(&x), flat(&y));
        let mx: Vec<u64> = x.mapping.iter().map(|m| m.report.mean_error_mm.to_bits()).collect();
        let my: Vec<u64> = y.mapping.iter().map(|m| m.report.mean_error_mm.to_bits()).collect();
        assert_eq!(mx, my);
    }
}
