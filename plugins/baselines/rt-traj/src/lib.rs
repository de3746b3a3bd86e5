//! RT-Traj (Gu et al. 2023) as the L2D2 paper compares against it: the teacher draws the 2D
//! path on the image without rotations, marks where the gripper opens and closes, and types
//! real-world heights at key points of the path. A sequence transformer, trained on task
//! demonstrations, maps the resulting 2.5D sketch to a 3D trajectory, which the engine then
//! rolls out on the robot to record the demonstration the policy learns from.
//!
//! The sketch, step by step:
//! 1. Each stroke point gets a height: the heights typed at it, or linear interpolation along
//!    the drawn path between typed ones. Several heights typed at one point (a vertical move
//!    seen end-on) make several points there, in the order typed.
//! 2. The 2.5D path is resampled to [`POINTS`] points evenly in "pixel + height" length
//!    ([`PX_PER_M`] pixels per metre of height), so vertical moves get points too.
//! 3. Each resampled point is read with its neighbours as a sequence of [`WINDOW`] tokens
//!    (u, v, height, gripper closed, 1); the transformer predicts the TCP position there.
//!
//! Training examples are hindsight sketches: stroke point i is where trajectory state i
//! appears in the image (how RT-Trajectory labels its data), with heights at key points.
//! Orientation is not an input (RT-Traj has no rotation sliders): the trajectory takes the
//! mean orientation the training demonstrations had at the same progress.

use l2d2_sdk::prelude::*;

/// Points of the resampled 2.5D sketch, and of the reconstructed trajectory.
pub const POINTS: usize = 64;
/// Tokens read for one point: itself, then its neighbours at offsets -1, +1, -2, +2.
pub const WINDOW: usize = 5;
const OFFSETS: [isize; WINDOW] = [0, -1, 1, -2, 2];
/// Features of a token: u and v (scaled by the image size), height (m), gripper closed (0/1)
/// and a constant 1 (so that no real token is all zeros, which would read as padding).
const FEATURES: usize = 5;
/// How many pixels of resampling length one metre of height change counts as.
pub const PX_PER_M: f64 = 1000.0;

struct RtTraj {
    seed: u64,
    fitted: Option<Fitted>,
}

struct Fitted {
    model: host::LearnedModel,
    /// Mean orientation of the training demonstrations at each resampled point.
    orientation: Vec<Quat>,
    /// Finger opening of an open gripper in the demonstrations.
    open_width: f64,
}

/// One point of the 2.5D sketch before resampling.
#[derive(Clone, Copy)]
struct Anchor {
    u: f64,
    v: f64,
    height: f64,
    closed: bool,
    /// The stroke point it came from.
    source: usize,
}

/// A resampled point: the two anchors it lies between and where.
#[derive(Clone, Copy)]
struct Sample {
    a: usize,
    b: usize,
    t: f64,
}

impl Baseline for RtTraj {
    fn info() -> BaselineInfo {
        BaselineInfo {
            name: "rt-traj".into(),
            description: "RT-Traj: 2D sketch + heights typed at key points -> 3D trajectory (sequence transformer), rolled out on the robot".into(),
            inputs: vec![TeacherInput::Drawing, TeacherInput::KeypointHeights, TeacherInput::GripperMarks],
            second_camera: None,
            training_demos: 160,
            rollout_required: true,
        }
    }

    fn new(seed: u64) -> Result<Self> {
        Ok(RtTraj { seed, fitted: None })
    }

    fn fit(&mut self, examples: &[Example]) -> Result<FitReport> {
        ensure!(!examples.is_empty(), "RT-Traj needs training demonstrations; got none");
        let (mut x, mut y) = (Vec::new(), Vec::new());
        let mut orientation = vec![QuatMean::default(); POINTS];
        let mut open_width: f64 = 0.0;
        for (k, e) in examples.iter().enumerate() {
            let d = &e.inputs.drawing;
            ensure!(
                e.trajectory.len() == d.points.len(),
                "training example {k}: {} trajectory states for {} stroke points; RT-Traj trains on hindsight sketches (stroke point i is where state i appears)",
                e.trajectory.len(),
                d.points.len()
            );
            let anchors = anchors(&e.inputs).map_err(|m| Error::msg(format!("training example {k}: {m}")))?;
            let samples = resample(&anchors);
            x.extend(tokens(&anchors, &samples, d));
            for (i, s) in samples.iter().enumerate() {
                let (a, b) = (&e.trajectory[anchors[s.a].source], &e.trajectory[anchors[s.b].source]);
                let p = a.tcp.position.lerp(b.tcp.position, s.t);
                y.extend([p.x as f32, p.y as f32, p.z as f32]);
                orientation[i].add(a.tcp.orientation);
            }
            for s in &e.trajectory {
                open_width = open_width.max(s.gripper_opening);
            }
        }
        let rows = (y.len() / 3) as u32;
        let spec = ModelSpec::Transformer(TransformerSpec {
            inputs: FEATURES as u32,
            outputs: 3,
            model_dim: 32,
            heads: 4,
            layers: 1,
            max_length: WINDOW as u32,
        });
        let model = host::LearnedModel::create(&spec, self.seed)?;
        let options = FitOptions { steps: 1200, batch_size: 128, learning_rate: 2e-3, seed: self.seed };
        let report = model.fit(&x, &y, rows, options)?;
        host::info(&format!(
            "fitted on {} demonstrations ({rows} points): final loss {:.4}",
            examples.len(),
            report.final_loss
        ));
        let orientation = orientation.iter().map(|m| m.mean().unwrap_or(Quat::DOWN)).collect();
        self.fitted = Some(Fitted { model, orientation, open_width });
        Ok(report)
    }

    fn reconstruct(&mut self, inputs: &TeacherInputs) -> Result<Vec<RobotState>> {
        let f = self.fitted.as_ref().context("RT-Traj: fit before reconstructing")?;
        let anchors = anchors(inputs)?;
        let samples = resample(&anchors);
        let x = tokens(&anchors, &samples, &inputs.drawing);
        let y = f.model.predict(&x, samples.len() as u32)?;
        Ok(samples
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let p = Vec3::new(f64::from(y[3 * i]), f64::from(y[3 * i + 1]), f64::from(y[3 * i + 2]));
                let closed = closed_at(&anchors, s);
                RobotState {
                    tcp: Pose::new(p, f.orientation[i.min(f.orientation.len() - 1)]),
                    gripper_opening: if closed { 0.0 } else { f.open_width },
                    gripper_closed: closed,
                }
            })
            .collect())
    }
}

/// Step 1: a height for every stroke point (several points where several were typed at one).
fn anchors(inputs: &TeacherInputs) -> std::result::Result<Vec<Anchor>, String> {
    let d = &inputs.drawing;
    let n = d.points.len();
    if n < 2 {
        return Err(format!("RT-Traj needs a stroke of at least 2 points; got {n}"));
    }
    if inputs.heights.is_empty() {
        return Err("RT-Traj needs heights typed at key points of the drawing; got none".into());
    }
    for h in &inputs.heights {
        if h.index as usize >= n || !h.height.is_finite() {
            return Err(format!(
                "a height typed at stroke point {} ({} m) is not on the {n}-point stroke or not a number",
                h.index, h.height
            ));
        }
    }
    let mut marks: Vec<&GripperEvent> = d.gripper.iter().collect();
    marks.sort_by_key(|g| g.index);
    let mut out: Vec<(Anchor, bool)> = Vec::with_capacity(n + inputs.heights.len());
    let mut closed = false;
    for (i, p) in d.points.iter().enumerate() {
        let at_mark = marks.iter().rfind(|g| g.index as usize == i).map(|g| g.action == GripperAction::Close);
        let typed: Vec<f64> = inputs.heights.iter().filter(|h| h.index as usize == i).map(|h| h.height).collect();
        let before = closed;
        let after = at_mark.unwrap_or(closed);
        if typed.is_empty() {
            out.push((Anchor { u: p.u, v: p.v, height: f64::NAN, closed: after, source: i }, false));
        } else {
            // A grasp or release at a point typed with several heights happens at the lowest.
            let low = typed.iter().enumerate().fold(0, |m, (k, h)| if *h < typed[m] { k } else { m });
            for (k, h) in typed.iter().enumerate() {
                let c = if k < low { before } else { after };
                out.push((Anchor { u: p.u, v: p.v, height: *h, closed: c, source: i }, true));
            }
        }
        closed = after;
    }
    // Interpolate heights along the drawn length between typed ones; hold them at the ends.
    let mut length = vec![0.0; out.len()];
    for k in 1..out.len() {
        let (a, b) = (&out[k - 1].0, &out[k].0);
        length[k] = length[k - 1] + (b.u - a.u).hypot(b.v - a.v);
    }
    let typed: Vec<usize> = (0..out.len()).filter(|&k| out[k].1).collect();
    for k in 0..out.len() {
        if out[k].1 {
            continue;
        }
        let prev = typed.iter().rev().find(|&&j| j < k).copied();
        let next = typed.iter().find(|&&j| j > k).copied();
        out[k].0.height = match (prev, next) {
            (Some(a), Some(b)) if length[b] - length[a] > 1e-9 => {
                let t = (length[k] - length[a]) / (length[b] - length[a]);
                out[a].0.height + t * (out[b].0.height - out[a].0.height)
            }
            (Some(a), _) => out[a].0.height,
            (None, Some(b)) => out[b].0.height,
            // Not reached: at least one height is typed.
            (None, None) => 0.0,
        };
    }
    Ok(out.into_iter().map(|(a, _)| a).collect())
}

/// Step 2: [`POINTS`] samples evenly along the 2.5D path.
fn resample(anchors: &[Anchor]) -> Vec<Sample> {
    let mut length = vec![0.0; anchors.len()];
    for k in 1..anchors.len() {
        let (a, b) = (&anchors[k - 1], &anchors[k]);
        length[k] = length[k - 1] + (b.u - a.u).hypot(b.v - a.v) + (b.height - a.height).abs() * PX_PER_M;
    }
    let total = length[anchors.len() - 1];
    let mut seg = 0;
    (0..POINTS)
        .map(|i| {
            let at = total * i as f64 / (POINTS - 1) as f64;
            while seg + 2 < anchors.len() && length[seg + 1] < at {
                seg += 1;
            }
            let span = length[seg + 1] - length[seg];
            let t = if span > 1e-12 { ((at - length[seg]) / span).clamp(0.0, 1.0) } else { 0.0 };
            Sample { a: seg, b: seg + 1, t }
        })
        .collect()
}

/// Whether the gripper is closed at a sample: as at the anchor it is nearest.
fn closed_at(anchors: &[Anchor], s: &Sample) -> bool {
    if s.t < 0.5 { anchors[s.a].closed } else { anchors[s.b].closed }
}

/// Step 3: the token windows of every sample, row-major.
fn tokens(anchors: &[Anchor], samples: &[Sample], d: &Drawing) -> Vec<f32> {
    let (w, h) = (f64::from(d.width.max(1)), f64::from(d.height.max(1)));
    let feature = |s: &Sample| -> [f32; FEATURES] {
        let (a, b) = (&anchors[s.a], &anchors[s.b]);
        let lerp = |x: f64, y: f64| x + s.t * (y - x);
        [
            (lerp(a.u, b.u) / w) as f32,
            (lerp(a.v, b.v) / h) as f32,
            lerp(a.height, b.height) as f32,
            if closed_at(anchors, s) { 1.0 } else { 0.0 },
            1.0,
        ]
    };
    let features: Vec<[f32; FEATURES]> = samples.iter().map(feature).collect();
    let mut x = Vec::with_capacity(samples.len() * WINDOW * FEATURES);
    for i in 0..samples.len() {
        for off in OFFSETS {
            let j = i as isize + off;
            if j < 0 || j >= samples.len() as isize {
                x.extend([0.0; FEATURES]);
            } else {
                x.extend(features[j as usize]);
            }
        }
    }
    x
}

l2d2_sdk::export_baseline!(RtTraj);
