//! Data aggregation from drawings (paper Algorithm 2): every resampled stroke point goes
//! through f_phi to a TCP position; the sliders give the orientation and the buttons the
//! gripper; the objects start at f_phi of their image centroids and move as the task's
//! dynamics rules say; the states then become (state, next-state difference) rows.

use nalgebra::Point3;

use l2d2_core::camera::{Camera, Pixel};
use l2d2_core::demo::{DemoState, Demonstration, ObjectFeature, Source};
use l2d2_core::sketch::{Drawing, Resampled, Smoothing, resample, savitzky_golay};
use l2d2_core::spatial::{Pose, rotation_from_sliders};
use l2d2_core::world::{Frame, ObjectSpec, ObjectState, RobotState, Workcell};
use l2d2_learn::mapping::{MapScratch, MappingNet};
use l2d2_learn::stage::{StageCorrection, StrokeContext};

use crate::anchor::{StageProfile, stage_places};
use l2d2_plugin::PluginError;
use l2d2_workcell::perception::ObjectPositions;

/// Why a drawing could not be aggregated.
#[derive(Debug, thiserror::Error)]
pub enum AggregateError {
    /// The drawing was made on an image of another size than the camera's.
    #[error("drawing '{image}' is {got_w} x {got_h} pixels, but the camera's images are {want_w} x {want_h}")]
    WrongImage {
        /// The drawing's image id.
        image: String,
        /// Its width.
        got_w: u32,
        /// Its height.
        got_h: u32,
        /// The camera's width.
        want_w: u32,
        /// The camera's height.
        want_h: u32,
    },
    /// The object list does not match the task.
    #[error("expected {expected} object centroids (one per tracked object), got {got}")]
    Objects {
        /// Tracked objects.
        expected: usize,
        /// Centroids given.
        got: usize,
    },
    /// A dynamics rule failed.
    #[error(transparent)]
    Rule(#[from] PluginError),
}

/// The longest the world is left to come to rest after a drawing ends, s.
const SETTLE_S: f64 = 2.0;

/// How aggregation turns stroke pixels (and objects' centroids) into 3D positions.
#[derive(Debug, Clone, Copy)]
pub enum Lifting<'a> {
    /// Through f_phi (the paper's L2D2 and L2D2-D).
    Mapping,
    /// Through f_phi plus L2D2-S's stage-aware correction.
    Corrected(&'a StageCorrection),
    /// L2D2-A: each stroke point on its ray at the height the physical demonstrations show for
    /// its stage, the path re-timed at their speed (states `step_s` apart), each object on its
    /// ray at its resting height on the table (see [`crate::anchor`]); what the gripper lets go
    /// of falls onto what is under it, as in the workcell.
    Anchored {
        /// Heights and speeds by stage.
        profile: &'a StageProfile,
        /// Seconds between the physical demonstrations' states.
        step_s: f64,
    },
}

/// Everything aggregation needs besides the drawing.
pub struct Aggregator<'a> {
    /// f_phi.
    pub mapping: &'a MappingNet,
    /// The camera the drawings are made on.
    pub camera: &'a Camera,
    /// The workcell.
    pub cell: &'a Workcell,
    /// The task's objects.
    pub specs: &'a [ObjectSpec],
    /// Which objects perception tracks (indices into `specs`), in feature order.
    pub tracked: &'a [usize],
    /// What each object holds at the start (task order; missing ones hold nothing).
    pub fills: &'a [f64],
    /// The task's dynamics rules, in order.
    pub rules: &'a mut l2d2_workcell::sim::RuleChain,
    /// Points per drawing.
    pub points: usize,
    /// Stroke smoothing.
    pub smoothing: Smoothing,
    /// How stroke pixels become positions.
    pub lifting: Lifting<'a>,
}

impl Aggregator<'_> {
    /// Turns one drawing into a demonstration. `object_pixels` are the tracked objects'
    /// centroids in the drawing's image (from the segmenter); `untracked` gives the states of
    /// the other objects (e.g. a spoon that starts in the gripper, placed by its grasp).
    pub fn aggregate(
        &mut self,
        drawing: &Drawing,
        object_pixels: &[Pixel],
        untracked: &[(usize, ObjectState)],
    ) -> Result<Demonstration, AggregateError> {
        self.aggregate_recorded(drawing, object_pixels, untracked).map(|(demo, _)| demo)
    }

    /// As [`Aggregator::aggregate`], also returning the simulated frames (every object, in
    /// task order) the dynamics rules produced: what the task's success test can score.
    pub fn aggregate_recorded(
        &mut self,
        drawing: &Drawing,
        object_pixels: &[Pixel],
        untracked: &[(usize, ObjectState)],
    ) -> Result<(Demonstration, Vec<Frame>), AggregateError> {
        let k = self.camera.intrinsics;
        if drawing.image.width != k.width || drawing.image.height != k.height {
            return Err(AggregateError::WrongImage {
                image: drawing.image.id.clone(),
                got_w: drawing.image.width,
                got_h: drawing.image.height,
                want_w: k.width,
                want_h: k.height,
            });
        }
        if object_pixels.len() != self.tracked.len() {
            return Err(AggregateError::Objects { expected: self.tracked.len(), got: object_pixels.len() });
        }
        let stroke: Resampled = resample(drawing, self.points, &self.smoothing);
        let mut scratch = MapScratch::default();
        // Positions through f_phi, then smoothed again in 3D (as the paper's code did).
        let mut raw: Vec<Point3<f64>> = stroke.points.iter().map(|p| self.mapping.map(p, &mut scratch).0).collect();
        if let Lifting::Anchored { profile, .. } = self.lifting {
            // A point whose ray misses its height in front of the camera keeps f_phi's.
            for (p, lifted) in raw.iter_mut().zip(profile.lift(self.camera, &stroke.points, &stroke.closed)) {
                if let Some(l) = lifted {
                    *p = l;
                }
            }
        }
        if let Lifting::Corrected(c) = self.lifting {
            let n = raw.len().max(2) - 1;
            let mut changes = 0u32;
            let mut mlp = l2d2_learn::Scratch::default();
            for (i, p) in raw.iter_mut().enumerate() {
                if i > 0 && stroke.closed[i] != stroke.closed[i - 1] {
                    changes += 1;
                }
                let ctx = StrokeContext {
                    pixel: stroke.points[i],
                    progress: i as f64 / n as f64,
                    closed: stroke.closed[i],
                    gripper_changes: changes,
                };
                *p += c.residual(&ctx, &mut mlp);
            }
        }
        // Anchored points are smooth already (smoothed pixels at the profile's heights); smoothing
        // them again in 3D would round off a push's end into an early lift.
        let mut tcp: Vec<Point3<f64>> = if let Lifting::Anchored { .. } = self.lifting {
            raw
        } else {
            let axis = |k: usize| savitzky_golay(&raw.iter().map(|p| p[k]).collect::<Vec<_>>(), &self.smoothing);
            let (xs, ys, zs) = (axis(0), axis(1), axis(2));
            (0..raw.len()).map(|i| Point3::new(xs[i], ys[i], zs[i])).collect()
        };
        let (mut rotations, mut closed) = (stroke.rotations.clone(), stroke.closed.clone());
        // (An empty stroke has no points to re-time; Drawing::new refuses one.)
        if let Lifting::Anchored { profile, step_s } = self.lifting {
            // Spaced in time as the physical demonstrations are, not along the image.
            let timed = profile.retime(&tcp, &stage_places(&stroke.points, &stroke.closed), step_s);
            let at = |x: f64| (x.floor() as usize).min(stroke.points.len() - 1);
            rotations = timed
                .iter()
                .map(|&(x, _)| {
                    let (i, f) = (at(x), x.fract());
                    let j = (i + 1).min(stroke.rotations.len() - 1);
                    std::array::from_fn(|k| {
                        stroke.rotations[i][k] + (stroke.rotations[j][k] - stroke.rotations[i][k]) * f
                    })
                })
                .collect();
            closed = timed.iter().map(|&(x, _)| stroke.closed[at(x)]).collect();
            tcp = timed.into_iter().map(|(_, p)| p).collect();
        }
        // Where perception places the objects, here and as the drawing moves them: L2D2-A
        // as its rollouts will (on their ray at their resting height), the others by f_phi.
        let positions = match self.lifting {
            Lifting::Anchored { .. } => ObjectPositions::on_table(self.cell.table_top_z, self.specs, self.tracked),
            _ => ObjectPositions::Mapping,
        };
        // Objects start where their centroids place them; the untracked ones as given.
        let mut objects: Vec<ObjectState> = vec![ObjectState::resting(Pose::identity()); self.specs.len()];
        for (j, &i) in self.tracked.iter().enumerate() {
            let p = positions.locate(j, &object_pixels[j], self.camera, self.mapping, &mut scratch);
            objects[i] = ObjectState::resting(Pose::translation(p.x, p.y, p.z));
            objects[i].fill = self.fills.get(i).copied().unwrap_or(0.0);
        }
        for (i, s) in untracked {
            if *i < objects.len() {
                objects[*i] = *s;
            }
        }
        let robot_at = |i: usize, opening: f64| RobotState {
            tcp: Pose::from_parts(tcp[i].into(), rotation_from_sliders(&rotations[i])),
            gripper_opening: opening,
            gripper_closed: closed[i],
        };
        let max_open = self.cell.gripper.max_opening_m;
        let first = robot_at(0, if closed[0] { 0.0 } else { max_open });
        l2d2_workcell::sim::carry(&mut objects, &first.tcp);
        self.rules.start(self.cell, self.specs, &objects, &first)?;
        let mut states = Vec::with_capacity(tcp.len());
        let mut frames = Vec::with_capacity(tcp.len());
        // L2D2-A's objects start at rest on the table, so what is released falls onto what
        // is under it, as in the workcell (Stack's cube onto the other); f_phi's objects start
        // wherever f_phi puts them, so the paper's methods keep them where the rules leave them.
        let gravity = matches!(self.lifting, Lifting::Anchored { .. });
        let mut fall_speed = vec![0.0; objects.len()];
        // Anchored states are re-timed `step_s` apart; the others have no timing of their own.
        let frame_dt = match self.lifting {
            Lifting::Anchored { step_s, .. } => step_s,
            _ => l2d2_workcell::sim::DT_S,
        };
        // Rules that integrate over time (a spoon filling as it moves through a bowl's
        // contents) step by the time between states where there is one.
        let rule_dt = if gravity { frame_dt } else { l2d2_workcell::sim::DT_S };
        for (i, p) in tcp.iter().enumerate() {
            // A drawing has no timing: the fingers are still open on the point where the close
            // button was pressed, and shut from the next one.
            let just_closed = closed[i] && (i == 0 || !closed[i - 1]);
            let opening = if !closed[i] || just_closed { max_open } else { 0.0 };
            let robot = robot_at(i, opening);
            l2d2_workcell::sim::carry(&mut objects, &robot.tcp);
            let claimed = self.rules.step(&robot, rule_dt, &mut objects)?;
            if gravity
                && l2d2_workcell::sim::physics::settle(
                    self.specs,
                    &mut objects,
                    &mut fall_speed,
                    claimed,
                    self.cell,
                    frame_dt,
                )
            {
                self.rules.invalidate();
            }
            frames.push(Frame { time: i as f64 * frame_dt, robot, objects: objects.clone() });
            let features = self
                .tracked
                .iter()
                .enumerate()
                .map(|(k, &j)| {
                    // What perception would report: the object's image position, then where
                    // that puts it.
                    let pixel = self.camera.project(&objects[j].position()).pixel().unwrap_or(object_pixels[0]);
                    let position = positions.locate(k, &pixel, self.camera, self.mapping, &mut scratch);
                    ObjectFeature { pixel, position }
                })
                .collect();
            let rule_objects = self.tracked.iter().map(|&j| objects[j].position()).collect();
            states.push(DemoState {
                tcp: *p,
                rotation: rotations[i],
                closed: closed[i],
                objects: features,
                rule_objects,
            });
        }
        // A drawing may end at its open mark; what was let go still falls, so the frames (what
        // the task's test scores, not the demonstration) go on until everything is at rest.
        if let (true, Some(last)) = (gravity, frames.last().cloned()) {
            let mut time = last.time;
            for _ in 0..(SETTLE_S / frame_dt).ceil() as usize {
                if !l2d2_workcell::sim::physics::settle(
                    self.specs,
                    &mut objects,
                    &mut fall_speed,
                    0,
                    self.cell,
                    frame_dt,
                ) {
                    break;
                }
                time += frame_dt;
                frames.push(Frame { time, robot: last.robot, objects: objects.clone() });
            }
        }
        Ok((Demonstration { states, source: Source::Drawing }, frames))
    }
}
