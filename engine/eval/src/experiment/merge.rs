//! A run's outcome from its jobs' outcomes: [`assemble`] after one run, [`merge`] of
//! shards' partial reports, and the mapping reports.

use serde::{Deserialize, Serialize};

use super::*;
use l2d2_core::camera::Camera;
use l2d2_core::scene::Scene;
use l2d2_learn::mapping::MappingConfig;
use l2d2_teach::error::EngineError;
use l2d2_workcell::perception::PerceptionMode;

/// Builds the experiment's outcome from its jobs' outcomes (all of them, in job order: from
/// one run, or merged from shards) and the mapping reports.
pub fn assemble(
    cfg: &ExperimentConfig,
    camera: String,
    done: Vec<JobOutcome>,
    mapping: Vec<CameraMapping>,
) -> ExperimentOutcome {
    let masters: Vec<u64> = (0..cfg.master_seeds.max(1) as u64).map(|k| cfg.seed.wrapping_add(k)).collect();
    let mut per: Vec<MethodResult> = Vec::new();
    // Per result: (master seed, its rollouts' success, teaching time) of every job.
    let mut by_seed: Vec<Vec<(u64, Vec<f64>, f64)>> = Vec::new();
    let mut perception_check = None;
    let mut image_check = Vec::new();
    for job in done {
        let JobOutcome { master, task, methods, train_seed, .. } = job;
        for j in methods {
            let mean_success = crate::stats::mean(&j.rollouts.iter().map(|o| o.success).collect::<Vec<_>>());
            if let Some(other) = j.other_perception {
                let (image, projected) = match cfg.perception {
                    PerceptionMode::Image { .. } => (mean_success, other),
                    PerceptionMode::Projected { .. } => (other, mean_success),
                };
                perception_check = Some((task.clone(), j.method.label().to_string(), image, projected));
            }
            if let Some(other) = &j.other_images {
                image_check.push(ImageCheckJob {
                    task: task.clone(),
                    master,
                    this: j.rollouts.iter().map(|o| o.success).collect(),
                    other: other.iter().map(|o| o.success).collect(),
                });
            }
            let slot = match per.iter().position(|m| m.task == task && m.method == j.method) {
                Some(i) => i,
                None => {
                    per.push(MethodResult {
                        task: task.clone(),
                        method: j.method.clone(),
                        rollouts: Vec::new(),
                        seeds: Vec::new(),
                        teaching_time_s: Vec::new(),
                        demonstrations: j.demonstrations,
                        diagnostics: Vec::new(),
                        baselines: Vec::new(),
                        user_times_s: Vec::new(),
                    });
                    by_seed.push(Vec::new());
                    per.len() - 1
                }
            };
            by_seed[slot].push((master, j.rollouts.iter().map(|o| o.success).collect(), j.teaching_time_s));
            let m = &mut per[slot];
            m.rollouts.extend(j.rollouts);
            m.teaching_time_s.push(j.teaching_time_s);
            m.diagnostics.extend(j.diagnostics);
            m.baselines.extend(j.baseline);
            if !j.user_times_s.is_empty() {
                m.user_times_s.push((master, train_seed, j.user_times_s));
            }
        }
    }
    for (m, jobs) in per.iter_mut().zip(&by_seed) {
        m.seeds = seed_results(&masters, jobs);
    }
    per.sort_by(|a, b| {
        (cfg.tasks.iter().position(|t| t == &a.task), &a.method)
            .cmp(&(cfg.tasks.iter().position(|t| t == &b.task), &b.method))
    });
    ExperimentOutcome { config: cfg.clone(), camera, results: per, mapping, perception_check, image_check, wall_s: 0.0 }
}

/// The partial report of one shard: its jobs' raw outcomes, merged by [`merge`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartialReport {
    /// Always `l2d2-partial-report`.
    pub format: String,
    /// Format version, [`PARTIAL_VERSION`].
    pub version: u32,
    /// The run's configuration (identical in every shard).
    pub config: ExperimentConfig,
    /// The drawing camera's name.
    pub camera: String,
    /// Which shard.
    pub shard: Shard,
    /// Its jobs' outcomes.
    pub jobs: Vec<JobOutcome>,
    /// The mapping reports (shard 0 only: they do not depend on the jobs).
    pub mapping: Option<Vec<CameraMapping>>,
}

/// The partial-report format version this build writes and reads.
pub const PARTIAL_VERSION: u32 = 1;

/// Why partial reports do not merge.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MergeError {
    /// No partial reports.
    #[error("no partial reports to merge")]
    Empty,
    /// Not a partial report of this version.
    #[error(
        "{source_name}: not an l2d2 partial report of version {PARTIAL_VERSION} (format '{format}', version {version})"
    )]
    Format {
        /// Which input.
        source_name: String,
        /// Its format field.
        format: String,
        /// Its version field.
        version: u32,
    },
    /// Shards of different runs.
    #[error("{source_name}: {what} differs from the first partial report's: these are shards of different runs")]
    Mismatch {
        /// Which input.
        source_name: String,
        /// What differs.
        what: &'static str,
    },
    /// A shard given twice.
    #[error("shard {index}/{count} is given twice ({first} and {second})")]
    Duplicate {
        /// The shard.
        index: usize,
        /// Of how many.
        count: usize,
        /// One input.
        first: String,
        /// The other.
        second: String,
    },
    /// Shards missing.
    #[error("shards missing: {missing} of {count} (have {have})")]
    Missing {
        /// Which, e.g. `1/4, 3/4`.
        missing: String,
        /// Of how many.
        count: usize,
        /// How many were given.
        have: usize,
    },
    /// A shard whose jobs are not the ones its index names.
    #[error("{source_name}: holds jobs [{got}]; shard {index}/{count} of this run has jobs [{expected}]")]
    Jobs {
        /// Which input.
        source_name: String,
        /// The jobs it holds.
        got: String,
        /// The jobs its shard has.
        expected: String,
        /// Its shard index.
        index: usize,
        /// Of how many.
        count: usize,
    },
}

/// Merges the partial reports of every shard of one run (`(name, report)` pairs, any order)
/// into the outcome the unsharded run gives.
pub fn merge(partials: Vec<(String, PartialReport)>) -> Result<ExperimentOutcome, MergeError> {
    let Some(first) = partials.first().map(|(_, p)| p.clone()) else { return Err(MergeError::Empty) };
    let count = first.shard.count;
    let mut seen: Vec<Option<String>> = vec![None; count];
    let all = jobs(&first.config);
    let mut done = Vec::with_capacity(all.len());
    let mut mapping = None;
    for (name, p) in partials {
        if p.format != "l2d2-partial-report" || p.version != PARTIAL_VERSION {
            return Err(MergeError::Format { source_name: name, format: p.format, version: p.version });
        }
        if p.config != first.config {
            return Err(MergeError::Mismatch { source_name: name, what: "the configuration" });
        }
        if p.camera != first.camera {
            return Err(MergeError::Mismatch { source_name: name, what: "the drawing camera" });
        }
        if p.shard.count != count || p.shard.index >= count {
            return Err(MergeError::Mismatch { source_name: name, what: "the shard count" });
        }
        if let Some(prev) = &seen[p.shard.index] {
            return Err(MergeError::Duplicate { index: p.shard.index, count, first: prev.clone(), second: name });
        }
        let expected: Vec<usize> = (0..all.len()).filter(|k| p.shard.has(*k)).collect();
        let got: Vec<usize> = p.jobs.iter().map(|j| j.index).collect();
        if got != expected {
            let list = |v: &[usize]| v.iter().map(usize::to_string).collect::<Vec<_>>().join(", ");
            return Err(MergeError::Jobs {
                source_name: name,
                got: list(&got),
                expected: list(&expected),
                index: p.shard.index,
                count,
            });
        }
        if p.shard.index == 0 {
            mapping = p.mapping.clone();
        }
        seen[p.shard.index] = Some(name);
        done.extend(p.jobs);
    }
    let missing: Vec<String> =
        seen.iter().enumerate().filter(|(_, s)| s.is_none()).map(|(i, _)| format!("{i}/{count}")).collect();
    if !missing.is_empty() {
        let have = count - missing.len();
        return Err(MergeError::Missing { missing: missing.join(", "), count, have });
    }
    done.sort_by_key(|j| j.index);
    Ok(assemble(&first.config, first.camera, done, mapping.unwrap_or_default()))
}

/// Per master seed (in `masters` order), the mean success over all its jobs' rollouts and
/// the mean teaching time over its jobs.
pub(super) fn seed_results(masters: &[u64], jobs: &[(u64, Vec<f64>, f64)]) -> Vec<SeedResult> {
    masters
        .iter()
        .filter_map(|&seed| {
            let mine: Vec<&(u64, Vec<f64>, f64)> = jobs.iter().filter(|j| j.0 == seed).collect();
            if mine.is_empty() {
                return None;
            }
            let success: Vec<f64> = mine.iter().flat_map(|j| j.1.iter().copied()).collect();
            let times: Vec<f64> = mine.iter().map(|j| j.2).collect();
            Some(SeedResult {
                seed,
                success_mean: crate::stats::mean(&success),
                teaching_time_s: crate::stats::mean(&times),
            })
        })
        .collect()
}

/// f_phi on the drawing camera, the PCA-optimal camera and the worst candidate that still sees
/// W: held-out error and the information loss left, next to the linear figure.
pub fn mapping_reports(
    scene: &Scene,
    name: &str,
    camera: &Camera,
    cfg: &MappingConfig,
    seed: u64,
) -> Result<Vec<CameraMapping>, EngineError> {
    let placement = scene.placement();
    let worst = placement
        .scores
        .iter()
        .enumerate()
        .filter(|(_, s)| s.sees_workspace)
        .max_by(|a, b| a.1.i_loss.total_cmp(&b.1.i_loss))
        .map(|(i, _)| scene.candidates[i].clone());
    let mut cams = vec![(format!("{name} (drawing camera)"), *camera), ("pca-optimal".to_string(), placement.optimal)];
    if let Some((n, c)) = worst {
        cams.push((format!("{n} (worst candidate)"), c));
    }
    cams.into_iter()
        .map(|(n, c)| {
            let net = train_mapping(scene, &c, cfg, seed).map_err(|e| EngineError::learning("the mapping", e))?;
            Ok(CameraMapping { camera: n, report: net.evaluate(&c, &scene.workspace, 5000, seed) })
        })
        .collect()
}
