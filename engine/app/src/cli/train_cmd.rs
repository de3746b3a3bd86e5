//! `l2d2 train` and `l2d2 rollout`: a method trained on a teaching folder's data, exactly as the
//! reproduction trains it, and its policy run in the simulator.

use std::path::{Path, PathBuf};

use super::plugin_args::PluginArgs;
use super::sim_cmd::parse_seeds;
use super::{CliError, CliResult, print_json};
use crate::model_folder::{self, AnimationSettings, ModelError, TrainStage, TrainedModel};
use clap::Args;
use l2d2_core::scene::Scene;
use l2d2_plugin::PluginKind;
use l2d2_teach::method::Method;
use l2d2_teach::teaching::TeachingFolder;
use l2d2_workcell::workbench::Workbench;

/// Arguments of `l2d2 train`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  l2d2 draw --task lift --data teach/lift -n 50\n  \
l2d2 teleop --task lift --data teach/lift -n 10 --simulated\n  \
l2d2 train --data teach/lift --out models/lift\n\n\
L2D2-A (the default): each drawn point where its pixel's ray meets the height the physical\n\
demonstrations show at that stage of the task, re-timed at their speed, objects on the table;\n\
drawings whose reconstruction leaves the task undone in the simulated workcell are named (and\n\
left out when 20 others pass); one policy on the drawings and the physical demonstrations\n\
together. L2D2 (the paper's):\n\
f_phi for the folder's camera, grounded on its physical demonstrations (Eq. 10), the drawings\n\
aggregated through it, theta' on them and theta'' fine-tuned on the physical data (Eq. 11).\n\
L2D2-D: the drawings alone. Teleop and Teleop-min: the physical data alone.")]
pub struct TrainArgs {
    /// Teaching folder (from `l2d2 draw`, `l2d2 teleop` or the web app).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Method: L2D2-A (the default), L2D2, L2D2-D, Teleop, Teleop-min or L2D2-S.
    #[arg(long, default_value = "L2D2-A")]
    method: String,
    /// Model folder to write (policy and f_phi checkpoints, model.json); replaced whole.
    #[arg(long, value_name = "MODEL_DIR")]
    out: PathBuf,
    /// Training seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print `{"method", "drawings", "physical", "out", "failing_drawings", "advice"}`
    /// (failing_drawings: `{"images", "left_out"}`, the drawings whose reconstruction leaves
    /// the task undone under L2D2-A and whether it left them out; advice: how this much data
    /// did in the measured data-efficiency sweep, and what more helped more there).
    #[arg(long)]
    json: bool,
}

/// Arguments of `l2d2 rollout`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  l2d2 rollout --model models/lift --seeds 1000..1020 --out rollouts/lift\n\n\
Each seed's scene is new to the policy unless the folder was taught on it. With --out, each\n\
rollout is written as an animated GIF (480 pixels wide, 10 frames per simulated second);\n\
--strip writes the first rollout as one PNG, --trace every frame as JSON lines.")]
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
    /// Folder for an animated GIF of each rollout (`rollout-SEED.gif`) and the success table
    /// (`success.json`).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print `{"success_mean", "success_sem", "rollouts": [{"seed", "success", "segments"}]}`.
    #[arg(long)]
    json: bool,
    /// Write what happened in every rollout to FILE, one JSON object a line (as `l2d2 expert
    /// --trace`): a "frame" every 50 ms ({"seed", "time", "tcp": {"position", "rpy"},
    /// "gripper_opening", "gripper_closed", "objects": [{"name", "position", "rpy", "held",
    /// "fill"}]}), then the rollout's "score" ({"seed", "success", "segments"}).
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
    /// Write a film strip of the first seed's rollout to PNG: 8 frames evenly spaced from the
    /// start to the end, as the drawing camera sees them, each 480 pixels wide and stamped
    /// with its simulated time (a picture any image viewer opens, unlike the GIFs).
    #[arg(long, value_name = "PNG")]
    strip: Option<PathBuf>,
}

impl From<ModelError> for CliError {
    fn from(e: ModelError) -> Self {
        CliError::domain(e)
    }
}

/// The session's scene with its drawing camera chosen as the session says. `origin` names the
/// folder file the scene path comes from: a folder may have been edited, so the path must at
/// least name a scene file (`.toml`), not any file whose first line an error would show.
fn workbench(scene: &str, camera: &str, origin: &Path, pa: &PluginArgs) -> Result<Workbench, CliError> {
    let mut s = if scene == "builtin" {
        Scene::builtin_default()
    } else {
        if Path::new(scene).extension().is_none_or(|e| e != "toml") {
            return Err(CliError::domain(format!(
                "{}: `scene`: \"{scene}\" is not a scene file (expected \"builtin\" or a path ending in .toml)",
                origin.display()
            )));
        }
        Scene::load(Path::new(scene)).map_err(CliError::domain)?
    };
    s.check_for_tasks()?;
    s.select_camera(camera)?;
    pa.workbench(s)
}

/// `l2d2 train`.
pub fn train(a: TrainArgs, pa: &PluginArgs) -> CliResult {
    let method = Method::from_name(&a.method).ok_or_else(|| {
        let known: Vec<&str> = Method::product_order().map(|m| m.label()).collect();
        CliError::usage(format!("--method: no method named '{}' (methods: {})", a.method, known.join(", ")))
    })?;
    if l2d2_core::files::nested(&a.out, &a.data) {
        return Err(CliError::usage(format!(
            "--out {} and --data {} overlap: the model folder is replaced whole, so it must lie outside \
             the teaching folder (e.g. --out models/{})",
            a.out.display(),
            a.data.display(),
            a.data.file_name().map_or("model".into(), |n| n.to_string_lossy())
        )));
    }
    let folder = TeachingFolder::open(&a.data)?;
    let session = folder.session().clone();
    let bench = workbench(&session.scene, &session.camera, &a.data.join("session.json"), pa)?;
    PluginArgs::require(bench.plugins(), PluginKind::Task, &session.task, "the folder's task")?;
    // Checked before the work: an unwritable --out fails now, not after minutes of training.
    let out = TrainedModel::begin_output(&a.out)?;
    let bar = super::progress(2, &format!("train {} on {}", method.label(), a.data.display()), a.json);
    let model = model_folder::train(&bench, &folder, method, a.seed, &mut |stage| {
        if stage == TrainStage::Policy {
            bar.inc(1);
        }
    })?;
    bar.finish_and_clear();
    model.save_into(out)?;
    let info = &model.info;
    let kind = crate::advice::TaskKind::of_task(&bench, &session.task);
    let advice = crate::advice::advise(&session.task, kind, &info.method, info.drawings, info.physical);
    if a.json {
        return print_json(&serde_json::json!({
            "method": info.method, "drawings": info.drawings, "physical": info.physical, "out": a.out,
            "failing_drawings": info.failing_drawings, "advice": advice.map(|x| x.text),
        }));
    }
    println!(
        "{} trained on {} drawing(s) and {} physical demonstration(s) of {}: {}",
        info.method,
        info.drawings,
        info.physical,
        session.task,
        a.out.display()
    );
    if let Some(note) = crate::advice::failing_note(&info.failing_drawings) {
        println!("{note}");
    }
    if let Some(x) = advice {
        println!("advice: {}", x.text);
    }
    Ok(())
}

/// `l2d2 rollout`.
pub fn rollout_cmd(a: RolloutArgs, pa: &PluginArgs) -> CliResult {
    let seeds = parse_seeds(&a.seeds)?;
    let model = TrainedModel::load(&a.model)?;
    let info = &model.info;
    if let Some(t) = a.task.as_ref().filter(|t| **t != info.task) {
        return Err(CliError::usage(format!("--task {t}: the model was trained for '{}'", info.task)));
    }
    let bench = workbench(&info.scene, &info.camera, &a.model.join("model.json"), pa)?;
    PluginArgs::require(bench.plugins(), PluginKind::Task, &info.task, "the model's task")?;
    let animate = a.out.as_deref().map(AnimationSettings::into_dir);
    let bar = super::progress(seeds.len() as u64, &format!("rollout {}", info.task), a.json);
    // Both callbacks see the strip and whether this is the first rollout.
    let strip = std::cell::RefCell::new(super::episode::StripRecorder::default());
    let first = std::cell::Cell::new(true);
    let (mut trace, mut strip_result): (String, CliResult) = (String::new(), Ok(()));
    let rows = model_folder::roll_out(
        &bench,
        &model,
        &seeds,
        animate.as_ref(),
        &mut |env| {
            if first.get() && a.strip.is_some() {
                strip.borrow_mut().record(env);
            }
        },
        &mut |row, env| {
            if first.get()
                && let Some(path) = &a.strip
            {
                strip_result = strip.borrow().write(bench.scene(), env, path);
            }
            first.set(false);
            if a.trace.is_some() {
                let segments: serde_json::Map<String, serde_json::Value> =
                    row.segments.iter().map(|s| (s.name.clone(), serde_json::json!(s.score))).collect();
                super::episode::trace_lines(
                    env,
                    row.seed,
                    row.success,
                    &serde_json::Value::Object(segments),
                    &mut trace,
                );
            }
            bar.inc(1)
        },
    )?;
    bar.finish_and_clear();
    strip_result?;
    if let Some(path) = &a.trace {
        super::episode::write_trace(path, &trace)?;
    }
    let success: Vec<f64> = rows.iter().map(|r| r.success).collect();
    let (mean, sem) = (l2d2_eval::stats::mean(&success), l2d2_eval::stats::sem(&success));
    let table = serde_json::json!({ "success_mean": mean, "success_sem": sem, "rollouts": rows });
    if let Some(out) = &a.out {
        let path = out.join("success.json");
        let bytes = serde_json::to_vec_pretty(&table).map_err(|e| CliError::domain(e.to_string()))?;
        l2d2_core::files::write_atomic(&path, &bytes)
            .map_err(|e| CliError::domain(format!("cannot write {}: {e}", path.display())))?;
    }
    if a.json {
        return print_json(&table);
    }
    println!("{} on {} ({} seeds): success {mean:.2} +- {sem:.2}", info.method, info.task, rows.len());
    for r in &rows {
        let segs: Vec<String> = r.segments.iter().map(|s| format!("{} {:.2}", s.name, s.score)).collect();
        println!("  seed {:>4}: {:.2}  ({})", r.seed, r.success, segs.join(", "));
    }
    if let Some(out) = &a.out {
        println!("animations (rollout-SEED.gif) and success.json in {}", out.display());
    }
    Ok(())
}
