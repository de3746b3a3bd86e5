//! `l2d2 tasks`, `l2d2 render` and `l2d2 expert`: the tasks the engine sees, a scene's image as
//! a person would see it, and the expert plans run in the simulator.

use std::path::PathBuf;

use clap::Args;
use nalgebra::Point3;
use serde::Serialize;

use super::args::check_within;
use super::plugin_args::PluginArgs;
use super::{CliError, CliResult, print_json};
use l2d2_core::scene::Scene;
use l2d2_core::world::{GripperAction, ObjectSpec};
use l2d2_plugin::PluginKind;
use l2d2_workcell::render::{Pose3d, Renderer, overlay};
use l2d2_workcell::sim::Env;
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
    /// Print JSON: {"task", "runs": [{"seed", "success", "segments"}], "success_mean"}.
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
    /// them, each 360 pixels wide.
    #[arg(long, value_name = "PNG")]
    strip: Option<PathBuf>,
}

/// Frames in a film strip, and their columns.
const STRIP_FRAMES: usize = 8;
const STRIP_COLUMNS: usize = 4;
const STRIP_WIDTH: u32 = 360;

/// A recorded state of the episode, enough to render it.
struct StripFrame {
    q: Vec<f64>,
    gripper_opening: f64,
    objects: Vec<l2d2_core::world::ObjectState>,
}

/// Renders the recorded frames (the strip's picks of them) into one PNG, tiles separated by
/// a 4-pixel white gutter.
fn write_strip(scene: &Scene, env: &Env, frames: &[StripFrame], path: &std::path::Path) -> CliResult {
    let (_, camera) = scene.drawing_camera()?;
    let camera = camera.with_width(STRIP_WIDTH);
    let renderer = Renderer::new(scene, camera);
    let specs = &env.info().objects;
    let picks: Vec<&StripFrame> = (0..STRIP_FRAMES)
        .filter_map(|k| frames.get(k * (frames.len().saturating_sub(1)) / (STRIP_FRAMES - 1)))
        .collect();
    let (w, h) = (camera.intrinsics.width as usize, camera.intrinsics.height as usize);
    let gutter = 4;
    let rows = picks.len().div_ceil(STRIP_COLUMNS);
    let (sw, sh) = (STRIP_COLUMNS * w + (STRIP_COLUMNS - 1) * gutter, rows * h + (rows.saturating_sub(1)) * gutter);
    let mut rgb = vec![255u8; sw * sh * 3];
    for (i, f) in picks.iter().enumerate() {
        let canvas =
            renderer.render(&Pose3d { q: &f.q, gripper_opening: f.gripper_opening, specs, objects: &f.objects });
        let (x0, y0) = ((i % STRIP_COLUMNS) * (w + gutter), (i / STRIP_COLUMNS) * (h + gutter));
        for y in 0..h {
            for x in 0..w {
                let o = ((y0 + y) * sw + x0 + x) * 3;
                rgb[o..o + 3].copy_from_slice(&canvas.color[y * w + x]);
            }
        }
    }
    l2d2_core::files::write_png_rgb(path, sw as u32, sh as u32, &rgb)
        .map_err(|e| CliError::domain(format!("cannot write the strip {}: {e}", path.display())))
}

/// One object in a trace frame.
#[derive(Serialize)]
struct TraceObject<'a> {
    name: &'a str,
    position: [f64; 3],
    rpy: [f64; 3],
    held: bool,
    fill: f64,
}

fn pose_json(p: &l2d2_core::spatial::Pose) -> ([f64; 3], [f64; 3]) {
    let t = p.translation.vector;
    let (r, pi, y) = p.rotation.euler_angles();
    ([t.x, t.y, t.z], [r, pi, y])
}

/// The JSON lines of one episode's trace.
fn trace_lines(env: &Env, seed: u64, run: &ExpertRun, out: &mut String) {
    let specs = &env.info().objects;
    for f in env.rollout() {
        let (position, rpy) = pose_json(&f.robot.tcp);
        let objects: Vec<TraceObject> = specs
            .iter()
            .zip(&f.objects)
            .map(|(spec, o)| {
                let (position, rpy) = pose_json(&o.pose);
                TraceObject { name: &spec.name, position, rpy, held: o.held, fill: o.fill }
            })
            .collect();
        let line = serde_json::json!({
            "type": "frame",
            "seed": seed,
            "time": f.time,
            "tcp": {"position": position, "rpy": rpy},
            "gripper_opening": f.robot.gripper_opening,
            "gripper_closed": f.robot.gripper_closed,
            "objects": objects,
        });
        out.push_str(&line.to_string());
        out.push('\n');
    }
    let score = serde_json::json!({"type": "score", "seed": seed, "success": run.success, "segments": run.segments});
    out.push_str(&score.to_string());
    out.push('\n');
}

#[derive(Serialize)]
struct ExpertRun {
    seed: u64,
    success: f64,
    segments: serde_json::Map<String, serde_json::Value>,
    duration_s: f64,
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
    let mut strip: Vec<StripFrame> = Vec::new();
    for (k, &seed) in seeds.iter().enumerate() {
        let record = a.strip.is_some() && k == 0;
        let o = run_expert_env_observed(&mut env, seed, &mut |env| {
            if record {
                let s = env.sim.state();
                strip.push(StripFrame {
                    q: s.q.clone(),
                    gripper_opening: s.gripper_opening,
                    objects: s.objects.clone(),
                });
            }
        })
        .map_err(CliError::domain)?;
        let mut segments = serde_json::Map::new();
        for s in &o.scores {
            segments.insert(s.name.clone(), serde_json::json!(s.score));
        }
        let run = ExpertRun { seed, success: l2d2_core::world::success(&o.scores), segments, duration_s: o.duration_s };
        if a.trace.is_some() {
            trace_lines(&env, seed, &run, &mut trace);
        }
        runs.push(run);
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(path) = &a.strip {
        write_strip(scene, &env, &strip, path)?;
    }
    if let Some(path) = &a.trace {
        l2d2_core::files::write_atomic(path, trace.as_bytes())
            .map_err(|e| CliError { code: 1, message: format!("cannot write the trace {}: {e}", path.display()) })?;
    }
    let mean = runs.iter().map(|r| r.success).sum::<f64>() / runs.len() as f64;
    let report = ExpertReport { task: a.task.clone(), runs, success_mean: mean };
    if a.json {
        return print_json(&report);
    }
    println!(
        "task {}: expert success {:.3} over {} seeds ({} at 1.0)",
        report.task,
        mean,
        report.runs.len(),
        report.runs.iter().filter(|r| r.success > 0.999).count()
    );
    for r in report.runs.iter().filter(|r| r.success < 0.999) {
        let segs: Vec<String> =
            r.segments.iter().map(|(n, v)| format!("{n} {:.2}", v.as_f64().unwrap_or(f64::NAN))).collect();
        println!("  seed {}: {:.2} ({})", r.seed, r.success, segs.join(", "));
    }
    Ok(())
}
