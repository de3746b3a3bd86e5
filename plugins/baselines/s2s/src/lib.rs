//! Sketch-to-Skill (S2S, Yu et al. 2025) as the L2D2 paper compares against it: the teacher
//! draws the path once in each of two near-orthogonal camera views (the scene's main camera
//! and its `camera.second_view`, offered to plugins as camera "second") and marks where the
//! gripper closes and opens on the main drawing. There is no rotation input.
//!
//! Step by step:
//! 1. Each drawing is rasterised to a [`RASTER`] x [`RASTER`] sketch image with two channels:
//!    ink, and ink weighted by progress along the stroke (0 at its start, 1 at its end), so the
//!    encoder can tell where the stroke begins.
//! 2. One convolutional encoder (the engine's `conv-spec`, shared by the two views as the
//!    authors' VAE encoder is) maps each view to a latent; the latents are concatenated and an
//!    MLP predicts [`CONTROL_POINTS`] control points of a clamped cubic B-spline.
//! 3. The spline is sampled at [`SAMPLES`] points: the trajectory. Orientation is the mean the
//!    training demonstrations had at the same progress. The gripper closes (or opens) at the
//!    sample whose projection in the main view is nearest the marked stroke point, in order.
//!
//! Training examples are hindsight sketches of task demonstrations: the demonstrated states
//! as the two cameras see them. The targets are the control points that fit each demonstrated
//! path (resampled evenly by length) best in least squares, so predicting them is predicting
//! the path.

use l2d2_sdk::prelude::*;

/// Side of a sketch raster, pixels.
pub const RASTER: usize = 64;
/// Channels of a sketch raster: ink, and ink times progress along the stroke.
const CHANNELS: usize = 2;
/// Views a row: the main camera's drawing, then the second camera's.
const VIEWS: usize = 2;
/// Control points of the clamped cubic B-spline.
pub const CONTROL_POINTS: usize = 20;
/// Points the spline is sampled at: the reconstructed trajectory.
pub const SAMPLES: usize = 100;
/// Degree of the spline.
const DEGREE: usize = 3;
/// The second camera the method asks for (the scene's `camera.second_view`).
const SECOND: &str = "second";

struct S2s {
    seed: u64,
    fitted: Option<Fitted>,
}

struct Fitted {
    model: host::LearnedModel,
    /// Mean orientation of the training demonstrations at each sample.
    orientation: Vec<Quat>,
    /// Finger opening of an open gripper in the demonstrations.
    open_width: f64,
}

impl Baseline for S2s {
    fn info() -> BaselineInfo {
        BaselineInfo {
            name: "s2s".into(),
            description: "Sketch-to-Skill: a drawing in each of two views -> 64 x 64 rasters -> shared conv encoder -> 20 B-spline control points".into(),
            inputs: vec![TeacherInput::Drawing, TeacherInput::SecondViewDrawing, TeacherInput::GripperMarks],
            second_camera: Some(SECOND.into()),
            training_demos: 160,
            rollout_required: false,
        }
    }

    fn new(seed: u64) -> Result<Self> {
        Ok(S2s { seed, fitted: None })
    }

    fn fit(&mut self, examples: &[Example]) -> Result<FitReport> {
        ensure!(!examples.is_empty(), "S2S needs training demonstrations; got none");
        let fit_matrix = least_squares_fit(&basis());
        let (mut x, mut y) = (Vec::new(), Vec::new());
        let mut orientation = vec![QuatMean::default(); SAMPLES];
        let mut open_width: f64 = 0.0;
        for (k, e) in examples.iter().enumerate() {
            x.extend(rasters(&e.inputs).map_err(|m| Error::msg(format!("training example {k}: {m}")))?);
            ensure!(!e.trajectory.is_empty(), "training example {k}: the demonstrated trajectory is empty");
            let path = resample(&e.trajectory);
            for (mean, (_, q)) in orientation.iter_mut().zip(&path) {
                mean.add(*q);
            }
            for weights in &fit_matrix {
                let point = path.iter().zip(weights).fold(Vec3::ZERO, |acc, (&(p, _), w)| acc + p * *w);
                y.extend([point.x as f32, point.y as f32, point.z as f32]);
            }
            for s in &e.trajectory {
                open_width = open_width.max(s.gripper_opening);
            }
        }
        let spec = host::ConvSpec {
            views: VIEWS as u32,
            channels: CHANNELS as u32,
            height: RASTER as u32,
            width: RASTER as u32,
            filters: vec![8, 16, 32],
            shared_encoder: true,
            head: host::ConvHead::Vector(host::VectorHead {
                latent: 128,
                hidden: vec![256],
                outputs: (3 * CONTROL_POINTS) as u32,
            }),
        };
        let model = host::LearnedModel::create_conv(&spec, self.seed)?;
        let options = FitOptions { steps: 1500, batch_size: 32, learning_rate: 1e-3, seed: self.seed };
        let report = model.fit(&x, &y, examples.len() as u32, options)?;
        host::info(&format!("fitted on {} demonstrations: final loss {:.4}", examples.len(), report.final_loss));
        let orientation = orientation.iter().map(|m| m.mean().unwrap_or(Quat::DOWN)).collect();
        self.fitted = Some(Fitted { model, orientation, open_width });
        Ok(report)
    }

    fn reconstruct(&mut self, inputs: &TeacherInputs) -> Result<Vec<RobotState>> {
        let f = self.fitted.as_ref().context("S2S: fit before reconstructing")?;
        let x = rasters(inputs)?;
        let y = f.model.predict(&x, 1)?;
        ensure!(y.len() == 3 * CONTROL_POINTS, "the model gave {} numbers, not {}", y.len(), 3 * CONTROL_POINTS);
        let control: Vec<Vec3> =
            y.chunks(3).map(|c| Vec3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]))).collect();
        let points: Vec<Vec3> =
            basis().iter().map(|b| control.iter().zip(b).fold(Vec3::ZERO, |acc, (p, w)| acc + *p * *w)).collect();
        let closed = gripper_along(&points, &inputs.drawing);
        Ok(points
            .iter()
            .zip(&closed)
            .zip(&f.orientation)
            .map(|((p, c), q)| RobotState {
                tcp: Pose::new(*p, *q),
                gripper_opening: if *c { 0.0 } else { f.open_width },
                gripper_closed: *c,
            })
            .collect())
    }
}

/// The two rasters of one teacher input, main view first.
fn rasters(inputs: &TeacherInputs) -> std::result::Result<Vec<f32>, String> {
    let second =
        inputs.second_drawing.as_ref().ok_or("S2S needs a drawing in the second view; the teacher input has none")?;
    let mut out = raster(&inputs.drawing).map_err(|m| format!("main view: {m}"))?;
    out.extend(raster(second).map_err(|m| format!("second view: {m}"))?);
    Ok(out)
}

/// Step 1: a drawing as a `CHANNELS x RASTER x RASTER` sketch image, the whole camera image
/// scaled to the raster.
fn raster(d: &Drawing) -> std::result::Result<Vec<f32>, String> {
    let n = d.points.len();
    if n < 2 {
        return Err(format!("a stroke of at least 2 points is needed; got {n}"));
    }
    if d.width == 0 || d.height == 0 {
        return Err(format!("the drawing's image is {} x {}", d.width, d.height));
    }
    let (sx, sy) = (RASTER as f64 / f64::from(d.width), RASTER as f64 / f64::from(d.height));
    let pts: Vec<(f64, f64)> = d.points.iter().map(|p| (p.u * sx, p.v * sy)).collect();
    if pts.iter().any(|(u, v)| !u.is_finite() || !v.is_finite()) {
        return Err("the stroke has a point that is not a number".into());
    }
    let mut length = vec![0.0; n];
    for k in 1..n {
        length[k] = length[k - 1] + (pts[k].0 - pts[k - 1].0).hypot(pts[k].1 - pts[k - 1].1);
    }
    let total = length[n - 1].max(1e-9);
    let mut img = vec![0f32; CHANNELS * RASTER * RASTER];
    let plane = RASTER * RASTER;
    let mut splat = |u: f64, v: f64, progress: f64| {
        // Bilinear ink around the point, the pixel centres at +0.5.
        let (fu, fv) = (u - 0.5, v - 0.5);
        let (u0, v0) = (fu.floor(), fv.floor());
        for (du, dv) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
            let (pu, pv) = (u0 + du, v0 + dv);
            if pu < 0.0 || pv < 0.0 || pu >= RASTER as f64 || pv >= RASTER as f64 {
                continue;
            }
            let w = ((1.0 - (fu - pu).abs()) * (1.0 - (fv - pv).abs())) as f32;
            let i = pv as usize * RASTER + pu as usize;
            if w > img[i] {
                img[i] = w;
                img[plane + i] = w * progress as f32;
            }
        }
    };
    for k in 1..n {
        let (a, b) = (pts[k - 1], pts[k]);
        let seg = (b.0 - a.0).hypot(b.1 - a.1);
        let steps = (seg / 0.25).ceil().max(1.0) as usize;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            splat(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1), (length[k - 1] + t * seg) / total);
        }
    }
    Ok(img)
}

/// A demonstrated trajectory resampled to [`SAMPLES`] points evenly by path length, with the
/// orientation of the nearest recorded state.
fn resample(trajectory: &[RobotState]) -> Vec<(Vec3, Quat)> {
    let n = trajectory.len();
    let mut length = vec![0.0; n];
    for k in 1..n {
        length[k] = length[k - 1] + trajectory[k].tcp.position.distance(trajectory[k - 1].tcp.position);
    }
    let total = length[n - 1];
    let mut seg = 0;
    (0..SAMPLES)
        .map(|i| {
            if n == 1 || total < 1e-12 {
                return (trajectory[0].tcp.position, trajectory[0].tcp.orientation);
            }
            let at = total * i as f64 / (SAMPLES - 1) as f64;
            while seg + 2 < n && length[seg + 1] < at {
                seg += 1;
            }
            let span = length[seg + 1] - length[seg];
            let t = if span > 1e-12 { ((at - length[seg]) / span).clamp(0.0, 1.0) } else { 0.0 };
            let (a, b) = (&trajectory[seg], &trajectory[seg + 1]);
            (a.tcp.position.lerp(b.tcp.position, t), if t < 0.5 { a.tcp.orientation } else { b.tcp.orientation })
        })
        .collect()
}

/// The clamped, uniform knot vector of the spline.
fn knots() -> Vec<f64> {
    let inner = CONTROL_POINTS - DEGREE;
    let mut k = vec![0.0; DEGREE + 1];
    k.extend((1..inner).map(|i| i as f64 / inner as f64));
    k.extend(vec![1.0; DEGREE + 1]);
    k
}

/// The weight of each control point at each of the [`SAMPLES`] spline parameters (Cox-de
/// Boor), parameters evenly spaced in 0..=1.
fn basis() -> Vec<[f64; CONTROL_POINTS]> {
    let k = knots();
    (0..SAMPLES)
        .map(|s| {
            let t = s as f64 / (SAMPLES - 1) as f64;
            let mut row = [0.0; CONTROL_POINTS];
            if t >= 1.0 {
                row[CONTROL_POINTS - 1] = 1.0;
                return row;
            }
            // Degree 0, then raised one degree at a time.
            let mut b: Vec<f64> = (0..k.len() - 1).map(|i| if k[i] <= t && t < k[i + 1] { 1.0 } else { 0.0 }).collect();
            for d in 1..=DEGREE {
                b = (0..k.len() - 1 - d)
                    .map(|i| {
                        let left = if k[i + d] > k[i] { (t - k[i]) / (k[i + d] - k[i]) * b[i] } else { 0.0 };
                        let right = if k[i + d + 1] > k[i + 1] {
                            (k[i + d + 1] - t) / (k[i + d + 1] - k[i + 1]) * b[i + 1]
                        } else {
                            0.0
                        };
                        left + right
                    })
                    .collect();
            }
            row.copy_from_slice(&b[..CONTROL_POINTS]);
            row
        })
        .collect()
}

/// `(B^T B)^-1 B^T`: the control points that fit sampled points best are this times them.
fn least_squares_fit(b: &[[f64; CONTROL_POINTS]]) -> Vec<Vec<f64>> {
    let m = CONTROL_POINTS;
    // [B^T B | B^T], reduced by Gauss-Jordan elimination with partial pivoting.
    let mut a: Vec<Vec<f64>> = (0..m)
        .map(|i| {
            let mut row: Vec<f64> = (0..m).map(|j| b.iter().map(|r| r[i] * r[j]).sum()).collect();
            row.extend(b.iter().map(|r| r[i]));
            row
        })
        .collect();
    for c in 0..m {
        let p = (c..m).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs())).unwrap_or(c);
        a.swap(c, p);
        let pivot = a[c][c];
        for v in a[c].iter_mut() {
            *v /= pivot;
        }
        for r in 0..m {
            if r != c {
                let f = a[r][c];
                if f != 0.0 {
                    let pivot_row = a[c].clone();
                    for (v, pv) in a[r].iter_mut().zip(&pivot_row) {
                        *v -= f * pv;
                    }
                }
            }
        }
    }
    a.into_iter().map(|row| row[m..].to_vec()).collect()
}

/// Step 3's gripper: closed or open from each mark on, the mark placed at the first sample
/// (after the previous mark's) whose projection in the main view is nearest the marked point.
fn gripper_along(points: &[Vec3], d: &Drawing) -> Vec<bool> {
    let mut marks: Vec<&GripperEvent> = d.gripper.iter().filter(|g| (g.index as usize) < d.points.len()).collect();
    marks.sort_by_key(|g| g.index);
    let pixels: Vec<Option<Pixel>> = points.iter().map(|p| host::project("main", *p)).collect();
    let mut closed = vec![false; points.len()];
    let mut from = 0;
    for g in marks {
        let target = d.points[g.index as usize];
        let at = (from..points.len())
            .filter_map(|k| pixels[k].map(|p| (k, (p.u - target.u).hypot(p.v - target.v))))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(from, |(k, _)| k);
        for c in closed.iter_mut().skip(at) {
            *c = g.action == GripperAction::Close;
        }
        from = at;
    }
    closed
}

l2d2_sdk::export_baseline!(S2s);
