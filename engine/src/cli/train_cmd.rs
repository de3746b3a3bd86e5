//! `l2d2 train` and `l2d2 rollout`: a method trained on a teaching folder's data, exactly as the
//! reproduction trains it, and its policy run in the simulator.

use std::path::{Path, PathBuf};

use clap::Args;
use serde::{Deserialize, Serialize};

use super::plugin_args::PluginArgs;
use super::sim_cmd::parse_seeds;
use super::{CliError, CliResult, print_json};
use crate::demo::ImageSize;
use crate::eval::experiment::{ExperimentConfig, TaskParts, train_mapping};
use crate::eval::rollout::rollout;
use crate::learn::mapping::MappingNet;
use crate::learn::policy::Policy;
use crate::method::Method;
use crate::perception::Perception;
use crate::plugin::PluginKind;
use crate::render::Renderer;
use crate::scene::Scene;
use crate::teaching::TeachingFolder;
use crate::workbench::Workbench;

/// The format name of `model.json`.
const MODEL_FORMAT: &str = "l2d2-model";
/// Its version.
const MODEL_VERSION: u32 = 1;

/// Arguments of `l2d2 train`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  l2d2 draw --task lift --data teach/lift -n 50\n  \
l2d2 teleop --task lift --data teach/lift -n 10 --simulated\n  \
l2d2 train --data teach/lift --method l2d2 --out models/lift\n\n\
L2D2: f_phi for the folder's camera, grounded on its physical demonstrations (Eq. 10), the\n\
drawings aggregated through it, theta' on them and theta'' fine-tuned on the physical data\n\
(Eq. 11). L2D2-D: the drawings alone. Teleop and Teleop-min: the physical data alone.")]
pub struct TrainArgs {
    /// Teaching folder (from `l2d2 draw`, `l2d2 teleop` or the web app).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Method: L2D2, L2D2-D, Teleop, Teleop-min or L2D2-S.
    #[arg(long)]
    method: String,
    /// Model folder to write (policy and f_phi checkpoints, model.json); replaced whole.
    #[arg(long, value_name = "MODEL_DIR")]
    out: PathBuf,
    /// Training seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print `{"method", "drawings", "physical", "out"}`.
    #[arg(long)]
    json: bool,
}

/// Arguments of `l2d2 rollout`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  l2d2 rollout --model models/lift --seeds 1000..1020 --json")]
pub struct RolloutArgs {
    /// Model folder written by `l2d2 train`.
    #[arg(long, value_name = "MODEL_DIR")]
    model: PathBuf,
    /// The task (default: the one the model was trained for; another is refused).
    #[arg(long)]
    task: Option<String>,
    /// Scene seeds to roll out: `1000..1010`, `3`, or `1,4,9`. Use seeds the folder was not
    /// taught on (`draw` and `teleop` use SEED..SEED+N, from 0 by default) to measure how the
    /// policy generalises.
    #[arg(long, default_value = "1000..1010")]
    seeds: String,
    /// Print `{"success_mean", "success_sem", "rollouts": [{"seed", "success", "segments"}]}`.
    #[arg(long)]
    json: bool,
}

/// What a model folder was trained for (`model.json`).
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    version: u32,
    task: String,
    method: String,
    scene: String,
    camera: String,
    seed: u64,
    drawings: usize,
    physical: usize,
    teaching_time_s: f64,
}

/// The session's scene with its drawing camera chosen as the session says.
fn workbench(scene: &str, camera: &str, pa: &PluginArgs) -> Result<Workbench, CliError> {
    let mut s = if scene == "builtin" {
        Scene::builtin_default()
    } else {
        Scene::load(Path::new(scene)).map_err(CliError::domain)?
    };
    s.check_for_tasks()?;
    s.select_camera(camera)?;
    pa.workbench(s)
}

/// `l2d2 train`.
pub fn train(a: TrainArgs, pa: &PluginArgs) -> CliResult {
    let method = Method::from_name(&a.method).ok_or_else(|| {
        let known: Vec<&str> = Method::ALL.iter().map(|m| m.label()).collect();
        CliError::usage(format!("--method: no method named '{}' (methods: {})", a.method, known.join(", ")))
    })?;
    let folder = TeachingFolder::open(&a.data)?;
    let session = folder.session().clone();
    let bench = workbench(&session.scene, &session.camera, pa)?;
    PluginArgs::require(bench.plugins(), PluginKind::Task, &session.task, "the folder's task")?;
    let (_, camera) = bench.drawing_camera()?;
    let data = folder.teaching_data()?;
    let (drawings, physical) = (data.drawings.len(), data.physical.len());
    let needs_drawings = method.uses_drawings();
    let needs_physical = method != Method::L2d2Drawings;
    if (needs_drawings && drawings == 0) || (needs_physical && physical == 0) {
        let need = match (needs_drawings, needs_physical) {
            (true, true) => "drawings and physical demonstrations",
            (true, false) => "drawings",
            _ => "physical demonstrations",
        };
        return Err(CliError::domain(format!(
            "{}: {} learns from {need}; the folder has {drawings} drawing(s) and {physical} physical demonstration(s) (add them with `l2d2 draw` / `l2d2 teleop`)",
            a.data.display(),
            method.label()
        )));
    }
    let cfg = ExperimentConfig::short_horizon();
    let mut env = bench.env(&session.task).map_err(CliError::domain)?;
    let parts = TaskParts::of(&mut env, 0).map_err(CliError::domain)?;
    let bar = super::progress(2, &format!("train {} on {}", method.label(), a.data.display()), a.json);
    let mapping = train_mapping(bench.scene(), &camera, &cfg.mapping, a.seed).map_err(CliError::domain)?;
    bar.inc(1);
    let trained =
        cfg.context(&bench, &parts, &mapping, camera, a.seed).train(method, &data).map_err(CliError::domain)?;
    bar.finish_and_clear();
    let set = crate::files::OutputFolder::begin(&a.out).map_err(|e| CliError::domain(format!("--out: {e}")))?;
    let write = |r: Result<(), crate::learn::LearnError>| r.map_err(CliError::domain);
    write(trained.policy.save(&set.path().join("policy.bpk")))?;
    write(trained.mapping.save(&set.path().join("mapping.bpk")))?;
    let model = ModelFile {
        format: MODEL_FORMAT.into(),
        version: MODEL_VERSION,
        task: session.task.clone(),
        method: method.label().into(),
        scene: session.scene.clone(),
        camera: session.camera.clone(),
        seed: a.seed,
        drawings: trained.demonstrations.0,
        physical: trained.demonstrations.1,
        teaching_time_s: trained.teaching_time_s,
    };
    let json = serde_json::to_vec_pretty(&model).map_err(|e| CliError::domain(e.to_string()))?;
    crate::files::write_atomic(&set.path().join("model.json"), &json)
        .and_then(|()| set.commit())
        .map_err(|e| CliError::domain(format!("writing {}: {e}", a.out.display())))?;
    if a.json {
        return print_json(&serde_json::json!({
            "method": method.label(), "drawings": model.drawings, "physical": model.physical, "out": a.out,
        }));
    }
    println!(
        "{} trained on {} drawing(s) and {} physical demonstration(s) of {}: {}",
        method.label(),
        model.drawings,
        model.physical,
        session.task,
        a.out.display()
    );
    Ok(())
}

#[derive(Serialize)]
struct RolloutRow {
    seed: u64,
    success: f64,
    segments: Vec<crate::world::SegmentScore>,
}

/// `l2d2 rollout`.
pub fn rollout_cmd(a: RolloutArgs, pa: &PluginArgs) -> CliResult {
    let seeds = parse_seeds(&a.seeds)?;
    let path = a.model.join("model.json");
    let text = crate::files::read_input(&path).map_err(|e| CliError::domain(format!("{}: {e}", path.display())))?;
    let model: ModelFile =
        serde_json::from_str(&text).map_err(|e| CliError::domain(format!("{}: {e}", path.display())))?;
    if model.format != MODEL_FORMAT || model.version != MODEL_VERSION {
        return Err(CliError::domain(format!(
            "{}: expected {MODEL_FORMAT} version {MODEL_VERSION}, found {} version {}",
            path.display(),
            model.format,
            model.version
        )));
    }
    if let Some(t) = a.task.as_ref().filter(|t| **t != model.task) {
        return Err(CliError::usage(format!("--task {t}: the model was trained for '{}'", model.task)));
    }
    let policy = Policy::load(&a.model.join("policy.bpk")).map_err(CliError::domain)?;
    let mapping = MappingNet::load(&a.model.join("mapping.bpk")).map_err(CliError::domain)?;
    let bench = workbench(&model.scene, &model.camera, pa)?;
    PluginArgs::require(bench.plugins(), PluginKind::Task, &model.task, "the model's task")?;
    let (_, camera) = bench.drawing_camera()?;
    let cfg = ExperimentConfig::short_horizon();
    let mut env = bench.env(&model.task).map_err(CliError::domain)?;
    let parts = TaskParts::of(&mut env, 0).map_err(CliError::domain)?;
    let renderer = Renderer::new(bench.scene(), camera);
    let mut segmenter = bench.segmenter(&cfg.segmenter).map_err(CliError::domain)?;
    let image = ImageSize { width: f64::from(camera.intrinsics.width), height: f64::from(camera.intrinsics.height) };
    let bar = super::progress(seeds.len() as u64, &format!("rollout {}", model.task), a.json);
    let mut rows = Vec::with_capacity(seeds.len());
    for &seed in &seeds {
        let mut perception = Perception::new(
            cfg.perception,
            camera,
            Some(renderer.with_camera(camera)),
            Some(segmenter.as_mut()),
            &parts.specs,
            parts.tracked.clone(),
            seed,
        );
        let o = rollout(&mut env, seed, &policy, &mapping, &mut perception, image, &cfg.rollout)
            .map_err(CliError::domain)?;
        rows.push(RolloutRow { seed, success: o.success, segments: o.segments });
        bar.inc(1);
    }
    bar.finish_and_clear();
    let success: Vec<f64> = rows.iter().map(|r| r.success).collect();
    let (mean, sem) = (crate::eval::stats::mean(&success), crate::eval::stats::sem(&success));
    if a.json {
        return print_json(&serde_json::json!({ "success_mean": mean, "success_sem": sem, "rollouts": rows }));
    }
    println!("{} on {} ({} seeds): success {mean:.2} +- {sem:.2}", model.method, model.task, rows.len());
    for r in &rows {
        let segs: Vec<String> = r.segments.iter().map(|s| format!("{} {:.2}", s.name, s.score)).collect();
        println!("  seed {:>4}: {:.2}  ({})", r.seed, r.success, segs.join(", "));
    }
    Ok(())
}
