//! The jobs of a run (master seed x task x training seed) on worker threads: each teaches,
//! trains every method and rolls the policies out ([`run`], [`run_jobs`], [`Shard`]).

use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use super::*;
use crate::baseline_method::BaselineReport;
use crate::rollout::{RolloutOutcome, rollout};
use l2d2_core::camera::Camera;
use l2d2_core::demo::ImageSize;
use l2d2_plugin::PluginError;
use l2d2_teach::error::EngineError;
use l2d2_teach::method::{Method, MethodId, ReconstructionDiagnostics, TeachingData};
use l2d2_workcell::perception::{Perception, PerceptionMode};
use l2d2_workcell::render::Renderer;
use l2d2_workcell::workbench::Workbench;

/// What one job produced for one method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobMethod {
    /// The method.
    pub method: MethodId,
    /// Its rollouts on the held-out configurations.
    pub rollouts: Vec<RolloutOutcome>,
    /// Modelled teaching time, s.
    pub teaching_time_s: f64,
    /// Demonstrations it learned from (drawings, physical).
    pub demonstrations: (usize, usize),
    /// For the drawing methods: what survived reconstruction.
    pub diagnostics: Option<ReconstructionDiagnostics>,
    /// Mean success of the same policy under the other perception mode (first job only).
    pub other_perception: Option<f64>,
    /// For L2D2 with [`ExperimentConfig::image_check`]: the rollouts of the policy taught from
    /// drawings on the other kind of image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other_images: Option<Vec<RolloutOutcome>>,
    /// For a baseline plugin: its fit and the demonstrations it recorded.
    #[serde(default)]
    pub baseline: Option<BaselineReport>,
    /// In a user study: each participant's teaching time with this method, s.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub user_times_s: Vec<f64>,
}

/// What one (master seed, task, training seed) job produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobOutcome {
    /// The job's place in [`jobs`].
    pub index: usize,
    /// Master seed.
    pub master: u64,
    /// Task.
    pub task: String,
    /// Training seed.
    pub train_seed: u64,
    /// Every method's outcome, in the configuration's method order.
    pub methods: Vec<JobMethod>,
}

/// One of `count` equal parts of a run's jobs (0-based `index`): job `k` belongs to shard
/// `k % count`, so every shard gets a share of every task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which part, 0-based.
    pub index: usize,
    /// How many parts.
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` (0 <= I < N <= 10000), as a scheduler's array index gives it.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || format!("--shard expects I/N with 0 <= I < N (e.g. 0/8), found '{text}'");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || count > 10_000 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// Whether job `k` is this shard's.
    pub fn has(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

/// Every job of a run, in a fixed order: (master seed, task, training seed).
pub fn jobs(cfg: &ExperimentConfig) -> Vec<(u64, String, u64)> {
    let masters = (0..cfg.master_seeds.max(1) as u64).map(|k| cfg.seed.wrapping_add(k));
    masters
        .flat_map(|m| cfg.tasks.iter().flat_map(move |t| (0..cfg.train_seeds as u64).map(move |s| (m, t.clone(), s))))
        .collect()
}

/// What every job of a run shares.
struct Shared<'a> {
    bench: &'a Workbench,
    camera: &'a Camera,
    cfg: &'a ExperimentConfig,
}

/// One (task, training seed) job: teach, train every method, evaluate.
fn run_job(
    sh: &Shared,
    task: &str,
    train_seed: u64,
    check_perception: bool,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<JobMethod>, EngineError> {
    let Shared { bench, camera, cfg } = *sh;
    let scene = bench.scene();
    let seed = cfg.job_seed(train_seed);
    let mapping =
        train_mapping(scene, camera, &cfg.mapping, seed).map_err(|e| EngineError::learning("the mapping", e))?;
    // A user study pools its participants' demonstrations per method; otherwise one teacher
    // gives every method its data.
    let study = match &cfg.study {
        Some(s) => Some((s, crate::user_study::teach(bench, task, cfg, s, train_seed)?)),
        None => None,
    };
    let shared_data = if study.is_none() { teach(bench, task, cfg, train_seed)? } else { TeachingData::default() };
    tick();
    let mut env = bench.env(task)?;
    let parts = TaskParts::of(&mut env, eval_seed(cfg.seed, 0))?;
    let settings = cfg.train_settings();
    let ctx = settings.context(bench, &parts, &mapping, *camera, seed, cfg.rollout.step_s);
    let image = ImageSize { width: f64::from(camera.intrinsics.width), height: f64::from(camera.intrinsics.height) };
    let mut segmenter = bench.segmenter(&cfg.segmenter)?;
    let renderer = Renderer::new(scene, *camera);
    let mut out = Vec::new();
    for (k, method) in cfg.methods.iter().enumerate() {
        let data = study.as_ref().map_or(&shared_data, |(_, s)| &s.methods[k].1);
        let (trained, baseline) = match method {
            MethodId::Builtin(m) => (ctx.train(*m, data)?, None),
            MethodId::Baseline(name) => {
                let (t, r) = crate::baseline_method::train_baseline(bench, &ctx, cfg, data, task, name, train_seed)?;
                if let Some(dir) = &cfg.trace_baselines {
                    let label = method.label().to_lowercase();
                    let path = dir.join(format!("{task}-{label}-master{}-seed{train_seed}.png", cfg.seed));
                    std::fs::create_dir_all(dir).map_err(|e| EngineError::write(dir, e))?;
                    crate::baseline_method::trace_chart(&path, method.label(), task, &r.traces)
                        .map_err(|e| EngineError::write(&path, e))?;
                    // The same paths for programs.
                    let json = path.with_extension("json");
                    let text = serde_json::to_string(&r.traces).map_err(|e| EngineError::write(&json, e))?;
                    l2d2_core::files::write_atomic(&json, text.as_bytes()).map_err(|e| EngineError::write(&json, e))?;
                }
                (t, Some(r))
            }
        };
        if let Some(dir) = &cfg.checkpoints {
            let stem = format!("{task}-{}-seed{train_seed}", method.label().to_lowercase());
            let write = |path: std::path::PathBuf, r: Result<(), String>| r.map_err(|e| EngineError::write(path, e));
            write(dir.clone(), std::fs::create_dir_all(dir).map_err(|e| e.to_string()))?;
            let policy = dir.join(format!("{stem}-policy.bpk"));
            write(policy.clone(), trained.policy.save(&policy).map_err(String::from))?;
            let mapping = dir.join(format!("{stem}-mapping.bpk"));
            write(mapping.clone(), trained.mapping.save(&mapping).map_err(String::from))?;
        }
        let mut evaluate =
            |trained: &l2d2_teach::method::Trained, mode: PerceptionMode| -> Result<Vec<RolloutOutcome>, PluginError> {
                (0..cfg.eval_configs)
                    .map(|i| {
                        let mut perception = Perception::new(
                            mode,
                            *camera,
                            Some(renderer.with_camera(*camera)),
                            Some(segmenter.as_mut()),
                            &parts.specs,
                            parts.tracked.clone(),
                            seed ^ (i as u64) << 8,
                        )
                        .with_positions(trained.objects.clone());
                        rollout(
                            &mut env,
                            eval_seed(cfg.seed, i),
                            &trained.policy,
                            &trained.mapping,
                            &mut perception,
                            image,
                            &cfg.rollout,
                        )
                    })
                    .collect()
            };
        let rollouts = evaluate(&trained, cfg.perception)?;
        // The same policy under the other perception mode, once.
        let other_perception = if check_perception && method.is(Method::L2d2) {
            let other = match cfg.perception {
                PerceptionMode::Image { .. } => PerceptionMode::Projected { noise_px: 1.5 },
                PerceptionMode::Projected { .. } => PerceptionMode::Image { width: 270, every_steps: 10 },
            };
            let r = evaluate(&trained, other)?;
            Some(crate::stats::mean(&r.iter().map(|o| o.success).collect::<Vec<_>>()))
        } else {
            None
        };
        // L2D2 again, from drawings on the other kind of image (the same scenes' seeds, the
        // same physical demonstrations: the teacher's streams do not depend on the images).
        let other_images = if cfg.image_check && study.is_none() && method.is(Method::L2d2) {
            let other_cfg =
                ExperimentConfig { images: cfg.images.other(), methods: vec![Method::L2d2.into()], ..cfg.clone() };
            let data = teach(bench, task, &other_cfg, train_seed)?;
            let other = ctx.train(Method::L2d2, &data)?;
            Some(evaluate(&other, cfg.perception)?)
        } else {
            None
        };
        let user_times_s = match &study {
            Some((config, s)) => {
                let (m, d, owners) = &s.methods[k];
                let sketch_times = baseline.as_ref().map_or(&[][..], |b| b.sketch_times_s.as_slice());
                crate::user_study::user_times(config, &s.participants, m, d, owners, sketch_times, ctx.time)
            }
            None => Vec::new(),
        };
        out.push(JobMethod {
            method: method.clone(),
            rollouts,
            // A user study's teaching time is per participant.
            teaching_time_s: if user_times_s.is_empty() {
                trained.teaching_time_s
            } else {
                crate::stats::mean(&user_times_s)
            },
            user_times_s,
            demonstrations: trained.demonstrations,
            diagnostics: trained.diagnostics,
            other_perception,
            other_images,
            baseline,
        });
        tick();
    }
    Ok(out)
}

/// Work units [`run`] reports through its `tick` callback.
pub fn ticks(cfg: &ExperimentConfig) -> u64 {
    (cfg.master_seeds.max(1) * cfg.tasks.len() * cfg.train_seeds * (1 + cfg.methods.len())) as u64
}

/// Runs the experiment; `tick` is called as work completes (see [`ticks`]).
pub fn run(
    bench: &Workbench,
    cfg: &ExperimentConfig,
    tick: &(dyn Fn() + Sync),
) -> Result<ExperimentOutcome, EngineError> {
    let started = std::time::Instant::now();
    let (camera, done) = run_jobs(bench, cfg, None, tick)?;
    let (_, cam) = bench.drawing_camera()?;
    let mapping = mapping_reports(bench.scene(), &camera, &cam, &cfg.mapping, cfg.seed)?;
    let mut outcome = assemble(cfg, camera, done, mapping);
    outcome.wall_s = started.elapsed().as_secs_f64();
    Ok(outcome)
}

/// Runs the jobs of `shard` (all of them with `None`) on `cfg.threads` workers; returns the
/// drawing camera's name and the jobs' outcomes in job order.
pub fn run_jobs(
    bench: &Workbench,
    cfg: &ExperimentConfig,
    shard: Option<Shard>,
    tick: &(dyn Fn() + Sync),
) -> Result<(String, Vec<JobOutcome>), EngineError> {
    let (camera_name, camera) = bench.drawing_camera()?;
    let all = jobs(cfg);
    // Each master seed is the whole experiment again under its own seed.
    let per_master: Vec<ExperimentConfig> = (0..cfg.master_seeds.max(1) as u64)
        .map(|k| ExperimentConfig { seed: cfg.seed.wrapping_add(k), master_seeds: 1, ..cfg.clone() })
        .collect();
    let mine: Vec<(usize, (u64, String, u64))> =
        all.into_iter().enumerate().filter(|(k, _)| shard.is_none_or(|s| s.has(*k))).collect();
    let queue = Mutex::new(mine.into_iter().rev().collect::<Vec<_>>());
    let results: Mutex<Vec<(usize, Result<JobOutcome, EngineError>)>> = Mutex::new(Vec::new());
    // One workbench (registry, sandbox host, host context) for all workers: components
    // compile once, and the host's memory cap for all plugin instances covers the whole run.
    std::thread::scope(|s| {
        for _ in 0..cfg.threads.max(1) {
            s.spawn(|| {
                loop {
                    let next = queue.lock().ok().and_then(|mut q| q.pop());
                    let Some((k, (master, task, train_seed))) = next else { break };
                    let check = cfg.perception_check && k == 0;
                    let Some(job_cfg) = per_master.iter().find(|c| c.seed == master) else { break };
                    let shared = Shared { bench, camera: &camera, cfg: job_cfg };
                    let r = run_job(&shared, &task, train_seed, check, tick).map(|methods| JobOutcome {
                        index: k,
                        master,
                        task: task.clone(),
                        train_seed,
                        methods,
                    });
                    if let Ok(mut all) = results.lock() {
                        all.push((k, r));
                    }
                }
            });
        }
    });
    let mut done = results.into_inner().map_err(|e| EngineError::Worker(e.to_string()))?;
    done.sort_by_key(|(k, _)| *k);
    let outcomes = done.into_iter().map(|(_, r)| r).collect::<Result<Vec<_>, _>>()?;
    Ok((camera_name.to_string(), outcomes))
}
