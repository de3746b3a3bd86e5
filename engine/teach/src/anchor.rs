//! L2D2-A's reconstruction (beyond the paper): a drawing's pixels lifted to 3D with what the
//! workcell and the few physical demonstrations really carry, instead of f_phi's average along
//! each pixel's ray.
//!
//! A pixel fixes a ray through the calibrated camera; only the height along it is unknown. The
//! physical demonstrations show how high the tool moves in each *stage* of the task (the parts
//! between gripper changes: approach, carry, retreat), as a function of how far along the
//! stage's path in the image it is. A drawing has the same stages (its close and open marks)
//! and the same image path, so each stroke point is put where its ray meets the height the
//! demonstrations show at that point of that stage; a stage's first and last points (the
//! gripper changes: a grasp, a release) take the heights the demonstrations had at theirs.
//! Objects rest on the table: an object's image centroid is put where its ray meets the plane
//! of its centre's resting height.
//!
//! Only pixels, gripper marks and the physical recordings' TCP positions go in: the drawer's
//! intent (its 3D plan, any depth) never does.

use nalgebra::Point3;

use l2d2_core::camera::{Camera, Pixel};

/// Why a stage profile could not be learned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnchorError {
    /// No physical demonstration has a frame the camera sees.
    #[error("L2D2-A needs at least one physical demonstration the camera sees; none was given")]
    NoDemonstrations,
}

/// One recorded moment of a physical demonstration: what L2D2-A learns from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TcpSample {
    /// Seconds since the start of the recording.
    pub time_s: f64,
    /// The TCP position, base frame.
    pub position: Point3<f64>,
    /// Gripper commanded closed.
    pub closed: bool,
}

/// How the tool moves in each stage of a task, learned from physical demonstrations: stage k
/// runs from the k-th gripper change to the next (stage 0 from the start); within it the
/// height and the speed are functions of the progress along the stage's path in the image (0
/// at its start, 1 at its end), kept at [`StageProfile::BINS`] evenly spaced progress values.
/// (Progress, not pixels from the stage's ends: a demonstration moves in straight lines
/// between its key points, so its height is linear in progress along an approach of any
/// length; aligning by pixels from the ends instead scored Lift 0.50 against 1.00 in a quick
/// run of one master seed.)
#[derive(Debug, Clone, PartialEq)]
pub struct StageProfile {
    /// Per stage, the mean TCP height (base frame z, m) at each progress bin.
    heights: Vec<[f64; StageProfile::BINS]>,
    /// Per stage, the mean TCP height at its first and its last recorded moment: where the
    /// gripper changed (a grasp, a release). A bin averages the demonstrations over a stretch
    /// of progress, and a stage's end is where they move most steeply (down onto an object, in
    /// few pixels), so the end bins alone put a grasp 24 mm above Stack's cube.
    ends: Vec<(f64, f64)>,
    /// Per stage, the mean TCP speed while moving (m/s) at each progress bin.
    speeds: Vec<[f64; StageProfile::BINS]>,
}

/// Slower than this (m/s) is standing still (a pause while the gripper closes).
const STILL_M_PER_S: f64 = 0.005;
/// The shortest step a re-timed path takes, m (bounds the states of a slow stage).
const MIN_STEP_M: f64 = 0.002;
/// The most states a re-timed drawing gets.
const MAX_STATES: usize = 4000;

impl StageProfile {
    /// Progress values kept per stage.
    pub const BINS: usize = 48;

    /// Learns heights and speeds from recorded physical demonstrations. A stage some
    /// recordings lack is learned from the ones that have it.
    pub fn fit(recordings: &[Vec<TcpSample>], camera: &Camera) -> Result<Self, AnchorError> {
        let mut height_sums: Vec<[f64; Self::BINS]> = Vec::new();
        let mut counts: Vec<usize> = Vec::new();
        let mut end_sums: Vec<(f64, f64)> = Vec::new();
        // Per stage and bin: metres moved and seconds spent moving.
        let mut moved: Vec<[(f64, f64); Self::BINS]> = Vec::new();
        for rec in recordings {
            let seen: Vec<(&TcpSample, Pixel)> = rec
                .iter()
                .filter_map(|s| camera.project(&s.position).pixel().filter(Pixel::is_finite).map(|px| (s, px)))
                .collect();
            if seen.is_empty() {
                continue;
            }
            let pixels: Vec<Pixel> = seen.iter().map(|(_, px)| *px).collect();
            let closed: Vec<bool> = seen.iter().map(|(s, _)| s.closed).collect();
            let places = stage_places(&pixels, &closed);
            let stages = places.last().map_or(0, |p| p.stage + 1);
            if height_sums.len() < stages {
                height_sums.resize(stages, [0.0; Self::BINS]);
                counts.resize(stages, 0);
                end_sums.resize(stages, (0.0, 0.0));
                moved.resize(stages, [(0.0, 0.0); Self::BINS]);
            }
            for stage in 0..stages {
                let points: Vec<(f64, f64)> = places
                    .iter()
                    .zip(&seen)
                    .filter(|(p, _)| p.stage == stage)
                    .map(|(p, (s, _))| (p.progress, s.position.z))
                    .collect();
                if points.is_empty() {
                    continue;
                }
                for (b, sum) in height_sums[stage].iter_mut().enumerate() {
                    *sum += interpolate(&points, (b as f64 + 0.5) / Self::BINS as f64);
                }
                // The stage's first and last moments (points are in time order).
                end_sums[stage].0 += points[0].1;
                end_sums[stage].1 += points[points.len() - 1].1;
                counts[stage] += 1;
            }
            for i in 1..seen.len() {
                let StagePlace { stage, progress, .. } = places[i];
                if stage != places[i - 1].stage {
                    continue;
                }
                let dt = seen[i].0.time_s - seen[i - 1].0.time_s;
                let dx = (seen[i].0.position - seen[i - 1].0.position).norm();
                if dt > 0.0 && dx / dt > STILL_M_PER_S {
                    let b = bin_of(progress);
                    moved[stage][b].0 += dx;
                    moved[stage][b].1 += dt;
                }
            }
        }
        if height_sums.is_empty() {
            return Err(AnchorError::NoDemonstrations);
        }
        let heights = height_sums.iter().zip(&counts).map(|(s, &n)| s.map(|v| v / n.max(1) as f64)).collect();
        let ends =
            end_sums.iter().zip(&counts).map(|(&(a, b), &n)| (a / n.max(1) as f64, b / n.max(1) as f64)).collect();
        let speeds = moved
            .iter()
            .map(|bins| {
                // A bin nobody moved in takes the stage's mean speed.
                let (m, t) = bins.iter().fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
                let mean = if t > 0.0 { m / t } else { 0.0 };
                bins.map(|(m, t)| if t > 0.0 { m / t } else { mean })
            })
            .collect();
        Ok(Self { heights, ends, speeds })
    }

    /// Stages learned.
    pub fn stages(&self) -> usize {
        self.heights.len()
    }

    /// The height at a place of a stage (a stage past the last learned one takes the last
    /// one's).
    pub fn height(&self, place: &StagePlace) -> f64 {
        let stage = place.stage.min(self.heights.len() - 1);
        let bins = &self.heights[stage];
        let (first, last) = self.ends[stage];
        // Between a stage's end and its nearest bin centre, towards the end's own height.
        let half = 0.5 / Self::BINS as f64;
        let p = place.progress.clamp(0.0, 1.0);
        if p < half {
            first + (bins[0] - first) * (p / half)
        } else if p > 1.0 - half {
            bins[Self::BINS - 1] + (last - bins[Self::BINS - 1]) * ((p - (1.0 - half)) / half)
        } else {
            sample(bins, p)
        }
    }

    /// The speed while moving (m/s) at `progress` of `stage`.
    pub fn speed(&self, stage: usize, progress: f64) -> f64 {
        sample(&self.speeds[stage.min(self.speeds.len() - 1)], progress)
    }

    /// Lifts a stroke (pixels with the gripper state at each) to 3D: each point where its ray
    /// meets its stage's height there. None for a point whose ray does not meet that height in
    /// front of the camera.
    pub fn lift(&self, camera: &Camera, pixels: &[Pixel], closed: &[bool]) -> Vec<Option<Point3<f64>>> {
        stage_places(pixels, closed)
            .iter()
            .zip(pixels)
            .map(|(p, px)| ray_at_height(camera, px, self.height(p)))
            .collect()
    }

    /// Re-times a lifted path as the physical demonstrations move: a drawing is evenly spaced
    /// along its image path, a demonstration in time, so each stage's points are re-placed a
    /// step of `speed x step_s` apart along the 3D path (the demonstrations' speed at that
    /// point of the stage). `places` are the points' places in their stages (from
    /// [`stage_places`] of the stroke); the result gives, per new point, the fractional
    /// index into the old points it sits at (for interpolating rotations) and its position.
    pub fn retime(&self, path: &[Point3<f64>], places: &[StagePlace], step_s: f64) -> Vec<(f64, Point3<f64>)> {
        // A path and places of different lengths (not from one stroke) are re-timed as far as
        // both go.
        let n = path.len().min(places.len());
        let mut out = Vec::new();
        let mut start = 0usize;
        while start < n {
            let stage = places[start].stage;
            let end = (start..n).find(|&i| places[i].stage != stage).unwrap_or(n);
            out.push((start as f64, path[start]));
            // Walk the stage's polyline, a speed-dependent step at a time.
            let (mut i, mut f) = (start, 0.0f64); // position: segment i -> i+1, fraction f
            'walk: while i + 1 < end && out.len() < MAX_STATES {
                let here = places[i].progress + (places[i + 1].progress - places[i].progress) * f;
                let mut left = (self.speed(stage, here) * step_s).max(MIN_STEP_M);
                loop {
                    let length = (path[i + 1] - path[i]).norm();
                    let remaining = length * (1.0 - f);
                    if remaining >= left && length > 0.0 {
                        f += left / length;
                        break;
                    }
                    left -= remaining;
                    i += 1;
                    f = 0.0;
                    if i + 1 >= end {
                        break 'walk;
                    }
                }
                out.push((i as f64 + f, path[i] + (path[i + 1] - path[i]) * f));
            }
            // The stage ends where the drawing's stage ends.
            if end - 1 > start {
                out.push(((end - 1) as f64, path[end - 1]));
            }
            start = end;
        }
        out
    }
}

fn bin_of(progress: f64) -> usize {
    ((progress.clamp(0.0, 1.0) * StageProfile::BINS as f64) as usize).min(StageProfile::BINS - 1)
}

/// Linear interpolation of per-bin values at `progress`.
fn sample(bins: &[f64; StageProfile::BINS], progress: f64) -> f64 {
    let x = (progress.clamp(0.0, 1.0) * StageProfile::BINS as f64 - 0.5).clamp(0.0, (StageProfile::BINS - 1) as f64);
    let (i, f) = (x.floor() as usize, x.fract());
    let j = (i + 1).min(StageProfile::BINS - 1);
    bins[i] + (bins[j] - bins[i]) * f
}

/// Where a point of a path lies in its stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StagePlace {
    /// Gripper changes before the point.
    pub stage: usize,
    /// Image path length from the stage's first point over the stage's whole length (points
    /// of a stage without length, such as a pause, progress by their count instead).
    pub progress: f64,
}

/// Each point's place in its stage (see [`StagePlace`]).
pub fn stage_places(pixels: &[Pixel], closed: &[bool]) -> Vec<StagePlace> {
    let mut stage_of = Vec::with_capacity(pixels.len());
    let mut stage = 0usize;
    for i in 0..pixels.len() {
        if i > 0 && closed.get(i) != closed.get(i - 1) {
            stage += 1;
        }
        stage_of.push(stage);
    }
    let mut out = Vec::with_capacity(pixels.len());
    let mut start = 0usize;
    while start < pixels.len() {
        let stage = stage_of[start];
        let end = (start..pixels.len()).find(|&i| stage_of[i] != stage).unwrap_or(pixels.len());
        let mut length = vec![0.0; end - start];
        for i in start + 1..end {
            length[i - start] = length[i - 1 - start] + pixels[i].distance(&pixels[i - 1]);
        }
        let total = length.last().copied().unwrap_or(0.0);
        let count = (end - start).max(2) - 1;
        for (k, &s) in length.iter().enumerate() {
            let progress = if total > 1e-9 { s / total } else { k as f64 / count as f64 };
            out.push(StagePlace { stage, progress });
        }
        start = end;
    }
    out
}

/// The point of `pixel`'s ray at height `z` (base frame), None when the ray runs parallel to
/// that plane or meets it behind the camera (see [`Camera::ray_at_height`]).
pub fn ray_at_height(camera: &Camera, pixel: &Pixel, z: f64) -> Option<Point3<f64>> {
    camera.ray_at_height(pixel, z)
}

/// Linear interpolation of (x, y) points sorted by x at `x` (held flat outside their range).
fn interpolate(points: &[(f64, f64)], x: f64) -> f64 {
    let Some(first) = points.first() else { return 0.0 };
    if x <= first.0 {
        return first.1;
    }
    for w in points.windows(2) {
        if x <= w[1].0 {
            let span = w[1].0 - w[0].0;
            let f = if span > 0.0 { (x - w[0].0) / span } else { 1.0 };
            return w[0].1 + (w[1].1 - w[0].1) * f;
        }
    }
    points[points.len() - 1].1
}

#[cfg(test)]
mod tests;
