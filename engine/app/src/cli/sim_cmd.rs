//! `l2d2 tasks`, `l2d2 render` and `l2d2 expert`: the tasks the engine sees, a scene's image as
//! a person would see it, and the expert plans run in the simulator.

use std::path::PathBuf;

use clap::Args;
use nalgebra::Point3;
use serde::Serialize;

use super::args::check_within;
use super::episode::{StripRecorder, trace_lines, write_trace};
use super::plugin_args::PluginArgs;
use super::{CliError, CliResult, print_json};
use l2d2_core::scene::Scene;
use l2d2_core::world::{GripperAction, ObjectSpec};
use l2d2_plugin::PluginKind;
use l2d2_workcell::render::{Pose3d, Renderer, overlay};
use l2d2_workcell::sim::expert::{FollowerGains, KeyframeFollower, run_expert_env_observed};

/// Parses seeds: `N`, `A..B` (B excluded), `A..=B` or `a,b,c`.
pub fn parse_seeds(text: &str) -> Result<Vec<u64>, CliError> {
    let bad = || CliError::usage(format!("--seeds: expected N, A..B, A..=B or a,b,c; found '{text}'"));
    let num = |s: &str| s.trim().parse::<u64>().map_err(|_| bad());
    const MAX: u64 = 100_000;
    // u128: the count of 0..=u64::MAX does not fit a u64.
    let too_many = |n: u128| CliError::usage(format!("--seeds: '{text}' gives {n} seeds; expected 1 to {MAX}"));
    let seeds: Vec<u64> = if let Some((a, b)) = text.split_once("..=") {
        let (a, b) = (num(a)?, num(b)?);
        if b < a || b - a >= MAX {
            return Err(too_many(if b < a { 0 } else { u128::from(b - a) + 1 }));
        }
        (a..=b).collect()
    } else if let Some((a, b)) = text.split_once("..") {
        let (a, b) = (num(a)?, num(b)?);
        if b.saturating_sub(a) > MAX {
            return Err(too_many(u128::from(b - a)));
        }
        (a..b).collect()
    } else {
        text.split(',').map(num).collect::<Result<_, _>>()?
    };
    if seeds.is_empty() || seeds.len() as u64 > MAX {
        return Err(too_many(seeds.len() as u128));
    }
    Ok(seeds)
}

/// Arguments of `l2d2 tasks`.
#[derive(Debug, Args)]
pub struct TasksArgs {
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct TaskRow {
    name: String,
    description: String,
    prompts: Vec<String>,
    objects: Vec<ObjectSpec>,
    dynamics: Vec<String>,
    segments: Vec<(String, f64)>,
    horizon_s: f64,
    source: String,
}

pub fn tasks(a: TasksArgs, pa: &PluginArgs) -> CliResult {
    let bench = pa.workbench(Scene::builtin_default())?;
    let mut rows = Vec::new();
    for entry in bench.plugins().registry.entries().iter().filter(|e| e.manifest.kind == PluginKind::Task) {
        let task = bench.task(&entry.manifest.name).map_err(CliError::domain)?;
        let i = task.info().clone();
        rows.push(TaskRow {
            name: i.name,
            description: i.description,
            prompts: i.objects.iter().map(|o| o.prompt.clone()).collect(),
            objects: i.objects,
            dynamics: i.dynamics,
            segments: i.segments,
            horizon_s: i.horizon_s,
            source: entry.origin(),
        });
    }
    if a.json {
        return print_json(&rows);
    }
    for r in &rows {
        println!("{:<11} {}", r.name, r.description);
        println!("{:<11} objects: {}; rules: {}", "", r.prompts.join(", "), r.dynamics.join(", "));
    }
    Ok(())
}

/// Arguments of `l2d2 render`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  l2d2 render --task lift --seed 3 -o lift.png --overlay-expert")]
pub struct RenderArgs {
    /// Scene file (default: the built-in UR10 workcell).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Task whose objects to place.
    #[arg(long)]
    task: String,
    /// Scene seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output PNG.
    #[arg(short, long, value_name = "PNG")]
    output: PathBuf,
    /// Camera: a candidate name, its index, or pca-optimal (default: the drawing camera).
    #[arg(long, value_name = "NAME_OR_INDEX")]
    camera: Option<String>,
    /// Draw the path the expert plan takes, with keyframes and gripper events.
    #[arg(long)]
    overlay_expert: bool,
    /// Draw the working region W.
    #[arg(long)]
    overlay_region: bool,
    /// Render at this width instead (height follows the aspect ratio), e.g. for perception.
    #[arg(long, value_name = "PIXELS")]
    width: Option<u32>,
    /// Make the image photo-like (lighting, colour cast, blur, sensor noise, JPEG artefacts),
    /// drawn from this seed; for testing segmenters away from flat colours.
    #[arg(long, value_name = "SEED")]
    photo: Option<u64>,
}

pub fn render(a: RenderArgs, pa: &PluginArgs) -> CliResult {
    let scene = Scene::load_or_default(a.scene.as_deref()).map_err(CliError::domain)?;
    scene.check_for_tasks()?;
    let bench = pa.workbench(scene)?;
    let scene = bench.scene();
    PluginArgs::require(bench.plugins(), l2d2_plugin::PluginKind::Task, &a.task, "--task")?;
    let (_, mut camera) = scene.camera_by_name_or_index(a.camera.as_deref())?;
    if let Some(w) = a.width {
        check_within("--width", w, 16..=8192)?;
        camera = camera.with_width(w);
    }
    let mut env = bench.env(&a.task).map_err(CliError::domain)?;
    let obs = env.reset(a.seed).map_err(CliError::domain)?;
    let specs = env.info().objects.clone();
    let renderer = Renderer::new(scene, camera);
    let mut canvas = renderer.render(&Pose3d {
        q: &obs.q,
        gripper_opening: obs.robot.gripper_opening,
        specs: &specs,
        objects: &obs.objects,
    });
    if a.overlay_region {
        overlay::region(&mut canvas, &camera, &scene.workspace);
    }
    if a.overlay_expert {
        let cell = *env.sim.workcell();
        let plan = env.task.expert_plan(&cell, &obs.robot, &obs.objects).map_err(CliError::domain)?;
        let start = GripperAction::holding(obs.robot.gripper_closed);
        let mut follower = KeyframeFollower::new(plan.clone(), start, FollowerGains::default());
        let mut path: Vec<Point3<f64>> = vec![Point3::from(obs.robot.tcp.translation.vector)];
        let mut events: Vec<(Point3<f64>, GripperAction)> = Vec::new();
        let mut last = start;
        for _ in 0..env.horizon_steps() {
            if follower.done() {
                break;
            }
            let tcp = env.sim.robot_state().tcp;
            let act = follower.action(&tcp);
            if act.gripper != last {
                events.push((Point3::from(tcp.translation.vector), act.gripper));
                last = act.gripper;
            }
            env.advance(&act).map_err(CliError::domain)?;
            path.push(Point3::from(env.sim.robot_state().tcp.translation.vector));
        }
        overlay::path_3d(&mut canvas, &camera, &path, overlay::PATH, 4.0);
        for k in &plan {
            if let Some(p) = camera.project(&Point3::from(k.tcp.translation.vector)).pixel() {
                overlay::marker(&mut canvas, &camera, &p, overlay::KEYFRAME, 5.0);
            }
        }
        for (p, g) in &events {
            if let Some(px) = camera.project(p).pixel() {
                let c = if *g == GripperAction::Close { overlay::CLOSE } else { overlay::OPEN };
                overlay::marker(&mut canvas, &camera, &px, c, 8.0);
            }
        }
    }
    let written = match a.photo {
        Some(seed) => l2d2_core::files::write_png_rgba(
            &a.output,
            &l2d2_workcell::render::photo::PhotoStyle::sample(seed).apply(&canvas.to_rgba(), seed),
        ),
        None => l2d2_core::files::write_png_rgb(&a.output, canvas.width, canvas.height, &canvas.rgb_bytes()),
    };
    written.map_err(|e| CliError::domain(format!("writing {}: {e}", a.output.display())))?;
    let note = format!(
        "wrote {} ({} x {}, task {}, seed {})",
        a.output.display(),
        canvas.width,
        canvas.height,
        a.task,
        a.seed
    );
    // Written to stdout (`-`, /dev/stdout) or a device, the image may be on stdout itself.
    let streamed = matches!(
        l2d2_core::files::output_target(&a.output),
        Ok(l2d2_core::files::OutputTarget::Stdout | l2d2_core::files::OutputTarget::Stream(_))
    );
    if streamed {
        eprintln!("{note}")
    } else {
        println!("{note}")
    }
    Ok(())
}

/// Arguments of `l2d2 expert`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  l2d2 expert --task push --seeds 0..20 --json")]
pub struct ExpertArgs {
    /// Scene file (default: the built-in UR10 workcell).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Task.
    #[arg(long)]
    task: String,
    /// Seeds: N, A..B (B excluded), A..=B or a,b,c.
    #[arg(long, default_value = "0..20")]
    seeds: String,
    /// Print JSON: {"task", "runs": [{"seed", "success", "segments", "duration_s", "problems"}],
    /// "success_mean"}. Keyframes the arm cannot follow (out of reach, no inverse-kinematics
    /// solution, not reached) or that lie outside W are named in "problems"; the first kind
    /// exits 1.
    #[arg(long)]
    json: bool,
    /// Write what happened in every episode to FILE, one JSON object a line: a "frame" every
    /// 50 ms ({"seed", "time", "tcp": {"position", "rpy"}, "gripper_opening",
    /// "gripper_closed", "objects": [{"name", "position", "rpy", "held", "fill"}]}), then the
    /// episode's "score" ({"seed", "success", "segments"}).
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
    /// Write a film strip of the first seed's episode to PNG: 8 frames evenly spaced from
    /// the start to the end (left to right, then the second row), as the drawing camera sees
    /// them, each 480 pixels wide and stamped with its simulated time.
    #[arg(long, value_name = "PNG")]
    strip: Option<PathBuf>,
}

#[derive(Serialize)]
struct ExpertRun {
    seed: u64,
    success: f64,
    segments: serde_json::Map<String, serde_json::Value>,
    duration_s: f64,
    /// Keyframes of the plan the arm cannot follow or that lie outside W, each with its
    /// index, pose and why.
    problems: Vec<String>,
    /// The first of them the arm cannot follow at all (the reason `expert` exits 1).
    #[serde(skip)]
    first_fatal: Option<String>,
}

#[derive(Serialize)]
struct ExpertReport {
    task: String,
    runs: Vec<ExpertRun>,
    success_mean: f64,
}

pub fn expert(a: ExpertArgs, pa: &PluginArgs) -> CliResult {
    let seeds = parse_seeds(&a.seeds)?;
    let scene = Scene::load_or_default(a.scene.as_deref()).map_err(CliError::domain)?;
    scene.check_for_tasks()?;
    let bench = pa.workbench(scene)?;
    let scene = bench.scene();
    PluginArgs::require(bench.plugins(), l2d2_plugin::PluginKind::Task, &a.task, "--task")?;
    let mut env = bench.env(&a.task).map_err(CliError::domain)?;
    let bar = super::progress(seeds.len() as u64, &format!("expert {}", a.task), a.json);
    let mut runs = Vec::new();
    let mut trace = String::new();
    let mut strip = StripRecorder::default();
    for (k, &seed) in seeds.iter().enumerate() {
        let record = a.strip.is_some() && k == 0;
        let o = run_expert_env_observed(&mut env, seed, &mut |env| {
            if record {
                strip.record(env);
            }
        })
        .map_err(CliError::domain)?;
        let mut segments = serde_json::Map::new();
        for s in &o.scores {
            segments.insert(s.name.clone(), serde_json::json!(s.score));
        }
        let run = ExpertRun {
            seed,
            success: l2d2_core::world::success(&o.scores),
            segments,
            duration_s: o.duration_s,
            problems: o.problems.iter().map(|p| p.to_string()).collect(),
            first_fatal: o.problems.iter().find(|p| p.fault.is_fatal()).map(|p| p.to_string()),
        };
        if a.trace.is_some() {
            let segments = serde_json::Value::Object(run.segments.clone());
            trace_lines(&env, seed, run.success, &segments, &mut trace);
        }
        runs.push(run);
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(path) = &a.strip {
        strip.write(scene, &env, path)?;
    }
    if let Some(path) = &a.trace {
        write_trace(path, &trace)?;
    }
    let mean = runs.iter().map(|r| r.success).sum::<f64>() / runs.len() as f64;
    let report = ExpertReport { task: a.task.clone(), runs, success_mean: mean };
    let unfollowable: Vec<&ExpertRun> = report.runs.iter().filter(|r| r.first_fatal.is_some()).collect();
    let refused = (!unfollowable.is_empty()).then(|| CliError {
        code: 1,
        message: format!(
            "the expert plan of task {} has keyframes the arm cannot follow on {} of {} seeds (first, seed {}: {})",
            report.task,
            unfollowable.len(),
            report.runs.len(),
            unfollowable[0].seed,
            unfollowable[0].first_fatal.as_deref().unwrap_or_default()
        ),
    });
    if a.json {
        print_json(&report)?;
        return refused.map_or(Ok(()), Err);
    }
    println!(
        "task {}: expert success {:.3} over {} seeds ({} at 1.0)",
        report.task,
        mean,
        report.runs.len(),
        report.runs.iter().filter(|r| r.success > 0.999).count()
    );
    for r in report.runs.iter().filter(|r| r.success < 0.999 || !r.problems.is_empty()) {
        let segs: Vec<String> =
            r.segments.iter().map(|(n, v)| format!("{n} {:.2}", v.as_f64().unwrap_or(f64::NAN))).collect();
        println!("  seed {}: {:.2} ({})", r.seed, r.success, segs.join(", "));
        for p in &r.problems {
            println!("    {p}");
        }
    }
    refused.map_or(Ok(()), Err)
}
