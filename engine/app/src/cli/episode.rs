//! What `expert` and `rollout` write of an episode for people and tools: a film strip (PNG,
//! time-stamped tiles) and a trace (JSON lines of every recorded frame and the score).

use std::path::Path;

use serde::Serialize;

use super::{CliError, CliResult};
use l2d2_core::scene::Scene;
use l2d2_workcell::render::{Pose3d, Renderer};
use l2d2_workcell::sim::Env;

/// Frames in a film strip, its columns, and a tile's width in pixels.
const STRIP_FRAMES: usize = 8;
const STRIP_COLUMNS: usize = 4;
const STRIP_WIDTH: u32 = 480;

/// The states of one episode, recorded as it runs (after the reset and after every step),
/// enough to render them.
#[derive(Default)]
pub struct StripRecorder {
    frames: Vec<StripFrame>,
}

struct StripFrame {
    time: f64,
    q: Vec<f64>,
    gripper_opening: f64,
    objects: Vec<l2d2_core::world::ObjectState>,
}

impl StripRecorder {
    /// Records the state `env` is in now.
    pub fn record(&mut self, env: &Env) {
        let s = env.sim.state();
        self.frames.push(StripFrame {
            time: s.time,
            q: s.q.clone(),
            gripper_opening: s.gripper_opening,
            objects: s.objects.clone(),
        });
    }

    /// Renders the strip's picks of the recorded frames into one PNG at `path`, tiles
    /// separated by a 4-pixel white gutter, each stamped "t = 1.2 s".
    pub fn write(&self, scene: &Scene, env: &Env, path: &Path) -> CliResult {
        let (_, camera) = scene.drawing_camera()?;
        let camera = camera.with_width(STRIP_WIDTH);
        let renderer = Renderer::new(scene, camera);
        let specs = &env.info().objects;
        let frames = &self.frames;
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
            let stamp = format!("t = {:.1} s", f.time);
            l2d2_eval::plot::label_rgb(&mut rgb, sw as u32, sh as u32, x0 as i32 + 6, y0 as i32 + 6, 18, &stamp);
        }
        l2d2_core::files::write_png_rgb(path, sw as u32, sh as u32, &rgb)
            .map_err(|e| CliError::domain(format!("cannot write the strip {}: {e}", path.display())))
    }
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

/// Appends the JSON lines of the episode `env` just ran to `out`: a "frame" for every
/// recorded frame, then its "score" (`success` and the `segments` map).
pub fn trace_lines(env: &Env, seed: u64, success: f64, segments: &serde_json::Value, out: &mut String) {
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
    let score = serde_json::json!({"type": "score", "seed": seed, "success": success, "segments": segments});
    out.push_str(&score.to_string());
    out.push('\n');
}

/// Writes a trace to `path` (through a temporary file).
pub fn write_trace(path: &Path, trace: &str) -> CliResult {
    l2d2_core::files::write_atomic(path, trace.as_bytes())
        .map_err(|e| CliError { code: 1, message: format!("cannot write the trace {}: {e}", path.display()) })
}
