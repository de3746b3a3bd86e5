//! Evaluation: policy rollouts in the simulator, the paper's experiments, statistics and the
//! reports (JSON, Markdown, PNG charts).

pub mod baseline_method;
pub mod data_efficiency;
pub mod experiment;
pub mod plot;
pub mod report;
pub mod rollout;
pub mod stats;
pub mod user_study;

pub use experiment::{ExperimentConfig, ExperimentOutcome, run};
pub use rollout::{RolloutConfig, RolloutOutcome, rollout};
